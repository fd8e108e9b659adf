//! Accuracy of the quadratic and layered ARAP registrations on generated cases with known
//! warps, per seed (the ground-truth tests assert on some of these seeds; this prints
//! any range, e.g. the tuning seeds, and lets an option be compared against the paper's
//! form).
//!
//! ```text
//! cargo run --release -p inkgraph-register --example registration_accuracy -- quadratic FIRST LAST [DIRECT] [ITERATIONS]
//! cargo run --release -p inkgraph-register --example registration_accuracy -- layered FIRST LAST [OCCLUSION: 0|1]
//! ```

use inkgraph_raster::Raster;
use inkgraph_register::arap::{self, ArapParams, Layer, RegisteredLattice};
use inkgraph_register::quadratic::{self, QuadraticParams};
use inkgraph_register::synthetic::*;

fn quadratic_errors(seed: u64, params: &QuadraticParams) -> (f64, f64) {
    let k = quadratic_case(seed);
    let reg = quadratic::register(&k.source, &k.mask, &k.target, params, &[]).unwrap();
    let s: f64 = k
        .outline
        .iter()
        .map(|&p| {
            let (a, b) = (reg.d.apply(p), k.truth.apply(p));
            (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
        })
        .sum();
    let rms = (s / k.outline.len() as f64).sqrt();
    let rel = reg
        .d
        .in_frame(k.c, k.r)
        .relative_error(&k.truth.in_frame(k.c, k.r));
    (rms, rel)
}

/// Mean error of the control points (inside `region` if given).
fn mean_error(reg: &RegisteredLattice, region: Option<&Raster>, truth: impl Fn(P) -> P) -> f64 {
    let (mut s, mut n) = (0.0, 0);
    for (&p, q) in reg.lattice.rest.iter().zip(&reg.deformed) {
        let (x, y) = (p[0].round() as isize, p[1].round() as isize);
        let keep = region.is_none_or(|r| {
            x >= 0
                && y >= 0
                && (x as usize) < r.width
                && (y as usize) < r.height
                && r.get(x as usize, y as usize, 0) > 0.5
        });
        if keep {
            let t = truth(p);
            s += (q[0] - t[0]).hypot(q[1] - t[1]);
            n += 1;
        }
    }
    s / n.max(1) as f64
}

fn layered(seed: u64, params: &ArapParams) -> (f64, f64, f64) {
    let k = layered_case(seed);
    let layers = [
        Layer {
            source: &k.back,
            mask: &k.back_mask,
            target: &k.target,
        },
        Layer {
            source: &k.front,
            mask: &k.front_mask,
            target: &k.target,
        },
    ];
    let reg = arap::register_layered(&layers, &[], params, &[]).unwrap();
    (
        mean_error(&reg[0], None, |p| k.fb.apply(p)),
        mean_error(&reg[1], None, |p| k.ff.apply(p)),
        mean_error(&reg[0], Some(&k.front_mask), |p| k.fb.apply(p)),
    )
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize, d: u64| a.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (first, last) = (num(1, 1), num(2, 9));
    match a.first().map(String::as_str) {
        Some("layered") => {
            let params = ArapParams {
                occlusion: num(3, 1) != 0,
                ..ArapParams::default()
            };
            for seed in first..=last {
                let (b, f, hidden) = layered(seed, &params);
                println!("seed {seed}: back {b:.3} px, front {f:.3} px, back under the front {hidden:.3} px");
            }
        }
        _ => {
            let d = QuadraticParams::default();
            let params = QuadraticParams {
                direct: num(3, d.direct as u64) as usize,
                push: arap::PushParams {
                    iterations: num(4, d.push.iterations as u64) as usize,
                    ..d.push
                },
                ..d
            };
            for seed in first..=last {
                let (rms, rel) = quadratic_errors(seed, &params);
                println!(
                    "seed {seed}: outline RMS {rms:.3} px, D {:.2} %",
                    100.0 * rel
                );
            }
        }
    }
}
