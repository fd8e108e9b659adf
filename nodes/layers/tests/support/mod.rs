//! Synthetic time-lapse generator with known answers: strokes with known paint and alpha
//! (Porter-Duff), known R and T (Kubelka-Munk layering) or known paint and concentration
//! (Kubelka-Munk mixing), composited one stroke per frame over a colourful canvas.
#![allow(dead_code)]

use inkgraph_layers::km::km_layer_channel;
use inkgraph_layers::km_mix::{reflectance_from_ks, state_from_reflectance};
use inkgraph_layers::{filled_raster, quantized, raster_from_vec, Raster};
use rand::Rng;
use rand::SeedableRng;
use rand_pcg::Pcg64;

/// A smooth, colourful canvas (every channel in [0.1, 0.9], varying over the image so the
/// before colours under a stroke differ, as CLOSEST-PAINT needs).
pub fn canvas(w: usize, h: usize) -> Raster<f64> {
    let mut d = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            let (u, v) = (x as f64 / w as f64, y as f64 / h as f64);
            d.push(0.5 + 0.4 * (6.0 * u + 1.0).sin() * (2.0 * v + 0.3).cos());
            d.push(0.5 + 0.4 * (5.0 * v + 2.0).sin());
            d.push(0.5 + 0.4 * (4.0 * (u + v)).cos());
        }
    }
    raster_from_vec("canvas", w, h, 3, d).unwrap()
}

/// A light, paper-like canvas with varying tint (channels in [0.6, 0.95]).
pub fn light_canvas(w: usize, h: usize) -> Raster<f64> {
    let c = canvas(w, h);
    let d = c
        .data
        .iter()
        .map(|v| 0.6 + 0.35 * (v - 0.1) / 0.8)
        .collect();
    raster_from_vec("light canvas", w, h, 3, d).unwrap()
}

/// Uniform canvas.
pub fn flat_canvas(w: usize, h: usize, c: [f64; 3]) -> Raster<f64> {
    filled_raster(w, h, &c).unwrap()
}

/// Coverage of a capsule (segment (x0,y0)-(x1,y1), radius r): 1 inside `r - soft`, falling
/// linearly to 0.25 at `r`, 0 outside (so every covered pixel has coverage >= 0.25).
pub fn capsule(w: usize, h: usize, a: (f64, f64), b: (f64, f64), r: f64, soft: f64) -> Vec<f64> {
    let mut m = vec![0.0; w * h];
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let l2 = (dx * dx + dy * dy).max(1e-12);
    for y in 0..h {
        for x in 0..w {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            let s = (((px - a.0) * dx + (py - a.1) * dy) / l2).clamp(0.0, 1.0);
            let (qx, qy) = (a.0 + s * dx - px, a.1 + s * dy - py);
            let d = (qx * qx + qy * qy).sqrt();
            m[y * w + x] = if d <= r - soft {
                1.0
            } else if d <= r {
                1.0 - 0.75 * (d - (r - soft)) / soft
            } else {
                0.0
            };
        }
    }
    m
}

/// A Porter-Duff stroke: per-pixel alpha = `alpha * mask`, one paint colour.
#[derive(Debug, Clone)]
pub struct PdStroke {
    pub mask: Vec<f64>,
    pub paint: [f64; 3],
    pub alpha: f64,
}

impl PdStroke {
    pub fn layer(&self, w: usize, h: usize) -> Raster<f64> {
        let mut d = Vec::with_capacity(w * h * 4);
        for &m in &self.mask {
            let a = self.alpha * m;
            if a > 0.0 {
                d.extend_from_slice(&[self.paint[0], self.paint[1], self.paint[2], a]);
            } else {
                d.extend_from_slice(&[0.0; 4]);
            }
        }
        raster_from_vec("stroke", w, h, 4, d).unwrap()
    }
    pub fn covered(&self) -> Vec<bool> {
        self.mask.iter().map(|&m| m > 0.0).collect()
    }
}

/// Frames of a Porter-Duff video: frame 0 = base, frame k+1 = stroke k over frame k.
pub fn pd_video(base: &Raster<f64>, strokes: &[PdStroke]) -> Vec<Raster<f64>> {
    let mut frames = vec![base.clone()];
    for s in strokes {
        let prev = frames.last().unwrap();
        let mut d = prev.data.clone();
        for (i, &m) in s.mask.iter().enumerate() {
            let a = s.alpha * m;
            for c in 0..3 {
                d[3 * i + c] = a * s.paint[c] + (1.0 - a) * d[3 * i + c];
            }
        }
        frames.push(raster_from_vec("frame", prev.width, prev.height, 3, d).unwrap());
    }
    frames
}

/// A Kubelka-Munk layering stroke: per pixel `R = m R0`, `T = 1 - m (1 - T0)`.
#[derive(Debug, Clone)]
pub struct KmStroke {
    pub mask: Vec<f64>,
    pub r: [f64; 3],
    pub t: [f64; 3],
}

pub fn km_video(base: &Raster<f64>, strokes: &[KmStroke]) -> Vec<Raster<f64>> {
    let mut frames = vec![base.clone()];
    for s in strokes {
        let prev = frames.last().unwrap();
        let mut d = prev.data.clone();
        for (i, &m) in s.mask.iter().enumerate() {
            for c in 0..3 {
                let (r, t) = (m * s.r[c], 1.0 - m * (1.0 - s.t[c]));
                d[3 * i + c] = km_layer_channel(r, t, d[3 * i + c]);
            }
        }
        frames.push(raster_from_vec("frame", prev.width, prev.height, 3, d).unwrap());
    }
    frames
}

/// A Kubelka-Munk mixing stroke (thesis App. C): per pixel it adds `mask · c · (K, S)` of
/// one paint to the running absorption and scattering.
#[derive(Debug, Clone)]
pub struct MixStroke {
    pub mask: Vec<f64>,
    pub k: [f64; 3],
    pub s: [f64; 3],
    pub c: f64,
}

/// Frames of a mixing video and the true running `(K̄, S̄)` after each frame: frame 0 =
/// `base` with the first-frame state of [`state_from_reflectance`], then one stroke per frame.
pub fn mix_video(base: &Raster<f64>, strokes: &[MixStroke]) -> (Vec<Raster<f64>>, Vec<Vec<f64>>) {
    let mut ks: Vec<f64> = base
        .data
        .chunks_exact(3)
        .flat_map(|px| {
            let st: Vec<(f64, f64)> = px.iter().map(|&r| state_from_reflectance(r)).collect();
            [st[0].0, st[1].0, st[2].0, st[0].1, st[1].1, st[2].1]
        })
        .collect();
    let mut frames = vec![base.clone()];
    let mut states = vec![ks.clone()];
    for st in strokes {
        let prev = frames.last().unwrap();
        let mut d = prev.data.clone();
        for (i, &m) in st.mask.iter().enumerate() {
            for c in 0..3 {
                ks[6 * i + c] += m * st.c * st.k[c];
                ks[6 * i + 3 + c] += m * st.c * st.s[c];
                d[3 * i + c] = reflectance_from_ks(ks[6 * i + c], ks[6 * i + 3 + c]);
            }
        }
        frames.push(raster_from_vec("frame", prev.width, prev.height, 3, d).unwrap());
        states.push(ks.clone());
    }
    (frames, states)
}

/// Random capsule strokes with distinct random paints (seeded).
pub fn random_pd_strokes(w: usize, h: usize, n: usize, seed: u64) -> Vec<PdStroke> {
    let mut rng = Pcg64::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let a = (rng.gen_range(0.0..w as f64), rng.gen_range(0.0..h as f64));
            let b = (rng.gen_range(0.0..w as f64), rng.gen_range(0.0..h as f64));
            let r = rng.gen_range(2.0..(w.min(h) as f64 / 8.0).max(3.0));
            PdStroke {
                mask: capsule(w, h, a, b, r, 1.5),
                paint: [
                    rng.gen_range(0.0..1.0),
                    rng.gen_range(0.0..1.0),
                    rng.gen_range(0.0..1.0),
                ],
                alpha: rng.gen_range(0.5..1.0),
            }
        })
        .collect()
}

pub fn to_f32(frames: &[Raster<f64>]) -> Vec<Raster> {
    frames.iter().map(|f| f.map(|v| v as f32)).collect()
}

pub fn quantize8(frames: &[Raster<f64>]) -> Vec<Raster<f64>> {
    frames.iter().map(|f| quantized(f, 255)).collect()
}
