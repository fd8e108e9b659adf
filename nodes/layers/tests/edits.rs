//! Each edit against ground truth: the generator re-run with the edit applied to its strokes.
mod support;

use inkgraph_layers::edits::{gradient_colour, rotate_hue};
use inkgraph_layers::*;
use support::*;

const W: usize = 48;
const H: usize = 36;
const TOL: f64 = 2e-4;

fn strokes() -> Vec<PdStroke> {
    let (w, h) = (W, H);
    vec![
        PdStroke {
            mask: capsule(w, h, (4.0, 6.0), (44.0, 8.0), 5.0, 2.0),
            paint: [0.9, 0.2, 0.1],
            alpha: 0.9,
        },
        PdStroke {
            mask: capsule(w, h, (10.0, 2.0), (14.0, 33.0), 4.0, 2.0),
            paint: [0.1, 0.7, 0.2],
            alpha: 0.7,
        },
        PdStroke {
            mask: capsule(w, h, (3.0, 30.0), (45.0, 20.0), 4.0, 1.5),
            paint: [0.2, 0.3, 0.9],
            alpha: 0.8,
        },
        PdStroke {
            mask: capsule(w, h, (30.0, 3.0), (34.0, 33.0), 3.0, 1.0),
            paint: [0.95, 0.9, 0.2],
            alpha: 0.6,
        },
        PdStroke {
            mask: capsule(w, h, (6.0, 18.0), (40.0, 18.0), 3.0, 1.0),
            paint: [0.6, 0.1, 0.7],
            alpha: 1.0,
        },
    ]
}

/// Decomposes the generated video exactly (CLOSEST-PAINT without quantization).
fn decomposed() -> (Vec<Raster>, LayerStack) {
    let frames = to_f32(&pd_video(&canvas(W, H), &strokes()));
    let p = ClosestPaintParams {
        quantization_step: 0.0,
        ..Default::default()
    };
    let d = decompose_video(&frames, &Method::ClosestPaint(p)).unwrap();
    for r in &d.reports {
        assert_eq!(r.fallback_pixels, 0);
    }
    (frames, d.stack)
}

fn replay(stack: &LayerStack, base: &Raster) -> Raster {
    composite_range(stack, base, 0..stack.len()).unwrap()
}

fn truth(s: &[PdStroke]) -> Raster {
    pd_video(&canvas(W, H), s).pop().unwrap().map(|v| v as f32)
}

#[test]
fn recolor_time_range_matches_regenerated_video() {
    let (frames, mut st) = decomposed();
    let n = recolor(&mut st, TimeRange::new(1.0, 3.0), [0.3, 0.8, 0.9], None).unwrap();
    assert_eq!(n, 2);
    let mut s = strokes();
    s[1].paint = [0.3, 0.8, 0.9];
    s[2].paint = [0.3, 0.8, 0.9];
    let err = max_abs_diff(&replay(&st, &frames[0]), &truth(&s));
    assert!(err < TOL, "{err}");
}

#[test]
fn recolor_inside_mask_only_changes_masked_pixels() {
    let (frames, mut st) = decomposed();
    let before = replay(&st, &frames[0]);
    let mut m = Mask::filled(W, H, false).unwrap();
    for y in 0..H / 2 {
        for x in 0..W {
            m.data_mut()[y * W + x] = true;
        }
    }
    recolor(&mut st, TimeRange::new(0.0, 5.0), [0.0, 0.0, 0.0], Some(&m)).unwrap();
    let after = replay(&st, &frames[0]);
    let mut changed_inside = false;
    for y in 0..H {
        for x in 0..W {
            let (a, b) = (after.pixel(x, y), before.pixel(x, y));
            if y >= H / 2 {
                assert_eq!(a, b, "outside the mask at ({x},{y})");
            } else if a != b {
                changed_inside = true;
            }
        }
    }
    assert!(changed_inside);
}

#[test]
fn hue_shift_matches_regenerated_video() {
    assert_eq!(rotate_hue([1.0, 0.0, 0.0], 120.0), [0.0, 1.0, 0.0]);
    assert_eq!(rotate_hue([0.0, 0.0, 1.0], 120.0), [1.0, 0.0, 0.0]);
    let g = rotate_hue([0.8, 0.4, 0.2], 360.0);
    assert!((g[0] - 0.8).abs() < 1e-6 && (g[1] - 0.4).abs() < 1e-6 && (g[2] - 0.2).abs() < 1e-6);
    let (frames, mut st) = decomposed();
    hue_shift(&mut st, TimeRange::new(2.0, 5.0), 90.0, None).unwrap();
    let mut s = strokes();
    for sk in s.iter_mut().skip(2) {
        let q = sk.paint;
        let p = rotate_hue([q[0] as f32, q[1] as f32, q[2] as f32], 90.0);
        sk.paint = [p[0] as f64, p[1] as f64, p[2] as f64];
    }
    let err = max_abs_diff(&replay(&st, &frames[0]), &truth(&s));
    assert!(err < TOL, "{err}");
}

#[test]
fn gradient_by_time_matches_regenerated_video() {
    let (frames, mut st) = decomposed();
    let stops = [
        GradientStop {
            at: 0.0,
            colour: [1.0, 0.0, 0.0],
        },
        GradientStop {
            at: 1.0,
            colour: [0.0, 0.0, 1.0],
        },
    ];
    gradient_by_time(&mut st, TimeRange::new(0.0, 5.0), &stops, None).unwrap();
    let mut s = strokes();
    for (k, st) in s.iter_mut().enumerate() {
        let u = k as f64 / 5.0;
        st.paint = [1.0 - u, 0.0, u];
    }
    let err = max_abs_diff(&replay(&st, &frames[0]), &truth(&s));
    assert!(err < TOL, "{err}");
    let c = gradient_colour(&stops, 0.25);
    assert!((c[0] - 0.75).abs() < 1e-6 && (c[2] - 0.25).abs() < 1e-6);
    assert!(gradient_by_time(&mut st, TimeRange::new(0.0, 5.0), &[], None).is_err());
}

#[test]
fn temporal_eraser_equals_video_without_the_stroke() {
    let (frames, mut st) = decomposed();
    let all = Mask::filled(W, H, true).unwrap();
    assert_eq!(erase(&mut st, TimeRange::new(2.0, 3.0), &all).unwrap(), 1);
    assert_eq!(st.layer(2).unwrap().pixel_count(), 0);
    let mut s = strokes();
    s.remove(2);
    let err = max_abs_diff(&replay(&st, &frames[0]), &truth(&s));
    assert!(err < TOL, "{err}");
    // Erasing inside a mask: the left half of stroke 0 disappears.
    let (frames, mut st) = decomposed();
    let mut left = Mask::filled(W, H, false).unwrap();
    for y in 0..H {
        for x in 0..W / 2 {
            left.data_mut()[y * W + x] = true;
        }
    }
    erase(&mut st, TimeRange::new(0.0, 1.0), &left).unwrap();
    let mut s = strokes();
    for y in 0..H {
        for x in 0..W / 2 {
            s[0].mask[y * W + x] = 0.0;
        }
    }
    let err = max_abs_diff(&replay(&st, &frames[0]), &truth(&s));
    assert!(err < TOL, "{err}");
    let small = Mask::filled(W - 1, H, true).unwrap();
    assert!(erase(&mut st, TimeRange::new(0.0, 1.0), &small).is_err());
}

#[test]
fn move_and_clone_in_time_match_reordered_video() {
    let (frames, mut st) = decomposed();
    move_layer(&mut st, 4, 0, Some(-1.0)).unwrap();
    let mut s = strokes();
    let top = s.remove(4);
    s.insert(0, top);
    let err = max_abs_diff(&replay(&st, &frames[0]), &truth(&s));
    assert!(err < TOL, "{err}");
    assert_eq!(st.layer(0).unwrap().time(), -1.0);

    let (frames, mut st) = decomposed();
    clone_layer(&mut st, 0, 5, Some(5.0)).unwrap();
    let mut s = strokes();
    s.push(s[0].clone());
    let err = max_abs_diff(&replay(&st, &frames[0]), &truth(&s));
    assert!(err < TOL, "{err}");
    assert!(move_layer(&mut st, 9, 0, None).is_err());
    assert!(clone_layer(&mut st, 0, 99, None).is_err());
}

#[test]
fn recolor_on_km_layers_is_reported_unsupported() {
    let frames = to_f32(&pd_video(&canvas(W, H), &strokes()));
    let mut st = decompose_video(&frames, &Method::KubelkaMunk)
        .unwrap()
        .stack;
    let e = recolor(&mut st, TimeRange::new(0.0, 1.0), [0.0; 3], None).unwrap_err();
    assert!(matches!(e, LayersError::Unsupported { .. }));
    // The eraser works for every model: erasing everything replays the first frame.
    erase(
        &mut st,
        TimeRange::new(0.0, 99.0),
        &Mask::filled(W, H, true).unwrap(),
    )
    .unwrap();
    assert!(max_abs_diff(&replay(&st, &frames[0]), &frames[0]) == 0.0);
}
