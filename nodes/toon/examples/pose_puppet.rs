//! Poses a drawn character's puppet along a BVH clip (ladder step 1, skeleton deformation
//! only) and writes a strip of frames: `cargo run --release -p inkgraph-toon --example
//! pose_puppet -- CLIP.bvh JOINT_MAP.ron PUPPET_DIR OUT.png [FRAMES...]`.

#[path = "../tests/common/mod.rs"]
mod common;

use inkgraph_raster::Raster;
use inkgraph_toon::bvh::{parse, BvhLimits};
use inkgraph_toon::exemplar::{draw_frame, stylize, Style};
use inkgraph_toon::motion::Motion3;
use inkgraph_toon::pose2::{retarget_onto, Pose2};

use inkgraph_toon::rig::Motion2;
use inkgraph_toon::rig::{bind, bone_lengths_3d, project, Camera, JointMap, View};

fn main() {
    run(false);
}

/// Poses (or, with `styled`, generates exemplar frames of) the puppet; see the module docs.
pub fn run(styled: bool) {
    let a: Vec<String> = std::env::args().collect();
    let (clip, map, dir, out) = (&a[1], &a[2], std::path::Path::new(&a[3]), &a[4]);
    let frames: Vec<usize> = a[5..].iter().map(|s| s.parse().unwrap()).collect();
    let m = Motion3::from_bvh(
        &parse(
            clip,
            &std::fs::read_to_string(clip).unwrap(),
            BvhLimits::default(),
        )
        .unwrap(),
    );
    let mt = std::fs::read_to_string(map).unwrap();
    let jm = JointMap::parse(map, &mt).unwrap();
    let rig = bind(&jm, map, &mt, &m.skeleton).unwrap();
    let canon: Vec<String> = jm.joints.iter().map(|j| j.0.clone()).collect();
    let (p, texture, masks) = common::puppet_at(dir, &canon);
    let (skel, joints) = (p.skeleton.clone(), p.rest_joints.clone());
    let (w, h) = (texture.width, texture.height);
    let cam = Camera::fit(View::Front, &[&m], w as f64, h as f64, 0.1).unwrap();
    let m2 = project(&m, &rig, &cam);
    let l3 = bone_lengths_3d(&m, &rig);
    let rest = Pose2::from_positions(&skel, &joints);
    if std::env::var_os("DEBUG").is_some() {
        for (j, n) in skel.names.iter().enumerate() {
            eprintln!(
                "{n:16} parent {:?} drawn {:?} mocap {:?}",
                skel.parents[j], joints[j], m2.frames[0][j]
            );
        }
    }
    let src: Vec<Vec<[f64; 2]>> = (0..m2.frames.len())
        .map(|f| {
            let mut fp = Pose2::from_positions(&skel, &m2.frames[f]);
            fp.root = [
                fp.root[0] - m2.frames[0][0][0] + joints[0][0],
                joints[0][1] + fp.root[1] - m2.frames[0][0][1],
            ];
            retarget_onto(&rest, &fp, &l3, cam.scale).positions(&skel)
        })
        .collect();
    let so = Motion2 {
        skeleton: skel.clone(),
        fps: m2.fps,
        frames: src,
    };
    let style = if styled {
        Style::default()
    } else {
        Style {
            exaggerate: vec![],
            stretch: vec![],
            squash: 0.0,
            squash_frames: 0,
            lag: vec![],
            bend: 0.0,
            wobble: 0.0,
            boil: 0.0,
            seed: 0,
        }
    };
    let sp = stylize(&so, &style, None).unwrap();
    let rows = if styled { 2 } else { 1 };
    let mut strip = Raster::filled(w * frames.len(), h * rows, &[1.0, 1.0, 1.0]);
    for (k, &f) in frames.iter().enumerate() {
        let r = draw_frame(&p, &texture, &masks, &sp[f], f, &style)
            .unwrap()
            .rendered;
        for y in 0..h {
            for x in 0..w {
                let s = r.rgba.pixel(x, y);
                let o = strip.pixel_mut(k * w + x, y);
                for c in 0..3 {
                    o[c] = s[c] * s[3] + o[c] * (1.0 - s[3]);
                }
                if styled {
                    let l = r.labels[y * w + x] as f32;
                    let o = strip.pixel_mut(k * w + x, h + y);
                    if l > 0.0 {
                        o.copy_from_slice(&[(l * 0.37) % 1.0, (l * 0.61) % 1.0, (l * 0.83) % 1.0]);
                    }
                }
            }
        }
    }
    let bytes: Vec<u8> = strip
        .data
        .iter()
        .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect();
    image::save_buffer(
        out,
        &bytes,
        strip.width as u32,
        strip.height as u32,
        image::ColorType::Rgb8,
    )
    .unwrap();
    println!(
        "{out}: {} frames, camera scale {:.2} px/unit",
        frames.len(),
        cam.scale
    );
}
