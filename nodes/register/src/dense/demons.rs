//! Demons registration (Thirion, "Image matching as a diffusion process: an analogy with
//! Maxwell's demons", Medical Image Analysis 2(3), 1998), the ablation of the MRF
//! registration: a dense field updated by the optical-flow-like demons force and then
//! smoothed by a Gaussian (the diffusion regularisation), coarse to fine on the same
//! pyramid. Uses the symmetric gradient `(∇f + ∇(m∘u))/2` (the "active + passive" force)
//! and the normalised step `−(m∘u − f) g / (|g|² + (m∘u − f)²)`.

use super::{check_pair, pyramid};
use crate::warp::Field;
use crate::RegisterError;
use inkgraph_raster::{sample_bilinear, Raster};
use rayon::prelude::*;

/// Parameters of [`register_demons`].
#[derive(Debug, Clone, PartialEq)]
pub struct DemonsParams {
    /// Pyramid levels. Default value: `4`.
    pub levels: usize,
    /// Updates per level. Default value: `60`.
    pub iterations: usize,
    /// Standard deviation (pixels) of the Gaussian smoothing the field after each update.
    /// Default value: `2.0`.
    pub sigma: f32,
}

impl Default for DemonsParams {
    fn default() -> Self {
        DemonsParams {
            levels: 4,
            iterations: 60,
            sigma: 2.0,
        }
    }
}

/// Registers `moving` onto `fixed` by demons: the field `moving_from_fixed`, as
/// [`super::register_dense`] returns. Multi-channel images register on their luminance;
/// `mask` zeroes the force outside it.
pub fn register_demons(
    fixed: &Raster,
    moving: &Raster,
    mask: Option<&Raster>,
    params: &DemonsParams,
) -> Result<Field, RegisterError> {
    register_demons_with_progress(fixed, moving, mask, params, &|_, _| {})
}

/// [`register_demons`] reporting `progress(done, total)` after every pyramid level
/// (`total` is the number of levels).
pub fn register_demons_with_progress(
    fixed: &Raster,
    moving: &Raster,
    mask: Option<&Raster>,
    params: &DemonsParams,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Field, RegisterError> {
    check_pair(fixed, moving, mask)?;
    if params.levels == 0 || params.iterations == 0 {
        return Err(RegisterError::Param {
            param: "iterations".into(),
            detail: "levels and iterations must be at least 1".into(),
        });
    }
    if !(params.sigma > 0.0 && params.sigma.is_finite()) {
        return Err(RegisterError::Param {
            param: "sigma".into(),
            detail: "must be finite and positive".into(),
        });
    }
    let levels = pyramid::levels_for(fixed.width, fixed.height, params.levels, 8);
    let fp = pyramid::build(&fixed.luminance(), levels);
    let mp = pyramid::build(&moving.luminance(), levels);
    let one = Raster::filled(fixed.width, fixed.height, &[1.0]);
    let wp = pyramid::build(mask.unwrap_or(&one), levels);
    let mut field: Option<Field> = None;
    for l in (0..levels).rev() {
        let mut u = match field {
            None => Field::zeros(fp[l].width, fp[l].height),
            Some(c) => pyramid::upsample_field(&c, fp[l].width, fp[l].height),
        };
        let gf = gradient(&fp[l]);
        let gm = gradient(&mp[l]);
        for _ in 0..params.iterations {
            step(&fp[l], &mp[l], &gf, &gm, &wp[l], &mut u);
            smooth(&mut u, params.sigma);
        }
        field = Some(u);
        progress((levels - l) as u64, levels as u64);
    }
    Ok(field.expect("at least one level"))
}

/// Central-difference gradient (2 channels).
fn gradient(img: &Raster) -> Raster {
    Raster::from_fn(img.width, img.height, 2, |x, y, g| {
        let (x, y) = (x as isize, y as isize);
        g[0] = 0.5 * (img.pixel_clamped(x + 1, y)[0] - img.pixel_clamped(x - 1, y)[0]);
        g[1] = 0.5 * (img.pixel_clamped(x, y + 1)[0] - img.pixel_clamped(x, y - 1)[0]);
    })
}

/// One demons update of `u`, rows in parallel.
fn step(f: &Raster, m: &Raster, gf: &Raster, gm: &Raster, w: &Raster, u: &mut Field) {
    let width = f.width;
    u.data
        .par_chunks_mut(width)
        .enumerate()
        .for_each(|(y, row)| {
            let (mut mv, mut g) = ([0.0f32], [0.0f32; 2]);
            for (x, d) in row.iter_mut().enumerate() {
                if w.get(x, y, 0) <= 0.0 {
                    continue;
                }
                let (px, py) = (x as f32 + d[0], y as f32 + d[1]);
                sample_bilinear(m, px, py, &mut mv);
                sample_bilinear(gm, px, py, &mut g);
                let diff = mv[0] - f.get(x, y, 0);
                let gx = 0.5 * (g[0] + gf.get(x, y, 0));
                let gy = 0.5 * (g[1] + gf.get(x, y, 1));
                let den = gx * gx + gy * gy + diff * diff;
                if den > 1e-9 {
                    d[0] -= diff * gx / den;
                    d[1] -= diff * gy / den;
                }
            }
        });
}

/// Separable Gaussian smoothing of both components (border replicated).
fn smooth(u: &mut Field, sigma: f32) {
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f32 = k.iter().sum();
    let k: Vec<f32> = k.iter().map(|v| v / sum).collect();
    let (w, h) = (u.width as isize, u.height as isize);
    let mut tmp = vec![[0.0f32; 2]; u.data.len()];
    tmp.par_chunks_mut(u.width)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, o) in row.iter_mut().enumerate() {
                let mut acc = [0.0f32; 2];
                for (i, kv) in k.iter().enumerate() {
                    let xx = (x as isize + i as isize - r).clamp(0, w - 1) as usize;
                    let v = u.data[y * u.width + xx];
                    acc[0] += kv * v[0];
                    acc[1] += kv * v[1];
                }
                *o = acc;
            }
        });
    let width = u.width;
    u.data
        .par_chunks_mut(width)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, o) in row.iter_mut().enumerate() {
                let mut acc = [0.0f32; 2];
                for (i, kv) in k.iter().enumerate() {
                    let yy = (y as isize + i as isize - r).clamp(0, h - 1) as usize;
                    let v = tmp[yy * width + x];
                    acc[0] += kv * v[0];
                    acc[1] += kv * v[1];
                }
                *o = acc;
            }
        });
}

#[cfg(test)]
mod tests {
    use super::super::synthetic::{smooth_field, textured_pair};
    use super::*;

    #[test]
    fn demons_reduce_the_endpoint_error_on_a_known_field() {
        let truth = smooth_field(128, 128, 8.0, 21);
        let (fixed, moving, shape) = textured_pair(128, 128, &truth, 21);
        let got = register_demons(&fixed, &moving, None, &DemonsParams::default()).unwrap();
        let epe = got.mean_endpoint_error(&truth, Some(&shape)).unwrap();
        let before = Field::zeros(128, 128)
            .mean_endpoint_error(&truth, Some(&shape))
            .unwrap();
        assert!(
            epe < 0.35 * before,
            "demons: {epe:.3} px, before {before:.3} px"
        );
    }

    #[test]
    fn smoothing_keeps_a_constant_field() {
        let mut u = Field::from_fn(20, 15, |_, _| [1.5, -2.0]);
        smooth(&mut u, 2.0);
        assert!(u
            .data
            .iter()
            .all(|d| (d[0] - 1.5).abs() < 1e-5 && (d[1] + 2.0).abs() < 1e-5));
    }
}
