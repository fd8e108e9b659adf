//! The layer kernels' use of the one kernel image type, [`Raster`] (from
//! `inkgraph-raster`), and boolean masks.
//!
//! Frames are 3-channel rasters (interleaved RGB in `[0, 1]`). Porter-Duff layers have
//! [`RGBA`] = 4 channels (straight, i.e. not premultiplied, paint RGB + alpha),
//! Kubelka-Munk layering layers [`KM`] = 6 (per channel reflectance `R` then
//! transmittance `T`), and Kubelka-Munk mixing layers [`KM`] = 6 too (the new paint's
//! absorption and scattering changes `[ΔK_r, ΔK_g, ΔK_b, ΔS_r, ΔS_g, ΔS_b]`, added to the
//! running state, [`crate::km_mix`]). Every kernel checks the channel count of its inputs
//! ([`check_channels`]) and runs its per-pixel loop over fixed-size arrays (the channel
//! count is a const parameter of the loop helpers, not of the type).

pub use inkgraph_raster::Raster;

use crate::error::{LayersError, Result};
use crate::real::Real;

/// Channels of a frame (RGB).
pub const RGB: usize = 3;
/// Channels of a Porter-Duff layer (paint RGB, alpha).
pub const RGBA: usize = 4;
/// Channels of a Kubelka-Munk layering or mixing layer.
pub const KM: usize = 6;

/// Wraps a buffer of `channels` values per pixel; `input` names it in errors. Fails on
/// zero size or wrong length.
pub fn raster_from_vec<T: Real>(
    input: &str,
    width: usize,
    height: usize,
    channels: usize,
    data: Vec<T>,
) -> Result<Raster<T>> {
    if width == 0 || height == 0 {
        return Err(LayersError::Empty {
            input: input.to_string(),
            width,
            height,
        });
    }
    let expected = width
        .checked_mul(height)
        .and_then(|n| n.checked_mul(channels));
    if expected != Some(data.len()) {
        return Err(LayersError::BadLength {
            input: input.to_string(),
            expected: expected.unwrap_or(usize::MAX),
            found: data.len(),
            width,
            height,
            channels,
        });
    }
    Ok(Raster {
        width,
        height,
        channels,
        data,
    })
}

/// A raster filled with one pixel value (its length is the channel count). Fails on
/// zero size.
pub fn filled_raster<T: Real>(width: usize, height: usize, px: &[T]) -> Result<Raster<T>> {
    let n = width.checked_mul(height).unwrap_or(0);
    let mut data = Vec::with_capacity(n * px.len());
    for _ in 0..n {
        data.extend_from_slice(px);
    }
    raster_from_vec("filled raster", width, height, px.len(), data)
}

/// Fails unless `r` (named `input`) has `want` channels and a consistent buffer.
pub fn check_channels<T>(r: &Raster<T>, input: &str, want: usize) -> Result<()> {
    if r.channels != want {
        return Err(LayersError::Channels {
            input: input.to_string(),
            expected: want,
            found: r.channels,
        });
    }
    if r.data.len() != r.width * r.height * want {
        return Err(LayersError::BadLength {
            input: input.to_string(),
            expected: r.width * r.height * want,
            found: r.data.len(),
            width: r.width,
            height: r.height,
            channels: want,
        });
    }
    Ok(())
}

/// Fails unless `r` (named `input`) has the size of `other` (named `other_name`).
pub fn check_same_size<T, U>(
    r: &Raster<T>,
    input: &str,
    other: &Raster<U>,
    other_name: &str,
) -> Result<()> {
    check_size(
        input,
        r.width,
        r.height,
        other_name,
        other.width,
        other.height,
    )
}

/// Fails on the first NaN/infinite value.
pub fn check_finite<T: Real>(r: &Raster<T>, input: &str) -> Result<()> {
    check_values(r, input, false)
}

/// Fails on the first NaN/infinite value or a value outside `[0, 1]`.
pub fn check_unit<T: Real>(r: &Raster<T>, input: &str) -> Result<()> {
    check_values(r, input, true)
}

fn check_values<T: Real>(r: &Raster<T>, input: &str, unit: bool) -> Result<()> {
    use rayon::prelude::*;
    // Fast, vectorisable parallel scan (NaN fails every comparison); locate only on failure.
    let ok = |v: &T| {
        if unit {
            *v >= T::ZERO && *v <= T::ONE
        } else {
            v.is_finite()
        }
    };
    let all_ok = r
        .data
        .par_chunks(1 << 14)
        .map(|c| c.iter().fold(true, |acc, v| acc & ok(v)))
        .reduce(|| true, |a, b| a & b);
    if all_ok {
        return Ok(());
    }
    let bad = r
        .data
        .iter()
        .position(|&v| !v.is_finite() || (unit && (v < T::ZERO || v > T::ONE)));
    let Some(i) = bad else { return Ok(()) };
    let v = r.data[i];
    let c = r.channels.max(1);
    let (p, channel) = (i / c, i % c);
    let (x, y) = (p % r.width.max(1), p / r.width.max(1));
    let input = input.to_string();
    let value = v.to_f64();
    Err(if !v.is_finite() {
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
    })
}

/// Rounds every value to the nearest multiple of `1/levels` (e.g. `levels = 255` for 8
/// bit), clamping into `[0, 1]` first.
pub fn quantized<T: Real>(r: &Raster<T>, levels: u32) -> Raster<T> {
    let l = levels as f64;
    r.map(|v| T::from_f64((v.to_f64().clamp(0.0, 1.0) * l).round() / l))
}

/// Largest absolute per-value difference of two rasters (`inf` when their shapes differ,
/// NaN when a value is NaN: [`inkgraph_raster::max_abs_diff`]).
pub fn max_abs_diff<T: Real>(a: &Raster<T>, b: &Raster<T>) -> f64 {
    if a.size() != b.size() || a.channels != b.channels {
        return f64::INFINITY;
    }
    inkgraph_raster::max_abs_diff(&a.data, &b.data)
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
/// `out` must have `C` channels (checked by the caller).
pub(crate) fn map_pair_into<T: Real, const C: usize, F>(
    before: &Raster<T>,
    after: &Raster<T>,
    out: &mut Raster<T>,
    f: F,
) where
    F: Fn([T; 3], [T; 3]) -> [T; C] + Sync,
{
    use rayon::prelude::*;
    debug_assert_eq!(out.channels, C);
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

/// Runs `f(canvas_px, layer_px) -> new canvas_px` in place over every pixel in parallel;
/// `layer` must have `C` channels (checked by the caller).
pub(crate) fn apply_layer_in_place<T: Real, const C: usize, F>(
    canvas: &mut Raster<T>,
    layer: &Raster<T>,
    f: F,
) where
    F: Fn([T; 3], &[T]) -> [T; 3] + Sync,
{
    use rayon::prelude::*;
    debug_assert_eq!(layer.channels, C);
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

/// Validates a before/after frame pair: RGB, same size, finite, in `[0, 1]`.
pub(crate) fn check_pair<T: Real>(before: &Raster<T>, after: &Raster<T>) -> Result<()> {
    check_channels(before, "before", RGB)?;
    check_channels(after, "after", RGB)?;
    check_unit(before, "before")?;
    check_unit(after, "after")?;
    check_same_size(after, "after", before, "before")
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
        LayersError::Channels {
            input,
            expected,
            found,
        } => LayersError::Channels {
            input: tag(input),
            expected,
            found,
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
