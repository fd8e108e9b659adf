//! `relief.reconstruct`: the whole pipeline of Dvorožňák et al. 2018 in one node
//! (the kernel crate's `reconstruct`), a convenience next to the staged nodes. The
//! staged graph gives the same relief (tests/relief_stages.rs).

use inkgraph_graph::params::Choice;
use inkgraph_graph::{choice, node, params, Mesh, NodeError};
use inkgraph_relief as rl;

use super::solvers::{LinearTermChoice, NonlinearEnergy};
use super::{rl_err, Parts, Relief, CITE};

choice! {
    /// The reconstruction methods of `relief.reconstruct`.
    pub enum ReliefMethod {
        /// Poisson inflation + QP shift, the paper's approximation.
        Qp = "qp",
        /// The unified energy by L-BFGS, the quality reference.
        Nonlinear = "nonlinear",
        /// Baseline: parts inflated alone, shifted, biharmonic smoothing at joins.
        InkAndRay = "inkandray",
    }
}

params! {
    /// Params of `relief.reconstruct`.
    pub struct ReconstructParams {
        /// "qp" (Poisson inflation + QP shift, the paper's approximation), "nonlinear" (the unified energy by L-BFGS, the quality reference) or "inkandray" (baseline: parts inflated alone, shifted, biharmonic smoothing at joins).
        method: ReliefMethod = ReliefMethod::Qp;
        /// Largest triangle area in px² (quality refinement).
        max_area: f64 = 25.0, min = 0.5, max = 1e6;
        /// Smallest triangle angle in degrees.
        min_angle: f64 = 30.0, min = 0.0, max = 33.0;
        /// Depth margin of the inequality constraints, px (0: the paper's plain inequalities).
        margin: f64 = 0.0, min = 0.0, max = 1e4;
        /// QP: "paper" (exactly ½hᵀLh − hᵀLf, Eq. 12) or "diffused" (the merge-line flux diffused over `width` px).
        linear_term: LinearTermChoice = LinearTermChoice::Paper;
        /// QP, linear_term "diffused": width of the flux diffusion, px.
        width: f64 = 7.0, min = 0.0, max = 1e4;
        /// Douglas–Peucker tolerance of the traced contours, px.
        simplify: f64 = 0.75, min = 0.0, max = 100.0;
        /// Non-linear: λ_shift.
        lambda_shift: f64 = 1.0, min = 0.0, max = 1e9;
        /// Non-linear: "paper" (Eq. 3–6 as discretized in §3.3) or "ritz" (the Ritz form over the QP's operators).
        energy: NonlinearEnergy = NonlinearEnergy::Paper;
        /// Non-linear, paper: λ_bnd on the subset B (100 gives pits, 0.01 removes them).
        lambda_bnd: f64 = 0.01, min = 0.0, max = 1e9;
        /// Non-linear, ritz: λ_bnd on ordinary boundaries (100 keeps outlines at depth; 0.01 frees them).
        ritz_lambda_bnd: f64 = 100.0, min = 0.0, max = 1e9;
        /// Non-linear, ritz: λ_bnd on merge lines.
        lambda_bnd_merge: f64 = 0.01, min = 0.0, max = 1e9;
        /// Ink-and-Ray baseline: width of the smoothing band at joins, px.
        band: f64 = 10.0, min = 0.0, max = 1e4;
    }
}

node! {
    /// Reconstruct a seamless high-relief mesh from drawing parts: contour tracing
    /// and simplification, conforming constrained Delaunay meshing with quality
    /// refinement (each part holds the boundary vertices of the parts overlapping
    /// it: the sets C=, C≤, C≥), re-connection along merge lines, cotangent
    /// Laplacian and mass matrix, Poisson inflation L f~ = M c with Robin boundaries
    /// and f = d·sqrt(f~), then the QP shift (or the non-linear energy, or the
    /// Ink-and-Ray baseline).
    pub mod reconstruct = "relief.reconstruct", cites CITE, version(4);
    params (ReconstructParams)
    inputs { /// Part masks and annotation.
        parts: Parts, }
    outputs {
        /// The relief mesh (exports OBJ, glTF and a preview).
        relief: Relief,
        /// The same as a generic mesh (positions, UVs onto the drawing, part per vertex).
        mesh: Mesh,
        /// Vertices, triangles, largest constraint violation, seam sharpness (degrees), QP figures.
        metrics: serde_json::Value,
    }
    run(_ctx, p, inp) {
        reconstruct_run(p, inp.parts)
    }
}

fn reconstruct_run(
    p: &ReconstructParams,
    parts: &Parts,
) -> Result<reconstruct::Outputs, NodeError> {
    let opts = rl::ReliefOptions {
        mesh: rl::mesh::MeshOptions {
            max_area: p.max_area,
            min_angle_deg: p.min_angle,
        },
        simplify_eps: p.simplify,
        margin: p.margin,
        linear_term: p.linear_term.form(p.width),
        ..Default::default()
    };
    let r = rl::reconstruct(&parts.parts, &parts.annotation, &opts).map_err(rl_err)?;
    let (w, h) = (parts.parts[0].width, parts.parts[0].height);
    let mut metrics = serde_json::json!({"method": p.method.name()});
    let mesh = match p.method {
        ReliefMethod::Nonlinear => {
            let nl_h = match p.energy {
                NonlinearEnergy::Paper => {
                    let po = rl::nonlinear_paper::PaperOptions {
                        lambda_shift: p.lambda_shift,
                        lambda_bnd: p.lambda_bnd,
                        ..Default::default()
                    };
                    let nl = rl::nonlinear_paper::solve_paper(
                        &r.mesh,
                        &r.constraints,
                        &r.merges,
                        &r.c,
                        &r.d,
                        &r.h,
                        opts.mass,
                        &po,
                        &|_, _| {},
                    )
                    .map_err(rl_err)?;
                    metrics["nonlinear_iterations"] = serde_json::json!(nl.iterations);
                    metrics["nonlinear_energy"] = serde_json::json!(nl.energy);
                    metrics["nonlinear_converged"] = serde_json::json!(nl.converged);
                    metrics["nonlinear_max_violation"] = serde_json::json!(nl.max_violation);
                    nl.h
                }
                NonlinearEnergy::Ritz => {
                    let no = rl::nonlinear::NonlinearOptions {
                        lambda_shift: p.lambda_shift,
                        lambda_bnd: p.ritz_lambda_bnd,
                        lambda_bnd_merge: p.lambda_bnd_merge,
                        ..Default::default()
                    };
                    let (nl, _) = rl::reconstruct_nonlinear(&r, w, h, &no).map_err(rl_err)?;
                    metrics["nonlinear_iterations"] = serde_json::json!(nl.iterations);
                    metrics["nonlinear_energy"] = serde_json::json!(nl.energy);
                    metrics["nonlinear_converged"] = serde_json::json!(nl.converged);
                    nl.h
                }
            };
            let hmax = nl_h.iter().fold(0.0f64, |a, &b| a.max(b.abs())).max(1e-12);
            metrics["mean_abs_diff_to_qp_over_max_h"] = serde_json::json!(
                nl_h.iter()
                    .zip(&r.h)
                    .map(|(a, b)| (a - b).abs())
                    .sum::<f64>()
                    / nl_h.len().max(1) as f64
                    / hmax
            );
            rl::seamless::seamless_mesh(&r.mesh, &r.constraints, &nl_h, &r.merges, w, h)
        }
        ReliefMethod::InkAndRay => rl::reconstruct_baseline(&r, w, h, p.band).map_err(rl_err)?,
        ReliefMethod::Qp => r.relief.clone(),
    };
    let (seam_max, seam_mean) = rl::metrics::seam_sharpness(&mesh);
    let (all_max, all_mean) = rl::metrics::seam_sharpness_all(&mesh);
    metrics["vertices"] = serde_json::json!(mesh.positions.len());
    metrics["triangles"] = serde_json::json!(mesh.triangles.len());
    metrics["seam_sharpness_max_deg"] = serde_json::json!(seam_max);
    metrics["seam_sharpness_mean_deg"] = serde_json::json!(seam_mean);
    metrics["seam_sharpness_all_max_deg"] = serde_json::json!(all_max);
    metrics["seam_sharpness_all_mean_deg"] = serde_json::json!(all_mean);
    metrics["qp_max_violation"] = serde_json::json!(r.qp.max_violation);
    let generic = Mesh {
        positions: mesh
            .positions
            .iter()
            .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
            .collect(),
        triangles: mesh
            .triangles
            .iter()
            .map(|t| [t[0] as u32, t[1] as u32, t[2] as u32])
            .collect(),
        uvs: Some(
            mesh.uvs
                .iter()
                .map(|u| [u[0] as f32, u[1] as f32])
                .collect(),
        ),
        ..Default::default()
    };
    Ok(reconstruct::Outputs {
        relief: Relief { mesh },
        mesh: generic,
        metrics,
    })
}
