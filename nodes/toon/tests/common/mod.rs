#![allow(dead_code)]
//! Loading the shipped puppets for the tests.

use inkgraph_raster::Raster;
use inkgraph_toon::charcfg::read_skeleton;
use inkgraph_toon::pose2::Pose2;
use inkgraph_toon::puppet::{mesh_layer, rest_skeleton, Puppet, PuppetSpec};
use inkgraph_toon::rig::{JointMap, Motion2};

pub fn data(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(rel)
}

pub fn load(path: &std::path::Path, channels: usize) -> Raster {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (w, h) = (img.width() as usize, img.height() as usize);
    let data: Vec<f32> = match channels {
        1 => img
            .to_luma8()
            .into_raw()
            .into_iter()
            .map(|v| v as f32 / 255.0)
            .collect(),
        _ => img
            .to_rgba8()
            .into_raw()
            .into_iter()
            .map(|v| v as f32 / 255.0)
            .collect(),
    };
    Raster::from_data("test", w, h, channels, data).unwrap()
}

pub fn canonical() -> Vec<String> {
    let text = std::fs::read_to_string(data("joint_maps/cmu.ron")).unwrap();
    JointMap::parse("cmu.ron", &text)
        .unwrap()
        .joints
        .into_iter()
        .map(|j| j.0)
        .collect()
}

/// The shipped puppet `name` on the canonical topology of `cmu.ron`.
pub fn puppet(name: &str) -> (Puppet, Raster, Vec<Raster>) {
    puppet_at(&data(name), &canonical())
}

/// The puppet of folder `dir` on the topology named by `canonical`: the puppet, its
/// texture and its layer masks in the puppet's back-to-front order.
pub fn puppet_at(dir: &std::path::Path, canonical: &[String]) -> (Puppet, Raster, Vec<Raster>) {
    let spec = PuppetSpec::parse(
        "puppet.ron",
        &std::fs::read_to_string(dir.join("puppet.ron")).unwrap(),
    )
    .unwrap();
    let cfg = std::fs::read_to_string(dir.join(&spec.skeleton)).unwrap();
    let drawn = read_skeleton("char_cfg.yaml", &cfg).unwrap();
    let (skel, joints) = rest_skeleton("char_cfg.yaml", &drawn, canonical).unwrap();
    let texture = load(&dir.join(&spec.texture), 4);
    let masks: Vec<Raster> = spec
        .layers
        .iter()
        .map(|l| load(&dir.join(&l.mask), 1))
        .collect();
    let meshes = spec
        .layers
        .iter()
        .zip(&masks)
        .map(|(l, m)| mesh_layer(&l.name, m, spec.max_area).unwrap())
        .collect();
    let p = Puppet::build(&spec, skel, joints, meshes, (texture.width, texture.height)).unwrap();
    // Masks in the puppet's back-to-front order.
    let order: Vec<Raster> = p
        .layers
        .iter()
        .map(|l| masks[spec.layers.iter().position(|s| s.name == l.name).unwrap()].clone())
        .collect();
    (p, texture, order)
}

/// Limbs swinging from the rest pose: `amp` scales the swing, `phase` shifts it.
pub fn swing(p: &Puppet, n: usize, amp: f64, phase: f64) -> Motion2 {
    let rest = Pose2::from_positions(&p.skeleton, &p.rest_joints);
    let frames = (0..n)
        .map(|f| {
            let t = f as f64 / 12.0 * std::f64::consts::TAU + phase;
            let mut q = rest.clone();
            for (j, name) in p.skeleton.names.iter().enumerate() {
                let a = match name.as_str() {
                    "left_elbow" => 0.35,
                    "right_elbow" => -0.35,
                    "left_knee" => 0.25,
                    "right_knee" => -0.25,
                    "left_hand" | "right_hand" => 0.2,
                    _ => 0.0,
                };
                q.angle[j] += amp * a * t.sin();
            }
            q.root[0] += 2.0 * t.sin();
            q.positions(&p.skeleton)
        })
        .collect();
    Motion2 {
        skeleton: p.skeleton.clone(),
        fps: 24.0,
        frames,
    }
}

/// Exemplar frames `frames` drawn by the artist model at the stylized poses `sp` over the
/// source clip `so`, each analysed (layered ARAP from the skinned source pose) and made
/// into its tuple.
pub fn analysed(
    p: &Puppet,
    texture: &Raster,
    masks: &[Raster],
    so: &Motion2,
    sp: &[Pose2],
    frames: impl IntoIterator<Item = usize>,
    style: &inkgraph_toon::exemplar::Style,
) -> Vec<(
    inkgraph_toon::render::Rendered,
    inkgraph_toon::analysis::FrameAnalysis,
    inkgraph_toon::synthesis::Tuple,
)> {
    frames
        .into_iter()
        .map(|f| {
            let ex = inkgraph_toon::exemplar::draw_frame(p, texture, masks, &sp[f], f, style)
                .unwrap()
                .rendered;
            let pose = Pose2::from_positions(&p.skeleton, &so.frames[f]);
            let params = inkgraph_register::arap::ArapParams::default();
            let a = inkgraph_toon::analysis::analyse_frame(
                p, texture, masks, &pose, &ex.rgba, &ex.labels, &params,
            )
            .unwrap();
            let t = inkgraph_toon::synthesis::tuple(p, &ex.rgba, &ex.labels, &a, texture, masks)
                .unwrap();
            (ex, a, t)
        })
        .collect()
}
