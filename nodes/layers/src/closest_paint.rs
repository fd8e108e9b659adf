//! Porter-Duff CLOSEST-PAINT decomposition (Tan et al. 2015, §4, "CLOSEST-PAINT").
//!
//! Within one frame pair the artist usually paints with one colour, so every changed pixel's
//! `after` colour `A` lies on the segment from its `before` colour `B` towards the common paint
//! `P`. The paint is the point closest, in weighted least squares, to all the lines
//! `B + s (A − B)`:
//!
//! `P = argmin Σ_i w_i ‖(I − u_i u_iᵀ)(P − B_i)‖²`, `u_i = (A_i − B_i)/‖A_i − B_i‖`,
//! `w_i = ‖A_i − B_i‖²`,
//!
//! i.e. the 3×3 system `[Σ (‖v_i‖² I − v_i v_iᵀ)] P = Σ (‖v_i‖² I − v_i v_iᵀ) B_i` with
//! `v_i = A_i − B_i` (the weight cancels the normalisation, so small, quantization-dominated
//! changes count little).
//!
//! Per pixel, alpha is then solved with the quantization-correcting projection: the observed
//! `A` is only known up to its quantization interval, so it is moved towards its orthogonal
//! projection onto the line `B → P` by at most half a quantization step per channel
//! (`A'`); the pixel paint is the projection of `P` onto the ray `B → A'`, at distance `t`,
//! and `α = ‖A' − B‖ / t`. `t` is snapped to `‖A' − B‖` (α = 1) or to the ray's exit from
//! the RGB cube when within `√3·step/2` of them.
//!
//! **Fallback rule** (documented choice following the authors' released code): a changed
//! pixel is *unexplained* by a paint when the ray points away from it (`t ≤ 0`), when it
//! would need `α > 1`, or when the paint would leave the RGB cube (beyond the tolerances
//! above). Unexplained pixels get a second paint estimated by the same least squares over
//! them alone (`paint_rounds = 2`); whatever is still unexplained (or all changed pixels when
//! the 3×3 system is degenerate, e.g. every change has the same direction) falls back to
//! SMALL-ALPHA ([`crate::pd::small_alpha_pixel`]). [`ClosestPaintReport`] counts each group.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rayon::prelude::*;

use crate::error::{check_param, LayersError, Result};
use crate::image::{
    check_channels, check_pair, check_same_size, raster_from_vec, Raster, RGBA, ROWS_PER_CHUNK,
};
use crate::pd::small_alpha_pixel;
use crate::real::Real;

/// Parameters of [`closest_paint`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPaintParams {
    /// A pixel is *changed* when `‖after − before‖₂ > change_threshold`. Default `0.0`
    /// (any change, as for 8-bit frames compared exactly).
    pub change_threshold: f64,
    /// Quantization step of the input (`1/255` for 8-bit frames, the default). `0.0` disables
    /// the quantization-correcting projection (for exact floating-point data).
    pub quantization_step: f64,
    /// How many paints to estimate in turn (each over the pixels the previous ones could not
    /// explain) before falling back to SMALL-ALPHA. Default 2, as the authors' code. At least 1.
    pub paint_rounds: usize,
    /// The 3×3 system counts as degenerate when its smallest eigenvalue is below this
    /// fraction of its largest. Default `1e-9`.
    pub degenerate_ratio: f64,
}

impl Default for ClosestPaintParams {
    fn default() -> Self {
        Self {
            change_threshold: 0.0,
            quantization_step: 1.0 / 255.0,
            paint_rounds: 2,
            degenerate_ratio: 1e-9,
        }
    }
}

/// One estimated paint and how many pixels it explained.
#[derive(Debug, Clone, PartialEq)]
pub struct PaintEstimate {
    /// The least-squares paint colour (not clamped into the cube).
    pub paint: [f64; 3],
    /// Number of pixels this paint explained.
    pub explained: usize,
}

/// What [`closest_paint`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosestPaintReport {
    /// Pixels with `‖after − before‖ > change_threshold`.
    pub changed_pixels: usize,
    /// Paints estimated in order (first = the frame pair's main paint). Empty when the first
    /// system was degenerate or nothing changed.
    pub paints: Vec<PaintEstimate>,
    /// Changed pixels decomposed by the SMALL-ALPHA fallback.
    pub fallback_pixels: usize,
    /// `fallback_pixels / changed_pixels` (0 when nothing changed).
    pub fallback_fraction: f64,
}

/// Accumulated normal equations `M P = r` (`M` symmetric: xx, yy, zz, xy, xz, yz).
#[derive(Debug, Clone, Copy, Default)]
struct Normal {
    m: [f64; 6],
    r: [f64; 3],
}

impl Normal {
    #[inline]
    fn add(&mut self, b: [f64; 3], a: [f64; 3]) {
        let v = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        self.m[0] += n2 - v[0] * v[0];
        self.m[1] += n2 - v[1] * v[1];
        self.m[2] += n2 - v[2] * v[2];
        self.m[3] -= v[0] * v[1];
        self.m[4] -= v[0] * v[2];
        self.m[5] -= v[1] * v[2];
        let vb = v[0] * b[0] + v[1] * b[1] + v[2] * b[2];
        for c in 0..3 {
            self.r[c] += n2 * b[c] - v[c] * vb;
        }
    }
    fn merge(&mut self, o: &Normal) {
        for i in 0..6 {
            self.m[i] += o.m[i];
        }
        for i in 0..3 {
            self.r[i] += o.r[i];
        }
    }
    /// Solves the system; `None` when degenerate.
    fn solve(&self, ratio: f64) -> Option<[f64; 3]> {
        let m = self.m;
        let mat = Matrix3::new(m[0], m[3], m[4], m[3], m[1], m[5], m[4], m[5], m[2]);
        let eig = SymmetricEigen::new(mat);
        let vals = eig.eigenvalues;
        let lmax = vals.max();
        let lmin = vals.min();
        if !(lmax > 0.0) || !(lmin > ratio * lmax) {
            return None;
        }
        let q = eig.eigenvectors;
        let r = Vector3::new(self.r[0], self.r[1], self.r[2]);
        let y = q.transpose() * r;
        let y = Vector3::new(y[0] / vals[0], y[1] / vals[1], y[2] / vals[2]);
        let p = q * y;
        let p = [p[0], p[1], p[2]];
        p.iter().all(|v| v.is_finite()).then_some(p)
    }
}

/// Estimates the single paint of a frame pair by the weighted 3×3 least squares (module
/// docs; Tan et al. 2015, §4, CLOSEST-PAINT) over its changed pixels. `None` when nothing
/// changed or the system is degenerate.
pub fn estimate_paint<T: Real>(
    before: &Raster<T>,
    after: &Raster<T>,
    params: &ClosestPaintParams,
) -> Result<Option<[f64; 3]>> {
    check_params(params)?;
    check_pair(before, after)?;
    let thr2 = params.change_threshold * params.change_threshold;
    let rows = ROWS_PER_CHUNK * before.width * 3;
    let parts: Vec<Normal> = before
        .data
        .par_chunks(rows)
        .zip(after.data.par_chunks(rows))
        .map(|(b, a)| {
            let mut n = Normal::default();
            for (bp, ap) in b.chunks_exact(3).zip(a.chunks_exact(3)) {
                let (bf, af) = (to3(bp), to3(ap));
                if changed(bf, af, thr2) {
                    n.add(bf, af);
                }
            }
            n
        })
        .collect();
    let mut total = Normal::default();
    parts.iter().for_each(|p| total.merge(p));
    Ok(total.solve(params.degenerate_ratio))
}

fn check_params(params: &ClosestPaintParams) -> Result<()> {
    check_param("change_threshold", params.change_threshold, 0.0, f64::MAX)?;
    check_param("quantization_step", params.quantization_step, 0.0, 1.0)?;
    check_param("degenerate_ratio", params.degenerate_ratio, 0.0, 1.0)?;
    if params.paint_rounds == 0 {
        return Err(LayersError::InvalidParam {
            name: "paint_rounds",
            value: "0".into(),
            reason: "must be at least 1".into(),
        });
    }
    Ok(())
}

#[inline]
fn to3<T: Real>(p: &[T]) -> [f64; 3] {
    [p[0].to_f64(), p[1].to_f64(), p[2].to_f64()]
}

#[inline]
fn changed(b: [f64; 3], a: [f64; 3], thr2: f64) -> bool {
    if b == a {
        return false;
    }
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > thr2
}

/// Alpha and per-pixel paint of `after` over `before` for the paint `paint`, with the
/// quantization-correcting projection (module docs; Tan et al. 2015, §4). `step` is the
/// quantization step (0 disables the correction). Returns `[p_r, p_g, p_b, α]`, or `None`
/// when this paint cannot explain the pixel.
pub fn explain_pixel(
    before: [f64; 3],
    after: [f64; 3],
    paint: [f64; 3],
    step: f64,
) -> Option<[f64; 4]> {
    let b = before;
    let d = [paint[0] - b[0], paint[1] - b[1], paint[2] - b[2]];
    let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if !(dd > 0.0) {
        return None;
    }
    let half = 0.5 * step;
    // Quantization-correcting move of A towards its projection on the line B -> P.
    let a_new = if step > 0.0 {
        let s =
            ((after[0] - b[0]) * d[0] + (after[1] - b[1]) * d[1] + (after[2] - b[2]) * d[2]) / dd;
        let proj = [b[0] + s * d[0], b[1] + s * d[1], b[2] + s * d[2]];
        let mut r: f64 = 1.0;
        for c in 0..3 {
            let diff = (proj[c] - after[c]).abs();
            if diff > 0.0 {
                r = r.min(half / diff);
            }
        }
        [
            after[0] + r * (proj[0] - after[0]),
            after[1] + r * (proj[1] - after[1]),
            after[2] + r * (proj[2] - after[2]),
        ]
    } else {
        after
    };
    let v = [a_new[0] - b[0], a_new[1] - b[1], a_new[2] - b[2]];
    let ab = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if !(ab > 0.0) {
        return None;
    }
    let u = [v[0] / ab, v[1] / ab, v[2] / ab];
    let mut t = d[0] * u[0] + d[1] * u[1] + d[2] * u[2];
    if !(t > 0.0) {
        return None;
    }
    // Distance along u from B to the RGB cube's boundary.
    let mut exit = f64::INFINITY;
    for c in 0..3 {
        if u[c] > 0.0 {
            exit = exit.min((1.0 - b[c]) / u[c]);
        } else if u[c] < 0.0 {
            exit = exit.min(-b[c] / u[c]);
        }
    }
    let tol = 3f64.sqrt() * half + 1e-5 * ab.clamp(1e-300, 1.0);
    let tol = tol.max(1e-12);
    if t < ab - tol {
        return None; // would need alpha > 1
    }
    t = t.max(ab);
    if t > exit + tol {
        return None; // paint outside the RGB cube
    }
    t = t.min(exit).max(f64::MIN_POSITIVE);
    let alpha = (ab / t).min(1.0);
    Some([
        (b[0] + t * u[0]).clamp(0.0, 1.0),
        (b[1] + t * u[1]).clamp(0.0, 1.0),
        (b[2] + t * u[2]).clamp(0.0, 1.0),
        alpha,
    ])
}

/// CLOSEST-PAINT decomposition of a frame pair into one Porter-Duff layer (Tan et al. 2015,
/// §4, CLOSEST-PAINT; module docs for the least squares, the quantization-correcting
/// projection and the fallback rule).
pub fn closest_paint<T: Real>(
    before: &Raster<T>,
    after: &Raster<T>,
    params: &ClosestPaintParams,
) -> Result<(Raster<T>, ClosestPaintReport)> {
    let mut out = raster_from_vec(
        "layer",
        before.width,
        before.height,
        RGBA,
        vec![T::ZERO; before.pixels() * RGBA],
    )?;
    let report = closest_paint_into(before, after, params, &mut out)?;
    Ok((out, report))
}

/// Per-chunk result of one assignment pass.
#[derive(Default)]
struct Pass {
    next: Normal,
    explained: usize,
    unexplained: usize,
    changed: usize,
}

/// [`closest_paint`] writing into a caller-owned layer (no per-pixel allocation).
pub fn closest_paint_into<T: Real>(
    before: &Raster<T>,
    after: &Raster<T>,
    params: &ClosestPaintParams,
    out: &mut Raster<T>,
) -> Result<ClosestPaintReport> {
    check_params(params)?;
    check_pair(before, after)?;
    check_channels(out, "out", RGBA)?;
    check_same_size(out, "out", before, "before")?;
    let thr2 = params.change_threshold * params.change_threshold;
    let step = params.quantization_step;
    let w = before.width;
    let (rb, rl) = (ROWS_PER_CHUNK * w * 3, ROWS_PER_CHUNK * w * 4);
    // Unexplained pixels carry alpha = NaN between rounds.
    let nan = T::from_f64(f64::NAN);

    let mut paints = Vec::new();
    let mut changed_pixels = 0usize;
    let mut system: Option<Normal> = None;
    let mut pending = 0usize;
    for round in 0..params.paint_rounds {
        // Round 0 accumulates the changed pixels' system itself.
        let sys = match system {
            Some(s) => s,
            None => {
                let parts: Vec<Normal> = before
                    .data
                    .par_chunks(rb)
                    .zip(after.data.par_chunks(rb))
                    .map(|(b, a)| {
                        let mut n = Normal::default();
                        for (bp, ap) in b.chunks_exact(3).zip(a.chunks_exact(3)) {
                            let (bf, af) = (to3(bp), to3(ap));
                            if changed(bf, af, thr2) {
                                n.add(bf, af);
                            }
                        }
                        n
                    })
                    .collect();
                let mut t = Normal::default();
                parts.iter().for_each(|p| t.merge(p));
                t
            }
        };
        let paint = sys.solve(params.degenerate_ratio);
        let first = round == 0;
        if paint.is_none() && !first {
            break;
        }
        let parts: Vec<Pass> = out
            .data
            .par_chunks_mut(rl)
            .zip(before.data.par_chunks(rb))
            .zip(after.data.par_chunks(rb))
            .map(|((o, b), a)| {
                let mut pass = Pass::default();
                for ((op, bp), ap) in o
                    .chunks_exact_mut(4)
                    .zip(b.chunks_exact(3))
                    .zip(a.chunks_exact(3))
                {
                    if first {
                        let (bf, af) = (to3(bp), to3(ap));
                        if !changed(bf, af, thr2) {
                            op.copy_from_slice(&[T::ZERO; 4]);
                            continue;
                        }
                        pass.changed += 1;
                    } else if !op[3].to_f64().is_nan() {
                        continue;
                    }
                    let (bf, af) = (to3(bp), to3(ap));
                    match paint.and_then(|p| explain_pixel(bf, af, p, step)) {
                        Some(v) => {
                            pass.explained += 1;
                            for c in 0..4 {
                                op[c] = T::from_f64(v[c]);
                            }
                        }
                        None => {
                            pass.unexplained += 1;
                            op[3] = nan;
                            pass.next.add(bf, af);
                        }
                    }
                }
                pass
            })
            .collect();
        let mut next = Normal::default();
        let mut explained = 0;
        pending = 0;
        for p in &parts {
            next.merge(&p.next);
            explained += p.explained;
            pending += p.unexplained;
            if first {
                changed_pixels += p.changed;
            }
        }
        if let Some(p) = paint {
            paints.push(PaintEstimate {
                paint: p,
                explained,
            });
        }
        system = Some(next);
        if pending == 0 || paint.is_none() {
            break;
        }
    }
    // SMALL-ALPHA fallback for what no paint explained.
    if pending > 0 {
        out.data
            .par_chunks_mut(rl)
            .zip(before.data.par_chunks(rb))
            .zip(after.data.par_chunks(rb))
            .for_each(|((o, b), a)| {
                for ((op, bp), ap) in o
                    .chunks_exact_mut(4)
                    .zip(b.chunks_exact(3))
                    .zip(a.chunks_exact(3))
                {
                    if op[3].to_f64().is_nan() {
                        let v = small_alpha_pixel([bp[0], bp[1], bp[2]], [ap[0], ap[1], ap[2]]);
                        op.copy_from_slice(&v);
                    }
                }
            });
    }
    Ok(ClosestPaintReport {
        changed_pixels,
        paints,
        fallback_pixels: pending,
        fallback_fraction: if changed_pixels > 0 {
            pending as f64 / changed_pixels as f64
        } else {
            0.0
        },
    })
}
