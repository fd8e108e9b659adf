//! `inkgraph compare A B`: run both graphs through the cache, then compare
//! matching named outputs with metrics and side-by-side contact sheets.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::Args;
use inkgraph_graph::export::write_png;
use inkgraph_graph::preview::thumbnail;
use inkgraph_graph::{Engine, Image, Registry, RunOptions, Value};
use inkgraph_nodes::basic::image_metrics;
use inkgraph_nodes::basic::sheet::{captioned_grid, pick_frames, Cell};

use crate::common;
use crate::GraphArgs;

#[derive(Args, Debug)]
pub struct CompareArgs {
    pub a: PathBuf,
    pub b: PathBuf,
    /// Where to write the sheets and compare.json (default: out/compare_<A>_vs_<B>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub g: GraphArgs,
    /// Worker threads (default: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

fn run_graph(
    reg: &Registry,
    engine: &Engine,
    path: &std::path::Path,
    g: &GraphArgs,
    threads: usize,
) -> Result<Option<Vec<(String, Value)>>> {
    let (_, vs) = match common::load(reg, path, g) {
        Ok(x) => x,
        Err(_) => return Ok(None),
    };
    let plan = common::plan(&vs[0], g, engine)?;
    let out = engine.run(
        &plan,
        &RunOptions {
            threads,
            ..Default::default()
        },
    );
    for n in out.nodes.iter().filter(|n| n.error.is_some()) {
        eprintln!(
            "error: {}: node `{}`: {}",
            path.display(),
            n.node,
            n.error.as_deref().unwrap_or("")
        );
    }
    if !out.ok {
        anyhow::bail!("{} failed to run", path.display());
    }
    let ran = out
        .nodes
        .iter()
        .filter(|n| n.status == inkgraph_graph::Status::Ran)
        .count();
    eprintln!(
        "{}: {} node(s), {ran} ran, {} cached",
        path.display(),
        out.nodes.len(),
        out.nodes.len() - ran
    );
    let mut vals = Vec::new();
    for o in plan.outputs() {
        let id = out.port_ids[&o.src];
        vals.push((
            o.name.clone(),
            out.values
                .get(&o.src)
                .cloned()
                .map_or_else(|| engine.load(&id), Ok)?,
        ));
    }
    Ok(Some(vals))
}

/// Up to `k` frames of a value with their captions (`frame i` for sequences,
/// spread over the sequence as in contact sheets).
fn frames_of(v: &Value, k: usize) -> Result<Vec<(Image, Option<String>)>> {
    Ok(match v {
        Value::Image(i) => vec![((**i).clone(), None)],
        Value::Frames(s) => pick_frames(s.len, k, &[])
            .into_iter()
            .map(|f| Ok((s.frame(f)?, Some(format!("frame {f}")))))
            .collect::<Result<_>>()?,
        _ => vec![],
    })
}

pub fn compare(reg: &Registry, a: CompareArgs) -> Result<i32> {
    let engine = common::engine(reg, &a.g)?;
    let (Some(va), Some(vb)) = (
        run_graph(reg, &engine, &a.a, &a.g, a.threads)?,
        run_graph(reg, &engine, &a.b, &a.g, a.threads)?,
    ) else {
        return Ok(common::EXIT_INVALID);
    };
    let stem = |p: &PathBuf| {
        p.file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string()
    };
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from("out").join(format!("compare_{}_vs_{}", stem(&a.a), stem(&a.b)))
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut summary = serde_json::Map::new();
    println!(
        "{:<24} {:>10} {:>8} {:>12}   sheet (top A, bottom B)",
        "output", "PSNR dB", "SSIM", "max |A-B|"
    );
    for (name, x) in &va {
        let Some((_, y)) = vb.iter().find(|(n, _)| n == name) else {
            println!("{name:<24} only in {}", a.a.display());
            continue;
        };
        match (x, y) {
            (Value::Table(tx), Value::Table(ty)) => {
                println!("{name:<24} A: {tx}\n{:<24} B: {ty}", "");
                summary.insert(name.clone(), serde_json::json!({"a": **tx, "b": **ty}));
            }
            (Value::Scalar(sx), Value::Scalar(sy)) => {
                println!("{name:<24} A: {sx}  B: {sy}  B-A: {}", sy - sx);
                summary.insert(name.clone(), serde_json::json!({"a": sx, "b": sy}));
            }
            _ => {
                let (fa, fb) = (frames_of(x, 6)?, frames_of(y, 6)?);
                if fa.is_empty() || fb.is_empty() {
                    println!(
                        "{name:<24} ({} vs {}: not compared)",
                        x.value_type(),
                        y.value_type()
                    );
                    continue;
                }
                let mut metrics = Vec::new();
                for ((p, _), (q, _)) in fa.iter().zip(&fb) {
                    if p.same_shape(q) {
                        metrics.push(image_metrics(p, q));
                    }
                }
                let mean = |k: &str| {
                    let v: Vec<f64> = metrics.iter().filter_map(|m| m[k].as_f64()).collect();
                    if v.is_empty() {
                        None
                    } else {
                        Some(v.iter().sum::<f64>() / v.len() as f64)
                    }
                };
                let cell = |side: &str, (f, cap): &(Image, Option<String>)| Cell {
                    image: thumbnail(f, 256),
                    caption: vec![match cap {
                        Some(c) => format!("{side} {c}"),
                        None => side.to_string(),
                    }],
                };
                let cells: Vec<Cell> = fa
                    .iter()
                    .map(|f| cell("A", f))
                    .chain(fb.iter().map(|f| cell("B", f)))
                    .collect();
                let sheet = captioned_grid(&cells, fa.len(), 4, 1);
                let sp = out.join(format!("{name}.png"));
                write_png(&sheet, &sp).with_context(|| sp.display().to_string())?;
                let fmt = |v: Option<f64>, p: usize| {
                    v.map_or("identical".to_string(), |x| format!("{x:.p$}"))
                };
                println!(
                    "{name:<24} {:>10} {:>8} {:>12}   {}",
                    fmt(mean("psnr"), 2),
                    fmt(mean("ssim"), 4),
                    fmt(mean("max_abs_diff"), 4),
                    sp.display()
                );
                summary.insert(name.clone(), serde_json::json!({"psnr": mean("psnr"), "ssim": mean("ssim"), "max_abs_diff": mean("max_abs_diff"), "frames_compared": metrics.len(), "sheet": sp}));
            }
        }
    }
    std::fs::write(
        out.join("compare.json"),
        serde_json::to_string_pretty(&serde_json::Value::Object(summary))?,
    )?;
    let _ = Arc::strong_count(&engine.store);
    Ok(0)
}
