//! Kernel tests against naive references and known answers.
#![allow(clippy::needless_range_loop)]

use inkgraph_timelapse::*;
use proptest::prelude::*;

fn naive_std(lab: &[[f32; 3]], window: usize) -> Vec<f32> {
    let half = window / 2;
    (0..lab.len())
        .map(|t| {
            let win: Vec<[f32; 3]> =
                lab[t.saturating_sub(half)..(t + half + 1).min(lab.len())].to_vec();
            let n = win.len() as f64;
            let mut acc = 0.0f64;
            for c in 0..3 {
                let mean = win.iter().fold(0.0f64, |a, v| a + v[c] as f64) / n;
                let var = win
                    .iter()
                    .fold(0.0f64, |a, v| a + (v[c] as f64 - mean).powi(2))
                    / n;
                acc += var.sqrt();
            }
            (acc / 3.0) as f32
        })
        .collect()
}

/// Naive one-sided-window stability: explicit windows, `naive_std` style sums.
fn naive_unstable_either(lab: &[[f32; 3]], w: usize, th: f32) -> Vec<bool> {
    let std_of = |win: &[[f32; 3]]| {
        let n = win.len() as f64;
        let mut acc = 0.0f64;
        for c in 0..3 {
            let mean = win.iter().fold(0.0f64, |a, v| a + v[c] as f64) / n;
            let var = win
                .iter()
                .fold(0.0f64, |a, v| a + (v[c] as f64 - mean).powi(2))
                / n;
            acc += var.sqrt();
        }
        (acc / 3.0) as f32
    };
    let n = lab.len();
    (0..n)
        .map(|t| {
            let mut calm = false;
            let back: Vec<[f32; 3]> = (0..w).filter(|&k| k <= t).map(|k| lab[t - k]).collect();
            let fwd: Vec<[f32; 3]> = (0..w).filter(|&k| t + k < n).map(|k| lab[t + k]).collect();
            for win in [back, fwd] {
                if win.len() >= (w / 2 + 1).min(n) && std_of(&win) <= th {
                    calm = true;
                }
            }
            !calm
        })
        .collect()
}

fn naive_repair(values: &[[f32; 3]], unstable: &[bool], fixed: &[bool], m: usize) -> Vec<[f32; 3]> {
    let mut out = values.to_vec();
    let mut stable: Vec<[f32; 3]> = vec![values[0]; m];
    for t in 0..values.len() {
        if unstable[t] && !fixed[t] {
            for c in 0..3 {
                let mut last: Vec<f32> = stable[stable.len() - m..].iter().map(|v| v[c]).collect();
                last.sort_by(f32::total_cmp);
                out[t][c] = if m % 2 == 1 {
                    last[m / 2]
                } else {
                    0.5 * (last[m / 2 - 1] + last[m / 2])
                };
            }
        } else {
            stable.push(values[t]);
        }
    }
    out
}

/// Dense reference of the L0 iteration for `C`-channel series (`input[t][c]`): builds
/// the full n×n system `(1 + β DᵀD) S = I + β Dᵀh` each β (identity end rows when
/// `fixed_ends`, natural ends otherwise), thresholds the
/// colour gradient jointly over the channels, and solves each channel by Gaussian
/// elimination with partial pivoting.
fn dense_l0_multi(input: &[Vec<f64>], p: &L0Params) -> Vec<Vec<f64>> {
    let n = input.len();
    let ch = input[0].len();
    let mut s = input.to_vec();
    if n == 1 {
        return s;
    }
    for beta in p.betas() {
        let thr = p.lambda / beta;
        let h: Vec<Vec<f64>> = (0..n - 1)
            .map(|i| {
                let g: Vec<f64> = (0..ch).map(|c| s[i + 1][c] - s[i][c]).collect();
                let g2: f64 = g.iter().map(|v| v * v).sum();
                if g2 > thr {
                    g
                } else {
                    vec![0.0; ch]
                }
            })
            .collect();
        for c in 0..ch {
            let mut a = vec![vec![0.0f64; n + 1]; n];
            for j in 0..n {
                if p.fixed_ends && (j == 0 || j == n - 1) {
                    a[j][j] = 1.0;
                    a[j][n] = input[j][c];
                    continue;
                }
                let deg = if j == 0 || j == n - 1 { 1.0 } else { 2.0 };
                a[j][j] = 1.0 + deg * beta;
                if j > 0 {
                    a[j][j - 1] = -beta;
                }
                if j + 1 < n {
                    a[j][j + 1] = -beta;
                }
                let hm = if j > 0 { h[j - 1][c] } else { 0.0 };
                let hj = if j + 1 < n { h[j][c] } else { 0.0 };
                a[j][n] = input[j][c] + beta * (hm - hj);
            }
            for col in 0..n {
                let piv = (col..n)
                    .max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))
                    .unwrap();
                a.swap(col, piv);
                for row in col + 1..n {
                    let f = a[row][col] / a[col][col];
                    for k in col..=n {
                        a[row][k] -= f * a[col][k];
                    }
                }
            }
            for i in (0..n).rev() {
                let mut v = a[i][n];
                for k in i + 1..n {
                    v -= a[i][k] * s[k][c];
                }
                s[i][c] = v / a[i][i];
            }
        }
    }
    s
}

fn dense_l0(input: &[f64], p: &L0Params) -> Vec<f64> {
    let multi: Vec<Vec<f64>> = input.iter().map(|&v| vec![v]).collect();
    dense_l0_multi(&multi, p)
        .into_iter()
        .map(|v| v[0])
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn either_side_stability_matches_naive(
        series in prop::collection::vec((0.0f32..100.0, -20.0f32..20.0, -20.0f32..20.0), 1..60),
        half in 0usize..5,
        th in 0.0f32..8.0,
    ) {
        let lab: Vec<[f32; 3]> = series.iter().map(|&(l, a, b)| [l, a, b]).collect();
        let w = 2 * half + 1;
        prop_assert_eq!(
            unstable_samples(&lab, w, th, StdWindow::EitherSide),
            naive_unstable_either(&lab, w, th)
        );
    }

    #[test]
    fn moving_std_matches_naive(vals in proptest::collection::vec((0.0f32..255.0, 0.0f32..255.0, 0.0f32..255.0), 1..60), w in 0usize..6) {
        let lab: Vec<[f32; 3]> = vals.iter().map(|v| [v.0, v.1, v.2]).collect();
        let window = 2 * w + 1;
        prop_assert_eq!(moving_lab_std(&lab, window), naive_std(&lab, window));
    }

    #[test]
    fn moving_median_repair_matches_naive(vals in proptest::collection::vec((0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0, any::<bool>(), 0u8..8), 1..80), m in 1usize..12) {
        let values: Vec<[f32; 3]> = vals.iter().map(|v| [v.0, v.1, v.2]).collect();
        let unstable: Vec<bool> = vals.iter().map(|v| v.3).collect();
        let fixed: Vec<bool> = vals.iter().map(|v| v.4 == 0).collect();
        let mut fast = values.clone();
        repair_unstable(&mut fast, &unstable, &fixed, m);
        prop_assert_eq!(fast, naive_repair(&values, &unstable, &fixed, m));
    }

    #[test]
    fn l0_matches_dense_solver(steps in proptest::collection::vec((0.0f64..1.0, 1usize..8), 1..6), noise in proptest::collection::vec(-0.01f64..0.01, 60), fixed_ends in any::<bool>()) {
        let mut sig: Vec<f64> = steps.iter().flat_map(|&(v, len)| std::iter::repeat_n(v, len)).collect();
        sig.truncate(60);
        for (s, e) in sig.iter_mut().zip(&noise) { *s += e; }
        let p = L0Params { fixed_ends, ..L0Params::default() };
        let f = L0Factors::new(sig.len(), &p).unwrap();
        let fast = l0_smooth_1d(&sig, &f).unwrap();
        let dense = dense_l0(&sig, &p);
        for (a, b) in fast.iter().zip(&dense) {
            prop_assert!((a - b).abs() <= 1e-9, "thomas {a} vs dense {b}");
        }
    }

    #[test]
    fn l0_tile_matches_dense_joint_solver(steps in proptest::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 3usize..12), 1..5), px in 1usize..4, noise in proptest::collection::vec(-0.003f64..0.003, 3 * 30 * 4), fixed_ends in any::<bool>()) {
        // piecewise-constant RGB histories (clear steps) plus small noise, several pixels
        let n = 30;
        let mut rgb: Vec<[f64; 3]> = steps.iter().flat_map(|&(r, g, b, len)| std::iter::repeat_n([r, g, b], len)).collect();
        while rgb.len() < n { rgb.push(*rgb.last().unwrap()); }
        rgb.truncate(n);
        let mut data = vec![0.0f32; px * n * 3];
        for k in 0..px { for t in 0..n { for c in 0..3 {
            data[(k * n + t) * 3 + c] = (rgb[(t + 3 * k) % n][c] + noise[(k * n + t) * 3 + c]) as f32;
        } } }
        let p = L0Params { fixed_ends, ..L0Params::default() };
        let f = L0Factors::new(n, &p).unwrap();
        let mut tile = TimeTile::new((0..px).collect(), n, data.clone()).unwrap();
        l0_smooth_tile(&mut tile, &f).unwrap();
        for k in 0..px {
            let series: Vec<Vec<f64>> = (0..n).map(|t| (0..3).map(|c| data[(k * n + t) * 3 + c] as f64).collect()).collect();
            let dense = dense_l0_multi(&series, &p);
            for t in 0..n { for c in 0..3 {
                let a = tile.data[(k * n + t) * 3 + c] as f64;
                prop_assert!((a - dense[t][c]).abs() <= 1e-6, "pixel {k} t {t} c {c}: lanes {a} vs dense {}", dense[t][c]);
            } }
        }
    }
}

#[test]
fn l0_channels_share_their_steps() {
    // A colour step that is large in R and small in G at the same frame, B flat. Alone,
    // G's small step costs more than it saves and a per-channel L0 flattens it; the joint
    // (colour) gradient pays for one step at frame 30 in every channel, so G keeps its
    // step there, R keeps its own, and the flat B stays flat.
    let n = 60;
    let g_step = 0.005f32;
    let px = |t: usize| {
        if t < 30 {
            [0.9f32, 0.5, 0.2]
        } else {
            [0.2, 0.5 + g_step, 0.2]
        }
    };
    let data: Vec<f32> = (0..n).flat_map(px).collect();
    // Free ends: with fixed ends G would need its step somewhere even alone.
    let p = L0Params {
        fixed_ends: false,
        ..L0Params::default()
    };
    let f = L0Factors::new(n, &p).unwrap();
    // The input discriminates: G smoothed on its own loses its step.
    let g: Vec<f64> = (0..n).map(|t| px(t)[1] as f64).collect();
    let g_alone = l0_smooth_1d(&g, &f).unwrap();
    let kept_alone = g_alone[40] - g_alone[20];
    assert!(
        kept_alone.abs() < 0.5 * g_step as f64,
        "per-channel L0 keeps G's step ({kept_alone}): pick a smaller one"
    );
    let mut tile = TimeTile::new(vec![0], n, data.clone()).unwrap();
    l0_smooth_tile(&mut tile, &f).unwrap();
    for (t, (a, b)) in tile
        .data
        .chunks_exact(3)
        .zip(data.chunks_exact(3))
        .enumerate()
    {
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() < 1e-3,
                "frame {t} channel {c}: {} vs {}",
                a[c],
                b[c]
            );
        }
    }
}

#[test]
fn l0_free_ends_give_the_level_mean() {
    // With natural (free) ends the first flat level is the mean of the level's samples.
    let n = 80;
    let sig: Vec<f64> = (0..n)
        .map(|t| {
            let base = if t < 40 { 0.9 } else { 0.2 };
            base + if t == 0 || t == n - 1 {
                0.01
            } else if t % 2 == 0 {
                0.002
            } else {
                -0.002
            }
        })
        .collect();
    let free = L0Params {
        fixed_ends: false,
        ..L0Params::default()
    };
    let f = L0Factors::new(n, &free).unwrap();
    let s = l0_smooth_1d(&sig, &f).unwrap();
    // The paper's default keeps the first and last recorded values exactly.
    let fixed = l0_smooth_1d(&sig, &L0Factors::new(n, &L0Params::default()).unwrap()).unwrap();
    assert!((fixed[0] - sig[0]).abs() < 1e-12 && (fixed[n - 1] - sig[n - 1]).abs() < 1e-12);
    let mean_a: f64 = sig[..40].iter().sum::<f64>() / 40.0;
    let mean_b: f64 = sig[40..].iter().sum::<f64>() / 40.0;
    assert!(
        (s[0] - mean_a).abs() < 5e-4 && (s[39] - mean_a).abs() < 5e-4,
        "{} {mean_a}",
        s[0]
    );
    assert!(
        (s[40] - mean_b).abs() < 5e-4 && (s[n - 1] - mean_b).abs() < 5e-4,
        "{} {mean_b}",
        s[n - 1]
    );
}

#[test]
fn l0_flattens_noisy_steps() {
    let n = 200;
    let sig: Vec<f64> = (0..n).map(|t| if t < 80 { 0.2 } else if t < 150 { 0.7 } else { 0.4 } + 0.01 * (((t * 7919) % 17) as f64 / 17.0 - 0.5)).collect();
    let f = L0Factors::new(n, &L0Params::default()).unwrap();
    let s = l0_smooth_1d(&sig, &f).unwrap();
    let jumps = s.windows(2).filter(|w| (w[1] - w[0]).abs() > 0.05).count();
    assert_eq!(jumps, 2, "two paint changes survive");
    assert!(
        (s[40] - 0.2).abs() < 0.02 && (s[120] - 0.7).abs() < 0.03 && (s[170] - 0.4).abs() < 0.02,
        "{} {} {}",
        s[40],
        s[120],
        s[170]
    );
}

#[test]
fn lab_matches_opencv_fixture() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/lab_opencv.csv"
    ))
    .unwrap();
    let mut rows = 0;
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|s| s.parse().unwrap())
            .collect();
        let lab = lab8_from_rgb([
            v[0] as f32 / 255.0,
            v[1] as f32 / 255.0,
            v[2] as f32 / 255.0,
        ]);
        for c in 0..3 {
            assert!(
                (lab[c] as f64 - v[3 + c]).abs() <= 1.0,
                "rgb {:?}: ours {:?} vs OpenCV 8-bit {:?}",
                &v[..3],
                lab,
                &v[3..6]
            );
        }
        let float8 = [v[6] * 2.55, v[7] + 128.0, v[8] + 128.0];
        for c in 0..3 {
            // OpenCV's float path spline-interpolates the sRGB curve (and cube root), which
            // is off from the exact formula by up to ~0.4 L8 (near white, dark greys, greens).
            assert!(
                (lab[c] as f64 - float8[c]).abs() <= 0.5,
                "rgb {:?}: ours {:?} vs OpenCV float {:?}",
                &v[..3],
                lab,
                float8
            );
        }
        rows += 1;
    }
    assert_eq!(rows, 40);
}

fn textured_frame(w: usize, h: usize, seed: usize) -> Raster {
    let data = (0..w * h * 3)
        .map(|i| ((((i + seed) * 2654435761usize) >> 7) % 1000) as f32 / 1000.0 * 0.8 + 0.1)
        .collect();
    new_frame(w, h, data).unwrap()
}

#[test]
fn color_correction_recovers_known_gain_offset() {
    let reference = textured_frame(48, 40, 3);
    let (gain, offset) = ([0.9f32, 1.05, 0.97], [0.04f32, -0.02, 0.01]);
    let mut cur = reference.clone();
    for (i, v) in cur.data.iter_mut().enumerate() {
        let c = i % 3;
        *v = gain[c] * *v + offset[c];
    }
    // plain least squares (the paper's fit): exact recovery
    let g = fit_channel_gains_ridge(&reference, &cur, 0.0).unwrap();
    for c in 0..3 {
        // corrected = g·cur + o must invert the drift
        let (eg, eo) = (1.0 / gain[c] as f64, -offset[c] as f64 / gain[c] as f64);
        assert!(
            (g.gain[c] - eg).abs() < 1e-4 && (g.offset[c] - eo).abs() < 1e-4,
            "channel {c}: {:?} vs ({eg}, {eo})",
            g
        );
    }
    let fixed = apply_channel_gains(&cur, &g);
    assert!(psnr(&fixed.data, &reference.data) > 70.0);
    // default ridge: biased towards gain 1 but still close
    let g = fit_channel_gains(&reference, &cur).unwrap();
    for c in 0..3 {
        assert!(
            (g.gain[c] - 1.0 / gain[c] as f64).abs() < 0.015,
            "channel {c}: {:?}",
            g
        );
    }
}

/// The ridge scale reaches stage 3: with `tau = 0` (the paper's plain least squares) the
/// keyframe corrector inverts a known gain/offset exactly, with the default ridge only
/// approximately (the gain is pulled towards 1), on the keyframe chain and on frames.
#[test]
fn keyframe_corrector_takes_the_ridge_scale() {
    let key = textured_frame(48, 40, 5);
    let mut drifted = key.clone();
    for v in &mut drifted.data {
        *v = 0.85 * *v + 0.06;
    }
    let run = |cc: &mut KeyframeColorCorrector| {
        cc.set_keyframe(key.clone());
        cc.set_keyframe(drifted.clone());
        let k = psnr(&cc.keyframe().unwrap().data, &key.data);
        let f = psnr(&cc.push(&drifted).unwrap().data, &key.data);
        (k, f)
    };
    let (k0, f0) = run(&mut KeyframeColorCorrector::with_ridge(0.0).unwrap());
    let (kd, fd) = run(&mut KeyframeColorCorrector::new());
    assert!(k0 > 70.0 && f0 > 70.0, "plain LS: {k0} / {f0} dB");
    assert!(
        kd < k0 - 10.0 && fd < f0 - 10.0,
        "default ridge: {kd} / {fd} dB"
    );
    let chained = chain_keyframes(&[key.clone(), drifted.clone()], 0.0).unwrap();
    assert!(psnr(&chained[1].data, &key.data) > 70.0);
    assert!(KeyframeColorCorrector::with_ridge(-0.1).is_err());
}

#[test]
fn adjacent_corrector_undoes_exposure_jump() {
    let a = textured_frame(40, 40, 9);
    let mut b = a.clone();
    for v in &mut b.data {
        *v = (*v * 0.8 + 0.05).min(1.0);
    }
    let mut cc = AdjacentColorCorrector::with_ridge(0.0).unwrap();
    cc.push(&a).unwrap();
    let out = cc.push(&b).unwrap();
    assert!(
        psnr(&out.data, &a.data) > 60.0,
        "{}",
        psnr(&out.data, &a.data)
    );
}

#[test]
fn keyframe_corrector_chains_slow_drift() {
    // Regression (slow drift kept at keyframes): keyframe k carries a drift that grows
    // by a gain of 2% and an offset of -0.01 per keyframe. Each keyframe is corrected
    // against the previous corrected one, so every keyframe (and every frame corrected
    // against it) returns to the colours of keyframe 0.
    let base = textured_frame(48, 40, 5);
    let drifted = |k: usize| {
        let mut f = base.clone();
        for v in &mut f.data {
            *v = (*v * (1.0 + 0.02 * k as f32) - 0.01 * k as f32).clamp(0.0, 1.0);
        }
        f
    };
    let mut cc = KeyframeColorCorrector::new();
    for k in 0..4 {
        cc.set_keyframe(drifted(k));
        let key = cc.keyframe().unwrap();
        assert!(
            psnr(&key.data, &base.data) > 50.0,
            "keyframe {k}: {}",
            psnr(&key.data, &base.data)
        );
        let frame = cc.push(&drifted(k)).unwrap();
        assert!(
            psnr(&frame.data, &base.data) > 50.0,
            "frame at keyframe {k}"
        );
    }
    let chained =
        chain_keyframes(&(0..4).map(drifted).collect::<Vec<_>>(), GAIN_RIDGE_TAU).unwrap();
    for (k, f) in chained.iter().enumerate() {
        assert!(psnr(&f.data, &base.data) > 50.0, "chain_keyframes {k}");
    }
}

#[test]
fn keyframe_detection_finds_generator_still_runs() {
    let g = Generator::new(GeneratorParams::default()).unwrap();
    let mut cc = AdjacentColorCorrector::new();
    let mut det = KeyframeDetector::new(KeyframeParams::default()).unwrap();
    let mut keys = Vec::new();
    for t in 0..g.frames() {
        let f = cc.push(&g.frame(t).unwrap().0).unwrap();
        keys.extend(det.push(&f).unwrap());
    }
    keys.extend(det.finish());
    let found: Vec<(usize, usize)> = keys.iter().map(|k| (k.start, k.end)).collect();
    assert_eq!(found, g.still_runs());
    // the keyframe is the run average: close to the clean ground truth (up to the
    // slow colour drift that the adjacent-frame correction cannot see)
    let truth = g.clean_frame(keys[1].start).unwrap();
    assert!(psnr(&keys[1].image.data, &truth.data) > 28.0);
}

#[test]
fn closing_fills_one_pixel_hole() {
    let mut m = Mask {
        width: 9,
        height: 9,
        data: vec![false; 81],
    };
    for y in 2..7 {
        for x in 2..7 {
            m.data[y * 9 + x] = (x, y) != (4, 4);
        }
    }
    let c = close3x3(&m);
    assert!(c.data[4 * 9 + 4], "hole filled");
    assert_eq!(c.count(), 25, "square kept, nothing added outside");
}

#[test]
fn rolling_median_even_and_odd() {
    let mut r = RollingMedian::new(4, 0.0);
    for v in [4.0, 1.0, 3.0, 2.0] {
        r.push(v);
    }
    assert_eq!(r.median(), 2.5);
    r.push(10.0); // drops 4.0
    assert_eq!(r.median(), 2.5);
    let mut r = RollingMedian::new(3, 5.0);
    r.push(1.0);
    assert_eq!(r.median(), 5.0);
}

#[test]
fn illumination_division_recovers_albedo_under_a_ramp() {
    let (w, h) = (128, 72);
    let light = |x: usize| 0.75 + 0.25 * x as f32 / (w - 1) as f32;
    let paper = [0.9f32, 0.88, 0.85];
    let mut first = Raster::filled(w, h, &[0.0; 3]);
    let mut painted = Raster::filled(w, h, &[0.0; 3]);
    for y in 0..h {
        for x in 0..w {
            let p = y * w + x;
            let albedo = if (x / 9 + y / 7) % 3 == 0 {
                [0.3, 0.5, 0.2]
            } else {
                paper
            };
            for c in 0..3 {
                first.data[3 * p + c] = paper[c] * light(x);
                painted.data[3 * p + c] = albedo[c] * light(x);
            }
        }
    }
    let params = IlluminationParams::default();
    let map = illumination_from_first_frame(&first, &params).unwrap();
    let mut scale = AlbedoScale::new();
    scale.push(&first, &map).unwrap();
    scale.push(&painted, &map).unwrap();
    let rho = scale.reflectance(params.cap);
    assert!(rho <= 0.7 + 1e-6);
    let out = albedo_from_frame(&painted, &map, rho).unwrap();
    // interior (the 55-window fits): albedo·ρ/max(paper)
    let mut worst = 0.0f32;
    for y in 28..h - 28 {
        for x in 28..w - 28 {
            let p = y * w + x;
            let albedo = if (x / 9 + y / 7) % 3 == 0 {
                [0.3, 0.5, 0.2]
            } else {
                paper
            };
            for c in 0..3 {
                worst = worst.max((out.data[3 * p + c] - rho * albedo[c] / paper[0]).abs());
            }
        }
    }
    assert!(worst < 0.01, "worst albedo error {worst}");
}

#[test]
fn presets_match_table_1() {
    assert_eq!(
        preset_names(),
        vec!["rose", "egg", "eye", "apple", "cube", "candy", "cola", "graffiti"]
    );
    let cola = preset("cola").unwrap();
    assert_eq!(
        (
            cola.keyframe.lab_threshold,
            cola.keyframe.differing_pixels,
            cola.keyframe.repeats,
            cola.mask_lab_threshold,
            cola.std_threshold
        ),
        (12.0, 80, 4, 8.0, 1.0)
    );
    let g = preset("graffiti").unwrap();
    assert_eq!(
        (g.keyframe.repeats, g.mask_lab_threshold, g.std_threshold),
        (2, 4.0, 1.5)
    );
    assert!(preset("tulip").is_none());
    for p in PRESETS {
        p.keyframe.validate().unwrap();
        CleanParams::from_preset(&p).occlusion.validate().unwrap();
    }
}

/// Naive reference of the temporal adaptive bilateral filter (module doc of bilateral.rs).
fn naive_bilateral(
    src: &[[f32; 3]],
    seg: std::ops::Range<usize>,
    range: std::ops::Range<usize>,
    p: &BilateralParams,
) -> Vec<[f32; 3]> {
    let mut out = src.to_vec();
    let half = p.window / 2;
    for t in range {
        let js: Vec<usize> = (t.saturating_sub(half)..=t + half)
            .filter(|j| seg.contains(j))
            .collect();
        let mut var = 0.0f64;
        for c in 0..3 {
            let vals: Vec<f64> = js.iter().map(|&j| src[j][c] as f64 * 255.0).collect();
            let mean = vals.iter().sum::<f64>() / vals.len() as f64;
            var += vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / vals.len() as f64;
        }
        let var = (var / 3.0).clamp(0.01, (p.max_sigma_color as f64).powi(2));
        let (mut ws, mut acc) = (0.0f64, [0.0f64; 3]);
        for &j in &js {
            let d2: f64 = (0..3)
                .map(|c| ((src[j][c] as f64 - src[t][c] as f64) * 255.0).powi(2))
                .sum();
            let dt = j as f64 - t as f64;
            let w = (-dt * dt / (2.0 * (p.sigma_space as f64).powi(2)) - d2 / (2.0 * var)).exp();
            ws += w;
            for c in 0..3 {
                acc[c] += w * src[j][c] as f64;
            }
        }
        for c in 0..3 {
            out[t][c] = (acc[c] / ws) as f32;
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn bilateral_matches_naive(vals in proptest::collection::vec((0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0), 2..60), a in 0usize..60, b in 0usize..60, w in 0usize..9, sigma in 1.0f32..300.0) {
        let src: Vec<[f32; 3]> = vals.iter().map(|v| [v.0, v.1, v.2]).collect();
        let n = src.len();
        let (lo, hi) = (a.min(b) % n, (a.max(b) % n).max(a.min(b) % n) + 1);
        let seg = lo..hi;
        let range = lo + (hi - lo) / 4..hi - (hi - lo) / 4;
        let p = BilateralParams { window: 2 * w + 1, sigma_space: sigma, max_sigma_color: 20.0 };
        let mut fast = src.clone();
        adaptive_bilateral(&src, &mut fast, seg.clone(), range.clone(), &p);
        let naive = naive_bilateral(&src, seg, range, &p);
        for (x, y) in fast.iter().zip(&naive) {
            for c in 0..3 {
                prop_assert!((x[c] - y[c]).abs() <= 1e-5, "{x:?} vs {y:?}");
            }
        }
    }
}

fn step_series(old: [f32; 3], new: [f32; 3], change: usize, n: usize) -> Vec<[f32; 3]> {
    (0..n).map(|t| if t < change { old } else { new }).collect()
}

#[test]
fn either_side_window_shows_a_lasting_change_at_once() {
    let lab = step_series([50.0, 0.0, 0.0], [80.0, 10.0, -5.0], 12, 30);
    let either = unstable_samples(&lab, 7, 1.0, StdWindow::EitherSide);
    assert!(either.iter().all(|&u| !u), "{either:?}");
    let centred = unstable_samples(&lab, 7, 1.0, StdWindow::Centred);
    let flagged: Vec<usize> = (0..30).filter(|&t| centred[t]).collect();
    assert_eq!(flagged, (9..15).collect::<Vec<_>>());
}

#[test]
fn either_side_window_flags_a_passing_hand() {
    let mut lab = vec![[50.0, 0.0, 0.0]; 30];
    for v in &mut lab[10..13] {
        *v = [70.0, 15.0, 20.0];
    }
    let u = unstable_samples(&lab, 7, 1.0, StdWindow::EitherSide);
    let flagged: Vec<usize> = (0..30).filter(|&t| u[t]).collect();
    assert_eq!(flagged, vec![10, 11, 12]);
}

fn rgb(v: f32) -> [f32; 3] {
    [v, v, v]
}

#[test]
fn both_ways_fill_keeps_the_past_over_unchanged_paint() {
    let mut vals: Vec<[f32; 3]> = (0..20).map(|_| rgb(0.5)).collect();
    for v in &mut vals[8..12] {
        *v = [0.9, 0.6, 0.4];
    }
    let lab: Vec<[f32; 3]> = vals.iter().map(|&v| lab8_from_rgb(v)).collect();
    let unstable: Vec<bool> = (0..20).map(|t| (8..12).contains(&t)).collect();
    let fixed = vec![false; 20];
    let mut a = vals.clone();
    let mut b = vals.clone();
    assert_eq!(repair_unstable(&mut a, &unstable, &fixed, 9), 4);
    assert_eq!(
        repair_unstable_both_ways(&mut b, &lab, &unstable, &fixed, 9, 8.0),
        4
    );
    assert_eq!(a, b);
    assert!(b.iter().all(|&v| v == rgb(0.5)));
}

#[test]
fn both_ways_fill_switches_to_paint_laid_under_the_hand() {
    // Old paint, hand over frames 8..13, new paint visible from 13 on.
    let mut vals: Vec<[f32; 3]> = (0..24)
        .map(|t| if t < 13 { rgb(0.8) } else { rgb(0.3) })
        .collect();
    for v in &mut vals[8..13] {
        *v = [0.9, 0.6, 0.4];
    }
    let lab: Vec<[f32; 3]> = vals.iter().map(|&v| lab8_from_rgb(v)).collect();
    let fixed = vec![false; 24];
    // No sample of the run shows the new paint: switch half-way (8..11 old, 11..13 new).
    let unstable: Vec<bool> = (0..24).map(|t| (8..13).contains(&t)).collect();
    let mut v1 = vals.clone();
    repair_unstable_both_ways(&mut v1, &lab, &unstable, &fixed, 9, 8.0);
    let want: Vec<[f32; 3]> = (0..24)
        .map(|t| if t < 11 { rgb(0.8) } else { rgb(0.3) })
        .collect();
    assert_eq!(v1, want);
    // The run also holds two samples that already show the new paint: switch there.
    let unstable: Vec<bool> = (0..24).map(|t| (8..15).contains(&t)).collect();
    let mut v2 = vals.clone();
    repair_unstable_both_ways(&mut v2, &lab, &unstable, &fixed, 9, 8.0);
    let want: Vec<[f32; 3]> = (0..24)
        .map(|t| if t < 13 { rgb(0.8) } else { rgb(0.3) })
        .collect();
    assert_eq!(v2, want);
    // Fixed samples are never changed and always enter the histories.
    let mut fixed = vec![false; 24];
    fixed[9] = true;
    let mut v3 = vals.clone();
    repair_unstable_both_ways(&mut v3, &lab, &unstable, &fixed, 9, 8.0);
    assert_eq!(v3[9], vals[9]);
}
