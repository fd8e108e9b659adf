//! Image metrics: PSNR and max-abs-diff (utility).

use crate::{Element, Raster, RasterError};

/// Peak signal-to-noise ratio in dB of two equal-length signals with peak 1.0
/// (`+∞` when equal; NaN when any value is NaN, so callers must not read NaN as a pass).
pub fn psnr_slices(a: &[f32], b: &[f32]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let mse: f64 = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| ((x - y) as f64).powi(2))
        .sum::<f64>()
        / a.len().max(1) as f64;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (1.0 / mse).log10()
    }
}

/// PSNR in dB (peak 1.0) of two rasters of the same shape.
pub fn psnr(a: &Raster, b: &Raster) -> Result<f64, RasterError> {
    a.check_same_shape("a", b, "b")?;
    Ok(psnr_slices(&a.data, &b.data))
}

/// Largest absolute difference of two equal-length signals; NaN when any pixel is NaN
/// (`f64::max` would skip it and report two NaN images as equal).
/// The difference is taken in the element type (`f32` inputs subtract in `f32`).
pub fn max_abs_diff<T: Element>(a: &[T], b: &[T]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| x.abs_diff(y))
        .fold(0.0, |m, d| {
            if d.is_nan() || m.is_nan() {
                f64::NAN
            } else {
                m.max(d)
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psnr_known_answer() {
        // A uniform error of 0.1 gives MSE 0.01, so 20 dB.
        let a = vec![0.5f32; 64];
        let b = vec![0.6f32; 64];
        assert!((psnr_slices(&a, &b) - 20.0).abs() < 1e-4);
        assert_eq!(psnr_slices(&a, &a), f64::INFINITY);
        let mut n = a.clone();
        n[3] = f32::NAN;
        assert!(psnr_slices(&a, &n).is_nan());
        // NaN pixels are never "equal": both metrics say NaN (regression: max_abs_diff
        // once skipped NaN and scored two NaN images 0).
        assert!(max_abs_diff(&n, &n).is_nan() && max_abs_diff(&a, &n).is_nan());
        assert!(psnr_slices(&n, &n).is_nan());
        assert!((max_abs_diff(&a, &b) - 0.1).abs() < 1e-6);
    }

    #[test]
    fn psnr_refuses_different_shapes() {
        let a = Raster::new(2, 2, 3);
        let b = Raster::new(2, 2, 1);
        assert!(matches!(
            psnr(&a, &b),
            Err(RasterError::ChannelMismatch { .. })
        ));
    }
}
