//! The whole cleaning pipeline of Tan et al. 2015 §6.1 over an in-memory video, written
//! as the engine would run it: two frame-major streaming passes, pixel-major tiles, then
//! the illumination division. Intended for tests and small videos; the staged APIs are
//! the primary ones.

use rayon::prelude::*;

use crate::bilateral::BilateralParams;
use crate::color_correct::{AdjacentColorCorrector, KeyframeColorCorrector};
use crate::error::{Result, TimelapseError};
use crate::frame::{validate_video, TimeTile};
use crate::illumination::{
    albedo_from_frame, illumination_from_first_frame, AlbedoScale, IlluminationParams,
};
use crate::keyframes::{Keyframe, KeyframeDetector, KeyframeParams, KeyframeSchedule};
use crate::l0::{l0_smooth_tile, L0Factors, L0Params};
use crate::mask::{keyframe_difference_mask, Mask};
use crate::presets::Preset;
use crate::temporal::{
    bilateral_tile, interpolate_tile, repair_occlusions_tile, OcclusionParams, TemporalContext,
};
use inkgraph_raster::Raster;

/// All parameters of the cleaning pipeline (defaults: the paper's).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CleanParams {
    /// Stages 2 and 4: `Auto` scales the keyframe and mask thresholds by the measured
    /// noise and the frame size, with the fixed values as floors ([`crate::noise`]);
    /// `Fixed` uses them as given (the paper). Default value: `Auto`.
    pub thresholds: Thresholds,
    /// Stages 1 and 3: ridge scale τ of the gain fit (`0` = the paper's plain least
    /// squares). Default value: [`crate::GAIN_RIDGE_TAU`] (0.02).
    pub gain_ridge: GainRidge,
    /// Stage 2.
    pub keyframe: KeyframeParams,
    /// Stage 4 mask threshold, Lab8 units. Default value: 8.
    pub mask_lab_threshold: MaskThreshold,
    /// Stage 5.
    pub occlusion: OcclusionParams,
    /// Stage 6.
    pub bilateral: BilateralParams,
    /// Stage 7.
    pub l0: L0Params,
    /// Stage 8.
    pub illumination: IlluminationParams,
    /// Pixels per time tile. Default value: 4096.
    pub tile_pixels: TilePixels,
}

/// How the keyframe and mask thresholds are chosen ([`CleanParams::thresholds`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Thresholds {
    /// Scaled by the measured noise and the frame size, at least the fixed values.
    #[default]
    Auto,
    /// The fixed values (the paper's Table 1).
    Fixed,
}

/// The thresholds a run used ([`CleanOutput::thresholds`], `StreamSummary::thresholds`).
#[derive(Debug, Clone, PartialEq)]
pub struct UsedThresholds {
    /// The measured noise (`None` with [`Thresholds::Fixed`]).
    pub noise: Option<crate::noise::NoiseEstimate>,
    /// Keyframe detection.
    pub keyframe: KeyframeParams,
    /// Mask Lab threshold of each consecutive keyframe pair.
    pub mask_lab: Vec<f32>,
}

impl UsedThresholds {
    /// The keyframe thresholds for a video of `frames` frames of `pixels` pixels;
    /// `frame(t)` reads frame `t` for the noise estimate.
    pub fn keyframes(
        params: &CleanParams,
        frames: usize,
        pixels: usize,
        frame: impl FnMut(usize) -> Result<Raster>,
    ) -> Result<Self> {
        let (noise, keyframe) = match params.thresholds {
            Thresholds::Fixed => (None, params.keyframe),
            Thresholds::Auto if frames < 2 => (None, params.keyframe),
            Thresholds::Auto => {
                let n = crate::noise::estimate_noise(frames, frame)?;
                let a = crate::noise::AutoThresholds::new(n, pixels, params.keyframe);
                (Some(n), a.keyframe)
            }
        };
        Ok(UsedThresholds {
            noise,
            keyframe,
            mask_lab: Vec::new(),
        })
    }

    /// Stage 4's masks between consecutive keyframe images, recording their thresholds.
    pub fn masks(&mut self, params: &CleanParams, key_images: &[Raster]) -> Result<Vec<Mask>> {
        let floor = params.mask_lab_threshold.0;
        key_images
            .windows(2)
            .map(|w| {
                let t = match params.thresholds {
                    Thresholds::Fixed => floor,
                    Thresholds::Auto => crate::noise::mask_threshold(&w[0], &w[1], floor)?,
                };
                self.mask_lab.push(t);
                keyframe_difference_mask(&w[0], &w[1], t)
            })
            .collect()
    }

    /// The "no keyframe" error: the measured noise, the thresholds, what to change.
    pub fn no_keyframes(&self, frames: usize) -> TimelapseError {
        TimelapseError::NoKeyframes {
            frames,
            repeats: self.keyframe.repeats,
            detail: self.describe(),
        }
    }

    /// One line: noise and keyframe thresholds.
    pub fn describe(&self) -> String {
        let k = &self.keyframe;
        let noise = match self.noise {
            Some(n) => format!(
                "measured noise σ = {:.2} Lab8 units per axis of a frame difference ({} pairs), ",
                n.sigma_lab8, n.pairs
            ),
            None => "fixed thresholds, ".to_string(),
        };
        format!(
            "{noise}a frame is still when fewer than {} pixels differ by more than {:.1} Lab8 from the previous one; \
             raise `differing_pixels` or the Lab threshold, or lower `repeats`",
            k.differing_pixels, k.lab_threshold
        )
    }
}

/// Mask Lab threshold newtype with the paper default 8.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaskThreshold(pub f32);
impl Default for MaskThreshold {
    fn default() -> Self {
        MaskThreshold(8.0)
    }
}

/// Gain-ridge newtype with default [`crate::GAIN_RIDGE_TAU`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainRidge(pub f64);
impl Default for GainRidge {
    fn default() -> Self {
        GainRidge(crate::color_correct::GAIN_RIDGE_TAU)
    }
}

/// Tile size newtype with default 4096 pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TilePixels(pub usize);
impl Default for TilePixels {
    fn default() -> Self {
        TilePixels(4096)
    }
}

impl CleanParams {
    /// Paper defaults with a Table 1 preset applied.
    pub fn from_preset(p: &Preset) -> Self {
        CleanParams {
            keyframe: p.keyframe,
            mask_lab_threshold: MaskThreshold(p.mask_lab_threshold),
            occlusion: OcclusionParams {
                std_threshold: p.std_threshold,
                ..Default::default()
            },
            ..Default::default()
        }
    }
}

/// Result of [`clean_video`].
#[derive(Debug, Clone)]
pub struct CleanOutput {
    /// Cleaned frames after stage 7 (camera colours of frame 0, before the division).
    pub cleaned: Vec<Raster>,
    /// Albedo frames after stage 8.
    pub albedo: Vec<Raster>,
    /// Detected keyframes (runs; averages after stage 1, chained by stage 3).
    pub keyframes: Vec<Keyframe>,
    /// Difference masks between consecutive keyframes.
    pub masks: Vec<Mask>,
    /// Samples repaired by stage 5.
    pub repaired_samples: usize,
    /// Reflectance scale ρ of stage 8.
    pub reflectance: f32,
    /// The thresholds used by stages 2 and 4.
    pub thresholds: UsedThresholds,
}

/// Runs stages 1–8 on an in-memory video.
pub fn clean_video(frames: &[Raster], params: &CleanParams) -> Result<CleanOutput> {
    validate_video(frames)?;
    let n = frames.len();
    // Pass 1 (frame-major): stage 1 + stage 2, with the thresholds measured on the
    // input frames.
    let mut used =
        UsedThresholds::keyframes(params, n, frames[0].pixels(), |t| Ok(frames[t].clone()))?;
    let mut cc1 = AdjacentColorCorrector::with_ridge(params.gain_ridge.0)?;
    let mut det = KeyframeDetector::new(used.keyframe)?;
    let mut corrected = Vec::with_capacity(n);
    let mut keyframes = Vec::new();
    for f in frames {
        let c = cc1.push(f)?;
        keyframes.extend(det.push(&c)?);
        corrected.push(c);
    }
    keyframes.extend(det.finish());
    if keyframes.is_empty() {
        return Err(used.no_keyframes(n));
    }
    let schedule = KeyframeSchedule::from_keyframes(&keyframes, n)?;
    // Pass 2 (frame-major): stage 3 against the most recent keyframe.
    // The keyframes are chained (each corrected against the previous one), so the
    // correction accumulates to the colours of frame 0.
    let mut cc2 = KeyframeColorCorrector::with_ridge(params.gain_ridge.0)?;
    let mut current = usize::MAX;
    let mut key_images: Vec<Raster> = Vec::with_capacity(keyframes.len());
    for (t, f) in corrected.iter_mut().enumerate() {
        let k = schedule.latest_keyframe(t);
        if k != current {
            cc2.set_keyframe(keyframes[k].image.clone());
            current = k;
            key_images.extend(cc2.keyframe().cloned());
        }
        *f = cc2.push(f)?;
    }
    for (k, img) in keyframes.iter_mut().zip(&key_images) {
        k.image = img.clone();
    }
    // Stage 4 masks.
    let masks = used.masks(params, &key_images)?;
    let ctx = TemporalContext {
        schedule: &schedule,
        keyframes: &key_images,
        masks: &masks,
    };
    // Pixel-major tiles: stages 4–7.
    let factors = L0Factors::new(n, &params.l0)?;
    let npix = frames[0].pixels();
    let tile_px = params.tile_pixels.0.max(1);
    let mut cleaned: Vec<Raster> = (0..n)
        .map(|_| Raster::filled(frames[0].width, frames[0].height, &[0.0; 3]))
        .collect();
    let mut repaired = 0;
    for start in (0..npix).step_by(tile_px) {
        let ids: Vec<usize> = (start..(start + tile_px).min(npix)).collect();
        let tile = TimeTile::gather(&corrected, &ids)?;
        let mut tile = interpolate_tile(&tile, &ctx)?;
        repaired += repair_occlusions_tile(&mut tile, &ctx, &params.occlusion)?;
        let mut tile = bilateral_tile(&tile, &ctx, &params.bilateral)?;
        l0_smooth_tile(&mut tile, &factors)?;
        tile.scatter(&mut cleaned)?;
    }
    // Stage 8 (two frame-major passes: scale reduction, then division).
    let map = illumination_from_first_frame(&cleaned[0], &params.illumination)?;
    let mut scale = AlbedoScale::new();
    for f in &cleaned {
        scale.push(f, &map)?;
    }
    let rho = scale.reflectance(params.illumination.cap);
    let albedo = cleaned
        .iter()
        .map(|f| albedo_from_frame(f, &map, rho))
        .collect::<Result<Vec<_>>>()?;
    Ok(CleanOutput {
        cleaned,
        albedo,
        keyframes,
        masks,
        repaired_samples: repaired,
        reflectance: rho,
        thresholds: used,
    })
}

/// Naive baseline: per-pixel, per-channel moving temporal median over `window` frames
/// (centred, clipped at the ends), with no colour correction or keyframe logic.
pub fn temporal_median_baseline(frames: &[Raster], window: usize) -> Result<Vec<Raster>> {
    validate_video(frames)?;
    crate::error::check_range("median_window", window as f64, 1.0, 1e6, ">= 1")?;
    let n = frames.len();
    let half = window / 2;
    let (w, h) = (frames[0].width, frames[0].height);
    let len = w * h * 3;
    let mut out: Vec<Raster> = (0..n).map(|_| Raster::filled(w, h, &[0.0; 3])).collect();
    let cols: Vec<Vec<f32>> = (0..len)
        .into_par_iter()
        .map(|i| {
            let series: Vec<f32> = frames.iter().map(|f| f.data[i]).collect();
            (0..n)
                .map(|t| {
                    let mut win: Vec<f32> =
                        series[t.saturating_sub(half)..(t + half + 1).min(n)].to_vec();
                    win.sort_by(f32::total_cmp);
                    let m = win.len();
                    if m % 2 == 1 {
                        win[m / 2]
                    } else {
                        0.5 * (win[m / 2 - 1] + win[m / 2])
                    }
                })
                .collect()
        })
        .collect();
    for (i, col) in cols.iter().enumerate() {
        for (t, &v) in col.iter().enumerate() {
            out[t].data[i] = v;
        }
    }
    Ok(out)
}
