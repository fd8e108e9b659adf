//! Analysis of generated exemplar frames with a known stylized pose (ToonSynth §3.1): the
//! layered ARAP registration from the skinned source pose recovers S_p.

mod common;

use inkgraph_register::arap::ArapParams;
use inkgraph_toon::analysis::analyse_frame;
use inkgraph_toon::exemplar::{draw_frame, stylize, Style};
use inkgraph_toon::metrics::joint_rms;
use inkgraph_toon::pose2::Pose2;
use inkgraph_toon::rig::Motion2;

/// A clip from the puppet's rest pose with limbs swinging by up to ±0.35 rad.
fn swing_clip(p: &inkgraph_toon::puppet::Puppet, n: usize) -> Motion2 {
    let rest = Pose2::from_positions(&p.skeleton, &p.rest_joints);
    let frames = (0..n)
        .map(|f| {
            let t = f as f64 / n as f64 * std::f64::consts::TAU;
            let mut q = rest.clone();
            for (j, name) in p.skeleton.names.iter().enumerate() {
                let amp = match name.as_str() {
                    "left_elbow" | "right_hand" => 0.35,
                    "right_elbow" | "left_knee" => -0.25,
                    "right_knee" | "left_hand" => 0.2,
                    _ => 0.0,
                };
                q.angle[j] += amp * t.sin();
            }
            q.positions(&p.skeleton)
        })
        .collect();
    Motion2 {
        skeleton: p.skeleton.clone(),
        fps: 24.0,
        frames,
    }
}

#[test]
fn the_stylized_pose_is_recovered_within_3_px() {
    let (p, texture, masks) = common::puppet("char2");
    let so = swing_clip(&p, 16);
    let style = Style {
        squash: 0.0,
        ..Style::default()
    };
    let sp = stylize(&so, &style, None).unwrap();
    for f in [3, 11] {
        let ex = draw_frame(&p, &texture, &masks, &sp[f], f, &style).unwrap();
        let so_pose = Pose2::from_positions(&p.skeleton, &so.frames[f]);
        let a = analyse_frame(
            &p,
            &texture,
            &masks,
            &so_pose,
            &ex.rendered.rgba,
            &ex.rendered.labels,
            &ArapParams::default(),
        )
        .unwrap();
        let truth = sp[f].positions(&p.skeleton);
        let (before, after) = (
            joint_rms(&so.frames[f], &truth),
            joint_rms(&a.joints, &truth),
        );
        eprintln!("frame {f}: joint RMS error S_o {before:.2} px, analysed S_p {after:.2} px");
        assert!(
            before > 4.0,
            "the stylization must move joints for the test to mean anything ({before})"
        );
        assert!(after <= 3.0, "frame {f}: {after:.2} px");
        assert!(after < 0.5 * before);
    }
}

#[test]
fn a_layer_missing_from_the_segmentation_is_named() {
    let (p, texture, masks) = common::puppet("char1");
    let rest = Pose2::from_positions(&p.skeleton, &p.rest_joints);
    let ex = draw_frame(&p, &texture, &masks, &rest, 0, &Style::default()).unwrap();
    let head = p.layers.iter().position(|l| l.name == "head").unwrap();
    let labels: Vec<u8> = ex
        .rendered
        .labels
        .iter()
        .map(|&l| if l as usize == head + 1 { 1 } else { l })
        .collect();
    let e = analyse_frame(
        &p,
        &texture,
        &masks,
        &rest,
        &ex.rendered.rgba,
        &labels,
        &ArapParams::default(),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("layer `head` is missing from the segmentation"),
        "{e}"
    );
}
