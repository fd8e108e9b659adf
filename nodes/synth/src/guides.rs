//! Guide builders for guided synthesis.
//!
//! * [`stroke_mask_guide`]: the blurred stroke mask used as a StyLit guide by Expressive 2D rigid
//!   bodies (Dvorožňák et al., SIGGRAPH 2017, Sec. 6 "stroke re-synthesis"): the binary stroke
//!   mask convolved with a Gaussian, so patches near strokes know their distance to the stroke.
//! * [`label_color_guide`]: the segmentation guide G_seg of ToonSynth (Dvorožňák et al. 2018,
//!   Sec. 5): each label gets its own flat colour.

use crate::error::{check_range, SynthError};
use crate::gaussian::gaussian_blur;
use inkgraph_raster::Raster;

/// Blurred stroke mask: channel `channel` of `mask` (1 = stroke) thresholded at 0.5, then
/// Gaussian-blurred with `sigma` pixels ([`gaussian_blur`], clamp-to-edge). Returns 1 channel.
pub fn stroke_mask_guide(mask: &Raster, channel: usize, sigma: f32) -> Result<Raster, SynthError> {
    mask.validate("mask")?;
    if channel >= mask.channels {
        return Err(SynthError::param(
            "channel",
            channel,
            &format!("mask has only {} channels", mask.channels),
        ));
    }
    check_range("sigma", sigma, 0.0, 1.0e4)?;
    let bin = Raster::from_data(
        "mask",
        mask.width,
        mask.height,
        1,
        mask.data
            .chunks_exact(mask.channels)
            .map(|p| if p[channel] >= 0.5 { 1.0 } else { 0.0 })
            .collect(),
    )?;
    gaussian_blur(&bin, sigma)
}

/// The deterministic RGB colour (each in `[0, 1]`) of a label: the PASCAL-VOC-style
/// bit-interleaved palette. Bit `i` of the label goes to channel `i mod 3` at bit `7 − i/3`, so
/// the map is a bijection on labels below 2²⁴ (distinct labels always get distinct 8-bit
/// colours), label 0 is black, and the first 8 labels differ by at least 128 levels in some
/// channel (the first 64 by at least 64).
pub fn label_color(label: u32) -> [f32; 3] {
    let mut rgb = [0u32; 3];
    for i in 0..24 {
        if label >> i & 1 == 1 {
            rgb[i % 3] |= 1 << (7 - i / 3);
        }
    }
    rgb.map(|v| v as f32 / 255.0)
}

/// Segmentation guide: an RGB image where every pixel takes [`label_color`] of its label.
pub fn label_color_guide(
    labels: &[u32],
    width: usize,
    height: usize,
) -> Result<Raster, SynthError> {
    if width == 0 || height == 0 || labels.len() != width * height {
        return Err(SynthError::EmptyImage {
            input: "labels".into(),
            detail: format!("{} labels for a {width}x{height} image", labels.len()),
        });
    }
    let mut out = Raster::new(width, height, 3);
    for (px, &l) in out.data.chunks_exact_mut(3).zip(labels) {
        px.copy_from_slice(&label_color(l));
    }
    Ok(out)
}
