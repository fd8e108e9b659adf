//! Pixel-major temporal stages of Tan et al. 2015 §6.1 on a [`TimeTile`]:
//! stage 4 (keyframe interpolation outside the difference masks), stage 5 (occlusion
//! repair inside them), stage 6 (adaptive bilateral filter inside them); stage 7 (L0) is
//! [`crate::l0::l0_smooth_tile`].
//!
//! Time is split by the keyframe runs `[s_k, e_k]`. Run frames take the keyframe image
//! `K_k`; frames before the first run take `K_0`, after the last run `K_last`. Gap
//! frames `e_k < t < s_{k+1}` take, outside mask `k`, the linear interpolation
//! `K_k + (t − e_k)/(s_{k+1} − e_k) · (K_{k+1} − K_k)`, and inside mask `k` the observed
//! (colour-corrected) value, which stages 5 and 6 then clean using the segment
//! `s_k ..= e_{k+1}` (run frames are fixed and serve as stable context).

use rayon::prelude::*;

use crate::bilateral::{adaptive_bilateral, BilateralParams};
use crate::error::{check_range, Result, TimelapseError};
use crate::frame::{check_frame_size, TimeTile};
use crate::keyframes::KeyframeSchedule;
use crate::lab::lab8_from_rgb;
use crate::mask::Mask;
use crate::occlusion::{
    repair_unstable, repair_unstable_both_ways, unstable_samples, RepairFill, StdWindow,
};
use inkgraph_raster::Raster;

/// What the temporal stages need to know about the whole video.
#[derive(Debug, Clone, Copy)]
pub struct TemporalContext<'a> {
    /// Keyframe runs.
    pub schedule: &'a KeyframeSchedule,
    /// Keyframe images, one per run.
    pub keyframes: &'a [Raster],
    /// Difference mask between keyframe `k` and `k+1`, one per gap.
    pub masks: &'a [Mask],
}

impl TemporalContext<'_> {
    /// Checks counts and sizes against each other and against `tile`.
    pub fn validate(&self, tile: &TimeTile) -> Result<()> {
        tile.validate()?;
        let k = self.schedule.runs.len();
        if self.keyframes.len() != k {
            return Err(TimelapseError::Inconsistent {
                what: format!(
                    "{} keyframe images for {} keyframe runs",
                    self.keyframes.len(),
                    k
                ),
            });
        }
        if self.masks.len() + 1 != k {
            return Err(TimelapseError::Inconsistent {
                what: format!(
                    "{} difference masks for {} keyframes (need {})",
                    self.masks.len(),
                    k,
                    k - 1
                ),
            });
        }
        if tile.frames != self.schedule.frames {
            return Err(TimelapseError::Inconsistent {
                what: format!(
                    "tile has {} frames, schedule {}",
                    tile.frames, self.schedule.frames
                ),
            });
        }
        let (w, h) = (self.keyframes[0].width, self.keyframes[0].height);
        for (i, f) in self.keyframes.iter().enumerate() {
            check_frame_size(f, i, w, h)?;
        }
        for (i, m) in self.masks.iter().enumerate() {
            if m.width != w || m.height != h {
                return Err(TimelapseError::Inconsistent {
                    what: format!("mask {i} is {}x{}, keyframes {w}x{h}", m.width, m.height),
                });
            }
        }
        if let Some(&p) = tile.pixel_ids.iter().find(|&&p| p >= w * h) {
            return Err(TimelapseError::BadTile {
                what: format!("pixel id {p} outside the {w}x{h} frame"),
            });
        }
        Ok(())
    }

    /// Masked gaps of pixel `p`: `(segment, gap)` frame ranges.
    fn masked_gaps(
        &self,
        p: usize,
    ) -> impl Iterator<Item = (std::ops::Range<usize>, std::ops::Range<usize>)> + '_ {
        let runs = &self.schedule.runs;
        (0..self.masks.len())
            .filter(move |&g| self.masks[g].data[p])
            .map(move |g| (runs[g].0..runs[g + 1].1 + 1, runs[g].1 + 1..runs[g + 1].0))
    }
}

/// Parameters of the occlusion stage (stage 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OcclusionParams {
    /// Moving-std window (odd). Default value: 7. Range 1..=255.
    pub std_window: usize,
    /// Std threshold, mean per-channel Lab8 std. Default value: 1.0 (paper range 0.5–1.5). Range [0, 100].
    pub std_threshold: f32,
    /// Median history length m. Default value: 9. Range 1..=255.
    pub median_len: usize,
    /// Window placement of the moving std. Default value: `EitherSide`.
    pub window: StdWindow,
    /// How unstable samples are filled. Default value: `PastAndFuture`.
    pub fill: RepairFill,
    /// Lab8 distance under which two colours count as the same paint (`PastAndFuture`
    /// fill). Default value: 8 (the mask threshold). Range [0, 255].
    pub match_lab: f32,
}

impl Default for OcclusionParams {
    fn default() -> Self {
        OcclusionParams {
            std_window: 7,
            std_threshold: 1.0,
            median_len: 9,
            window: StdWindow::EitherSide,
            fill: RepairFill::PastAndFuture,
            match_lab: 8.0,
        }
    }
}

impl OcclusionParams {
    /// Checks the ranges; errors name the parameter.
    pub fn validate(&self) -> Result<()> {
        check_range(
            "std_window",
            self.std_window as f64,
            1.0,
            255.0,
            "odd, 1..=255",
        )?;
        if self.std_window % 2 != 1 {
            return Err(TimelapseError::ParamOutOfRange {
                param: "std_window",
                value: self.std_window as f64,
                range: "odd, 1..=255",
            });
        }
        check_range(
            "std_threshold",
            self.std_threshold as f64,
            0.0,
            100.0,
            "[0, 100] Lab8 units",
        )?;
        check_range("median_len", self.median_len as f64, 1.0, 255.0, "1..=255")?;
        check_range(
            "match_lab",
            self.match_lab as f64,
            0.0,
            255.0,
            "[0, 255] Lab8 units",
        )
    }
}

fn to_rgb3(s: &[f32]) -> Vec<[f32; 3]> {
    s.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// Stage 4: builds the tile of keyframe / interpolated / observed values (module doc).
pub fn interpolate_tile(observed: &TimeTile, ctx: &TemporalContext) -> Result<TimeTile> {
    ctx.validate(observed)?;
    let n = observed.frames;
    let runs = &ctx.schedule.runs;
    let mut out = observed.clone();
    out.data
        .par_chunks_mut(n * 3)
        .zip(observed.pixel_ids.par_iter())
        .for_each(|(s, &p)| {
            let key = |k: usize| ctx.keyframes[k].px::<3>(p);
            for t in 0..n {
                // the first run ending at or after t (runs are sorted and disjoint)
                let v = match runs.partition_point(|&(_, e)| e < t) {
                    k if k == runs.len() => key(runs.len() - 1),
                    k if t >= runs[k].0 || k == 0 => key(k),
                    k => {
                        let g = k - 1;
                        if ctx.masks[g].data[p] {
                            continue; // keep the observed value
                        }
                        let (e, s1) = (runs[g].1, runs[k].0);
                        let u = (t - e) as f32 / (s1 - e) as f32;
                        let (a, b) = (key(g), key(k));
                        [
                            a[0] + u * (b[0] - a[0]),
                            a[1] + u * (b[1] - a[1]),
                            a[2] + u * (b[2] - a[2]),
                        ]
                    }
                };
                s[3 * t..3 * t + 3].copy_from_slice(&v);
            }
        });
    Ok(out)
}

/// Stage 5: occlusion detection and repair in the masked gaps, in place. Returns the
/// number of repaired samples.
pub fn repair_occlusions_tile(
    tile: &mut TimeTile,
    ctx: &TemporalContext,
    params: &OcclusionParams,
) -> Result<usize> {
    params.validate()?;
    ctx.validate(tile)?;
    let n = tile.frames;
    let counts: Vec<usize> = tile
        .data
        .par_chunks_mut(n * 3)
        .zip(tile.pixel_ids.par_iter())
        .map(|(s, &p)| {
            let mut repaired = 0;
            for (seg, gap) in ctx.masked_gaps(p) {
                let mut vals = to_rgb3(&s[3 * seg.start..3 * seg.end]);
                let lab: Vec<[f32; 3]> = vals.iter().map(|&v| lab8_from_rgb(v)).collect();
                let unstable =
                    unstable_samples(&lab, params.std_window, params.std_threshold, params.window);
                let fixed: Vec<bool> = (seg.clone()).map(|t| !gap.contains(&t)).collect();
                repaired += match params.fill {
                    RepairFill::Past => {
                        repair_unstable(&mut vals, &unstable, &fixed, params.median_len)
                    }
                    RepairFill::PastAndFuture => repair_unstable_both_ways(
                        &mut vals,
                        &lab,
                        &unstable,
                        &fixed,
                        params.median_len,
                        params.match_lab,
                    ),
                };
                for (t, v) in gap.clone().zip(&vals[gap.start - seg.start..]) {
                    s[3 * t..3 * t + 3].copy_from_slice(v);
                }
            }
            repaired
        })
        .collect();
    Ok(counts.into_iter().sum())
}

/// Stage 6: adaptive bilateral filter along time in the masked gaps.
pub fn bilateral_tile(
    tile: &TimeTile,
    ctx: &TemporalContext,
    params: &BilateralParams,
) -> Result<TimeTile> {
    params.validate()?;
    ctx.validate(tile)?;
    let n = tile.frames;
    let mut out = tile.clone();
    out.data
        .par_chunks_mut(n * 3)
        .zip(tile.data.par_chunks(n * 3))
        .zip(tile.pixel_ids.par_iter())
        .for_each(|((o, s), &p)| {
            let src = to_rgb3(s);
            let mut dst = src.clone();
            for (seg, gap) in ctx.masked_gaps(p) {
                adaptive_bilateral(&src, &mut dst, seg, gap.clone(), params);
                for t in gap {
                    o[3 * t..3 * t + 3].copy_from_slice(&dst[t]);
                }
            }
        });
    Ok(out)
}
