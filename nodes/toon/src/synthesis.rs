//! Synthesis of a target frame from the style-aware puppet (ToonSynth §3.2, Fig. 5–7):
//! the per-frame tuples [P_d, P_p, P_t] of the source frames that the vote picked are
//! blended with the vote's weights — P_d by N-way ARAP interpolation (Baxter et al. 2009),
//! P_p linearly, P_t by rectifying each frame's texture to the template and blending the
//! colours linearly — and the puppet, deformed by P̂_d, is posed on the stylized target
//! skeleton `T_o(k) ⊕ P̂_p`.
//!
//! P_d is kept in rest space: the registered layer vertices carried back through the
//! inverse skinning of the frame's stylized skeleton S_p(i), so frames of different poses
//! blend as shapes and the target skeleton then poses the blend. The residual field P_r
//! (dense registration) is not part of this module yet.

use inkgraph_raster::Raster;
use inkgraph_register::nway_arap::NwayArap;
use inkgraph_register::warp::{warp_by_mesh, Outside, TriMesh, WarpOptions};

use crate::analysis::FrameAnalysis;
use crate::pose2::{Pose2, PoseDelta};
use crate::puppet::Puppet;
use crate::render::{render_sources, Rendered};
use crate::ToonError;

/// The style-aware puppet's tuple of one source frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuple {
    /// P_p = S_p ⊖ S_o.
    pub delta: PoseDelta,
    /// P_d: per layer, the registered shape in rest space.
    pub shapes: Vec<Vec<[f64; 2]>>,
    /// P_r: per layer and rest vertex, the residual displacement the dense registration
    /// of the template onto the rectified frame finds (rest space).
    pub residual: Vec<Vec<[f64; 2]>>,
    /// P_t: per layer, the frame's colours rectified to the template (RGBA, alpha = how
    /// much of the layer the frame shows there).
    pub textures: Vec<Raster>,
}

pub(crate) fn reg_err(what: &str, e: inkgraph_register::RegisterError) -> ToonError {
    ToonError::Param {
        param: what.into(),
        detail: e.to_string(),
    }
}

/// The tuple of an analysed exemplar frame (`frame` RGBA, `labels` its segmentation);
/// `template` and `template_masks` are the puppet's colours and layer masks (back to
/// front), which the residual is registered from.
pub fn tuple(
    puppet: &Puppet,
    frame: &Raster,
    labels: &[u8],
    a: &FrameAnalysis,
    template: &Raster,
    template_masks: &[Raster],
) -> Result<Tuple, ToonError> {
    let (w, h) = (puppet.width, puppet.height);
    let registered: Vec<Vec<[f64; 2]>> = a
        .skinned
        .iter()
        .zip(&a.lattices)
        .zip(&puppet.layers)
        .map(|((layer, lat), pl)| {
            let d: Vec<Option<[f64; 2]>> = layer
                .iter()
                .map(|&v| lat.map(v).map(|q| [q[0] - v[0], q[1] - v[1]]))
                .collect();
            let d = fill_displacements(d, &pl.triangles);
            layer
                .iter()
                .zip(&d)
                .map(|(v, d)| [v[0] + d[0], v[1] + d[1]])
                .collect()
        })
        .collect();
    let shapes: Vec<Vec<[f64; 2]>> = puppet
        .unskin(&registered, &a.joints)
        .into_iter()
        .zip(&puppet.layers)
        .map(|(shape, l)| unfold(shape, &l.rest, &l.triangles))
        .collect();
    let opts = WarpOptions {
        alpha: (frame.channels == 4).then_some(3),
        outside: Outside::Transparent,
        ..Default::default()
    };
    let mut textures = Vec::with_capacity(puppet.layers.len());
    let mut hidden = Vec::with_capacity(puppet.layers.len());
    let plane = |f: &dyn Fn(u8) -> bool| {
        Raster::from_data(
            "labels",
            w,
            h,
            1,
            labels.iter().map(|&l| f32::from(f(l))).collect(),
        )
        .map_err(|e| ToonError::Param {
            param: "labels".into(),
            detail: e.to_string(),
        })
    };
    for (k, layer) in puppet.layers.iter().enumerate() {
        let seg = plane(&|l| l as usize == k + 1)?;
        let mesh = TriMesh {
            positions: registered[k].clone(),
            triangles: layer.triangles.clone(),
        };
        let r = warp_by_mesh(frame, Some(&seg), &mesh, &layer.rest, w, h, &opts)
            .map_err(|e| reg_err(&format!("layers.{}", layer.name), e))?;
        let mut t = Raster::new(w, h, 4);
        for i in 0..w * h {
            t.data[i * 4..i * 4 + 3]
                .copy_from_slice(&r.image.data[i * r.image.channels..i * r.image.channels + 3]);
            t.data[i * 4 + 3] = r.coverage.data[i];
        }
        textures.push(t);
        // Where layers in front hide this one, carried to rest space the same way.
        let front = plane(&|l| l as usize > k + 1)?;
        let plain = WarpOptions {
            outside: Outside::Transparent,
            ..Default::default()
        };
        let hid = warp_by_mesh(&front, None, &mesh, &layer.rest, w, h, &plain)
            .map_err(|e| reg_err(&format!("layers.{}", layer.name), e))?;
        hidden.push(hid.image);
    }
    let residual = puppet
        .layers
        .iter()
        .enumerate()
        .map(|(k, l)| {
            crate::residual::residual(l, &textures[k], &hidden[k], template, &template_masks[k])
        })
        .collect::<Result<_, _>>()?;
    Ok(Tuple {
        delta: a.delta.clone(),
        shapes,
        residual,
        textures,
    })
}

/// Vertex neighbours of a triangle mesh.
fn neighbours(n: usize, tris: &[[u32; 3]]) -> Vec<Vec<usize>> {
    let mut nb = vec![Vec::new(); n];
    for t in tris {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (a, b) = (a as usize, b as usize);
            if !nb[a].contains(&b) {
                nb[a].push(b);
                nb[b].push(a);
            }
        }
    }
    nb
}

/// Displacements of the vertices the lattice does not reach (outside its squares): the
/// mean of their known neighbours', spreading inwards from the known ones.
fn fill_displacements(mut d: Vec<Option<[f64; 2]>>, tris: &[[u32; 3]]) -> Vec<[f64; 2]> {
    let nb = neighbours(d.len(), tris);
    for _ in 0..d.len() {
        let missing: Vec<usize> = (0..d.len()).filter(|&i| d[i].is_none()).collect();
        if missing.is_empty() {
            break;
        }
        let mut changed = false;
        for i in missing {
            let known: Vec<[f64; 2]> = nb[i].iter().filter_map(|&j| d[j]).collect();
            if !known.is_empty() {
                let k = known.len() as f64;
                d[i] = Some([
                    known.iter().map(|p| p[0]).sum::<f64>() / k,
                    known.iter().map(|p| p[1]).sum::<f64>() / k,
                ]);
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    d.into_iter().map(|x| x.unwrap_or([0.0; 2])).collect()
}

fn folded(pos: &[[f64; 2]], rest: &[[f64; 2]], tris: &[[u32; 3]]) -> bool {
    let area = |p: &[[f64; 2]], t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| p[i as usize]);
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    tris.iter().any(|t| area(pos, t) * area(rest, t) <= 0.0)
}

/// A rest-space shape with no triangle inverted against the rest mesh (N-way ARAP needs
/// positive determinants): its displacement from rest is smoothed (Laplacian passes) until
/// no triangle folds; if 50 passes do not unfold it, the rest shape is kept.
fn unfold(mut shape: Vec<[f64; 2]>, rest: &[[f64; 2]], tris: &[[u32; 3]]) -> Vec<[f64; 2]> {
    let nb = neighbours(rest.len(), tris);
    for _ in 0..50 {
        if !folded(&shape, rest, tris) {
            return shape;
        }
        let d: Vec<[f64; 2]> = shape
            .iter()
            .zip(rest)
            .map(|(s, r)| [s[0] - r[0], s[1] - r[1]])
            .collect();
        for (i, s) in shape.iter_mut().enumerate() {
            let k = nb[i].len() as f64 + 1.0;
            let m = nb[i]
                .iter()
                .fold(d[i], |a, &j| [a[0] + d[j][0], a[1] + d[j][1]]);
            *s = [rest[i][0] + m[0] / k, rest[i][1] + m[1] / k];
        }
    }
    if folded(&shape, rest, tris) {
        rest.to_vec()
    } else {
        shape
    }
}

/// How much of the method a synthesized frame uses: the paper's ablation ladder (§4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Ladder {
    /// The template's rest shapes and texture posed on the stylized skeleton.
    Skeleton,
    /// + the blended ARAP shapes P̂_d.
    Arap,
    /// + the blended residual P̂_r.
    Residual,
    /// + the blended rectified textures P̂_t.
    Texture,
}

/// Synthesis over a fixed set of source tuples (N-way ARAP factored once per layer).
pub struct Synthesizer<'a> {
    puppet: &'a Puppet,
    tuples: &'a [Tuple],
    nway: Vec<NwayArap>,
}

/// A synthesized target frame and its stylized skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct Synthesized {
    pub rendered: Rendered,
    pub joints: Vec<[f64; 2]>,
}

impl<'a> Synthesizer<'a> {
    pub fn new(puppet: &'a Puppet, tuples: &'a [Tuple]) -> Result<Self, ToonError> {
        if tuples.is_empty() {
            return Err(ToonError::Frames {
                input: "exemplars".into(),
                detail: "no analysed exemplar frame".into(),
            });
        }
        let nway = puppet
            .layers
            .iter()
            .enumerate()
            .map(|(k, l)| {
                let reference = TriMesh {
                    positions: l.rest.clone(),
                    triangles: l.triangles.clone(),
                };
                let copies: Vec<Vec<[f64; 2]>> =
                    tuples.iter().map(|t| t.shapes[k].clone()).collect();
                NwayArap::new(&reference, &copies)
                    .map_err(|e| reg_err(&format!("layers.{}", l.name), e))
            })
            .collect::<Result<_, _>>()?;
        Ok(Synthesizer {
            puppet,
            tuples,
            nway,
        })
    }

    /// Target frame `target` (its retargeted skeletal pose T_o(k)) from the vote's source
    /// frames and weights (indices into the tuples), up to `ladder`, with `texture` and
    /// `masks` the template's colours.
    pub fn frame(
        &self,
        target: &Pose2,
        votes: &[(usize, f64)],
        ladder: Ladder,
        texture: &Raster,
        masks: &[Raster],
    ) -> Result<Synthesized, ToonError> {
        let n = self.tuples.len();
        if let Some(&(i, _)) = votes.iter().find(|v| v.0 >= n) {
            return Err(ToonError::Frames {
                input: "votes".into(),
                detail: format!("source frame {i} of {n}"),
            });
        }
        let mut w = vec![0.0; n];
        for &(i, x) in votes {
            w[i] += x;
        }
        let ds: Vec<&PoseDelta> = self.tuples.iter().map(|t| &t.delta).collect();
        let delta = PoseDelta::blend(&ds, &w)?;
        let joints = target.plus(&delta).positions(&self.puppet.skeleton);
        let mut shapes: Vec<Vec<[f64; 2]>> = if ladder >= Ladder::Arap {
            self.nway
                .iter()
                .map(|nw| nw.interpolate(&w))
                .collect::<Result<_, _>>()
                .map_err(|e| reg_err("weights", e))?
        } else {
            self.puppet.layers.iter().map(|l| l.rest.clone()).collect()
        };
        if ladder >= Ladder::Residual {
            for (k, shape) in shapes.iter_mut().enumerate() {
                for (t, &wi) in self.tuples.iter().zip(&w).filter(|(_, &wi)| wi > 0.0) {
                    let s: f64 = w.iter().sum();
                    for (v, r) in shape.iter_mut().zip(&t.residual[k]) {
                        v[0] += wi / s * r[0];
                        v[1] += wi / s * r[1];
                    }
                }
            }
        }
        let refs: Vec<&[[f64; 2]]> = shapes.iter().map(|s| s.as_slice()).collect();
        let posed = self.puppet.skin_shapes(&refs, &joints);
        let (w_px, h_px) = (self.puppet.width, self.puppet.height);
        let rendered = if ladder >= Ladder::Texture {
            let blended: Vec<Raster> = (0..self.puppet.layers.len())
                .map(|k| self.blend_texture(k, &w, texture, &masks[k]))
                .collect();
            let src: Vec<(&Raster, Option<&Raster>)> = blended.iter().map(|t| (t, None)).collect();
            render_sources(self.puppet, &src, &posed, w_px, h_px)?
        } else {
            let src: Vec<(&Raster, Option<&Raster>)> =
                masks.iter().map(|m| (texture, Some(m))).collect();
            render_sources(self.puppet, &src, &posed, w_px, h_px)?
        };
        Ok(Synthesized { rendered, joints })
    }

    /// P̂_t of layer `k`: the rectified colours blended by `w` where the frames show the
    /// layer, the template's colours where none of them does (occluded in all).
    fn blend_texture(&self, k: usize, w: &[f64], texture: &Raster, mask: &Raster) -> Raster {
        let (wd, ht) = (self.puppet.width, self.puppet.height);
        let mut out = Raster::new(wd, ht, 4);
        for i in 0..wd * ht {
            let inside = mask.data[i] > 0.5;
            let (mut acc, mut cov) = ([0.0f64; 3], 0.0f64);
            for (t, &wi) in self.tuples.iter().zip(w).filter(|(_, &wi)| wi > 0.0) {
                let c = t.textures[k].data[i * 4 + 3] as f64 * wi;
                for (a, &v) in acc.iter_mut().zip(&t.textures[k].data[i * 4..i * 4 + 3]) {
                    *a += c * v as f64;
                }
                cov += c;
            }
            let px = &mut out.data[i * 4..i * 4 + 4];
            if !inside {
                continue;
            }
            let tex = &texture.data[i * texture.channels..i * texture.channels + 3];
            let s: f64 = w.iter().sum();
            let a = (cov / s.max(1e-12)).clamp(0.0, 1.0);
            for ch in 0..3 {
                let blended = if cov > 1e-6 {
                    acc[ch] / cov
                } else {
                    tex[ch] as f64
                };
                px[ch] = (a * blended + (1.0 - a) * tex[ch] as f64) as f32;
            }
            px[3] = if texture.channels == 4 {
                texture.data[i * 4 + 3]
            } else {
                1.0
            };
        }
        out
    }
}
