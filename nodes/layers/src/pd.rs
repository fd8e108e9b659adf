//! Porter-Duff "over" layers: compositing and the SMALL-ALPHA decomposition
//! (Tan et al. 2015, §4, "Porter-Duff").
//!
//! A layer pixel is a straight paint colour `p ∈ [0,1]³` and an opacity `α ∈ [0,1]`;
//! compositing it over a `before` colour `B` gives `after = α p + (1 − α) B`.

use crate::error::{check_param, Result};
use crate::image::{
    apply_layer_in_place, check_channels, check_finite, check_pair, check_same_size, map_pair_into,
    raster_from_vec, Raster, RGB, RGBA,
};
use crate::real::Real;

/// Porter-Duff "over" of one layer pixel `[p_r, p_g, p_b, α]` onto `before`:
/// `α p + (1 − α) before` (Tan et al. 2015, §4).
#[inline]
pub fn over_pixel<T: Real>(before: [T; 3], layer: &[T]) -> [T; 3] {
    let a = layer[3];
    let k = T::ONE - a;
    [
        a * layer[0] + k * before[0],
        a * layer[1] + k * before[1],
        a * layer[2] + k * before[2],
    ]
}

/// Composites a Porter-Duff layer over `before` (Tan et al. 2015, §4).
pub fn composite_over<T: Real>(before: &Raster<T>, layer: &Raster<T>) -> Result<Raster<T>> {
    let mut out = before.clone();
    composite_over_in_place(&mut out, layer)?;
    Ok(out)
}

/// In-place [`composite_over`]: `canvas ← layer over canvas`.
pub fn composite_over_in_place<T: Real>(canvas: &mut Raster<T>, layer: &Raster<T>) -> Result<()> {
    check_channels(canvas, "canvas", RGB)?;
    check_channels(layer, "layer", RGBA)?;
    check_same_size(layer, "layer", canvas, "canvas")?;
    check_finite(layer, "layer")?;
    apply_layer_in_place::<_, RGBA, _>(canvas, layer, over_pixel);
    Ok(())
}

/// SMALL-ALPHA for one pixel (Tan et al. 2015, §4, "SMALL-ALPHA"): the smallest
/// `α ∈ [0, 1]` for which a paint `p ∈ [0,1]³` with `after = α p + (1 − α) before` exists,
/// and that paint.
///
/// Per channel `c`, `p_c = B_c + (A_c − B_c)/α ∈ [0, 1]` holds iff
/// `α ≥ (A_c − B_c)/(1 − B_c)` when `A_c > B_c` (the paint is at most white) and
/// `α ≥ (B_c − A_c)/B_c` when `A_c < B_c` (the paint is at least black); the answer is the
/// largest of these channel bounds. Then `p = B + (A − B)/α` (clamped into `[0,1]` against
/// rounding). `α = 0` (no change) gives the canonical empty pixel `[0, 0, 0, 0]`.
/// Inputs must be in `[0, 1]`.
#[inline]
pub fn small_alpha_pixel<T: Real>(before: [T; 3], after: [T; 3]) -> [T; 4] {
    if before == after {
        return [T::ZERO; 4];
    }
    let mut alpha = T::ZERO;
    for c in 0..3 {
        let (b, a) = (before[c], after[c]);
        let bound = if a > b {
            (a - b) / (T::ONE - b)
        } else if a < b {
            (b - a) / b
        } else {
            T::ZERO
        };
        alpha = alpha.max(bound);
    }
    let alpha = alpha.min(T::ONE);
    if alpha > T::ZERO {
        let inv = T::ONE / alpha;
        [
            (before[0] + (after[0] - before[0]) * inv).clamp01(),
            (before[1] + (after[1] - before[1]) * inv).clamp01(),
            (before[2] + (after[2] - before[2]) * inv).clamp01(),
            alpha,
        ]
    } else {
        [T::ZERO; 4]
    }
}

/// Parameters of [`small_alpha`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmallAlphaParams {
    /// Pixels whose change `‖after − before‖₂` (RGB in `[0,1]`) is at most this are left
    /// empty (`α = 0`). Default `0.0`: every changed pixel gets a layer value, and the
    /// decomposition reproduces `after` exactly (up to rounding).
    pub change_threshold: f64,
}

impl Default for SmallAlphaParams {
    fn default() -> Self {
        Self {
            change_threshold: 0.0,
        }
    }
}

/// SMALL-ALPHA decomposition of a frame pair into one Porter-Duff layer
/// (Tan et al. 2015, §4, "SMALL-ALPHA"); see [`small_alpha_pixel`].
pub fn small_alpha<T: Real>(
    before: &Raster<T>,
    after: &Raster<T>,
    params: &SmallAlphaParams,
) -> Result<Raster<T>> {
    let mut out = raster_from_vec(
        "layer",
        before.width,
        before.height,
        RGBA,
        vec![T::ZERO; before.pixels() * RGBA],
    )?;
    small_alpha_into(before, after, params, &mut out)?;
    Ok(out)
}

/// [`small_alpha`] writing into a caller-owned layer of the same size (no allocation).
pub fn small_alpha_into<T: Real>(
    before: &Raster<T>,
    after: &Raster<T>,
    params: &SmallAlphaParams,
    out: &mut Raster<T>,
) -> Result<()> {
    check_param("change_threshold", params.change_threshold, 0.0, f64::MAX)?;
    check_pair(before, after)?;
    check_channels(out, "out", RGBA)?;
    check_same_size(out, "out", before, "before")?;
    let thr2 = T::from_f64(params.change_threshold * params.change_threshold);
    let use_thr = params.change_threshold > 0.0;
    map_pair_into(before, after, out, |b, a| {
        if use_thr {
            let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= thr2 {
                return [T::ZERO; 4];
            }
        }
        small_alpha_pixel(b, a)
    });
    Ok(())
}
