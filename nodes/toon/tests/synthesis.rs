//! ToonSynth end to end on generated data with ground truth (thesis ch. 6 §3): exemplars
//! drawn by the artist model over a source clip are analysed; a different target clip is
//! synthesized by search, vote and blending, and compared with the artist model's own
//! drawing of the target (the analogy's T_s).

mod common;

use inkgraph_toon::exemplar::{draw_frame, stylize, Style};
use inkgraph_toon::metrics::{joint_rms, silhouette_iou};
use inkgraph_toon::pose2::Pose2;
use inkgraph_toon::search::{search, vote};
use inkgraph_toon::synthesis::{Ladder, Synthesizer};

#[test]
fn a_new_motion_is_synthesized_in_the_exemplars_style() {
    let (p, texture, masks) = common::puppet("char1");
    let style = Style {
        squash: 0.0,
        ..Style::default()
    };
    let so = common::swing(&p, 12, 1.0, 0.0);
    let reference = Pose2::from_positions(&p.skeleton, &p.rest_joints);
    let sp = stylize(&so, &style, Some(&reference)).unwrap();
    let tuples: Vec<_> =
        common::analysed(&p, &texture, &masks, &so, &sp, 0..so.frames.len(), &style)
            .into_iter()
            .map(|(_, _, t)| t)
            .collect();
    let synth = Synthesizer::new(&p, &tuples).unwrap();
    // The target: a smaller, later swing, stylized by the same artist model (the truth).
    let to = common::swing(&p, 10, 0.8, 1.1);
    let truth_poses = stylize(&to, &style, Some(&reference)).unwrap();
    let matches: Vec<usize> = search(&so, &to, 4)
        .unwrap()
        .into_iter()
        .map(|m| m.0)
        .collect();
    let votes = vote(&matches, 4, so.frames.len());
    let mut sums = [(0.0, 0.0); 4];
    for k in [2, 5, 8] {
        let truth = draw_frame(&p, &texture, &masks, &truth_poses[k], k + 100, &style)
            .unwrap()
            .rendered;
        let target = Pose2::from_positions(&p.skeleton, &to.frames[k]);
        let tj = truth_poses[k].positions(&p.skeleton);
        let unstyled = joint_rms(&to.frames[k], &tj);
        for (s, ladder) in [
            Ladder::Skeleton,
            Ladder::Arap,
            Ladder::Residual,
            Ladder::Texture,
        ]
        .into_iter()
        .enumerate()
        {
            let out = synth
                .frame(&target, &votes[k], ladder, &texture, &masks)
                .unwrap();
            let (e, o) = (
                joint_rms(&out.joints, &tj),
                silhouette_iou(&out.rendered.labels, &truth.labels),
            );
            eprintln!("target frame {k} {ladder:?}: joint RMS {e:.2} px (unstylized {unstyled:.2}), silhouette IoU {o:.4}");
            sums[s].0 += e / 3.0;
            sums[s].1 += o / 3.0;
        }
    }
    for (s, (e, o)) in sums.iter().enumerate() {
        assert!(*e <= 3.0, "ladder step {s}: mean joint error {e:.2} px");
        assert!(*o >= 0.9, "ladder step {s}: mean IoU {o:.4}");
    }
}

/// A source frame synthesized from its own tuple alone reproduces its exemplar, and the
/// ARAP shapes P_d reproduce it better than the skeleton alone. (The residual step P_r is
/// measured but not asserted: on this case it lowers the IoU, 0.990 → 0.985; see the
/// crate README.)
#[test]
fn a_source_frame_is_reproduced_from_its_own_tuple() {
    let (p, texture, masks) = common::puppet("char1");
    let style = Style {
        squash: 0.0,
        wobble: 0.5,
        ..Style::default()
    };
    let so = common::swing(&p, 12, 1.0, 0.0);
    let reference = Pose2::from_positions(&p.skeleton, &p.rest_joints);
    let sp = stylize(&so, &style, Some(&reference)).unwrap();
    let f = 3;
    let (ex, _, t) = common::analysed(&p, &texture, &masks, &so, &sp, [f], &style).remove(0);
    let so_pose = Pose2::from_positions(&p.skeleton, &so.frames[f]);
    let tuples = vec![t];
    let synth = Synthesizer::new(&p, &tuples).unwrap();
    let mut got = Vec::new();
    for ladder in [Ladder::Skeleton, Ladder::Arap, Ladder::Residual] {
        let out = synth
            .frame(&so_pose, &[(0, 1.0)], ladder, &texture, &masks)
            .unwrap();
        let o = silhouette_iou(&out.rendered.labels, &ex.labels);
        eprintln!("{ladder:?}: IoU with the exemplar {o:.4}");
        got.push(o);
    }
    assert!(
        got[1] > got[0] + 0.002,
        "ARAP {:.4} against the skeleton {:.4}",
        got[1],
        got[0]
    );
    assert!(got[2] > 0.95);
}

/// The residual of a layer whose rectified colours are the template's moved by a known
/// shift is that shift (the sign: the template's vertices move onto the frame's content).
#[test]
fn the_residual_of_a_shifted_layer_is_the_shift() {
    let (p, texture, masks) = common::puppet("char1");
    let k = p.layers.iter().position(|l| l.name == "torso").unwrap();
    let (w, h) = (texture.width, texture.height);
    let mut moved = inkgraph_raster::Raster::new(w, h, 4);
    for y in 0..h {
        for x in 3..w {
            let (i, j) = (y * w + x, y * w + x - 3);
            let a = masks[k].data[j] * texture.data[j * 4 + 3];
            moved.data[i * 4..i * 4 + 3].copy_from_slice(&texture.data[j * 4..j * 4 + 3]);
            moved.data[i * 4 + 3] = a;
        }
    }
    let none = inkgraph_raster::Raster::new(w, h, 1);
    let r = inkgraph_toon::residual::residual(&p.layers[k], &moved, &none, &texture, &masks[k])
        .unwrap();
    let mean = r.iter().fold([0.0; 2], |a, d| {
        [a[0] + d[0] / r.len() as f64, a[1] + d[1] / r.len() as f64]
    });
    eprintln!("mean residual {mean:?}");
    assert!(
        (mean[0] - 3.0).abs() < 0.5 && mean[1].abs() < 0.5,
        "{mean:?}"
    );
}
