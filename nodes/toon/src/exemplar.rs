//! An artist model with ground truth, standing in for the hand-coloured exemplars
//! ToonSynth's analysis takes (thesis ch. 6, §3: S_s drawn over S_o, with "a segmented
//! version of each stylized source frame"). No such exemplars exist here, so this poses
//! the puppet along a skeletal clip with a known stylization:
//!
//! - per-bone rotation exaggeration about the clip's mean angle (arm swing, knee raise);
//! - bone-length stretch;
//! - squash and stretch at landings (the root's downward motion stopping);
//! - lag of secondary bones (a delay of a few frames);
//! - a pose-dependent bend of each layer's shape: the layer bows sideways in proportion to
//!   how far its first bone turns from the rest pose (what P_d and P_r capture);
//! - a smooth per-layer elastic wobble of the drawn shapes, fresh every few frames;
//! - a hand-coloured texture that boils: per frame, fresh value-noise brush marks modulate
//!   the colours inside the character, and the texture is read through a per-frame
//!   sub-pixel jitter.
//!
//! The stylized pose S_p of every frame is returned as the ground truth of pose analysis.
//! Applying the same stylization to a target clip gives the analogy's ground truth T_s.

use serde::{Deserialize, Serialize};

use crate::pose2::{wrap, Pose2};
use crate::rig::Motion2;
use crate::ToonError;

/// A stylization. Bones are named by their child joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Style {
    /// Rotation exaggeration: the bone's angle is pushed away from its clip mean by this
    /// factor (1 = unchanged).
    pub exaggerate: Vec<(String, f64)>,
    /// Bone length factors.
    pub stretch: Vec<(String, f64)>,
    /// Squash at landings: relative shortening of every bone at the landing frame, easing
    /// back over `squash_frames`. 0 turns it off.
    pub squash: f64,
    pub squash_frames: usize,
    /// Secondary bones and their lag in frames.
    pub lag: Vec<(String, usize)>,
    /// Bend of a layer per radian its first bone turns from rest, px at the bone's middle.
    pub bend: f64,
    /// Amplitude of the elastic wobble of the layer shapes, px.
    pub wobble: f64,
    /// Strength of the boiling brush marks (0 = a static texture).
    pub boil: f64,
    pub seed: u64,
}

impl Default for Style {
    fn default() -> Self {
        let j = |n: &str, v: f64| (n.to_string(), v);
        Style {
            exaggerate: vec![
                j("left_elbow", 1.3),
                j("right_elbow", 1.3),
                j("left_knee", 1.25),
                j("right_knee", 1.25),
            ],
            stretch: vec![j("neck", 1.1)],
            squash: 0.12,
            squash_frames: 6,
            lag: vec![("left_hand".into(), 2), ("right_hand".into(), 2)],
            bend: 14.0,
            wobble: 1.5,
            boil: 0.12,
            seed: 1,
        }
    }
}

fn joint(m: &Motion2, name: &str, what: &str) -> Result<usize, ToonError> {
    let j = m.skeleton.index(name).ok_or_else(|| ToonError::Param {
        param: format!("style.{what}"),
        detail: format!("joint `{name}` is not in the skeleton"),
    })?;
    if m.skeleton.parents[j].is_none() {
        return Err(ToonError::Param {
            param: format!("style.{what}"),
            detail: format!("`{name}` is the root, which ends no bone"),
        });
    }
    Ok(j)
}

/// Frames where the root's vertical motion turns from falling to rising (image y down:
/// y stops increasing), after light smoothing: the landings.
pub fn landings(m: &Motion2) -> Vec<usize> {
    let y: Vec<f64> = m.frames.iter().map(|f| f[0][1]).collect();
    let n = y.len();
    let s: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(2), (i + 2).min(n - 1));
            y[a..=b].iter().sum::<f64>() / (b - a + 1) as f64
        })
        .collect();
    (1..n.saturating_sub(1))
        .filter(|&i| s[i] > s[i - 1] && s[i] >= s[i + 1])
        .collect()
}

/// The stylized poses S_p of clip `m` under `style`. Exaggeration pushes each bone's angle
/// away from `reference`'s angle, or, with `None`, from the clip's circular mean. An
/// analogy's source and target must share one reference: a style that depends on a
/// clip's statistics is not a function of the pose and could not be transferred.
pub fn stylize(
    m: &Motion2,
    style: &Style,
    reference: Option<&Pose2>,
) -> Result<Vec<Pose2>, ToonError> {
    if m.frames.is_empty() {
        return Err(ToonError::Frames {
            input: "motion".into(),
            detail: "has no frames".into(),
        });
    }
    let s = &m.skeleton;
    let mut poses: Vec<Pose2> = m
        .frames
        .iter()
        .map(|f| Pose2::from_positions(s, f))
        .collect();
    let n = poses.len();
    for (name, lag) in &style.lag {
        let j = joint(m, name, "lag")?;
        let orig: Vec<f64> = poses.iter().map(|p| p.angle[j]).collect();
        for (f, p) in poses.iter_mut().enumerate() {
            p.angle[j] = orig[f.saturating_sub(*lag)];
        }
    }
    for (name, k) in &style.exaggerate {
        let j = joint(m, name, "exaggerate")?;
        let (sx, sy) = poses.iter().fold((0.0, 0.0), |a, p| {
            (a.0 + p.angle[j].cos(), a.1 + p.angle[j].sin())
        });
        let mean = reference.map_or(sy.atan2(sx), |r| r.angle[j]);
        for p in &mut poses {
            p.angle[j] = mean + k * wrap(p.angle[j] - mean);
        }
    }
    for (name, k) in &style.stretch {
        let j = joint(m, name, "stretch")?;
        for p in &mut poses {
            p.length[j] *= k;
        }
    }
    if style.squash > 0.0 && style.squash_frames > 0 {
        let w = style.squash_frames as f64;
        let hits = landings(m);
        for (f, p) in poses.iter_mut().enumerate() {
            let g = hits
                .iter()
                .map(|&h| (1.0 - (f as f64 - h as f64).abs() / w).max(0.0))
                .fold(0.0, f64::max);
            let shrink = 1.0 - style.squash * g;
            for l in p.length.iter_mut() {
                *l *= shrink;
            }
        }
    }
    debug_assert_eq!(poses.len(), n);
    Ok(poses)
}

/// A smooth wobble displacement at `p` for layer `layer` at frame `f`, px: two octaves of
/// value noise, interpolated in time between integer keys every 4 frames.
pub fn wobble(p: [f64; 2], layer: usize, f: usize, amp: f64, seed: u64) -> [f64; 2] {
    use inkgraph_register::synthetic::value_noise;
    if amp == 0.0 {
        return [0.0; 2];
    }
    let (k, t) = (f / 4, (f % 4) as f64 / 4.0);
    let at = |key: usize, axis: u64| {
        let sd = seed ^ ((layer as u64) << 20) ^ ((key as u64) << 4) ^ axis;
        value_noise(p[0], p[1], 60.0, sd) - 0.5
    };
    let d = |axis| (1.0 - t) * at(k, axis) + t * at(k + 1, axis);
    [2.0 * amp * d(1), 2.0 * amp * d(2)]
}

/// The boiling brush modulation of frame `f` at pixel `(x, y)`: a multiplicative factor
/// around 1 from fresh value noise each frame (4 px marks).
pub fn boil(x: usize, y: usize, f: usize, strength: f64, seed: u64) -> f64 {
    use inkgraph_register::synthetic::value_noise;
    if strength == 0.0 {
        return 1.0;
    }
    let n = value_noise(
        x as f64,
        y as f64,
        4.0,
        seed.wrapping_add(0x5eed).wrapping_add(f as u64 * 7919),
    );
    1.0 + strength * (n - 0.5) * 2.0
}

/// One generated exemplar frame: the picture, its segmentation, and the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct ExemplarFrame {
    pub rendered: crate::render::Rendered,
    /// The stylized pose S_p (ground truth of pose analysis).
    pub pose: Pose2,
}

/// The layers' rest shapes bowed by `bend` px per radian of their first bone's turn from
/// the rest pose, `sin(π t)` along the bone, perpendicular to it.
pub fn bend_shapes(puppet: &crate::puppet::Puppet, pose: &Pose2, bend: f64) -> Vec<Vec<[f64; 2]>> {
    let rest = Pose2::from_positions(&puppet.skeleton, &puppet.rest_joints);
    puppet
        .layers
        .iter()
        .map(|l| {
            let c = l.bones[0];
            let p = puppet.skeleton.parents[c].expect("bones end at non-root joints");
            let (a, b) = (puppet.rest_joints[p], puppet.rest_joints[c]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = (dx * dx + dy * dy).max(1e-12);
            let n = [-dy / len2.sqrt(), dx / len2.sqrt()];
            let turn = bend * wrap(pose.angle[c] - rest.angle[c]);
            l.rest
                .iter()
                .map(|v| {
                    let t = (((v[0] - a[0]) * dx + (v[1] - a[1]) * dy) / len2).clamp(0.0, 1.0);
                    let s = turn * (std::f64::consts::PI * t).sin();
                    [v[0] + s * n[0], v[1] + s * n[1]]
                })
                .collect()
        })
        .collect()
}

/// Draws frame `f` of the exemplar: the puppet skinned to `pose` with the layers' wobble,
/// coloured by `texture` with that frame's boiling marks.
pub fn draw_frame(
    puppet: &crate::puppet::Puppet,
    texture: &inkgraph_raster::Raster,
    masks: &[inkgraph_raster::Raster],
    pose: &Pose2,
    f: usize,
    style: &Style,
) -> Result<ExemplarFrame, ToonError> {
    let joints = pose.positions(&puppet.skeleton);
    let bent = bend_shapes(puppet, pose, style.bend);
    let refs: Vec<&[[f64; 2]]> = bent.iter().map(|s| s.as_slice()).collect();
    let mut posed = puppet.skin_shapes(&refs, &joints);
    for (k, layer) in posed.iter_mut().enumerate() {
        for (v, rest) in layer.iter_mut().zip(&puppet.layers[k].rest) {
            let d = wobble(*rest, k, f, style.wobble, style.seed);
            v[0] += d[0];
            v[1] += d[1];
        }
    }
    let mut tex = texture.clone();
    if style.boil != 0.0 {
        let c = tex.channels;
        for y in 0..tex.height {
            for x in 0..tex.width {
                let b = boil(x, y, f, style.boil, style.seed) as f32;
                let px = tex.pixel_mut(x, y);
                for v in px.iter_mut().take(c.min(3)) {
                    *v = (*v * b).clamp(0.0, 1.0);
                }
            }
        }
    }
    let rendered = crate::render::render(puppet, &tex, masks, &posed, puppet.width, puppet.height)?;
    Ok(ExemplarFrame {
        rendered,
        pose: pose.clone(),
    })
}
