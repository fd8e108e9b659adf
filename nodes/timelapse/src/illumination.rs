//! Illumination division (Tan et al. 2015 §6.1 "illumination"; formula as in the
//! authors' implementation).
//!
//! * `M(p) = max_c median_{55×55}(F0_c)(p)`: per-channel spatial median of the first
//!   (clean, blank-canvas) frame, window 55, border replicate, on 8-bit quantised values
//!   (as OpenCV `medianBlur`), then the maximum over channels; `M` is floored at 1/255.
//! * `ρ = min(cap, 1 / max_{t,p,c} F_t,c(p)/M(p))`: the reflectance of the brightest
//!   sample over the whole video is normalised to 1, and ρ is capped at `cap` = 0.7
//!   (the authors used 0.66 for "rose").
//! * `albedo_t,c(p) = clamp(ρ · F_t,c(p) / M(p), 0, 1)`.

use rayon::prelude::*;

use crate::error::{check_range, Result, TimelapseError};
use crate::frame::{check_frame_size, validate_frame};
use inkgraph_raster::{median_filter_u8, Raster};

/// Parameters of the illumination division.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IlluminationParams {
    /// Median window (odd). Default value: 55. Range 1..=1023, odd.
    pub window: usize,
    /// Cap of the reflectance scale ρ. Default value: 0.7. Range (0, 1].
    pub cap: f32,
}

impl Default for IlluminationParams {
    fn default() -> Self {
        IlluminationParams {
            window: 55,
            cap: 0.7,
        }
    }
}

impl IlluminationParams {
    /// Checks the ranges; errors name the parameter.
    pub fn validate(&self) -> Result<()> {
        check_range(
            "illumination_window",
            self.window as f64,
            1.0,
            1023.0,
            "odd, 1..=1023",
        )?;
        if self.window % 2 != 1 {
            return Err(TimelapseError::ParamOutOfRange {
                param: "illumination_window",
                value: self.window as f64,
                range: "odd, 1..=1023",
            });
        }
        check_range("illumination_cap", self.cap as f64, 1e-6, 1.0, "(0, 1]")
    }
}

/// Per-pixel illumination `M(p)` (single channel, `[1/255, 1]`).
#[derive(Debug, Clone, PartialEq)]
pub struct IlluminationMap {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major values.
    pub data: Vec<f32>,
}

/// `M(p)` from the first frame (see the module doc).
pub fn illumination_from_first_frame(
    first: &Raster,
    params: &IlluminationParams,
) -> Result<IlluminationMap> {
    params.validate()?;
    validate_frame(first, 0)?;
    let (w, h) = (first.width, first.height);
    let mut m = vec![0.0f32; w * h];
    for c in 0..3 {
        let ch: Vec<u8> = (0..w * h)
            .map(|p| (first.data[3 * p + c].clamp(0.0, 1.0) * 255.0).round() as u8)
            .collect();
        let med = median_filter_u8(&ch, w, h, params.window / 2);
        for (mv, &v) in m.iter_mut().zip(&med) {
            *mv = mv.max(v as f32 / 255.0);
        }
    }
    for v in &mut m {
        *v = v.max(1.0 / 255.0);
    }
    Ok(IlluminationMap {
        width: w,
        height: h,
        data: m,
    })
}

/// Streaming accumulator of `max F/M` over all frames, giving ρ.
#[derive(Debug, Clone)]
pub struct AlbedoScale {
    max_ratio: f32,
    index: usize,
}

impl AlbedoScale {
    /// An empty accumulator.
    pub fn new() -> Self {
        AlbedoScale {
            max_ratio: 0.0,
            index: 0,
        }
    }

    /// Feeds one frame.
    pub fn push(&mut self, frame: &Raster, map: &IlluminationMap) -> Result<()> {
        validate_frame(frame, self.index)?;
        check_frame_size(frame, self.index, map.width, map.height)?;
        let mx = frame
            .data
            .par_chunks(3 * 4096)
            .zip(map.data.par_chunks(4096))
            .map(|(f, m)| {
                f.chunks_exact(3).zip(m).fold(0.0f32, |a, (px, &mv)| {
                    a.max(px[0].max(px[1]).max(px[2]) / mv)
                })
            })
            .collect::<Vec<_>>()
            .into_iter()
            .fold(0.0f32, f32::max);
        self.max_ratio = self.max_ratio.max(mx);
        self.index += 1;
        Ok(())
    }

    /// Feeds the per-pixel maxima over time of `max_c F` (`max_rgb[p]`, one value per
    /// pixel) instead of the frames: gives the same ρ as pushing every frame, since
    /// dividing by `M(p) > 0` is monotonic and max is exact (used by the streamed
    /// pipeline, which sees the cleaned video tile by tile).
    pub fn push_pixel_max(&mut self, max_rgb: &[f32], map: &IlluminationMap) -> Result<()> {
        if max_rgb.len() != map.data.len() {
            return Err(TimelapseError::Inconsistent {
                what: format!(
                    "{} per-pixel maxima for a {}x{} illumination map",
                    max_rgb.len(),
                    map.width,
                    map.height
                ),
            });
        }
        let mx = max_rgb
            .par_chunks(4096)
            .zip(map.data.par_chunks(4096))
            .map(|(f, m)| f.iter().zip(m).fold(0.0f32, |a, (&v, &mv)| a.max(v / mv)))
            .collect::<Vec<_>>()
            .into_iter()
            .fold(0.0f32, f32::max);
        self.max_ratio = self.max_ratio.max(mx);
        Ok(())
    }

    /// `ρ = min(cap, 1/max F/M)` (just `cap` when nothing brighter than 0 was seen).
    pub fn reflectance(&self, cap: f32) -> f32 {
        if self.max_ratio > 0.0 {
            cap.min(1.0 / self.max_ratio)
        } else {
            cap
        }
    }
}

impl Default for AlbedoScale {
    fn default() -> Self {
        Self::new()
    }
}

/// `albedo = clamp(ρ F / M, 0, 1)` for one frame.
pub fn albedo_from_frame(
    frame: &Raster,
    map: &IlluminationMap,
    reflectance: f32,
) -> Result<Raster> {
    validate_frame(frame, 0)?;
    check_frame_size(frame, 0, map.width, map.height)?;
    let mut out = frame.clone();
    out.data
        .par_chunks_mut(3 * 4096)
        .zip(map.data.par_chunks(4096))
        .for_each(|(f, m)| {
            for (px, &mv) in f.chunks_exact_mut(3).zip(m) {
                for v in px.iter_mut() {
                    *v = (reflectance * *v / mv).clamp(0.0, 1.0);
                }
            }
        });
    Ok(out)
}
