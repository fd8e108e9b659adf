//! The QP shift (paper §3.2–3.3, Eq. 10–13): minimise `½ hᵀ L h − hᵀ L f` subject to the
//! correspondence (in)equalities. Equalities (C=) are exact by welding unknowns; the
//! inequalities `h_front ≥ h_back + margin` (C≤, C≥) are handled by a primal active-set
//! loop around the one faer Cholesky factorisation of the equality-only problem (exact
//! KKT check at the end); clarabel (with an active-set polish) is the fallback for large
//! or degenerate working sets. A tiny tie-breaker `ε/2 ‖h − f‖²_M` (ε = 1e-8)
//! fixes the free constant of parts without any active constraint at h = f.

use crate::constraints::Constraints;
use crate::error::{ReliefError, Result};
use crate::operators::Operators;
use crate::sparse::{Cholesky, Csc};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Tie-breaker weight ε of `ε/2 ‖h − f‖²_M`.
pub const TIE_BREAK: f64 = 1e-8;

/// The assembled QP on the welded unknowns: minimise `½ hᵀ Q h − rᵀ h` subject to
/// `h[front] − h[back] ≥ margin` for each row.
#[derive(Clone, Debug, PartialEq)]
pub struct QpProblem {
    /// `Q = Pᵀ (L + ε M) P` (welded, both triangles).
    pub q: Csc,
    /// `r = Pᵀ (L + ε M) f`.
    pub r: Vec<f64>,
    /// Inequality rows (front, back) on welded unknowns.
    pub rows: Vec<(usize, usize)>,
    /// Parts (front, back) of each row, for error messages.
    pub row_parts: Vec<(usize, usize)>,
    /// Margin.
    pub margin: f64,
}

impl QpProblem {
    /// Objective `½ hᵀ Q h − rᵀ h`.
    pub fn objective(&self, h: &[f64]) -> f64 {
        let qh = self.q.mul_vec(h);
        0.5 * qh.iter().zip(h).map(|(a, b)| a * b).sum::<f64>()
            - self.r.iter().zip(h).map(|(a, b)| a * b).sum::<f64>()
    }

    /// Largest violation `max(0, margin − (h_front − h_back))`.
    pub fn max_violation(&self, h: &[f64]) -> f64 {
        self.rows
            .iter()
            .map(|&(f, b)| (self.margin - (h[f] - h[b])).max(0.0))
            .fold(0.0, f64::max)
    }
}

/// Assembles the QP from per-part operators and inflations `f` (paper §3.2–3.3, Eq. 4).
///
/// Quadratic term: `lap[k]` is part k's Laplacian over its triangles kept in the seamless
/// mesh ([`crate::seamless::seamless_laplacians`]); welding makes `Σ_k P_kᵀ L_k P_k` the
/// Laplacian `L` of the re-connected mesh, so h is one membrane across merge lines.
///
/// Linear term ([`LinearForm`], default [`LinearForm::Paper`]): Eq. 12's `hᵀ L f`,
/// `r = Σ_k P_kᵀ L_k f_k` ([`paper_linear_term`]). The option
/// [`LinearForm::Diffused`] ([`LinearTerm`]) takes the kept-triangle form `Σ_k P_kᵀ L_k f_k` (the gradient
/// of `Σ_k ½ ‖∇h − ∇f_k‖²` over the kept triangles; it balances on each connected
/// component) split into rows kept in place — each vertex's interior source `W_k L_k^own f_k`
/// (`L_k^own = ops[k].l` over all of part k's triangles, `W_k = m_kept/m`) — and the
/// normal fluxes across the merge lines (the bottom part's flux into the covered region,
/// the top part's outward flux where its Robin α > 0 at the lines' ends). Left on the line
/// the fluxes are a line source that creases the seam (54° on the snowman, every seam edge
/// counted); dropped, they
/// leave a net source that had to be spread over the whole mesh and tilted every part (the
/// side views' parts bent backwards). There they are diffused by heat over
/// `w` px ([`SEAM_DIFFUSION`] = 7 px) on the seamless mesh (`M_s (M_s + w² L)⁻¹`, which keeps their
/// sum), so the top part's base follows the bottom part's slope over ~w px.
pub fn assemble_qp(
    ops: &[Operators],
    lap: &[Csc],
    kept_mass: &[Vec<f64>],
    f: &[Vec<f64>],
    cons: &Constraints,
) -> QpProblem {
    assemble_qp_form(ops, lap, kept_mass, f, cons, LinearForm::default())
}

/// The QP's linear term `r`: the paper's `L f` (Eq. 12) or the diffused merge-line flux.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinearForm {
    /// Exactly Eq. 12 on the re-connected mesh: `r = Σ_k P_kᵀ (L_k + ε M_k) f_k` with
    /// `L_k` part k's kept-triangle Laplacian (the welded sum is `L f`, `f` per part).
    Paper,
    /// [`LinearTerm`] with the merge-line flux diffused over this width (px; 0 leaves it
    /// on the line). [`SEAM_DIFFUSION`] is the width picked by a sweep on the generated
    /// drawings.
    Diffused(f64),
}

impl Default for LinearForm {
    /// The paper's form.
    fn default() -> Self {
        LinearForm::Paper
    }
}

/// [`assemble_qp`] with the chosen linear term.
pub fn assemble_qp_form(
    ops: &[Operators],
    lap: &[Csc],
    kept_mass: &[Vec<f64>],
    f: &[Vec<f64>],
    cons: &Constraints,
    form: LinearForm,
) -> QpProblem {
    match form {
        LinearForm::Diffused(w) => assemble_qp_with(ops, lap, kept_mass, f, cons, w),
        LinearForm::Paper => {
            let r = paper_linear_term(ops, lap, cons, f);
            qp_from(quadratic_term(ops, lap, cons), r, cons)
        }
    }
}

/// Eq. 12's `L f` on the welded unknowns: `Σ_k P_kᵀ (L_k + ε M_k) f_k`, `L_k` part k's
/// kept-triangle Laplacian, `ε M_k` the tie-breaker of [`quadratic_term`].
pub fn paper_linear_term(
    ops: &[Operators],
    lap: &[Csc],
    cons: &Constraints,
    f: &[Vec<f64>],
) -> Vec<f64> {
    let mut r = vec![0.0; cons.n_welded];
    for (k, o) in ops.iter().enumerate() {
        let off = cons.offsets[k];
        let lf = lap[k].mul_vec(&f[k]);
        for i in 0..lf.len() {
            r[cons.weld[off + i]] += lf[i] + TIE_BREAK * o.m[i] * f[k][i];
        }
    }
    r
}

/// [`assemble_qp`] with the width (px) of the merge-line source diffusion (0: the source
/// stays on the merge line, as in a plain `Σ_k L_k f_k`).
pub fn assemble_qp_with(
    ops: &[Operators],
    lap: &[Csc],
    kept_mass: &[Vec<f64>],
    f: &[Vec<f64>],
    cons: &Constraints,
    width: f64,
) -> QpProblem {
    let q = quadratic_term(ops, lap, cons);
    let b = LinearTerm::new(ops, lap, kept_mass, cons, width);
    let r = b.apply(ops, cons, f);
    qp_from(q, r, cons)
}

fn qp_from(q: Csc, r: Vec<f64>, cons: &Constraints) -> QpProblem {
    let rows = cons
        .inequalities
        .iter()
        .map(|q| (cons.weld[q.front], cons.weld[q.back]))
        .collect();
    let row_parts = cons
        .inequalities
        .iter()
        .map(|q| (q.front_part, q.back_part))
        .collect();
    QpProblem {
        q,
        r,
        rows,
        row_parts,
        margin: cons.margin,
    }
}

/// `Q = Pᵀ (L + ε M) P`: the welded sum of the parts' kept-triangle Laplacians `lap[k]`
/// (the re-connected mesh's Laplacian) plus the tie-breaker mass.
pub fn quadratic_term(ops: &[Operators], lap: &[Csc], cons: &Constraints) -> Csc {
    let n = cons.offsets[ops.len()];
    let mut trip = Vec::new();
    for (k, o) in ops.iter().enumerate() {
        let off = cons.offsets[k];
        for (r, c, v) in lap[k].triplets() {
            trip.push((off + r, off + c, v));
        }
        for (i, &m) in o.m.iter().enumerate() {
            trip.push((off + i, off + i, TIE_BREAK * m));
        }
    }
    Csc::from_triplets(n, trip).weld(&cons.weld, cons.n_welded)
}

/// The QP's linear term as a linear map of the per-part profiles `u` (welded output):
/// `B u = Π [Σ_k P_kᵀ (T_k + ε M_k) u_k + M_s (M_s + w² L)⁻¹ Σ_k P_kᵀ F_k u_k]` with
/// `T_k + F_k = L_k` part k's kept-triangle Laplacian split into interior sources and
/// merge-line fluxes (see [`assemble_qp`]), `M_s` the seamless mesh's lumped mass, `L` its
/// Laplacian and `Π` a projection removing what rounding leaves of the net source per
/// connected component. The QP uses `r = B f`; the
/// non-linear solver ([`crate::nonlinear`]) uses the same map with its unknown profile,
/// and `Bᵀ` for the gradient.
pub struct LinearTerm {
    /// Per part: the rows kept in place, `T_k`.
    pub t: Vec<Csc>,
    /// Per part: the merge-line flux rows that are diffused, `F_k = L_k − T_k`.
    pub flux: Vec<Csc>,
    /// Kept-triangle Laplacians per part (`T_k + F_k`).
    pub lap: Vec<Csc>,
    /// Connected component of each welded unknown in the re-connected mesh.
    pub comp: Vec<usize>,
    /// Lumped mass of the seamless mesh per welded unknown (sum of the kept masses).
    pub mass: Vec<f64>,
    /// Sum of `mass` per component.
    pub mass_sum: Vec<f64>,
    /// Factor of `M_s + w² L` for the diffusion of the merge-line flux; `None` for `w = 0`
    /// (the flux stays a line source on the merge line).
    pub diffuse: Option<Cholesky>,
}

/// Default width (px) over which the merge-line flux is diffused. Chosen from a sweep
/// (5, 7, 10, 15, 20 px) on the generated drawings at 25 px² triangles: the largest seam
/// angle ([`crate::metrics::seam_sharpness`], away from the silhouette) is 15/15/14°,
/// 6/13/8°, 10/12/7°, 20/20/11°, 25/26/13° (snowman/bunny/fish); with every seam edge
/// counted ([`crate::metrics::seam_sharpness_all`]) 21/28/40°, 28/28/37°, 34/28/36°,
/// 40/28/34°, 43/28/33°; wider blends tilt the top parts more (they follow the bottom's
/// slope further).
pub const SEAM_DIFFUSION: f64 = 7.0;

impl LinearTerm {
    /// Builds the map from the operators, the kept-triangle Laplacians `lap` (whose welded
    /// edges also give the connected components), the kept masses and the welding; `width`
    /// (px) of the flux diffusion. `M_s + w² L` is positive definite (positive lumped
    /// masses); should its factorisation still fail (non-finite input), the flux is not
    /// diffused.
    pub fn new(
        ops: &[Operators],
        lap: &[Csc],
        kept_mass: &[Vec<f64>],
        cons: &Constraints,
        width: f64,
    ) -> Self {
        let nw = cons.n_welded;
        let mut t_ops = Vec::with_capacity(ops.len());
        let mut f_ops = Vec::with_capacity(ops.len());
        for (k, o) in ops.iter().enumerate() {
            let (tk, fk) = split_rows(o, &lap[k], &kept_mass[k], &cons.merged[k]);
            t_ops.push(tk);
            f_ops.push(fk);
        }
        let mut mass = vec![0.0; nw];
        for (k, km) in kept_mass.iter().enumerate() {
            for (i, &m) in km.iter().enumerate() {
                mass[cons.weld[cons.offsets[k] + i]] += m;
            }
        }
        let mut parent: Vec<usize> = (0..nw).collect();
        let mut trip = Vec::new();
        let t = width * width;
        for (k, l) in lap.iter().enumerate() {
            let off = cons.offsets[k];
            for c in 0..l.n {
                for q in l.col_ptr[c]..l.col_ptr[c + 1] {
                    let (r, v) = (l.row_idx[q], l.values[q]);
                    let (gr, gc) = (cons.weld[off + r], cons.weld[off + c]);
                    trip.push((gr, gc, t * v));
                    if r != c && v != 0.0 {
                        let (a, b) = (root(&mut parent, gr), root(&mut parent, gc));
                        if a != b {
                            parent[a.max(b)] = a.min(b);
                        }
                    }
                }
            }
        }
        let comp: Vec<usize> = (0..nw).map(|i| root(&mut parent, i)).collect();
        let mut mass_sum = vec![0.0; nw];
        for i in 0..nw {
            mass_sum[comp[i]] += mass[i];
        }
        let diffuse = if width > 0.0 {
            for (i, &m) in mass.iter().enumerate() {
                // vertices outside the seamless mesh (covered) only carry a zero flux
                trip.push((i, i, if m > 0.0 { m } else { 1.0 }));
            }
            Cholesky::new(&Csc::from_triplets(nw, trip), "merge-line flux diffusion").ok()
        } else {
            None
        };
        Self {
            t: t_ops,
            flux: f_ops,
            lap: lap.to_vec(),
            comp,
            mass,
            mass_sum,
            diffuse,
        }
    }

    fn project(&self, r: &mut [f64]) {
        let mut net = vec![0.0; r.len()];
        for (i, v) in r.iter().enumerate() {
            net[self.comp[i]] += v;
        }
        for (i, v) in r.iter_mut().enumerate() {
            let c = self.comp[i];
            if self.mass_sum[c] > 0.0 {
                *v -= net[c] * self.mass[i] / self.mass_sum[c];
            }
        }
    }

    fn project_t(&self, y: &[f64]) -> Vec<f64> {
        let mut avg = vec![0.0; y.len()];
        for (i, v) in y.iter().enumerate() {
            avg[self.comp[i]] += self.mass[i] * v;
        }
        y.iter()
            .enumerate()
            .map(|(i, v)| {
                let c = self.comp[i];
                if self.mass_sum[c] > 0.0 {
                    v - avg[c] / self.mass_sum[c]
                } else {
                    *v
                }
            })
            .collect()
    }

    /// `B u` on the welded unknowns.
    pub fn apply(&self, ops: &[Operators], cons: &Constraints, u: &[Vec<f64>]) -> Vec<f64> {
        let nw = cons.n_welded;
        let mut r = vec![0.0; nw];
        let mut s = vec![0.0; nw];
        for (k, o) in ops.iter().enumerate() {
            let off = cons.offsets[k];
            let tu = self.t[k].mul_vec(&u[k]);
            let fu = self.flux[k].mul_vec(&u[k]);
            for i in 0..tu.len() {
                let g = cons.weld[off + i];
                r[g] += tu[i] + TIE_BREAK * o.m[i] * u[k][i];
                s[g] += fu[i];
            }
        }
        if let Some(ch) = &self.diffuse {
            ch.solve_in_place(&mut s);
            for (v, m) in s.iter_mut().zip(&self.mass) {
                *v *= m;
            }
        }
        for (a, b) in r.iter_mut().zip(&s) {
            *a += b;
        }
        self.project(&mut r);
        r
    }

    /// `Bᵀ y` per part vertex, for welded `y`.
    pub fn apply_t(&self, ops: &[Operators], cons: &Constraints, y: &[f64]) -> Vec<Vec<f64>> {
        let py = self.project_t(y);
        let mut z: Vec<f64> = py.iter().zip(&self.mass).map(|(a, m)| a * m).collect();
        match &self.diffuse {
            Some(ch) => ch.solve_in_place(&mut z),
            None => z.copy_from_slice(&py),
        }
        ops.iter()
            .enumerate()
            .map(|(k, o)| {
                let off = cons.offsets[k];
                let nk = o.m.len();
                let gy: Vec<f64> = (0..nk).map(|i| py[cons.weld[off + i]]).collect();
                let gz: Vec<f64> = (0..nk).map(|i| z[cons.weld[off + i]]).collect();
                let mut out = mul_t(&self.flux[k], &gz);
                let ty = mul_t(&self.t[k], &gy);
                for i in 0..nk {
                    out[i] += ty[i] + TIE_BREAK * o.m[i] * gy[i];
                }
                out
            })
            .collect()
    }
}

/// `Aᵀ x` for a CSC matrix (column c of A is row c of Aᵀ).
fn mul_t(a: &Csc, x: &[f64]) -> Vec<f64> {
    (0..a.n)
        .map(|c| {
            (a.col_ptr[c]..a.col_ptr[c + 1])
                .map(|q| a.values[q] * x[a.row_idx[q]])
                .sum()
        })
        .collect()
}

/// Splits part k's kept-triangle Laplacian `lap` into the rows kept in place `T` and the
/// merge-line flux `F = lap − T` that is diffused: `T = W L^own` (each vertex's own source
/// over its kept area; `F` is then the bottom part's normal flux across the merge line),
/// except on the part's own merge-line vertices (as the top part), where `T` keeps only
/// the interior source — `m_i` times the mean of `(L^own u)_j / m_j` over the interior
/// neighbours j — and `F` takes the top part's outward flux (non-zero where the Robin α
/// ramps up at the merge line's ends).
fn split_rows(o: &Operators, lap: &Csc, kept: &[f64], merged: &[bool]) -> (Csc, Csc) {
    let n = o.m.len();
    let lo = &o.l;
    let col =
        |c: usize| (lo.col_ptr[c]..lo.col_ptr[c + 1]).map(move |q| (lo.row_idx[q], lo.values[q]));
    let mut t = Vec::new();
    for c in 0..n {
        for (r, v) in col(c) {
            // L symmetric: entry (r, c) of row r
            if !merged[r] {
                let w = if o.m[r] > 0.0 {
                    (kept[r] / o.m[r]).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                t.push((r, c, w * v));
            }
        }
    }
    for i in (0..n).filter(|&i| merged[i]) {
        let nb: Vec<usize> = col(i)
            .map(|(j, _)| j)
            .filter(|&j| j != i && o.b[j] == 0.0 && o.m[j] > 0.0)
            .collect();
        if nb.is_empty() {
            continue;
        }
        let s = o.m[i] / nb.len() as f64;
        for &j in &nb {
            for (c, v) in col(j) {
                t.push((i, c, s * v / o.m[j]));
            }
        }
    }
    let t = Csc::from_triplets(n, t);
    // F is zero but for rounding away from the merge lines: keep it sparse
    let scale = lap.values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let f = lap
        .add_scaled(-1.0, &t)
        .triplets()
        .into_iter()
        .filter(|&(_, _, v)| v.abs() > 1e-12 * scale)
        .collect();
    (t, Csc::from_triplets(n, f))
}

fn root(p: &mut [usize], mut i: usize) -> usize {
    while p[i] != i {
        p[i] = p[p[i]];
        i = p[i];
    }
    i
}

/// Statistics of a shift solve.
#[derive(Clone, Debug, PartialEq)]
pub struct ShiftStats {
    /// Objective `½ hᵀQh − rᵀh` at the solution.
    pub objective: f64,
    /// Largest inequality violation (px).
    pub max_violation: f64,
    /// Active inequalities at the solution.
    pub active: usize,
    /// Whether clarabel was needed (false: the equality-only optimum or the faer
    /// active-set loop satisfied the KKT conditions).
    pub used_clarabel: bool,
}

fn polish(qp: &QpProblem, chol: &Cholesky, active: &[usize]) -> Option<Vec<f64>> {
    let n = qp.r.len();
    let mut h0 = qp.r.clone();
    chol.solve_in_place(&mut h0);
    let k = active.len();
    if k == 0 {
        return Some(h0);
    }
    // Z = Q^{-1} G^T
    let mut z = vec![0.0; n * k];
    for (c, &a) in active.iter().enumerate() {
        let (f, b) = qp.rows[a];
        z[c * n + f] += 1.0;
        z[c * n + b] -= 1.0;
    }
    chol.solve_many(&mut z, k);
    let gz = nalgebra::DMatrix::from_fn(k, k, |i, j| {
        let (f, b) = qp.rows[active[i]];
        z[j * n + f] - z[j * n + b]
    });
    let rhs = nalgebra::DVector::from_fn(k, |i, _| {
        let (f, b) = qp.rows[active[i]];
        qp.margin - (h0[f] - h0[b])
    });
    let lam = gz
        .clone()
        .cholesky()
        .map(|c| c.solve(&rhs))
        .or_else(|| gz.lu().solve(&rhs))?;
    if lam.iter().any(|&l| l < -1e-9) {
        return None;
    }
    let mut h = h0;
    for c in 0..k {
        for i in 0..n {
            h[i] += z[c * n + i] * lam[c];
        }
    }
    Some(h)
}

/// Most inequality rows the faer active-set loop handles (its dense Schur complement and
/// the `n × rows` block `Q⁻¹ Gᵀ` grow with them); beyond, clarabel solves the QP.
pub const ACTIVE_SET_MAX_ROWS: usize = 1500;

/// Primal active-set loop around faer solves with the equality-only factorisation `chol`
/// (`h0 = Q⁻¹ r`): for the working set W, `h = h0 + Z λ` with `Z = Q⁻¹ G_Wᵀ` (columns cached
/// per row) and `(G_W Z) λ = margin − G_W h0`; rows with λ < 0 leave W, violated rows join
/// it. Returns the solution and |W| once the KKT conditions hold exactly (λ ≥ 0, every
/// row feasible to `tol`), `None` when W grows too large, the Schur complement is singular
/// (dependent rows, e.g. infeasible) or the loop does not settle.
fn active_set(qp: &QpProblem, chol: &Cholesky, h0: &[f64], tol: f64) -> Option<(Vec<f64>, usize)> {
    let n = h0.len();
    let m = qp.rows.len();
    let gval = |h: &[f64], row: usize| {
        let (f, b) = qp.rows[row];
        h[f] - h[b]
    };
    let mut zcol: std::collections::HashMap<usize, Vec<f64>> = std::collections::HashMap::new();
    let mut work: Vec<usize> = (0..m).filter(|&i| qp.margin - gval(h0, i) > tol).collect();
    for _ in 0..(2 * m + 20) {
        if work.len() > ACTIVE_SET_MAX_ROWS {
            return None;
        }
        let new: Vec<usize> = work
            .iter()
            .copied()
            .filter(|i| !zcol.contains_key(i))
            .collect();
        if !new.is_empty() {
            let mut z = vec![0.0; n * new.len()];
            for (c, &row) in new.iter().enumerate() {
                let (f, b) = qp.rows[row];
                z[c * n + f] += 1.0;
                z[c * n + b] -= 1.0;
            }
            chol.solve_many(&mut z, new.len());
            for (c, &row) in new.iter().enumerate() {
                zcol.insert(row, z[c * n..(c + 1) * n].to_vec());
            }
        }
        let k = work.len();
        let mut h = h0.to_vec();
        if k > 0 {
            let s = nalgebra::DMatrix::from_fn(k, k, |i, j| gval(&zcol[&work[j]], work[i]));
            let rhs = nalgebra::DVector::from_fn(k, |i, _| qp.margin - gval(h0, work[i]));
            let lam = s.clone().cholesky().map(|c| c.solve(&rhs))?;
            if !lam.iter().all(|v| v.is_finite()) {
                return None;
            }
            let (imin, lmin) =
                lam.iter().enumerate().fold(
                    (0, f64::INFINITY),
                    |a, (i, &v)| if v < a.1 { (i, v) } else { a },
                );
            let lscale = lam.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if lmin < -1e-12 * (1.0 + lscale) {
                work.remove(imin);
                continue;
            }
            for (c, &row) in work.iter().enumerate() {
                let z = &zcol[&row];
                let l = lam[c];
                for i in 0..n {
                    h[i] += z[i] * l;
                }
            }
        }
        let mut viol: Vec<(usize, f64)> = (0..m)
            .filter(|i| !work.contains(i))
            .map(|i| (i, qp.margin - gval(&h, i)))
            .filter(|&(_, v)| v > tol)
            .collect();
        if viol.is_empty() {
            return Some((h, k));
        }
        // add the most violated rows first (at most 64 per round)
        viol.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        work.extend(viol.iter().take(64).map(|v| v.0));
    }
    None
}

/// Solves the QP (paper Eq. 4). Errors with [`ReliefError::Infeasible`] naming the part
/// pairs of the inequality rows when the depth constraints contradict each other.
pub fn solve_qp(qp: &QpProblem, part_names: &[String]) -> Result<(Vec<f64>, ShiftStats)> {
    let n = qp.r.len();
    let chol = Cholesky::new(&qp.q, "shift QP")?;
    let mut h = qp.r.clone();
    chol.solve_in_place(&mut h);
    let tol = 1e-10 * (1.0 + h.iter().fold(0.0f64, |a, &b| a.max(b.abs())));
    if qp.max_violation(&h) <= tol {
        let (objective, max_violation) = (qp.objective(&h), qp.max_violation(&h));
        return Ok((
            h,
            ShiftStats {
                objective,
                max_violation,
                active: 0,
                used_clarabel: false,
            },
        ));
    }
    if let Some((h, active)) = active_set(qp, &chol, &h, tol) {
        let (objective, max_violation) = (qp.objective(&h), qp.max_violation(&h));
        return Ok((
            h,
            ShiftStats {
                objective,
                max_violation,
                active,
                used_clarabel: false,
            },
        ));
    }
    // clarabel: A x + s = b, s >= 0  with row  h_back − h_front ≤ −margin
    let m = qp.rows.len();
    let mut upper = Vec::new();
    for (r, c, v) in qp.q.triplets() {
        if r <= c {
            upper.push((r, c, v));
        }
    }
    let pu = Csc::from_triplets(n, upper);
    let p = CscMatrix::new(
        n,
        n,
        pu.col_ptr.clone(),
        pu.row_idx.clone(),
        pu.values.clone(),
    );
    let q: Vec<f64> = qp.r.iter().map(|v| -v).collect();
    let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
    for (row, &(f, b)) in qp.rows.iter().enumerate() {
        ii.extend([row, row]);
        jj.extend([b, f]);
        vv.extend([1.0, -1.0]);
    }
    let a = CscMatrix::new_from_triplets(m, n, ii, jj, vv);
    let bvec = vec![-qp.margin; m];
    let cones = [SupportedConeT::NonnegativeConeT(m)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .max_iter(200)
        .build()
        .map_err(|e| ReliefError::Solver {
            stage: "shift QP".into(),
            reason: format!("{e:?}"),
        })?;
    let mut solver = DefaultSolver::new(&p, &q, &a, &bvec, &cones, settings).map_err(|e| {
        ReliefError::Solver {
            stage: "shift QP".into(),
            reason: format!("{e:?}"),
        }
    })?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            let mut pairs: Vec<(usize, usize)> = qp.row_parts.clone();
            pairs.sort_unstable();
            pairs.dedup();
            let list: Vec<String> = pairs
                .iter()
                .map(|&(f, b)| format!("`{}` in front of `{}`", part_names[f], part_names[b]))
                .collect();
            return Err(ReliefError::Infeasible {
                detail: format!("the QP is infeasible; inequalities: {}", list.join(", ")),
            });
        }
        s => {
            return Err(ReliefError::Solver {
                stage: "shift QP".into(),
                reason: format!("clarabel status {s:?}"),
            })
        }
    }
    let hc = sol.x.clone();
    let zmax = sol.z.iter().fold(0.0f64, |a, &b| a.max(b));
    let active: Vec<usize> = (0..m)
        .filter(|&i| sol.z[i] > 1e-7 * zmax.max(1e-12) || sol.s[i] < 1e-7 * (1.0 + qp.margin))
        .collect();
    let polished = if active.len() <= 4000 {
        polish(qp, &chol, &active)
    } else {
        None
    };
    let h = match polished {
        Some(hp) if qp.max_violation(&hp) <= qp.max_violation(&hc).max(1e-9) => hp,
        _ => hc,
    };
    let stats = ShiftStats {
        objective: qp.objective(&h),
        max_violation: qp.max_violation(&h),
        active: active.len(),
        used_clarabel: true,
    };
    Ok((h, stats))
}

/// Per-part heights from welded unknowns.
pub fn unweld(h: &[f64], cons: &Constraints) -> Vec<Vec<f64>> {
    (0..cons.offsets.len() - 1)
        .map(|k| {
            (cons.offsets[k]..cons.offsets[k + 1])
                .map(|g| h[cons.weld[g]])
                .collect()
        })
        .collect()
}
