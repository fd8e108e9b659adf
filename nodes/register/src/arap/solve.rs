//! The coarse-to-fine push/regularize loop of Sýkora et al. 2009 (§3.2–3.4) over one or
//! several lattices (ToonSynth §3.1).

use super::block::{best_shift, best_shift_visible, frame_point, SourceBlock};
use super::lattice::Lattice;
use super::prefilter::prefilter;
use super::pyramid::{fitting_levels, pyramid, to_level};
use super::regularize::{point_frames, regularize, CellPin};
use super::{ArapParams, Junction, Layer, Pin, PushParams, RegisteredLattice};
use crate::warp::mesh::barycentric;
use crate::warp::{rasterize, NO_TRIANGLE};
use crate::RegisterError;
use inkgraph_raster::{sample_bilinear, Raster};
use rayon::prelude::*;

/// Registers `source` (its shape given by `mask`) to `target` with one ARAP lattice.
pub fn register(
    source: &Raster,
    mask: &Raster,
    target: &Raster,
    params: &ArapParams,
    pins: &[Pin],
) -> Result<RegisteredLattice, RegisterError> {
    let layer = Layer {
        source,
        mask,
        target,
    };
    let mut out = register_layered(&[layer], &[], params, pins)?;
    Ok(out.remove(0))
}

/// Pyramids of one layer's matching images.
struct Prepared {
    lattice: Lattice,
    source: Vec<Raster>,
    mask: Vec<Raster>,
    target: Vec<Raster>,
}

/// Checks the inputs of a layer and builds its lattice and pyramids.
pub(crate) fn prepare_layer(
    layer: &Layer,
    k: usize,
    spacing: usize,
    push: &PushParams,
    many: bool,
) -> Result<super::SolveInputs, RegisterError> {
    let name = |s: &str| {
        if many {
            format!("layers[{k}].{s}")
        } else {
            s.to_string()
        }
    };
    let (sn, mn, tn) = (name("source"), name("mask"), name("target"));
    layer.source.validate(&sn)?;
    layer.mask.validate(&mn)?;
    layer.target.validate(&tn)?;
    layer.source.check_same_size(&sn, layer.mask, &mn)?;
    layer.source.check_same_size(&sn, layer.target, &tn)?;
    if layer.mask.channels != 1 {
        return Err(RegisterError::Invalid {
            input: mn,
            detail: format!("a mask has 1 channel, not {}", layer.mask.channels),
        });
    }
    let lattice = Lattice::over_mask(layer.mask, spacing, &mn)?;
    let (w, h) = layer.source.size();
    let levels = fitting_levels(w, h, push.levels, 32);
    // Distance images are normalized to [0, 1], so box averaging keeps them comparable
    // across levels.
    let scaled = |img: Raster| pyramid(&img, levels);
    let mut src = scaled(prefilter(layer.source, push.prefilter));
    let mut tgt = scaled(prefilter(layer.target, push.prefilter));
    if let Some(f) = push.fine_prefilter {
        let fine = push.fine_levels.min(levels);
        let (fs, ft) = (
            pyramid(&prefilter(layer.source, f), fine),
            pyramid(&prefilter(layer.target, f), fine),
        );
        src[..fine].clone_from_slice(&fs[..fine]);
        tgt[..fine].clone_from_slice(&ft[..fine]);
    }
    // Blocks count the pixels within `block` level px of the mask, so an outline is seen
    // with its surroundings on both sides (a mask cut just outside a line would make the
    // line's profile one-sided and bias the match under scaling).
    let msk = pyramid(layer.mask, levels)
        .iter()
        .map(|m| dilate(m, push.block))
        .collect();
    Ok((lattice, src, msk, tgt))
}

/// Binary square dilation (inside where > 0.5) by `r` px, separable max (running counts
/// of inside pixels along rows, then columns).
pub(crate) fn dilate(mask: &Raster, r: usize) -> Raster {
    let (w, h) = mask.size();
    let inside: Vec<u32> = mask.data.iter().map(|&v| u32::from(v > 0.5)).collect();
    // Pixels within r along the row, by prefix sums.
    let mut rows = vec![0u32; w * h];
    let mut pre = vec![0u32; w.max(h) + 1];
    for y in 0..h {
        for x in 0..w {
            pre[x + 1] = pre[x] + inside[y * w + x];
        }
        for x in 0..w {
            let (a, b) = (x.saturating_sub(r), (x + r).min(w - 1));
            rows[y * w + x] = u32::from(pre[b + 1] > pre[a]);
        }
    }
    let mut out = vec![0.0f32; w * h];
    for x in 0..w {
        for y in 0..h {
            pre[y + 1] = pre[y] + rows[y * w + x];
        }
        for y in 0..h {
            let (a, b) = (y.saturating_sub(r), (y + r).min(h - 1));
            out[y * w + x] = f32::from(u8::from(pre[b + 1] > pre[a]));
        }
    }
    Raster::from_data("mask", w, h, 1, out).expect("sizes match")
}

/// Registers several layers, each to its own target, joined at `junctions`, with `pins`.
/// Returns one registered lattice per layer, in order.
pub fn register_layered(
    layers: &[Layer],
    junctions: &[Junction],
    params: &ArapParams,
    pins: &[Pin],
) -> Result<Vec<RegisteredLattice>, RegisterError> {
    register_layered_with_progress(layers, junctions, params, pins, &|_, _| {})
}

/// [`register_layered`] reporting `progress(done, total)` after every push/regularize
/// iteration: `total` is levels × iterations (times the number of layers when they are
/// registered one after another, front to back: occlusion on, no junctions), and a level
/// that stops early counts all its iterations as done.
pub fn register_layered_with_progress(
    layers: &[Layer],
    junctions: &[Junction],
    params: &ArapParams,
    pins: &[Pin],
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Vec<RegisteredLattice>, RegisterError> {
    params.push.validate()?;
    if layers.is_empty() {
        return Err(RegisterError::Invalid {
            input: "layers".into(),
            detail: "no layers to register".into(),
        });
    }
    for (name, v) in [
        ("pin_weight", params.pin_weight),
        ("junction_weight", params.junction_weight),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(RegisterError::Invalid {
                input: name.into(),
                detail: format!("{v}; must be finite and > 0"),
            });
        }
    }
    let many = layers.len() > 1;
    let mut prep = Vec::with_capacity(layers.len());
    for (k, l) in layers.iter().enumerate() {
        let (lattice, source, mask, target) =
            prepare_layer(l, k, params.spacing, &params.push, many)?;
        prep.push(Prepared {
            lattice,
            source,
            mask,
            target,
        });
    }
    let pin_cells = locate_pins(&prep, pins, params.pin_weight)?;
    let junction_cells = locate_junctions(&prep, junctions)?;
    let mut cur: Vec<Vec<[f64; 2]>> = prep.iter().map(|p| p.lattice.rest.clone()).collect();
    let n = prep.len();
    let joint = Joint {
        layers,
        prep: &prep,
        pin_cells: &pin_cells,
        junctions,
        junction_cells: &junction_cells,
        params,
    };
    // With occlusion and no junctions the layers do not depend on the ones behind them, so
    // they are registered front to back, each seeing the final meshes of those in front;
    // junctions couple the layers, so then all run together (occluders at their current
    // meshes).
    if params.occlusion && junctions.is_empty() && n > 1 {
        for (run, li) in (0..n).rev().enumerate() {
            let report = |d: u64, t: u64| progress(run as u64 * t + d, n as u64 * t);
            joint.solve(li..li + 1, &mut cur, &report);
        }
    } else {
        joint.solve(0..n, &mut cur, progress);
    }
    Ok(prep
        .into_iter()
        .zip(cur)
        .map(|(p, deformed)| RegisteredLattice {
            lattice: p.lattice,
            deformed,
        })
        .collect())
}

/// The inputs shared by every run of the push/regularize loop.
struct Joint<'a> {
    layers: &'a [Layer<'a>],
    prep: &'a [Prepared],
    pin_cells: &'a [Vec<CellPin>],
    junctions: &'a [Junction],
    junction_cells: &'a [(super::Located, super::Located)],
    params: &'a ArapParams,
}

impl Joint<'_> {
    /// The coarse-to-fine loop over the layers `active` (the others keep their meshes in
    /// `cur` and only hide what they cover). `progress` counts levels × iterations.
    fn solve(
        &self,
        active: std::ops::Range<usize>,
        cur: &mut [Vec<[f64; 2]>],
        progress: &(dyn Fn(u64, u64) + Sync),
    ) {
        let (prep, params) = (self.prep, self.params);
        let mut angles: Vec<Vec<f64>> = prep
            .iter()
            .map(|p| vec![0.0; p.lattice.cells.len()])
            .collect();
        let levels = prep.iter().map(|p| p.source.len()).min().unwrap_or(1);
        let push = &params.push;
        let total = (levels * push.iterations) as u64;
        for level in (0..levels).rev() {
            let done_before = ((levels - 1 - level) * push.iterations) as u64;
            let blocks = self.blocks(&active, level);
            let r0 = if level + 1 == levels {
                push.radius
            } else {
                push.fine_radius
            };
            for k in 0..push.iterations {
                let radius = push.radius_at(r0, k);
                let change = self.iterate(&active, &blocks, cur, &mut angles, level, radius);
                if change < CONVERGED {
                    break;
                }
                if k + 1 < push.iterations {
                    progress(done_before + k as u64 + 1, total);
                }
            }
            progress(done_before + push.iterations as u64, total);
        }
    }

    /// The source blocks of the active layers on `level` (empty for the others).
    fn blocks(&self, active: &std::ops::Range<usize>, level: usize) -> Vec<Vec<SourceBlock>> {
        let half = self.params.push.block;
        (0..self.prep.len())
            .map(|li| {
                if !active.contains(&li) {
                    return Vec::new();
                }
                let p = &self.prep[li];
                p.lattice
                    .rest
                    .par_iter()
                    .map(|&q| {
                        SourceBlock::new(&p.source[level], &p.mask[level], to_level(q, level), half)
                    })
                    .collect()
            })
            .collect()
    }

    /// One push and regularization of the active layers; returns the largest move (px).
    fn iterate(
        &self,
        active: &std::ops::Range<usize>,
        blocks: &[Vec<SourceBlock>],
        cur: &mut [Vec<[f64; 2]>],
        angles: &mut [Vec<f64>],
        level: usize,
        radius: usize,
    ) -> f64 {
        let (prep, params) = (self.prep, self.params);
        let n = prep.len();
        let mut pushed = vec![Vec::new(); n];
        let mut metrics = vec![Vec::new(); n];
        for li in active.clone() {
            let frozen = frozen_points(&prep[li].lattice, &self.pin_cells[li]);
            let hidden = (params.occlusion && li + 1 < n).then(|| {
                occluders(
                    self.layers,
                    prep,
                    cur,
                    li + 1,
                    &prep[li].target[level],
                    level,
                )
            });
            let at = Push {
                cur: &cur[li],
                angles: &angles[li],
                frozen: &frozen,
                hidden: hidden.as_ref(),
                level,
                radius,
            };
            (pushed[li], metrics[li]) = push_points(&prep[li], &blocks[li], &at, &params.push);
        }
        let mut cell_pins = self.pin_cells.to_vec();
        for (j, (la, lb)) in self.junctions.iter().zip(self.junction_cells) {
            let pa = prep[j.a].lattice.interpolate(&pushed[j.a], *la);
            let pb = prep[j.b].lattice.interpolate(&pushed[j.b], *lb);
            let goal = [(pa[0] + pb[0]) / 2.0, (pa[1] + pb[1]) / 2.0];
            for (layer, at) in [(j.a, la), (j.b, lb)] {
                cell_pins[layer].push(CellPin {
                    cell: at.cell,
                    rest: j.at,
                    goal,
                    weight: params.junction_weight,
                });
            }
        }
        let mut change: f64 = 0.0;
        for li in active.clone() {
            cell_pins[li].sort_by_key(|p| p.cell);
            let (x, a) = regularize(
                &prep[li].lattice,
                &pushed[li],
                &metrics[li],
                &cell_pins[li],
                params.rigidity,
            );
            change = change.max(
                x.iter()
                    .zip(&cur[li])
                    .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
                    .fold(0.0, f64::max),
            );
            cur[li] = x;
            angles[li] = a;
        }
        change
    }
}

/// Where and how one layer's points push in one iteration.
struct Push<'a> {
    cur: &'a [[f64; 2]],
    angles: &'a [f64],
    frozen: &'a [bool],
    /// Where the layers in front cover the target (level pixels), if any.
    hidden: Option<&'a Raster>,
    level: usize,
    radius: usize,
}

/// One push of every control point of a layer: its block matched in the target at the
/// point's current position and rotation, on pyramid level `at.level`. With `at.hidden`,
/// the samples under the layers in front do not count and the point's metric is scaled by
/// the share of its block that was seen.
fn push_points(
    p: &Prepared,
    blocks: &[SourceBlock],
    at: &Push,
    push: &PushParams,
) -> (Vec<[f64; 2]>, Vec<[[f64; 2]; 2]>) {
    let (cur, level, radius, subpixel) = (at.cur, at.level, at.radius, push.subpixel);
    let frames = point_frames(&p.lattice, at.angles);
    let scale = (1usize << level) as f64;
    let target = &p.target[level];
    (0..cur.len())
        .into_par_iter()
        .map(|i| {
            let b = &blocks[i];
            let iso = |w: f64| [[w, 0.0], [0.0, w]];
            if at.frozen[i] {
                return (cur[i], iso(1.0));
            }
            if !informative(b, &push.prefilter_at(level), level) {
                return (cur[i], iso(UNINFORMED_WEIGHT));
            }
            let c = to_level(cur[i], level);
            let found = match at.hidden {
                None => best_shift(b, target, c, frames[i], radius, subpixel).map(|m| (m, 1.0)),
                Some(h) => best_shift_visible(b, target, h, c, frames[i], radius, subpixel)
                    .map(|(m, seen)| (m, seen as f64 / b.count as f64)),
            };
            match found {
                Some((m, share)) => {
                    let d = [
                        m.shift[0] as f64 + m.refine[0],
                        m.shift[1] as f64 + m.refine[1],
                    ];
                    let q = frame_point([0.0, 0.0], frames[i], d);
                    let mut m = target_metric(b.tensor, frames[i]);
                    if share < 1.0 {
                        m = m.map(|row| row.map(|v| v * share));
                    }
                    ([cur[i][0] + scale * q[0], cur[i][1] + scale * q[1]], m)
                }
                None => (cur[i], iso(UNINFORMED_WEIGHT)),
            }
        })
        .unzip()
}

/// Where the layers `front..` cover the target on pyramid level `level` (1 inside, one
/// channel, the size of `like`): each front layer's mask carried through its current
/// lattice mesh (a pixel covered by a deformed triangle reads the mask at the same
/// barycentric point of the rest triangle).
fn occluders(
    layers: &[Layer],
    prep: &[Prepared],
    cur: &[Vec<[f64; 2]>],
    front: usize,
    like: &Raster,
    level: usize,
) -> Raster {
    let (w, h) = like.size();
    let mut out = vec![0.0f32; w * h];
    for li in front..prep.len() {
        let lat = &prep[li].lattice;
        let pos: Vec<[f64; 2]> = cur[li].iter().map(|&q| to_level(q, level)).collect();
        let tris: Vec<[u32; 3]> = lat
            .triangles()
            .iter()
            .map(|t| t.map(|i| i as u32))
            .collect();
        let ids = rasterize(&pos, &tris, w, h);
        let mask = layers[li].mask;
        out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, o) in row.iter_mut().enumerate() {
                let t = ids[y * w + x];
                if *o > 0.5 || t == NO_TRIANGLE {
                    continue;
                }
                let tri = tris[t as usize];
                let Some(b) = barycentric(&pos, tri, [x as f64, y as f64]) else {
                    continue;
                };
                let mut r = [0.0f64; 2];
                for (k, &v) in tri.iter().enumerate() {
                    r[0] += b[k] * lat.rest[v as usize][0];
                    r[1] += b[k] * lat.rest[v as usize][1];
                }
                let mut px = [0.0f32];
                sample_bilinear(mask, r[0] as f32, r[1] as f32, &mut px);
                *o = f32::from(u8::from(px[0] > 0.5));
            }
        });
    }
    Raster::from_data("occluders", w, h, 1, out).expect("sizes match")
}

/// Weight of a control point that cannot push (flat block) in its squares' first fit.
const UNINFORMED_WEIGHT: f64 = 0.05;

/// A level ends early once no control point moves more than this (px) in an iteration.
const CONVERGED: f64 = 0.01;

/// Isotropic share of a pushed point's metric.
const ISOTROPIC: f64 = 0.02;

/// `R (T + εI) Rᵀ`: the block's structure tensor `T` (unit trace, source frame) carried
/// into the target by the point's rotation: the directions its push can be trusted in (a
/// point on a line: its normal; the aperture problem).
fn target_metric(t: [[f64; 2]; 2], r: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let a = [
        [t[0][0] + ISOTROPIC, t[0][1]],
        [t[1][0], t[1][1] + ISOTROPIC],
    ];
    let mut out = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            for k in 0..2 {
                for l in 0..2 {
                    out[i][j] += r[i][k] * a[k][l] * r[j][l];
                }
            }
        }
    }
    out
}

/// A block can push when enough of it lies inside the mask and its content is not flat;
/// on a distance image it must also reach ink (within 1.5 px), because the distance to a
/// line that is not in the block changes under stretching and would bias the match.
/// `level`: the pyramid level of the block (the distances there are box averages).
pub(crate) fn informative(b: &SourceBlock, prefilter: &super::Prefilter, level: usize) -> bool {
    let side = 2 * b.half + 1;
    let near_ink = match *prefilter {
        super::Prefilter::Distance { max, .. } => b.min <= 1.5 * (1 << level) as f32 / max,
        _ => true,
    };
    b.count * 4 >= side * side && b.variance > 1e-6 && near_ink
}

/// Points of squares that hold a pin: pins override their pushing.
fn frozen_points(lat: &Lattice, pins: &[CellPin]) -> Vec<bool> {
    let mut f = vec![false; lat.rest.len()];
    for p in pins {
        for &i in &lat.cells[p.cell] {
            f[i] = true;
        }
    }
    f
}

fn locate_pins(
    prep: &[Prepared],
    pins: &[Pin],
    weight: f64,
) -> Result<Vec<Vec<CellPin>>, RegisterError> {
    let mut out = vec![Vec::new(); prep.len()];
    for (k, pin) in pins.iter().enumerate() {
        let input = format!("pins[{k}]");
        let lat = &prep
            .get(pin.layer)
            .ok_or_else(|| RegisterError::Invalid {
                input: input.clone(),
                detail: format!(
                    "layer {} does not exist ({} layer(s))",
                    pin.layer,
                    prep.len()
                ),
            })?
            .lattice;
        if !(pin.to.iter().chain(&pin.at).all(|v| v.is_finite())) {
            return Err(RegisterError::Invalid {
                input,
                detail: "non-finite coordinate".into(),
            });
        }
        let at = lat
            .locate(pin.at)
            .ok_or(RegisterError::PointOutsideLattice {
                input,
                x: pin.at[0],
                y: pin.at[1],
            })?;
        out[pin.layer].push(CellPin {
            cell: at.cell,
            rest: pin.at,
            goal: pin.to,
            weight,
        });
    }
    for v in &mut out {
        v.sort_by_key(|p| p.cell);
    }
    Ok(out)
}

fn locate_junctions(
    prep: &[Prepared],
    junctions: &[Junction],
) -> Result<Vec<(super::Located, super::Located)>, RegisterError> {
    junctions
        .iter()
        .enumerate()
        .map(|(k, j)| {
            let input = format!("junctions[{k}]");
            let find = |layer: usize| {
                let p = prep.get(layer).ok_or_else(|| RegisterError::Invalid {
                    input: input.clone(),
                    detail: format!("layer {layer} does not exist ({} layer(s))", prep.len()),
                })?;
                p.lattice
                    .locate(j.at)
                    .ok_or(RegisterError::PointOutsideLattice {
                        input: format!("{input} (layer {layer})"),
                        x: j.at[0],
                        y: j.at[1],
                    })
            };
            if j.a == j.b {
                return Err(RegisterError::Invalid {
                    input: input.clone(),
                    detail: "a junction joins two different layers".into(),
                });
            }
            Ok((find(j.a)?, find(j.b)?))
        })
        .collect()
}
