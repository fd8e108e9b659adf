//! The appearance step (ToonSynth §3.2, Fig. 8): linearly blended textures lose the
//! exemplars' fine detail; StyLit guided by G_seg and G_app brings it back.

mod common;

use inkgraph_raster::Raster;
use inkgraph_register::arap::ArapParams;
use inkgraph_toon::analysis::analyse_frame;
use inkgraph_toon::appearance::{over_white, synthesize, AppearanceParams};
use inkgraph_toon::exemplar::{draw_frame, stylize, Style};
use inkgraph_toon::pose2::Pose2;
use inkgraph_toon::rig::Motion2;
use inkgraph_toon::synthesis::{tuple, Ladder, Synthesizer};

/// Mean absolute Laplacian of the luminance over pixels labelled inside (not near the
/// outline: all 4-neighbours inside too): the texture-detail measure.
fn detail(img: &Raster, labels: &[u8]) -> f64 {
    let rgb = over_white(img);
    let (w, h) = (rgb.width, rgb.height);
    let lum = |x: usize, y: usize| {
        let p = rgb.pixel(x, y);
        0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64
    };
    let (mut s, mut n) = (0.0, 0);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let l = labels[y * w + x];
            if l == 0
                || [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)]
                    .iter()
                    .any(|&(a, b)| labels[b * w + a] != l)
            {
                continue;
            }
            s += (4.0 * lum(x, y) - lum(x - 1, y) - lum(x + 1, y) - lum(x, y - 1) - lum(x, y + 1))
                .abs();
            n += 1;
        }
    }
    s / n as f64
}

#[test]
#[allow(clippy::needless_range_loop)]
fn stylit_restores_the_detail_that_blending_smooths_away() {
    let (p, texture, masks) = common::puppet("char2");
    let style = Style {
        squash: 0.0,
        boil: 0.3,
        ..Style::default()
    };
    let rest = Pose2::from_positions(&p.skeleton, &p.rest_joints);
    // Four exemplar frames of one still pose: only the boiling brush marks differ.
    let so = Motion2 {
        skeleton: p.skeleton.clone(),
        fps: 24.0,
        frames: vec![rest.positions(&p.skeleton); 4],
    };
    let sp = stylize(&so, &style, None).unwrap();
    let mut frames = vec![];
    let mut tuples = vec![];
    for f in 0..4 {
        let ex = draw_frame(&p, &texture, &masks, &sp[f], f, &style)
            .unwrap()
            .rendered;
        let a = analyse_frame(
            &p,
            &texture,
            &masks,
            &rest,
            &ex.rgba,
            &ex.labels,
            &ArapParams::default(),
        )
        .unwrap();
        tuples.push(tuple(&p, &ex.rgba, &ex.labels, &a, &texture, &masks).unwrap());
        frames.push(ex);
    }
    let synth = Synthesizer::new(&p, &tuples).unwrap();
    let votes: Vec<(usize, f64)> = (0..4).map(|i| (i, 0.25)).collect();
    let blended = synth
        .frame(&rest, &votes, Ladder::Texture, &texture, &masks)
        .unwrap()
        .rendered;
    let sources: Vec<_> = frames.iter().zip(&votes).map(|(f, v)| (f, v.1)).collect();
    let out = synthesize(&sources, &blended, &AppearanceParams::default()).unwrap();
    let (de, db, ds) = (
        detail(&frames[0].rgba, &frames[0].labels),
        detail(&blended.rgba, &blended.labels),
        detail(&out, &blended.labels),
    );
    eprintln!("texture detail: exemplar {de:.4}, blended {db:.4}, StyLit {ds:.4}");
    assert!(
        db < 0.8 * de,
        "blending should smooth the marks: {db} vs {de}"
    );
    assert!(
        (ds - de).abs() < 0.5 * (db - de).abs(),
        "StyLit {ds} should be nearer the exemplar {de} than the blend {db}"
    );
}
