//! An on-disk `f32` video in chunk-pixel-major order, for the streaming pipeline.
//!
//! The file is a sequence of *chunks* of `chunk_frames` consecutive frames (the last may
//! be shorter); inside a chunk the samples are pixel-major,
//! `[pixel][frame in chunk][channel]`. So
//! - a whole chunk of frames is one contiguous range (frame-major passes read and write
//!   chunk by chunk), and
//! - the series of a range of pixels over one chunk is one contiguous range too: a time
//!   tile of `P` pixels over the whole video is `chunks` reads of `P × chunk_frames × 3`
//!   samples (the pixel-major passes read and write tile by tile, in place).
//!
//! Samples are stored exactly (`f32`, little endian), so a stage that reads back what an
//! earlier stage wrote sees the same bits as in memory. Reads and writes are positional
//! (`pread`/`pwrite`), so threads may read one tile while another writes another.

use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::{Result, TimelapseError};
use crate::frame::check_frame_size;
use inkgraph_raster::Raster;

/// A chunk-pixel-major `f32` RGB video file (see the module doc).
#[derive(Debug)]
pub struct BlockFile {
    file: File,
    path: PathBuf,
    width: usize,
    height: usize,
    frames: usize,
    chunk_frames: usize,
    removed: bool,
}

impl Drop for BlockFile {
    /// Removes the scratch file if [`BlockFile::remove`] did not (an error or a panic
    /// in a caller's sink must not leave gigabytes behind).
    fn drop(&mut self) {
        if !self.removed {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

fn io_err(path: &Path, what: &str, e: std::io::Error) -> TimelapseError {
    TimelapseError::Io {
        path: path.display().to_string(),
        message: format!("{what}: {e}"),
    }
}

/// Pixels per parallel work item of the chunk transposes.
const PIXEL_BLOCK: usize = 512;

/// The bytes of `v` as stored (little endian).
#[cfg(target_endian = "little")]
fn with_bytes<R>(v: &[f32], f: impl FnOnce(&[u8]) -> R) -> R {
    // SAFETY: f32 has no padding and every byte pattern is a valid u8; the view has
    // the same lifetime and length in bytes as `v`, and on little-endian targets it is
    // exactly the stored encoding.
    f(unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<u8>(), std::mem::size_of_val(v)) })
}

#[cfg(not(target_endian = "little"))]
fn with_bytes<R>(v: &[f32], f: impl FnOnce(&[u8]) -> R) -> R {
    let b: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    f(&b)
}

/// Fills `v` from its stored bytes via `read`.
#[cfg(target_endian = "little")]
fn fill_from_bytes<R>(v: &mut [f32], read: impl FnOnce(&mut [u8]) -> R) -> R {
    // SAFETY: as in `with_bytes`; any bytes written through the view form valid f32s.
    read(unsafe {
        std::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<u8>(), std::mem::size_of_val(v))
    })
}

#[cfg(not(target_endian = "little"))]
fn fill_from_bytes<R>(v: &mut [f32], read: impl FnOnce(&mut [u8]) -> R) -> R {
    let mut b = vec![0u8; v.len() * 4];
    let r = read(&mut b);
    for (d, c) in v.iter_mut().zip(b.chunks_exact(4)) {
        *d = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
    }
    r
}

impl BlockFile {
    /// Creates `path` (which must not exist) for `frames` frames of `width`×`height`, in chunks of
    /// `chunk_frames` frames.
    pub fn create(
        path: &Path,
        width: usize,
        height: usize,
        frames: usize,
        chunk_frames: usize,
    ) -> Result<Self> {
        crate::error::check_range("chunk_frames", chunk_frames as f64, 1.0, 1e6, ">= 1")?;
        if width == 0 || height == 0 || frames == 0 {
            return Err(TimelapseError::Empty {
                what: "streamed video has no pixels or no frames",
            });
        }
        // `create_new`: never clobber a file that is there (another run's scratch).
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|e| io_err(path, "create", e))?;
        let bytes = (width * height * frames * 3 * 4) as u64;
        file.set_len(bytes)
            .map_err(|e| io_err(path, "reserve space", e))?;
        Ok(BlockFile {
            file,
            path: path.to_path_buf(),
            width,
            height,
            frames,
            chunk_frames,
            removed: false,
        })
    }

    /// Number of chunks.
    pub fn chunks(&self) -> usize {
        self.frames.div_ceil(self.chunk_frames)
    }

    /// Frames of chunk `c`: `start..end`.
    pub fn chunk_range(&self, c: usize) -> std::ops::Range<usize> {
        let s = c * self.chunk_frames;
        s..(s + self.chunk_frames).min(self.frames)
    }

    fn pixels(&self) -> usize {
        self.width * self.height
    }

    /// Byte offset of sample `(pixel p, channel 0)` at the start of chunk `c`'s block of
    /// pixel `p`.
    fn offset(&self, c: usize, p: usize) -> u64 {
        let r = self.chunk_range(c);
        ((r.start * self.pixels() + p * r.len()) * 3 * 4) as u64
    }

    fn read_at(&self, off: u64, buf: &mut [u8]) -> Result<()> {
        positional::read_exact_at(&self.file, buf, off).map_err(|e| io_err(&self.path, "read", e))
    }

    fn write_at(&self, off: u64, buf: &[u8]) -> Result<()> {
        positional::write_all_at(&self.file, buf, off).map_err(|e| io_err(&self.path, "write", e))
    }

    /// Writes the frames of chunk `c` (exactly `chunk_range(c).len()` frames).
    pub fn write_chunk(&self, c: usize, frames: &[Raster]) -> Result<()> {
        let r = self.chunk_range(c);
        if frames.len() != r.len() {
            return Err(TimelapseError::Inconsistent {
                what: format!("chunk {c} holds {} frames, {} given", r.len(), frames.len()),
            });
        }
        for (i, f) in frames.iter().enumerate() {
            check_frame_size(f, r.start + i, self.width, self.height)?;
        }
        let fc = r.len();
        let mut pm = vec![0.0f32; self.pixels() * fc * 3];
        pm.par_chunks_mut(PIXEL_BLOCK * fc * 3)
            .enumerate()
            .for_each(|(b, out)| {
                let p0 = b * PIXEL_BLOCK;
                for (i, f) in frames.iter().enumerate() {
                    for (k, o) in out.chunks_exact_mut(fc * 3).enumerate() {
                        let p = p0 + k;
                        o[i * 3..i * 3 + 3].copy_from_slice(&f.data[3 * p..3 * p + 3]);
                    }
                }
            });
        with_bytes(&pm, |b| self.write_at(self.offset(c, 0), b))
    }

    /// Reads the frames of chunk `c`.
    pub fn read_chunk(&self, c: usize) -> Result<Vec<Raster>> {
        let r = self.chunk_range(c);
        let fc = r.len();
        let mut pm = vec![0.0f32; self.pixels() * fc * 3];
        fill_from_bytes(&mut pm, |b| self.read_at(self.offset(c, 0), b))?;
        let mut out: Vec<Raster> = (0..fc)
            .map(|_| Raster {
                channels: 3,
                width: self.width,
                height: self.height,
                data: vec![0.0; self.pixels() * 3],
            })
            .collect();
        // Blocks of pixels in parallel; block b holds that block of every frame.
        let mut blocks: Vec<Vec<&mut [f32]>> = Vec::new();
        for f in out.iter_mut() {
            for (b, part) in f.data.chunks_mut(PIXEL_BLOCK * 3).enumerate() {
                if blocks.len() <= b {
                    blocks.push(Vec::with_capacity(fc));
                }
                blocks[b].push(part);
            }
        }
        blocks
            .into_par_iter()
            .zip(pm.par_chunks(PIXEL_BLOCK * fc * 3))
            .for_each(|(mut parts, src)| {
                for (i, part) in parts.iter_mut().enumerate() {
                    for (px, s) in part.chunks_exact_mut(3).zip(src.chunks_exact(fc * 3)) {
                        px.copy_from_slice(&s[i * 3..i * 3 + 3]);
                    }
                }
            });
        Ok(out)
    }

    fn check_pixels(&self, pixels: &std::ops::Range<usize>) -> Result<()> {
        if pixels.start >= pixels.end || pixels.end > self.pixels() {
            return Err(TimelapseError::BadTile {
                what: format!(
                    "pixel range {}..{} outside the {}-pixel frame",
                    pixels.start,
                    pixels.end,
                    self.pixels()
                ),
            });
        }
        Ok(())
    }

    /// Reads pixels `pixels` over all frames, pixel-major:
    /// `[(pixel − start)·frames + frame]·3 + channel` (the [`crate::TimeTile`] layout).
    pub fn read_series(&self, pixels: std::ops::Range<usize>) -> Result<Vec<f32>> {
        self.check_pixels(&pixels)?;
        let (np, n) = (pixels.len(), self.frames);
        let mut out = vec![0.0f32; np * n * 3];
        let mut block = Vec::new();
        for c in 0..self.chunks() {
            let r = self.chunk_range(c);
            let fc = r.len();
            block.resize(np * fc * 3, 0.0);
            fill_from_bytes(&mut block, |b| {
                self.read_at(self.offset(c, pixels.start), b)
            })?;
            for k in 0..np {
                let o = (k * n + r.start) * 3;
                out[o..o + fc * 3].copy_from_slice(&block[k * fc * 3..(k + 1) * fc * 3]);
            }
        }
        Ok(out)
    }

    /// Writes pixels `pixels` over all frames (layout of [`BlockFile::read_series`]).
    pub fn write_series(&self, pixels: std::ops::Range<usize>, data: &[f32]) -> Result<()> {
        self.check_pixels(&pixels)?;
        let (np, n) = (pixels.len(), self.frames);
        if data.len() != np * n * 3 {
            return Err(TimelapseError::BadTile {
                what: format!(
                    "series buffer holds {} floats, expected {} ({np} pixels x {n} frames x 3)",
                    data.len(),
                    np * n * 3
                ),
            });
        }
        let mut block = Vec::new();
        for c in 0..self.chunks() {
            let r = self.chunk_range(c);
            let fc = r.len();
            block.clear();
            for k in 0..np {
                let o = (k * n + r.start) * 3;
                block.extend_from_slice(&data[o..o + fc * 3]);
            }
            with_bytes(&block, |b| self.write_at(self.offset(c, pixels.start), b))?;
        }
        Ok(())
    }

    /// Removes the file.
    pub fn remove(mut self) -> Result<()> {
        self.removed = true;
        std::fs::remove_file(&self.path).map_err(|e| io_err(&self.path, "remove", e))
    }
}

/// Positional file I/O: the cursor is never shared between threads.
#[cfg(unix)]
mod positional {
    use std::fs::File;
    use std::os::unix::fs::FileExt;

    pub(super) fn read_exact_at(f: &File, buf: &mut [u8], off: u64) -> std::io::Result<()> {
        f.read_exact_at(buf, off)
    }

    pub(super) fn write_all_at(f: &File, buf: &[u8], off: u64) -> std::io::Result<()> {
        f.write_all_at(buf, off)
    }
}

/// Positional file I/O: the cursor is never shared between threads.
#[cfg(windows)]
mod positional {
    use std::fs::File;
    use std::os::windows::fs::FileExt;

    pub(super) fn read_exact_at(f: &File, mut buf: &mut [u8], mut off: u64) -> std::io::Result<()> {
        while !buf.is_empty() {
            match f.seek_read(buf, off)? {
                0 => return Err(std::io::ErrorKind::UnexpectedEof.into()),
                n => {
                    buf = &mut buf[n..];
                    off += n as u64;
                }
            }
        }
        Ok(())
    }

    pub(super) fn write_all_at(f: &File, mut buf: &[u8], mut off: u64) -> std::io::Result<()> {
        while !buf.is_empty() {
            match f.seek_write(buf, off)? {
                0 => return Err(std::io::ErrorKind::WriteZero.into()),
                n => {
                    buf = &buf[n..];
                    off += n as u64;
                }
            }
        }
        Ok(())
    }
}
