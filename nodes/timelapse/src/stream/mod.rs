//! The whole cleaning pipeline of Tan et al. 2015 §6.1 (stages 1–8) *streamed* over a
//! video of any length: memory holds a chunk of frames or one time tile (plus the
//! keyframe images and masks), never the video. It runs the same kernels in the same
//! order as [`crate::clean_video`] and gives the same bits (checked by a test).
//!
//! Passes, over one scratch [`BlockFile`] (`f32`, chunk-pixel-major, written in place):
//! 1. frame-major: read the source, stage 1 (adjacent colour correction) and stage 2
//!    (keyframe detection); write the corrected chunks;
//! 2. frame-major: stage 3's gains (correction against the latest chained keyframe) of
//!    every frame, fitted in parallel (nothing is written back); then the stage-4 masks
//!    from the chained keyframes;
//! 3. pixel-major: per time tile (all frames of `tile_pixels` pixels), stage 3's gains
//!    applied as the tile is read, then stages 4–7 (interpolation, occlusion repair,
//!    bilateral, L0 over the whole video) block by block of [`BLOCK_PIXELS`] pixels
//!    (each block's series stay in cache through the four stages), written back in
//!    place, with the per-pixel maximum over time for stage 8's scale; one thread reads
//!    the next tile and one writes the last while the pool cleans the current one;
//! 4. frame-major: stage 8 (illumination from cleaned frame 0, reflectance ρ, albedo),
//!    handing every cleaned and albedo frame to the caller's sink in order.
//!
//! Passes 1, 2 and 4 are pipelined by chunk: the sequential part of one chunk (stage 1's
//! chain, the sink) runs while the pool works on the neighbouring chunk. Every kernel
//! sees the same inputs in the same order as in [`crate::clean_video`], so the bits do
//! not depend on the pipelining or the thread count.
//!
//! Stage 8's ρ = min(cap, 1 / max_{t,p} maxc F/M(p)) is taken from the per-pixel maxima
//! over time: division by a positive M(p) is monotonic in IEEE arithmetic and max is
//! exact, so `max_p (max_t x)/M(p)` equals the frame-by-frame `max_{t,p} x/M(p)` of
//! [`crate::AlbedoScale`].

pub mod blocks;

use std::path::PathBuf;

use std::sync::mpsc::sync_channel;

use rayon::prelude::*;

use crate::color_correct::{
    keyframe_gains, AdjacentColorCorrector, ChannelGains, KeyframeColorCorrector,
};
use crate::error::{Result, TimelapseError};
use crate::frame::{check_frame_size, validate_frame, TimeTile};
use crate::illumination::{albedo_from_frame, illumination_from_first_frame, AlbedoScale};
use crate::keyframes::{Keyframe, KeyframeDetector, KeyframeSchedule};
use crate::l0::{l0_smooth_tile, L0Factors};
use crate::lab::lab8_image_from_rgb;
use crate::mask::Mask;
use crate::pipeline::{CleanParams, UsedThresholds};
use crate::temporal::{bilateral_tile, interpolate_tile, repair_occlusions_tile, TemporalContext};
use inkgraph_raster::Raster;

/// Pixels cleaned together through stages 4–7 in pass 3 (a multiple of every L0 lane
/// count, so the L0 blocks are full).
pub const BLOCK_PIXELS: usize = 8;

pub use blocks::BlockFile;

/// Where and how the streamed pipeline keeps its intermediate video.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamOptions {
    /// Scratch file for the intermediate `f32` video (`frames × pixels × 12` bytes;
    /// removed at the end). Default value: `inkgraph-clean-<pid>.f32` in the system
    /// temporary folder.
    pub scratch: PathBuf,
    /// Frames per chunk of the scratch file. Default value: 32.
    pub chunk_frames: usize,
}

impl Default for StreamOptions {
    fn default() -> Self {
        StreamOptions {
            scratch: std::env::temp_dir()
                .join(format!("inkgraph-clean-{}.f32", std::process::id())),
            chunk_frames: 32,
        }
    }
}

/// The pass a [`Progress`] report is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pass {
    /// Pass 1: stages 1 and 2 (units: frames).
    ColourKeyframes,
    /// Pass 2: stage 3 (units: frames).
    KeyframeCorrection,
    /// Pass 3: stages 4–7 (units: pixels).
    Temporal,
    /// Pass 4: stage 8 and the sink (units: frames).
    Albedo,
}

/// Progress of one pass: `done` of `total` units (each pass reports `done = 0` when it
/// starts).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// The pass.
    pub pass: Pass,
    /// Units done so far.
    pub done: usize,
    /// Units of the pass.
    pub total: usize,
}

/// What [`clean_streaming`] returns besides the frames handed to the sink.
#[derive(Debug, Clone)]
pub struct StreamSummary {
    /// Detected keyframes (runs; images chained by stage 3), as in [`crate::CleanOutput`].
    pub keyframes: Vec<Keyframe>,
    /// Difference masks between consecutive keyframes.
    pub masks: Vec<Mask>,
    /// Samples repaired by stage 5.
    pub repaired_samples: usize,
    /// Reflectance scale ρ of stage 8.
    pub reflectance: f32,
    /// The thresholds used by stages 2 and 4 (measured on the source frames).
    pub thresholds: UsedThresholds,
}

/// Runs `produce(0..n)` and `consume(i, item)` for every item in order, overlapping
/// `produce(i + 1)` with `consume(i)` on the pool. The first error (of the earlier item
/// when both fail) stops the loop.
fn pipelined<T: Send>(
    n: usize,
    mut produce: impl FnMut(usize) -> Result<T> + Send,
    mut consume: impl FnMut(usize, T) -> Result<()> + Send,
    mut after: impl FnMut(usize),
) -> Result<()> {
    let mut prev: Option<(usize, T)> = None;
    for i in 0..=n {
        let (next, done) = rayon::join(
            || {
                if i < n {
                    produce(i).map(Some)
                } else {
                    Ok(None)
                }
            },
            || match prev.take() {
                Some((j, item)) => consume(j, item).map(|_| Some(j)),
                None => Ok(None),
            },
        );
        if let Some(j) = done? {
            after(j);
        }
        prev = next?.map(|item| (i, item));
    }
    Ok(())
}

/// Applies stage 3's per-frame gains to a time tile's series as read (pixel-major,
/// `frames` samples per pixel): [`ChannelGains::apply`], as [`crate::apply_channel_gains`].
fn apply_frame_gains(data: &mut [f32], frames: usize, gains: &[ChannelGains]) {
    data.par_chunks_mut(frames * 3).for_each(|series| {
        for (px, g) in series.chunks_exact_mut(3).zip(gains) {
            g.apply(px);
        }
    });
}

/// Stages 4–7 of one block of pixels (`data`: their series, pixel-major), in place.
/// Returns the samples repaired by stage 5.
fn clean_block(
    data: &mut [f32],
    pixel_ids: &[usize],
    frames: usize,
    ctx: &TemporalContext,
    params: &CleanParams,
    factors: &L0Factors,
) -> Result<usize> {
    let tile = TimeTile::new(pixel_ids.to_vec(), frames, data.to_vec())?;
    let mut tile = interpolate_tile(&tile, ctx)?;
    let repaired = repair_occlusions_tile(&mut tile, ctx, &params.occlusion)?;
    let mut tile = bilateral_tile(&tile, ctx, &params.bilateral)?;
    l0_smooth_tile(&mut tile, factors)?;
    data.copy_from_slice(&tile.data);
    Ok(repaired)
}

/// Runs stages 1–8 on `frames` frames pulled from `source(t)` (in order, once each),
/// handing `sink(t, cleaned, albedo)` every output frame in order. See the module doc.
/// Errors name the frame (source frames are checked for size and finiteness) or the
/// scratch file.
pub fn clean_streaming(
    frames: usize,
    mut source: impl FnMut(usize) -> Result<Raster> + Send,
    params: &CleanParams,
    opts: &StreamOptions,
    mut sink: impl FnMut(usize, &Raster, &Raster) -> Result<()> + Send,
    mut progress: impl FnMut(Progress),
) -> Result<StreamSummary> {
    if frames == 0 {
        return Err(TimelapseError::Empty {
            what: "video has no frames",
        });
    }
    // Validate every parameter before the long first pass.
    params.occlusion.validate()?;
    params.bilateral.validate()?;
    let factors = L0Factors::new(frames, &params.l0)?;
    params.illumination.validate()?;
    let tau = params.gain_ridge.0;
    crate::error::check_range("gain_ridge", tau, 0.0, 1.0, "[0, 1]")?;
    params.keyframe.validate()?;

    // Pass 1: stages 1 + 2, with the thresholds measured on sampled source frames.
    let first = source(0)?;
    validate_frame(&first, 0)?;
    let (w, h) = (first.width, first.height);
    // The first frames (the noise estimate's) are read once and kept for pass 1.
    let mut head = std::collections::VecDeque::from([first]);
    let mut used = UsedThresholds::keyframes(params, frames, w * h, |t| {
        while head.len() <= t {
            head.push_back(source(head.len())?);
        }
        Ok(head[t].clone())
    })?;
    let mut det = KeyframeDetector::new(used.keyframe)?;
    let file = BlockFile::create(&opts.scratch, w, h, frames, opts.chunk_frames)?;
    let result = (|| {
        let mut cc1 = AdjacentColorCorrector::with_ridge(params.gain_ridge.0)?;
        let mut keyframes = Vec::new();
        progress(Progress {
            pass: Pass::ColourKeyframes,
            done: 0,
            total: frames,
        });
        pipelined(
            file.chunks(),
            // stage 1: a chain, frame after frame
            |c| {
                let mut chunk = Vec::with_capacity(opts.chunk_frames);
                for t in file.chunk_range(c) {
                    let f = match head.pop_front() {
                        Some(f) => f,
                        None => source(t)?,
                    };
                    check_frame_size(&f, t, w, h)?;
                    chunk.push(cc1.push(&f)?);
                }
                Ok(chunk)
            },
            // stage 2: the Lab images of a chunk in parallel, then the detector in order
            |c, chunk: Vec<Raster>| {
                let labs: Vec<Vec<f32>> = chunk
                    .par_iter()
                    .map(|f| lab8_image_from_rgb(&f.data))
                    .collect();
                for (f, lab) in chunk.iter().zip(labs) {
                    keyframes.extend(det.push_with_lab(f, lab)?);
                }
                file.write_chunk(c, &chunk)
            },
            |c| {
                progress(Progress {
                    pass: Pass::ColourKeyframes,
                    done: file.chunk_range(c).end,
                    total: frames,
                })
            },
        )?;
        keyframes.extend(det.finish());
        if keyframes.is_empty() {
            return Err(used.no_keyframes(frames));
        }
        let schedule = KeyframeSchedule::from_keyframes(&keyframes, frames)?;

        // Pass 2: stage 3's gains against the latest (chained) keyframe.
        progress(Progress {
            pass: Pass::KeyframeCorrection,
            done: 0,
            total: frames,
        });
        let mut cc2 = KeyframeColorCorrector::with_ridge(params.gain_ridge.0)?;
        let mut key_images: Vec<Raster> = Vec::with_capacity(keyframes.len());
        let mut gains3: Vec<ChannelGains> = Vec::with_capacity(frames);
        pipelined(
            file.chunks(),
            |c| file.read_chunk(c),
            |c, fs: Vec<Raster>| {
                let r = file.chunk_range(c);
                // The chain: every keyframe is the latest one at its run's start, so
                // they are met in order and `key_images[k]` is keyframe k.
                let ks: Vec<usize> = r.clone().map(|t| schedule.latest_keyframe(t)).collect();
                for &k in &ks {
                    while key_images.len() <= k {
                        // Taken, not cloned: the chained image replaces it after pass 3,
                        // so each keyframe image is held once.
                        let raw = std::mem::replace(
                            &mut keyframes[key_images.len()].image,
                            Raster {
                                channels: 3,
                                width: 0,
                                height: 0,
                                data: Vec::new(),
                            },
                        );
                        cc2.set_keyframe(raw);
                        key_images.extend(cc2.keyframe().cloned());
                    }
                }
                let g = fs
                    .par_iter()
                    .zip(ks.par_iter())
                    .enumerate()
                    .map(|(i, (f, &k))| keyframe_gains(&key_images[k], f, r.start + i, tau))
                    .collect::<Result<Vec<_>>>()?;
                gains3.extend(g);
                Ok(())
            },
            |c| {
                progress(Progress {
                    pass: Pass::KeyframeCorrection,
                    done: file.chunk_range(c).end,
                    total: frames,
                })
            },
        )?;
        // (the stage-4 masks count towards pass 3)
        progress(Progress {
            pass: Pass::Temporal,
            done: 0,
            total: w * h,
        });
        let masks = used.masks(params, &key_images)?;
        let ctx = TemporalContext {
            schedule: &schedule,
            keyframes: &key_images,
            masks: &masks,
        };

        // Pass 3: stages 4–7 per time tile, in place; per-pixel maxima for stage 8.
        let npix = w * h;
        let tile_px = params.tile_pixels.0.max(1);
        let tiles: Vec<std::ops::Range<usize>> = (0..npix)
            .step_by(tile_px)
            .map(|s| s..(s + tile_px).min(npix))
            .collect();
        let mut pixel_max = vec![f32::NEG_INFINITY; npix];
        let mut repaired = 0;
        std::thread::scope(|scope| -> Result<()> {
            let (to_clean, from_reader) = sync_channel::<Result<Vec<f32>>>(1);
            let (to_writer, from_cleaner) = sync_channel::<(std::ops::Range<usize>, Vec<f32>)>(1);
            let (file, gains3, tiles) = (&file, &gains3, &tiles);
            scope.spawn(move || {
                for range in tiles {
                    let tile = file.read_series(range.clone()).map(|mut data| {
                        apply_frame_gains(&mut data, frames, gains3);
                        data
                    });
                    let failed = tile.is_err();
                    if to_clean.send(tile).is_err() || failed {
                        break; // the cleaner stopped, or this error ends the pass
                    }
                }
            });
            let writer = scope.spawn(move || -> Result<()> {
                for (range, data) in from_cleaner {
                    file.write_series(range, &data)?;
                }
                Ok(())
            });
            let cleaned = (|| -> Result<()> {
                for range in tiles {
                    let mut data =
                        from_reader
                            .recv()
                            .map_err(|_| TimelapseError::Inconsistent {
                                what: "scratch reader stopped early".into(),
                            })??;
                    let ids: Vec<usize> = range.clone().collect();
                    let counts = data
                        .par_chunks_mut(BLOCK_PIXELS * frames * 3)
                        .zip(ids.par_chunks(BLOCK_PIXELS))
                        .zip(pixel_max[range.clone()].par_chunks_mut(BLOCK_PIXELS))
                        .map(|((block, bids), bmax)| {
                            let n = clean_block(block, bids, frames, &ctx, params, &factors)?;
                            for (m, series) in bmax.iter_mut().zip(block.chunks_exact(frames * 3)) {
                                for px in series.chunks_exact(3) {
                                    *m = m.max(px[0].max(px[1]).max(px[2]));
                                }
                            }
                            Ok(n)
                        })
                        .collect::<Result<Vec<usize>>>()?;
                    repaired += counts.into_iter().sum::<usize>();
                    if to_writer.send((range.clone(), data)).is_err() {
                        break; // the writer failed: its error is reported below
                    }
                    progress(Progress {
                        pass: Pass::Temporal,
                        done: range.end,
                        total: npix,
                    });
                }
                Ok(())
            })();
            drop(to_writer);
            drop(from_reader);
            let written = writer.join().expect("scratch writer panicked");
            cleaned.and(written)
        })?;
        for (k, img) in keyframes.iter_mut().zip(key_images) {
            k.image = img;
        }

        // Pass 4: stage 8.
        progress(Progress {
            pass: Pass::Albedo,
            done: 0,
            total: frames,
        });
        let first_clean = file.read_chunk(0)?.swap_remove(0);
        let map = illumination_from_first_frame(&first_clean, &params.illumination)?;
        drop(first_clean);
        let mut scale = AlbedoScale::new();
        scale.push_pixel_max(&pixel_max, &map)?;
        let rho = scale.reflectance(params.illumination.cap);
        pipelined(
            file.chunks(),
            |c| {
                let fs = file.read_chunk(c)?;
                fs.into_par_iter()
                    .map(|f| albedo_from_frame(&f, &map, rho).map(|a| (f, a)))
                    .collect::<Result<Vec<_>>>()
            },
            |c, pairs: Vec<(Raster, Raster)>| {
                for (t, (f, a)) in file.chunk_range(c).zip(&pairs) {
                    sink(t, f, a)?;
                }
                Ok(())
            },
            |c| {
                progress(Progress {
                    pass: Pass::Albedo,
                    done: file.chunk_range(c).end,
                    total: frames,
                })
            },
        )?;
        Ok(StreamSummary {
            keyframes,
            masks,
            repaired_samples: repaired,
            reflectance: rho,
            thresholds: used,
        })
    })();
    let removed = file.remove();
    let summary = result?;
    removed?;
    Ok(summary)
}
