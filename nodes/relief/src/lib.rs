//! Kernels of Dvorožňák, Nejad, Jamriška, Jacobson, Kavan and Sýkora, "Seamless
//! Reconstruction of Part-Based High-Relief Models from Hand-Drawn Images" (Expressive 2018).
//!
//! Staged functions: [`trace::trace`] → [`mesh::mesh_parts`] → [`operators::operators`] →
//! [`inflate::inflate`] → [`shift::solve_qp`] → [`seamless::seamless_mesh`], plus
//! [`nonlinear::solve_nonlinear`], [`baseline`], [`export`], [`render`] and [`metrics`].
//! [`reconstruct`] runs them all.

#![allow(clippy::needless_range_loop, clippy::type_complexity)]

pub mod annotation;
pub mod baseline;
pub mod constraints;
pub mod error;
pub mod export;
pub mod inflate;
pub mod lbfgs;
pub mod mesh;
pub mod metrics;
pub mod nonlinear;
pub mod nonlinear_paper;
pub mod operators;
pub mod pits;
pub mod render;
pub mod seamless;
pub mod shift;
pub mod sparse;
pub mod synth;
pub mod trace;

pub use annotation::{Annotation, PartMask};
pub use error::{ReliefError, Result};
pub use seamless::ReliefMesh;

use constraints::Constraints;
use mesh::{DrawingMesh, MeshOptions};
use operators::{MassKind, Operators};

/// Options of [`reconstruct`].
#[derive(Clone, Debug, PartialEq)]
pub struct ReliefOptions {
    /// Meshing options (max area 25 px², min angle 30°).
    pub mesh: MeshOptions,
    /// Douglas–Peucker tolerance in px. Default value: 0.75.
    pub simplify_eps: f64,
    /// Depth margin of the inequalities, px; 0 is the paper's plain `h_front ≥ h_back`
    /// (Eq. 13). Default value: 0.0.
    pub margin: f64,
    /// The Robin α rule along merging outlines. Default value: the paper's linear rule.
    pub alpha: constraints::AlphaRule,
    /// Mass matrix kind. Default value: Voronoi.
    pub mass: MassKind,
    /// The QP's linear term. Default value: the paper's (Eq. 12).
    pub linear_term: shift::LinearForm,
}

impl Default for ReliefOptions {
    fn default() -> Self {
        Self {
            mesh: MeshOptions::default(),
            simplify_eps: 0.75,
            margin: 0.0,
            alpha: constraints::AlphaRule::Linear,
            mass: MassKind::Voronoi,
            linear_term: shift::LinearForm::Paper,
        }
    }
}

/// Everything [`reconstruct`] produces.
#[derive(Clone, Debug)]
pub struct ReliefResult {
    /// Part meshes with the shared PSLG.
    pub mesh: DrawingMesh,
    /// Per-part operators.
    pub ops: Vec<Operators>,
    /// Correspondence sets and α.
    pub constraints: Constraints,
    /// Per-part inflation f (before shifting).
    pub inflation: Vec<Vec<f64>>,
    /// Welded heights after the QP shift.
    pub h: Vec<f64>,
    /// QP statistics.
    pub qp: shift::ShiftStats,
    /// The seamless relief mesh.
    pub relief: ReliefMesh,
    /// Merge pairs (top, bottom) as part indices.
    pub merges: Vec<(usize, usize)>,
    /// Per-part c and d.
    pub c: Vec<f64>,
    pub d: Vec<f64>,
}

/// Validates masks against each other and the annotation.
pub fn validate_inputs(parts: &[PartMask], ann: &Annotation) -> Result<Vec<String>> {
    let first = parts
        .first()
        .ok_or_else(|| error::bad_param("parts", "no part given"))?;
    use rayon::prelude::*;
    // the expensive mask checks run in parallel; errors are reported in part order
    let checks: Vec<Result<()>> = parts.par_iter().map(trace::validate_mask).collect();
    let mut names: Vec<String> = Vec::new();
    for (p, check) in parts.iter().zip(checks) {
        if names.contains(&p.name) {
            return Err(ReliefError::DuplicatePart {
                part: p.name.clone(),
            });
        }
        names.push(p.name.clone());
        if p.width != first.width || p.height != first.height {
            return Err(ReliefError::SizeMismatch {
                part: p.name.clone(),
                got_w: p.width,
                got_h: p.height,
                want_w: first.width,
                want_h: first.height,
            });
        }
        check?;
    }
    ann.validate(&names)?;
    Ok(names)
}

/// Wall-clock seconds of each stage of [`reconstruct_timed`]. `seamless` runs on the
/// thread pool concurrently with `operators` → `constraints` → `inflate` (it needs only
/// the meshes), so the stages do not add up to `to_qp`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Input validation, contour tracing + simplification, overlap detection.
    pub trace: f64,
    /// PSLG and per-part CDT + refinement.
    pub mesh: f64,
    /// Cotangent Laplacian, mass and boundary mass of every part.
    pub operators: f64,
    /// Correspondence sets and Robin α.
    pub constraints: f64,
    /// Robin–Poisson inflation of every part.
    pub inflate: f64,
    /// Kept-triangle Laplacians and masses of the re-connected mesh (concurrent).
    pub seamless: f64,
    /// The QP assembly.
    pub assemble: f64,
    /// The QP solve.
    pub qp: f64,
    /// The seamless relief mesh.
    pub relief: f64,
    /// Drawing → mesh → operators → inflate → QP: wall clock from the start to the QP
    /// solution (everything but the final relief mesh).
    pub to_qp: f64,
}

fn lap(t: &mut std::time::Instant) -> f64 {
    let now = std::time::Instant::now();
    let dt = (now - *t).as_secs_f64();
    *t = now;
    dt
}

/// Geometry stage: trace, simplify, find overlaps, mesh, compute operators and constraints.
pub fn build_geometry(
    parts: &[PartMask],
    ann: &Annotation,
    opts: &ReliefOptions,
) -> Result<(
    DrawingMesh,
    Vec<Operators>,
    Constraints,
    Vec<(usize, usize)>,
)> {
    let (names, dm) = mesh_timed(parts, ann, opts, &mut StageTimes::default())?;
    let ops = part_operators(&dm, opts.mass);
    let cons = constraints::build_constraints(&dm, ann, opts.margin, opts.alpha)?;
    let merges = merge_pairs(&names, ann);
    Ok((dm, ops, cons, merges))
}

/// Validation, tracing (parts in parallel) and meshing; returns the part names and meshes.
fn mesh_timed(
    parts: &[PartMask],
    ann: &Annotation,
    opts: &ReliefOptions,
    times: &mut StageTimes,
) -> Result<(Vec<String>, DrawingMesh)> {
    use rayon::prelude::*;
    let mut t = std::time::Instant::now();
    let names = validate_inputs(parts, ann)?;
    // masks are validated: trace them in parallel (first error in part order)
    let polys = parts
        .par_iter()
        .map(|p| trace::trace_validated(p, opts.simplify_eps))
        .collect::<Vec<_>>()
        .into_iter()
        .collect::<Result<Vec<_>>>()?;
    let overlaps = constraints::overlapping_pairs(parts);
    times.trace = lap(&mut t);
    let dm = mesh::mesh_parts(&names, &polys, &overlaps, &opts.mesh)?;
    times.mesh = lap(&mut t);
    Ok((names, dm))
}

fn part_operators(dm: &DrawingMesh, mass: MassKind) -> Vec<Operators> {
    use rayon::prelude::*;
    dm.parts
        .par_iter()
        .map(|p| operators::operators(&p.vertices, &p.triangles, mass))
        .collect()
}

fn merge_pairs(names: &[String], ann: &Annotation) -> Vec<(usize, usize)> {
    let idx = |n: &str| names.iter().position(|m| m == n).unwrap_or(0);
    ann.merges
        .iter()
        .map(|m| (idx(&m.top), idx(&m.bottom)))
        .collect()
}

/// Inflates every part with its Robin α (paper §3.1); returns f per part.
pub fn inflate_all(
    dm: &DrawingMesh,
    ops: &[Operators],
    cons: &Constraints,
    ann: &Annotation,
) -> Result<Vec<Vec<f64>>> {
    use rayon::prelude::*;
    (0..dm.parts.len())
        .into_par_iter()
        .map(|k| {
            let p = ann.params(&dm.parts[k].name);
            inflate::inflate(&dm.parts[k].name, &ops[k], &cons.alpha[k], p.c, p.d).map(|i| i.f)
        })
        .collect()
}

/// Full pipeline (paper §3): masks + annotation → seamless relief via the QP approximation.
pub fn reconstruct(
    parts: &[PartMask],
    ann: &Annotation,
    opts: &ReliefOptions,
) -> Result<ReliefResult> {
    reconstruct_timed(parts, ann, opts).map(|(r, _)| r)
}

/// [`reconstruct`] with the wall-clock time of every stage.
pub fn reconstruct_timed(
    parts: &[PartMask],
    ann: &Annotation,
    opts: &ReliefOptions,
) -> Result<(ReliefResult, StageTimes)> {
    let start = std::time::Instant::now();
    let mut times = StageTimes::default();
    let (names, dm) = mesh_timed(parts, ann, opts, &mut times)?;
    let merges = merge_pairs(&names, ann);
    // the re-connected mesh's operators need only the meshes: overlap them with the
    // per-part chain (the thread pool balances both)
    let (chain, (lap_k, km, t_seam)) = rayon::join(
        || -> Result<_> {
            let mut t = std::time::Instant::now();
            let ops = part_operators(&dm, opts.mass);
            let t_ops = lap(&mut t);
            let cons = constraints::build_constraints(&dm, ann, opts.margin, opts.alpha)?;
            let t_cons = lap(&mut t);
            let f = inflate_all(&dm, &ops, &cons, ann)?;
            Ok((ops, cons, f, [t_ops, t_cons, lap(&mut t)]))
        },
        || {
            let t = std::time::Instant::now();
            let (l, k) = rayon::join(
                || seamless::seamless_laplacians(&dm, &merges),
                || seamless::kept_masses(&dm, &merges, opts.mass),
            );
            (l, k, t.elapsed().as_secs_f64())
        },
    );
    let (ops, cons, f, [t_ops, t_cons, t_inf]) = chain?;
    (times.operators, times.constraints, times.inflate) = (t_ops, t_cons, t_inf);
    times.seamless = t_seam;
    let mut t = std::time::Instant::now();
    let qp = shift::assemble_qp_form(&ops, &lap_k, &km, &f, &cons, opts.linear_term);
    times.assemble = lap(&mut t);
    let (h, stats) = shift::solve_qp(&qp, &names)?;
    times.qp = lap(&mut t);
    times.to_qp = start.elapsed().as_secs_f64();
    let relief = seamless::seamless_mesh(&dm, &cons, &h, &merges, parts[0].width, parts[0].height);
    times.relief = lap(&mut t);
    let c = names.iter().map(|n| ann.params(n).c).collect();
    let d = names.iter().map(|n| ann.params(n).d).collect();
    Ok((
        ReliefResult {
            mesh: dm,
            ops,
            constraints: cons,
            inflation: f,
            h,
            qp: stats,
            relief,
            merges,
            c,
            d,
        },
        times,
    ))
}

/// Ink-and-Ray style baseline (Sýkora et al. 2014, the comparison of paper §4; see
/// [`baseline`]): every part inflated alone with Dirichlet outlines (α = 1), layered by the
/// same (in)equality QP but on the **separate** part meshes (block-diagonal per-part
/// Laplacians over all their triangles, merge lines glued C⁰ by welding), then grafted
/// into the re-connected mesh and smoothed biharmonically in a `band`-px band at the joins.
pub fn reconstruct_baseline(
    r: &ReliefResult,
    width: usize,
    height: usize,
    band: f64,
) -> Result<ReliefMesh> {
    let f: Vec<Vec<f64>> = (0..r.ops.len())
        .map(|k| {
            let a = vec![1.0; r.ops[k].m.len()];
            inflate::inflate(&r.mesh.parts[k].name, &r.ops[k], &a, r.c[k], r.d[k]).map(|i| i.f)
        })
        .collect::<Result<_>>()?;
    let lap: Vec<sparse::Csc> = r.ops.iter().map(|o| o.l.clone()).collect();
    let mass: Vec<Vec<f64>> = r.ops.iter().map(|o| o.m.clone()).collect();
    let qp = shift::assemble_qp_with(&r.ops, &lap, &mass, &f, &r.constraints, 0.0);
    let names: Vec<String> = r.mesh.parts.iter().map(|p| p.name.clone()).collect();
    let (h, _) = shift::solve_qp(&qp, &names)?;
    let m = seamless::seamless_mesh(&r.mesh, &r.constraints, &h, &r.merges, width, height);
    baseline::biharmonic_band_smooth(&m, band)
}

/// Runs the non-linear unified solve from the QP result and returns its seamless mesh.
pub fn reconstruct_nonlinear(
    r: &ReliefResult,
    width: usize,
    height: usize,
    opts: &nonlinear::NonlinearOptions,
) -> Result<(nonlinear::NonlinearResult, ReliefMesh)> {
    let lap = seamless::seamless_laplacians(&r.mesh, &r.merges);
    let km = seamless::kept_masses(&r.mesh, &r.merges, opts.mass);
    let nl = nonlinear::solve_nonlinear(&r.ops, &lap, &km, &r.constraints, &r.c, &r.d, &r.h, opts)?;
    let m = seamless::seamless_mesh(&r.mesh, &r.constraints, &nl.h, &r.merges, width, height);
    Ok((nl, m))
}
