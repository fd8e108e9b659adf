//! Solver stages of Dvorožňák et al. 2018: the QP shift (§3.2, Eq. 4) with the
//! re-connection (§3.3), the non-linear unified energy (§3.4) and the Ink-and-Ray
//! style baseline of the comparison (§4). All three take the same inputs and give
//! the same outputs, so one can be swapped for another in an ablation.

use inkgraph_graph::params::Choice;
use inkgraph_graph::{choice, node, params, NodeError};
use inkgraph_relief as rl;
use serde_json::json;

use super::stages::check_same_mesh;
use super::values::{Cons, Inflation, Meshes, Ops, Solution};
use super::{rl_err, Relief, CITE};

/// The four inputs every solver reads, checked against each other.
struct Stage<'a> {
    m: &'a Meshes,
    o: &'a Ops,
    c: &'a Cons,
    inf: &'a Inflation,
}

fn stage<'a>(
    m: &'a Meshes,
    o: &'a Ops,
    c: &'a Cons,
    inf: &'a Inflation,
) -> Result<Stage<'a>, NodeError> {
    let s = Stage { m, o, c, inf };
    check_same_mesh(s.m, Some(s.o), Some(s.c))?;
    let ok = s.inf.f.len() == s.o.ops.len()
        && s.inf
            .f
            .iter()
            .zip(&s.o.ops)
            .all(|(f, o)| f.len() == o.m.len());
    if !ok {
        return Err(NodeError::input(
            "inflation",
            "computed from another mesh than `mesh`",
        ));
    }
    Ok(s)
}

/// The QP of Eq. 4 on the re-connected mesh (`separate`: on the separate part
/// meshes, per-part Laplacians and masses over all their triangles, as Ink-and-Ray).
fn solve_qp(
    s: &Stage,
    f: &[Vec<f64>],
    separate: bool,
    form: rl::shift::LinearForm,
) -> Result<(Vec<f64>, rl::shift::ShiftStats), NodeError> {
    let qp = if separate {
        let lap: Vec<rl::sparse::Csc> = s.o.ops.iter().map(|o| o.l.clone()).collect();
        let mass: Vec<Vec<f64>> = s.o.ops.iter().map(|o| o.m.clone()).collect();
        rl::shift::assemble_qp_with(&s.o.ops, &lap, &mass, f, &s.c.cons, 0.0)
    } else {
        rl::shift::assemble_qp_form(
            &s.o.ops,
            &s.o.reconnected,
            &s.o.kept_mass,
            f,
            &s.c.cons,
            form,
        )
    };
    rl::shift::solve_qp(&qp, &s.m.names()).map_err(rl_err)
}

fn qp_stats(st: &rl::shift::ShiftStats) -> serde_json::Value {
    json!({
        "qp_objective": st.objective,
        "qp_max_violation": st.max_violation,
        "qp_active": st.active,
        "qp_used_clarabel": st.used_clarabel,
    })
}

fn emit(mesh: rl::ReliefMesh, sol: Solution) -> (Relief, Solution) {
    (Relief { mesh }, sol)
}

fn seamless(s: &Stage, h: &[f64]) -> rl::ReliefMesh {
    rl::seamless::seamless_mesh(
        &s.m.mesh,
        &s.c.cons,
        h,
        &s.m.merges(),
        s.m.width,
        s.m.height,
    )
}

choice! {
    /// The Laplacian of the QP shift.
    pub enum QpLaplacian {
        /// The membrane energy of the mesh re-connected along the merge lines (the paper, §3.3).
        Reconnected = "reconnected",
        /// Each part's own Laplacian and mass over all its triangles, merge lines glued C⁰ (the Ink-and-Ray shift).
        Parts = "parts",
    }
}

choice! {
    /// The linear term of the QP shift.
    pub enum LinearTermChoice {
        /// Exactly ½hᵀLh − hᵀLf on the re-connected mesh (the paper, Eq. 12).
        Paper = "paper",
        /// The merge-line flux of Lf diffused by heat over `width` px (keeps its sum).
        Diffused = "diffused",
    }
}

impl LinearTermChoice {
    /// The kernel's form, with the diffusion width for `diffused`.
    pub fn form(self, width: f64) -> rl::shift::LinearForm {
        match self {
            LinearTermChoice::Paper => rl::shift::LinearForm::Paper,
            LinearTermChoice::Diffused => rl::shift::LinearForm::Diffused(width),
        }
    }
}

params! {
    /// Params of `relief.shift_qp`.
    pub struct ShiftQpParams {
        /// "reconnected": the membrane energy of the mesh re-connected along the merge lines (the paper, §3.3); "parts": each part's own Laplacian and mass over all its triangles, merge lines glued C⁰ (the Ink-and-Ray shift).
        laplacian: QpLaplacian = QpLaplacian::Reconnected;
        /// "paper": exactly ½hᵀLh − hᵀLf (Eq. 12); "diffused": the merge-line flux of Lf diffused over `width` px. Only with laplacian "reconnected".
        linear_term: LinearTermChoice = LinearTermChoice::Paper;
        /// Width (px) of the merge-line flux diffusion of linear_term "diffused" (7 was picked by a sweep on the generated drawings).
        width: f64 = 7.0, min = 0.0, max = 1e4;
    }
}

node! {
    /// The QP shift: minimise ½hᵀLh − hᵀLf (Eq. 12; or with the merge-line flux
    /// diffused) subject to C= (welded) and C≤/C≥ (h_front ≥ h_back + margin), faer sparse Cholesky with a primal active set
    /// and clarabel as the fallback; then the seamless mesh re-connected along the
    /// merge lines.
    pub mod shift_qp = "relief.shift_qp", cites CITE, version(2);
    params (ShiftQpParams)
    inputs {
        /// Part meshes.
        mesh: Meshes,
        /// Operators of the same meshes.
        operators: Ops,
        /// C=, C≤, C≥ of the same meshes.
        constraints: Cons,
        /// Per-part inflation f.
        inflation: Inflation,
    }
    outputs {
        /// The seamless relief mesh (exports OBJ, glTF and a preview).
        relief: Relief,
        /// Welded heights and the solver's figures.
        solution: Solution,
    }
    run(_ctx, p, inp) {
        let s = stage(inp.mesh, inp.operators, inp.constraints, inp.inflation)?;
        let (relief, solution) = shift_qp_run(p, &s)?;
        Ok(Outputs { relief, solution })
    }
}

fn shift_qp_run(p: &ShiftQpParams, s: &Stage) -> Result<(Relief, Solution), NodeError> {
    let separate = match p.laplacian {
        QpLaplacian::Parts => true,
        QpLaplacian::Reconnected => false,
    };
    let (h, st) = solve_qp(s, &s.inf.f, separate, p.linear_term.form(p.width))?;
    let mesh = seamless(s, &h);
    let sol = Solution {
        method: "qp".into(),
        h,
        stats: qp_stats(&st),
    };
    Ok(emit(mesh, sol))
}

choice! {
    /// The energy of `relief.nonlinear`.
    pub enum NonlinearEnergy {
        /// The paper's Eq. 3–6 as discretized in §3.3: squared residual of M⁻¹Lf² − c, λ_bnd on the subset B, E_shift = ∫‖∇g‖² with h = f + g, hard depth conditions.
        Paper = "paper",
        /// The Ritz form over the QP's operators (penalty inequalities, λ_bnd on every outline).
        Ritz = "ritz",
    }
}

params! {
    /// Params of `relief.nonlinear`.
    pub struct NonlinearParams {
        /// "paper": the paper's energy (Eq. 3–6, §3.3: f and g unknown, h = f + g, λ_bnd on the subset B, f = 0 on the other outlines, C≤/C≥ hard by an augmented Lagrangian); "ritz": ½uᵀLu + ½Σλ_bnd b u² − c mᵀu (u = f²) with the QP's shift operators and a quadratic penalty.
        energy: NonlinearEnergy = NonlinearEnergy::Paper;
        /// λ_shift, the weight of E_shift.
        lambda_shift: f64 = 1.0, min = 0.0, max = 1e9;
        /// Paper: λ_bnd on the subset B (the paper: 100 gives pits, 0.01 removes them). Ritz: λ_bnd on ordinary outlines (100 keeps outlines at depth; 0.01 frees them).
        lambda_bnd: f64 = 0.01, min = 0.0, max = 1e9;
        /// Ritz: λ_bnd on ordinary outlines; used instead of lambda_bnd (100 keeps outlines at depth).
        ritz_lambda_bnd: f64 = 100.0, min = 0.0, max = 1e9;
        /// Ritz: λ_bnd on merge lines.
        lambda_bnd_merge: f64 = 0.01, min = 0.0, max = 1e9;
        /// L-BFGS iteration cap per penalty (ritz) or Lagrangian (paper) round (a safeguard: rounds stop at `tolerance`).
        max_iters: u32 = 2000, min = 1, max = 1000000;
        /// Per round, stop when the preconditioned decrement gᵀP⁻¹g of the scaled energy is at most tolerance·max(|E|, 1).
        tolerance: f64 = 1e-14, min = 0.0, max = 1.0;
        /// Ritz: penalty rounds for C≤/C≥ (μ = 10, 100, …).
        rounds: u32 = 4, min = 1, max = 12;
        /// Paper: most augmented-Lagrangian rounds (it stops once C≤/C≥ hold to `feasibility`).
        al_rounds: u32 = 12, min = 1, max = 100;
        /// Paper: largest violation of C≤/C≥ accepted, px.
        feasibility: f64 = 1e-6, min = 0.0, max = 1e4;
        /// L-BFGS history length.
        history: u32 = 10, min = 1, max = 100;
    }
}

node! {
    /// The non-linear unified energy, started from `init` or else from the QP shift
    /// (Eq. 12) of `inflation` on the re-connected mesh; the quality reference of the
    /// QP approximation. "paper": Eq. 3–6 discretized as in §3.3 (f and g unknown,
    /// h = f + g, λ_bnd on the subset B, hard C≤/C≥ by an augmented Lagrangian);
    /// "ritz": a Ritz inflation energy over the QP's operators (C≤/C≥ by a growing
    /// quadratic penalty). Both by L-BFGS preconditioned with a Gauss-Newton Hessian;
    /// the solution reports convergence (gradient norm, energy decrease) and the
    /// largest constraint violation.
    pub mod nonlinear = "relief.nonlinear", cites CITE, version(3);
    params (NonlinearParams)
    inputs {
        /// Part meshes.
        mesh: Meshes,
        /// Operators of the same meshes.
        operators: Ops,
        /// C=, C≤, C≥ of the same meshes.
        constraints: Cons,
        /// Per-part inflation f.
        inflation: Inflation,
        /// Welded heights to start from (e.g. a relief.shift_qp solution); without it the node solves that QP itself.
        init: Option<Solution>,
    }
    outputs {
        /// The seamless relief mesh (exports OBJ, glTF and a preview).
        relief: Relief,
        /// Welded heights and the solver's figures.
        solution: Solution,
    }
    run(ctx, p, inp) {
        let s = stage(inp.mesh, inp.operators, inp.constraints, inp.inflation)?;
        let (relief, solution) = nonlinear_run(p, &s, inp.init, &|d, t| ctx.progress(d, t))?;
        Ok(Outputs { relief, solution })
    }
}

fn nonlinear_run(
    p: &NonlinearParams,
    s: &Stage,
    init: Option<&Solution>,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<(Relief, Solution), NodeError> {
    let mut stats = serde_json::Map::new();
    let h0 = match init {
        Some(init) => {
            if init.h.len() != s.c.cons.n_welded {
                return Err(NodeError::input("init", "solution of another mesh"));
            }
            init.h.clone()
        }
        None => {
            let (h, st) = solve_qp(s, &s.inf.f, false, rl::shift::LinearForm::Paper)?;
            if let serde_json::Value::Object(q) = qp_stats(&st) {
                stats.extend(q);
            }
            h
        }
    };
    let (c, d) = s.m.c_d();
    let h = match p.energy {
        NonlinearEnergy::Paper => {
            let opts = rl::nonlinear_paper::PaperOptions {
                lambda_shift: p.lambda_shift,
                lambda_bnd: p.lambda_bnd,
                max_iters: p.max_iters as u64,
                rounds: p.al_rounds as usize,
                tolerance: p.tolerance,
                feasibility: p.feasibility,
                history: p.history as usize,
            };
            let nl = rl::nonlinear_paper::solve_paper(
                &s.m.mesh,
                &s.c.cons,
                &s.m.merges(),
                &c,
                &d,
                &h0,
                s.o.mass,
                &opts,
                progress,
            )
            .map_err(rl_err)?;
            paper_stats(&nl, &mut stats);
            nl.h
        }
        NonlinearEnergy::Ritz => ritz_run(p, s, &c, &d, &h0, &mut stats, progress)?,
    };
    let hmax = h.iter().fold(0.0f64, |a, &b| a.max(b.abs())).max(1e-12);
    let diff =
        h.iter().zip(&h0).map(|(a, b)| (a - b).abs()).sum::<f64>() / h.len().max(1) as f64 / hmax;
    stats.insert("nonlinear_energy_kind".into(), json!(p.energy.name()));
    stats.insert("mean_abs_diff_to_start_over_max_h".into(), json!(diff));
    let mesh = seamless(s, &h);
    let sol = Solution {
        method: "nonlinear".into(),
        h,
        stats: serde_json::Value::Object(stats),
    };
    Ok(emit(mesh, sol))
}

fn paper_stats(
    nl: &rl::nonlinear_paper::PaperResult,
    stats: &mut serde_json::Map<String, serde_json::Value>,
) {
    for (k, v) in [
        ("nonlinear_iterations", json!(nl.iterations)),
        ("nonlinear_rounds", json!(nl.rounds)),
        ("nonlinear_energy", json!(nl.energy)),
        ("nonlinear_energy_start", json!(nl.energy_start)),
        ("nonlinear_energy_inflation", json!(nl.energy_inflation)),
        ("nonlinear_energy_shift", json!(nl.energy_shift)),
        (
            "nonlinear_last_round_decrease",
            json!(nl.last_round_decrease),
        ),
        ("nonlinear_gradient_norm", json!(nl.gradient_norm)),
        ("nonlinear_decrement", json!(nl.decrement)),
        ("nonlinear_max_violation", json!(nl.max_violation)),
        ("nonlinear_converged", json!(nl.converged)),
    ] {
        stats.insert(k.into(), v);
    }
}

fn ritz_run(
    p: &NonlinearParams,
    s: &Stage,
    c: &[f64],
    d: &[f64],
    h0: &[f64],
    stats: &mut serde_json::Map<String, serde_json::Value>,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Vec<f64>, NodeError> {
    // The update keeps this building when the kernel adds an option.
    #[allow(clippy::needless_update)]
    let opts = rl::nonlinear::NonlinearOptions {
        lambda_shift: p.lambda_shift,
        lambda_bnd: p.ritz_lambda_bnd,
        lambda_bnd_merge: p.lambda_bnd_merge,
        max_iters: p.max_iters as u64,
        tolerance: p.tolerance,
        rounds: p.rounds as usize,
        history: p.history as usize,
        mass: s.o.mass,
        ..Default::default()
    };
    progress(0, 1);
    let nl = rl::nonlinear::solve_nonlinear(
        &s.o.ops,
        &s.o.reconnected,
        &s.o.kept_mass,
        &s.c.cons,
        c,
        d,
        h0,
        &opts,
    )
    .map_err(rl_err)?;
    progress(1, 1);
    let viol =
        s.c.cons
            .inequalities
            .iter()
            .map(|q| {
                let (f, b) = (s.c.cons.weld[q.front], s.c.cons.weld[q.back]);
                (s.c.cons.margin - (nl.h[f] - nl.h[b])).max(0.0)
            })
            .fold(0.0, f64::max);
    stats.insert("nonlinear_iterations".into(), json!(nl.iterations));
    stats.insert("nonlinear_energy".into(), json!(nl.energy));
    stats.insert("nonlinear_restarts".into(), json!(nl.restarts));
    stats.insert("nonlinear_converged".into(), json!(nl.converged));
    stats.insert("nonlinear_max_violation".into(), json!(viol));
    Ok(nl.h)
}

params! {
    /// Params of `relief.baseline`.
    pub struct BaselineParams {
        /// Width of the biharmonic smoothing band at each join, px.
        band: f64 = 10.0, min = 0.0, max = 1e4;
    }
}

node! {
    /// Ink-and-Ray style baseline (Sýkora et al. 2014, the comparison of the paper's
    /// §4): the same (in)equality QP on the separate part meshes (per-part
    /// Laplacians, merge lines glued C⁰), grafted into the re-connected mesh, then
    /// biharmonic smoothing in a band at each join. Ink-and-Ray inflates each part
    /// alone: feed it a relief.inflate with boundary "dirichlet". The solution holds
    /// the QP heights before the smoothing.
    pub mod baseline = "relief.baseline",
        cites "Dvorožňák et al. 2018 §4; Sýkora et al.: Ink-and-Ray, ACM TOG 2014", version(2);
    params (BaselineParams)
    inputs {
        /// Part meshes.
        mesh: Meshes,
        /// Operators of the same meshes.
        operators: Ops,
        /// C=, C≤, C≥ of the same meshes.
        constraints: Cons,
        /// Per-part inflation f.
        inflation: Inflation,
    }
    outputs {
        /// The seamless relief mesh (exports OBJ, glTF and a preview).
        relief: Relief,
        /// Welded heights and the solver's figures.
        solution: Solution,
    }
    run(_ctx, p, inp) {
        let s = stage(inp.mesh, inp.operators, inp.constraints, inp.inflation)?;
        let (relief, solution) = baseline_run(p, &s)?;
        Ok(Outputs { relief, solution })
    }
}

fn baseline_run(p: &BaselineParams, s: &Stage) -> Result<(Relief, Solution), NodeError> {
    let (h, st) = solve_qp(s, &s.inf.f, true, rl::shift::LinearForm::Paper)?;
    let mesh = rl::baseline::biharmonic_band_smooth(&seamless(s, &h), p.band).map_err(rl_err)?;
    let mut stats = qp_stats(&st);
    stats["band"] = json!(p.band);
    let sol = Solution {
        method: "inkandray".into(),
        h,
        stats,
    };
    Ok(emit(mesh, sol))
}
