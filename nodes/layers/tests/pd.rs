//! Porter-Duff: SMALL-ALPHA (proptest against a naive search) and CLOSEST-PAINT (ground truth).
mod support;

use inkgraph_layers::closest_paint::explain_pixel;
use inkgraph_layers::pd::{over_pixel, small_alpha_pixel};
use inkgraph_layers::*;
use proptest::prelude::*;
use support::*;

/// Naive reference: is there a paint in the cube for this alpha? (direct per-channel check)
fn feasible(b: [f64; 3], a: [f64; 3], alpha: f64, tol: f64) -> bool {
    if alpha <= 0.0 {
        return (0..3).all(|c| (a[c] - b[c]).abs() <= tol);
    }
    (0..3).all(|c| {
        let p = b[c] + (a[c] - b[c]) / alpha;
        (-tol..=1.0 + tol).contains(&p)
    })
}

proptest! {
    #[test]
    fn small_alpha_is_smallest_feasible(b in prop::array::uniform3(0.0f64..=1.0),
                                        p in prop::array::uniform3(0.0f64..=1.0),
                                        alpha in 0.0f64..=1.0) {
        let a = [0, 1, 2].map(|c| alpha * p[c] + (1.0 - alpha) * b[c]);
        let l = small_alpha_pixel(b, a);
        // Its own answer is feasible and reproduces `after`.
        prop_assert!(l[3] >= 0.0 && l[3] <= 1.0);
        prop_assert!(l[3] <= alpha + 1e-9, "never above the generating alpha");
        let re = over_pixel(b, &l);
        for c in 0..3 { prop_assert!((re[c] - a[c]).abs() < 1e-9); }
        // Naive grid search: no grid alpha clearly below it admits a paint.
        let n = 2000;
        for k in 0..=n {
            let g = k as f64 / n as f64;
            if g < l[3] - 1e-6 {
                prop_assert!(!feasible(b, a, g, 1e-9), "alpha {} feasible below {}", g, l[3]);
            }
        }
    }

    #[test]
    fn closest_paint_pixel_reproduces_after_on_its_line(b in prop::array::uniform3(0.05f64..=0.95),
                                                      p in prop::array::uniform3(0.0f64..=1.0),
                                                      alpha in 0.05f64..=1.0) {
        let d2: f64 = (0..3).map(|c| (p[c] - b[c]).powi(2)).sum();
        prop_assume!(d2 > 1e-4);
        let a = [0, 1, 2].map(|c| alpha * p[c] + (1.0 - alpha) * b[c]);
        let v = explain_pixel(b, a, p, 0.0).expect("on-line pixel is explained");
        prop_assert!((v[3] - alpha).abs() < 1e-6);
        for c in 0..3 { prop_assert!((v[c] - p[c]).abs() < 1e-6); }
    }
}

#[test]
fn small_alpha_reconstructs_video_exactly() {
    let (w, h) = (48, 40);
    let strokes = random_pd_strokes(w, h, 6, 7);
    let frames = to_f32(&pd_video(&canvas(w, h), &strokes));
    let d = decompose_video(&frames, &Method::SmallAlpha(SmallAlphaParams::default())).unwrap();
    let last = composite_range(&d.stack, &frames[0], 0..d.stack.len()).unwrap();
    assert!(max_abs_diff(&last, &frames[frames.len() - 1]) < 1e-5);
}

fn single_stroke(w: usize, h: usize) -> PdStroke {
    PdStroke {
        mask: capsule(
            w,
            h,
            (10.0, 12.0),
            (w as f64 - 12.0, h as f64 - 10.0),
            7.0,
            3.0,
        ),
        paint: [0.85, 0.2, 0.35],
        alpha: 0.8,
    }
}

#[test]
fn closest_paint_on_8bit_stroke_recovers_paint_and_alpha() {
    let (w, h) = (64, 48);
    // Dark ink on a light, tinted paper: alpha's quantization error scales as
    // step / ‖P − B‖, so the stroke must contrast with the canvas for 0.5/255.
    let mut s = single_stroke(w, h);
    s.paint = [0.1, 0.15, 0.35];
    let frames = quantize8(&pd_video(&light_canvas(w, h), std::slice::from_ref(&s)));
    let (layer, rep) =
        closest_paint(&frames[0], &frames[1], &ClosestPaintParams::default()).unwrap();
    let p = rep.paints[0].paint;
    for c in 0..3 {
        assert!(
            (p[c] - s.paint[c]).abs() <= 1.0 / 255.0,
            "paint {p:?} vs {:?}",
            s.paint
        );
    }
    // Alpha mean error over the stroke's pixels.
    let (mut err, mut n) = (0.0, 0usize);
    for (i, &m) in s.mask.iter().enumerate() {
        if m > 0.0 {
            err += (layer.data[4 * i + 3] - s.alpha * m).abs();
            n += 1;
        }
    }
    let mean = err / n as f64;
    eprintln!("alpha mean error {:.3}/255, paint {:?}", mean * 255.0, p);
    assert!(
        mean <= 0.5 / 255.0,
        "alpha mean error {} /255",
        mean * 255.0
    );
    assert!(
        rep.fallback_fraction < 0.05,
        "fallback {}",
        rep.fallback_fraction
    );
    // Recomposite within quantization.
    let re = composite_over(&frames[0], &layer).unwrap();
    assert!(max_abs_diff(&re, &frames[1]) <= 0.5 / 255.0 + 1e-9);
}

#[test]
fn closest_paint_exact_data_is_exact_and_f32_agrees() {
    let (w, h) = (40, 32);
    let s = single_stroke(w, h);
    let frames = pd_video(&canvas(w, h), std::slice::from_ref(&s));
    let params = ClosestPaintParams {
        quantization_step: 0.0,
        ..Default::default()
    };
    let (l64, rep) = closest_paint(&frames[0], &frames[1], &params).unwrap();
    for c in 0..3 {
        assert!((rep.paints[0].paint[c] - s.paint[c]).abs() < 1e-9);
    }
    assert_eq!(rep.fallback_pixels, 0);
    let truth = s.layer(w, h);
    assert!(max_abs_diff(&l64, &truth) < 1e-9);
    let f32s = to_f32(&frames);
    let (l32, _) = closest_paint(&f32s[0], &f32s[1], &params).unwrap();
    assert!(max_abs_diff(&l32.map(f64::from), &truth) < 1e-4);
}

#[test]
fn closest_paint_two_paints_in_one_pair_uses_second_round() {
    let (w, h) = (64, 48);
    let a = PdStroke {
        mask: capsule(w, h, (5.0, 10.0), (58.0, 10.0), 5.0, 2.0),
        paint: [0.9, 0.1, 0.1],
        alpha: 0.9,
    };
    let b = PdStroke {
        mask: capsule(w, h, (5.0, 36.0), (58.0, 36.0), 5.0, 2.0),
        paint: [0.1, 0.2, 0.95],
        alpha: 0.9,
    };
    // Both strokes land between the same two frames: composite them together.
    let mut after = pd_video(&canvas(w, h), &[a.clone(), b.clone()])
        .pop()
        .unwrap();
    after = after.map(f64::from);
    let before = canvas(w, h);
    let params = ClosestPaintParams {
        quantization_step: 0.0,
        ..Default::default()
    };
    let (layer, rep) = closest_paint(&before, &after, &params).unwrap();
    assert!(rep.changed_pixels > 0);
    // Whatever the split, recompositing is exact and the report adds up.
    let re = composite_over(&before, &layer).unwrap();
    assert!(max_abs_diff(&re, &after) < 1e-9);
    let explained: usize = rep.paints.iter().map(|p| p.explained).sum();
    assert_eq!(explained + rep.fallback_pixels, rep.changed_pixels);
    // The first paint cannot explain both strokes, so a second round runs over
    // what it left. (Measured: with two strokes of equal size the first paint
    // is a blend of both, and the second, over the rest, is a blend again that
    // explains few pixels; the fallback takes the rest. CLOSEST-PAINT assumes
    // one paint per frame pair, Tan et al. 2015 §4.)
    assert_eq!(rep.paints.len(), 2, "{rep:?}");
    assert!(
        rep.paints[0].explained > 0 && rep.paints[0].explained < rep.changed_pixels,
        "{rep:?}"
    );
    // Truth: nothing changes outside the two strokes, and every changed pixel is in one.
    let in_stroke = |i: usize| a.mask[i] > 0.0 || b.mask[i] > 0.0;
    let changed = (0..w * h).filter(|&i| in_stroke(i)).count();
    assert_eq!(rep.changed_pixels, changed);
}

#[test]
fn closest_paint_degenerate_system_falls_back_to_small_alpha() {
    // Uniform background: every change has the same direction, the 3x3 system is singular.
    let (w, h) = (32, 24);
    let s = single_stroke(w, h);
    let frames = pd_video(
        &flat_canvas(w, h, [0.5, 0.5, 0.5]),
        std::slice::from_ref(&s),
    );
    let (layer, rep) =
        closest_paint(&frames[0], &frames[1], &ClosestPaintParams::default()).unwrap();
    assert!(rep.paints.is_empty());
    assert_eq!(rep.fallback_pixels, rep.changed_pixels);
    assert_eq!(rep.fallback_fraction, 1.0);
    let sa = small_alpha(&frames[0], &frames[1], &SmallAlphaParams::default()).unwrap();
    assert_eq!(layer, sa);
}

#[test]
fn decomposition_is_thread_count_invariant() {
    let (w, h) = (50, 41);
    let frames = to_f32(&quantize8(&pd_video(
        &canvas(w, h),
        &random_pd_strokes(w, h, 5, 3),
    )));
    let run = |threads: usize, m: &Method| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| decompose_video(&frames, m).unwrap())
    };
    for m in [
        Method::ClosestPaint(ClosestPaintParams::default()),
        Method::SmallAlpha(SmallAlphaParams::default()),
        Method::KubelkaMunk,
        Method::KubelkaMunkMix(KmMixParams::default()),
    ] {
        let (a, b) = (run(1, &m), run(3, &m));
        assert_eq!(a.stack.to_bytes(), b.stack.to_bytes(), "{m:?}");
        assert_eq!(a.reports, b.reports);
    }
}

#[test]
fn errors_name_the_frame_and_input() {
    let (w, h) = (8, 6);
    let mut frames = to_f32(&pd_video(&canvas(w, h), &random_pd_strokes(w, h, 4, 1)));
    frames[3].data[5] = f32::NAN;
    let e = decompose_video(&frames, &Method::KubelkaMunk)
        .unwrap_err()
        .to_string();
    assert!(e.contains("frame 3"), "{e}");
    assert!(e.contains("non-finite"), "{e}");
    let mut frames = to_f32(&pd_video(&canvas(w, h), &random_pd_strokes(w, h, 4, 1)));
    frames[2] = filled_raster(w + 1, h, &[0.5; 3]).unwrap();
    let e = decompose_video(&frames, &Method::SmallAlpha(Default::default()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("frame 2"), "{e}");
    frames[2] = filled_raster(w, h, &[1.5, 0.0, 0.0]).unwrap();
    let e = decompose_video(&frames, &Method::KubelkaMunk)
        .unwrap_err()
        .to_string();
    assert!(e.contains("frame 2") && e.contains("outside"), "{e}");
    assert!(decompose_video(&frames[..1], &Method::KubelkaMunk).is_err());
    // A layer or frame with the wrong channel count names the input (and the frame).
    let rgb = filled_raster(4, 4, &[0.5f32; 3]).unwrap();
    let e = composite_over(&rgb, &rgb).unwrap_err();
    assert!(
        matches!(e, LayersError::Channels { ref input, expected: 4, found: 3 } if input == "layer"),
        "{e}"
    );
    let mut frames = to_f32(&pd_video(&canvas(w, h), &random_pd_strokes(w, h, 4, 1)));
    frames[2] = filled_raster(w, h, &[0.5; 4]).unwrap();
    let e = decompose_video(&frames, &Method::KubelkaMunk)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("frame 2") && e.contains("4 channel(s), expected 3"),
        "{e}"
    );
    assert!(raster_from_vec::<f32>("x", 0, 3, 3, vec![]).is_err());
    assert!(raster_from_vec("x", 2, 3, 3, vec![0.0; 17]).is_err());
    let b = filled_raster(4, 4, &[0.5; 3]).unwrap();
    let a = filled_raster(4, 5, &[0.5; 3]).unwrap();
    let e = small_alpha(&b, &a, &SmallAlphaParams::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("after") && e.contains("before"), "{e}");
    let bad = ClosestPaintParams {
        quantization_step: f64::NAN,
        ..Default::default()
    };
    let e = closest_paint(&b, &b, &bad).unwrap_err().to_string();
    assert!(e.contains("quantization_step"), "{e}");
}
