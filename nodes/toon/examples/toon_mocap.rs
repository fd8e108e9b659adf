//! ToonSynth on real motion capture: an exemplar drawn by the artist model over the
//! neutral walk of the shared CMU-skeleton clips, applied to the strutting walk. Prints
//! the per-frame joint error and silhouette IoU against the artist model's own drawing of
//! the target (the analogy's truth) at each rung of the ladder, and writes a contact sheet
//! (rows: skeleton only, + ARAP, + blended texture, + StyLit, truth).
//!
//! `cargo run --release -p inkgraph-toon --example toon_mocap -- MOCAP_DIR PUPPET_DIR OUT.png`
//! with `MOCAP_DIR` = `../shared/data/mocap/xia_cmu_skeleton` and `PUPPET_DIR` =
//! `nodes/toon/data/char1`.

#[path = "../tests/common/mod.rs"]
mod common;

use inkgraph_raster::Raster;
use inkgraph_toon::appearance::{over_white, synthesize, AppearanceParams};
use inkgraph_toon::bvh::{parse, BvhLimits};
use inkgraph_toon::exemplar::{draw_frame, stylize, Style};
use inkgraph_toon::metrics::{joint_rms, silhouette_iou};
use inkgraph_toon::motion::Motion3;
use inkgraph_toon::pose2::{retarget_onto, Pose2};
use inkgraph_toon::puppet::Puppet;
use inkgraph_toon::rig::{bind, bone_lengths_3d, project, Camera, JointMap, Motion2, View};
use inkgraph_toon::search::{search, vote};
use inkgraph_toon::synthesis::{Ladder, Synthesizer};

fn motion(path: &std::path::Path) -> Motion3 {
    let text = std::fs::read_to_string(path).unwrap();
    let m = Motion3::from_bvh(
        &parse(&path.display().to_string(), &text, BvhLimits::default()).unwrap(),
    );
    m.resample(24.0, 1.0).unwrap()
}

/// The clip retargeted onto the puppet: its bone angles and vertical bob, the drawing's
/// proportions, the root kept above the drawing's root horizontally.
fn onto(p: &Puppet, m: &Motion3, cam: &Camera, map: (&JointMap, &str)) -> Motion2 {
    let rig = bind(map.0, "cmu.ron", map.1, &m.skeleton).unwrap();
    let m2 = project(m, &rig, cam);
    let l3 = bone_lengths_3d(m, &rig);
    let rest = Pose2::from_positions(&p.skeleton, &p.rest_joints);
    let y0 = m2.frames[0][0][1];
    let frames = m2
        .frames
        .iter()
        .map(|f| {
            let mut fp = Pose2::from_positions(&p.skeleton, f);
            fp.root = [p.rest_joints[0][0], p.rest_joints[0][1] + fp.root[1] - y0];
            retarget_onto(&rest, &fp, &l3, cam.scale).positions(&p.skeleton)
        })
        .collect();
    Motion2 {
        skeleton: p.skeleton.clone(),
        fps: m2.fps,
        frames,
    }
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let (dir, pdir, out) = (std::path::Path::new(&a[1]), &a[2], &a[3]);
    let name = std::path::Path::new(pdir)
        .file_name()
        .unwrap()
        .to_str()
        .unwrap()
        .to_string();
    let (p, texture, masks) = common::puppet(&name);
    let map_text = std::fs::read_to_string(common::data("joint_maps/cmu.ron")).unwrap();
    let map = JointMap::parse("cmu.ron", &map_text).unwrap();
    let (src3, tgt3) = (
        motion(&dir.join("neutral_01_000.bvh")),
        motion(&dir.join(std::env::var("TOON_TARGET").unwrap_or("strutting_01_000.bvh".into()))),
    );
    let cam = Camera::fit(
        View::Right,
        &[&src3, &tgt3],
        p.width as f64,
        p.height as f64,
        0.05,
    )
    .unwrap();
    let (so, to) = (
        onto(&p, &src3, &cam, (&map, &map_text)),
        onto(&p, &tgt3, &cam, (&map, &map_text)),
    );
    let style = match std::env::var("TOON_SQUASH") {
        Ok(v) => Style {
            squash: v.parse().unwrap(),
            ..Style::default()
        },
        Err(_) => Style::default(),
    };
    // One reference for source and target: the source clip's first pose.
    let reference = Pose2::from_positions(&p.skeleton, &so.frames[0]);
    let sp = stylize(&so, &style, Some(&reference)).unwrap();
    let n_src = so.frames.len().min(48);
    let so = Motion2 {
        frames: so.frames[..n_src].to_vec(),
        ..so
    };
    let (mut shown, mut tuples, mut analysis_err) = (vec![], vec![], vec![]);
    for (f, (ex, an, t)) in common::analysed(&p, &texture, &masks, &so, &sp, 0..n_src, &style)
        .into_iter()
        .enumerate()
    {
        let truth = sp[f].positions(&p.skeleton);
        analysis_err.push((
            joint_rms(&an.joints, &truth),
            joint_rms(&so.frames[f], &truth),
        ));
        tuples.push(t);
        shown.push(ex);
    }
    let synth = Synthesizer::new(&p, &tuples).unwrap();
    let n_tgt = to.frames.len().min(24);
    let to = Motion2 {
        frames: to.frames[..n_tgt].to_vec(),
        ..to
    };
    let truth = stylize(&to, &style, Some(&reference)).unwrap();
    let votes = vote(
        &search(&so, &to, 4)
            .unwrap()
            .into_iter()
            .map(|m| m.0)
            .collect::<Vec<_>>(),
        4,
        n_src,
    );
    let rungs = [
        Ladder::Skeleton,
        Ladder::Arap,
        Ladder::Residual,
        Ladder::Texture,
    ];
    let mut sums = vec![(0.0, 0.0); rungs.len()];
    let picks = [4, 10, 16, 22];
    let (w, h) = (p.width, p.height);
    let mut sheet = Raster::filled(w * picks.len(), h * 5, &[1.0, 1.0, 1.0]);
    let mut put = |img: &Raster, col: usize, row: usize| {
        let rgb = over_white(img);
        for y in 0..h {
            for x in 0..w {
                sheet
                    .pixel_mut(col * w + x, row * h + y)
                    .copy_from_slice(rgb.pixel(x, y));
            }
        }
    };
    let unstyled: f64 = (0..n_tgt)
        .map(|k| joint_rms(&to.frames[k], &truth[k].positions(&p.skeleton)))
        .sum::<f64>()
        / n_tgt as f64;
    for k in 0..n_tgt {
        let tr = draw_frame(&p, &texture, &masks, &truth[k], 1000 + k, &style)
            .unwrap()
            .rendered;
        let tj = truth[k].positions(&p.skeleton);
        let target = Pose2::from_positions(&p.skeleton, &to.frames[k]);
        let col = picks.iter().position(|&c| c == k);
        for (s, &rung) in rungs.iter().enumerate() {
            let o = synth
                .frame(&target, &votes[k], rung, &texture, &masks)
                .unwrap();
            sums[s].0 += joint_rms(&o.joints, &tj) / n_tgt as f64;
            sums[s].1 += silhouette_iou(&o.rendered.labels, &tr.labels) / n_tgt as f64;
            if let Some(c) = col {
                match rung {
                    Ladder::Skeleton => put(&o.rendered.rgba, c, 0),
                    Ladder::Arap => put(&o.rendered.rgba, c, 1),
                    Ladder::Texture => {
                        put(&o.rendered.rgba, c, 2);
                        let srcs: Vec<_> =
                            votes[k].iter().map(|&(i, wt)| (&shown[i], wt)).collect();
                        put(
                            &synthesize(&srcs, &o.rendered, &AppearanceParams::default()).unwrap(),
                            c,
                            3,
                        );
                    }
                    Ladder::Residual => {}
                }
            }
        }
        if let Some(c) = col {
            put(&tr.rgba, c, 4);
        }
    }
    println!("{name}: {n_src} exemplar frames of the neutral walk, {n_tgt} target frames of the strutting walk (24 fps, side view)");
    let (ae, ao) = analysis_err.iter().fold((0.0, 0.0), |a, e| {
        (a.0 + e.0 / n_src as f64, a.1 + e.1 / n_src as f64)
    });
    println!("  analysis of the exemplars: S_p joint RMS {ae:.2} px (S_o: {ao:.2} px)");
    println!("  unstylized target skeleton: joint RMS {unstyled:.2} px against the truth");
    for (s, rung) in rungs.iter().enumerate() {
        println!(
            "  {rung:?}: mean joint RMS {:.2} px, mean silhouette IoU {:.4}",
            sums[s].0, sums[s].1
        );
    }
    let bytes: Vec<u8> = sheet
        .data
        .iter()
        .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect();
    image::save_buffer(
        out,
        &bytes,
        sheet.width as u32,
        sheet.height as u32,
        image::ColorType::Rgb8,
    )
    .unwrap();
    println!("  contact sheet: {out} (rows: skeleton, + ARAP, + texture, + StyLit, truth)");
}
