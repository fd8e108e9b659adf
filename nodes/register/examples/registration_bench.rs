//! Times the quadratic registration of one 256² frame and the ARAP registration of one
//! 512² frame (medians of several runs).
//!
//! `cargo run --release -p inkgraph-register --example registration_bench -- [RUNS]`

use inkgraph_register::arap::{self, ArapParams};
use inkgraph_register::quadratic::{self, QuadraticParams};
use inkgraph_register::synthetic::*;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(7);
    println!("threads: {}", rayon::current_num_threads());
    let q = quadratic_case(50);
    let mut t = Vec::new();
    for _ in 0..runs {
        let s = Instant::now();
        let r = quadratic::register(
            &q.source,
            &q.mask,
            &q.target,
            &QuadraticParams::default(),
            &[],
        )
        .unwrap();
        t.push(s.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(r);
    }
    println!(
        "quadratic 256x256: median {:.1} ms over {runs} runs ({:?})",
        median(t.clone()),
        t.iter()
            .map(|v| (v * 10.0).round() / 10.0)
            .collect::<Vec<_>>()
    );
    let a = arap_case(51, 512);
    let mut t = Vec::new();
    for _ in 0..runs {
        let s = Instant::now();
        let r = arap::register(&a.source, &a.mask, &a.target, &ArapParams::default(), &[]).unwrap();
        t.push(s.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(r);
    }
    println!(
        "ARAP 512x512: median {:.1} ms over {runs} runs ({:?})",
        median(t.clone()),
        t.iter()
            .map(|v| (v * 10.0).round() / 10.0)
            .collect::<Vec<_>>()
    );
}
