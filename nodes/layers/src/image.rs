//! Small dense image types: interleaved `C`-channel rasters and boolean masks.
//!
//! Frames are [`RgbImage`] (interleaved RGB in `[0, 1]`, `width * height * 3`). Porter-Duff
//! layers are [`RgbaLayer`] (straight, i.e. not premultiplied, paint RGB + alpha), Kubelka-Munk
//! layering layers are [`KmLayer`] (per channel reflectance `R` then transmittance `T`), and
//! Kubelka-Munk mixing layers are [`MixLayer`] (the new paint's absorption and scattering).

use crate::error::{LayersError, Result};
use crate::real::Real;

/// An interleaved raster with `C` channels per pixel, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster<T, const C: usize> {
    width: usize,
    height: usize,
    data: Vec<T>,
}

/// An RGB frame (channels in `[0, 1]`).
pub type RgbImage<T = f32> = Raster<T, 3>;
/// A Porter-Duff layer: straight paint colour `p` (RGB) and alpha, per pixel.
pub type RgbaLayer<T = f32> = Raster<T, 4>;
/// A Kubelka-Munk layering layer: `[R_r, R_g, R_b, T_r, T_g, T_b]` per pixel.
pub type KmLayer<T = f32> = Raster<T, 6>;
/// A Kubelka-Munk mixing layer (thesis App. C): `[ΔK_r, ΔK_g, ΔK_b, ΔS_r, ΔS_g, ΔS_b]` per
/// pixel, added to the running absorption and scattering ([`crate::km_mix`]).
pub type MixLayer<T = f32> = Raster<T, 6>;

impl<T: Real, const C: usize> Raster<T, C> {
    /// Wraps a buffer; `input` names it in errors. Fails on zero size or wrong length.
    pub fn from_vec(input: &str, width: usize, height: usize, data: Vec<T>) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(LayersError::Empty {
                input: input.to_string(),
                width,
                height,
            });
        }
        let expected = width.checked_mul(height).and_then(|n| n.checked_mul(C));
        if expected != Some(data.len()) {
            return Err(LayersError::BadLength {
                input: input.to_string(),
                expected: expected.unwrap_or(usize::MAX),
                found: data.len(),
                width,
                height,
                channels: C,
            });
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// A raster filled with one pixel value. Fails on zero size.
    pub fn filled(width: usize, height: usize, px: [T; C]) -> Result<Self> {
        let n = width.checked_mul(height).unwrap_or(0);
        let mut data = Vec::with_capacity(n * C);
        for _ in 0..n {
            data.extend_from_slice(&px);
        }
        Self::from_vec("filled raster", width, height, data)
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Number of pixels.
    pub fn len_pixels(&self) -> usize {
        self.width * self.height
    }
    /// The interleaved buffer.
    pub fn data(&self) -> &[T] {
        &self.data
    }
    /// The interleaved buffer, mutable.
    pub fn data_mut(&mut self) -> &mut [T] {
        &mut self.data
    }
    /// Consumes into the buffer.
    pub fn into_vec(self) -> Vec<T> {
        self.data
    }
    /// Pixel `(x, y)`; panics when out of bounds (use [`Raster::get`] for a checked read).
    pub fn pixel(&self, x: usize, y: usize) -> [T; C] {
        let i = (y * self.width + x) * C;
        let mut out = [T::ZERO; C];
        out.copy_from_slice(&self.data[i..i + C]);
        out
    }
    /// Checked pixel read.
    pub fn get(&self, x: usize, y: usize) -> Result<[T; C]> {
        if x >= self.width {
            return Err(LayersError::OutOfBounds {
                what: "pixel x",
                index: x,
                len: self.width,
            });
        }
        if y >= self.height {
            return Err(LayersError::OutOfBounds {
                what: "pixel y",
                index: y,
                len: self.height,
            });
        }
        Ok(self.pixel(x, y))
    }
    /// Writes pixel `(x, y)`; panics when out of bounds.
    pub fn set_pixel(&mut self, x: usize, y: usize, px: [T; C]) {
        let i = (y * self.width + x) * C;
        self.data[i..i + C].copy_from_slice(&px);
    }
    /// Converts the scalar type (e.g. `f32` to `f64`).
    pub fn convert<U: Real>(&self) -> Raster<U, C> {
        Raster {
            width: self.width,
            height: self.height,
            data: self.data.iter().map(|&v| U::from_f64(v.to_f64())).collect(),
        }
    }
    /// Fails unless `other` has the same width and height.
    pub fn check_same_size<const D: usize>(
        &self,
        input: &str,
        other: &Raster<T, D>,
        other_name: &str,
    ) -> Result<()> {
        check_size(
            input,
            self.width,
            self.height,
            other_name,
            other.width,
            other.height,
        )
    }
    /// Fails on the first NaN/infinite value.
    pub fn check_finite(&self, input: &str) -> Result<()> {
        self.check_values(input, false)
    }
    /// Fails on the first NaN/infinite value or a value outside `[0, 1]`.
    pub fn check_unit(&self, input: &str) -> Result<()> {
        self.check_values(input, true)
    }
    fn check_values(&self, input: &str, unit: bool) -> Result<()> {
        use rayon::prelude::*;
        // Fast, vectorisable parallel scan (NaN fails every comparison); locate only on failure.
        let ok = |v: &T| {
            if unit {
                *v >= T::ZERO && *v <= T::ONE
            } else {
                v.is_finite()
            }
        };
        let all_ok = self
            .data
            .par_chunks(1 << 14)
            .map(|c| c.iter().fold(true, |acc, v| acc & ok(v)))
            .reduce(|| true, |a, b| a & b);
        if all_ok {
            return Ok(());
        }
        let bad = self
            .data
            .iter()
            .position(|&v| !v.is_finite() || (unit && (v < T::ZERO || v > T::ONE)));
        if let Some(i) = bad {
            let v = self.data[i];
            let (p, channel) = (i / C, i % C);
            let (x, y) = (p % self.width, p / self.width);
            let input = input.to_string();
            let value = v.to_f64();
            return Err(if !v.is_finite() {
                LayersError::NonFinite {
                    input,
                    x,
                    y,
                    channel,
                    value,
                }
            } else {
                LayersError::OutOfRange {
                    input,
                    x,
                    y,
                    channel,
                    value,
                }
            });
        }
        Ok(())
    }
    /// Rounds every value to the nearest multiple of `1/levels` (e.g. `levels = 255` for 8 bit),
    /// clamping into `[0, 1]` first.
    pub fn quantized(&self, levels: u32) -> Self {
        let l = levels as f64;
        Raster {
            width: self.width,
            height: self.height,
            data: self
                .data
                .iter()
                .map(|&v| T::from_f64((v.to_f64().clamp(0.0, 1.0) * l).round() / l))
                .collect(),
        }
    }
    /// Largest absolute per-value difference to `other` (same size assumed; `inf` otherwise).
    pub fn max_abs_diff(&self, other: &Self) -> f64 {
        if self.width != other.width || self.height != other.height {
            return f64::INFINITY;
        }
        self.data
            .iter()
            .zip(&other.data)
            .map(|(a, b)| (a.to_f64() - b.to_f64()).abs())
            .fold(0.0, f64::max)
    }
}

/// Fails unless the two sizes agree.
pub(crate) fn check_size(
    input: &str,
    w: usize,
    h: usize,
    reference: &str,
    rw: usize,
    rh: usize,
) -> Result<()> {
    if w != rw || h != rh {
        return Err(LayersError::SizeMismatch {
            input: input.to_string(),
            reference: reference.to_string(),
            expected_w: rw,
            expected_h: rh,
            found_w: w,
            found_h: h,
        });
    }
    Ok(())
}

/// A boolean spatial mask (row-major).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    width: usize,
    height: usize,
    data: Vec<bool>,
}

impl Mask {
    /// Wraps a buffer of `width * height` flags.
    pub fn from_vec(input: &str, width: usize, height: usize, data: Vec<bool>) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(LayersError::Empty {
                input: input.to_string(),
                width,
                height,
            });
        }
        if width.checked_mul(height) != Some(data.len()) {
            return Err(LayersError::BadLength {
                input: input.to_string(),
                expected: width.saturating_mul(height),
                found: data.len(),
                width,
                height,
                channels: 1,
            });
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }
    /// An all-`value` mask.
    pub fn filled(width: usize, height: usize, value: bool) -> Result<Self> {
        Self::from_vec(
            "filled mask",
            width,
            height,
            vec![value; width.saturating_mul(height)],
        )
    }
    /// Width.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Flags, row-major.
    pub fn data(&self) -> &[bool] {
        &self.data
    }
    /// Flags, mutable.
    pub fn data_mut(&mut self) -> &mut [bool] {
        &mut self.data
    }
    /// Flag at `(x, y)`; panics when out of bounds.
    pub fn at(&self, x: usize, y: usize) -> bool {
        self.data[y * self.width + x]
    }
    /// Number of set pixels.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&b| b).count()
    }
    /// Pixel-wise OR (same size required).
    pub fn union(&self, other: &Mask) -> Result<Mask> {
        check_size(
            "mask",
            other.width,
            other.height,
            "mask",
            self.width,
            self.height,
        )?;
        Ok(Mask {
            width: self.width,
            height: self.height,
            data: self
                .data
                .iter()
                .zip(&other.data)
                .map(|(a, b)| *a || *b)
                .collect(),
        })
    }
}

/// Rows per rayon work item for per-pixel kernels. Fixed (not thread-count dependent), so
/// every order-sensitive reduction that is chunked by it is deterministic.
pub(crate) const ROWS_PER_CHUNK: usize = 8;

/// Runs `f(before_px, after_px) -> out_px` over every pixel in parallel (row chunks).
/// Sizes must already be checked equal.
pub(crate) fn map_pair_into<T: Real, const C: usize, F>(
    before: &RgbImage<T>,
    after: &RgbImage<T>,
    out: &mut Raster<T, C>,
    f: F,
) where
    F: Fn([T; 3], [T; 3]) -> [T; C] + Sync,
{
    use rayon::prelude::*;
    let w = before.width;
    let rows = ROWS_PER_CHUNK * w;
    out.data
        .par_chunks_mut(rows * C)
        .zip(before.data.par_chunks(rows * 3))
        .zip(after.data.par_chunks(rows * 3))
        .for_each(|((o, b), a)| {
            for ((op, bp), ap) in o
                .chunks_exact_mut(C)
                .zip(b.chunks_exact(3))
                .zip(a.chunks_exact(3))
            {
                let r = f([bp[0], bp[1], bp[2]], [ap[0], ap[1], ap[2]]);
                op.copy_from_slice(&r);
            }
        });
}

/// Runs `f(canvas_px, layer_px) -> new canvas_px` in place over every pixel in parallel.
pub(crate) fn apply_layer_in_place<T: Real, const C: usize, F>(
    canvas: &mut RgbImage<T>,
    layer: &Raster<T, C>,
    f: F,
) where
    F: Fn([T; 3], &[T]) -> [T; 3] + Sync,
{
    use rayon::prelude::*;
    let rows = ROWS_PER_CHUNK * canvas.width;
    canvas
        .data
        .par_chunks_mut(rows * 3)
        .zip(layer.data.par_chunks(rows * C))
        .for_each(|(c, l)| {
            for (cp, lp) in c.chunks_exact_mut(3).zip(l.chunks_exact(C)) {
                let r = f([cp[0], cp[1], cp[2]], lp);
                cp.copy_from_slice(&r);
            }
        });
}

/// Validates a before/after frame pair: same size, finite, in `[0, 1]`.
pub(crate) fn check_pair<T: Real>(before: &RgbImage<T>, after: &RgbImage<T>) -> Result<()> {
    before.check_unit("before")?;
    after.check_unit("after")?;
    after.check_same_size("after", before, "before")
}

/// Prefixes the `input` of an error with a frame index, e.g. `before` -> `frame 7 (before)`.
pub(crate) fn at_frame(e: LayersError, frame: usize) -> LayersError {
    let tag = |s: String| format!("frame {frame} ({s})");
    match e {
        LayersError::Empty {
            input,
            width,
            height,
        } => LayersError::Empty {
            input: tag(input),
            width,
            height,
        },
        LayersError::BadLength {
            input,
            expected,
            found,
            width,
            height,
            channels,
        } => LayersError::BadLength {
            input: tag(input),
            expected,
            found,
            width,
            height,
            channels,
        },
        LayersError::SizeMismatch {
            input,
            reference,
            expected_w,
            expected_h,
            found_w,
            found_h,
        } => LayersError::SizeMismatch {
            input: tag(input),
            reference,
            expected_w,
            expected_h,
            found_w,
            found_h,
        },
        LayersError::NonFinite {
            input,
            x,
            y,
            channel,
            value,
        } => LayersError::NonFinite {
            input: tag(input),
            x,
            y,
            channel,
            value,
        },
        LayersError::OutOfRange {
            input,
            x,
            y,
            channel,
            value,
        } => LayersError::OutOfRange {
            input: tag(input),
            x,
            y,
            channel,
            value,
        },
        other => other,
    }
}
