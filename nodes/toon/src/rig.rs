//! Retargeting by a joint map, and orthographic projection to 2D.
//!
//! A joint map names the joints of one canonical topology and, for each, the joint of a
//! particular skeleton that plays it. Skeletons named differently (CMU's `LeftUpLeg`,
//! 3dsMax's `LeftHip`) map onto one topology, which ToonSynth's search and vote assume
//! (thesis ch. 6 §3.2: "the target skeleton has the same topology as the source").

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::motion::{Motion3, Skeleton};
use crate::ToonError;

/// A RON joint map: `JointMap(joints: [("pelvis", "Hips"), ("l_thigh", "LeftUpLeg"), ..])`,
/// canonical name first. The canonical parent of a joint is its nearest mapped ancestor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointMap {
    pub joints: Vec<(String, String)>,
}

/// Where `needle` first appears in `text`, 1-based.
fn locate(text: &str, needle: &str) -> (usize, usize) {
    let Some(at) = text.find(needle) else {
        return (1, 1);
    };
    let line = text[..at].matches('\n').count() + 1;
    let col = at - text[..at].rfind('\n').map_or(0, |p| p + 1) + 1;
    (line, col)
}

impl JointMap {
    /// Parses a joint map; `name` (the file) prefixes errors.
    pub fn parse(name: &str, text: &str) -> Result<JointMap, ToonError> {
        let m: JointMap = ron::from_str(text).map_err(|e| ToonError::Text {
            source_name: name.into(),
            line: e.position.line,
            col: e.position.col,
            detail: e.code.to_string(),
        })?;
        for (i, (c, _)) in m.joints.iter().enumerate() {
            if m.joints[..i].iter().any(|(d, _)| d == c) {
                let (line, col) = locate(text, &format!("\"{c}\""));
                return Err(ToonError::Text {
                    source_name: name.into(),
                    line,
                    col,
                    detail: format!("canonical joint `{c}` is mapped twice"),
                });
            }
        }
        Ok(m)
    }
}

/// A joint map bound to one skeleton: the canonical skeleton and, per canonical joint, the
/// skeleton joint it reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rig {
    pub skeleton: Skeleton,
    pub source: Vec<usize>,
}

/// Binds `map` (parsed from `map_text`, named `map_name`) to `skel`. Fails, naming the
/// joint and its place in the map, on a joint the skeleton lacks or on a second root.
pub fn bind(
    map: &JointMap,
    map_name: &str,
    map_text: &str,
    skel: &Skeleton,
) -> Result<Rig, ToonError> {
    let err = |needle: &str, detail: String| {
        let (line, col) = locate(map_text, &format!("\"{needle}\""));
        ToonError::Text {
            source_name: map_name.into(),
            line,
            col,
            detail,
        }
    };
    let mut source = Vec::with_capacity(map.joints.len());
    for (canon, src) in &map.joints {
        let j = skel.index(src).ok_or_else(|| {
            err(
                src,
                format!("joint `{src}` (for `{canon}`) is not in the skeleton"),
            )
        })?;
        if let Some(k) = source.iter().position(|&s| s == j) {
            return Err(err(
                src,
                format!(
                    "joint `{src}` is mapped twice (`{}` and `{canon}`)",
                    map.joints[k].0
                ),
            ));
        }
        source.push(j);
    }
    // Canonical joints keep the map's order, so every skeleton bound by one map has one
    // joint order; a parent must be listed before its children.
    let names: Vec<String> = map.joints.iter().map(|j| j.0.clone()).collect();
    let mut parents = Vec::with_capacity(source.len());
    for (k, &j) in source.iter().enumerate() {
        let mut a = skel.parents[j];
        let p = loop {
            match a {
                None => break None,
                Some(q) => match source.iter().position(|&s| s == q) {
                    Some(pk) => break Some(pk),
                    None => a = skel.parents[q],
                },
            }
        };
        if let Some(pk) = p.filter(|&pk| pk > k) {
            let (c, pn) = (&names[k], &names[pk]);
            return Err(err(
                &map.joints[k].1,
                format!("`{c}` is listed before its parent `{pn}`: list parents first"),
            ));
        }
        parents.push(p);
    }
    let roots: Vec<&str> = names
        .iter()
        .zip(&parents)
        .filter(|(_, p)| p.is_none())
        .map(|(n, _)| n.as_str())
        .collect();
    if roots.len() != 1 {
        let first = roots.get(1).copied().unwrap_or("");
        return Err(err(
            first,
            format!(
                "the map needs exactly one root joint, it has {}: {}",
                roots.len(),
                roots.join(", ")
            ),
        ));
    }
    Ok(Rig {
        skeleton: Skeleton { names, parents },
        source,
    })
}

/// Checks that two canonical skeletons share one topology (names and parents).
pub fn same_topology(a: &Skeleton, b: &Skeleton) -> Result<(), ToonError> {
    if a.names != b.names {
        let miss: Vec<&String> = a
            .names
            .iter()
            .filter(|n| !b.names.contains(n))
            .chain(b.names.iter().filter(|n| !a.names.contains(n)))
            .collect();
        return Err(ToonError::Topology {
            detail: format!("joints present in only one: {miss:?}"),
        });
    }
    for (i, n) in a.names.iter().enumerate() {
        if a.parents[i] != b.parents[i] {
            let name = |s: &Skeleton, p: Option<usize>| {
                p.map_or("none".to_string(), |p| s.names[p].clone())
            };
            return Err(ToonError::Topology {
                detail: format!(
                    "`{n}` has parent `{}` in one and `{}` in the other",
                    name(a, a.parents[i]),
                    name(b, b.parents[i])
                ),
            });
        }
    }
    Ok(())
}

/// Which way an orthographic camera looks. The image's `u` axis follows the named world
/// axis, `v` points down (world −Y, BVH's up being +Y).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum View {
    /// Looking along −Z: `u` = +X.
    Front,
    /// Looking along +Z: `u` = −X.
    Back,
    /// Looking along −X: `u` = −Z.
    Left,
    /// Looking along +X: `u` = +Z.
    Right,
}

/// An orthographic camera: `pixel = scale · (u, v) + origin`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub view: View,
    pub scale: f64,
    pub origin: [f64; 2],
}

impl Camera {
    /// The unscaled image coordinates of a world point.
    pub fn uv(view: View, p: DVec3) -> [f64; 2] {
        let u = match view {
            View::Front => p.x,
            View::Back => -p.x,
            View::Left => -p.z,
            View::Right => p.z,
        };
        [u, -p.y]
    }
    pub fn project(&self, p: DVec3) -> [f64; 2] {
        let [u, v] = Camera::uv(self.view, p);
        [
            self.scale * u + self.origin[0],
            self.scale * v + self.origin[1],
        ]
    }
    /// The camera that fits every frame of `motions` into `width × height` pixels with a
    /// `margin` fraction on each side, one scale for all (source and target must share it).
    pub fn fit(
        view: View,
        motions: &[&Motion3],
        width: f64,
        height: f64,
        margin: f64,
    ) -> Result<Camera, ToonError> {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for m in motions {
            for f in 0..m.poses.len() {
                for p in m.world(f) {
                    let q = Camera::uv(view, p);
                    for a in 0..2 {
                        lo[a] = lo[a].min(q[a]);
                        hi[a] = hi[a].max(q[a]);
                    }
                }
            }
        }
        let span = [hi[0] - lo[0], hi[1] - lo[1]];
        if !(span[0].is_finite() && span[1].is_finite()) || span[0].max(span[1]) <= 0.0 {
            return Err(ToonError::Frames {
                input: "motions".into(),
                detail: "no extent to fit (no frames, or every joint at one point)".into(),
            });
        }
        let avail = [width * (1.0 - 2.0 * margin), height * (1.0 - 2.0 * margin)];
        let scale = (avail[0] / span[0].max(1e-12)).min(avail[1] / span[1].max(1e-12));
        let origin = [
            width / 2.0 - scale * (lo[0] + hi[0]) / 2.0,
            height / 2.0 - scale * (lo[1] + hi[1]) / 2.0,
        ];
        Ok(Camera {
            view,
            scale,
            origin,
        })
    }
}

/// A 2D skeletal animation on a canonical skeleton, in pixels (y down).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Motion2 {
    pub skeleton: Skeleton,
    pub fps: f64,
    /// Per frame, per canonical joint, its image position.
    pub frames: Vec<Vec<[f64; 2]>>,
}

/// The canonical joints of `m` through `rig`, projected by `cam`.
pub fn project(m: &Motion3, rig: &Rig, cam: &Camera) -> Motion2 {
    let frames = (0..m.poses.len())
        .map(|f| {
            let w = m.world(f);
            rig.source.iter().map(|&j| cam.project(w[j])).collect()
        })
        .collect();
    Motion2 {
        skeleton: rig.skeleton.clone(),
        fps: m.fps,
        frames,
    }
}

/// Each canonical bone's 3D length in `m` (from frame 0; forward kinematics keeps bones
/// rigid), indexed by the bone's child joint (0 for the root).
pub fn bone_lengths_3d(m: &Motion3, rig: &Rig) -> Vec<f64> {
    let w = m.world(0);
    rig.skeleton
        .parents
        .iter()
        .enumerate()
        .map(|(j, p)| p.map_or(0.0, |p| (w[rig.source[j]] - w[rig.source[p]]).length()))
        .collect()
}
