//! The vote (M-step) of patch-based synthesis (Wexler et al. 2007; StyLit Sec. 4): each target
//! pixel averages the style values that all overlapping target patches assign to it through
//! their nearest-neighbour source patches (source coordinates clamped to the image, matching the
//! replicated padding of the patch distance).

use super::level::Level;
use rayon::prelude::*;

/// Votes the target style (`tw×th×nstyle`, raw units) from the field `nnf`.
pub(crate) fn vote(lv: &Level, nnf: &[[i32; 2]], out: &mut [f32]) {
    let (tw, th, ns, r) = (lv.tw, lv.th, lv.nstyle, lv.r as i32);
    let (sw, sh) = (lv.sw, lv.sh);
    out.par_chunks_mut(tw * ns)
        .enumerate()
        .for_each(|(y, row)| {
            let mut acc = vec![0.0f32; ns];
            for x in 0..tw {
                acc.iter_mut().for_each(|a| *a = 0.0);
                let mut n = 0.0f32;
                for dy in -r..=r {
                    let qy = y as i32 - dy;
                    if qy < 0 || qy >= th as i32 {
                        continue;
                    }
                    for dx in -r..=r {
                        let qx = x as i32 - dx;
                        if qx < 0 || qx >= tw as i32 {
                            continue;
                        }
                        let s = nnf[qy as usize * tw + qx as usize];
                        let sx = (s[0] + dx).clamp(0, sw as i32 - 1) as usize;
                        let sy = (s[1] + dy).clamp(0, sh as i32 - 1) as usize;
                        for (k, a) in acc.iter_mut().enumerate() {
                            *a += lv.src_style(sx, sy, k);
                        }
                        n += 1.0;
                    }
                }
                for k in 0..ns {
                    row[x * ns + k] = acc[k] / n;
                }
            }
        });
}

/// ebsynth's stop criterion: the target pixels whose patch overlaps a pixel whose style moved by
/// more than `threshold` 8-bit levels (max over channels) between `old` and `new`.
pub(crate) fn active_mask(
    old: &[f32],
    new: &[f32],
    tw: usize,
    th: usize,
    ns: usize,
    r: usize,
    threshold: f32,
) -> Vec<bool> {
    let changed: Vec<bool> = old
        .par_chunks(ns)
        .zip(new.par_chunks(ns))
        .map(|(a, b)| {
            a.iter()
                .zip(b)
                .any(|(x, y)| (x - y).abs() * 255.0 > threshold)
        })
        .collect();
    // Separable dilation by r (box).
    let mut horiz = vec![false; tw * th];
    horiz.par_chunks_mut(tw).enumerate().for_each(|(y, row)| {
        for (x, o) in row.iter_mut().enumerate() {
            let x0 = x.saturating_sub(r);
            let x1 = (x + r).min(tw - 1);
            *o = changed[y * tw + x0..=y * tw + x1].iter().any(|&c| c);
        }
    });
    let mut out = vec![false; tw * th];
    out.par_chunks_mut(tw).enumerate().for_each(|(y, row)| {
        let y0 = y.saturating_sub(r);
        let y1 = (y + r).min(th - 1);
        for (x, o) in row.iter_mut().enumerate() {
            *o = (y0..=y1).any(|yy| horiz[yy * tw + x]);
        }
    });
    out
}
