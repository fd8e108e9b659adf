//! Times the quadratic registration of one 256² frame and the ARAP registration of one
//! 512² frame (medians of several runs, and the CPU time per run over all threads).
//!
//! `cargo run --release -p inkgraph-register --example registration_bench -- [RUNS] [quadratic|arap]`

use inkgraph_register::arap::{self, ArapParams};
use inkgraph_register::quadratic::{self, QuadraticParams};
use inkgraph_register::synthetic::*;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// CPU seconds of this process (user + system, all threads), from `/proc/self/stat`
/// (Linux; 0 elsewhere).
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = rest
        .split_whitespace()
        .filter_map(|v| v.parse().ok())
        .collect();
    f.get(10)
        .zip(f.get(11))
        .map_or(0.0, |(u, s)| (u + s) / 100.0)
}

/// Runs `f` `runs` times; prints the median wall time, the runs and the CPU per run.
fn time<T>(label: &str, runs: usize, mut f: impl FnMut() -> T) {
    let mut t = Vec::new();
    let cpu0 = cpu_seconds();
    for _ in 0..runs {
        let s = Instant::now();
        std::hint::black_box(f());
        t.push(s.elapsed().as_secs_f64() * 1e3);
    }
    let cpu = (cpu_seconds() - cpu0) * 1e3 / runs as f64;
    let all: Vec<f64> = t.iter().map(|v| (v * 10.0).round() / 10.0).collect();
    println!(
        "{label}: median {:.1} ms over {runs} runs (CPU {cpu:.0} ms/run) {all:?}",
        median(t)
    );
}

fn main() {
    let mut args = std::env::args().skip(1);
    let runs: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(7);
    let which = args.next().unwrap_or_default();
    println!("threads: {}", rayon::current_num_threads());
    if which != "arap" {
        let q = quadratic_case(50);
        let p = QuadraticParams::default();
        time("quadratic 256x256", runs, || {
            quadratic::register(&q.source, &q.mask, &q.target, &p, &[]).unwrap()
        });
    }
    if which != "quadratic" {
        let a = arap_case(51, 512);
        let p = ArapParams::default();
        time("ARAP 512x512", runs, || {
            arap::register(&a.source, &a.mask, &a.target, &p, &[]).unwrap()
        });
    }
}
