//! Ground truth for the quadratic registration (rigid bodies §5.1): a pencil square outline
//! at 256², redrawn under a known quadratic with squash and stretch up to ±40 %, bend and
//! twist. Parameters were set on seeds 1–3; the assertions run on seeds 10–15.

use inkgraph_raster::Raster;
use inkgraph_register::quadratic::{self, NewtonOptions, Quadratic, QuadraticParams};
use inkgraph_register::synthetic::*;
use inkgraph_register::RegisterError;

fn outline_rms(d: &Quadratic, truth: &Quadratic, outline: &[P]) -> f64 {
    let s: f64 = outline
        .iter()
        .map(|&p| {
            let (a, b) = (d.apply(p), truth.apply(p));
            (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
        })
        .sum();
    (s / outline.len() as f64).sqrt()
}

/// Per-seed errors of the registered `D`: outline RMS (px), relative Frobenius error in
/// the shape frame, the same in pixel coordinates, and the worst `D⁻¹ ∘ D` (px) over the
/// shape.
fn errors(seed: u64) -> (f64, f64, f64, f64) {
    let k = quadratic_case(seed);
    let params = QuadraticParams::default();
    let reg = quadratic::register(&k.source, &k.mask, &k.target, &params, &[]).unwrap();
    let rms = outline_rms(&reg.d, &k.truth, &k.outline);
    // In pixel coordinates the relative Frobenius norm depends on where the origin is (t
    // absorbs A·c), so the 2 % target is checked in the shape's frame (centre, half-side).
    let rel_px = reg.d.relative_error(&k.truth);
    let rel = reg
        .d
        .in_frame(k.c, k.r)
        .relative_error(&k.truth.in_frame(k.c, k.r));
    let mut inv: f64 = 0.0;
    for y in (0..256).step_by(3) {
        for x in (0..256).step_by(3) {
            if k.mask.get(x, y, 0) > 0.5 {
                let p = [x as f64, y as f64];
                let back = reg
                    .d
                    .inverse_point(reg.d.apply(p), NewtonOptions::default())
                    .expect("converges on the shape");
                inv = inv.max((back[0] - p[0]).hypot(back[1] - p[1]));
            }
        }
    }
    eprintln!(
        "seed {seed}: outline RMS {rms:.3} px, D rel. Frobenius {rel:.4} (shape frame; pixel frame {rel_px:.4}), D⁻¹∘D {inv:.2e} px"
    );
    (rms, rel, rel_px, inv)
}

#[test]
fn inverse_undoes_registered_deformations() {
    for seed in [10, 12, 14] {
        let (.., inv) = errors(seed);
        assert!(inv <= 0.05, "seed {seed}: D⁻¹∘D error {inv} px");
    }
}

/// The accuracy target, outline RMS ≤ 0.5 px and D within 2 %, on seeds 10–15.
/// Measured (release, with the direct refinement): 0.06–0.21 px, 0.23–0.71 %. The push/fit
/// loop alone (`direct: 0`, the paper's form) missed on seed 11 (0.61 px, 2.1 %): on an
/// outline only the pencil grain locates the tangential modes (q₁₁x² against t on a
/// square), and block matching converges slowly there.
#[test]
fn recovers_known_quadratics_of_a_pencil_square() {
    let failures: Vec<u64> = (10..16)
        .filter(|&seed| {
            let (rms, rel, _, inv) = errors(seed);
            !(rms <= 0.5 && rel <= 0.02 && inv <= 0.05)
        })
        .collect();
    assert!(failures.is_empty(), "seeds over target: {failures:?}");
}

#[test]
fn same_bytes_at_any_thread_count() {
    let k = quadratic_case(11);
    let run = |n| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap();
        pool.install(|| {
            quadratic::register(
                &k.source,
                &k.mask,
                &k.target,
                &QuadraticParams::default(),
                &[],
            )
            .unwrap()
        })
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a, b);
}

#[test]
fn bad_input_is_refused_naming_the_argument() {
    let k = quadratic_case(1);
    let p = QuadraticParams::default();
    let small = Raster::filled(100, 100, &[1.0]);
    let e = quadratic::register(&k.source, &k.mask, &small, &p, &[]).unwrap_err();
    assert!(e.to_string().contains("target"), "{e}");
    let e =
        quadratic::register(&k.source, &Raster::new(256, 256, 1), &k.target, &p, &[]).unwrap_err();
    assert_eq!(
        e,
        RegisterError::EmptyMask {
            input: "mask".into()
        }
    );
    let big = QuadraticParams { spacing: 200, ..p };
    let e = quadratic::register(&k.source, &k.mask, &k.target, &big, &[]).unwrap_err();
    assert!(matches!(e, RegisterError::LatticeSpacing { .. }), "{e}");
    assert!(e.to_string().starts_with("spacing:"));
    // A blank source has nothing to push.
    let blank = Raster::filled(256, 256, &[1.0]);
    let e = quadratic::register(&blank, &k.mask, &k.target, &p, &[]).unwrap_err();
    assert!(matches!(e, RegisterError::QuadraticFit { .. }), "{e}");
}

/// Regression: with the affine start alone, Newton reached a second preimage beyond the
/// fold for some shape pixels (seed 11's registered D gave D⁻¹∘D = 654 px). The inverse
/// must return the orientation-keeping root on the shape.
#[test]
fn newton_inverse_returns_the_root_on_the_shape() {
    for seed in [11, 14] {
        let k = quadratic_case(seed);
        let mut worst: f64 = 0.0;
        for y in (0..256).step_by(2) {
            for x in (0..256).step_by(2) {
                if k.mask.get(x, y, 0) > 0.5 {
                    let p = [x as f64, y as f64];
                    let q = k.truth.apply(p);
                    let back = k
                        .truth
                        .inverse_point(q, NewtonOptions::default())
                        .expect("converges");
                    worst = worst.max((back[0] - p[0]).hypot(back[1] - p[1]));
                }
            }
        }
        assert!(worst <= 1e-6, "seed {seed}: D⁻¹∘D {worst} px");
    }
}
