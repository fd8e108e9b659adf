//! Kubelka-Munk layering: compositing and the maximum-transmittance decomposition
//! (Tan et al. 2015, §4, "Kubelka-Munk").
//!
//! Per channel, a layer of reflectance `R` and transmittance `T` over a backing of
//! reflectance `B` appears as `A = R + T² B / (1 − R B)` (Kubelka-Munk layering, the
//! geometric series of inter-reflections), with the physical constraints
//! `R, T ∈ [0, 1]`, `R + T ≤ 1`.
//!
//! **Maximum-transmittance closed form** (derived here). Solving for `T²` gives
//! `T²(R) = (A − R)(1/B − R)`, which needs `R ≤ A` and is strictly decreasing on `[0, A]`,
//! so the most transparent solution has the smallest feasible `R`:
//! - `A ≤ B`: `R = 0`, `T = √(A/B)` (≤ 1, so `R + T ≤ 1` holds). The layer only absorbs.
//! - `A > B`: `R = 0` would need `T > 1`; `T²(R) − (1 − R)²` is linear in `R` and changes sign
//!   once on `[0, A]`, so the optimum sits on `R + T = 1`:
//!   `(1 − R)² = (A − R)(1/B − R)` ⇒ `R = (A − B) / ((1 − B)² + B (A − B))`, `T = 1 − R`.
//!   At `B = 0` this is `R = A`, `T = 1 − A` (any `T` reproduces `A`; the largest is taken).
//! - `A = B = 0`: `R = 0`, `T = 1` (identity).
//!
//! Unchanged pixels (`A = B`) give exactly the identity layer `R = 0, T = 1`.

use crate::error::Result;
use crate::image::{
    apply_layer_in_place, check_channels, check_finite, check_pair, check_same_size, map_pair_into,
    raster_from_vec, Raster, KM, RGB,
};
use crate::real::Real;

/// Kubelka-Munk layering of `(R, T)` over backing reflectance `b` for one channel:
/// `R + T² b / (1 − R b)` (Tan et al. 2015, §4). When `R b = 1` (then `T = 0`
/// physically) the result is `R`.
#[inline]
pub fn km_layer_channel<T: Real>(r: T, t: T, b: T) -> T {
    let den = T::ONE - r * b;
    if den > T::ZERO {
        r + t * t * b / den
    } else {
        r
    }
}

/// Kubelka-Munk layering of one layer pixel `[R_rgb, T_rgb]` over `before` (per channel).
#[inline]
pub fn km_over_pixel<T: Real>(before: [T; 3], layer: &[T]) -> [T; 3] {
    [
        km_layer_channel(layer[0], layer[3], before[0]),
        km_layer_channel(layer[1], layer[4], before[1]),
        km_layer_channel(layer[2], layer[5], before[2]),
    ]
}

/// Composites a Kubelka-Munk layer over `before` (Tan et al. 2015, §4).
pub fn composite_km<T: Real>(before: &Raster<T>, layer: &Raster<T>) -> Result<Raster<T>> {
    let mut out = before.clone();
    composite_km_in_place(&mut out, layer)?;
    Ok(out)
}

/// In-place [`composite_km`].
pub fn composite_km_in_place<T: Real>(canvas: &mut Raster<T>, layer: &Raster<T>) -> Result<()> {
    check_channels(canvas, "canvas", RGB)?;
    check_channels(layer, "layer", KM)?;
    check_same_size(layer, "layer", canvas, "canvas")?;
    check_finite(layer, "layer")?;
    apply_layer_in_place::<_, KM, _>(canvas, layer, km_over_pixel);
    Ok(())
}

/// Maximum-transmittance Kubelka-Munk layer for one channel (module docs; Tan et al. 2015,
/// §4): returns `(R, T)` with `A = R + T² B/(1 − R B)`, `R, T ∈ [0,1]`, `R + T ≤ 1` and `T`
/// as large as possible. Inputs in `[0, 1]`.
#[inline]
pub fn km_max_transmittance_channel<T: Real>(b: T, a: T) -> (T, T) {
    if a > b {
        let d = a - b;
        let one_b = T::ONE - b;
        let r = (d / (one_b * one_b + b * d)).clamp01();
        (r, T::ONE - r)
    } else if b > T::ZERO {
        (T::ZERO, (a / b).sqrt().min(T::ONE))
    } else {
        (T::ZERO, T::ONE)
    }
}

/// Maximum-transmittance layer pixel `[R_rgb, T_rgb]` for one before/after pixel.
#[inline]
pub fn km_max_transmittance_pixel<T: Real>(before: [T; 3], after: [T; 3]) -> [T; 6] {
    if before == after {
        return [T::ZERO, T::ZERO, T::ZERO, T::ONE, T::ONE, T::ONE];
    }
    let (r0, t0) = km_max_transmittance_channel(before[0], after[0]);
    let (r1, t1) = km_max_transmittance_channel(before[1], after[1]);
    let (r2, t2) = km_max_transmittance_channel(before[2], after[2]);
    [r0, r1, r2, t0, t1, t2]
}

/// Kubelka-Munk layering decomposition of a frame pair with the maximum-transmittance closed
/// form (Tan et al. 2015, §4; module docs).
pub fn km_decompose<T: Real>(before: &Raster<T>, after: &Raster<T>) -> Result<Raster<T>> {
    let mut out = raster_from_vec(
        "layer",
        before.width,
        before.height,
        KM,
        vec![T::ZERO; before.pixels() * KM],
    )?;
    km_decompose_into(before, after, &mut out)?;
    Ok(out)
}

/// [`km_decompose`] writing into a caller-owned layer (no allocation).
pub fn km_decompose_into<T: Real>(
    before: &Raster<T>,
    after: &Raster<T>,
    out: &mut Raster<T>,
) -> Result<()> {
    check_pair(before, after)?;
    check_channels(out, "out", KM)?;
    check_same_size(out, "out", before, "before")?;
    map_pair_into(before, after, out, km_max_transmittance_pixel);
    Ok(())
}
