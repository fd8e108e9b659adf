//! Inter-keyframe difference masks (Tan et al. 2015, §6.1): pixels whose Lab8 colour
//! differs by more than `mask_lab_threshold` (8) between two consecutive keyframes,
//! followed by a 3×3 morphological closing. Following the authors' implementation, both
//! keyframes are first blurred with a 3×3 Gaussian (σ = 1, reflect-101 border) to keep
//! sensor noise out of the mask.

use rayon::prelude::*;

use crate::error::{check_range, Result};
use crate::frame::{check_frame_size, validate_frame};
use crate::lab::{lab8_distance, lab8_from_rgb};
use inkgraph_raster::Raster;

/// A binary mask over the pixels of a frame (`true` = changed between keyframes).
#[derive(Debug, Clone, PartialEq)]
pub struct Mask {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major values.
    pub data: Vec<bool>,
}

impl Mask {
    /// Number of `true` pixels.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&b| b).count()
    }
}

/// 3×3 Gaussian blur (σ = 1, OpenCV reflect-101 border) of an RGB frame.
pub fn gaussian3_blur(frame: &Raster) -> Raster {
    let (w, h) = (frame.width, frame.height);
    let e = (-0.5f32).exp();
    let k = [
        e / (1.0 + 2.0 * e),
        1.0 / (1.0 + 2.0 * e),
        e / (1.0 + 2.0 * e),
    ];
    let refl = |i: isize, n: usize| -> usize {
        if n == 1 {
            0
        } else if i < 0 {
            (-i) as usize
        } else if i as usize >= n {
            2 * n - 2 - i as usize
        } else {
            i as usize
        }
    };
    let mut tmp = vec![0.0f32; w * h * 3];
    tmp.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            for c in 0..3 {
                let mut s = 0.0;
                for (d, kk) in k.iter().enumerate() {
                    let xx = refl(x as isize + d as isize - 1, w);
                    s += kk * frame.data[(y * w + xx) * 3 + c];
                }
                row[x * 3 + c] = s;
            }
        }
    });
    let mut out = vec![0.0f32; w * h * 3];
    out.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            for c in 0..3 {
                let mut s = 0.0;
                for (d, kk) in k.iter().enumerate() {
                    let yy = refl(y as isize + d as isize - 1, h);
                    s += kk * tmp[(yy * w + x) * 3 + c];
                }
                row[x * 3 + c] = s;
            }
        }
    });
    Raster {
        channels: 3,
        width: w,
        height: h,
        data: out,
    }
}

/// 3×3 morphological closing (dilation then erosion; pixels outside the image are ignored).
pub fn close3x3(mask: &Mask) -> Mask {
    let (w, h) = (mask.width, mask.height);
    let morph = |src: &[bool], dilate: bool| -> Vec<bool> {
        let mut out = vec![false; w * h];
        out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, o) in row.iter_mut().enumerate() {
                let mut acc = !dilate;
                for yy in y.saturating_sub(1)..(y + 2).min(h) {
                    for xx in x.saturating_sub(1)..(x + 2).min(w) {
                        let v = src[yy * w + xx];
                        if dilate {
                            acc |= v;
                        } else {
                            acc &= v;
                        }
                    }
                }
                *o = acc;
            }
        });
        out
    };
    let dil = morph(&mask.data, true);
    Mask {
        width: w,
        height: h,
        data: morph(&dil, false),
    }
}

/// Difference mask between consecutive keyframes `a` and `b` (Tan et al. 2015 §6.1):
/// Gaussian 3×3 pre-blur, Lab8 distance `> threshold` (default 8), 3×3 closing.
pub fn keyframe_difference_mask(a: &Raster, b: &Raster, threshold: f32) -> Result<Mask> {
    check_range(
        "mask_lab_threshold",
        threshold as f64,
        0.0,
        442.0,
        "[0, 442] Lab8 units",
    )?;
    validate_frame(a, 0)?;
    validate_frame(b, 1)?;
    check_frame_size(b, 1, a.width, a.height)?;
    let (ba, bb) = (gaussian3_blur(a), gaussian3_blur(b));
    let data: Vec<bool> = (0..a.pixels())
        .into_par_iter()
        .map(|p| {
            lab8_distance(lab8_from_rgb(ba.px::<3>(p)), lab8_from_rgb(bb.px::<3>(p))) > threshold
        })
        .collect();
    Ok(close3x3(&Mask {
        width: a.width,
        height: a.height,
        data,
    }))
}
