//! Backward warps and triangle rasterization (utility; no paper).
//!
//! Every warp here is a *backward* map: for each output pixel `(x, y)` it asks where to
//! read in the source and samples there ([`inkgraph_raster::sample`], bilinear or bicubic),
//! so the output has no holes. Pixel `(i, j)` has its centre at `(i, j)`.
//!
//! - [`warp_by_map`]: the core, over any `source_from_target` closure (the quadratic
//!   deformation's inverse plugs in here);
//! - [`field`]: dense displacement fields ([`Field`]) and [`warp_by_field`];
//! - [`mesh`]: triangle meshes ([`TriMesh`]), [`rasterize`] with a top-left fill rule, and
//!   [`warp_by_mesh`] with barycentric sampling.
//!
//! **Masks and alpha.** When the source has a mask or an alpha channel, colours are
//! interpolated premultiplied by the coverage `m = mask · alpha` and divided back, so the
//! colour of uncovered pixels never bleeds into the shape; the output alpha channel (and
//! [`Warped::coverage`]) is the interpolated `m`.

pub mod field;
pub mod mesh;

pub use field::{warp_by_field, Field};
pub use mesh::{rasterize, warp_by_mesh, TriMesh, NO_TRIANGLE};

use crate::RegisterError;
use inkgraph_raster::{sample, Filter, Raster};
use rayon::prelude::*;

/// What a warp reads where the source position falls outside the source raster.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Outside {
    /// Replicate the border (coverage as sampled there).
    #[default]
    Clamp,
    /// Zero colour and zero coverage beyond half a pixel outside the raster.
    Transparent,
}

/// Options of every warp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WarpOptions {
    /// Reconstruction filter. Default value: [`Filter::Bilinear`].
    pub filter: Filter,
    /// Index of the source's alpha channel, if it has one. Default value: `None`.
    pub alpha: Option<usize>,
    /// Reads outside the source. Default value: [`Outside::Clamp`].
    pub outside: Outside,
}

/// A warped image and its coverage in `[0, 1]` (1 channel): the interpolated
/// `mask · alpha`, 1 where the source has neither, 0 where nothing maps.
#[derive(Debug, Clone, PartialEq)]
pub struct Warped {
    pub image: Raster,
    pub coverage: Raster,
}

/// Warps `src` into a `width × height` output: output pixel `(x, y)` reads the source at
/// `source_from_target(x, y)`; `None` leaves it uncovered (zero colour, zero coverage).
/// `mask` (1 channel, the size of `src`) restricts the source to its inside.
pub fn warp_by_map<F>(
    src: &Raster,
    mask: Option<&Raster>,
    width: usize,
    height: usize,
    opts: &WarpOptions,
    source_from_target: F,
) -> Result<Warped, RegisterError>
where
    F: Fn(usize, usize) -> Option<[f32; 2]> + Sync,
{
    check_inputs(src, mask, opts)?;
    let weighted = weighted_source(src, mask, opts.alpha);
    let ch = src.channels;
    let mut image = Raster::new(width, height, ch);
    let mut coverage = Raster::new(width, height, 1);
    if width == 0 || height == 0 {
        return Ok(Warped { image, coverage });
    }
    let (sw, sh) = (src.width as f32, src.height as f32);
    image
        .data
        .par_chunks_mut(width * ch)
        .zip(coverage.data.par_chunks_mut(width))
        .enumerate()
        .for_each(|(y, (row, cov))| {
            let mut buf = vec![0.0f32; ch + 1];
            for x in 0..width {
                let Some([sx, sy]) = source_from_target(x, y) else {
                    continue;
                };
                let outside = !(sx >= -0.5 && sy >= -0.5 && sx <= sw - 0.5 && sy <= sh - 0.5);
                if outside && opts.outside == Outside::Transparent {
                    continue;
                }
                let px = &mut row[x * ch..(x + 1) * ch];
                match &weighted {
                    None => {
                        sample(src, opts.filter, sx, sy, px);
                        cov[x] = 1.0;
                    }
                    Some(pm) => {
                        sample(pm, opts.filter, sx, sy, &mut buf);
                        cov[x] = unpremultiply(&buf, opts.alpha, px);
                    }
                }
            }
        });
    Ok(Warped { image, coverage })
}

/// Bilinear sample with the position clamped to the raster, which for bilinear equals
/// [`inkgraph_raster::sample_bilinear`]'s replicated border; no `floor` call (the
/// clamped coordinates are non-negative), for the hot loops (unary costs, morph).
#[inline(always)]
pub(crate) fn sample_clamped(img: &Raster, x: f32, y: f32, out: &mut [f32]) {
    let (w, h, ch) = (img.width, img.height, img.channels);
    let x = x.clamp(0.0, (w - 1) as f32);
    let y = y.clamp(0.0, (h - 1) as f32);
    // Integer positions (the last column and row included) read the stored value exactly.
    let (x0, y0) = (x as usize, y as usize);
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let dx = usize::from(x0 + 1 < w) * ch;
    let dy = usize::from(y0 + 1 < h) * w * ch;
    let o = (y0 * w + x0) * ch;
    let d = &img.data;
    for (k, v) in out.iter_mut().enumerate() {
        let (a, b) = (d[o + k], d[o + dx + k]);
        let (c, e) = (d[o + dy + k], d[o + dy + dx + k]);
        let top = a + (b - a) * fx;
        let bot = c + (e - c) * fx;
        *v = top + (bot - top) * fy;
    }
}

/// [`sample_clamped`] of a one-channel raster (the same arithmetic), returning the value.
#[inline]
pub(crate) fn sample_clamped1(img: &Raster, x: f32, y: f32) -> f32 {
    let (w, h) = (img.width, img.height);
    let x = x.clamp(0.0, (w - 1) as f32);
    let y = y.clamp(0.0, (h - 1) as f32);
    let (x0, y0) = (x as usize, y as usize);
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let dx = usize::from(x0 + 1 < w);
    let dy = usize::from(y0 + 1 < h) * w;
    let o = y0 * w + x0;
    let d = &img.data;
    let (a, b) = (d[o], d[o + dx]);
    let (c, e) = (d[o + dy], d[o + dy + dx]);
    let top = a + (b - a) * fx;
    let bot = c + (e - c) * fx;
    top + (bot - top) * fy
}

fn check_inputs(
    src: &Raster,
    mask: Option<&Raster>,
    opts: &WarpOptions,
) -> Result<(), RegisterError> {
    src.validate("image")?;
    if let Some(m) = mask {
        m.validate("mask")?;
        src.check_same_size("image", m, "mask")?;
        if m.channels != 1 {
            return Err(RegisterError::Param {
                param: "mask".into(),
                detail: format!("a mask has 1 channel, this one has {}", m.channels),
            });
        }
    }
    if let Some(a) = opts.alpha {
        if a >= src.channels {
            return Err(RegisterError::Param {
                param: "alpha".into(),
                detail: format!("channel {a} does not exist (image has {})", src.channels),
            });
        }
    }
    Ok(())
}

/// The source premultiplied by `m = mask · alpha`, with `m` appended as a last channel;
/// `None` when there is neither mask nor alpha.
fn weighted_source(src: &Raster, mask: Option<&Raster>, alpha: Option<usize>) -> Option<Raster> {
    if mask.is_none() && alpha.is_none() {
        return None;
    }
    let ch = src.channels;
    let mut pm = Raster::new(src.width, src.height, ch + 1);
    for (p, (dst, s)) in pm
        .data
        .chunks_exact_mut(ch + 1)
        .zip(src.data.chunks_exact(ch))
        .enumerate()
    {
        let mut m = mask.map_or(1.0, |mk| mk.data[p]).clamp(0.0, 1.0);
        if let Some(a) = alpha {
            m *= s[a].clamp(0.0, 1.0);
        }
        for (k, (d, v)) in dst.iter_mut().zip(s).enumerate() {
            *d = if Some(k) == alpha { m } else { v * m };
        }
        dst[ch] = m;
    }
    Some(pm)
}

/// Divides the premultiplied sample `buf` (coverage last) into `px`; returns the coverage.
fn unpremultiply(buf: &[f32], alpha: Option<usize>, px: &mut [f32]) -> f32 {
    let m = buf[px.len()].clamp(0.0, 1.0);
    for (k, o) in px.iter_mut().enumerate() {
        *o = if Some(k) == alpha {
            m
        } else if m > 1e-6 {
            buf[k] / m
        } else {
            0.0
        };
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alpha_keeps_transparent_colour_out() {
        // Left half opaque red, right half transparent with a garbage green colour.
        let src = Raster::from_fn(8, 4, 4, |x, _, p| {
            if x < 4 {
                p.copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
            } else {
                p.copy_from_slice(&[0.0, 1.0, 0.0, 0.0]);
            }
        });
        let opts = WarpOptions {
            alpha: Some(3),
            ..Default::default()
        };
        let w = warp_by_map(&src, None, 1, 1, &opts, |_, _| Some([3.5, 1.0])).unwrap();
        assert_eq!(w.image.pixel(0, 0)[..3], [1.0, 0.0, 0.0]);
        assert!((w.image.get(0, 0, 3) - 0.5).abs() < 1e-6);
        assert!((w.coverage.data[0] - 0.5).abs() < 1e-6);
        // Without alpha handling the colours mix.
        let plain = warp_by_map(&src, None, 1, 1, &WarpOptions::default(), |_, _| {
            Some([3.5, 1.0])
        })
        .unwrap();
        assert!((plain.image.get(0, 0, 1) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn mask_restricts_the_source_like_alpha() {
        let src = Raster::from_fn(6, 3, 1, |x, _, p| p[0] = if x < 3 { 0.2 } else { 0.9 });
        let mask = Raster::from_fn(6, 3, 1, |x, _, p| p[0] = if x < 3 { 1.0 } else { 0.0 });
        let w = warp_by_map(&src, Some(&mask), 1, 1, &WarpOptions::default(), |_, _| {
            Some([2.25, 1.0])
        })
        .unwrap();
        assert!((w.image.data[0] - 0.2).abs() < 1e-6);
        assert!((w.coverage.data[0] - 0.75).abs() < 1e-6);
    }

    #[test]
    fn outside_transparent_leaves_zero_coverage() {
        let src = Raster::filled(4, 4, &[0.7]);
        let opts = WarpOptions {
            outside: Outside::Transparent,
            ..Default::default()
        };
        let w = warp_by_map(&src, None, 2, 1, &opts, |x, _| {
            Some(if x == 0 { [-3.0, 1.0] } else { [1.0, 1.0] })
        })
        .unwrap();
        assert_eq!(w.image.data, vec![0.0, 0.7]);
        assert_eq!(w.coverage.data, vec![0.0, 1.0]);
        let clamp = warp_by_map(&src, None, 1, 1, &WarpOptions::default(), |_, _| {
            Some([-3.0, 1.0])
        })
        .unwrap();
        assert_eq!(clamp.image.data, vec![0.7]);
    }

    #[test]
    fn bad_inputs_name_the_argument() {
        let src = Raster::filled(4, 4, &[0.7]);
        let small = Raster::filled(3, 4, &[1.0]);
        let e = warp_by_map(&src, Some(&small), 1, 1, &WarpOptions::default(), |_, _| {
            None
        })
        .unwrap_err();
        assert!(e.to_string().contains("mask"), "{e}");
        let opts = WarpOptions {
            alpha: Some(1),
            ..Default::default()
        };
        let e = warp_by_map(&src, None, 1, 1, &opts, |_, _| None).unwrap_err();
        assert!(e.to_string().starts_with("alpha:"), "{e}");
    }
}
