//! Quadratic deformation (Müller et al. 2005, "Meshless deformations based on shape
//! matching", §4.3 quadratic deformations; rigid bodies §5.1 Eq. 1–2): the model, its
//! least-squares fit, its inverse by Newton, image warps by it, and its registration
//! ([`register`]: the push-and-regularize loop of Sýkora et al. 2009 with one quadratic as
//! the regularizer, rigid bodies §5.1).
//!
//! `D = [A Q m t]` maps a source pixel `p = (x, y)` to `p' = D p̃` with the extended
//! coordinates `p̃ = (x, y, x², y², xy, 1)`. Coordinates are pixels, pixel `(i, j)` centred
//! at `(i, j)`.

mod direct;
mod register;

pub use register::{register, register_with_progress, QuadraticParams, QuadraticRegistration};

use crate::RegisterError;
use inkgraph_raster::{Filter, Raster};
use nalgebra::{SMatrix, SVector, Vector6};
use rayon::prelude::*;

/// A 12-parameter quadratic deformation `p' = A p + Q p² + m·xy + t` (rigid bodies Eq. 1),
/// stored as the 2×6 matrix `D` of Eq. 2: row `r` holds `[a_r1, a_r2, q_r1, q_r2, m_r, t_r]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quadratic {
    pub d: [[f64; 6]; 2],
}

/// Extended coordinates `p̃ = (x, y, x², y², xy, 1)` (rigid bodies Eq. 2).
#[inline]
pub fn extended(p: [f64; 2]) -> [f64; 6] {
    let [x, y] = p;
    [x, y, x * x, y * y, x * y, 1.0]
}

/// How the per-pixel Newton inverse ([`Quadratic::inverse_point`]) stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Converged when `|D p̃ − q|` is below this (px).
    pub tolerance: f64,
    /// Gives up after this many Newton steps.
    pub max_iterations: usize,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            tolerance: 1e-9,
            max_iterations: 30,
        }
    }
}

impl Quadratic {
    /// The identity deformation.
    pub fn identity() -> Self {
        Quadratic::from_affine([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0])
    }

    /// The affine deformation `p' = A p + t`.
    pub fn from_affine(a: [[f64; 2]; 2], t: [f64; 2]) -> Self {
        Quadratic {
            d: [
                [a[0][0], a[0][1], 0.0, 0.0, 0.0, t[0]],
                [a[1][0], a[1][1], 0.0, 0.0, 0.0, t[1]],
            ],
        }
    }

    /// The affine part `A`.
    pub fn affine(&self) -> [[f64; 2]; 2] {
        [[self.d[0][0], self.d[0][1]], [self.d[1][0], self.d[1][1]]]
    }

    /// `p' = D p̃`.
    #[inline]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let e = extended(p);
        let row = |r: &[f64; 6]| r.iter().zip(&e).map(|(a, b)| a * b).sum::<f64>();
        [row(&self.d[0]), row(&self.d[1])]
    }

    /// The Jacobian `∂p'/∂p` at `p` (rows: x', y').
    #[inline]
    pub fn jacobian(&self, p: [f64; 2]) -> [[f64; 2]; 2] {
        let [x, y] = p;
        let j = |r: &[f64; 6]| {
            [
                r[0] + 2.0 * r[2] * x + r[4] * y,
                r[1] + 2.0 * r[3] * y + r[4] * x,
            ]
        };
        [j(&self.d[0]), j(&self.d[1])]
    }

    /// Left-multiplies by a 2×2 matrix: `M D` (used by the polar blend, §5.2 Eq. 8–9).
    pub fn premultiply(&self, m: [[f64; 2]; 2]) -> Quadratic {
        let mut d = [[0.0; 6]; 2];
        for (r, row) in d.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = m[r][0] * self.d[0][c] + m[r][1] * self.d[1][c];
            }
        }
        Quadratic { d }
    }

    /// Frobenius norm of `D`.
    pub fn frobenius(&self) -> f64 {
        self.d.iter().flatten().map(|v| v * v).sum::<f64>().sqrt()
    }

    /// `‖self − other‖_F / ‖other‖_F`.
    pub fn relative_error(&self, truth: &Quadratic) -> f64 {
        let diff: f64 = self
            .d
            .iter()
            .flatten()
            .zip(truth.d.iter().flatten())
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        diff / truth.frobenius().max(f64::MIN_POSITIVE)
    }

    /// The same deformation expressed in the coordinates `u = (p − c) / s` on both sides
    /// (`u' = (p' − c) / s`): makes `D` comparable independently of where the shape sits
    /// and how large it is.
    pub fn in_frame(&self, c: [f64; 2], s: f64) -> Quadratic {
        // p = c + s u  ⇒  p' = D p̃(c + s u); u' = (p' − c)/s.
        let mut d = [[0.0; 6]; 2];
        for r in 0..2 {
            let [a1, a2, q1, q2, m, t] = self.d[r];
            let (cx, cy) = (c[0], c[1]);
            d[r][0] = a1 + 2.0 * q1 * cx + m * cy;
            d[r][1] = a2 + 2.0 * q2 * cy + m * cx;
            d[r][2] = q1 * s;
            d[r][3] = q2 * s;
            d[r][4] = m * s;
            let p0 = a1 * cx + a2 * cy + q1 * cx * cx + q2 * cy * cy + m * cx * cy + t;
            d[r][5] = (p0 - c[r]) / s;
        }
        Quadratic { d }
    }

    /// The inverse of [`Quadratic::in_frame`]: a deformation given in the frame
    /// `u = (p − c) / s` expressed in pixels, `p' = c + s · D_u((p − c) / s)`.
    pub fn from_frame(du: &Quadratic, c: [f64; 2], s: f64) -> Quadratic {
        let mut d = [[0.0; 6]; 2];
        for r in 0..2 {
            let e = du.d[r].map(|v| v * s);
            d[r] = from_normalized(e, c, s);
            d[r][5] += c[r];
        }
        Quadratic { d }
    }

    /// Weighted least-squares fit of `D` to `src[i] ↦ dst[i]` in extended coordinates
    /// (rigid bodies §5.1; Müller et al. 2005 §4.3, `A = (Σ w p' p̃ᵀ)(Σ w p̃ p̃ᵀ)⁻¹`).
    /// `weights`: one non-negative weight per point, or `None` for all 1.
    pub fn fit(
        src: &[[f64; 2]],
        dst: &[[f64; 2]],
        weights: Option<&[f64]>,
    ) -> Result<Quadratic, RegisterError> {
        let n = src.len();
        if weights.is_some_and(|w| w.len() != n) {
            return Err(mismatch(n, dst.len(), weights.map_or(n, |w| w.len())));
        }
        let metrics: Vec<[[f64; 2]; 2]> = (0..n)
            .map(|i| {
                let w = weights.map_or(1.0, |w| w[i]);
                [[w, 0.0], [0.0, w]]
            })
            .collect();
        Quadratic::fit_metric(src, dst, &metrics)
    }

    /// Least-squares fit of `D` minimizing `Σ rᵢᵀ Mᵢ rᵢ`, `rᵢ = D p̃ᵢ − dstᵢ`, with one
    /// symmetric positive semi-definite 2×2 metric per point (a point on a straight line
    /// weighs its normal direction only: point-to-line distances).
    ///
    /// The normal equations (12×12) are solved in coordinates centred on the weighted
    /// centroid and scaled to unit RMS radius (well conditioned), then expressed back in
    /// pixels.
    #[allow(clippy::needless_range_loop)]
    pub fn fit_metric(
        src: &[[f64; 2]],
        dst: &[[f64; 2]],
        metrics: &[[[f64; 2]; 2]],
    ) -> Result<Quadratic, RegisterError> {
        let n = src.len();
        let bad = || RegisterError::QuadraticFit {
            input: "points".into(),
            points: n,
        };
        if dst.len() != n || metrics.len() != n {
            return Err(mismatch(n, dst.len(), metrics.len()));
        }
        let w = |i: usize| metrics[i][0][0] + metrics[i][1][1];
        let wsum: f64 = (0..n).map(w).sum();
        if n < 6 || wsum.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(bad());
        }
        let mut c = [0.0; 2];
        for (i, p) in src.iter().enumerate() {
            c[0] += w(i) * p[0];
            c[1] += w(i) * p[1];
        }
        c = [c[0] / wsum, c[1] / wsum];
        let r2: f64 = src
            .iter()
            .enumerate()
            .map(|(i, p)| w(i) * ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)))
            .sum::<f64>()
            / wsum;
        let s = r2.sqrt();
        if !(s > 0.0 && s.is_finite()) {
            return Err(bad());
        }
        let mut m = SMatrix::<f64, 12, 12>::zeros();
        let mut b = SVector::<f64, 12>::zeros();
        for i in 0..n {
            let u = [(src[i][0] - c[0]) / s, (src[i][1] - c[1]) / s];
            let e = Vector6::from(extended(u));
            let ee = e * e.transpose();
            let mi = metrics[i];
            for ra in 0..2 {
                for rb in 0..2 {
                    let mut blk = m.fixed_view_mut::<6, 6>(6 * ra, 6 * rb);
                    blk += mi[ra][rb] * ee;
                }
                let rhs = mi[ra][0] * dst[i][0] + mi[ra][1] * dst[i][1];
                let mut bb = b.fixed_rows_mut::<6>(6 * ra);
                bb += rhs * e;
            }
        }
        // Relative pivot test: a degenerate configuration (fewer than 6 distinct points,
        // all on one conic, or no constraint on some direction) is (numerically) singular.
        let eig = m.symmetric_eigenvalues();
        let (lo, hi) = eig.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
        if lo <= hi * 1e-12 {
            return Err(bad());
        }
        let x = m.cholesky().ok_or_else(bad)?.solve(&b);
        let mut d = [[0.0; 6]; 2];
        for (r, row) in d.iter_mut().enumerate() {
            let e = [
                x[6 * r],
                x[6 * r + 1],
                x[6 * r + 2],
                x[6 * r + 3],
                x[6 * r + 4],
                x[6 * r + 5],
            ];
            *row = from_normalized(e, c, s);
        }
        Ok(Quadratic { d })
    }

    /// Solves `D p̃ = q` for `p` by Newton's method started from the affine inverse
    /// `p₀ = A⁻¹ (q − t)` (rigid bodies §6 needs `D⁻¹` to move residual frames). Steps
    /// are halved until the residual decreases (damped Newton). A quadratic map can have a
    /// second preimage beyond its fold, where it flips orientation; only a root where the
    /// Jacobian keeps the orientation of `A` is accepted, retrying from `q` itself when the
    /// affine start lands on the other one. `None` when neither converges to such a root
    /// (`q` beyond a fold, outside the deformation's image).
    pub fn inverse_point(&self, q: [f64; 2], opts: NewtonOptions) -> Option<[f64; 2]> {
        let a = self.affine();
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if det.abs() < 1e-12 {
            return None;
        }
        let (rx, ry) = (q[0] - self.d[0][5], q[1] - self.d[1][5]);
        let start = [
            (a[1][1] * rx - a[0][1] * ry) / det,
            (-a[1][0] * rx + a[0][0] * ry) / det,
        ];
        let keeps_orientation = |p: [f64; 2]| {
            let j = self.jacobian(p);
            (j[0][0] * j[1][1] - j[0][1] * j[1][0]) * det > 0.0
        };
        [start, q]
            .into_iter()
            .filter_map(|s| self.newton(s, q, opts))
            .find(|&p| keeps_orientation(p))
    }

    /// Damped Newton iterations for `D p̃ = q` from `p`.
    fn newton(&self, mut p: [f64; 2], q: [f64; 2], opts: NewtonOptions) -> Option<[f64; 2]> {
        let resid = |p: [f64; 2]| {
            let f = self.apply(p);
            [f[0] - q[0], f[1] - q[1]]
        };
        let mut e = resid(p);
        for _ in 0..=opts.max_iterations {
            let norm = e[0].hypot(e[1]);
            if !norm.is_finite() {
                return None;
            }
            if norm < opts.tolerance {
                return Some(p);
            }
            let j = self.jacobian(p);
            let dj = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if dj.abs() < 1e-12 {
                return None;
            }
            let step = [
                (j[1][1] * e[0] - j[0][1] * e[1]) / dj,
                (-j[1][0] * e[0] + j[0][0] * e[1]) / dj,
            ];
            let mut lambda = 1.0;
            loop {
                let cand = [p[0] - lambda * step[0], p[1] - lambda * step[1]];
                let ec = resid(cand);
                if ec[0].hypot(ec[1]) < norm || lambda < 1e-3 {
                    p = cand;
                    e = ec;
                    break;
                }
                lambda *= 0.5;
            }
        }
        None
    }

    /// Errors (naming `input`) unless every coefficient is finite and `A` is invertible.
    pub fn validate(&self, input: &str) -> Result<(), RegisterError> {
        if self.d.iter().flatten().any(|v| !v.is_finite()) {
            return Err(RegisterError::Invalid {
                input: input.into(),
                detail: "the deformation has a non-finite coefficient".into(),
            });
        }
        let a = self.affine();
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if det.abs() < 1e-12 {
            return Err(RegisterError::SingularAffine {
                input: input.into(),
                det,
            });
        }
        Ok(())
    }
}

fn mismatch(n: usize, dst: usize, w: usize) -> RegisterError {
    RegisterError::Invalid {
        input: "points".into(),
        detail: format!("{n} source points but {dst} target points and {w} weights"),
    }
}

/// Row coefficients over `ũ = ext((p − c)/s)` rewritten over `p̃`.
fn from_normalized(e: [f64; 6], c: [f64; 2], s: f64) -> [f64; 6] {
    let [a1, a2, q1, q2, m, t] = e;
    let (cx, cy, s2) = (c[0], c[1], s * s);
    [
        a1 / s - 2.0 * q1 * cx / s2 - m * cy / s2,
        a2 / s - 2.0 * q2 * cy / s2 - m * cx / s2,
        q1 / s2,
        q2 / s2,
        m / s2,
        t - a1 * cx / s - a2 * cy / s + q1 * cx * cx / s2 + q2 * cy * cy / s2 + m * cx * cy / s2,
    ]
}

/// The per-pixel inverse `D⁻¹` over a `width × height` target grid.
#[derive(Debug, Clone, PartialEq)]
pub struct InverseMap {
    pub width: usize,
    pub height: usize,
    /// Source position of each target pixel (row-major); NaN where Newton failed.
    pub source: Vec<[f64; 2]>,
    /// Target pixels `(x, y)` where Newton did not converge, in row-major order.
    pub failed: Vec<(usize, usize)>,
}

/// `D⁻¹` at every pixel of a `width × height` grid by [`Quadratic::inverse_point`],
/// reporting the pixels where it does not converge. Rows run in parallel; each pixel is
/// independent, so the result does not depend on the thread count.
pub fn inverse_map(d: &Quadratic, width: usize, height: usize, opts: NewtonOptions) -> InverseMap {
    let mut source = vec![[f64::NAN; 2]; width * height];
    source
        .par_chunks_mut(width.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            for (x, s) in row.iter_mut().enumerate() {
                if let Some(p) = d.inverse_point([x as f64, y as f64], opts) {
                    *s = p;
                }
            }
        });
    let failed = source
        .iter()
        .enumerate()
        .filter(|(_, p)| p[0].is_nan())
        .map(|(i, _)| (i % width, i / width))
        .collect();
    InverseMap {
        width,
        height,
        source,
        failed,
    }
}

/// Deforms `img` by `D`: `out(p') = img(D⁻¹ p')` (backward mapping through the Newton
/// inverse, by [`crate::warp::warp_by_map`]). Pixels where the inverse fails are 0 and
/// listed in the returned map.
pub fn warp(
    img: &Raster,
    d: &Quadratic,
    filter: Filter,
) -> Result<(Raster, InverseMap), RegisterError> {
    img.validate("image")?;
    d.validate("deformation")?;
    let inv = inverse_map(d, img.width, img.height, NewtonOptions::default());
    let out = backward(img, filter, |x, y| {
        let p = inv.source[y * img.width + x];
        (!p[0].is_nan()).then_some([p[0] as f32, p[1] as f32])
    })?;
    Ok((out, inv))
}

/// Removes the deformation `D` from `img` (residual extraction, rigid bodies §6): `out(p) =
/// img(D p̃)` — a backward warp that needs no inverse.
pub fn rectify(img: &Raster, d: &Quadratic, filter: Filter) -> Result<Raster, RegisterError> {
    img.validate("image")?;
    d.validate("deformation")?;
    backward(img, filter, |x, y| {
        let q = d.apply([x as f64, y as f64]);
        Some([q[0] as f32, q[1] as f32])
    })
}

/// A same-size backward warp of `img` with clamped borders and no mask or alpha.
fn backward(
    img: &Raster,
    filter: Filter,
    source_from_target: impl Fn(usize, usize) -> Option<[f32; 2]> + Sync,
) -> Result<Raster, RegisterError> {
    let opts = crate::warp::WarpOptions {
        filter,
        ..Default::default()
    };
    let w = crate::warp::warp_by_map(img, None, img.width, img.height, &opts, source_from_target)?;
    Ok(w.image)
}

#[cfg(test)]
mod tests;
