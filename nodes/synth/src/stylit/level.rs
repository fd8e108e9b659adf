//! Per-level feature buffers and the patch distance.
//!
//! All guide and style channels of a pixel are stored contiguously as `u16` ([`super::feat`]),
//! and the weighted patch SSD of StyLit (Fišer et al. 2016, Sec. 4, the guided energy)
//! `Σ_pixels Σ_c w_c (255·(a_c − b_c))²` is `Σ (s_j (qa_j − qb_j))²` over `p` flat runs of
//! `p · C` values (one run per patch row), `s_j = 255·sqrt(w_c)·step_c` for the channel `c` of
//! element `j`. The per-element scale is precomputed for one row, so the loop is a plain
//! difference–scale–square–accumulate the compiler vectorises. Both buffers are padded with
//! replicated edges, so every pixel of either image is a patch centre with a full patch.

use super::feat::{Feat, Quant};
use rayon::prelude::*;

/// `Σ_j (sc_j (a_j − b_j))²` with 8 independent accumulators reduced in a fixed tree, so every
/// build (and the AVX2 variant below) sums in the same order.
#[inline(always)]
fn diff_sq(a: &[u16], b: &[u16], sc: &[f32]) -> f32 {
    let mut s = [0.0f32; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let cs = sc.chunks_exact(8);
    let mut t = 0.0f32;
    for ((x, y), w) in ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .zip(cs.remainder())
    {
        let d = (*x as i32 - *y as i32) as f32 * w;
        t += d * d;
    }
    for ((x, y), w) in ca.zip(cb).zip(cs) {
        for k in 0..8 {
            let d = (x[k] as i32 - y[k] as i32) as f32 * w[k];
            s[k] += d * d;
        }
    }
    ((s[0] + s[4]) + (s[1] + s[5])) + ((s[2] + s[6]) + (s[3] + s[7])) + t
}

/// Geometry of one patch comparison (strides in `u16` values).
#[derive(Clone, Copy)]
pub(crate) struct Geom {
    pub p: usize,
    pub row_len: usize,
    pub s_stride: usize,
    pub t_stride: usize,
}

#[inline(always)]
fn ssd_body(
    g: Geom,
    src: &[u16],
    tgt: &[u16],
    sc: &[f32],
    s_off: usize,
    t_off: usize,
    bound: f32,
) -> f32 {
    let mut acc = 0.0f32;
    let sc = &sc[..g.row_len];
    for dy in 0..g.p {
        let a = &src[s_off + dy * g.s_stride..s_off + dy * g.s_stride + g.row_len];
        let b = &tgt[t_off + dy * g.t_stride..t_off + dy * g.t_stride + g.row_len];
        acc += diff_sq(a, b, sc);
        if acc >= bound {
            return acc;
        }
    }
    acc
}

pub(crate) fn ssd_generic(
    g: Geom,
    src: &[u16],
    tgt: &[u16],
    sc: &[f32],
    s_off: usize,
    t_off: usize,
    bound: f32,
) -> f32 {
    ssd_body(g, src, tgt, sc, s_off, t_off, bound)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn ssd_avx2_inner(
    g: Geom,
    src: &[u16],
    tgt: &[u16],
    sc: &[f32],
    s_off: usize,
    t_off: usize,
    bound: f32,
) -> f32 {
    ssd_body(g, src, tgt, sc, s_off, t_off, bound)
}

#[cfg(target_arch = "x86_64")]
fn ssd_avx2(
    g: Geom,
    src: &[u16],
    tgt: &[u16],
    sc: &[f32],
    s_off: usize,
    t_off: usize,
    bound: f32,
) -> f32 {
    // SAFETY: only selected by `select_ssd` after `is_x86_feature_detected!("avx2")`; the body
    // is safe code (bounds-checked slices), the attribute only widens the instruction set.
    unsafe { ssd_avx2_inner(g, src, tgt, sc, s_off, t_off, bound) }
}

pub(crate) type SsdFn = fn(Geom, &[u16], &[u16], &[f32], usize, usize, f32) -> f32;

/// The SSD kernel for this CPU. Both variants use the same 8-lane accumulation order, so they
/// return bit-identical sums.
pub(crate) fn select_ssd() -> SsdFn {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            return ssd_avx2;
        }
    }
    ssd_generic
}

/// One pyramid level: the source features (guides then style), the target features (guides,
/// then the current style estimate) and the distance's per-element scales.
pub(crate) struct Level<'a> {
    /// Patch radius (`p / 2`); at most the buffers' padding.
    pub r: usize,
    /// Feature channels per pixel (guides then style).
    pub c: usize,
    pub nstyle: usize,
    pub sw: usize,
    pub sh: usize,
    pub src: &'a Feat,
    pub tw: usize,
    pub th: usize,
    pub tgt: &'a mut Feat,
    pub quant: &'a Quant,
    /// `255·sqrt(w_c)·step_c` for each element of one patch row (`p · c`).
    row_scale: Vec<f32>,
    pub geom: Geom,
    pub ssd_fn: SsdFn,
}

impl<'a> Level<'a> {
    /// `scale[c] = 255·sqrt(w_c)` per feature channel; `src` and `tgt` padded by at least `p/2`.
    pub fn new(
        p: usize,
        src: &'a Feat,
        tgt: &'a mut Feat,
        quant: &'a Quant,
        scale: &[f32],
        nstyle: usize,
    ) -> Level<'a> {
        let r = p / 2;
        let c = src.c;
        assert!(
            src.pad >= r && tgt.pad >= r && tgt.c == c,
            "feature buffers too small a pad"
        );
        let row_scale = (0..p * c)
            .map(|j| scale[j % c] * quant.step[j % c])
            .collect();
        Level {
            r,
            c,
            nstyle,
            sw: src.w,
            sh: src.h,
            src,
            tw: tgt.w,
            th: tgt.h,
            geom: Geom {
                p,
                row_len: p * c,
                s_stride: src.pw() * c,
                t_stride: tgt.pw() * c,
            },
            tgt,
            quant,
            row_scale,
            ssd_fn: select_ssd(),
        }
    }

    /// Writes the current target style estimate (`tw×th×nstyle`, raw values) into the target
    /// features, quantised, and refreshes the padding.
    pub fn set_target_style(&mut self, style: &[f32]) {
        let (c, ns, tw) = (self.c, self.nstyle, self.tw);
        let ng = c - ns;
        let pad = self.tgt.pad;
        let pw = self.tgt.pw();
        let quant = self.quant;
        self.tgt
            .data
            .par_chunks_mut(pw * c)
            .skip(pad)
            .take(self.th)
            .enumerate()
            .for_each(|(y, row)| {
                for x in 0..tw {
                    let s = &style[(y * tw + x) * ns..(y * tw + x + 1) * ns];
                    let d = &mut row[(x + pad) * c + ng..(x + pad) * c + c];
                    for (k, (q, &v)) in d.iter_mut().zip(s).enumerate() {
                        *q = quant.quantise(ng + k, v);
                    }
                }
            });
        self.tgt.fill_border();
    }

    /// Style channel `k` of source pixel `(x, y)`, dequantised.
    #[inline]
    pub fn src_style(&self, x: usize, y: usize, k: usize) -> f32 {
        let ng = self.c - self.nstyle;
        self.quant.value(
            ng + k,
            self.src.data[self.src.at(x as isize, y as isize) + ng + k],
        )
    }

    /// Is `(x, y)` a valid source patch centre (any source pixel)?
    #[inline]
    pub fn valid_src(&self, x: i32, y: i32) -> bool {
        x >= 0 && y >= 0 && x < self.sw as i32 && y < self.sh as i32
    }

    /// Clamps a point to the valid source centres.
    #[inline]
    pub fn clamp_src(&self, x: i32, y: i32) -> [i32; 2] {
        [
            x.clamp(0, self.sw as i32 - 1),
            y.clamp(0, self.sh as i32 - 1),
        ]
    }

    /// Number of valid source patch centres.
    pub fn valid_src_count(&self) -> usize {
        self.sw * self.sh
    }

    /// Weighted SSD between the target patch centred at `t` and the source patch centred at
    /// `s`; stops early (returning a value ≥ `bound`) once the partial sum reaches `bound`.
    #[inline]
    pub fn ssd(&self, t: [i32; 2], s: [i32; 2], bound: f32) -> f32 {
        let r = self.r as isize;
        let s_off = self.src.at(s[0] as isize - r, s[1] as isize - r);
        let t_off = self.tgt.at(t[0] as isize - r, t[1] as isize - r);
        (self.ssd_fn)(
            self.geom,
            &self.src.data,
            &self.tgt.data,
            &self.row_scale,
            s_off,
            t_off,
            bound,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The distance written out directly: every pixel, every channel, in `f64`.
    fn naive(g: Geom, c: usize, src: &[u16], tgt: &[u16], sc: &[f32], so: usize, to: usize) -> f64 {
        let mut acc = 0.0f64;
        for dy in 0..g.p {
            for dx in 0..g.p {
                for k in 0..c {
                    let a = src[so + dy * g.s_stride + dx * c + k] as f64;
                    let b = tgt[to + dy * g.t_stride + dx * c + k] as f64;
                    let d = (a - b) * sc[dx * c + k] as f64;
                    acc += d * d;
                }
            }
        }
        acc
    }

    proptest! {
        #[test]
        fn ssd_matches_naive_reference(
            p in prop::sample::select(vec![3usize, 5, 7]),
            c in 1usize..20,
            seed in any::<u64>(),
            bounded in any::<bool>(),
        ) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
            let (sw, tw) = (p + 3, p + 5);
            let src: Vec<u16> = (0..sw * (p + 2) * c).map(|_| rng.gen()).collect();
            let tgt: Vec<u16> = (0..tw * (p + 1) * c).map(|_| rng.gen()).collect();
            let chan: Vec<f32> = (0..c).map(|_| rng.gen_range(0.0..0.05)).collect();
            let sc: Vec<f32> = (0..p * c).map(|j| chan[j % c]).collect();
            let g = Geom { p, row_len: p * c, s_stride: sw * c, t_stride: tw * c };
            let (so, to) = (rng.gen_range(0..3) * c + sw * c, rng.gen_range(0..5) * c);
            let want = naive(g, c, &src, &tgt, &sc, so, to);
            let bound = if bounded { (want * 0.5) as f32 } else { f32::INFINITY };
            let got = ssd_generic(g, &src, &tgt, &sc, so, to, bound);
            if bounded {
                // Early termination: a value at or above the bound, never above the full sum.
                prop_assert!(got >= bound && got as f64 <= want * (1.0 + 1e-5) + 1e-3, "{got} vs {want}, bound {bound}");
            } else {
                prop_assert!((got as f64 - want).abs() <= 1e-5 * want + 1e-3, "{got} vs {want}");
            }
            // The variant picked for this CPU sums in the same order: bit-identical.
            prop_assert_eq!(select_ssd()(g, &src, &tgt, &sc, so, to, bound).to_bits(), got.to_bits());
        }
    }
}
