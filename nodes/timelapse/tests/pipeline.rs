//! End-to-end cleaning of a generated occluded time-lapse against its ground truth.
#![allow(clippy::needless_range_loop)]

use inkgraph_timelapse::*;

struct Video {
    obs: Vec<Raster>,
    truth: Vec<Raster>,
    occ: Vec<Vec<bool>>,
    runs: Vec<(usize, usize)>,
}

fn video(params: GeneratorParams) -> Video {
    let g = Generator::new(params).unwrap();
    let (mut obs, mut truth, mut occ) = (Vec::new(), Vec::new(), Vec::new());
    for t in 0..g.frames() {
        let (o, gt) = g.frame(t).unwrap();
        obs.push(o);
        truth.push(gt.clean);
        occ.push(gt.occluder);
    }
    Video {
        obs,
        truth,
        occ,
        runs: g.still_runs(),
    }
}

/// PSNR of the ground truth shown `lag` frames late inside the gaps between still runs
/// (never earlier than the end of the previous run): the best any cleaning can do when
/// it reveals each paint change `lag` frames after it happens.
fn delayed_truth_psnr(v: &Video, lag: usize) -> f64 {
    let n = v.truth.len();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for t in 0..n {
        let prev_end = v.runs.iter().filter(|r| r.1 < t).map(|r| r.1).max();
        let u = match prev_end {
            Some(e) => t.saturating_sub(lag).max(e),
            None => t,
        };
        a.extend_from_slice(&v.truth[u].data);
        b.extend_from_slice(&v.truth[t].data);
    }
    psnr(&a, &b)
}

#[test]
fn cleaning_meets_the_keyframe_and_occluder_targets() {
    let v = video(GeneratorParams::default());
    let params = CleanParams::default();
    let out = clean_video(&v.obs, &params).unwrap();
    let found: Vec<(usize, usize)> = out.keyframes.iter().map(|k| (k.start, k.end)).collect();
    assert_eq!(found, v.runs);
    let e = evaluate(&out.cleaned, &v.truth, &v.obs, &v.occ, &v.runs, 10.0).unwrap();
    let input = evaluate(&v.obs, &v.truth, &v.obs, &v.occ, &v.runs, 10.0).unwrap();
    let base = temporal_median_baseline(&v.obs, 15).unwrap();
    let eb = evaluate(&base, &v.truth, &v.obs, &v.occ, &v.runs, 10.0).unwrap();
    let lag = params.occlusion.std_window / 2;
    let late = delayed_truth_psnr(&v, lag);
    let mut literal = params;
    literal.occlusion.window = StdWindow::Centred;
    literal.occlusion.fill = RepairFill::Past;
    let out_lit = clean_video(&v.obs, &literal).unwrap();
    let el = evaluate(&out_lit.cleaned, &v.truth, &v.obs, &v.occ, &v.runs, 10.0).unwrap();
    let show = |name: &str, e: &Evaluation| {
        println!(
            "{name:<32}: PSNR all {:.2} dB, keyframes {:.2} dB, occluder survival {:.3}% (occluded samples wrong {:.3}%) of {}",
            e.psnr_all,
            e.psnr_keyframes,
            100.0 * e.occluder_survival,
            100.0 * e.occluded_wrong,
            e.occluder_pixels
        )
    };
    show("tan2015 (either-side, past+future)", &e);
    show("tan2015 literal (centred, past)", &el);
    show("temporal median15", &eb);
    show("input", &input);
    println!("truth {lag} frames late (the centred window's lag): PSNR all {late:.2} dB");
    // The targets (measured, seed 1, 64x64x120: 31.7 dB overall, 46.7 dB at
    // keyframes, 0 % occluder survival).
    assert!(e.psnr_keyframes >= 35.0, "{e:?}");
    assert!(e.occluder_survival < 0.005, "{e:?}");
    assert!(e.psnr_all >= 30.0, "{e:?}");
    // The literal reading lags every change by the half window and repairs paint laid
    // down under the hand from the past: it stays below the truth shown that late.
    assert!(late < 30.0, "{late}");
    assert!(el.psnr_all < e.psnr_all - 3.0, "{el:?} vs {e:?}");
    assert!(e.psnr_all > input.psnr_all + 8.0);
    // Against the baseline: far better everywhere.
    assert!(e.psnr_all > eb.psnr_all + 4.0);
    assert!(e.psnr_keyframes > eb.psnr_keyframes + 10.0);
    assert!(e.occluded_wrong < eb.occluded_wrong / 2.0);
    assert!(out
        .albedo
        .iter()
        .all(|f| f.data.iter().all(|&x| (0.0..=1.0).contains(&x))));
}

#[test]
fn without_drift_keyframes_are_near_exact() {
    let v = video(GeneratorParams {
        drift: 0.0,
        ..Default::default()
    });
    let out = clean_video(&v.obs, &CleanParams::default()).unwrap();
    let e = evaluate(&out.cleaned, &v.truth, &v.obs, &v.occ, &v.runs, 10.0).unwrap();
    println!(
        "no drift: PSNR all {:.2} dB, keyframes {:.2} dB",
        e.psnr_all, e.psnr_keyframes
    );
    assert!(e.psnr_keyframes > 45.0, "{e:?}");
}

#[test]
fn result_does_not_depend_on_thread_count() {
    let v = video(GeneratorParams {
        width: 40,
        height: 32,
        frames: 80,
        strokes: 6,
        seed: 5,
        ..Default::default()
    });
    let params = CleanParams {
        tile_pixels: pipeline::TilePixels(300),
        ..Default::default()
    };
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| clean_video(&v.obs, &params).unwrap())
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a.cleaned, b.cleaned);
    assert_eq!(a.albedo, b.albedo);
}
