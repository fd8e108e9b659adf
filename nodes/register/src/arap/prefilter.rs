//! What block matching compares (Sýkora et al. 2009 §3.2: on line drawings, match a
//! distance transform or a blurred version rather than the raw lines, so a block that is
//! near a line but not on it still sees a slope towards it).

use inkgraph_raster::Raster;
use rayon::prelude::*;

/// The image block matching runs on, computed from the luminance of an image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Prefilter {
    /// Luminance as is (textured, colour-filled content).
    Intensity,
    /// Gaussian-blurred luminance (standard deviation `sigma`, px at full resolution).
    Blur { sigma: f32 },
    /// Euclidean distance (px) to the nearest ink pixel (`1 − luminance > threshold`),
    /// clamped at `max` and divided by it, so values lie in `[0, 1]`
    /// (Felzenszwalb and Huttenlocher 2012, exact squared distance transform).
    Distance { threshold: f32, max: f32 },
}

impl Default for Prefilter {
    fn default() -> Self {
        Prefilter::Distance {
            threshold: 0.35,
            max: 12.0,
        }
    }
}

/// One-channel matching image of `img` under `p`.
pub fn prefilter(img: &Raster, p: Prefilter) -> Raster {
    let lum = img.luminance();
    match p {
        Prefilter::Intensity => lum,
        Prefilter::Blur { sigma } => gaussian_blur(&lum, sigma),
        Prefilter::Distance { threshold, max } => {
            let ink: Vec<bool> = lum.data.iter().map(|&l| 1.0 - l > threshold).collect();
            let d2 = squared_distance(&ink, lum.width, lum.height);
            let max = max.max(f32::MIN_POSITIVE);
            let data = d2
                .iter()
                .map(|&d| (d.sqrt() as f32).min(max) / max)
                .collect();
            Raster {
                width: lum.width,
                height: lum.height,
                channels: 1,
                data,
            }
        }
    }
}

/// Separable Gaussian blur of a one-channel raster, borders clamped, kernel radius 3σ.
pub fn gaussian_blur(img: &Raster, sigma: f32) -> Raster {
    if sigma <= 0.0 {
        return img.clone();
    }
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let ks: f32 = k.iter().sum();
    let k: Vec<f32> = k.iter().map(|v| v / ks).collect();
    let (w, h) = (img.width as isize, img.height as isize);
    let mut tmp = vec![0.0f32; img.data.len()];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (i, kv) in k.iter().enumerate() {
                let xx = (x + i as isize - r).clamp(0, w - 1);
                s += kv * img.data[(y * w + xx) as usize];
            }
            tmp[(y * w + x) as usize] = s;
        }
    }
    let mut out = img.clone();
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (i, kv) in k.iter().enumerate() {
                let yy = (y + i as isize - r).clamp(0, h - 1);
                s += kv * tmp[(yy * w + x) as usize];
            }
            out.data[(y * w + x) as usize] = s;
        }
    }
    out
}

/// Exact squared Euclidean distance to the nearest `true` pixel (Felzenszwalb and
/// Huttenlocher 2012, 1D lower envelope of parabolas along columns then rows). With no
/// `true` pixel at all every distance is `f64::INFINITY`.
pub fn squared_distance(seeds: &[bool], w: usize, h: usize) -> Vec<f64> {
    if w == 0 || h == 0 {
        return Vec::new();
    }
    // Columns then rows; every line is independent, so they run in parallel and the
    // result does not depend on the thread count.
    let cols: Vec<Vec<f64>> = (0..w)
        .into_par_iter()
        .map(|x| {
            let line: Vec<f64> = (0..h)
                .map(|y| if seeds[y * w + x] { 0.0 } else { f64::INFINITY })
                .collect();
            let mut out = vec![0.0; h];
            envelope(&line, &mut out);
            out
        })
        .collect();
    let mut d = vec![0.0f64; w * h];
    d.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let line: Vec<f64> = cols.iter().map(|c| c[y]).collect();
        envelope(&line, row);
    });
    d
}

/// `out[q] = min_p (q − p)² + f[p]` by the lower envelope of parabolas.
fn envelope(f: &[f64], out: &mut [f64]) {
    let n = f.len();
    let finite: Vec<usize> = (0..n).filter(|&p| f[p].is_finite()).collect();
    if finite.is_empty() {
        out.fill(f64::INFINITY);
        return;
    }
    let mut v = vec![0usize; finite.len()];
    let mut z = vec![0.0f64; finite.len() + 1];
    let mut k = 0;
    v[0] = finite[0];
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let inter = |p: usize, q: usize| {
        ((f[p] + (p * p) as f64) - (f[q] + (q * q) as f64)) / (2.0 * p as f64 - 2.0 * q as f64)
    };
    for &q in &finite[1..] {
        let mut s = inter(q, v[k]);
        while s <= z[k] {
            k -= 1;
            s = inter(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let dq = q as f64 - v[k] as f64;
        *o = dq * dq + f[v[k]];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Against the deliberately naive minimum over every seed.
        #[test]
        fn distance_transform_matches_brute_force(w in 1usize..12, h in 1usize..12,
                                                  bits in proptest::collection::vec(0u8..8, 144)) {
            let seeds: Vec<bool> = (0..w * h).map(|i| bits[i] == 0).collect();
            let d = squared_distance(&seeds, w, h);
            for y in 0..h {
                for x in 0..w {
                    let mut best = f64::INFINITY;
                    for yy in 0..h {
                        for xx in 0..w {
                            if seeds[yy * w + xx] {
                                let dd = (x as f64 - xx as f64).powi(2) + (y as f64 - yy as f64).powi(2);
                                best = best.min(dd);
                            }
                        }
                    }
                    prop_assert_eq!(d[y * w + x], best);
                }
            }
        }
    }

    #[test]
    fn blur_preserves_a_constant_and_the_mean_of_an_impulse() {
        let c = Raster::filled(9, 7, &[0.4]);
        let b = gaussian_blur(&c, 1.5);
        assert!(b.data.iter().all(|v| (v - 0.4).abs() < 1e-6));
        let mut imp = Raster::new(21, 21, 1);
        imp.data[10 * 21 + 10] = 1.0;
        let b = gaussian_blur(&imp, 1.0);
        let s: f32 = b.data.iter().sum();
        assert!((s - 1.0).abs() < 1e-5);
    }
}
