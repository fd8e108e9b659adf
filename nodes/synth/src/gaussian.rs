//! Separable Gaussian blur (the "Gaussian guide" of the StyLit family).
//!
//! Kernel: sampled `exp(-x² / 2σ²)` for integer `x ∈ [-⌈3σ⌉, ⌈3σ⌉]`, normalised to sum 1.
//! Border handling: clamp-to-edge (the nearest edge pixel is replicated).
//! Each pass is a fixed-order sum, so results are identical at every thread count.

use crate::error::{check_range, SynthError};
use inkgraph_raster::Raster;
use rayon::prelude::*;

/// The normalised sampled Gaussian kernel of radius `⌈3σ⌉` (a single `[1.0]` for `σ = 0`).
pub fn gaussian_kernel(sigma: f32) -> Vec<f32> {
    if sigma <= 0.0 {
        return vec![1.0];
    }
    let r = (3.0 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r)
        .map(|x| (-(x * x) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= s);
    k
}

/// Gaussian blur of every channel with standard deviation `sigma` pixels (`0` copies).
///
/// Separable: a horizontal then a vertical 1D pass with [`gaussian_kernel`], clamp-to-edge borders.
pub fn gaussian_blur(img: &Raster, sigma: f32) -> Result<Raster, SynthError> {
    img.validate("image")?;
    check_range("sigma", sigma, 0.0, 1.0e4)?;
    let k = gaussian_kernel(sigma);
    if k.len() == 1 {
        return Ok(img.clone());
    }
    let r = (k.len() / 2) as isize;
    let (w, h, c) = (img.width, img.height, img.channels);
    let mut tmp = Raster::new(w, h, c);
    tmp.data
        .par_chunks_mut(w * c)
        .enumerate()
        .for_each(|(y, row)| {
            for x in 0..w {
                let o = &mut row[x * c..(x + 1) * c];
                for (i, &kv) in k.iter().enumerate() {
                    let px = img.pixel_clamped(x as isize + i as isize - r, y as isize);
                    for ch in 0..c {
                        o[ch] += kv * px[ch];
                    }
                }
            }
        });
    let mut out = Raster::new(w, h, c);
    out.data
        .par_chunks_mut(w * c)
        .enumerate()
        .for_each(|(y, row)| {
            for (i, &kv) in k.iter().enumerate() {
                let sy = (y as isize + i as isize - r).clamp(0, h as isize - 1) as usize;
                let src = &tmp.data[sy * w * c..(sy + 1) * w * c];
                for (o, &s) in row.iter_mut().zip(src) {
                    *o += kv * s;
                }
            }
        });
    Ok(out)
}
