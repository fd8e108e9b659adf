//! Synthesis (thesis ch. 5 §5.2 and §6): per target body and sub-sequence, the K nearest
//! source sub-sequences; per frame, their quadratic deformations blended by polar
//! decomposition and damped, the sub-sequences stitched (w = τ/M), the contact adjusted
//! along the obstacle normal; then D only (the proxy deformed by D̂), or D + R: the K
//! exemplars' residuals deformed by D̂, registered pairwise (dense) and n-way morphed with
//! the same weights. Bodies are synthesized apart and composited in depth order.

use inkgraph_raster::Raster;
use inkgraph_register::dense::{register_dense, DenseParams};
use inkgraph_register::morph::{nway_morph, MorphParams};
use inkgraph_register::polar;
use inkgraph_register::quadratic::{NewtonOptions, Quadratic};
use rayon::prelude::*;
use serde::Serialize;

use crate::analysis::{Analysed, Drawn};
use crate::augment::{augmentations, Augment};
use crate::error::RigidError;
use crate::geom::{angle_diff, P};
use crate::matching::{
    nearest_exemplar, neighbours, source_frame, source_subsequences, MatchParams, Neighbour,
};
use crate::render;
use crate::style::resample_closed;
use crate::subseq::{stitch_weights, subsequences, SubSeq};
use crate::trajectory::Trajectory;

/// Synthesis parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthParams {
    pub matching: MatchParams,
    /// Augment the sources (rotations of the target, scales, flip). Default value: true.
    pub augment: bool,
    /// Scales ρ. Default value: 0.2, 0.4, 0.6, 0.8, 1.
    pub scales: Vec<f64>,
    /// Flip about the vertical axis. Default value: true.
    pub flip: bool,
    /// Shift contact frames along the obstacle normal until they touch. Default value: true.
    pub contact: bool,
    /// Add the residual R (dense registration + n-way morph). Default value: true.
    pub residual: bool,
    /// Line width of the D-only drawing (px of the output). Default value: 2.5.
    pub line_width: f64,
    /// Dense registration of the deformed residuals.
    pub dense: DenseParams,
}

impl Default for SynthParams {
    fn default() -> Self {
        SynthParams {
            matching: MatchParams::default(),
            augment: true,
            scales: vec![0.2, 0.4, 0.6, 0.8, 1.0],
            flip: true,
            contact: true,
            residual: true,
            line_width: 2.5,
            dense: DenseParams {
                levels: 3,
                ..DenseParams::default()
            },
        }
    }
}

/// The style database: source simulations, their drawn exemplars and the analysis of
/// each (`analysed[i]` of `drawn[i]`).
pub struct Database<'a> {
    pub sources: &'a [Trajectory],
    pub drawn: &'a [Drawn],
    pub analysed: &'a [Analysed],
}

/// What one frame of one body used: the neighbours (with stitching folded into their
/// weights), the exemplar frames, ξ, the contact shift.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    pub frame: usize,
    pub body: usize,
    pub neighbours: Vec<RowNeighbour>,
    /// Contact adjustment (px along the normal), 0 off contact frames.
    pub contact_shift: f64,
}

/// One neighbour's part in a frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RowNeighbour {
    #[serde(flatten)]
    pub n: Neighbour,
    /// The exemplar frame used (index into the database's drawn list, and its frame).
    pub exemplar: usize,
    pub exemplar_frame: usize,
    /// Weight after stitching.
    pub weight: f64,
}

/// One synthesized body frame: D̂ in pixels and the contributions.
#[derive(Debug, Clone)]
pub struct BodyPlan {
    pub d_pix: Quadratic,
    pub row: Row,
}

/// The synthesized sequence: D only and D + R frames (one channel), the per-frame rows.
pub struct Synthesis {
    pub d_only: Vec<Raster>,
    pub d_r: Vec<Raster>,
    pub rows: Vec<Row>,
}

/// Per target body, its sub-sequences and their neighbours.
pub fn plan_matches(
    target: &Trajectory,
    db: &Database,
    p: &SynthParams,
) -> Vec<Vec<(SubSeq, Vec<Neighbour>)>> {
    let subs = source_subsequences(db.sources, db.analysed);
    let augs = if p.augment {
        augmentations(target, &p.scales, p.flip)
    } else {
        vec![Augment::IDENTITY]
    };
    (0..target.bodies())
        .map(|b| {
            subsequences(target, b)
                .into_iter()
                .map(|t| {
                    let n = if subs.is_empty() {
                        Vec::new()
                    } else {
                        neighbours(target, &t, db.sources, &subs, &augs, &p.matching)
                    };
                    (t, n)
                })
                .collect()
        })
        .collect()
}

/// D̂ of one target sub-sequence at frame `f` (normalized frame), and its contributions.
fn sub_deformation(
    tsub: &SubSeq,
    ns: &[Neighbour],
    db: &Database,
    f: usize,
) -> Result<(Quadratic, Vec<(Neighbour, usize)>), RigidError> {
    let mut ds = Vec::new();
    let mut used = Vec::new();
    for n in ns {
        let sub = n.sub();
        let fs = source_frame(tsub, &sub, f);
        let Some(e) = nearest_exemplar(db.analysed, n.source, &sub, fs) else {
            continue;
        };
        ds.push(n.augment().deformation(&db.analysed[e].d));
        used.push((*n, e));
    }
    if ds.is_empty() {
        return Ok((Quadratic::identity(), used));
    }
    let w: Vec<f64> = used.iter().map(|(n, _)| n.weight).collect();
    let blended = polar::blend(&ds, &w).map_err(|e| RigidError::Register {
        what: format!("blend at frame {f}"),
        source: e,
    })?;
    let xi: f64 = used.iter().map(|(n, _)| n.weight * n.xi).sum();
    Ok((damp(&blended, xi), used))
}

/// D̂ = ξ D̂ + (1 − ξ) I (Eq. 10).
pub fn damp(d: &Quadratic, xi: f64) -> Quadratic {
    let i = Quadratic::identity();
    let mut out = *d;
    for r in 0..2 {
        for c in 0..6 {
            out.d[r][c] = xi * d.d[r][c] + (1.0 - xi) * i.d[r][c];
        }
    }
    out
}

/// The plan of one body at one frame: stitched D̂ (pixels, contact-adjusted) and the row.
pub fn plan_frame(
    target: &Trajectory,
    body: usize,
    subs: &[(SubSeq, Vec<Neighbour>)],
    db: &Database,
    f: usize,
    size: [usize; 2],
    p: &SynthParams,
) -> Result<BodyPlan, RigidError> {
    let only: Vec<SubSeq> = subs.iter().map(|s| s.0).collect();
    let mut ds = Vec::new();
    let mut ws = Vec::new();
    let mut neighbours = Vec::new();
    for (i, w) in stitch_weights(&only, f) {
        let (d, used) = sub_deformation(&subs[i].0, &subs[i].1, db, f)?;
        ds.push(d);
        ws.push(w);
        neighbours.extend(used.into_iter().map(|(n, e)| RowNeighbour {
            n,
            exemplar: e,
            exemplar_frame: db.analysed[e].frame,
            weight: n.weight * w,
        }));
    }
    let dn = if ds.len() == 1 {
        ds[0]
    } else {
        polar::blend(&ds, &ws).map_err(|e| RigidError::Register {
            what: format!("stitch at frame {f}"),
            source: e,
        })?
    };
    let k = render::scale(target, size);
    let st = target.state(f, body);
    let s = target.scene.bodies[body].scale() * k;
    let mut d_pix = Quadratic::from_frame(&dn, [st.pos[0] * k, st.pos[1] * k], s);
    let mut shift = 0.0;
    if p.contact {
        if let Some(e) = target.body_events(body).iter().find(|e| e.frame == f) {
            let outline = deformed_outline(target, body, f, size, &d_pix);
            let n = e.normal;
            let at = target.contact_surface(e);
            let gap = outline
                .iter()
                .map(|q| (q[0] - at[0] * k) * n[0] + (q[1] - at[1] * k) * n[1])
                .fold(f64::INFINITY, f64::min);
            shift = -gap;
            d_pix.d[0][5] += shift * n[0];
            d_pix.d[1][5] += shift * n[1];
        }
    }
    Ok(BodyPlan {
        d_pix,
        row: Row {
            frame: f,
            body,
            neighbours,
            contact_shift: shift,
        },
    })
}

/// The rigid proxy outline of `body` at `f` (every ≈ 2 px) deformed by `d`.
pub fn deformed_outline(
    t: &Trajectory,
    body: usize,
    f: usize,
    size: [usize; 2],
    d: &Quadratic,
) -> Vec<P> {
    resample_closed(&render::body_outline(t, f, body, size), 2.0)
        .into_iter()
        .map(|q| d.apply(q))
        .collect()
}

/// A square patch around a body: its top-left pixel and side.
#[derive(Debug, Clone, Copy)]
struct Patch {
    x0: i64,
    y0: i64,
    side: usize,
}

fn patch_of(t: &Trajectory, body: usize, f: usize, size: [usize; 2], d: &Quadratic) -> Patch {
    let k = render::scale(t, size);
    let st = t.state(f, body);
    let s = t.scene.bodies[body].scale() * k;
    let stretch = d
        .affine()
        .iter()
        .flatten()
        .map(|v| v.abs())
        .fold(1.0, f64::max);
    let half = (1.5 * s * stretch).ceil() as i64 + 6;
    let c = d.apply([st.pos[0] * k, st.pos[1] * k]);
    Patch {
        x0: c[0].round() as i64 - half,
        y0: c[1].round() as i64 - half,
        side: 2 * half as usize + 1,
    }
}

/// White where outside the image, else bilinear.
fn sample_white(img: &Raster, x: f64, y: f64) -> f32 {
    if !(x >= 0.0 && y >= 0.0 && x <= (img.width - 1) as f64 && y <= (img.height - 1) as f64) {
        return 1.0;
    }
    let mut px = [0.0f32; 4];
    inkgraph_raster::sample_bilinear(img, x as f32, y as f32, &mut px[..img.channels]);
    px[0]
}

/// Which body of which frame of which target, at what output size.
#[derive(Clone, Copy)]
struct At<'a> {
    t: &'a Trajectory,
    body: usize,
    f: usize,
    size: [usize; 2],
}

/// One neighbour's exemplar carried into the target patch: target pixel p' → D̂⁻¹ → the
/// rigid target frame → the (un-augmented, re-oriented) source body frame → D_s → the
/// exemplar (one resampling).
fn carried(at: At, rn: &RowNeighbour, db: &Database, inv: &[Option<P>], patch: Patch) -> Raster {
    let At { t, body, f, size } = at;
    let k = render::scale(t, size);
    let st = t.state(f, body);
    let (ct, s_t) = (
        [st.pos[0] * k, st.pos[1] * k],
        t.scene.bodies[body].scale() * k,
    );
    let a = &db.analysed[rn.exemplar];
    let d = &db.drawn[rn.exemplar];
    let src = &db.sources[a.source];
    let ss = src.state(a.frame, a.body);
    let ks = render::scale(src, [d.image.width, d.image.height]);
    let (cs, s_s) = (
        [ss.pos[0] * ks, ss.pos[1] * ks],
        src.scene.bodies[a.body].scale() * ks,
    );
    let aug = rn.n.augment();
    let sym = t.scene.bodies[body].symmetry().max(1);
    let delta = angle_diff(aug.body_angle(ss.angle), st.angle, sym);
    let (sn, cn) = delta.sin_cos();
    let gi = aug.inverse_linear();
    let img = d.textured.as_ref().unwrap_or(&d.image);
    Raster::from_fn(patch.side, patch.side, 1, |x, y, px| {
        px[0] = inv[y * patch.side + x].map_or(1.0, |q| {
            let u = [(q[0] - ct[0]) / s_t, (q[1] - ct[1]) / s_t];
            let ua = [cn * u[0] - sn * u[1], sn * u[0] + cn * u[1]];
            let us = [
                gi[0][0] * ua[0] + gi[0][1] * ua[1],
                gi[1][0] * ua[0] + gi[1][1] * ua[1],
            ];
            let e = a.d_pix.apply([cs[0] + s_s * us[0], cs[1] + s_s * us[1]]);
            sample_white(img, e[0], e[1])
        });
    })
}

/// D + R of one body at one frame: a patch and where it goes.
fn residual_patch(
    t: &Trajectory,
    body: usize,
    f: usize,
    size: [usize; 2],
    plan: &BodyPlan,
    db: &Database,
    p: &SynthParams,
) -> Result<(Raster, Patch), RigidError> {
    let patch = patch_of(t, body, f, size, &plan.d_pix);
    let inv: Vec<Option<P>> = (0..patch.side * patch.side)
        .map(|i| {
            let q = [
                (patch.x0 + (i % patch.side) as i64) as f64,
                (patch.y0 + (i / patch.side) as i64) as f64,
            ];
            plan.d_pix.inverse_point(q, NewtonOptions::default())
        })
        .collect();
    let mut ns: Vec<&RowNeighbour> = plan
        .row
        .neighbours
        .iter()
        .filter(|n| n.weight > 0.0)
        .collect();
    ns.sort_by(|a, b| b.weight.total_cmp(&a.weight));
    ns.truncate(p.matching.k.max(1));
    if ns.is_empty() {
        let outline = deformed_outline(t, body, f, size, &plan.d_pix);
        let shifted: Vec<P> = outline
            .iter()
            .map(|q| [q[0] - patch.x0 as f64, q[1] - patch.y0 as f64])
            .collect();
        return Ok((
            render::ink(
                patch.side,
                patch.side,
                &[render::closed(&shifted)],
                p.line_width,
            ),
            patch,
        ));
    }
    let images: Vec<Raster> = ns
        .iter()
        .map(|rn| carried(At { t, body, f, size }, rn, db, &inv, patch))
        .collect();
    let w: Vec<f64> = ns.iter().map(|n| n.weight).collect();
    if images.len() == 1 {
        return Ok((
            images
                .into_iter()
                .next()
                .unwrap_or_else(|| Raster::new(1, 1, 1)),
            patch,
        ));
    }
    let reg = |e: inkgraph_register::RegisterError| RigidError::Register {
        what: format!("residual morph of body {body} at frame {f}"),
        source: e,
    };
    let kk = images.len();
    let mut fields = vec![vec![None; kk]; kk];
    for i in 0..kk {
        for j in 0..kk {
            if i != j {
                fields[i][j] =
                    Some(register_dense(&images[i], &images[j], None, &p.dense).map_err(reg)?);
            }
        }
    }
    Ok((
        nway_morph(&images, &fields, &w, &MorphParams::default()).map_err(reg)?,
        patch,
    ))
}

/// Darkens `frame` by `patch` placed at its position.
fn composite(frame: &mut Raster, patch: &Raster, at: Patch) {
    for y in 0..patch.height {
        for x in 0..patch.width {
            let (fx, fy) = (at.x0 + x as i64, at.y0 + y as i64);
            if fx >= 0 && fy >= 0 && (fx as usize) < frame.width && (fy as usize) < frame.height {
                let i = fy as usize * frame.width + fx as usize;
                frame.data[i] = frame.data[i].min(patch.data[y * patch.width + x]);
            }
        }
    }
}

/// One synthesized frame: D only, D + R, the rows of its bodies.
type FrameOut = (Raster, Raster, Vec<Row>);

/// Synthesizes every frame of `target` at `size`.
pub fn synthesize(
    target: &Trajectory,
    db: &Database,
    size: [usize; 2],
    p: &SynthParams,
) -> Result<Synthesis, RigidError> {
    let matches = plan_matches(target, db, p);
    let frames: Vec<Result<FrameOut, RigidError>> = (0..target.frames())
        .into_par_iter()
        .map(|f| synth_frame(target, db, &matches, f, size, p))
        .collect();
    let mut out = Synthesis {
        d_only: Vec::new(),
        d_r: Vec::new(),
        rows: Vec::new(),
    };
    for r in frames {
        let (a, b, rows) = r?;
        out.d_only.push(a);
        out.d_r.push(b);
        out.rows.extend(rows);
    }
    Ok(out)
}

fn synth_frame(
    target: &Trajectory,
    db: &Database,
    matches: &[Vec<(SubSeq, Vec<Neighbour>)>],
    f: usize,
    size: [usize; 2],
    p: &SynthParams,
) -> Result<(Raster, Raster, Vec<Row>), RigidError> {
    let mut d_only = Raster::filled(size[0], size[1], &[1.0]);
    let mut d_r = d_only.clone();
    let mut rows = Vec::new();
    for (body, subs) in matches.iter().enumerate() {
        let plan = plan_frame(target, body, subs, db, f, size, p)?;
        let outline = deformed_outline(target, body, f, size, &plan.d_pix);
        let line = render::ink(size[0], size[1], &[render::closed(&outline)], p.line_width);
        d_only
            .data
            .iter_mut()
            .zip(&line.data)
            .for_each(|(a, b)| *a = a.min(*b));
        if p.residual {
            let (patch, at) = residual_patch(target, body, f, size, &plan, db, p)?;
            composite(&mut d_r, &patch, at);
        }
        rows.push(plan.row);
    }
    Ok((d_only, d_r, rows))
}
