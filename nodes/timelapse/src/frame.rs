//! Frame (frame-major, interleaved RGB: a 3-channel [`Raster`]) and time tile
//! (pixel-major) data layouts.

use inkgraph_raster::Raster;
use rayon::prelude::*;

use crate::error::{Result, TimelapseError};

/// Wraps an interleaved RGB buffer as a frame (a 3-channel [`Raster`] in `[0, 1]`,
/// `data[(y*width + x)*3 + c]`, channel order R, G, B) and checks it; errors name frame 0.
pub fn new_frame(width: usize, height: usize, data: Vec<f32>) -> Result<Raster> {
    let f = Raster {
        width,
        height,
        channels: 3,
        data,
    };
    validate_frame(&f, 0)?;
    Ok(f)
}

/// Checks that `f` is a frame: 3 channels, non-empty size, buffer length and finite
/// values; errors name frame `index`.
pub fn validate_frame(f: &Raster, index: usize) -> Result<()> {
    if f.width == 0 || f.height == 0 {
        return Err(TimelapseError::Empty {
            what: "frame has zero width or height",
        });
    }
    if f.channels != 3 {
        return Err(TimelapseError::Channels {
            frame: index,
            channels: f.channels,
        });
    }
    let expected = f.width * f.height * 3;
    if f.data.len() != expected {
        return Err(TimelapseError::BadBuffer {
            frame: index,
            len: f.data.len(),
            expected,
            width: f.width,
            height: f.height,
        });
    }
    if let Some(i) = f.data.iter().position(|v| !v.is_finite()) {
        return Err(TimelapseError::NonFinite {
            frame: index,
            pixel: i / 3,
        });
    }
    Ok(())
}

/// Checks that frame `f` (number `index`) has the size `(w, h)`.
pub fn check_frame_size(f: &Raster, index: usize, w: usize, h: usize) -> Result<()> {
    if f.width != w || f.height != h {
        return Err(TimelapseError::SizeMismatch {
            frame: index,
            width: f.width,
            height: f.height,
            expected_width: w,
            expected_height: h,
        });
    }
    Ok(())
}

/// Validates a whole in-memory video: non-empty, equal sizes, finite values.
pub fn validate_video(frames: &[Raster]) -> Result<()> {
    let first = frames.first().ok_or(TimelapseError::Empty {
        what: "video has no frames",
    })?;
    for (i, f) in frames.iter().enumerate() {
        check_frame_size(f, i, first.width, first.height)?;
        validate_frame(f, i)?;
    }
    Ok(())
}

/// A pixel-major block of a video: `pixels` pixels × `frames` frames × 3 channels,
/// layout `data[(pixel*frames + frame)*3 + channel]`.
///
/// Temporal kernels (occlusion repair, bilateral filter, L0 smoothing) work on tiles so
/// that a long video never has to be in memory whole: the engine transposes frame-major
/// chunks into tiles of a few thousand pixels over all frames.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeTile {
    /// Row-major index (in the full frame) of each pixel of the tile.
    pub pixel_ids: Vec<usize>,
    /// Number of frames.
    pub frames: usize,
    /// `pixels*frames*3` floats.
    pub data: Vec<f32>,
}

impl TimeTile {
    /// Builds a tile and checks its buffer length.
    pub fn new(pixel_ids: Vec<usize>, frames: usize, data: Vec<f32>) -> Result<Self> {
        let t = TimeTile {
            pixel_ids,
            frames,
            data,
        };
        t.validate()?;
        Ok(t)
    }

    /// Number of pixels.
    pub fn pixels(&self) -> usize {
        self.pixel_ids.len()
    }

    /// Checks buffer length and non-emptiness.
    pub fn validate(&self) -> Result<()> {
        if self.frames == 0 || self.pixel_ids.is_empty() {
            return Err(TimelapseError::Empty {
                what: "time tile has no pixels or no frames",
            });
        }
        let expected = self.pixels() * self.frames * 3;
        if self.data.len() != expected {
            return Err(TimelapseError::BadTile {
                what: format!(
                    "buffer holds {} floats, expected {} ({} pixels x {} frames x 3)",
                    self.data.len(),
                    expected,
                    self.pixels(),
                    self.frames
                ),
            });
        }
        Ok(())
    }

    /// Gathers the pixels `pixel_ids` of all `frames` into a tile (frame-major → pixel-major).
    ///
    /// Checks the frames' sizes and the finiteness of the gathered samples only (not of
    /// the whole video, which would make tiling quadratic). Blocks of 64 pixels are
    /// gathered in parallel, frame by frame, so reads stay sequential within a frame.
    pub fn gather(frames: &[Raster], pixel_ids: &[usize]) -> Result<Self> {
        let first = frames.first().ok_or(TimelapseError::Empty {
            what: "video has no frames",
        })?;
        for (i, f) in frames.iter().enumerate() {
            check_frame_size(f, i, first.width, first.height)?;
            let expected = f.width * f.height * 3;
            if f.data.len() != expected || expected == 0 || f.channels != 3 {
                validate_frame(f, i)?; // reports the empty frame or the bad buffer
            }
        }
        let n = first.pixels();
        if let Some(&p) = pixel_ids.iter().find(|&&p| p >= n) {
            return Err(TimelapseError::BadTile {
                what: format!("pixel id {p} outside the {n}-pixel frame"),
            });
        }
        let t = frames.len();
        const BLOCK: usize = 64;
        let mut data = vec![0.0f32; pixel_ids.len() * t * 3];
        data.par_chunks_mut(BLOCK * t * 3)
            .zip(pixel_ids.par_chunks(BLOCK))
            .for_each(|(out, ids)| {
                for (fi, f) in frames.iter().enumerate() {
                    for (k, &p) in ids.iter().enumerate() {
                        let o = (k * t + fi) * 3;
                        out[o..o + 3].copy_from_slice(&f.data[3 * p..3 * p + 3]);
                    }
                }
            });
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(TimelapseError::NonFinite {
                frame: (i / 3) % t,
                pixel: pixel_ids[i / (3 * t)],
            });
        }
        TimeTile::new(pixel_ids.to_vec(), t, data)
    }

    /// Writes this tile back into frame-major frames (pixel-major → frame-major), frames
    /// in parallel.
    pub fn scatter(&self, frames: &mut [Raster]) -> Result<()> {
        if frames.len() != self.frames {
            return Err(TimelapseError::Inconsistent {
                what: format!(
                    "tile has {} frames, output video {}",
                    self.frames,
                    frames.len()
                ),
            });
        }
        for (fi, f) in frames.iter().enumerate() {
            if let Some(&p) = self.pixel_ids.iter().find(|&&p| 3 * p + 3 > f.data.len()) {
                return Err(TimelapseError::BadTile {
                    what: format!("pixel id {p} outside frame {fi}"),
                });
            }
        }
        frames.par_iter_mut().enumerate().for_each(|(fi, f)| {
            for (k, &p) in self.pixel_ids.iter().enumerate() {
                let o = (k * self.frames + fi) * 3;
                f.data[3 * p..3 * p + 3].copy_from_slice(&self.data[o..o + 3]);
            }
        });
        Ok(())
    }

    /// The `frames*3` samples of tile pixel `k`.
    pub fn series(&self, k: usize) -> &[f32] {
        &self.data[k * self.frames * 3..(k + 1) * self.frames * 3]
    }
}
