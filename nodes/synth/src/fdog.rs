//! Flow-based difference of Gaussians (FDoG) line extraction with an edge tangent flow (ETF):
//! Kang, Lee & Chui, "Coherent Line Drawing", NPAR 2007.
//!
//! * ETF (Sec. 3.1, Eq. 1-5): the initial tangent is the Sobel gradient rotated by 90°; each
//!   iteration sets `t'(x) = normalise(Σ_{y∈Ω_μ(x)} φ(x,y) t(y) w_s w_m w_d)` with
//!   `w_s = [‖x−y‖ ≤ μ]`, `w_m = (1 + tanh(η(ĝ(y) − ĝ(x))))/2`, `w_d = |t(x)·t(y)|`,
//!   `φ = sign(t(x)·t(y))`, `ĝ` the gradient magnitude normalised to `[0, 1]`.
//! * FDoG (Sec. 3.2, Eq. 6-9): along the flow curve through `x` (traced with unit steps for
//!   `S = ⌈3σ_m⌉` steps each way), the 1D DoG `f(t) = G_σc(t) − ρ G_σs(t)` (`σ_s = 1.6 σ_c`) is
//!   applied across the flow (gradient direction) and the results are smoothed along the curve
//!   with `G_σm`: `H(x) = Σ_s G_σm(s) F(s) / Σ_s G_σm(s)`.
//! * Thresholding (Eq. 10): a pixel is a line (`0`) when `H < 0` and `1 + tanh(H) < τ`, else `1`.
//! * Iterated FDoG (Sec. 3.3): the lines are multiplied onto the input and the FDoG re-run.
//!
//! Intensities are the input's luminance in `[0, 1]`; borders are clamp-to-edge.

use crate::error::{check_range, SynthError};
use inkgraph_raster::Raster;
use rayon::prelude::*;

/// Parameters of [`fdog`]. Defaults follow Kang et al. 2007.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FdogParams {
    /// ETF kernel radius μ in pixels. Default value: 5.
    pub etf_radius: usize,
    /// ETF refinement iterations. Default value: 3.
    pub etf_iterations: usize,
    /// ETF magnitude-weight steepness η. Default value: 1.0.
    pub eta: f32,
    /// DoG centre scale σ_c (line width), pixels. Default value: 1.0 (σ_s = 1.6 σ_c).
    pub sigma_c: f32,
    /// Flow-direction smoothing σ_m (coherence), pixels. Default value: 3.0.
    pub sigma_m: f32,
    /// DoG surround weight ρ (noise level). Default value: 0.99.
    pub rho: f32,
    /// Threshold τ of Eq. 10. Default value: 0.99 (intensities in `[0, 1]`).
    pub tau: f32,
    /// Iterated-FDoG passes (Sec. 3.3). Default value: 1.
    pub fdog_iterations: usize,
}

impl Default for FdogParams {
    fn default() -> Self {
        FdogParams {
            etf_radius: 5,
            etf_iterations: 3,
            eta: 1.0,
            sigma_c: 1.0,
            sigma_m: 3.0,
            rho: 0.99,
            tau: 0.99,
            fdog_iterations: 1,
        }
    }
}

/// Result of [`fdog`].
#[derive(Debug, Clone, PartialEq)]
pub struct FdogOutput {
    /// Binary line image (1 channel): `0` on lines, `1` elsewhere.
    pub lines: Raster,
    /// The filter response `H` of the last pass (1 channel).
    pub response: Raster,
    /// The edge tangent flow, 2 channels `(tx, ty)` (unit length, or zero where flat).
    pub tangent: Raster,
}

/// Sobel gradient of a 1-channel image: returns (gx, gy) as a 2-channel image.
fn sobel(lum: &Raster) -> Raster {
    let (w, h) = (lum.width, lum.height);
    let mut g = Raster::new(w, h, 2);
    g.data
        .par_chunks_mut(2 * w)
        .enumerate()
        .for_each(|(y, row)| {
            let p = |dx: isize, dy: isize, x: usize| {
                lum.pixel_clamped(x as isize + dx, y as isize + dy)[0]
            };
            for x in 0..w {
                let gx = (p(1, -1, x) + 2.0 * p(1, 0, x) + p(1, 1, x))
                    - (p(-1, -1, x) + 2.0 * p(-1, 0, x) + p(-1, 1, x));
                let gy = (p(-1, 1, x) + 2.0 * p(0, 1, x) + p(1, 1, x))
                    - (p(-1, -1, x) + 2.0 * p(0, -1, x) + p(1, -1, x));
                row[2 * x] = gx;
                row[2 * x + 1] = gy;
            }
        });
    g
}

/// The edge tangent flow of Kang et al. 2007 (Sec. 3.1): returns `(tangent, ĝ)`.
pub fn edge_tangent_flow(
    lum: &Raster,
    radius: usize,
    iterations: usize,
    eta: f32,
) -> Result<(Raster, Raster), SynthError> {
    lum.validate("image")?;
    let lum = if lum.channels == 1 {
        lum.clone()
    } else {
        lum.luminance()
    };
    let (w, h) = (lum.width, lum.height);
    let g = sobel(&lum);
    let mut mag = Raster::new(w, h, 1);
    for (m, d) in mag.data.iter_mut().zip(g.data.chunks_exact(2)) {
        *m = (d[0] * d[0] + d[1] * d[1]).sqrt();
    }
    let mmax = mag.data.iter().cloned().fold(0.0f32, f32::max);
    if mmax > 0.0 {
        mag.data.iter_mut().for_each(|m| *m /= mmax);
    }
    let mut t = Raster::new(w, h, 2);
    for (tv, d) in t.data.chunks_exact_mut(2).zip(g.data.chunks_exact(2)) {
        let n = (d[0] * d[0] + d[1] * d[1]).sqrt();
        if n > 0.0 {
            tv[0] = -d[1] / n;
            tv[1] = d[0] / n;
        }
    }
    let r = radius as isize;
    let r2 = (radius * radius) as isize;
    for _ in 0..iterations {
        let prev = t.clone();
        t.data
            .par_chunks_mut(2 * w)
            .enumerate()
            .for_each(|(y, row)| {
                for x in 0..w {
                    let tx = prev.pixel(x, y);
                    let gx = mag.data[y * w + x];
                    let (mut sx, mut sy) = (0.0f32, 0.0f32);
                    for dy in -r..=r {
                        let qy = y as isize + dy;
                        if qy < 0 || qy >= h as isize {
                            continue;
                        }
                        for dx in -r..=r {
                            let qx = x as isize + dx;
                            if qx < 0 || qx >= w as isize || dx * dx + dy * dy > r2 {
                                continue;
                            }
                            let (qx, qy) = (qx as usize, qy as usize);
                            let ty = prev.pixel(qx, qy);
                            let dot = tx[0] * ty[0] + tx[1] * ty[1];
                            if dot == 0.0 {
                                continue;
                            }
                            let wm = 0.5 * (1.0 + (eta * (mag.data[qy * w + qx] - gx)).tanh());
                            let wgt = dot.signum() * wm * dot.abs();
                            sx += wgt * ty[0];
                            sy += wgt * ty[1];
                        }
                    }
                    let n = (sx * sx + sy * sy).sqrt();
                    if n > 0.0 {
                        row[2 * x] = sx / n;
                        row[2 * x + 1] = sy / n;
                    } else {
                        row[2 * x] = tx[0];
                        row[2 * x + 1] = tx[1];
                    }
                }
            });
    }
    Ok((t, mag))
}

#[inline]
fn bilinear(img: &Raster, x: f32, y: f32) -> f32 {
    let x = x.clamp(0.0, (img.width - 1) as f32);
    let y = y.clamp(0.0, (img.height - 1) as f32);
    let x0 = x.floor() as usize;
    let y0 = y.floor() as usize;
    let x1 = (x0 + 1).min(img.width - 1);
    let y1 = (y0 + 1).min(img.height - 1);
    let fx = x - x0 as f32;
    let fy = y - y0 as f32;
    let a = img.data[y0 * img.width + x0] * (1.0 - fx) + img.data[y0 * img.width + x1] * fx;
    let b = img.data[y1 * img.width + x0] * (1.0 - fx) + img.data[y1 * img.width + x1] * fx;
    a * (1.0 - fy) + b * fy
}

fn gauss(x: f32, s: f32) -> f32 {
    (-(x * x) / (2.0 * s * s)).exp() / ((2.0 * std::f32::consts::PI).sqrt() * s)
}

/// One FDoG pass over a 1-channel image with a given tangent field: returns `H`.
fn fdog_response(lum: &Raster, t: &Raster, p: &FdogParams) -> Raster {
    let (w, h) = (lum.width, lum.height);
    let sigma_s = 1.6 * p.sigma_c;
    let tt = (3.0 * sigma_s).ceil() as isize;
    let dog: Vec<f32> = (-tt..=tt)
        .map(|k| gauss(k as f32, p.sigma_c) - p.rho * gauss(k as f32, sigma_s))
        .collect();
    let steps = (3.0 * p.sigma_m).ceil() as usize;
    let gm: Vec<f32> = (0..=steps).map(|k| gauss(k as f32, p.sigma_m)).collect();
    // F(s) at a curve point: the DoG across the flow, in the gradient direction n = (-t_y, t_x).
    let cross = |x: f32, y: f32, tv: [f32; 2]| -> f32 {
        let (nx, ny) = (-tv[1], tv[0]);
        let mut f = 0.0;
        for (i, &dv) in dog.iter().enumerate() {
            let k = (i as isize - tt) as f32;
            f += dv * bilinear(lum, x + k * nx, y + k * ny);
        }
        f
    };
    let tan_at = |x: f32, y: f32| -> [f32; 2] {
        let xi = (x.round() as isize).clamp(0, w as isize - 1) as usize;
        let yi = (y.round() as isize).clamp(0, h as isize - 1) as usize;
        let v = t.pixel(xi, yi);
        [v[0], v[1]]
    };
    let mut out = Raster::new(w, h, 1);
    out.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, o) in row.iter_mut().enumerate() {
            let t0 = [t.pixel(x, y)[0], t.pixel(x, y)[1]];
            let mut acc = gm[0] * cross(x as f32, y as f32, t0);
            let mut wsum = gm[0];
            for dir in [1.0f32, -1.0] {
                let (mut px, mut py) = (x as f32, y as f32);
                let mut prev = [t0[0] * dir, t0[1] * dir];
                for &g in &gm[1..] {
                    let mut tv = tan_at(px, py);
                    if tv[0] == 0.0 && tv[1] == 0.0 {
                        break;
                    }
                    if tv[0] * prev[0] + tv[1] * prev[1] < 0.0 {
                        tv = [-tv[0], -tv[1]];
                    }
                    px += tv[0];
                    py += tv[1];
                    if px < 0.0 || py < 0.0 || px > (w - 1) as f32 || py > (h - 1) as f32 {
                        break;
                    }
                    acc += g * cross(px, py, tan_at(px, py));
                    wsum += g;
                    prev = tv;
                }
            }
            *o = acc / wsum;
        }
    });
    out
}

/// FDoG line extraction (Kang et al. 2007, Sec. 3): ETF, flow-guided DoG, thresholding, and
/// optional iterated passes. Accepts any channel count (luminance is used).
pub fn fdog(img: &Raster, params: &FdogParams) -> Result<FdogOutput, SynthError> {
    img.validate("image")?;
    check_range("sigma_c", params.sigma_c, 0.1, 100.0)?;
    check_range("sigma_m", params.sigma_m, 0.1, 100.0)?;
    check_range("rho", params.rho, 0.0, 1.0)?;
    check_range("tau", params.tau, 0.0, 2.0)?;
    check_range("eta", params.eta, 0.0, 1e3)?;
    if params.etf_radius == 0 || params.etf_radius > 64 {
        return Err(SynthError::param(
            "etf_radius",
            params.etf_radius,
            "must be in 1..=64",
        ));
    }
    if params.fdog_iterations == 0 {
        return Err(SynthError::param(
            "fdog_iterations",
            0,
            "must be at least 1",
        ));
    }
    let lum0 = if img.channels == 1 {
        img.clone()
    } else {
        img.luminance()
    };
    let (tangent, _) =
        edge_tangent_flow(&lum0, params.etf_radius, params.etf_iterations, params.eta)?;
    let mut lum = lum0.clone();
    let mut lines = Raster::new(img.width, img.height, 1);
    let mut response = Raster::new(img.width, img.height, 1);
    for pass in 0..params.fdog_iterations {
        if pass > 0 {
            for ((l, &a), &b) in lum.data.iter_mut().zip(&lum0.data).zip(&lines.data) {
                *l = a * b;
            }
        }
        response = fdog_response(&lum, &tangent, params);
        for (l, &hv) in lines.data.iter_mut().zip(&response.data) {
            *l = if hv < 0.0 && 1.0 + hv.tanh() < params.tau {
                0.0
            } else {
                1.0
            };
        }
    }
    Ok(FdogOutput {
        lines,
        response,
        tangent,
    })
}
