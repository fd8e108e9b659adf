//! Spatial median filters (utility): [`median_filter`] over any raster (selection,
//! O(r²) per value) and [`median_filter_u8`] over one 8-bit channel (Huang's sliding
//! histogram, O(r) per value, for the large windows of illumination estimation; on
//! 8-bit levels both give the same medians, which the tests check).

use crate::Raster;
use rayon::prelude::*;

/// Median over a (2r+1)² window per channel, borders clamped.
///
/// Rows run in parallel; each output value depends only on its window, so the result is
/// identical at any thread count. NaN sorts by `total_cmp` (after every number).
pub fn median_filter(src: &Raster, r: usize) -> Raster {
    let (w, h, c) = (src.width, src.height, src.channels);
    let mut out = Raster::new(w, h, c);
    if w == 0 || h == 0 || c == 0 {
        return out;
    }
    out.data
        .par_chunks_mut(w * c)
        .enumerate()
        .for_each(|(y, row)| {
            let mut win = Vec::with_capacity((2 * r + 1) * (2 * r + 1));
            for x in 0..w {
                for k in 0..c {
                    win.clear();
                    for dy in -(r as isize)..=r as isize {
                        for dx in -(r as isize)..=r as isize {
                            let px = src.pixel_clamped(x as isize + dx, y as isize + dy);
                            win.push(px[k]);
                        }
                    }
                    let mid = win.len() / 2;
                    let (_, m, _) = win.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
                    row[x * c + k] = *m;
                }
            }
        });
    out
}

/// Median over a (2r+1)² window of one 8-bit channel (`width * height` values,
/// row-major), borders clamped: Huang's sliding histogram, O(r) per pixel.
///
/// Rows run in parallel; every row restarts its histogram, so the result is identical
/// at any thread count.
pub fn median_filter_u8(src: &[u8], width: usize, height: usize, r: usize) -> Vec<u8> {
    let mut out = vec![0u8; width * height];
    if width == 0 || height == 0 {
        return out;
    }
    let rank = (2 * r + 1) * (2 * r + 1) / 2; // 0-based rank of the median
    let ri = r as isize;
    let clampx = |x: isize| x.clamp(0, width as isize - 1) as usize;
    let clampy = |y: isize| y.clamp(0, height as isize - 1) as usize;
    out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        let mut hist = [0u32; 256];
        for dy in -ri..=ri {
            let yy = clampy(y as isize + dy);
            for dx in -ri..=ri {
                hist[src[yy * width + clampx(dx)] as usize] += 1;
            }
        }
        row[0] = histogram_rank(&hist, rank);
        for x in 1..width {
            let xo = clampx(x as isize - 1 - ri);
            let xn = clampx(x as isize + ri);
            for dy in -ri..=ri {
                let yy = clampy(y as isize + dy);
                hist[src[yy * width + xo] as usize] -= 1;
                hist[src[yy * width + xn] as usize] += 1;
            }
            row[x] = histogram_rank(&hist, rank);
        }
    });
    out
}

/// The value of 0-based rank `rank` in a histogram of 8-bit values.
fn histogram_rank(hist: &[u32; 256], rank: usize) -> u8 {
    let mut acc = 0usize;
    for (v, &h) in hist.iter().enumerate() {
        acc += h as usize;
        if acc > rank {
            return v as u8;
        }
    }
    255
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Deliberately naive: sort the whole clamped window of every value.
    fn naive(src: &Raster, r: usize) -> Raster {
        let mut out = src.clone();
        for y in 0..src.height {
            for x in 0..src.width {
                for k in 0..src.channels {
                    let mut v = Vec::new();
                    for yy in y as isize - r as isize..=y as isize + r as isize {
                        for xx in x as isize - r as isize..=x as isize + r as isize {
                            let cy = yy.max(0).min(src.height as isize - 1) as usize;
                            let cx = xx.max(0).min(src.width as isize - 1) as usize;
                            v.push(src.get(cx, cy, k));
                        }
                    }
                    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
                    out.pixel_mut(x, y)[k] = v[v.len() / 2];
                }
            }
        }
        out
    }

    proptest! {
        #[test]
        fn median_matches_naive(w in 1usize..9, h in 1usize..9, c in 1usize..4, r in 0usize..3,
                                vals in proptest::collection::vec(0u8..=255, 8 * 8 * 3)) {
            let src = Raster::from_fn(w, h, c, |x, y, px| {
                for (k, v) in px.iter_mut().enumerate() {
                    *v = vals[(y * 8 + x) * 3 + k] as f32 / 255.0;
                }
            });
            prop_assert_eq!(median_filter(&src, r), naive(&src, r));
        }
    }

    proptest! {
        /// The histogram filter gives the selection filter's medians on 8-bit levels.
        #[test]
        fn median_u8_matches_the_raster_median(w in 1usize..12, h in 1usize..12, r in 0usize..5,
                                               vals in proptest::collection::vec(0u8..=255, 144)) {
            let src = &vals[..w * h];
            let fast = median_filter_u8(src, w, h, r);
            let levels = Raster::from_fn(w, h, 1, |x, y, px| px[0] = src[y * w + x] as f32 / 255.0);
            let want: Vec<u8> = median_filter(&levels, r).data.iter().map(|&v| crate::to_u8(v)).collect();
            prop_assert_eq!(fast, want);
        }
    }

    #[test]
    fn median_u8_known_answer() {
        // A 3x3 median removes an isolated spike and keeps a 3-pixel-wide bar.
        let (w, h) = (7, 5);
        let mut src = vec![10u8; w * h];
        src[2 * w + 1] = 250;
        for y in 0..h {
            for x in 4..7 {
                src[y * w + x] = 200;
            }
        }
        let out = median_filter_u8(&src, w, h, 1);
        assert_eq!(out[2 * w + 1], 10);
        assert_eq!(out[2 * w + 5], 200);
        assert_eq!(out[2 * w + 2], 10);
    }

    #[test]
    fn median_removes_salt_noise() {
        let mut src = Raster::filled(9, 9, &[0.25]);
        src.pixel_mut(4, 4)[0] = 1.0;
        src.pixel_mut(0, 8)[0] = 1.0;
        assert_eq!(median_filter(&src, 1), Raster::filled(9, 9, &[0.25]));
    }
}
