//! Block matching of the pushing phase (Sýkora et al. 2009 §3.2): the control point's
//! neighbourhood in the source is compared by SSD with shifted neighbourhoods in the target,
//! within a search radius.
//!
//! The target is sampled in the point's current local frame (`centre + frame · v`, `frame`
//! the local rotation of the lattice or the Jacobian of the quadratic), so a block that has
//! turned or stretched is still compared with its own content. Pixels of the source block
//! outside the source mask do not count (ToonSynth §3.1: a layer matches only its own
//! pixels, so an occluding layer does not pull it).

use inkgraph_raster::{sample_bilinear, Raster};

/// The source neighbourhood of one control point: `(2·half + 1)²` samples around its rest
/// position, and which of them lie inside the mask.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceBlock {
    pub half: usize,
    pub values: Vec<f32>,
    pub inside: Vec<bool>,
    /// Number of samples inside the mask.
    pub count: usize,
    /// Variance of the samples inside the mask (0 for a flat block, which cannot be
    /// matched).
    pub variance: f64,
    /// Least sample inside the mask (on a distance image: how far the block is from ink).
    pub min: f32,
    /// Structure tensor `Σ ∇v ∇vᵀ` of the block (central differences inside the mask),
    /// normalized to unit trace (zero for a flat block): which directions the block can
    /// locate. A straight line constrains only its normal (the aperture problem).
    pub tensor: [[f64; 2]; 2],
}

impl SourceBlock {
    /// A block with no sample inside the mask (it never pushes).
    pub fn empty(half: usize) -> SourceBlock {
        let n = (2 * half + 1) * (2 * half + 1);
        SourceBlock {
            half,
            values: vec![0.0; n],
            inside: vec![false; n],
            count: 0,
            variance: 0.0,
            min: f32::INFINITY,
            tensor: [[0.0; 2]; 2],
        }
    }

    /// Samples one-channel `src` (and `mask`, inside where > 0.5) at `centre + (i, j)` for
    /// `i, j ∈ [−half, half]`.
    pub fn new(src: &Raster, mask: &Raster, centre: [f64; 2], half: usize) -> SourceBlock {
        let side = 2 * half + 1;
        let mut values = Vec::with_capacity(side * side);
        let mut inside = Vec::with_capacity(side * side);
        let h = half as f64;
        let mut px = [0.0f32];
        let mut at = |img: &Raster, x: f32, y: f32| {
            if img.channels == 1 {
                bilinear1(img, x, y)
            } else {
                sample_bilinear(img, x, y, &mut px);
                px[0]
            }
        };
        for j in 0..side {
            for i in 0..side {
                let (x, y) = (centre[0] + i as f64 - h, centre[1] + j as f64 - h);
                values.push(at(src, x as f32, y as f32));
                let inb = x > -0.5
                    && y > -0.5
                    && x < src.width as f64 - 0.5
                    && y < src.height as f64 - 0.5;
                inside.push(inb && at(mask, x as f32, y as f32) > 0.5);
            }
        }
        let count = inside.iter().filter(|&&b| b).count();
        let variance = if count == 0 {
            0.0
        } else {
            let vals = values
                .iter()
                .zip(&inside)
                .filter(|(_, &b)| b)
                .map(|(&v, _)| v as f64);
            let mean = vals.clone().sum::<f64>() / count as f64;
            vals.map(|v| (v - mean) * (v - mean)).sum::<f64>() / count as f64
        };
        let min = values
            .iter()
            .zip(&inside)
            .filter(|(_, &b)| b)
            .map(|(&v, _)| v)
            .fold(f32::INFINITY, f32::min);
        let tensor = structure_tensor(&values, &inside, side);
        SourceBlock {
            half,
            values,
            inside,
            count,
            variance,
            min,
            tensor,
        }
    }
}

fn structure_tensor(values: &[f32], inside: &[bool], side: usize) -> [[f64; 2]; 2] {
    let mut g = [[0.0f64; 2]; 2];
    for j in 1..side.saturating_sub(1) {
        for i in 1..side - 1 {
            let k = j * side + i;
            if !(inside[k - 1] && inside[k + 1] && inside[k - side] && inside[k + side]) {
                continue;
            }
            let gx = 0.5 * (values[k + 1] - values[k - 1]) as f64;
            let gy = 0.5 * (values[k + side] - values[k - side]) as f64;
            g[0][0] += gx * gx;
            g[0][1] += gx * gy;
            g[1][1] += gy * gy;
        }
    }
    let tr = g[0][0] + g[1][1];
    if tr <= 0.0 {
        return [[0.0; 2]; 2];
    }
    [[g[0][0] / tr, g[0][1] / tr], [g[0][1] / tr, g[1][1] / tr]]
}

/// The best shift of a block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockMatch {
    /// Integer shift `d` (in the local frame) with the least SSD.
    pub shift: [i32; 2],
    /// Sub-pixel refinement of `shift` by a parabola through the SSD of its neighbours
    /// along each axis (each within ±0.5; 0 without refinement).
    pub refine: [f64; 2],
    /// The least SSD.
    pub ssd: f64,
}

/// The position `centre + frame · v`.
#[inline]
pub fn frame_point(centre: [f64; 2], frame: [[f64; 2]; 2], v: [f64; 2]) -> [f64; 2] {
    [
        centre[0] + frame[0][0] * v[0] + frame[0][1] * v[1],
        centre[1] + frame[1][0] * v[0] + frame[1][1] * v[1],
    ]
}

/// SSD of `block` against one-channel `target` sampled at `centre + frame · (u + d)` for
/// every shift `d ∈ [−radius, radius]²`, row-major in `d` (`(2·radius + 1)²` values).
pub fn ssd_surface(
    block: &SourceBlock,
    target: &Raster,
    centre: [f64; 2],
    frame: [[f64; 2]; 2],
    radius: usize,
) -> Vec<f64> {
    let (h, r) = (block.half as i64, radius as i64);
    let wr = h + r;
    let ws = (2 * wr + 1) as usize;
    // The target window, sampled once at every integer v ∈ [−(h+r), h+r]².
    let win = window(target, centre, frame, wr);
    let side = (2 * h + 1) as usize;
    let ds = (2 * r + 1) as usize;
    // The block's inside samples and their offsets in the window, in row-major order.
    let (vals, offs): (Vec<f32>, Vec<usize>) = (0..side * side)
        .filter(|&k| block.inside[k])
        .map(|k| (block.values[k], (k / side) * ws + k % side))
        .unzip();
    ssd_rows(&vals, &offs, &win, ws, ds)
}

/// The SSD of samples `vals` at window offsets `offs` for every shift of a `ds × ds`
/// range, row-major. For each row of shifts, all `ds` shifts at once: each sample adds
/// its squared difference to every shift of the row (contiguous in the window, so the
/// inner loop vectorizes). Every shift still sums its samples in order, in f64, so the
/// result is the same as summing shift by shift.
fn ssd_rows(vals: &[f32], offs: &[usize], win: &[f32], ws: usize, ds: usize) -> Vec<f64> {
    let mut out = vec![0.0f64; ds * ds];
    for dy in 0..ds {
        let acc = &mut out[dy * ds..(dy + 1) * ds];
        for (&v, &o) in vals.iter().zip(offs) {
            let row = &win[dy * ws + o..dy * ws + o + ds];
            for (a, &w) in acc.iter_mut().zip(row) {
                let e = (v - w) as f64;
                *a += e * e;
            }
        }
    }
    out
}

/// The target window of [`ssd_surface`]: `target` sampled at `centre + frame · v` for
/// every integer `v ∈ [−w, w]²`, row-major. The same values as
/// [`inkgraph_raster::sample_bilinear`] (same arithmetic, without its per-call floor and
/// slice overheads, which dominated the small search radii).
fn window(target: &Raster, centre: [f64; 2], frame: [[f64; 2]; 2], w: i64) -> Vec<f32> {
    let ws = (2 * w + 1) as usize;
    let mut win = vec![0.0f32; ws * ws];
    if target.channels != 1 {
        let mut px = vec![0.0f32; target.channels];
        for (k, o) in win.iter_mut().enumerate() {
            let v = [(k % ws) as f64 - w as f64, (k / ws) as f64 - w as f64];
            let p = frame_point(centre, frame, v);
            sample_bilinear(target, p[0] as f32, p[1] as f32, &mut px);
            *o = px[0];
        }
        return win;
    }
    for (j, row) in win.chunks_exact_mut(ws).enumerate() {
        for (i, o) in row.iter_mut().enumerate() {
            let v = [i as f64 - w as f64, j as f64 - w as f64];
            let p = frame_point(centre, frame, v);
            *o = bilinear1(target, p[0] as f32, p[1] as f32);
        }
    }
    win
}

/// `floor` without a library call (exact: every f32 of magnitude ≥ 2²³ is an integer;
/// zeros, NaN and those take the library's path, keeping the sign of zero).
#[inline]
fn floor_f32(x: f32) -> f32 {
    if x == 0.0 || x.is_nan() || x.abs() >= 8_388_608.0 {
        return x.floor();
    }
    let t = x as i32 as f32;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// Bilinear sample of a one-channel raster with a replicated border, in the arithmetic of
/// [`inkgraph_raster::sample_bilinear`].
#[inline]
pub(crate) fn bilinear1(img: &Raster, x: f32, y: f32) -> f32 {
    let (x0, y0) = (floor_f32(x), floor_f32(y));
    let (fx, fy) = (x - x0, y - y0);
    let (xi, yi) = (x0 as isize, y0 as isize);
    let (w, h) = (img.width as isize, img.height as isize);
    let (xa, xb) = (
        xi.clamp(0, w - 1) as usize,
        (xi + 1).clamp(0, w - 1) as usize,
    );
    let (ya, yb) = (
        yi.clamp(0, h - 1) as usize,
        (yi + 1).clamp(0, h - 1) as usize,
    );
    let (ra, rb) = (ya * img.width, yb * img.width);
    let d = &img.data;
    let (p00, p10, p01, p11) = (d[ra + xa], d[ra + xb], d[rb + xa], d[rb + xb]);
    let top = p00 + (p10 - p00) * fx;
    let bot = p01 + (p11 - p01) * fx;
    top + (bot - top) * fy
}

/// [`ssd_surface`] where the target is partly hidden (a layer behind others, ToonSynth
/// §3.1): only the block's samples whose target position is visible (`hidden`, one
/// channel, the target's size, ≤ 0.5) at every shift of the search count, so all shifts
/// compare the same samples, and the SSD is divided by their number. Returns the surface
/// and that number; with fewer than a quarter of the block's square counted (the rule of
/// [`crate::arap`]'s informative blocks), the surface is `+∞` everywhere.
pub fn ssd_surface_visible(
    block: &SourceBlock,
    target: &Raster,
    hidden: &Raster,
    centre: [f64; 2],
    frame: [[f64; 2]; 2],
    radius: usize,
) -> (Vec<f64>, usize) {
    let (h, r) = (block.half as i64, radius as i64);
    let wr = h + r;
    let ws = (2 * wr + 1) as usize;
    let side = (2 * h + 1) as usize;
    let ds = (2 * r + 1) as usize;
    let covered = window(hidden, centre, frame, wr);
    // Hidden window pixels, as a summed-area table (ws + 1)².
    let mut sat = vec![0u32; (ws + 1) * (ws + 1)];
    for j in 0..ws {
        for i in 0..ws {
            let c = u32::from(covered[j * ws + i] > 0.5);
            sat[(j + 1) * (ws + 1) + i + 1] =
                c + sat[j * (ws + 1) + i + 1] + sat[(j + 1) * (ws + 1) + i] - sat[j * (ws + 1) + i];
        }
    }
    // Sample k at window offset (i, j) meets the shifts at (i..i+ds, j..j+ds).
    let seen = |i: usize, j: usize| {
        let at = |a: usize, b: usize| sat[b * (ws + 1) + a];
        at(i + ds, j + ds) + at(i, j) == at(i, j + ds) + at(i + ds, j)
    };
    let (vals, offs): (Vec<f32>, Vec<usize>) = (0..side * side)
        .filter(|&k| block.inside[k] && seen(k % side, k / side))
        .map(|k| (block.values[k], (k / side) * ws + k % side))
        .unzip();
    let n = vals.len();
    if n * 4 < side * side {
        return (vec![f64::INFINITY; ds * ds], n);
    }
    let win = window(target, centre, frame, wr);
    let mut surf = ssd_rows(&vals, &offs, &win, ws, ds);
    surf.iter_mut().for_each(|v| *v /= n as f64);
    (surf, n)
}

/// [`best_shift`] against a partly hidden target ([`ssd_surface_visible`]): the match
/// and the number of samples it counted. `None` when no shift sees enough of the block.
pub fn best_shift_visible(
    block: &SourceBlock,
    target: &Raster,
    hidden: &Raster,
    centre: [f64; 2],
    frame: [[f64; 2]; 2],
    radius: usize,
    subpixel: bool,
) -> Option<(BlockMatch, usize)> {
    if block.count == 0 {
        return None;
    }
    let (surf, seen) = ssd_surface_visible(block, target, hidden, centre, frame, radius);
    let m = argmin(&surf, radius, subpixel);
    m.ssd.is_finite().then_some((m, seen))
}

/// The least-SSD shift of `block` (ties: the shorter shift, then the first in row-major
/// order), optionally refined to sub-pixel. `None` for a block with no pixel inside.
pub fn best_shift(
    block: &SourceBlock,
    target: &Raster,
    centre: [f64; 2],
    frame: [[f64; 2]; 2],
    radius: usize,
    subpixel: bool,
) -> Option<BlockMatch> {
    if block.count == 0 {
        return None;
    }
    let surf = ssd_surface(block, target, centre, frame, radius);
    Some(argmin(&surf, radius, subpixel))
}

/// Least entry of a row-major `(2r+1)²` SSD surface, ties to the shorter shift then the
/// first; with `subpixel`, a parabola through each axis' neighbours refines it.
pub fn argmin(surf: &[f64], radius: usize, subpixel: bool) -> BlockMatch {
    let ds = 2 * radius + 1;
    let r = radius as i32;
    let mut best = (f64::INFINITY, i32::MAX, 0usize);
    for (k, &s) in surf.iter().enumerate() {
        let (dx, dy) = ((k % ds) as i32 - r, (k / ds) as i32 - r);
        let len = dx * dx + dy * dy;
        if s < best.0 || (s == best.0 && len < best.1) {
            best = (s, len, k);
        }
    }
    let k = best.2;
    let (ix, iy) = (k % ds, k / ds);
    let mut refine = [0.0; 2];
    if subpixel {
        let para = |a: f64, b: f64, c: f64| {
            let den = a - 2.0 * b + c;
            // A neighbour that saw too little of the block (+∞) gives no parabola.
            if den > 0.0 && den.is_finite() {
                (0.5 * (a - c) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        };
        if ix > 0 && ix + 1 < ds {
            refine[0] = para(surf[k - 1], surf[k], surf[k + 1]);
        }
        if iy > 0 && iy + 1 < ds {
            refine[1] = para(surf[k - ds], surf[k], surf[k + ds]);
        }
    }
    BlockMatch {
        shift: [ix as i32 - r, iy as i32 - r],
        refine,
        ssd: best.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The former loop: shift by shift, each summing its inside samples in row-major order.
    fn shift_by_shift(
        block: &SourceBlock,
        target: &Raster,
        centre: [f64; 2],
        frame: [[f64; 2]; 2],
        radius: usize,
    ) -> Vec<f64> {
        let (h, r) = (block.half as i64, radius as i64);
        let wr = h + r;
        let ws = (2 * wr + 1) as usize;
        let mut win = vec![0.0f32; ws * ws];
        let mut px = [0.0f32];
        for j in 0..ws {
            for i in 0..ws {
                let v = [i as f64 - wr as f64, j as f64 - wr as f64];
                let p = frame_point(centre, frame, v);
                sample_bilinear(target, p[0] as f32, p[1] as f32, &mut px);
                win[j * ws + i] = px[0];
            }
        }
        let side = (2 * h + 1) as usize;
        let ds = (2 * r + 1) as usize;
        let mut out = vec![0.0f64; ds * ds];
        for dy in 0..ds {
            for dx in 0..ds {
                let mut s = 0.0f64;
                for j in 0..side {
                    let row = (j + dy) * ws + dx;
                    for i in 0..side {
                        let k = j * side + i;
                        if block.inside[k] {
                            let e = (block.values[k] - win[row + i]) as f64;
                            s += e * e;
                        }
                    }
                }
                out[dy * ds + dx] = s;
            }
        }
        out
    }

    /// Deliberately naive: for every shift, sample every block pixel's target position
    /// afresh and sum; pick the minimum by scanning shifts ordered by length.
    fn naive(
        block: &SourceBlock,
        target: &Raster,
        centre: [f64; 2],
        frame: [[f64; 2]; 2],
        radius: i32,
    ) -> ([i32; 2], f64) {
        let h = block.half as i32;
        let side = (2 * h + 1) as usize;
        let mut shifts = Vec::new();
        for dy in -radius..=radius {
            for dx in -radius..=radius {
                shifts.push([dx, dy]);
            }
        }
        // Stable sort by length keeps row-major order among equal lengths.
        shifts.sort_by_key(|d| d[0] * d[0] + d[1] * d[1]);
        let mut best = ([0, 0], f64::INFINITY);
        for d in shifts {
            let mut s = 0.0f64;
            for j in -h..=h {
                for i in -h..=h {
                    let k = (j + h) as usize * side + (i + h) as usize;
                    if !block.inside[k] {
                        continue;
                    }
                    let v = [(i + d[0]) as f64, (j + d[1]) as f64];
                    let p = frame_point(centre, frame, v);
                    let mut px = [0.0f32];
                    sample_bilinear(target, p[0] as f32, p[1] as f32, &mut px);
                    let e = (block.values[k] - px[0]) as f64;
                    s += e * e;
                }
            }
            if s < best.1 {
                best = (d, s);
            }
        }
        best
    }

    fn image(w: usize, h: usize, vals: &[u8]) -> Raster {
        Raster::from_fn(w, h, 1, |x, y, p| {
            p[0] = vals[(y * w + x) % vals.len()] as f32 / 255.0
        })
    }

    proptest! {
        #[test]
        fn block_matching_matches_naive(
            vals in proptest::collection::vec(0u8..=255, 64),
            tvals in proptest::collection::vec(0u8..=255, 64),
            mvals in proptest::collection::vec(0u8..4, 64),
            cx in 0.0f64..15.0, cy in 0.0f64..15.0, tx in -2.0f64..17.0, ty in -2.0f64..17.0,
            angle in -1.0f64..1.0, scale in 0.7f64..1.4,
            half in 0usize..4, radius in 0usize..4,
        ) {
            let src = image(16, 16, &vals);
            // Quantized target values make exact SSD ties likely, which exercises the tie rule.
            let tgt = image(16, 16, &tvals.iter().map(|v| v / 64 * 64).collect::<Vec<_>>());
            let mask = Raster::from_fn(16, 16, 1, |x, y, p| p[0] = (mvals[(y * 16 + x) % 64] > 0) as u8 as f32);
            let block = SourceBlock::new(&src, &mask, [cx.round(), cy.round()], half);
            let (s, c) = angle.sin_cos();
            let frame = [[scale * c, -scale * s], [scale * s, scale * c]];
            let got = best_shift(&block, &tgt, [tx, ty], frame, radius, false);
            if block.count == 0 {
                prop_assert!(got.is_none());
            } else {
                let got = got.unwrap();
                let (d, ssd) = naive(&block, &tgt, [tx, ty], frame, radius as i32);
                prop_assert_eq!(got.shift, d);
                prop_assert!((got.ssd - ssd).abs() <= 1e-9 * ssd.max(1.0));
            }
        }

        /// The row-at-once surface is bit-identical to summing shift by shift (so the
        /// registrations' results did not change with it).
        #[test]
        fn the_surface_is_bit_identical_to_the_shift_by_shift_sum(
            vals in proptest::collection::vec(0u8..=255, 64),
            tvals in proptest::collection::vec(0u8..=255, 64),
            mvals in proptest::collection::vec(0u8..4, 64),
            cx in 0.0f64..15.0, cy in 0.0f64..15.0, tx in -2.0f64..17.0, ty in -2.0f64..17.0,
            angle in -1.0f64..1.0, half in 0usize..6, radius in 0usize..7,
        ) {
            let src = image(16, 16, &vals);
            let tgt = image(16, 16, &tvals);
            let mask = Raster::from_fn(16, 16, 1, |x, y, p| p[0] = (mvals[(y * 16 + x) % 64] > 0) as u8 as f32);
            let block = SourceBlock::new(&src, &mask, [cx, cy], half);
            let (s, c) = angle.sin_cos();
            let frame = [[c, -s], [s, c]];
            let a = ssd_surface(&block, &tgt, [tx, ty], frame, radius);
            let b = shift_by_shift(&block, &tgt, [tx, ty], frame, radius);
            prop_assert_eq!(a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), b.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
        }
    }

    proptest! {
        /// The window sampler gives the raster crate's bilinear samples bit for bit.
        #[test]
        fn the_fast_bilinear_sample_is_the_raster_crates(
            vals in proptest::collection::vec(0u8..=255, 35),
            x in -9.0f32..16.0, y in -9.0f32..14.0,
        ) {
            let img = image(7, 5, &vals);
            let mut px = [0.0f32];
            sample_bilinear(&img, x, y, &mut px);
            prop_assert_eq!(bilinear1(&img, x, y).to_bits(), px[0].to_bits());
            for v in [x.round(), -0.0, 1e9, -1e9] {
                sample_bilinear(&img, v, y, &mut px);
                prop_assert_eq!(bilinear1(&img, v, y).to_bits(), px[0].to_bits());
            }
        }
    }

    proptest! {
        /// Against a naive version: each shift sums, over the inside samples whose target
        /// position is uncovered at every shift (each position sampled afresh), the squared
        /// differences, divided by their number.
        #[test]
        fn the_visible_surface_matches_naive(
            vals in proptest::collection::vec(0u8..=255, 64),
            tvals in proptest::collection::vec(0u8..=255, 64),
            hx in 0usize..20, hy in 0usize..20, hw in 0usize..10,
            cx in 3.0f64..13.0, cy in 3.0f64..13.0, tx in 0.0f64..16.0, ty in 0.0f64..16.0,
            angle in -1.0f64..1.0, half in 1usize..4, radius in 0usize..3,
        ) {
            let src = image(16, 16, &vals);
            let tgt = image(16, 16, &tvals);
            let mask = Raster::filled(16, 16, &[1.0]);
            let hidden = Raster::from_fn(16, 16, 1, |x, y, p| {
                p[0] = f32::from(u8::from((hx..hx + hw).contains(&x) && (hy..hy + hw).contains(&y)));
            });
            let block = SourceBlock::new(&src, &mask, [cx.round(), cy.round()], half);
            let (s, c) = angle.sin_cos();
            let frame = [[c, -s], [s, c]];
            let (got, n) = ssd_surface_visible(&block, &tgt, &hidden, [tx, ty], frame, radius);
            let (h, r) = (half as i32, radius as i32);
            let side = 2 * half + 1;
            let mut px = [0.0f32];
            let mut at = |img: &Raster, v: [f64; 2]| {
                let p = frame_point([tx, ty], frame, v);
                sample_bilinear(img, p[0] as f32, p[1] as f32, &mut px);
                px[0]
            };
            let mut keep = Vec::new();
            for j in -h..=h {
                for i in -h..=h {
                    let k = (j + h) as usize * side + (i + h) as usize;
                    let seen = (-r..=r).all(|dy| (-r..=r).all(|dx| {
                        at(&hidden, [(i + dx) as f64, (j + dy) as f64]) <= 0.5
                    }));
                    if block.inside[k] && seen {
                        keep.push((i, j, k));
                    }
                }
            }
            prop_assert_eq!(n, keep.len());
            for dy in -r..=r {
                for dx in -r..=r {
                    let g = got[((dy + r) * (2 * r + 1) + dx + r) as usize];
                    if keep.len() * 4 < side * side {
                        prop_assert!(g == f64::INFINITY);
                        continue;
                    }
                    let sum: f64 = keep.iter().map(|&(i, j, k)| {
                        let e = (block.values[k] - at(&tgt, [(i + dx) as f64, (j + dy) as f64])) as f64;
                        e * e
                    }).sum();
                    let want = sum / keep.len() as f64;
                    prop_assert!((g - want).abs() <= 1e-9 * want.max(1.0), "{} vs {}", g, want);
                }
            }
        }
    }

    #[test]
    fn a_shifted_smooth_image_is_found_with_subpixel_precision() {
        let f = |x: f64, y: f64| (0.5 + 0.4 * ((x * 0.21).sin() * (y * 0.17).cos())) as f32;
        let src = Raster::from_fn(40, 40, 1, |x, y, p| p[0] = f(x as f64, y as f64));
        let (sx, sy) = (2.3, -1.6);
        let tgt = Raster::from_fn(40, 40, 1, |x, y, p| p[0] = f(x as f64 - sx, y as f64 - sy));
        let mask = Raster::filled(40, 40, &[1.0]);
        let block = SourceBlock::new(&src, &mask, [20.0, 20.0], 6);
        let m = best_shift(
            &block,
            &tgt,
            [20.0, 20.0],
            [[1.0, 0.0], [0.0, 1.0]],
            4,
            true,
        )
        .unwrap();
        assert_eq!(m.shift, [2, -2]);
        let est = [
            m.shift[0] as f64 + m.refine[0],
            m.shift[1] as f64 + m.refine[1],
        ];
        assert!(
            (est[0] - sx).abs() < 0.15 && (est[1] - sy).abs() < 0.15,
            "{est:?}"
        );
    }
}
