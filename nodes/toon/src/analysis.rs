//! Analysis of one exemplar frame (ToonSynth §3.1): the coarse layer deformation P_d by
//! layered ARAP registration of the template onto the segmented frame, and the stylized
//! pose S_p read off the deformed layers' attachment points, giving `P_p = S_p ⊖ S_o`.
//!
//! The registration starts from the puppet skinned to the frame's source pose S_o(i)
//! (which is known), so the ARAP pushing only has to find the stylization, not the whole
//! motion from the rest pose. Each layer is matched only against its own segment of the
//! frame (§3.1: "each layer matching only its own content"), and layers are stitched at
//! the puppet's junctions.

use inkgraph_raster::Raster;
use inkgraph_register::arap::{register_layered, ArapParams, Junction, Layer, RegisteredLattice};

use crate::pose2::{Pose2, PoseDelta};
use crate::puppet::Puppet;
use crate::render::warp_layer;
use crate::ToonError;

/// What the analysis of one exemplar frame finds.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameAnalysis {
    /// The puppet's layer vertices skinned to S_o(i) (where the registration starts).
    pub skinned: Vec<Vec<[f64; 2]>>,
    /// P_d: per layer, the ARAP lattice from the skinned layer to the frame.
    pub lattices: Vec<RegisteredLattice>,
    /// S_p(i): the stylized joint positions.
    pub joints: Vec<[f64; 2]>,
    /// P_p(i) = S_p(i) ⊖ S_o(i).
    pub delta: PoseDelta,
}

/// Luminance of an RGBA picture over white.
fn grey_over_white(img: &Raster, coverage: Option<&Raster>) -> Raster {
    let mut out = Raster::new(img.width, img.height, 1);
    for i in 0..img.width * img.height {
        let px = &img.data[i * img.channels..(i + 1) * img.channels];
        let a = coverage.map_or(if img.channels == 4 { px[3] } else { 1.0 }, |c| c.data[i]);
        let l = 0.299 * px[0] + 0.587 * px[1] + 0.114 * px[2];
        out.data[i] = a * l + (1.0 - a);
    }
    out
}

/// Analyses exemplar frame `frame` (RGBA) with its segmentation `labels` (layer `k` is
/// `k + 1`, in the puppet's back-to-front order) against source pose `so`.
pub fn analyse_frame(
    puppet: &Puppet,
    texture: &Raster,
    masks: &[Raster],
    so: &Pose2,
    frame: &Raster,
    labels: &[u8],
    params: &ArapParams,
) -> Result<FrameAnalysis, ToonError> {
    let (w, h) = (puppet.width, puppet.height);
    if frame.width != w || frame.height != h || labels.len() != w * h {
        return Err(ToonError::Frames {
            input: "frame".into(),
            detail: format!(
                "is {}x{} with {} labels, the puppet is {w}x{h}",
                frame.width,
                frame.height,
                labels.len()
            ),
        });
    }
    let so_joints = so.positions(&puppet.skeleton);
    let skinned = puppet.skin(&so_joints);
    let mut sources = Vec::new();
    let mut targets = Vec::new();
    for (k, pos) in skinned.iter().enumerate() {
        let name = &puppet.layers[k].name;
        if !labels.iter().any(|&l| l as usize == k + 1) {
            return Err(ToonError::Frames {
                input: "frame".into(),
                detail: format!("layer `{name}` is missing from the segmentation"),
            });
        }
        let wl = warp_layer(puppet, k, texture, Some(&masks[k]), pos, w, h)?;
        let mut mask = wl.coverage.clone();
        mask.data
            .iter_mut()
            .for_each(|v| *v = if *v > 0.5 { 1.0 } else { 0.0 });
        sources.push((grey_over_white(&wl.image, Some(&wl.coverage)), mask));
        let seg = Raster::from_data(
            "labels",
            w,
            h,
            1,
            labels
                .iter()
                .map(|&l| if l as usize == k + 1 { 1.0 } else { 0.0 })
                .collect(),
        )
        .map_err(|e| ToonError::Param {
            param: "labels".into(),
            detail: e.to_string(),
        })?;
        targets.push(grey_over_white(frame, Some(&seg)));
    }
    let layers: Vec<Layer> = sources
        .iter()
        .zip(&targets)
        .map(|((s, m), t)| Layer {
            source: s,
            mask: m,
            target: t,
        })
        .collect();
    let junctions: Vec<Junction> = puppet
        .junctions
        .iter()
        .filter_map(|&(a, b, j)| {
            junction_point(&sources[a].1, &sources[b].1, so_joints[j], 40).map(|at| Junction {
                a,
                b,
                at,
            })
        })
        .collect();
    let lattices =
        register_layered(&layers, &junctions, params, &[]).map_err(|e| ToonError::Param {
            param: "registration".into(),
            detail: e.to_string(),
        })?;
    let joints = stylized_joints(puppet, &so_joints, &lattices);
    let sp = Pose2::from_positions(&puppet.skeleton, &joints);
    Ok(FrameAnalysis {
        skinned,
        lattices,
        delta: sp.minus(so),
        joints,
    })
}

/// The pixel nearest `at` inside both masks, within `radius` px (where two layers can be
/// stitched: a junction must lie in both lattices); `None` if the layers do not meet there.
fn junction_point(ma: &Raster, mb: &Raster, at: [f64; 2], radius: i64) -> Option<[f64; 2]> {
    let (cx, cy) = (at[0].round() as i64, at[1].round() as i64);
    let mut best: Option<(i64, [f64; 2])> = None;
    for y in (cy - radius).max(0)..=(cy + radius).min(ma.height as i64 - 1) {
        for x in (cx - radius).max(0)..=(cx + radius).min(ma.width as i64 - 1) {
            let i = y as usize * ma.width + x as usize;
            let d = (x - cx).pow(2) + (y - cy).pow(2);
            if ma.data[i] > 0.5 && mb.data[i] > 0.5 && best.is_none_or(|b| d < b.0) {
                best = Some((d, [x as f64, y as f64]));
            }
        }
    }
    best.map(|b| b.1)
}

/// S_p: each joint mapped through the lattices of the layers whose bones it ends or starts
/// (averaged); a joint no layer holds keeps its source position.
pub fn stylized_joints(
    puppet: &Puppet,
    so_joints: &[[f64; 2]],
    lattices: &[RegisteredLattice],
) -> Vec<[f64; 2]> {
    let s = &puppet.skeleton;
    (0..s.len())
        .map(|j| {
            let mut acc = ([0.0; 2], 0usize);
            for (layer, lat) in puppet.layers.iter().zip(lattices) {
                let holds = layer
                    .bones
                    .iter()
                    .any(|&c| c == j || s.parents[c] == Some(j));
                if let Some(q) = holds.then(|| lat.map(so_joints[j])).flatten() {
                    acc.0[0] += q[0];
                    acc.0[1] += q[1];
                    acc.1 += 1;
                }
            }
            if acc.1 == 0 {
                so_joints[j]
            } else {
                [acc.0[0] / acc.1 as f64, acc.0[1] / acc.1 as f64]
            }
        })
        .collect()
}
