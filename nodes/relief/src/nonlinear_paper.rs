//! The paper's own non-linear formulation (Dvorožňák et al. 2018, §3.1 Eq. 3–6, discretized
//! as in §3.3 "Non-linear formulation details"), solved by an augmented Lagrangian around
//! preconditioned L-BFGS ([`crate::lbfgs`]).
//!
//! f and g are functions on the unified region Ω (§3.1: the parts "topologically
//! interconnected" where they merge), so they are discretized on the re-connected mesh
//! ([`crate::seamless::seamless_mesh`]: the parts welded along merge lines and C=, bottom
//! triangles covered by a merging top part removed), one value per welded vertex. Unknowns:
//! the profile `p` (`f = d·p`, `d` the mean over the incident triangles' parts of Eq. 8's
//! scale, so reverse-inflated parts stay reversed) and the height `h`; the shift is
//! `g = h − f`, so `h = f + g`.
//!
//! `E = (M_in⁻¹L_in p² − c)ᵀ M_in (M_in⁻¹L_in p² − c) + λ_bnd f_Bᵀ M_B f_B + λ_shift gᵀLg`,
//!
//! with `L` the cotangent Laplacian of the re-connected mesh (positive semi-definite, so
//! `L p² = c M` is the hemisphere for c = 4), `M` its lumped mass, `in` its interior vertices
//! (merge lines are interior: f² is one Poisson solution across them), `M_bnd` the lumped
//! boundary length, `c` per vertex (the incident parts' mean), `B` the paper's subset (§4:
//! the outline vertices of a top part that overlap a bottom part it is interconnected with,
//! [`crate::constraints::Constraints::over_bottom`], which are still outline in Ω) and
//! `f = 0` on the rest of ∂Ω (removed from the unknowns). `E_shift = ∫‖∇g‖² = (Gg)ᵀT(Gg) =
//! gᵀLg` exactly for piecewise-linear g.
//!
//! The depth conditions C≤/C≥ (Eq. 6, `h_front − h_back − margin ≥ 0`) are hard: an
//! augmented Lagrangian (Nocedal & Wright 2006, §17.4, the bound-constrained form for
//! inequalities: `Σ_j (max(0, λ_j − μ c_j)² − λ_j²) / 2μ`, `λ_j ← max(0, λ_j − μ c_j)`, μ
//! ×10 when the violation does not fall fourfold), rounds until the largest violation is at
//! most `feasibility` (1e-6 px) and the inner solve has converged.
//!
//! Preconditioner (rebuilt every round): the Gauss-Newton Hessian of `E` at the round's
//! start on `(p, h)` jointly: `8 P L_inᵀ M_in⁻¹ L_in P + 2 λ_bnd D² diag(b_B)` (P =
//! diag(p), D = diag(d)) plus the exact Hessian of the shift term (`2 λ_shift [DLD, −DL;
//! −LD, L]`) and μ on the rows active in the Lagrangian.

use crate::constraints::Constraints;
use crate::error::{ReliefError, Result};
use crate::inflate::inflate;
use crate::mesh::DrawingMesh;
use crate::operators::{operators, MassKind, Operators};
use crate::sparse::{Cholesky, Csc};

/// Options of [`solve_paper`].
#[derive(Clone, Debug, PartialEq)]
pub struct PaperOptions {
    /// λ_shift of Eq. 3. Default value: 1.0 (the paper's).
    pub lambda_shift: f64,
    /// λ_bnd of Eq. 4 on the subset B. Default value: 0.01 (the paper's final results;
    /// 100 gives its pits).
    pub lambda_bnd: f64,
    /// L-BFGS iteration cap per Lagrangian round. Default value: 2000.
    pub max_iters: u64,
    /// Most augmented-Lagrangian rounds. Default value: 12.
    pub rounds: usize,
    /// Per round, stop when the preconditioned decrement `gᵀP⁻¹g` of the scaled energy is
    /// at most `tolerance · max(|E|, 1)`. Default value: 1e-14.
    pub tolerance: f64,
    /// Largest violation of C≤/C≥ (px) accepted. Default value: 1e-6.
    pub feasibility: f64,
    /// L-BFGS history. Default value: 10.
    pub history: usize,
}

impl Default for PaperOptions {
    fn default() -> Self {
        Self {
            lambda_shift: 1.0,
            lambda_bnd: 0.01,
            max_iters: 2000,
            rounds: 12,
            tolerance: 1e-14,
            feasibility: 1e-6,
            history: 10,
        }
    }
}

/// Result and convergence record of [`solve_paper`].
#[derive(Clone, Debug, PartialEq)]
pub struct PaperResult {
    /// Welded heights `h = f + g`.
    pub h: Vec<f64>,
    /// Per-part inflation `f = d·p` (the welded values).
    pub f: Vec<Vec<f64>>,
    /// `E` (without the Lagrangian terms) at the start and at the solution.
    pub energy_start: f64,
    pub energy: f64,
    /// Its parts at the solution: E_inflation (with the λ_bnd term) and λ_shift·E_shift.
    pub energy_inflation: f64,
    pub energy_shift: f64,
    /// `E` decrease over the last Lagrangian round.
    pub last_round_decrease: f64,
    /// Euclidean norm of the KKT residual `∇E − Σ λ_j ∇c_j` (free unknowns, the last
    /// multipliers) at the solution, and the preconditioned decrement `gᵀP⁻¹g` of the scaled energy there.
    pub gradient_norm: f64,
    pub decrement: f64,
    /// Largest violation of C≤/C≥ at the solution (px).
    pub max_violation: f64,
    /// L-BFGS iterations over all rounds, and the rounds.
    pub iterations: u64,
    pub rounds: usize,
    /// The last round's inner solve stopped at its tolerance and the violation is at most
    /// `feasibility`.
    pub converged: bool,
}

/// The re-connected mesh's data the energy reads (one entry per welded vertex).
struct Problem {
    o: Operators,
    c: Vec<f64>,
    d: Vec<f64>,
    /// 0 fixed (f = 0 on ∂Ω \ B, and vertices of no kept triangle), 1 interior, 2 in B
    kind: Vec<u8>,
    margin: f64,
    lambda_shift: f64,
    lambda_bnd: f64,
    /// (front, back) welded rows
    rows: Vec<(usize, usize)>,
    scale: f64,
}

const FIXED: u8 = 0;
const INTERIOR: u8 = 1;
const MOVABLE: u8 = 2;

/// Energy parts at a point.
struct Eval {
    inflation: f64,
    shift: f64,
}

impl Problem {
    fn n(&self) -> usize {
        self.o.m.len()
    }

    /// E's parts at `x = (p, h)` and, optionally, its gradient (unscaled, zero on the
    /// fixed profile entries).
    fn eval(&self, x: &[f64], grad: Option<&mut [f64]>) -> Eval {
        let n = self.n();
        let (p, h) = x.split_at(n);
        let o = &self.o;
        let u: Vec<f64> = p.iter().map(|v| v * v).collect();
        let lu = o.l.mul_vec(&u);
        // s = ∂E_inflation/∂(Lu) = 2ρ on interior vertices
        let mut s = vec![0.0; n];
        let (mut e_inf, mut e_shift) = (0.0, 0.0);
        for i in (0..n).filter(|&i| self.kind[i] == INTERIOR) {
            let rho = lu[i] / o.m[i] - self.c[i];
            e_inf += o.m[i] * rho * rho;
            s[i] = 2.0 * rho;
        }
        let ls = o.l.mul_vec(&s);
        let e: Vec<f64> = (0..n).map(|i| h[i] - self.d[i] * p[i]).collect();
        let le = o.l.mul_vec(&e);
        for i in 0..n {
            e_shift += self.lambda_shift * e[i] * le[i];
            if self.kind[i] == MOVABLE {
                e_inf += self.lambda_bnd * o.b[i] * (self.d[i] * p[i]).powi(2);
            }
        }
        if let Some(g) = grad {
            for i in 0..n {
                g[n + i] = 2.0 * self.lambda_shift * le[i];
                g[i] = match self.kind[i] {
                    FIXED => 0.0,
                    k => {
                        let mut gi =
                            2.0 * p[i] * ls[i] - 2.0 * self.lambda_shift * self.d[i] * le[i];
                        if k == MOVABLE {
                            gi += 2.0 * self.lambda_bnd * o.b[i] * self.d[i] * self.d[i] * p[i];
                        }
                        gi
                    }
                };
            }
        }
        Eval {
            inflation: e_inf,
            shift: e_shift,
        }
    }

    /// The Lagrangian term `Σ (max(0, λ − μc)² − λ²) / 2μ`, adding its h-gradient.
    fn lagrangian(&self, h: &[f64], lam: &[f64], mu: f64, grad_h: Option<&mut [f64]>) -> f64 {
        let mut e = 0.0;
        let mut gh = grad_h;
        for (j, &(f, b)) in self.rows.iter().enumerate() {
            let c = h[f] - h[b] - self.margin;
            let t = (lam[j] - mu * c).max(0.0);
            e += (t * t - lam[j] * lam[j]) / (2.0 * mu);
            if t > 0.0 {
                if let Some(g) = gh.as_deref_mut() {
                    g[f] -= t;
                    g[b] += t;
                }
            }
        }
        e
    }

    fn max_violation(&self, h: &[f64]) -> f64 {
        self.rows
            .iter()
            .map(|&(f, b)| (self.margin - (h[f] - h[b])).max(0.0))
            .fold(0.0, f64::max)
    }

    /// The Gauss-Newton preconditioner at `x` (module docs), scaled like the energy.
    fn preconditioner(&self, x: &[f64], lam: &[f64], mu: f64) -> Result<Cholesky> {
        let n = self.n();
        let (p, h) = x.split_at(n);
        let (o, ls) = (&self.o, self.lambda_shift);
        let free = |i: usize| self.kind[i] != FIXED;
        let mut t: Vec<(usize, usize, f64)> = Vec::new();
        // 8 P Lᵀ D L P over the interior rows i: entries (j, k) of row i's neighbours
        for i in (0..n).filter(|&i| self.kind[i] == INTERIOR) {
            let row: Vec<(usize, f64)> = (o.l.col_ptr[i]..o.l.col_ptr[i + 1])
                .map(|q| (o.l.row_idx[q], o.l.values[q]))
                .filter(|&(j, _)| free(j))
                .collect();
            let w = 8.0 / o.m[i];
            for &(j, lj) in &row {
                for &(k, lk) in &row {
                    t.push((j, k, w * p[j] * lj * lk * p[k]));
                }
            }
        }
        for (r, c, v) in o.l.triplets() {
            let (dr, dc) = (self.d[r], self.d[c]);
            t.push((n + r, n + c, 2.0 * ls * v));
            if free(r) && free(c) {
                t.push((r, c, 2.0 * ls * dr * dc * v));
            }
            if free(r) {
                t.push((r, n + c, -2.0 * ls * dr * v));
                t.push((n + c, r, -2.0 * ls * dr * v));
            }
        }
        for i in (0..n).filter(|&i| self.kind[i] == MOVABLE) {
            t.push((i, i, 2.0 * self.lambda_bnd * self.d[i] * self.d[i] * o.b[i]));
        }
        for (j, &(f, b)) in self.rows.iter().enumerate() {
            if lam[j] - mu * (h[f] - h[b] - self.margin) > 0.0 {
                let (f, b) = (n + f, n + b);
                t.extend([(f, f, mu), (b, b, mu), (f, b, -mu), (b, f, -mu)]);
            }
        }
        let mut diag = vec![0.0f64; 2 * n];
        for &(r, c, v) in &t {
            if r == c {
                diag[r] += v;
            }
        }
        let dmax = diag.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-300);
        for (i, &dv) in diag.iter().enumerate() {
            // identity rows for the fixed unknowns; a floor keeps the rest definite
            // (the free constant of h, profiles that vanish near the outlines)
            let add = if i < n && !free(i) || dv == 0.0 {
                dmax
            } else {
                1e-9 * dmax + 1e-9 * dv.abs()
            };
            t.push((i, i, add));
        }
        let t = t
            .into_iter()
            .map(|(r, c, v)| (r, c, v * self.scale))
            .collect();
        Cholesky::new(
            &Csc::from_triplets(2 * n, t),
            "nonlinear (paper) preconditioner",
        )
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Minimises the paper's energy (module docs) on the re-connected mesh of `dm` (`merges`
/// as (top, bottom) part indices) from the welded heights `h0` (e.g. the QP solution) and,
/// for f, the Robin inflation of the re-connected mesh with α = λ_bnd/(1 + λ_bnd) on B and
/// 1 on the rest of ∂Ω. `c`, `d` per part. `progress(done, total)` is called after every
/// L-BFGS iteration against the cap `rounds · max_iters`, and with `(total, total)` at the
/// end.
#[allow(clippy::too_many_arguments)]
pub fn solve_paper(
    dm: &DrawingMesh,
    cons: &Constraints,
    merges: &[(usize, usize)],
    c: &[f64],
    d: &[f64],
    h0: &[f64],
    mass: MassKind,
    opts: &PaperOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<PaperResult> {
    let nw = cons.n_welded;
    if h0.len() != nw {
        return Err(crate::error::bad_param("h0", "start of another mesh"));
    }
    let sm = crate::seamless::seamless_mesh(dm, cons, h0, merges, 1, 1);
    let pos2: Vec<[f64; 2]> = sm.positions.iter().map(|p| [p[0], -p[1]]).collect();
    let o = operators(&pos2, &sm.triangles, mass);
    // c and d per vertex: the mean over its triangles' parts
    let (mut cw, mut dw, mut cnt) = (vec![0.0; nw], vec![0.0; nw], vec![0.0; nw]);
    for (t, &k) in sm.triangles.iter().zip(&sm.tri_part) {
        for &v in t {
            cw[v] += c[k];
            dw[v] += d[k];
            cnt[v] += 1.0;
        }
    }
    let mut movable = vec![false; nw];
    for (k, ob) in cons.over_bottom.iter().enumerate() {
        for (i, &b) in ob.iter().enumerate() {
            movable[cons.weld[cons.offsets[k] + i]] |= b;
        }
    }
    let kind: Vec<u8> = (0..nw)
        .map(|i| {
            if cnt[i] == 0.0 || o.m[i] <= 0.0 {
                FIXED
            } else if o.b[i] == 0.0 {
                INTERIOR
            } else if movable[i] {
                MOVABLE
            } else {
                FIXED
            }
        })
        .collect();
    for i in 0..nw {
        if cnt[i] > 0.0 {
            cw[i] /= cnt[i];
            dw[i] /= cnt[i];
        }
    }
    let lb = opts.lambda_bnd;
    let alpha: Vec<f64> = kind
        .iter()
        .map(|&t| if t == MOVABLE { lb / (1.0 + lb) } else { 1.0 })
        .collect();
    // start: L f̃ = M c with those Robin conditions (c = 1, scaled per vertex below) on
    // the vertices of the kept triangles
    let keep: Vec<usize> = (0..nw).filter(|&i| cnt[i] > 0.0).collect();
    let sub = Operators {
        l: o.l.submatrix(&keep),
        m: keep.iter().map(|&i| o.m[i]).collect(),
        b: keep.iter().map(|&i| o.b[i]).collect(),
    };
    let a_sub: Vec<f64> = keep.iter().map(|&i| alpha[i]).collect();
    let inf = inflate("re-connected mesh", &sub, &a_sub, 1.0, 1.0)?;
    let mut x = vec![0.0; 2 * nw];
    for (j, &i) in keep.iter().enumerate() {
        if kind[i] != FIXED {
            x[i] = inf.f[j] * cw[i].max(0.0).sqrt();
        }
    }
    x[nw..].copy_from_slice(h0);
    let area: f64 = o.m.iter().sum();
    let rows = cons
        .inequalities
        .iter()
        .map(|q| (cons.weld[q.front], cons.weld[q.back]))
        .collect();
    let prob = Problem {
        o,
        c: cw,
        d: dw,
        kind,
        margin: cons.margin,
        lambda_shift: opts.lambda_shift,
        lambda_bnd: opts.lambda_bnd,
        rows,
        scale: 1.0 / area.max(1e-300),
    };
    let n = nw;
    let total = opts.max_iters.saturating_mul(opts.rounds.max(1) as u64);
    let energy_of = |x: &[f64]| {
        let e = prob.eval(x, None);
        e.inflation + e.shift
    };
    let energy_start = energy_of(&x);
    let mut lam = vec![0.0; prob.rows.len()];
    let mut mu = 10.0;
    let mut viol_prev = prob.max_violation(&x[n..]);
    let (mut iterations, mut rounds, mut inner_ok, mut decrement) = (0u64, 0usize, false, 0.0);
    let mut last_round_decrease = 0.0;
    for round in 0..opts.rounds.max(1) {
        rounds = round + 1;
        let pre = prob.preconditioner(&x, &lam, mu)?;
        let e_before = energy_of(&x);
        let (lam_r, mu_r) = (lam.clone(), mu);
        let mut eval = |x: &[f64], g: &mut [f64]| {
            let e = prob.eval(x, Some(g));
            let l = prob.lagrangian(&x[n..], &lam_r, mu_r, Some(&mut g[n..]));
            g.iter_mut().for_each(|v| *v *= prob.scale);
            (e.inflation + e.shift + l) * prob.scale
        };
        let done_before = iterations;
        let out = crate::lbfgs::minimize_observed(
            &mut eval,
            &|v: &mut [f64]| pre.solve_in_place(v),
            x,
            &crate::lbfgs::Options {
                history: opts.history.max(1),
                max_iters: opts.max_iters,
                tolerance: opts.tolerance,
            },
            &mut |it| progress((done_before + it).min(total), total),
        );
        if !out.f.is_finite() {
            return Err(ReliefError::Solver {
                stage: "nonlinear (paper)".into(),
                reason: format!("the energy is not finite in Lagrangian round {round}"),
            });
        }
        iterations += out.iterations;
        inner_ok = out.stop == crate::lbfgs::Stop::Converged;
        decrement = out.decrement;
        x = out.x;
        last_round_decrease = e_before - energy_of(&x);
        let h = &x[n..];
        let viol = prob.max_violation(h);
        for (j, &(f, b)) in prob.rows.iter().enumerate() {
            let cj = h[f] - h[b] - cons.margin;
            lam[j] = (lam[j] - mu * cj).max(0.0);
        }
        if viol <= opts.feasibility && inner_ok {
            break;
        }
        if viol > 0.25 * viol_prev {
            mu *= 10.0;
        }
        viol_prev = viol;
    }
    progress(total, total);
    let e = prob.eval(&x, None);
    let mut g = vec![0.0; x.len()];
    prob.eval(&x, Some(&mut g));
    // the KKT residual ∇E − Σ λ_j ∇c_j with the updated multipliers
    for (j, &(f, b)) in prob.rows.iter().enumerate() {
        g[n + f] -= lam[j];
        g[n + b] += lam[j];
    }
    let h = x[n..].to_vec();
    let max_violation = prob.max_violation(&h);
    let f = (0..cons.offsets.len() - 1)
        .map(|k| {
            (cons.offsets[k]..cons.offsets[k + 1])
                .map(|g| {
                    let w = cons.weld[g];
                    prob.d[w] * x[w]
                })
                .collect()
        })
        .collect();
    Ok(PaperResult {
        h,
        f,
        energy_start,
        energy: e.inflation + e.shift,
        energy_inflation: e.inflation,
        energy_shift: e.shift,
        last_round_decrease,
        gradient_norm: norm(&g),
        decrement,
        max_violation,
        iterations,
        rounds,
        converged: inner_ok && max_violation <= opts.feasibility,
    })
}
