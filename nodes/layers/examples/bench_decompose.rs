//! Decomposition throughput at 500×500 (frame pairs per second), on a 2-thread rayon pool by
//! default, for SMALL-ALPHA, CLOSEST-PAINT, Kubelka-Munk layering and mixing, plus the full
//! CLOSEST-PAINT + RLE store path.
//!
//! `cargo run --release -p inkgraph-layers --example bench_decompose [threads] [size] [runs]`
#[path = "../tests/support/mod.rs"]
mod support;

use std::time::Instant;

use inkgraph_layers::*;

/// CPU time (ns) used so far by all threads of this process (Linux schedstat), so the
/// figures stay meaningful on a loaded machine.
fn cpu_ns() -> u64 {
    let mut total = 0;
    if let Ok(dir) = std::fs::read_dir("/proc/self/task") {
        for e in dir.flatten() {
            if let Ok(s) = std::fs::read_to_string(e.path().join("schedstat")) {
                total += s
                    .split_whitespace()
                    .next()
                    .and_then(|v| v.parse::<u64>().ok())
                    .unwrap_or(0);
            }
        }
    }
    total
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let threads: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(2);
    let size: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(500);
    let runs: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(7);
    let pairs = 24;
    let (w, h) = (size, size);
    let strokes = support::random_pd_strokes(w, h, pairs, 42);
    let frames: Vec<Raster> = support::to_f32(&support::quantize8(&support::pd_video(
        &support::canvas(w, h),
        &strokes,
    )));
    let changed: f64 = frames
        .windows(2)
        .map(|p| {
            p[0].data
                .chunks(3)
                .zip(p[1].data.chunks(3))
                .filter(|(a, b)| a != b)
                .count() as f64
        })
        .sum::<f64>()
        / (pairs * w * h) as f64;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    println!(
        "bench_decompose: {w}x{h}, {pairs} frame pairs, {:.1}% pixels changed per pair, {threads} threads, median of {runs} runs",
        100.0 * changed
    );
    let mut pd = filled_raster(w, h, &[0.0; 4]).unwrap();
    let mut km = filled_raster(w, h, &[0.0; 6]).unwrap();
    let report = |name: &str, f: &mut (dyn FnMut() + Send)| {
        pool.install(&mut *f); // warm-up
        let (times, cpus): (Vec<f64>, Vec<f64>) = (0..runs)
            .map(|_| {
                let (t, c) = (Instant::now(), cpu_ns());
                pool.install(&mut *f);
                (t.elapsed().as_secs_f64(), (cpu_ns() - c) as f64 * 1e-9)
            })
            .unzip();
        let (m, c) = (median(times), median(cpus));
        println!(
            "{name:<34} wall {:7.1} pairs/s ({:.3} ms/pair) | CPU {:.3} ms/pair -> {:7.1} pairs/s on {threads} free cores",
            pairs as f64 / m,
            1e3 * m / pairs as f64,
            1e3 * c / pairs as f64,
            pairs as f64 * threads as f64 / c
        );
    };
    let sa = SmallAlphaParams::default();
    report("SMALL-ALPHA", &mut || {
        for p in frames.windows(2) {
            small_alpha_into(&p[0], &p[1], &sa, &mut pd).unwrap();
        }
    });
    let cp = ClosestPaintParams::default();
    let mut fallback = 0.0;
    report("CLOSEST-PAINT", &mut || {
        fallback = 0.0;
        for p in frames.windows(2) {
            fallback += closest_paint_into(&p[0], &p[1], &cp, &mut pd)
                .unwrap()
                .fallback_fraction;
        }
    });
    report("Kubelka-Munk layering (max T)", &mut || {
        for p in frames.windows(2) {
            km_decompose_into(&p[0], &p[1], &mut km).unwrap();
        }
    });
    let mp = KmMixParams::default();
    let mut mix = filled_raster(frames[0].width, frames[0].height, &[0.0; 6]).unwrap();
    report("Kubelka-Munk mixing (App. C)", &mut || {
        let mut st = KmMixState::from_first_frame(&frames[0]).unwrap();
        for f in &frames[1..] {
            st.push(f, &mp, &mut mix).unwrap();
        }
    });
    let mut bytes = (0, 0);
    report("CLOSEST-PAINT + RLE store (video)", &mut || {
        let d = decompose_video(&frames, &Method::ClosestPaint(cp)).unwrap();
        bytes = (d.stack.stored_bytes(), d.stack.dense_bytes());
    });
    let d = decompose_video(&frames, &Method::ClosestPaint(cp)).unwrap();
    report("composite all layers (replay)", &mut || {
        let _ = composite_range(&d.stack, &frames[0], 0..d.stack.len()).unwrap();
    });
    println!(
        "CLOSEST-PAINT mean fallback fraction {:.4}; store {} bytes vs dense {} bytes ({:.1}%)",
        fallback / pairs as f64,
        bytes.0,
        bytes.1,
        100.0 * bytes.0 as f64 / bytes.1 as f64
    );
}
