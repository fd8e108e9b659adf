//! Quantised feature images: every guide and style channel as `u16`, padded with replicated
//! edges, and their pyramids.
//!
//! StyLit (Fišer et al. 2016, Sec. 4) and ebsynth keep the guides and the style in 8 bits;
//! here each channel `c` is mapped affinely onto the full `u16` range over the values both the
//! source and the target take, `q = round((v − lo_c) / step_c)`, `step_c = (hi_c − lo_c) / 65535`,
//! so an 8-bit input loses nothing and a float guide (a blurred appearance guide, a positional
//! ramp over 1000+ pixels) keeps 16 bits. The patch distance multiplies the integer difference
//! by `255·sqrt(w_c)·step_c` (see [`super::level`]). Half the memory of `f32`, and a patch row is
//! half the bytes to fetch from a random source position.

use inkgraph_raster::Raster;
use rayon::prelude::*;

/// Largest quantised value.
const QMAX: f32 = 65535.0;

/// Per-channel affine quantisation onto `u16`.
#[derive(Debug, Clone)]
pub(crate) struct Quant {
    pub lo: Vec<f32>,
    pub step: Vec<f32>,
}

impl Quant {
    /// The quantisation of channels whose values over every image lie in `ranges[c] = (lo, hi)`.
    pub fn from_ranges(ranges: &[(f32, f32)]) -> Quant {
        let lo = ranges.iter().map(|r| r.0).collect();
        let step = ranges
            .iter()
            .map(|&(l, h)| if h > l { (h - l) / QMAX } else { 1.0 })
            .collect();
        Quant { lo, step }
    }

    #[inline]
    pub fn quantise(&self, c: usize, v: f32) -> u16 {
        ((v - self.lo[c]) / self.step[c]).round().clamp(0.0, QMAX) as u16
    }

    #[inline]
    pub fn value(&self, c: usize, q: u16) -> f32 {
        self.lo[c] + q as f32 * self.step[c]
    }
}

/// `(min, max)` of every channel of `img`.
pub(crate) fn channel_ranges(img: &Raster) -> Vec<(f32, f32)> {
    let mut r = vec![(f32::INFINITY, f32::NEG_INFINITY); img.channels];
    for px in img.data.chunks_exact(img.channels) {
        for (rc, &v) in r.iter_mut().zip(px) {
            rc.0 = rc.0.min(v);
            rc.1 = rc.1.max(v);
        }
    }
    r
}

/// Union of two range lists.
pub(crate) fn union_ranges(a: &[(f32, f32)], b: &[(f32, f32)]) -> Vec<(f32, f32)> {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x.0.min(y.0), x.1.max(y.1)))
        .collect()
}

/// An interleaved `u16` feature image of `w × h` pixels and `c` channels, stored with `pad`
/// replicated pixels on every side.
#[derive(Debug, Clone)]
pub(crate) struct Feat {
    pub w: usize,
    pub h: usize,
    pub c: usize,
    pub pad: usize,
    pub data: Vec<u16>,
}

impl Feat {
    pub fn new(w: usize, h: usize, c: usize, pad: usize) -> Feat {
        Feat {
            w,
            h,
            c,
            pad,
            data: vec![0; (w + 2 * pad) * (h + 2 * pad) * c],
        }
    }

    /// Padded row length in pixels.
    #[inline]
    pub fn pw(&self) -> usize {
        self.w + 2 * self.pad
    }

    /// Index of channel 0 of pixel `(x, y)` (image coordinates, may reach `pad` outside).
    #[inline]
    pub fn at(&self, x: isize, y: isize) -> usize {
        let p = self.pad as isize;
        (((y + p) as usize) * self.pw() + (x + p) as usize) * self.c
    }

    /// Writes channels `c0..c0 + img.channels` of the interior from `img`, quantised with
    /// `quant` (whose channel `c0 + k` serves `img`'s channel `k`).
    pub fn fill_from(&mut self, img: &Raster, c0: usize, quant: &Quant) {
        let (c, k, pw, pad) = (self.c, img.channels, self.pw(), self.pad);
        self.data
            .par_chunks_mut(pw * c)
            .skip(pad)
            .take(self.h)
            .enumerate()
            .for_each(|(y, row)| {
                for x in 0..img.width {
                    let dst = &mut row[(x + pad) * c + c0..(x + pad) * c + c0 + k];
                    for (j, (d, &v)) in dst.iter_mut().zip(img.pixel(x, y)).enumerate() {
                        *d = quant.quantise(c0 + j, v);
                    }
                }
            });
    }

    /// Replicates the interior's edge pixels into the padding.
    pub fn fill_border(&mut self) {
        let (c, pw, pad, w, h) = (self.c, self.pw(), self.pad, self.w, self.h);
        if pad == 0 {
            return;
        }
        let rows = self.data.par_chunks_mut(pw * c).skip(pad).take(h);
        rows.for_each(|row| {
            let (left, right) = (pad * c, (pad + w - 1) * c);
            for x in 0..pad {
                row.copy_within(left..left + c, x * c);
                row.copy_within(right..right + c, (pad + w + x) * c);
            }
        });
        let row_len = pw * c;
        for y in 0..pad {
            let top = pad * row_len;
            self.data.copy_within(top..top + row_len, y * row_len);
            let bot = (pad + h - 1) * row_len;
            self.data
                .copy_within(bot..bot + row_len, (pad + h + y) * row_len);
        }
    }

    /// The next coarser level: `⌈w/2⌉ × ⌈h/2⌉`, each pixel the rounded mean of its ≤ 2×2
    /// block (a box filter, as ebsynth's pyramid).
    pub fn downsample(&self) -> Feat {
        let (c, pad) = (self.c, self.pad);
        let mut out = Feat::new(self.w.div_ceil(2), self.h.div_ceil(2), c, pad);
        let (ow, opw) = (out.w, out.pw());
        out.data
            .par_chunks_mut(opw * c)
            .skip(pad)
            .take(out.h)
            .enumerate()
            .for_each(|(y, row)| {
                let mut acc = vec![0u32; c];
                for x in 0..ow {
                    let o = &mut row[(x + pad) * c..(x + pad + 1) * c];
                    acc.iter_mut().for_each(|a| *a = 0);
                    let mut n = 0u32;
                    for sy in 2 * y..(2 * y + 2).min(self.h) {
                        for sx in 2 * x..(2 * x + 2).min(self.w) {
                            n += 1;
                            let i = self.at(sx as isize, sy as isize);
                            for (a, &v) in acc.iter_mut().zip(&self.data[i..i + c]) {
                                *a += v as u32;
                            }
                        }
                    }
                    for (ov, &a) in o.iter_mut().zip(&acc) {
                        *ov = ((a + n / 2) / n) as u16;
                    }
                }
            });
        out.fill_border();
        out
    }
}

/// A pyramid, finest first, of `levels` entries.
pub(crate) fn feat_pyramid(finest: Feat, levels: usize) -> Vec<Feat> {
    let mut out = vec![finest];
    while out.len() < levels {
        let next = out.last().unwrap().downsample();
        out.push(next);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantise_roundtrips_8_bit_values_exactly() {
        let q = Quant::from_ranges(&[(0.0, 1.0)]);
        for v in 0..=255u32 {
            let x = v as f32 / 255.0;
            assert!((q.value(0, q.quantise(0, x)) - x).abs() < 1e-6, "{v}");
        }
        let flat = Quant::from_ranges(&[(0.3, 0.3)]);
        assert_eq!(flat.quantise(0, 0.3), 0);
    }

    #[test]
    fn border_replicates_and_downsample_averages() {
        let img = Raster::from_fn(3, 2, 1, |x, y, p| p[0] = (x + 3 * y) as f32);
        let q = Quant::from_ranges(&[(0.0, 65535.0)]);
        let mut f = Feat::new(3, 2, 1, 2);
        f.fill_from(&img, 0, &q);
        f.fill_border();
        let v = |f: &Feat, x: isize, y: isize| f.data[f.at(x, y)];
        assert_eq!(v(&f, -2, -2), 0);
        assert_eq!(v(&f, 4, -1), 2);
        assert_eq!(v(&f, 4, 3), 5);
        assert_eq!(v(&f, -1, 1), 3);
        let d = f.downsample();
        assert_eq!((d.w, d.h), (2, 1));
        // (0+1+3+4)/4 = 2, (2+5)/2 = 3.5 → 4 (rounded half up).
        assert_eq!((v(&d, 0, 0), v(&d, 1, 0)), (2, 4));
        assert_eq!(v(&d, 3, 2), 4);
    }
}
