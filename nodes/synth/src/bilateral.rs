//! Joint (cross) bilateral filter (Petschnigg et al. 2004; Eisemann & Durand 2004), as used by
//! ToonSynth (Dvorožňák et al. 2018, Sec. 5) to blur the appearance guide G_app without crossing
//! the edges of a separate guide image (σ_space = 5, σ_intensity = 1).
//!
//! `out(p) = Σ_q w(p,q) in(q) / Σ_q w(p,q)` over the square window `|q−p|∞ ≤ ⌈3σ_space⌉`
//! clipped to the image, with
//! `w(p,q) = exp(−|p−q|² / 2σ_space²) · exp(−‖255·(g(p) − g(q))‖² / 2σ_intensity²)`.
//!
//! **Units:** `sigma_space` is in pixels; `sigma_intensity` is in **8-bit grey levels** of the
//! guide (the guide's `[0, 1]` values are scaled by 255), and the guide distance is the Euclidean
//! norm over all guide channels. So ToonSynth's σ_intensity = 1 means "one 8-bit level": pixels of
//! one flat segment colour mix freely, pixels of different segment colours do not.

use crate::error::{check_range, SynthError};
use inkgraph_raster::Raster;
use rayon::prelude::*;

/// Parameters of [`joint_bilateral`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BilateralParams {
    /// Spatial standard deviation in pixels. Default value: 5.0 (ToonSynth).
    pub sigma_space: f32,
    /// Range standard deviation in 8-bit levels of the guide. Default value: 1.0 (ToonSynth).
    pub sigma_intensity: f32,
}

impl Default for BilateralParams {
    fn default() -> Self {
        BilateralParams {
            sigma_space: 5.0,
            sigma_intensity: 1.0,
        }
    }
}

/// Joint bilateral filter of `input` steered by `guide` (same size, any channel counts).
pub fn joint_bilateral(
    input: &Raster,
    guide: &Raster,
    params: &BilateralParams,
) -> Result<Raster, SynthError> {
    input.validate("input")?;
    guide.validate("guide")?;
    input.check_same_size("input", guide, "guide")?;
    check_range("sigma_space", params.sigma_space, 1e-3, 1e3)?;
    check_range("sigma_intensity", params.sigma_intensity, 1e-6, 1e9)?;
    let (w, h, c, gc) = (input.width, input.height, input.channels, guide.channels);
    let r = (3.0 * params.sigma_space).ceil() as isize;
    let inv_s = 1.0 / (2.0 * params.sigma_space * params.sigma_space);
    let inv_i = 255.0 * 255.0 / (2.0 * params.sigma_intensity * params.sigma_intensity);
    let spatial: Vec<f32> = (-r..=r)
        .flat_map(|dy| (-r..=r).map(move |dx| (-((dx * dx + dy * dy) as f32) * inv_s).exp()))
        .collect();
    let side = (2 * r + 1) as usize;
    let mut out = Raster::new(w, h, c);
    out.data
        .par_chunks_mut(w * c)
        .enumerate()
        .for_each(|(y, row)| {
            let mut acc = vec![0.0f32; c];
            for x in 0..w {
                acc.iter_mut().for_each(|a| *a = 0.0);
                let gp = guide.pixel(x, y);
                let mut wsum = 0.0f32;
                let y0 = (y as isize - r).max(0);
                let y1 = (y as isize + r).min(h as isize - 1);
                let x0 = (x as isize - r).max(0);
                let x1 = (x as isize + r).min(w as isize - 1);
                for qy in y0..=y1 {
                    let srow = ((qy - y as isize + r) as usize) * side;
                    for qx in x0..=x1 {
                        let gq = guide.pixel(qx as usize, qy as usize);
                        let mut d2 = 0.0f32;
                        for k in 0..gc {
                            let d = gp[k] - gq[k];
                            d2 += d * d;
                        }
                        let wgt =
                            spatial[srow + (qx - x as isize + r) as usize] * (-d2 * inv_i).exp();
                        wsum += wgt;
                        let ip = input.pixel(qx as usize, qy as usize);
                        for k in 0..c {
                            acc[k] += wgt * ip[k];
                        }
                    }
                }
                // wsum >= spatial(0) * 1 = 1 (the centre pixel), so this never divides by 0.
                for k in 0..c {
                    row[x * c + k] = acc[k] / wsum;
                }
            }
        });
    Ok(out)
}
