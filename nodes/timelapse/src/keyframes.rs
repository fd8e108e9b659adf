//! Keyframe detection (Tan et al. 2015, §6.1 "keyframe detection").
//!
//! Frame `i` is *still* when fewer than `differing_pixels` pixels differ from frame
//! `i−1` by more than `lab_threshold` (Lab8 Euclidean distance, OpenCV 8-bit units).
//! A maximal run of consecutive frames `s..=e` in which every frame after `s` is still
//! and which holds at least `repeats` frames gives one keyframe: the per-pixel average
//! of frames `s..=e`.

use rayon::prelude::*;

use crate::error::{check_range, Result, TimelapseError};
use crate::frame::{check_frame_size, validate_frame};
use crate::lab::{lab8_distance, lab8_image_from_rgb};
use inkgraph_raster::Raster;

/// Parameters of keyframe detection (paper defaults: 10, 50, 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyframeParams {
    /// Lab8 distance above which a pixel counts as differing. Default value: 10. Range (0, 442].
    pub lab_threshold: f32,
    /// A frame is still when *fewer* than this many pixels differ. Default value: 50. Range ≥ 1.
    pub differing_pixels: usize,
    /// Minimum number of frames in a still run. Default value: 4. Range ≥ 2.
    pub repeats: usize,
}

impl Default for KeyframeParams {
    fn default() -> Self {
        KeyframeParams {
            lab_threshold: 10.0,
            differing_pixels: 50,
            repeats: 4,
        }
    }
}

impl KeyframeParams {
    /// Checks the ranges; errors name the parameter.
    pub fn validate(&self) -> Result<()> {
        check_range(
            "lab_threshold",
            self.lab_threshold as f64,
            1e-6,
            442.0,
            "(0, 442] Lab8 units",
        )?;
        check_range(
            "differing_pixels",
            self.differing_pixels as f64,
            1.0,
            f64::MAX,
            ">= 1",
        )?;
        check_range(
            "repeats",
            self.repeats as f64,
            2.0,
            f64::MAX,
            ">= 2 (a run of frames)",
        )?;
        Ok(())
    }
}

/// A detected keyframe: the average of the still run `start..=end`.
#[derive(Debug, Clone, PartialEq)]
pub struct Keyframe {
    /// First frame of the still run.
    pub start: usize,
    /// Last frame of the still run (inclusive).
    pub end: usize,
    /// Per-pixel average of the run.
    pub image: Raster,
}

/// Counts pixels whose Lab8 distance between two Lab8 images exceeds `threshold`.
pub fn count_differing(a_lab: &[f32], b_lab: &[f32], threshold: f32) -> usize {
    a_lab
        .par_chunks(3 * 4096)
        .zip(b_lab.par_chunks(3 * 4096))
        .map(|(a, b)| {
            a.chunks_exact(3)
                .zip(b.chunks_exact(3))
                .filter(|(x, y)| lab8_distance([x[0], x[1], x[2]], [y[0], y[1], y[2]]) > threshold)
                .count()
        })
        .collect::<Vec<_>>()
        .into_iter()
        .sum()
}

/// Streaming keyframe detector. Holds the previous frame (RGB and Lab) and the running
/// sum of the current still run: O(1) frames.
#[derive(Debug)]
pub struct KeyframeDetector {
    params: KeyframeParams,
    prev: Option<(Raster, Vec<f32>)>,
    run_start: usize,
    run_len: usize,
    sum: Vec<f64>,
    index: usize,
}

impl KeyframeDetector {
    /// A detector with validated parameters.
    pub fn new(params: KeyframeParams) -> Result<Self> {
        params.validate()?;
        Ok(KeyframeDetector {
            params,
            prev: None,
            run_start: 0,
            run_len: 0,
            sum: Vec::new(),
            index: 0,
        })
    }

    /// Feeds the next frame (in order). Returns a keyframe when this frame ends a long
    /// enough still run.
    pub fn push(&mut self, frame: &Raster) -> Result<Option<Keyframe>> {
        validate_frame(frame, self.index)?;
        let lab = lab8_image_from_rgb(&frame.data);
        self.push_checked(frame, lab)
    }

    /// [`KeyframeDetector::push`] with the frame's Lab8 image already converted
    /// ([`lab8_image_from_rgb`]), so the conversions of many frames can run in parallel.
    pub fn push_with_lab(&mut self, frame: &Raster, lab: Vec<f32>) -> Result<Option<Keyframe>> {
        validate_frame(frame, self.index)?;
        self.push_checked(frame, lab)
    }

    /// The detector step for a validated frame and its Lab8 image.
    fn push_checked(&mut self, frame: &Raster, lab: Vec<f32>) -> Result<Option<Keyframe>> {
        let i = self.index;
        if lab.len() != frame.data.len() {
            return Err(TimelapseError::Inconsistent {
                what: format!(
                    "frame {i}: Lab image has {} values, the frame {}",
                    lab.len(),
                    frame.data.len()
                ),
            });
        }
        let mut emitted = None;
        if let Some((prev, prev_lab)) = &self.prev {
            check_frame_size(frame, i, prev.width, prev.height)?;
            let still = count_differing(prev_lab, &lab, self.params.lab_threshold)
                < self.params.differing_pixels;
            if still {
                if self.run_len == 0 {
                    self.run_start = i - 1;
                    self.run_len = 1;
                    self.sum = prev.data.iter().map(|&v| v as f64).collect();
                }
                self.run_len += 1;
                for (s, &v) in self.sum.iter_mut().zip(&frame.data) {
                    *s += v as f64;
                }
            } else {
                emitted = self.close_run(prev.width, prev.height);
            }
        }
        self.prev = Some((frame.clone(), lab));
        self.index += 1;
        Ok(emitted)
    }

    /// Ends the stream; returns the pending run's keyframe if long enough.
    pub fn finish(mut self) -> Option<Keyframe> {
        let (w, h) = self.prev.as_ref().map(|(f, _)| (f.width, f.height))?;
        self.close_run(w, h)
    }

    fn close_run(&mut self, width: usize, height: usize) -> Option<Keyframe> {
        let len = self.run_len;
        self.run_len = 0;
        if len >= self.params.repeats {
            let inv = 1.0 / len as f64;
            let data = self.sum.iter().map(|&s| (s * inv) as f32).collect();
            Some(Keyframe {
                start: self.run_start,
                end: self.run_start + len - 1,
                image: Raster {
                    channels: 3,
                    width,
                    height,
                    data,
                },
            })
        } else {
            None
        }
    }
}

/// Runs [`KeyframeDetector`] over an in-memory video.
pub fn detect_keyframes(frames: &[Raster], params: KeyframeParams) -> Result<Vec<Keyframe>> {
    let mut det = KeyframeDetector::new(params)?;
    let mut out = Vec::new();
    for f in frames {
        out.extend(det.push(f)?);
    }
    out.extend(det.finish());
    Ok(out)
}

/// The keyframe runs of a video, with lookups used by the later stages.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyframeSchedule {
    /// `(start, end)` inclusive runs, increasing, non-overlapping.
    pub runs: Vec<(usize, usize)>,
    /// Number of frames of the video.
    pub frames: usize,
}

impl KeyframeSchedule {
    /// Checks the runs are sorted, disjoint and inside the video.
    pub fn new(runs: Vec<(usize, usize)>, frames: usize) -> Result<Self> {
        if runs.is_empty() {
            return Err(TimelapseError::NoKeyframes {
                frames,
                repeats: 0,
                detail: "the keyframe schedule is empty".into(),
            });
        }
        for (k, &(s, e)) in runs.iter().enumerate() {
            if s > e || e >= frames {
                return Err(TimelapseError::Inconsistent {
                    what: format!("keyframe {k}: run {s}..={e} invalid for {frames} frames"),
                });
            }
            if k > 0 && s <= runs[k - 1].1 {
                return Err(TimelapseError::Inconsistent {
                    what: format!("keyframe {k}: run {s}..={e} overlaps the previous run"),
                });
            }
        }
        Ok(KeyframeSchedule { runs, frames })
    }

    /// Schedule of detected keyframes.
    pub fn from_keyframes(keys: &[Keyframe], frames: usize) -> Result<Self> {
        Self::new(keys.iter().map(|k| (k.start, k.end)).collect(), frames)
    }

    /// Index of the most recent keyframe at frame `t`: the last whose run starts at or
    /// before `t` (keyframe 0 before the first run).
    pub fn latest_keyframe(&self, t: usize) -> usize {
        self.runs
            .partition_point(|&(s, _)| s <= t)
            .saturating_sub(1)
    }
}
