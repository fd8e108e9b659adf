//! Selection and spatio-temporal volume against the generator's known strokes.
mod support;

use inkgraph_layers::*;
use support::*;

const W: usize = 60;
const H: usize = 40;

fn union(strokes: &[PdStroke]) -> Vec<bool> {
    let mut m = vec![false; W * H];
    for s in strokes {
        for (d, c) in m.iter_mut().zip(s.covered()) {
            *d |= c;
        }
    }
    m
}

fn stack_of(strokes: &[PdStroke]) -> (Vec<Raster>, LayerStack) {
    let frames = to_f32(&pd_video(&canvas(W, H), strokes));
    let p = ClosestPaintParams {
        quantization_step: 0.0,
        ..Default::default()
    };
    (
        frames.clone(),
        decompose_video(&frames, &Method::ClosestPaint(p))
            .unwrap()
            .stack,
    )
}

fn overlapping() -> Vec<PdStroke> {
    vec![
        PdStroke {
            mask: capsule(W, H, (5.0, 10.0), (55.0, 10.0), 5.0, 2.0),
            paint: [0.9, 0.1, 0.1],
            alpha: 0.9,
        },
        PdStroke {
            mask: capsule(W, H, (20.0, 2.0), (20.0, 38.0), 4.0, 2.0),
            paint: [0.1, 0.9, 0.1],
            alpha: 0.8,
        },
        PdStroke {
            mask: capsule(W, H, (5.0, 30.0), (55.0, 4.0), 3.0, 1.0),
            paint: [0.1, 0.1, 0.9],
            alpha: 0.7,
        },
    ]
}

#[test]
fn pick_returns_the_strokes_that_painted_the_pixel() {
    let s = overlapping();
    let (_, st) = stack_of(&s);
    for y in 0..H {
        for x in 0..W {
            let v = pick(&st, x, y).unwrap();
            let got: Vec<usize> = v.layers.iter().map(|p| p.index).collect();
            let want: Vec<usize> = (0..s.len())
                .filter(|&k| s[k].mask[y * W + x] > 0.0)
                .collect();
            assert_eq!(got, want, "pixel ({x},{y})");
            if want.is_empty() {
                assert!(v.time.is_nan() && v.coverage == 0.0);
            } else if want.len() == 1 {
                assert_eq!(v.time, want[0] as f64);
                assert!((v.coverage - s[want[0]].alpha * s[want[0]].mask[y * W + x]).abs() < 1e-4);
            }
        }
    }
    assert!(pick(&st, W, 0).is_err());
}

#[test]
fn interval_selection_is_union_of_stroke_masks() {
    let s = overlapping();
    let (_, st) = stack_of(&s);
    for (t0, t1) in [(0.0, 1.0), (1.0, 3.0), (0.0, 3.0), (2.0, 2.0)] {
        let m = select_interval(&st, TimeRange::new(t0, t1), 0.0).unwrap();
        let want = union(&s[t0 as usize..t1 as usize]);
        assert_eq!(m.data(), &want[..], "[{t0}, {t1})");
    }
}

#[test]
fn time_map_is_visibility_weighted() {
    let s = overlapping();
    let (_, st) = stack_of(&s);
    let tm = time_map(&st);
    // A pixel under strokes 0 and 1 (both fully covering): w1 = a1, w0 = a0 (1 - a1).
    let (x, y) = (20, 10);
    let (a0, a1) = (0.9, 0.8);
    let want = (a0 * (1.0 - a1) * 0.0 + a1 * 1.0) / (a0 * (1.0 - a1) + a1);
    assert!(
        (tm.time[y * W + x] - want).abs() < 1e-4,
        "{} vs {want}",
        tm.time[y * W + x]
    );
    let v = pick(&st, x, y).unwrap();
    assert!((v.time - tm.time[y * W + x]).abs() < 1e-12);
}

#[test]
fn scribble_clustering_selects_the_stroke_painted_at_that_time() {
    // Group A at times 0..3 (top), filler at 3..12 (bottom right), group B at 12..15 (bottom left).
    let mut s = Vec::new();
    for k in 0..3 {
        let y = 4.0 + 3.0 * k as f64;
        s.push(PdStroke {
            mask: capsule(W, H, (4.0, y), (56.0, y), 2.0, 1.0),
            paint: [0.9, 0.2, 0.1],
            alpha: 0.9,
        });
    }
    for k in 0..9 {
        let x = 40.0 + 2.0 * k as f64;
        s.push(PdStroke {
            mask: capsule(W, H, (x, 24.0), (x, 38.0), 1.0, 0.5),
            paint: [0.2, 0.2, 0.2],
            alpha: 0.8,
        });
    }
    for k in 0..3 {
        let y = 26.0 + 4.0 * k as f64;
        s.push(PdStroke {
            mask: capsule(W, H, (3.0, y), (30.0, y), 2.0, 1.0),
            paint: [0.1, 0.3, 0.9],
            alpha: 0.9,
        });
    }
    let (_, st) = stack_of(&s);
    let params = ScribbleParams::default();
    // Scribble across group B, plus two stray pixels on group A (dropped as a tiny cluster).
    let mut scribble: Vec<(usize, usize)> = (26..35).map(|y| (15, y)).collect();
    scribble.extend((5..28).map(|x| (x, 30)));
    scribble.extend([(30, 4), (31, 4)]);
    let sel = scribble_select(&st, &scribble, &params).unwrap();
    assert_eq!(sel.clusters.len(), 1, "{:?}", sel.clusters);
    assert!(sel.clusters[0].mode >= 12.0 && sel.clusters[0].mode < 15.0);
    assert_eq!(sel.mask.data(), &union(&s[12..15])[..]);
    // Scribble on group A selects group A only.
    let scribble: Vec<(usize, usize)> = (3..12).map(|y| (28, y)).collect();
    let sel = scribble_select(&st, &scribble, &params).unwrap();
    assert_eq!(sel.mask.data(), &union(&s[0..3])[..]);
    // Two strokes at distinct times: scribbling on the second selects exactly it.
    let two = vec![
        PdStroke {
            mask: capsule(W, H, (5.0, 8.0), (55.0, 8.0), 4.0, 1.0),
            paint: [0.9, 0.1, 0.1],
            alpha: 0.9,
        },
        PdStroke {
            mask: capsule(W, H, (5.0, 30.0), (55.0, 30.0), 4.0, 1.0),
            paint: [0.1, 0.1, 0.9],
            alpha: 0.9,
        },
    ];
    let (_, st2) = stack_of(&two);
    let sel = scribble_select(&st2, &[(10, 30), (20, 30), (30, 31)], &params).unwrap();
    assert_eq!(sel.mask.data(), &union(&two[1..2])[..]);
    assert!(scribble_select(&st2, &[], &params).is_err());
    assert!(scribble_select(&st2, &[(W, 0)], &params).is_err());
}

#[test]
fn xt_slices_from_frames_and_layers_agree() {
    let s = overlapping();
    let (frames, st) = stack_of(&s);
    let row = 10;
    let a = xt_slice_from_frames(&frames, row).unwrap();
    let b = xt_slice_from_layers(&st, &frames[0], row).unwrap();
    assert_eq!((a.width, a.height), (W, frames.len()));
    assert!(max_abs_diff(&a, &b) < 1e-4);
    for (t, f) in frames.iter().enumerate() {
        for x in 0..W {
            assert_eq!(a.pixel(x, t), f.pixel(x, row));
        }
    }
    assert!(xt_slice_from_frames(&frames, H).is_err());
    let mut bad = frames.clone();
    bad[2] = filled_raster(W, H + 1, &[0.0; 3]).unwrap();
    let e = xt_slice_from_frames(&bad, 0).unwrap_err().to_string();
    assert!(e.contains("frame 2"), "{e}");
}

#[test]
fn scribble_colour_radius_separates_strokes_of_the_same_time_span() {
    // Red at t=0 and t=2, blue at t=1 between them, all disjoint.
    let row = |y: f64, paint: [f64; 3]| PdStroke {
        mask: capsule(W, H, (5.0, y), (55.0, y), 3.0, 1.0),
        paint,
        alpha: 1.0,
    };
    let s = vec![
        row(6.0, [0.9, 0.1, 0.1]),
        row(20.0, [0.1, 0.1, 0.9]),
        row(34.0, [0.9, 0.1, 0.1]),
    ];
    let (_, st) = stack_of(&s);
    let scribble = [(10, 6), (20, 6), (10, 34), (20, 34)];
    let time_only = scribble_select(&st, &scribble, &ScribbleParams::default()).unwrap();
    assert_eq!(time_only.mask.data(), &union(&s)[..]);
    let p = ScribbleParams {
        colour_radius: Some(0.2),
        ..Default::default()
    };
    let sel = scribble_select(&st, &scribble, &p).unwrap();
    let want = union(&[s[0].clone(), s[2].clone()]);
    assert_eq!(sel.mask.data(), &want[..]);
}
