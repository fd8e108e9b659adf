//! `inkgraph bench`: engine overhead, cached re-run and parallel speedup.
//! Timings are medians of repeated runs; the machine is noisy, so ratios
//! against a baseline run side by side are what to compare.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use inkgraph_graph::doc::DocLimits;
use inkgraph_graph::plan::{Plan, PlanCtx};
use inkgraph_graph::session;
use inkgraph_graph::store::Store;
use inkgraph_graph::{Engine, PortIx, PortRef, Registry, RunOptions};

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum Which {
    Engine,
    Rerun,
    Parallel,
    All,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Which benchmark.
    #[arg(value_enum, default_value = "all")]
    pub which: Which,
    /// Repetitions (the median is reported).
    #[arg(long, default_value_t = 7)]
    pub reps: usize,
    /// Nodes in the engine-overhead graph.
    #[arg(long, default_value_t = 1000)]
    pub nodes: usize,
    /// Graph for the cached re-run benchmark.
    #[arg(long, default_value = "graphs/demo.ron")]
    pub graph: PathBuf,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn load_plan(reg: &Registry, path: &Path, store: &Store) -> Result<Plan> {
    let l = session::load(path, &[], DocLimits::default())
        .map_err(|e| anyhow::anyhow!("{}", e.render(false)))?;
    let v = session::variants(&l, reg, &DocLimits::default())
        .map_err(|d| anyhow::anyhow!("{}", d.render(&l.sources, false)))?;
    Plan::new(
        v.into_iter().next().unwrap().graph,
        PlanCtx::default(),
        store,
    )
    .map_err(anyhow::Error::new)
}

pub fn bench(reg: &Registry, a: BenchArgs) -> Result<i32> {
    let tmp = tempdir()?;
    if matches!(a.which, Which::Engine | Which::All) {
        engine_overhead(reg, &a, &tmp)?;
    }
    if matches!(a.which, Which::Parallel | Which::All) {
        parallel(reg, &a, &tmp)?;
    }
    if matches!(a.which, Which::Rerun | Which::All) {
        rerun(&a, &tmp)?;
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(0)
}

fn tempdir() -> Result<PathBuf> {
    let p = std::env::temp_dir().join(format!("inkgraph-bench-{}", std::process::id()));
    std::fs::create_dir_all(&p)?;
    Ok(p)
}

/// 1000 trivial nodes: a binary-tree-ish chain of `math.add`, one output.
fn engine_overhead(reg: &Registry, a: &BenchArgs, tmp: &Path) -> Result<()> {
    let n = a.nodes.max(2);
    let mut text = String::from("Graph(version: 1, nodes: {\n  \"n0\": Node(op: \"math.constant\", params: (value: 1.0)),\n");
    for i in 1..n {
        let j = (i - 1) / 2;
        text.push_str(&format!("  \"n{i}\": Node(op: \"math.add\", params: (offset: {i}.0), inputs: (values: [\"n{j}\", \"n{}\"])),\n", i - 1));
    }
    text.push_str(&format!("}}, outputs: {{ \"sum\": \"n{}\" }})\n", n - 1));
    let path = tmp.join("engine.ron");
    std::fs::write(&path, text)?;
    let (mut plan_t, mut exec_mem, mut exec_disk, mut warm_disk) = (vec![], vec![], vec![], vec![]);
    for r in 0..a.reps {
        let mem = Arc::new(Store::in_memory(64 << 20));
        let t = Instant::now();
        let plan = load_plan(reg, &path, &mem)?;
        plan_t.push(t.elapsed().as_secs_f64());
        let e = Engine::new(Arc::new(reg.clone()), mem);
        let t = Instant::now();
        let out = e.run(
            &plan,
            &RunOptions {
                threads: 1,
                ..Default::default()
            },
        );
        exec_mem.push(t.elapsed().as_secs_f64());
        if !out.ok {
            bail!("engine bench graph failed");
        }
        let disk = Arc::new(Store::open(
            &tmp.join(format!("engine-cache-{r}")),
            64 << 20,
        )?);
        let e = Engine::new(Arc::new(reg.clone()), disk.clone());
        let t = Instant::now();
        e.run(
            &plan,
            &RunOptions {
                threads: 1,
                ..Default::default()
            },
        );
        exec_disk.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        e.run(
            &plan,
            &RunOptions {
                threads: 1,
                ..Default::default()
            },
        );
        warm_disk.push(t.elapsed().as_secs_f64());
    }
    let us = |v: Vec<f64>| median(v) * 1e6 / n as f64;
    println!(
        "engine overhead, {n} trivial nodes, median of {} (target < 20 µs/node):",
        a.reps
    );
    println!("  load + validate + plan keys   {:8.2} µs/node", us(plan_t));
    println!(
        "  execute, memory store         {:8.2} µs/node",
        us(exec_mem)
    );
    println!("  execute, disk store (fsync)   {:8.2} µs/node   (storage cost: 1 blob + 2 records per node)", us(exec_disk));
    println!(
        "  re-run, disk store, all hits  {:8.2} µs/node",
        us(warm_disk)
    );
    Ok(())
}

/// A frame-parallel node at 1 and 2 threads.
fn parallel(reg: &Registry, a: &BenchArgs, tmp: &Path) -> Result<()> {
    let path = tmp.join("parallel.ron");
    std::fs::write(
        &path,
        r#"Graph(version: 1, nodes: {
  "gen": Node(op: "gen.frames", params: (width: 192, height: 192, frames: 48, noise: 0.05)),
  "median": Node(op: "frames.median", params: (radius: 2), inputs: (frames: "gen.frames")),
}, outputs: { "frames": "median.frames" })"#,
    )?;
    let mem = Arc::new(Store::in_memory(1 << 30));
    let plan = load_plan(reg, &path, &mem)?;
    let e = Engine::new(Arc::new(reg.clone()), mem);
    let m = plan.index_of("median").unwrap();
    let first = e.run(
        &plan,
        &RunOptions {
            threads: 2,
            ..Default::default()
        },
    );
    let reference = first.port_ids[&PortRef::new(m, PortIx::new(0))];
    let mut times = [vec![], vec![]];
    for _ in 0..a.reps {
        for (k, threads) in [1usize, 2].iter().enumerate() {
            let t = Instant::now();
            let out = e.run(
                &plan,
                &RunOptions {
                    threads: *threads,
                    force: vec![m],
                    ..Default::default()
                },
            );
            times[k].push(t.elapsed().as_secs_f64());
            if out.port_ids[&PortRef::new(m, PortIx::new(0))] != reference {
                bail!("frames.median output differs at {threads} threads");
            }
        }
    }
    let (t1, t2) = (median(times[0].clone()), median(times[1].clone()));
    println!("parallel speedup, frames.median r=2 on 48 frames 192x192, median of {} (target >= 1.8x on 2 cores):", a.reps);
    println!(
        "  1 thread {:.1} ms, 2 threads {:.1} ms, speedup {:.2}x; output bytes identical",
        t1 * 1e3,
        t2 * 1e3,
        t1 / t2
    );
    Ok(())
}

/// The demo against a warm cache, as a whole process, minus process start.
fn rerun(a: &BenchArgs, tmp: &Path) -> Result<()> {
    let exe = std::env::current_exe()?;
    let cache = tmp.join("rerun-cache");
    let out = tmp.join("rerun-out");
    let run = |args: &[&str]| -> Result<f64> {
        let t = Instant::now();
        let s = Command::new(&exe)
            .args(args)
            .output()
            .context("spawning inkgraph")?;
        if !s.status.success() {
            bail!("{:?} failed: {}", args, String::from_utf8_lossy(&s.stderr));
        }
        Ok(t.elapsed().as_secs_f64())
    };
    let g = a.graph.to_string_lossy().to_string();
    let (c, o) = (
        cache.to_string_lossy().to_string(),
        out.to_string_lossy().to_string(),
    );
    let cold = run(&["run", &g, "--cache-dir", &c, "--out", &o, "-q"])?;
    let (mut warm, mut base) = (vec![], vec![]);
    for _ in 0..a.reps {
        base.push(run(&["nodes", "list"])?);
        warm.push(run(&["run", &g, "--cache-dir", &c, "--out", &o, "-q"])?);
    }
    let (w, b) = (median(warm), median(base));
    println!(
        "cached re-run of {g}, median of {} (target < 100 ms beyond process start):",
        a.reps
    );
    println!("  cold run {:.0} ms; warm run {:.1} ms; process start (`inkgraph nodes list`) {:.1} ms; beyond start {:.1} ms", cold * 1e3, w * 1e3, b * 1e3, (w - b) * 1e3);
    Ok(())
}
