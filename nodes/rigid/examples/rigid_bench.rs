//! Benchmarks of the workloads (release, medians):
//! `cargo run --release -p inkgraph-rigid --example rigid_bench -- [RUNS]`.
//! - precompute: register 10 exemplar frames (the ball database's first impact);
//! - synthesize a 100-frame target (the held-out ball) from the analysed database,
//!   without stroke transfer, D + R and D only;
//! - re-run after adding one drawn frame: that frame's registration plus the synthesis
//!   (the other frames' registrations are memoized by `rigid.analyse`).

use std::time::Instant;

use inkgraph_rigid::analysis::{analyse, Analysed, AnalysisParams};
use inkgraph_rigid::style::{draw_all, Style};
use inkgraph_rigid::synth::{synthesize, Database, SynthParams};
use inkgraph_rigid::{presets, simulate, EventOptions, Trajectory};
use rayon::prelude::*;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let size = [256, 256];
    let style = Style::default();
    let opts = EventOptions::default();
    let sources: Vec<Trajectory> = presets::ball_database()
        .iter()
        .map(|s| simulate(s, &opts).unwrap())
        .collect();
    let drawn: Vec<_> = sources
        .iter()
        .enumerate()
        .flat_map(|(i, t)| draw_all(t, i, &style, size))
        .collect();
    let p = AnalysisParams::default();
    let ten: Vec<_> = drawn
        .iter()
        .filter(|d| d.source == 0 && (12..22).contains(&d.frame))
        .collect();
    let mut pre = Vec::new();
    for _ in 0..runs {
        let t0 = Instant::now();
        let _: Vec<Analysed> = ten
            .par_iter()
            .map(|d| analyse(&sources[0], d, &p).unwrap())
            .collect();
        pre.push(t0.elapsed().as_secs_f64());
    }
    let analysed: Vec<Analysed> = drawn
        .par_iter()
        .map(|d| analyse(&sources[d.source], d, &p).unwrap())
        .collect();
    let target = simulate(&presets::held_out_ball(100), &opts).unwrap();
    let db = Database {
        sources: &sources,
        drawn: &drawn,
        analysed: &analysed,
    };
    let (mut dr, mut donly, mut one) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..runs {
        let t0 = Instant::now();
        synthesize(&target, &db, size, &SynthParams::default()).unwrap();
        dr.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        synthesize(
            &target,
            &db,
            size,
            &SynthParams {
                residual: false,
                ..SynthParams::default()
            },
        )
        .unwrap();
        donly.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        analyse(&sources[1], &drawn[drawn.len() / 2], &p).unwrap();
        synthesize(&target, &db, size, &SynthParams::default()).unwrap();
        one.push(t0.elapsed().as_secs_f64());
    }
    println!("threads {}", rayon::current_num_threads());
    println!(
        "precompute 10 exemplar frames: median {:.3} s  runs {pre:.3?}",
        median(pre.clone())
    );
    println!(
        "synthesize 100 frames, D + R: median {:.2} s  runs {dr:.2?}",
        median(dr.clone())
    );
    println!(
        "synthesize 100 frames, D only: median {:.2} s  runs {donly:.2?}",
        median(donly.clone())
    );
    println!("re-run after one drawn frame (1 registration + D + R synthesis): median {:.2} s  runs {one:.2?}", median(one.clone()));
}
