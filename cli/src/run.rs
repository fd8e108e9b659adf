//! `inkgraph run`.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;
use inkgraph_graph::events::Summary;
use inkgraph_graph::exec::{worker_threads, RunOutcome};
use inkgraph_graph::export::export;
use inkgraph_graph::plan::Plan;
use inkgraph_graph::report::{write_report, write_thumbs, OutputReport, RunReport};
use inkgraph_graph::session::variant_dir;
use inkgraph_graph::validate::NamedOutput;
use inkgraph_graph::{Engine, Limits, PortIx, PortRef, Registry, RunOptions, Value};

use crate::common;
use crate::{GraphArgs, LimitArgs};

#[derive(Args, Debug)]
pub struct RunArgs {
    /// The graph file (RON).
    pub graph: PathBuf,
    /// Output folder: each named output goes to DIR/<name>/ (default: out/<graph name>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub g: GraphArgs,
    #[command(flatten)]
    pub limits: LimitArgs,
    #[command(flatten)]
    pub farm: crate::farm::FarmArgs,
    /// Compute only this node and what it needs; its outputs are written as DIR/<node>.<port>/.
    #[arg(long, value_name = "NODE")]
    pub target: Option<String>,
    /// Show what would run and what is cached, without running.
    #[arg(long)]
    pub dry_run: bool,
    /// Re-run this node even if cached (repeatable).
    #[arg(long, value_name = "NODE")]
    pub force: Vec<String>,
    /// Print one JSON event per line on stdout instead of progress bars.
    #[arg(long)]
    pub json: bool,
    /// Worker threads (default: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Recompute this fraction (0..=1) of cache hits and check they match.
    #[arg(long, value_name = "FRACTION", num_args = 0..=1, default_missing_value = "0.1")]
    pub verify_cache: Option<f64>,
    /// Allow outputs to be written through symlinks leading outside --out.
    #[arg(long)]
    pub allow_outside_out: bool,
    /// Skip writing report.json / report.html.
    #[arg(long)]
    pub no_report: bool,
    /// Less output.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(reg: &Registry, a: RunArgs) -> Result<i32> {
    let (_loaded, variants) = match common::load(reg, &a.graph, &a.g) {
        Ok(x) => x,
        Err(code) => return Ok(code),
    };
    let engine = common::engine(reg, &a.g)?;
    let out_root = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(a.graph.file_stem().unwrap_or_default()));
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        let _ = ctrlc::set_handler(move || {
            if c.swap(true, Ordering::SeqCst) {
                eprintln!("\ninterrupted again: exiting now");
                std::process::exit(130);
            }
            eprintln!("\ninterrupted: finishing running nodes (Ctrl-C again to quit now)");
        });
    }
    let limits = Limits {
        max_dimension: a.limits.max_dimension,
        max_image_bytes: a.limits.max_image_bytes,
        max_frames: a.limits.max_frames,
    };
    let mut all_ok = true;
    for v in &variants {
        let plan = common::plan(v, &a.g, &engine)?;
        let idx = |id: &str| {
            plan.index_of(id)
                .with_context(|| format!("no node `{id}` in {}", a.graph.display()))
        };
        let force = a.force.iter().map(|f| idx(f)).collect::<Result<Vec<_>>>()?;
        let goals = a
            .target
            .as_deref()
            .map(|t| idx(t).map(|i| vec![i]))
            .transpose()?;
        if let Some(f) = a.verify_cache {
            if !(0.0..=1.0).contains(&f) {
                bail!("--verify-cache {f}: the fraction must be in 0..=1");
            }
        }
        let (tx, rx) = crossbeam_channel::unbounded();
        let opts = RunOptions {
            threads: a.threads,
            force,
            goals,
            verify_fraction: a.verify_cache.unwrap_or(0.0),
            limits,
            cancel: cancel.clone(),
            events: Some(tx),
            executor: None,
        };
        if !v.label.is_empty() && !a.json {
            eprintln!("== variant {} ==", v.label);
        }
        let slurm = a.farm.dispatch == crate::farm::DispatchKind::Slurm;
        if slurm && a.verify_cache.is_some() {
            bail!("--verify-cache runs locally; it cannot be combined with --dispatch slurm");
        }
        let dispatcher = a.farm.dispatcher(&a.graph, &a.g, v, !a.json && !a.quiet)?;
        if a.dry_run && slurm {
            let d = a.farm.slurm(&a.graph, &a.g, v, false)?;
            print!("{}", d.plan(&engine, &plan, &opts).describe(&plan));
            continue;
        }
        if a.dry_run {
            drop(opts.events.clone());
            for (i, cached) in engine.dry_run(&plan, &opts) {
                let n = plan.node(i);
                println!(
                    "{:<7} {:<24} {:<28} {}",
                    if cached { "cached" } else { "run" },
                    n.id,
                    n.op.spec().name,
                    plan.plan_key(i).short()
                );
            }
            continue;
        }
        let json = a.json;
        let quiet = a.quiet;
        let drawer = std::thread::spawn(move || crate::progress::render(rx, json, quiet));
        let t0 = Instant::now();
        let outcome = dispatcher.dispatch(&engine, &plan, &opts);
        drop(opts);
        let wall_ms = t0.elapsed().as_secs_f64() * 1e3;
        let _ = drawer.join();
        let out_dir = variant_dir(&out_root, &v.label);
        let outputs = write_outputs(
            &engine,
            &plan,
            &outcome,
            &out_dir,
            a.target.is_some(),
            a.allow_outside_out,
        )?;
        if !a.no_report {
            let (graph_nodes, graph_edges) = RunReport::graph_of(&plan);
            let report = RunReport {
                graph: a.graph.display().to_string(),
                variant: v.label.clone(),
                ok: outcome.ok,
                threads: worker_threads(a.threads),
                wall_ms,
                nodes: outcome.nodes.clone(),
                outputs,
                graph_nodes,
                graph_edges,
            };
            let (_, html) =
                write_report(&report, &out_dir.join("report")).context("writing the run report")?;
            if !a.json && !a.quiet {
                eprintln!(
                    "{} in {wall_ms:.0} ms: {}; outputs in {}; report {}",
                    if outcome.ok { "done" } else { "FAILED" },
                    Summary::of(&outcome.nodes),
                    out_dir.display(),
                    html.display()
                );
            }
        }
        all_ok &= outcome.ok;
        if outcome.cancelled {
            eprintln!("run cancelled; finished nodes are cached");
            return Ok(130);
        }
    }
    Ok(if all_ok { 0 } else { 1 })
}

/// Export the named outputs that were computed, with thumbnails for the report.
pub fn write_outputs(
    engine: &Engine,
    plan: &Plan,
    outcome: &RunOutcome,
    out_dir: &Path,
    target: bool,
    allow_outside: bool,
) -> Result<Vec<OutputReport>> {
    let mut list: Vec<NamedOutput> = plan.outputs().to_vec();
    if target {
        if let Some(g) = outcome.nodes.last() {
            let i = plan.index_of(&g.node).unwrap();
            list.retain(|o| o.src.node == i);
            if list.is_empty() {
                let ports = &plan.node(i).op.spec().outputs;
                // Node ids are free text: keep the name a plain folder name inside --out.
                let id: String = g
                    .node
                    .chars()
                    .take(100)
                    .map(|c| {
                        if c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.') {
                            c
                        } else {
                            '_'
                        }
                    })
                    .collect();
                let id = id.trim_start_matches('.');
                let id = if id.is_empty() { "node" } else { id };
                list = (0..ports.len())
                    .map(|p| NamedOutput {
                        name: format!("{id}.{}", ports[p].name),
                        src: PortRef::new(i, PortIx::new(p)),
                    })
                    .collect();
            }
        }
    }
    let mut reports = Vec::new();
    for NamedOutput { name, src } in list {
        let Some(id) = outcome.port_ids.get(&src) else {
            continue;
        };
        let value = match outcome.values.get(&src) {
            Some(v) => v.clone(),
            None => engine
                .load(id)
                .with_context(|| format!("loading output `{name}`"))?,
        };
        // An output folder already holding these exact bytes (its marker in
        // report/outputs/ names the content id, and is written last) is left as it is.
        let marker = out_dir
            .join("report")
            .join("outputs")
            .join(format!("{name}.json"));
        let previous: Option<(Vec<PathBuf>, Vec<String>)> = std::fs::read(&marker)
            .ok()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
            .filter(|m| m["content_id"] == id.hex())
            .and_then(|m| {
                let rel: Vec<PathBuf> = serde_json::from_value(m["files"].clone()).ok()?;
                Some((
                    rel.iter().map(|f| out_dir.join(f)).collect(),
                    serde_json::from_value(m["thumbs"].clone()).ok()?,
                ))
            })
            .filter(|(f, _): &(Vec<PathBuf>, Vec<String>)| f.iter().all(|f| f.exists()));
        let (files, thumbs) = match previous {
            Some(p) if !allow_outside => p,
            _ => {
                let files = export(&engine.registry, &value, out_dir, &name, allow_outside)?;
                let thumbs = write_thumbs(
                    &engine.registry,
                    &value,
                    &out_dir.join("report").join("thumbs"),
                    &name,
                );
                let rel: Vec<&Path> = files
                    .iter()
                    .map(|f| f.strip_prefix(out_dir).unwrap_or(f))
                    .collect();
                let m = serde_json::json!({"content_id": id.hex(), "files": rel, "thumbs": thumbs});
                if let Some(d) = marker.parent() {
                    let _ = std::fs::create_dir_all(d);
                }
                let _ = std::fs::write(&marker, m.to_string());
                (files, thumbs)
            }
        };
        let data = match &value {
            Value::Table(t) => Some((**t).clone()),
            Value::Scalar(x) => Some(serde_json::json!(x)),
            _ => None,
        };
        let node = plan.node(src.node);
        reports.push(OutputReport {
            name,
            node: node.id.clone(),
            port: node.op.spec().outputs[src.port.index()].name.to_string(),
            value_type: value.value_type().to_string(),
            content_id: Some(*id),
            files: files
                .iter()
                .map(|f| f.strip_prefix(out_dir).unwrap_or(f).display().to_string())
                .collect(),
            thumbs,
            data,
        });
    }
    Ok(reports)
}
