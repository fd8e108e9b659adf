//! Analysis and synthesis against the artist model's ground truth: sub-sequences, the
//! damping ξ, registration of drawn frames onto their proxies, synthesis of a source
//! from itself, determinism across thread counts.

use inkgraph_rigid::analysis::{analyse, Analysed, AnalysisParams};
use inkgraph_rigid::matching::{xi, MatchParams};
use inkgraph_rigid::metrics::iou;
use inkgraph_rigid::style::{draw_all, true_deformation, truth_frames, Style};
use inkgraph_rigid::subseq::{stitch_weights, subsequences};
use inkgraph_rigid::synth::{synthesize, Database, SynthParams};
use inkgraph_rigid::{presets, simulate, Event, EventOptions, Other, Trajectory};

fn sim(i: usize) -> Trajectory {
    simulate(&presets::ball_database()[i], &EventOptions::default()).unwrap()
}

fn with_events(frames: usize, keys: &[usize]) -> Trajectory {
    let mut t = simulate(
        &presets::bouncing_ball(60.0, 0.0, frames),
        &EventOptions::default(),
    )
    .unwrap();
    t.events = keys
        .iter()
        .map(|&frame| Event {
            frame,
            body: 0,
            other: Other::Obstacle(0),
            point: [0.0; 2],
            normal: [0.0, -1.0],
            impulse: 1.0,
            approach: 100.0,
        })
        .collect();
    t
}

#[test]
fn subsequences_reach_two_thirds_to_the_neighbouring_events() {
    let t = with_events(60, &[10, 25, 40]);
    let s = subsequences(&t, 0);
    assert_eq!(
        s.iter()
            .map(|x| (x.start, x.key, x.end))
            .collect::<Vec<_>>(),
        vec![(0, 10, 20), (15, 25, 35), (30, 40, 59)]
    );
    // N_1 = ⅔·#(e_0, e_2) = ⅔·30 = 20 intervals, 21 frames.
    assert_eq!(s[1].len(), 21);
    // Stitching in the overlap 15..=20: weights sum to 1, the earlier one fades out.
    let mut last = 1.0;
    for f in 15..=20 {
        let w = stitch_weights(&s, f);
        assert_eq!(w.len(), 2, "frame {f}");
        assert!((w[0].1 + w[1].1 - 1.0).abs() < 1e-12);
        assert!(w[0].1 < last);
        last = w[0].1;
    }
    assert_eq!(stitch_weights(&s, 12), vec![(0, 1.0)]);
}

#[test]
fn a_scene_without_events_is_one_subsequence() {
    let t = with_events(30, &[]);
    let s = subsequences(&t, 0);
    assert_eq!(s.len(), 1);
    assert_eq!((s[0].start, s[0].end, s[0].event), (0, 29, false));
}

#[test]
fn damping_is_the_speed_ratio_capped_and_a_still_target_is_not_damped() {
    let p = MatchParams::default();
    assert!((xi(100.0, 400.0, &p) - 0.25).abs() < 1e-12);
    assert_eq!(xi(400.0, 100.0, &p), 1.0);
    assert_eq!(xi(100.0, 0.0, &p), 1.0);
    let off = MatchParams {
        damping: false,
        ..p
    };
    assert_eq!(xi(100.0, 400.0, &off), 1.0);
}

/// Largest normal and full distance (px) between the outline images of the unit circle
/// under two normalized deformations, for a body of size `s`.
fn outline_error(
    a: &inkgraph_register::quadratic::Quadratic,
    b: &inkgraph_register::quadratic::Quadratic,
    s: f64,
) -> (f64, f64) {
    let (mut en, mut ea) = (0.0f64, 0.0f64);
    for k in 0..64 {
        let ang = std::f64::consts::TAU * k as f64 / 64.0;
        let u = [ang.cos(), ang.sin()];
        let (x, y) = (a.apply(u), b.apply(u));
        let r = [(x[0] - y[0]) * s, (x[1] - y[1]) * s];
        en = en.max((r[0] * u[0] + r[1] * u[1]).abs());
        ea = ea.max(r[0].hypot(r[1]));
    }
    (en, ea)
}

#[test]
fn registration_recovers_the_artist_models_deformation_along_the_outline() {
    // Source 1 (not the one looked at while writing the fit), around its first impact.
    let t = sim(1);
    let style = Style::default();
    let drawn = draw_all(&t, 1, &style, [256, 256]);
    let e = t.events[0].frame;
    for f in [e - 2, e, e + 1, e + 6] {
        let a = analyse(&t, &drawn[f], &AnalysisParams::default()).unwrap();
        let truth = true_deformation(&t, 0, f, &style);
        let (en, ea) = outline_error(&a.d, &truth, 20.0);
        let (rn, _) = outline_error(
            &inkgraph_register::quadratic::Quadratic::identity(),
            &truth,
            20.0,
        );
        // A circle's outline fixes its normal motion (≤ 0.6 px of the artist's up to
        // several px); the tangential part only up to the ridge.
        assert!(
            en <= 0.6,
            "frame {f}: normal error {en:.2} px (unregistered {rn:.2} px)"
        );
        assert!(ea <= 2.0, "frame {f}: full error {ea:.2} px");
    }
}

fn database(
    sources: &[Trajectory],
    style: &Style,
    size: [usize; 2],
) -> (Vec<inkgraph_rigid::analysis::Drawn>, Vec<Analysed>) {
    let drawn: Vec<_> = sources
        .iter()
        .enumerate()
        .flat_map(|(i, t)| draw_all(t, i, style, size))
        .collect();
    let analysed = drawn
        .iter()
        .map(|d| analyse(&sources[d.source], d, &AnalysisParams::default()).unwrap())
        .collect();
    (drawn, analysed)
}

#[test]
fn a_source_synthesized_from_itself_matches_its_drawings_and_beats_the_proxy() {
    let size = [256, 256];
    let style = Style::rubbery();
    let sources = vec![simulate(
        &presets::bouncing_ball(60.0, 60.0, 30),
        &EventOptions::default(),
    )
    .unwrap()];
    let (drawn, analysed) = database(&sources, &style, size);
    let db = Database {
        sources: &sources,
        drawn: &drawn,
        analysed: &analysed,
    };
    let p = SynthParams {
        residual: false,
        augment: false,
        matching: MatchParams {
            k: 1,
            ..MatchParams::default()
        },
        ..SynthParams::default()
    };
    let out = synthesize(&sources[0], &db, size, &p).unwrap();
    let (truth, _) = truth_frames(&sources[0], &style, size);
    let (mut d_mean, mut proxy_mean) = (0.0, 0.0);
    for (f, tr) in truth.iter().enumerate() {
        let proxy = inkgraph_rigid::render::proxy_frame(&sources[0], f, size, false);
        let (d, pr) = (iou(&out.d_only[f], tr), iou(&proxy, tr));
        assert!(d >= 0.9, "frame {f}: IoU {d:.3}");
        d_mean += d / 30.0;
        proxy_mean += pr / 30.0;
        // K = 1 and Diff = 0: the frame's own exemplar, at full weight.
        let row = out.rows.iter().find(|r| r.frame == f).unwrap();
        assert!(
            row.neighbours
                .iter()
                .any(|n| n.exemplar_frame == f && n.weight > 0.99),
            "frame {f}: {:?}",
            row.neighbours
        );
    }
    assert!(
        d_mean > proxy_mean + 0.02,
        "D only {d_mean:.3} vs proxy {proxy_mean:.3}"
    );
}

#[test]
fn synthesis_gives_the_same_bytes_at_one_and_two_threads() {
    let size = [96, 96];
    let style = Style::default();
    let sources = vec![simulate(
        &presets::bouncing_ball(60.0, 60.0, 20),
        &EventOptions::default(),
    )
    .unwrap()];
    let (drawn, analysed) = database(&sources, &style, size);
    let target = simulate(
        &presets::bouncing_ball(80.0, 40.0, 20),
        &EventOptions::default(),
    )
    .unwrap();
    let db = Database {
        sources: &sources,
        drawn: &drawn,
        analysed: &analysed,
    };
    let p = SynthParams {
        scales: vec![0.6, 1.0],
        ..SynthParams::default()
    };
    let run = |n: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap();
        pool.install(|| synthesize(&target, &db, size, &p).unwrap())
    };
    let (a, b) = (run(1), run(2));
    for f in 0..target.frames() {
        assert_eq!(a.d_r[f].data, b.d_r[f].data, "frame {f}");
        assert_eq!(a.d_only[f].data, b.d_only[f].data, "frame {f}");
    }
}
