//! Noise-adaptive thresholds for keyframe detection and difference masks (ours: Tan et al.
//! 2015 §6.1, Table 1, gives fixed Lab8 thresholds, 10 / 50 px for keyframes and 8 for
//! masks, tuned per video by hand).
//!
//! **Noise estimate.** The camera noise is measured on consecutive-frame differences: per
//! sampled pair, the lower quartile over all pixels of the Lab8 distance `d`. Paint and
//! hands change a minority of the pixels of a pair (the quartile stays the noise's while
//! up to 3/4 of the pixels change). For Gaussian noise of per-axis σ in the *difference*
//! (σ = √2 × the frame noise), `d` follows a χ distribution with 3 degrees of freedom,
//! whose lower quartile is `1.10115 σ`; so `σ̂ = median_pairs(quartile_pixels(d)) / 1.10115`
//! ([`NoiseEstimate::sigma_lab8`]).
//!
//! **Thresholds** ([`AutoThresholds`]). Keyframes: `lab = max(floor, K_LAB · σ̂)`,
//! `differing_pixels = max(floor, ⌈PIXEL_SHARE · N⌉)` (`N` pixels: the paper's 50 px is about
//! 2·10⁻⁴ of its ~500×500 frames). Masks compare two keyframe averages after a 3×3 blur,
//! whose noise is measured the same way on the pair itself ([`mask_threshold`]):
//! `max(floor, K_MASK · σ̂_pair)`. The floors are the fixed (paper) values, so a clean video
//! gets exactly the paper's thresholds. The constants were chosen on generated videos of
//! seeds 101–103 (`examples/keyframe_noise.rs`); tests use other seeds.

use rayon::prelude::*;

use crate::error::{Result, TimelapseError};
use crate::frame::{check_frame_size, validate_frame};
use crate::keyframes::KeyframeParams;
use crate::lab::{lab8_distance, lab8_from_rgb, lab8_image_from_rgb};
use crate::mask::gaussian3_blur;
use inkgraph_raster::Raster;

/// Lower quartile of the χ distribution with 3 degrees of freedom (unit σ per axis).
pub const CHI3_QUARTILE: f64 = 1.101_151;
/// Keyframe Lab threshold in units of σ̂ ([`AutoThresholds`]).
pub const K_LAB: f64 = 6.0;
/// Keyframe differing-pixel count as a share of the frame ([`AutoThresholds`]).
pub const PIXEL_SHARE: f64 = 2e-4;
/// Mask Lab threshold in units of the keyframe pair's σ̂ ([`mask_threshold`]).
pub const K_MASK: f64 = 6.0;
/// Consecutive pairs measured for the estimate: the first ones of the video (so a
/// streamed video is read once, in order).
pub const NOISE_PAIRS: usize = 32;

/// The measured camera noise of a video.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseEstimate {
    /// σ̂ per Lab8 axis of a consecutive-frame difference (OpenCV 8-bit Lab units).
    pub sigma_lab8: f64,
    /// Frame pairs measured.
    pub pairs: usize,
}

/// Lower quartile of the per-pixel Lab8 distances between two Lab8 images (same layout).
pub fn quartile_lab_distance(a_lab: &[f32], b_lab: &[f32]) -> f64 {
    let mut d: Vec<f32> = a_lab
        .par_chunks(3)
        .zip(b_lab.par_chunks(3))
        .map(|(x, y)| lab8_distance([x[0], x[1], x[2]], [y[0], y[1], y[2]]))
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    let m = d.len() / 4;
    let (_, v, _) = d.select_nth_unstable_by(m, f32::total_cmp);
    *v as f64
}

/// The frame indices `t` of the pairs `(t, t + 1)` measured in a video of `frames` frames:
/// the first [`NOISE_PAIRS`] (fewer in a shorter video).
pub fn sampled_pairs(frames: usize) -> Vec<usize> {
    (0..frames.saturating_sub(1).min(NOISE_PAIRS)).collect()
}

/// Estimates the noise (module docs) from the pairs `(t, t + 1)` for `t` in
/// [`sampled_pairs`]; `frame(t)` returns frame `t`, called for `t = 0, 1, ...` in order,
/// once each. Needs at least 2 frames.
pub fn estimate_noise(
    frames: usize,
    mut frame: impl FnMut(usize) -> Result<Raster>,
) -> Result<NoiseEstimate> {
    let ts = sampled_pairs(frames);
    if ts.is_empty() {
        return Err(TimelapseError::Empty {
            what: "noise estimate needs at least 2 frames",
        });
    }
    let mut quartiles = Vec::with_capacity(ts.len());
    let first = frame(0)?;
    validate_frame(&first, 0)?;
    let mut prev = lab8_image_from_rgb(&first.data);
    for &t in &ts {
        let b = frame(t + 1)?;
        validate_frame(&b, t + 1)?;
        check_frame_size(&b, t + 1, first.width, first.height)?;
        let lab = lab8_image_from_rgb(&b.data);
        quartiles.push(quartile_lab_distance(&prev, &lab));
        prev = lab;
    }
    quartiles.sort_by(f64::total_cmp);
    let m = quartiles[(quartiles.len() - 1) / 2];
    Ok(NoiseEstimate {
        sigma_lab8: m / CHI3_QUARTILE,
        pairs: quartiles.len(),
    })
}

/// The keyframe thresholds used on a video (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutoThresholds {
    /// The noise they were scaled from.
    pub noise: NoiseEstimate,
    /// The keyframe parameters: `repeats` as given, Lab and pixel count scaled.
    pub keyframe: KeyframeParams,
}

impl AutoThresholds {
    /// Scales `fixed` (the floors) by the noise and the frame size `pixels`.
    pub fn new(noise: NoiseEstimate, pixels: usize, fixed: KeyframeParams) -> Self {
        let lab = (K_LAB * noise.sigma_lab8).max(fixed.lab_threshold as f64);
        let px = ((PIXEL_SHARE * pixels as f64).ceil() as usize).max(fixed.differing_pixels);
        AutoThresholds {
            noise,
            keyframe: KeyframeParams {
                lab_threshold: lab.min(442.0) as f32,
                differing_pixels: px,
                repeats: fixed.repeats,
            },
        }
    }
}

/// The σ̂ of two keyframes' difference after the masks' 3×3 blur (module docs).
pub fn keyframe_pair_noise(a: &Raster, b: &Raster) -> Result<f64> {
    validate_frame(a, 0)?;
    validate_frame(b, 1)?;
    check_frame_size(b, 1, a.width, a.height)?;
    let lab = |f: &Raster| -> Vec<f32> {
        let blurred = gaussian3_blur(f);
        (0..f.pixels())
            .into_par_iter()
            .flat_map_iter(|p| lab8_from_rgb(blurred.px::<3>(p)))
            .collect()
    };
    Ok(quartile_lab_distance(&lab(a), &lab(b)) / CHI3_QUARTILE)
}

/// The mask threshold for keyframes `a`, `b`: `max(floor, K_MASK · σ̂_pair)`.
pub fn mask_threshold(a: &Raster, b: &Raster, floor: f32) -> Result<f32> {
    Ok((K_MASK * keyframe_pair_noise(a, b)?)
        .max(floor as f64)
        .min(442.0) as f32)
}
