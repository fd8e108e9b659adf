//! Quadratic registration (rigid bodies §5.1): the push/regularize loop of Sýkora et al.
//! 2009 where the regularizer is one quadratic deformation (Müller et al. 2005 §4.3) fitted
//! by least squares to the pushed control points.

use super::Quadratic;
use crate::arap::block::{best_shift, frame_point, SourceBlock};
use crate::arap::pyramid::to_level;
use crate::arap::{Layer, PushParams};
use crate::RegisterError;
use inkgraph_raster::Raster;
use rayon::prelude::*;

/// Parameters of the quadratic registration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadraticParams {
    /// Spacing of the control points (a lattice over the mask, px at full resolution).
    pub spacing: usize,
    pub push: PushParams,
    /// Weight of a pin in the least-squares fit (each pushed point weighs 1).
    pub pin_weight: f64,
    /// Levenberg–Marquardt steps of the direct refinement on the finest level after the
    /// push/fit loop ([`super::direct`]; 0: the paper's form, the loop alone). Not run
    /// with pins (they are balanced against the pushes in the loop's fit).
    pub direct: usize,
}

impl Default for QuadraticParams {
    fn default() -> Self {
        QuadraticParams {
            spacing: 5,
            push: PushParams {
                fine_prefilter: Some(crate::arap::Prefilter::Intensity),
                fine_levels: 1,
                radius: 6,
                levels: 3,
                iterations: 8,
                ..PushParams::default()
            },
            pin_weight: 20.0,
            direct: 20,
        }
    }
}

/// The fitted deformation and the control points it was fitted to.
#[derive(Debug, Clone, PartialEq)]
pub struct QuadraticRegistration {
    /// `D`, mapping source pixels to target pixels.
    pub d: Quadratic,
    /// Rest positions of the control points (source px).
    pub points: Vec<[f64; 2]>,
    /// Their last pushed positions (target px).
    pub pushed: Vec<[f64; 2]>,
    /// Whether each point's block could push (content inside the mask, not flat).
    pub informative: Vec<bool>,
}

/// Registers `source` (its shape given by `mask`) to `target` by one quadratic deformation.
/// `pins` are `(source point, target point)` pairs fitted with `pin_weight`.
pub fn register(
    source: &Raster,
    mask: &Raster,
    target: &Raster,
    params: &QuadraticParams,
    pins: &[([f64; 2], [f64; 2])],
) -> Result<QuadraticRegistration, RegisterError> {
    register_with_progress(source, mask, target, params, pins, &|_, _| {})
}

/// [`register`] reporting `progress(done, total)` after every push/fit iteration: `total`
/// is levels × iterations, and a level that stops early counts all its iterations as done.
pub fn register_with_progress(
    source: &Raster,
    mask: &Raster,
    target: &Raster,
    params: &QuadraticParams,
    pins: &[([f64; 2], [f64; 2])],
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<QuadraticRegistration, RegisterError> {
    params.push.validate()?;
    if !(params.pin_weight.is_finite() && params.pin_weight > 0.0) {
        return Err(RegisterError::Invalid {
            input: "pin_weight".into(),
            detail: format!("{}; must be finite and > 0", params.pin_weight),
        });
    }
    let layer = Layer {
        source,
        mask,
        target,
    };
    let (lattice, src, msk, tgt) =
        crate::arap::solve_prepare(&layer, params.spacing, &params.push)?;
    let (origin, spacing) = (lattice.origin, lattice.spacing);
    let points = lattice.rest;
    let levels = src.len();
    let push = &params.push;
    let mut d = Quadratic::identity();
    let mut pushed = points.clone();
    let mut informative = vec![false; points.len()];
    let total = (levels * push.iterations) as u64;
    for level in (0..levels).rev() {
        let done_before = ((levels - 1 - level) * push.iterations) as u64;
        // On coarse levels the lattice is thinned to one point per 2^level (the blocks there
        // cover 2^level times more source pixels, so neighbours would repeat each other);
        // the points left out get an empty block.
        let stride = 1i64 << level;
        let on_level = |p: &[f64; 2]| {
            let gx = ((p[0] - origin[0]) / spacing).round() as i64;
            let gy = ((p[1] - origin[1]) / spacing).round() as i64;
            gx % stride == 0 && gy % stride == 0
        };
        let blocks: Vec<SourceBlock> = points
            .par_iter()
            .map(|q| {
                if on_level(q) {
                    SourceBlock::new(&src[level], &msk[level], to_level(*q, level), push.block)
                } else {
                    SourceBlock::empty(push.block)
                }
            })
            .collect();
        informative = blocks
            .iter()
            .map(|b| {
                b.count > 0 && crate::arap::informative_block(b, &push.prefilter_at(level), level)
            })
            .collect();
        if informative.iter().filter(|&&b| b).count() < 6 {
            return Err(RegisterError::QuadraticFit {
                input: "source".into(),
                points: informative.iter().filter(|&&b| b).count(),
            });
        }
        let r0 = if level + 1 == levels {
            push.radius
        } else {
            push.fine_radius
        };
        let scale = (1usize << level) as f64;
        for k in 0..push.iterations {
            let radius = push.radius_at(r0, k);
            let frames: Vec<[[f64; 2]; 2]> = points.iter().map(|&p| d.jacobian(p)).collect();
            pushed = points
                .par_iter()
                .zip(&blocks)
                .zip(&frames)
                .zip(&informative)
                .map(|(((&p, b), &frame), &inf)| {
                    let cur = d.apply(p);
                    if !inf {
                        return cur;
                    }
                    match best_shift(
                        b,
                        &tgt[level],
                        to_level(cur, level),
                        frame,
                        radius,
                        push.subpixel,
                    ) {
                        Some(m) => {
                            let s = [
                                m.shift[0] as f64 + m.refine[0],
                                m.shift[1] as f64 + m.refine[1],
                            ];
                            let q = frame_point([0.0, 0.0], frame, s);
                            [cur[0] + scale * q[0], cur[1] + scale * q[1]]
                        }
                        None => cur,
                    }
                })
                .collect();
            let next = fit_with_pins(
                &points,
                &pushed,
                &blocks,
                &informative,
                &frames,
                pins,
                params.pin_weight,
            )?;
            let change = points
                .iter()
                .zip(&informative)
                .filter(|(_, &inf)| inf)
                .map(|(&p, _)| {
                    let (a, b) = (d.apply(p), next.apply(p));
                    (a[0] - b[0]).hypot(a[1] - b[1])
                })
                .fold(0.0, f64::max);
            d = next;
            if change < CONVERGED {
                break;
            }
            if k + 1 < push.iterations {
                progress(done_before + k as u64 + 1, total);
            }
        }
        progress(done_before + push.iterations as u64, total);
    }
    if params.direct > 0 && pins.is_empty() {
        d = super::direct::refine(&d, &src[0], &msk[0], &tgt[0], params.direct);
    }
    Ok(QuadraticRegistration {
        d,
        points,
        pushed,
        informative,
    })
}

/// Least-squares `D` over the informative pushed points, each weighted by its block's
/// structure tensor carried into the target frame (`J⁻ᵀ (T + εI) J⁻¹`, so a point on a
/// straight line constrains only its normal), plus the weighted pins.
fn fit_with_pins(
    points: &[[f64; 2]],
    pushed: &[[f64; 2]],
    blocks: &[SourceBlock],
    informative: &[bool],
    frames: &[[[f64; 2]; 2]],
    pins: &[([f64; 2], [f64; 2])],
    pin_weight: f64,
) -> Result<Quadratic, RegisterError> {
    let mut src = Vec::with_capacity(points.len() + pins.len());
    let mut dst = Vec::with_capacity(src.capacity());
    let mut m = Vec::with_capacity(src.capacity());
    for i in 0..points.len() {
        if informative[i] {
            src.push(points[i]);
            dst.push(pushed[i]);
            m.push(target_metric(blocks[i].tensor, frames[i]));
        }
    }
    for &(p, q) in pins {
        src.push(p);
        dst.push(q);
        m.push([[pin_weight, 0.0], [0.0, pin_weight]]);
    }
    Quadratic::fit_metric(&src, &dst, &m)
}

/// A level ends early once no point moves more than this (px) in an iteration.
const CONVERGED: f64 = 0.01;

/// Isotropic share of every point's metric, so the fit never loses a direction entirely.
const ISOTROPIC: f64 = 0.02;

/// `J⁻ᵀ (T + εI) J⁻¹`: a source-frame metric carried to the target frame.
fn target_metric(t: [[f64; 2]; 2], j: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    let inv = [
        [j[1][1] / det, -j[0][1] / det],
        [-j[1][0] / det, j[0][0] / det],
    ];
    let a = [
        [t[0][0] + ISOTROPIC, t[0][1]],
        [t[1][0], t[1][1] + ISOTROPIC],
    ];
    let mut out = [[0.0; 2]; 2];
    for r in 0..2 {
        for c in 0..2 {
            let mut v = 0.0;
            for k in 0..2 {
                for l in 0..2 {
                    v += inv[k][r] * a[k][l] * inv[l][c];
                }
            }
            out[r][c] = v;
        }
    }
    out
}
