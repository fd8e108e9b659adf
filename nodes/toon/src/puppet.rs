//! The layered template puppet P of ToonSynth §3.1 (Fig. 4): semantically meaningful
//! layers, each a triangle mesh over its part of the drawing, stitched at junctions and
//! attached to skeleton bones; and its skeleton-driven deformation, the first step of the
//! paper's ablation ladder (§4, "a simple skeleton-based deformation of the source puppet
//! as the baseline").
//!
//! Each layer follows the bones it is attached to by 2D linear blend skinning: a bone maps
//! its rest segment onto its posed segment (rotation, translation, and stretch along the
//! bone when its length changes), and a vertex blends its bones with weights falling off
//! as the fourth power of its distance to each bone segment.

use serde::{Deserialize, Serialize};

use crate::motion::Skeleton;
use crate::ToonError;

/// A layer in the puppet's RON description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerSpec {
    pub name: String,
    /// The layer's mask, relative to the puppet file.
    pub mask: String,
    /// Depth order: larger is nearer the viewer.
    pub depth: i32,
    /// The bones the layer follows, each named by its child joint (the bone runs from that
    /// joint's parent to it).
    pub bones: Vec<String>,
}

/// Where two layers are stitched (ToonSynth §3.1): at a joint both follow.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JunctionSpec {
    pub a: String,
    pub b: String,
    pub joint: String,
}

/// A puppet file: `Puppet(texture: "texture.png", skeleton: "char_cfg.yaml", layers: [..],
/// junctions: [..])`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Puppet", deny_unknown_fields)]
pub struct PuppetSpec {
    pub texture: String,
    pub skeleton: String,
    pub layers: Vec<LayerSpec>,
    #[serde(default)]
    pub junctions: Vec<JunctionSpec>,
    /// Largest triangle of the layer meshes, px². Default value: 40.
    #[serde(default = "default_area")]
    pub max_area: f64,
}

fn default_area() -> f64 {
    40.0
}

impl PuppetSpec {
    /// Parses a puppet file; `name` (the file) and `line:col` locate errors.
    pub fn parse(name: &str, text: &str) -> Result<PuppetSpec, ToonError> {
        ron::from_str(text).map_err(|e| ToonError::Text {
            source_name: name.into(),
            line: e.position.line,
            col: e.position.col,
            detail: e.code.to_string(),
        })
    }
}

/// One meshed layer of a built puppet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PuppetLayer {
    pub name: String,
    pub depth: i32,
    /// Rest vertex positions (the drawing's pixels).
    pub rest: Vec<[f64; 2]>,
    pub triangles: Vec<[u32; 3]>,
    /// Skeleton joints (child ends) of the bones the layer follows.
    pub bones: Vec<usize>,
    /// Per vertex, one weight per bone (summing to 1).
    pub weights: Vec<Vec<f64>>,
}

/// A built puppet: its rest skeleton (canonical topology) and meshed layers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Puppet {
    pub skeleton: Skeleton,
    /// Rest joint positions, pixels.
    pub rest_joints: Vec<[f64; 2]>,
    /// Layers sorted back to front.
    pub layers: Vec<PuppetLayer>,
    pub junctions: Vec<(usize, usize, usize)>,
    pub width: usize,
    pub height: usize,
}

fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
}

/// Skinning weights of `v` over bones `(parent, child)` of `joints`: `∝ (1 + d)^−4`.
pub fn weights(v: [f64; 2], bones: &[(usize, usize)], joints: &[[f64; 2]]) -> Vec<f64> {
    let w: Vec<f64> = bones
        .iter()
        .map(|&(p, c)| (1.0 + seg_dist(v, joints[p], joints[c])).powi(-4))
        .collect();
    let s: f64 = w.iter().sum();
    w.into_iter().map(|x| x / s).collect()
}

/// A layer's mesh before skinning (from the caller's mesher).
pub struct LayerMesh {
    pub vertices: Vec<[f64; 2]>,
    pub triangles: Vec<[u32; 3]>,
}

impl Puppet {
    /// Builds the puppet from its spec, the canonical rest skeleton with joint positions,
    /// and one mesh per layer (in spec order). Fails, naming the layer or joint, on a layer
    /// attached to no bone, a bone the skeleton lacks or the root (which has no bone), or a
    /// junction naming a missing layer or joint.
    pub fn build(
        spec: &PuppetSpec,
        skeleton: Skeleton,
        rest_joints: Vec<[f64; 2]>,
        meshes: Vec<LayerMesh>,
        size: (usize, usize),
    ) -> Result<Puppet, ToonError> {
        let bad = |param: String, detail: String| ToonError::Param { param, detail };
        let joint = |n: &str, what: String| {
            skeleton.index(n).ok_or_else(|| {
                bad(
                    what,
                    format!(
                        "joint `{n}` is not in the skeleton ({})",
                        skeleton.names.join(", ")
                    ),
                )
            })
        };
        let mut layers = Vec::new();
        for (l, m) in spec.layers.iter().zip(meshes) {
            if l.bones.is_empty() {
                return Err(bad(
                    format!("layers.{}.bones", l.name),
                    "the layer is attached to no bone".into(),
                ));
            }
            let mut bones = Vec::new();
            for b in &l.bones {
                let j = joint(b, format!("layers.{}.bones", l.name))?;
                let p = skeleton.parents[j].ok_or_else(|| {
                    bad(
                        format!("layers.{}.bones", l.name),
                        format!("`{b}` is the root, which ends no bone"),
                    )
                })?;
                bones.push((p, j));
            }
            let weights = m
                .vertices
                .iter()
                .map(|&v| weights(v, &bones, &rest_joints))
                .collect();
            layers.push(PuppetLayer {
                name: l.name.clone(),
                depth: l.depth,
                rest: m.vertices,
                triangles: m.triangles,
                bones: bones.iter().map(|b| b.1).collect(),
                weights,
            });
        }
        layers.sort_by_key(|l| l.depth);
        let layer = |n: &str| {
            layers.iter().position(|l| l.name == n).ok_or_else(|| {
                bad(
                    "junctions".into(),
                    format!("layer `{n}` is not in the puppet"),
                )
            })
        };
        let mut junctions = Vec::new();
        for j in &spec.junctions {
            junctions.push((
                layer(&j.a)?,
                layer(&j.b)?,
                joint(&j.joint, "junctions".into())?,
            ));
        }
        Ok(Puppet {
            skeleton,
            rest_joints,
            layers,
            junctions,
            width: size.0,
            height: size.1,
        })
    }

    /// Each layer's vertices when the skeleton stands at `joints` (same topology).
    pub fn skin(&self, joints: &[[f64; 2]]) -> Vec<Vec<[f64; 2]>> {
        let rest: Vec<&[[f64; 2]]> = self.layers.iter().map(|l| l.rest.as_slice()).collect();
        self.skin_shapes(&rest, joints)
    }

    /// [`Puppet::skin`] of deformed layer shapes (rest-space vertex positions, one slice
    /// per layer, e.g. a blended P̂_d), with the rest skinning weights.
    pub fn skin_shapes(&self, shapes: &[&[[f64; 2]]], joints: &[[f64; 2]]) -> Vec<Vec<[f64; 2]>> {
        self.layers
            .iter()
            .zip(shapes)
            .map(|(l, shape)| {
                let xf = self.bone_maps(l, joints);
                shape
                    .iter()
                    .zip(&l.weights)
                    .map(|(&v, w)| blend_maps(&xf, w, |t| t.apply(v)))
                    .collect()
            })
            .collect()
    }

    /// The inverse of skinning, approximately: frame-space layer vertices `posed` (the
    /// skeleton at `joints`) carried back to rest space by the weighted inverse bone maps.
    /// Exact wherever a vertex follows one bone, or all its bones move alike.
    pub fn unskin(&self, posed: &[Vec<[f64; 2]>], joints: &[[f64; 2]]) -> Vec<Vec<[f64; 2]>> {
        self.layers
            .iter()
            .zip(posed)
            .map(|(l, pos)| {
                let xf = self.bone_maps(l, joints);
                pos.iter()
                    .zip(&l.weights)
                    .map(|(&v, w)| blend_maps(&xf, w, |t| t.invert(v)))
                    .collect()
            })
            .collect()
    }

    fn bone_maps(&self, l: &PuppetLayer, joints: &[[f64; 2]]) -> Vec<BoneMap> {
        l.bones
            .iter()
            .map(|&c| {
                let p = self.skeleton.parents[c].expect("bones end at non-root joints");
                BoneMap::new(
                    [self.rest_joints[p], self.rest_joints[c]],
                    [joints[p], joints[c]],
                )
            })
            .collect()
    }
}

fn blend_maps(xf: &[BoneMap], w: &[f64], f: impl Fn(&BoneMap) -> [f64; 2]) -> [f64; 2] {
    let mut o = [0.0; 2];
    for (t, &wk) in xf.iter().zip(w) {
        let q = f(t);
        o[0] += wk * q[0];
        o[1] += wk * q[1];
    }
    o
}

/// A bone's map from its rest segment to its posed one: `a₁ + R(θ₁) S R(−θ₀)(v − a₀)` with
/// `S = diag(|posed| / |rest|, 1)` (stretch along the bone only).
#[derive(Debug, Clone, Copy)]
pub struct BoneMap {
    a0: [f64; 2],
    a1: [f64; 2],
    c0: (f64, f64),
    c1: (f64, f64),
    stretch: f64,
}

impl BoneMap {
    pub fn new(rest: [[f64; 2]; 2], posed: [[f64; 2]; 2]) -> BoneMap {
        let d = |s: [[f64; 2]; 2]| (s[1][0] - s[0][0], s[1][1] - s[0][1]);
        let (r, p) = (d(rest), d(posed));
        let (lr, lp) = (r.0.hypot(r.1), p.0.hypot(p.1));
        let (t0, t1) = (r.1.atan2(r.0), p.1.atan2(p.0));
        BoneMap {
            a0: rest[0],
            a1: posed[0],
            c0: (t0.cos(), t0.sin()),
            c1: (t1.cos(), t1.sin()),
            stretch: if lr > 1e-9 { lp / lr } else { 1.0 },
        }
    }
    pub fn apply(&self, v: [f64; 2]) -> [f64; 2] {
        let (x, y) = (v[0] - self.a0[0], v[1] - self.a0[1]);
        // Into the bone frame, stretch along the bone, out into the posed frame.
        let (u, w) = (
            self.c0.0 * x + self.c0.1 * y,
            -self.c0.1 * x + self.c0.0 * y,
        );
        let u = u * self.stretch;
        [
            self.a1[0] + self.c1.0 * u - self.c1.1 * w,
            self.a1[1] + self.c1.1 * u + self.c1.0 * w,
        ]
    }
    /// The rest point that [`BoneMap::apply`] sends to `v`.
    pub fn invert(&self, v: [f64; 2]) -> [f64; 2] {
        let (x, y) = (v[0] - self.a1[0], v[1] - self.a1[1]);
        let (u, w) = (
            self.c1.0 * x + self.c1.1 * y,
            -self.c1.1 * x + self.c1.0 * y,
        );
        let u = if self.stretch > 1e-12 {
            u / self.stretch
        } else {
            u
        };
        [
            self.a0[0] + self.c0.0 * u - self.c0.1 * w,
            self.a0[1] + self.c0.1 * u + self.c0.0 * w,
        ]
    }
}

/// The canonical rest skeleton of a drawn character: the joints of `canonical` (names of
/// the joint map's topology), read from the drawing's skeleton; parents collapse onto the
/// nearest canonical ancestor.
pub fn rest_skeleton(
    cfg_name: &str,
    drawn: &[crate::charcfg::DrawnJoint],
    canonical: &[String],
) -> Result<(Skeleton, Vec<[f64; 2]>), ToonError> {
    let mut order: Vec<usize> = Vec::with_capacity(drawn.len());
    // Parents before children, whatever the file's order.
    while order.len() < drawn.len() {
        let before = order.len();
        for (i, j) in drawn.iter().enumerate() {
            let ready = j
                .parent
                .as_ref()
                .is_none_or(|p| order.iter().any(|&o| &drawn[o].name == p));
            if !order.contains(&i) && ready {
                order.push(i);
            }
        }
        if order.len() == before {
            return Err(ToonError::Text {
                source_name: cfg_name.into(),
                line: 1,
                col: 1,
                detail: "the skeleton's parents form a cycle".into(),
            });
        }
    }
    let names: Vec<String> = order.iter().map(|&i| drawn[i].name.clone()).collect();
    let parents = order
        .iter()
        .map(|&i| {
            drawn[i]
                .parent
                .as_ref()
                .and_then(|p| names.iter().position(|n| n == p))
        })
        .collect();
    let full = Skeleton { names, parents };
    let map = crate::rig::JointMap {
        joints: canonical.iter().map(|n| (n.clone(), n.clone())).collect(),
    };
    let rig = crate::rig::bind(&map, cfg_name, "", &full)?;
    let loc = rig.source.iter().map(|&s| drawn[order[s]].loc).collect();
    Ok((rig.skeleton, loc))
}

/// Meshes one layer mask (1 channel, > 0.5 inside) with the relief crate's conforming
/// constrained Delaunay mesher (outline simplified by 0.75 px, 30° minimum angle).
pub fn mesh_layer(
    name: &str,
    mask: &inkgraph_raster::Raster,
    max_area: f64,
) -> Result<LayerMesh, ToonError> {
    use inkgraph_relief::mesh::{mesh_polygon, MeshOptions};
    let bad = |e: inkgraph_relief::ReliefError| ToonError::Param {
        param: format!("layers.{name}.mask"),
        detail: e.to_string(),
    };
    let data = mask
        .data
        .iter()
        .step_by(mask.channels)
        .map(|&v| v > 0.5)
        .collect();
    let pm = inkgraph_relief::PartMask::new(name, mask.width, mask.height, data).map_err(bad)?;
    let poly = inkgraph_relief::trace::trace(&pm, 0.75).map_err(bad)?;
    let m = mesh_polygon(
        name,
        &poly,
        &MeshOptions {
            max_area,
            min_angle_deg: 30.0,
        },
    )
    .map_err(bad)?;
    Ok(LayerMesh {
        vertices: m.vertices,
        triangles: m.triangles.iter().map(|t| t.map(|i| i as u32)).collect(),
    })
}
