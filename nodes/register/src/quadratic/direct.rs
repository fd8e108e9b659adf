//! Direct refinement of a registered quadratic (an option of the quadratic registration,
//! `QuadraticParams::direct`; a departure from rigid bodies §5.1, which stops at the
//! push/fit loop): Levenberg–Marquardt on the intensity SSD
//! `E(D) = mean_{p ∈ M} (t(D p̃) − s(p))²` over the 12 coefficients (forward-additive
//! Lucas–Kanade, Baker & Matthews 2004 §2). The push/fit loop brings `D` within a pixel;
//! there the blocks' integer search with its parabola and the slow tangential modes of an
//! outline (only the pencil grain locates them) are what limit it, while the direct
//! objective sees every pixel's grain at once. A step is kept only if it lowers `E`, so
//! the refinement never moves `D` to a worse photometric fit than the loop's.

use super::Quadratic;
use crate::arap::block::bilinear1;
use inkgraph_raster::Raster;
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

/// Pixels per partial sum: the sums are formed per fixed chunk and added in chunk order,
/// so the result does not depend on the thread count.
const CHUNK: usize = 1024;

/// A refinement step that moves no pixel of the shape's bounding box by more than this
/// (px) ends the refinement.
const STEP_TOLERANCE: f64 = 1e-3;

/// The pixels the objective runs over: normalized extended coordinates and source values.
struct Samples {
    c: [f64; 2],
    s: f64,
    u: Vec<[f64; 2]>,
    value: Vec<f32>,
    /// Corners of the shape's bounding box (normalized), where step sizes are measured.
    corners: [[f64; 2]; 4],
}

impl Samples {
    /// The pixels of `mask` (> 0.5) within [`REACH`] px of a source pixel that is not
    /// flat (elsewhere both images are flat paper once `D` is within a pixel, and a pixel
    /// adds nothing to the sums), with their `source` values, in the frame of their
    /// centroid and RMS radius. `None` with fewer than 6 pixels.
    fn new(source: &Raster, mask: &Raster) -> Option<Samples> {
        let (w, h) = source.size();
        let near = crate::arap::dilate_mask(&not_flat(source), REACH);
        let mut px = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if mask.get(x, y, 0) > 0.5 && near.get(x, y, 0) > 0.5 {
                    px.push([x as f64, y as f64]);
                }
            }
        }
        if px.len() < 6 {
            return None;
        }
        let n = px.len() as f64;
        let c = px
            .iter()
            .fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
        let r2 = px
            .iter()
            .map(|p| (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2))
            .sum::<f64>()
            / n;
        let s = r2.sqrt().max(1.0);
        let value = px
            .iter()
            .map(|p| source.get(p[0] as usize, p[1] as usize, 0))
            .collect();
        let u: Vec<[f64; 2]> = px
            .iter()
            .map(|p| [(p[0] - c[0]) / s, (p[1] - c[1]) / s])
            .collect();
        let (lo, hi) = u.iter().fold(
            ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
            |(lo, hi), p| {
                (
                    [lo[0].min(p[0]), lo[1].min(p[1])],
                    [hi[0].max(p[0]), hi[1].max(p[1])],
                )
            },
        );
        let corners = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
        Some(Samples {
            c,
            s,
            u,
            value,
            corners,
        })
    }
}

/// How far from the source's non-flat pixels the objective looks (px): the push/fit
/// loop leaves `D` within about a pixel, so the target's ink lands there.
const REACH: usize = 3;

/// 1 where the 3×3 neighbourhood of a pixel of `img` (one channel) is not constant.
fn not_flat(img: &Raster) -> Raster {
    Raster::from_fn(img.width, img.height, 1, |x, y, p| {
        let v = img.get(x, y, 0);
        let (x, y) = (x as isize, y as isize);
        let varies =
            (-1..=1).any(|dy| (-1..=1).any(|dx| img.pixel_clamped(x + dx, y + dy)[0] != v));
        p[0] = f32::from(u8::from(varies));
    })
}

/// Central-difference gradient images of `img` (clamped at the border).
fn gradients(img: &Raster) -> (Raster, Raster) {
    let g = |dx: isize, dy: isize| {
        Raster::from_fn(img.width, img.height, 1, |x, y, p| {
            let (x, y) = (x as isize, y as isize);
            let a = img.pixel_clamped(x + dx, y + dy)[0];
            let b = img.pixel_clamped(x - dx, y - dy)[0];
            p[0] = 0.5 * (a - b);
        })
    };
    (g(1, 0), g(0, 1))
}

/// The normal equations at one `D` (in the samples' frame), over the pixels that land
/// inside the target: mean squared residual, `JᵀJ` and `Jᵀr` (both per pixel).
struct Normal {
    energy: f64,
    h: SMatrix<f64, 12, 12>,
    g: SVector<f64, 12>,
}

/// Partial sums over one chunk: count, Σr², the three weighted outer products of `ũ`
/// (upper triangles, 21 entries each, weights gx², gx·gy, gy²) and `Σ r g ũ`.
#[derive(Clone)]
struct Partial {
    n: usize,
    e: f64,
    outer: [[f64; 21]; 3],
    grad: [[f64; 6]; 2],
}

fn partial(
    smp: &Samples,
    range: std::ops::Range<usize>,
    du: &Quadratic,
    imgs: [&Raster; 3],
) -> Partial {
    let [t, gx, gy] = imgs;
    let mut p = Partial {
        n: 0,
        e: 0.0,
        outer: [[0.0; 21]; 3],
        grad: [[0.0; 6]; 2],
    };
    let (w, h) = (t.width as f64, t.height as f64);
    for i in range {
        let e = super::extended(smp.u[i]);
        let q = du.apply(smp.u[i]);
        let (x, y) = (smp.c[0] + smp.s * q[0], smp.c[1] + smp.s * q[1]);
        if !(x >= 0.0 && y >= 0.0 && x <= w - 1.0 && y <= h - 1.0) {
            continue;
        }
        let (xf, yf) = (x as f32, y as f32);
        let r = f64::from(bilinear1(t, xf, yf) - smp.value[i]);
        let a = f64::from(bilinear1(gx, xf, yf)) * smp.s;
        let b = f64::from(bilinear1(gy, xf, yf)) * smp.s;
        p.n += 1;
        p.e += r * r;
        let ws = [a * a, a * b, b * b];
        let mut k = 0;
        for ci in 0..6 {
            for cj in ci..6 {
                let ee = e[ci] * e[cj];
                for (o, wv) in p.outer.iter_mut().zip(ws) {
                    o[k] += wv * ee;
                }
                k += 1;
            }
            p.grad[0][ci] += r * a * e[ci];
            p.grad[1][ci] += r * b * e[ci];
        }
    }
    p
}

/// The normal equations at `du`, summed chunk by chunk in order.
fn normal(smp: &Samples, du: &Quadratic, imgs: [&Raster; 3]) -> Option<Normal> {
    let parts: Vec<Partial> = (0..smp.u.len().div_ceil(CHUNK))
        .into_par_iter()
        .map(|k| partial(smp, k * CHUNK..((k + 1) * CHUNK).min(smp.u.len()), du, imgs))
        .collect();
    let mut tot = parts.first()?.clone();
    for p in &parts[1..] {
        tot.n += p.n;
        tot.e += p.e;
        for (a, b) in tot.outer.iter_mut().zip(&p.outer) {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
        for (a, b) in tot.grad.iter_mut().zip(&p.grad) {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
    }
    if tot.n < 6 {
        return None;
    }
    let n = tot.n as f64;
    let mut h = SMatrix::<f64, 12, 12>::zeros();
    let mut k = 0;
    for ci in 0..6 {
        for cj in ci..6 {
            // Blocks (x', x'), (x', y'), (y', y') of J = [gx ũ, gy ũ].
            for (ra, rb, o) in [(0, 0, 0), (0, 1, 1), (1, 1, 2)] {
                let v = tot.outer[o][k] / n;
                h[(6 * ra + ci, 6 * rb + cj)] = v;
                h[(6 * ra + cj, 6 * rb + ci)] = v;
                h[(6 * rb + ci, 6 * ra + cj)] = v;
                h[(6 * rb + cj, 6 * ra + ci)] = v;
            }
            k += 1;
        }
    }
    let g = SVector::<f64, 12>::from_fn(|i, _| tot.grad[i / 6][i % 6] / n);
    Some(Normal {
        energy: tot.e / n,
        h,
        g,
    })
}

/// `d` refined by at most `iterations` Levenberg–Marquardt steps on the intensity SSD of
/// `source` (over `mask`) against `target`, both one channel of the same size. Returns
/// `d` itself when no step lowers the SSD.
pub(crate) fn refine(
    d: &Quadratic,
    source: &Raster,
    mask: &Raster,
    target: &Raster,
    iterations: usize,
) -> Quadratic {
    let Some(smp) = Samples::new(source, mask) else {
        return *d;
    };
    let (gx, gy) = gradients(target);
    let imgs = [target, &gx, &gy];
    let mut du = d.in_frame(smp.c, smp.s);
    let Some(mut cur) = normal(&smp, &du, imgs) else {
        return *d;
    };
    let mut mu = 1e-3;
    for _ in 0..iterations {
        let mut a = cur.h;
        for i in 0..12 {
            a[(i, i)] += mu * cur.h[(i, i)].max(1e-12);
        }
        let Some(ch) = a.cholesky() else { break };
        let step = ch.solve(&cur.g);
        let mut cand = du;
        for (i, v) in step.iter().enumerate() {
            cand.d[i / 6][i % 6] -= v;
        }
        match normal(&smp, &cand, imgs) {
            Some(next) if next.energy < cur.energy => {
                let moved = smp
                    .corners
                    .iter()
                    .map(|&u| {
                        let (a, b) = (du.apply(u), cand.apply(u));
                        smp.s * (a[0] - b[0]).hypot(a[1] - b[1])
                    })
                    .fold(0.0, f64::max);
                du = cand;
                cur = next;
                mu = (mu * 0.3).max(1e-9);
                if moved < STEP_TOLERANCE {
                    break;
                }
            }
            _ => mu *= 10.0,
        }
        if mu > 1e6 {
            break;
        }
    }
    Quadratic::from_frame(&du, smp.c, smp.s)
}
