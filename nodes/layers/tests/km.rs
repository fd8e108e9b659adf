//! Kubelka-Munk layering (maximum transmittance) and mixing: known R/T/c generators.
mod support;

use inkgraph_layers::km::{km_layer_channel, km_max_transmittance_channel, km_over_pixel};
use inkgraph_layers::km_mix::{
    ks_ratio, min_change, mix_step, reflectance_from_ks, state_from_reflectance,
};
use inkgraph_layers::*;
use proptest::prelude::*;
use support::*;

/// R, T with R + T <= 1.
fn rt() -> impl Strategy<Value = (f64, f64)> {
    (0.0f64..=1.0, 0.0f64..=1.0).prop_map(|(r, u)| (r, u * (1.0 - r)))
}

proptest! {
    #[test]
    fn km_max_transmittance_recomposites_and_is_physical((r, t) in rt(), b in 0.0f64..=1.0) {
        let a = km_layer_channel(r, t, b);
        prop_assume!((0.0..=1.0).contains(&a));
        let (r2, t2) = km_max_transmittance_channel(b, a);
        prop_assert!((0.0..=1.0).contains(&r2) && (0.0..=1.0).contains(&t2));
        prop_assert!(r2 + t2 <= 1.0 + 1e-12);
        prop_assert!((km_layer_channel(r2, t2, b) - a).abs() < 1e-9);
        // Maximum transmittance: at least as transparent as the generating layer.
        prop_assert!(t2 >= t - 1e-9, "T {} < generating T {}", t2, t);
    }

    #[test]
    fn km_f32_recomposite_within_8bit((r, t) in rt(), b in 0.0f64..=1.0) {
        let a = km_layer_channel(r, t, b);
        let (bq, aq) = (((b * 255.0).round() / 255.0) as f32, ((a * 255.0).round() / 255.0) as f32);
        let (r2, t2) = km_max_transmittance_channel(bq, aq);
        prop_assert!(r2 + t2 <= 1.0 + 1e-6);
        prop_assert!((km_layer_channel(r2, t2, bq) - aq).abs() <= 1.0 / 255.0);
    }

    /// App. C: from any state, the chosen (ΔK, ΔS) is non-negative and gives the target.
    #[test]
    fn km_mix_step_recomposites_and_is_non_negative(k in 0.0f64..4.0, s in 0.0f64..4.0,
                                                    r in 1e-6f64..=(1.0 - 1e-6)) {
        prop_assume!(k > 0.0 || s > 0.0);
        let (dk, ds) = min_change(k, s, r).expect("0 < r < 1 always has a solution");
        prop_assert!(dk >= 0.0 && ds >= 0.0, "({}, {})", dk, ds);
        prop_assert!(dk == 0.0 || ds == 0.0, "an intercept: ({}, {})", dk, ds);
        let back = reflectance_from_ks(k + dk, s + ds);
        prop_assert!((back - r).abs() <= 1e-12 * (1.0 + 1.0 / r), "{} vs {}", back, r);
        prop_assert_eq!(mix_step(k, s, r, 1e-6), MixStep::Exact(dk, ds));
    }

    /// App. C: no other non-negative solution on the line ΔK + K̄ = (ΔS + S̄)·q(R) changes
    /// less, in ΔK, in ΔS or in their sum: a brute-force scan of the line (ΔS from 0 on a
    /// fine grid, ΔK from the line) against the closed form.
    #[test]
    fn km_mix_intercept_is_the_minimal_change(k in 0.0f64..4.0, s in 0.0f64..4.0,
                                              r in 1e-3f64..=(1.0 - 1e-3)) {
        prop_assume!(k > 0.0 || s > 0.0);
        let (dk, ds) = min_change(k, s, r).unwrap();
        let q = ks_ratio(r);
        let span = 2.0 * (k / q + s + 1.0);
        let (mut best, mut best_k, mut best_s) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
        for i in 0..=20_000 {
            let ds2 = span * i as f64 / 20_000.0;
            let dk2 = (s + ds2) * q - k;
            if dk2 < 0.0 {
                continue;
            }
            best = best.min(dk2 + ds2);
            best_k = best_k.min(dk2);
            best_s = best_s.min(ds2);
        }
        let tol = 1e-9 * (1.0 + k + s + dk + ds);
        prop_assert!(dk + ds <= best + tol, "sum {} > scanned {}", dk + ds, best);
        prop_assert!(dk <= best_k + tol && ds <= best_s + tol);
        // and it is on the line
        prop_assert!(((k + dk) - (s + ds) * q).abs() <= 1e-9 * (1.0 + (s + ds) * q));
    }

    /// The first frame: one of K̄, S̄ is 1, the other in [0, 1], and it gives R back.
    #[test]
    fn km_mix_first_frame_normalisation(r in 0.0f64..=1.0) {
        let (k, s) = state_from_reflectance(r);
        prop_assert!(k == 1.0 || s == 1.0);
        prop_assert!((0.0..=1.0).contains(&k) && (0.0..=1.0).contains(&s));
        prop_assert!((reflectance_from_ks(k, s) - r).abs() < 1e-14);
    }

    #[test]
    fn ks_reflectance_round_trip(x in 1e-6f64..=1.0) {
        prop_assert!((reflectance_from_ks(ks_ratio(x), 1.0) - x).abs() < 1e-12);
    }
}

#[test]
fn km_closed_form_known_values() {
    // B = 0.5, A = 0.75: R = 2/3, T = 1/3; darkening is pure absorption.
    let (r, t) = km_max_transmittance_channel(0.5f64, 0.75);
    assert!((r - 2.0 / 3.0).abs() < 1e-15 && (t - 1.0 / 3.0).abs() < 1e-15);
    assert_eq!(km_max_transmittance_channel(0.5f64, 0.125), (0.0, 0.5));
    assert_eq!(km_max_transmittance_channel(0.0f64, 0.3), (0.3, 0.7));
    assert_eq!(km_max_transmittance_channel(0.0f64, 0.0), (0.0, 1.0));
    assert_eq!(km_max_transmittance_channel(0.37f32, 0.37), (0.0, 1.0));
    assert_eq!(
        km_over_pixel([0.2f64, 0.4, 0.6], &[0.0, 0.0, 0.0, 1.0, 1.0, 1.0]),
        [0.2, 0.4, 0.6]
    );
}

fn km_strokes(w: usize, h: usize) -> Vec<KmStroke> {
    vec![
        KmStroke {
            mask: capsule(w, h, (4.0, 5.0), (40.0, 20.0), 5.0, 2.0),
            r: [0.1, 0.3, 0.05],
            t: [0.6, 0.5, 0.4],
        },
        KmStroke {
            mask: capsule(w, h, (30.0, 2.0), (8.0, 28.0), 4.0, 2.0),
            r: [0.5, 0.1, 0.2],
            t: [0.3, 0.2, 0.7],
        },
        KmStroke {
            mask: capsule(w, h, (2.0, 26.0), (44.0, 26.0), 3.0, 1.0),
            r: [0.0, 0.0, 0.6],
            t: [0.9, 0.9, 0.3],
        },
    ]
}

#[test]
fn km_video_recomposites_f64_and_8bit() {
    let (w, h) = (46, 32);
    let frames = km_video(&canvas(w, h), &km_strokes(w, h));
    // f64: chain decomposition and replay to 1e-9.
    let mut canvas64 = frames[0].clone();
    for k in 0..frames.len() - 1 {
        let l = km_decompose(&frames[k], &frames[k + 1]).unwrap();
        for px in l.data.chunks_exact(6) {
            for c in 0..3 {
                assert!(px[c] >= 0.0 && px[c + 3] >= 0.0 && px[c] + px[c + 3] <= 1.0 + 1e-12);
            }
        }
        canvas64 = composite_km(&canvas64, &l).unwrap();
        assert!(
            max_abs_diff(&canvas64, &frames[k + 1]) < 1e-9,
            "frame {}",
            k + 1
        );
    }
    // 8-bit: decompose the quantized f32 video into a stack and replay it.
    let q = to_f32(&quantize8(&frames));
    let d = decompose_video(&q, &Method::KubelkaMunk).unwrap();
    for k in 0..d.stack.len() {
        let re = composite_range(&d.stack, &q[0], 0..k + 1).unwrap();
        assert!(
            max_abs_diff(&re, &q[k + 1]) <= 1.0 / 255.0,
            "frame {}",
            k + 1
        );
    }
}

/// R = 0 and R = 1 (App. C): reached with no change where S̄ (resp. K̄) is already 0,
/// otherwise no solution: clamped to the floor, and flagged.
#[test]
fn km_mix_black_and_white_are_exact_or_flagged() {
    let eps = 1e-6;
    assert_eq!(min_change(1.0, 0.0, 0.0), Some((0.0, 0.0)));
    assert_eq!(mix_step(1.0, 0.0, 0.0, eps), MixStep::Exact(0.0, 0.0));
    assert_eq!(min_change(0.0, 1.0, 1.0), Some((0.0, 0.0)));
    assert_eq!(mix_step(0.0, 1.0, 1.0, eps), MixStep::Exact(0.0, 0.0));
    assert_eq!(min_change(0.3, 1.0, 0.0), None);
    assert_eq!(min_change(0.3, 1.0, 1.0), None);
    let MixStep::Clamped(dk, ds) = mix_step(0.3, 1.0, 0.0, eps) else {
        panic!("R = 0 from a scattering state has no solution")
    };
    assert_eq!(ds, 0.0);
    assert!((reflectance_from_ks(0.3 + dk, 1.0) - eps).abs() < 1e-12);
    let MixStep::Clamped(dk, ds) = mix_step(0.3, 1.0, 1.0, eps) else {
        panic!("R = 1 from an absorbing state has no solution")
    };
    assert_eq!(dk, 0.0);
    assert!((reflectance_from_ks(0.3, 1.0 + ds) - (1.0 - eps)).abs() < 1e-9);
    // a white (K̄ = 0) pixel mixed towards a darker colour is exact
    let MixStep::Exact(dk, 0.0) = mix_step(0.0, 1.0, 0.5, eps) else {
        panic!()
    };
    assert!((reflectance_from_ks(dk, 1.0) - 0.5).abs() < 1e-15);
}

/// A mixing video with known paint amounts: the decomposition replays every frame, adds
/// no more paint than was really added, and replaying from frame 0 gives the decomposer's
/// own state bit for bit.
#[test]
fn km_mix_video_recomposites_with_minimal_paint() {
    let (w, h) = (40, 30);
    let base = light_canvas(w, h);
    let strokes = vec![
        MixStroke {
            mask: capsule(w, h, (3.0, 4.0), (36.0, 25.0), 5.0, 2.0),
            k: [0.1, 0.9, 1.4],
            s: [0.8, 0.3, 0.2],
            c: 0.6,
        },
        MixStroke {
            mask: capsule(w, h, (36.0, 3.0), (3.0, 25.0), 4.0, 2.0),
            k: [1.2, 0.6, 0.05],
            s: [0.1, 0.4, 0.9],
            c: 0.9,
        },
        MixStroke {
            mask: capsule(w, h, (5.0, 15.0), (35.0, 15.0), 6.0, 2.0),
            k: [0.0, 0.0, 0.0],
            s: [1.5, 1.5, 1.5],
            c: 0.5,
        },
    ];
    let (frames64, truth) = mix_video(&base, &strokes);
    let frames = to_f32(&frames64);
    let d = decompose_video(&frames, &Method::KubelkaMunkMix(KmMixParams::default())).unwrap();
    assert_eq!(d.mix_clamped, 0);
    let mut st = KmMixState::from_first_frame(&frames[0]).unwrap();
    let mut layer = filled_raster(w, h, &[0.0; 6]).unwrap();
    for k in 0..d.stack.len() {
        let re = composite_range(&d.stack, &frames[0], 0..k + 1).unwrap();
        assert!(
            max_abs_diff(&re, &frames[k + 1]) < 2e-6,
            "frame {}: {}",
            k + 1,
            max_abs_diff(&re, &frames[k + 1])
        );
        st.push(&frames[k + 1], &KmMixParams::default(), &mut layer)
            .unwrap();
        // the replay's state is the decomposer's, bit for bit
        let mut rp = Replayer::new(LayerModel::KubelkaMunkMix, &frames[0]).unwrap();
        for l in &d.stack.layers()[..k + 1] {
            rp.push(l);
        }
        let same_bits = rp
            .mix_state()
            .unwrap()
            .iter()
            .zip(st.ks())
            .all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same_bits, "frame {}: replayed state differs", k + 1);
        assert_eq!(rp.canvas(), &re, "Replayer and composite_range agree");
        let own: Raster = st.reflectance();
        let same = own.data.iter().zip(&re.data).zip(&frames[0].data);
        for ((a, b), first) in same {
            // the replay is the state's reflectance; untouched pixels keep frame 0's bits
            assert!(a.to_bits() == b.to_bits() || b == first, "{a} vs {b}");
        }
        // minimal: per pixel and channel, the recovered amount ≤ the true amount added
        let (t0, t1) = (&truth[k], &truth[k + 1]);
        let got: Raster = d.stack.dense_layer(k).unwrap();
        for (i, px) in got.data.chunks_exact(6).enumerate() {
            for c in 0..3 {
                let true_sum =
                    (t1[6 * i + c] - t0[6 * i + c]) + (t1[6 * i + 3 + c] - t0[6 * i + 3 + c]);
                let ours = (px[c] + px[3 + c]) as f64;
                assert!(px[c] >= 0.0 && px[3 + c] >= 0.0);
                assert!(
                    ours <= true_sum * (1.0 + 1e-4) + 1e-5,
                    "frame {} pixel {i} ch {c}: {ours} > {true_sum}",
                    k + 1
                );
            }
        }
    }
}
