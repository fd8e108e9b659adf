//! Preconditioned L-BFGS: the two-loop recursion with the initial inverse Hessian
//! `H₀ = γ P⁻¹` (Nocedal & Wright, *Numerical Optimization*, 2nd ed., 2006, Alg. 7.4 and
//! eq. 7.20, γ = sᵀy / yᵀP⁻¹y) and a strong-Wolfe line search (Alg. 3.5 with the zoom
//! of Alg. 3.6, quadratic interpolation, safeguarded), which also accepts Hager and Zhang's
//! approximate Wolfe points (SIAM J. Optim. 16(1), 2005) once f's decrease is below its
//! rounding.
//!
//! Why not argmin's L-BFGS: its initial Hessian is a scalar, and the relief energy is a
//! Laplacian system at heart, whose condition number grows with the mesh. Unpreconditioned
//! it needs thousands of iterations and stops at any practical cap well before h settles
//! (`bench_nonlinear --converge`); with `P` an approximate Hessian it converges to the
//! tolerance in a few hundred.
//!
//! Convergence is measured by the preconditioned decrement `gᵀP⁻¹g`, about twice the
//! distance to the minimum's value when `P` is close to the Hessian. Deterministic: one
//! thread of control, fixed operation order.

use std::collections::VecDeque;

/// Options of [`minimize`].
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Pairs (s, y) kept.
    pub history: usize,
    /// Iteration cap.
    pub max_iters: u64,
    /// Stop when `gᵀP⁻¹g ≤ tolerance · max(|f|, 1)`.
    pub tolerance: f64,
}

/// Why [`minimize`] stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The decrement fell below the tolerance.
    Converged,
    /// The iteration cap was reached first.
    MaxIters,
    /// No step decreased f any more (at the limit of floating point), even after a reset
    /// to the preconditioned gradient.
    NoProgress,
}

/// Result of [`minimize`].
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The last point (the lowest, up to the rounding allowance of the approximate Wolfe
    /// points).
    pub x: Vec<f64>,
    /// f at `x`.
    pub f: f64,
    /// The decrement `gᵀP⁻¹g` at `x`.
    pub decrement: f64,
    /// Iterations (accepted steps).
    pub iterations: u64,
    /// Function and gradient evaluations.
    pub evaluations: u64,
    /// Times the history was dropped because its direction failed.
    pub resets: usize,
    /// Why it stopped.
    pub stop: Stop,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

struct Pair {
    s: Vec<f64>,
    y: Vec<f64>,
    rho: f64,
}

/// `−H g` by the two-loop recursion with `H₀ = γ P⁻¹`.
fn direction(
    g: &[f64],
    hist: &VecDeque<Pair>,
    gamma: f64,
    precond: &dyn Fn(&mut [f64]),
) -> Vec<f64> {
    let mut q = g.to_vec();
    let mut a = vec![0.0; hist.len()];
    for (i, p) in hist.iter().enumerate().rev() {
        a[i] = p.rho * dot(&p.s, &q);
        for (qj, yj) in q.iter_mut().zip(&p.y) {
            *qj -= a[i] * yj;
        }
    }
    precond(&mut q);
    for v in q.iter_mut() {
        *v *= gamma;
    }
    for (i, p) in hist.iter().enumerate() {
        let b = p.rho * dot(&p.y, &q);
        for (qj, sj) in q.iter_mut().zip(&p.s) {
            *qj += (a[i] - b) * sj;
        }
    }
    for v in q.iter_mut() {
        *v = -*v;
    }
    q
}

/// A point evaluated along the search line.
struct Probe {
    a: f64,
    x: Vec<f64>,
    f: f64,
    g: Vec<f64>,
    slope: f64,
}

const C1: f64 = 1e-4;
const C2: f64 = 0.9;
const LINE_EVALS: usize = 30;
/// Relative rounding allowance on f of the approximate Wolfe conditions.
const F_NOISE: f64 = 1e-12;

/// Strong-Wolfe line search from `x` along `d`; `None` when no point of sufficient
/// decrease was found. A point of sufficient decrease that misses the curvature condition
/// is returned when the search runs out (the update then skips a non-positive sᵀy).
fn line_search(
    eval: &mut dyn FnMut(&[f64], &mut [f64]) -> f64,
    evaluations: &mut u64,
    x: &[f64],
    f0: f64,
    slope0: f64,
    d: &[f64],
    a_init: f64,
) -> Option<Probe> {
    let mut probe = |a: f64, evals: &mut u64| -> Probe {
        let xa: Vec<f64> = x.iter().zip(d).map(|(xi, di)| xi + a * di).collect();
        let mut g = vec![0.0; x.len()];
        let f = eval(&xa, &mut g);
        *evals += 1;
        let slope = dot(&g, d);
        Probe {
            a,
            x: xa,
            f,
            g,
            slope,
        }
    };
    let armijo = |p: &Probe| p.f.is_finite() && p.f <= f0 + C1 * p.a * slope0;
    let curvature = |p: &Probe| p.slope.abs() <= -C2 * slope0;
    let (mut lo_a, mut lo_f, mut lo_slope) = (0.0, f0, slope0);
    let mut best: Option<Probe> = None;
    let mut a = a_init;
    let mut hi: Option<(f64, f64)> = None;
    for _ in 0..LINE_EVALS {
        let p = probe(a, evaluations);
        // Near the minimum, f's differences drown in rounding while the slope is still
        // exact: the approximate Wolfe conditions of Hager & Zhang (2005, eq. 23) accept a
        // point whose f is within rounding of f0 and whose slope shows the step went far
        // enough and not too far.
        if p.f.is_finite()
            && p.f <= f0 + F_NOISE * f0.abs()
            && p.slope >= C2 * slope0
            && p.slope <= (2.0 * C1 - 1.0) * slope0
        {
            return Some(p);
        }
        if !armijo(&p) || p.f >= lo_f {
            hi = Some((a, p.f));
        } else {
            if curvature(&p) {
                return Some(p);
            }
            if p.slope * (a - lo_a) >= 0.0 {
                // passed the minimum along the line: it lies between this point and lo
                hi = Some((lo_a, lo_f));
            }
            (lo_a, lo_f, lo_slope) = (p.a, p.f, p.slope);
            best = Some(p);
        }
        a = match hi {
            // expansion: the minimum is further out
            None => a * 2.0,
            // zoom: quadratic through (lo, f, slope) and (hi, f), kept inside the bracket
            Some((ha, hf)) => {
                let w = ha - lo_a;
                let denom = 2.0 * (hf - lo_f - lo_slope * w);
                let t = if denom > 0.0 {
                    -lo_slope * w * w / denom / w
                } else {
                    0.5
                };
                lo_a + w * t.clamp(0.1, 0.9)
            }
        };
        if let Some((ha, _)) = hi {
            if (ha - lo_a).abs() <= 1e-16 * lo_a.abs().max(ha.abs()) {
                break;
            }
        }
    }
    best
}

/// Minimises `eval` (returns f at x and writes ∇f) from `x0`; `precond` applies `P⁻¹` in
/// place, `P` symmetric positive definite.
pub fn minimize(
    eval: &mut dyn FnMut(&[f64], &mut [f64]) -> f64,
    precond: &dyn Fn(&mut [f64]),
    x0: Vec<f64>,
    o: &Options,
) -> Outcome {
    minimize_observed(eval, precond, x0, o, &mut |_| {})
}

/// [`minimize`], calling `on_iteration(iterations)` after every accepted step.
pub fn minimize_observed(
    eval: &mut dyn FnMut(&[f64], &mut [f64]) -> f64,
    precond: &dyn Fn(&mut [f64]),
    x0: Vec<f64>,
    o: &Options,
    on_iteration: &mut dyn FnMut(u64),
) -> Outcome {
    let mut x = x0;
    let mut g = vec![0.0; x.len()];
    let mut f = eval(&x, &mut g);
    let mut evaluations = 1u64;
    let mut pg = g.clone();
    precond(&mut pg);
    let mut hist: VecDeque<Pair> = VecDeque::new();
    let mut gamma = 1.0;
    let (mut iterations, mut resets) = (0u64, 0usize);
    let stop = loop {
        let decrement = dot(&g, &pg);
        if decrement <= o.tolerance * f.abs().max(1.0) {
            break Stop::Converged;
        }
        if iterations >= o.max_iters {
            break Stop::MaxIters;
        }
        let mut d = if hist.is_empty() {
            pg.iter().map(|v| -v).collect()
        } else {
            direction(&g, &hist, gamma, precond)
        };
        let mut slope = dot(&g, &d);
        if slope >= 0.0 || slope.is_nan() {
            hist.clear();
            resets += 1;
            d = pg.iter().map(|v| -v).collect();
            slope = -decrement;
        }
        // P approximates the Hessian, so the first trial is the (quasi-)Newton step.
        let a_init = 1.0;
        let Some(p) = line_search(eval, &mut evaluations, &x, f, slope, &d, a_init) else {
            if hist.is_empty() {
                break Stop::NoProgress;
            }
            hist.clear();
            resets += 1;
            continue;
        };
        let mut pgn = p.g.clone();
        precond(&mut pgn);
        let s: Vec<f64> = p.x.iter().zip(&x).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = p.g.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot(&s, &y);
        // P⁻¹y = P⁻¹g_new − P⁻¹g_old, so γ costs no extra solve
        let ypy: f64 = y
            .iter()
            .zip(pgn.iter().zip(&pg))
            .map(|(yi, (a, b))| yi * (a - b))
            .sum();
        if sy > 0.0 && ypy > 0.0 && sy.is_finite() {
            gamma = sy / ypy;
            if hist.len() >= o.history.max(1) {
                hist.pop_front();
            }
            hist.push_back(Pair {
                s,
                y,
                rho: 1.0 / sy,
            });
        }
        x = p.x;
        f = p.f;
        g = p.g;
        pg = pgn;
        iterations += 1;
        on_iteration(iterations);
    };
    Outcome {
        decrement: dot(&g, &pg),
        x,
        f,
        iterations,
        evaluations,
        resets,
        stop,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An ill-conditioned quadratic ½ xᵀAx − bᵀx, A = tridiag(−1, 2+ε, −1), solved with and
    /// without its exact preconditioner: both reach the known minimiser A⁻¹b.
    #[test]
    fn quadratic_minimiser_with_and_without_preconditioner() {
        let n = 200;
        let eps = 1e-3;
        let mul = |x: &[f64]| -> Vec<f64> {
            (0..n)
                .map(|i| {
                    let l = if i > 0 { x[i - 1] } else { 0.0 };
                    let r = if i + 1 < n { x[i + 1] } else { 0.0 };
                    (2.0 + eps) * x[i] - l - r
                })
                .collect()
        };
        let want: Vec<f64> = (0..n).map(|i| (i as f64 * 0.1).sin()).collect();
        let b = mul(&want);
        let mut eval = |x: &[f64], g: &mut [f64]| -> f64 {
            let ax = mul(x);
            for i in 0..n {
                g[i] = ax[i] - b[i];
            }
            0.5 * dot(x, &ax) - dot(&b, x)
        };
        // exact A⁻¹ by the Thomas algorithm
        let exact = |v: &mut [f64]| {
            let mut c = vec![0.0; n];
            let mut d = v.to_vec();
            let diag = 2.0 + eps;
            c[0] = -1.0 / diag;
            d[0] /= diag;
            for i in 1..n {
                let m = diag + c[i - 1];
                c[i] = -1.0 / m;
                d[i] = (d[i] + d[i - 1]) / m;
            }
            for i in (0..n - 1).rev() {
                d[i] -= c[i] * d[i + 1];
            }
            v.copy_from_slice(&d);
        };
        let o = Options {
            history: 10,
            max_iters: 20_000,
            tolerance: 1e-20,
        };
        for (name, pc) in [
            ("exact", &exact as &dyn Fn(&mut [f64])),
            ("identity", &|_: &mut [f64]| {}),
        ] {
            let r = minimize(&mut eval, pc, vec![0.0; n], &o);
            let err =
                r.x.iter()
                    .zip(&want)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
            assert!(
                err < 1e-6,
                "{name}: max error {err} after {} iterations ({:?})",
                r.iterations,
                r.stop
            );
            if name == "exact" {
                assert!(
                    r.iterations <= 3,
                    "exact preconditioner: {} iterations",
                    r.iterations
                );
            }
        }
    }

    /// Rosenbrock's function: a non-quadratic valley, minimum (1, 1).
    #[test]
    fn rosenbrock_reaches_its_minimum() {
        let mut eval = |x: &[f64], g: &mut [f64]| -> f64 {
            let (a, b) = (x[0], x[1]);
            g[0] = -2.0 * (1.0 - a) - 400.0 * a * (b - a * a);
            g[1] = 200.0 * (b - a * a);
            (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2)
        };
        let o = Options {
            history: 5,
            max_iters: 1000,
            tolerance: 1e-24,
        };
        let r = minimize(&mut eval, &|_: &mut [f64]| {}, vec![-1.2, 1.0], &o);
        assert!(
            (r.x[0] - 1.0).abs() < 1e-6 && (r.x[1] - 1.0).abs() < 1e-6,
            "{:?}",
            r
        );
    }
}
