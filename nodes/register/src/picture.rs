//! Pictures people can read of registrations and morphs (utility; no paper): a drawing's
//! ink over a grey target, a deformed lattice drawn over the target, displacement fields
//! as a colour wheel, and strips of images side by side. All outputs are RGB in `[0, 1]`.

use crate::warp::Field;
use inkgraph_raster::Raster;

/// Ink darker than this (after [`Raster::luminance`]) is carried by [`splat`].
const INK: f32 = 0.8;

/// One channel: the raster itself, or its luminance (the first channel if it has two).
fn grey(img: &Raster) -> Raster {
    match img.channels {
        1 => img.clone(),
        2 => img.select_channels(&[0]),
        _ => img.luminance(),
    }
}

/// The target in light grey with the ink of `ink` (dark where drawn) in red, upscaled by
/// `k`. Both are read as grey; `ink` must have the target's size.
pub fn overlay(target: &Raster, ink: &Raster, k: usize) -> Raster {
    let (t, i) = (grey(target), grey(ink));
    let rgb = Raster::from_fn(t.width, t.height, 3, |x, y, p| {
        let g = 0.35 + 0.65 * t.get(x, y, 0);
        let a = if x < i.width && y < i.height {
            (1.0 - i.get(x, y, 0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        p[0] = g * (1.0 - a) + a * 0.85;
        p[1] = g * (1.0 - a) + a * 0.1;
        p[2] = g * (1.0 - a) + a * 0.1;
    });
    upscale(&rgb, k)
}

/// Nearest-neighbour upscale by an integer factor `k ≥ 1`.
pub fn upscale(img: &Raster, k: usize) -> Raster {
    let k = k.max(1);
    Raster::from_fn(img.width * k, img.height * k, img.channels, |x, y, p| {
        p.copy_from_slice(img.pixel(x / k, y / k))
    })
}

/// Draws the segment `a`–`b` (output pixels) in `colour` on an RGB canvas.
pub fn line(img: &mut Raster, a: [f64; 2], b: [f64; 2], colour: [f32; 3]) {
    if !(a.iter().chain(&b).all(|v| v.is_finite())) {
        return;
    }
    let n = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).clamp(1, 1 << 16);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let (x, y) = (
            (a[0] + t * (b[0] - a[0])).round(),
            (a[1] + t * (b[1] - a[1])).round(),
        );
        if x >= 0.0 && y >= 0.0 && (x as usize) < img.width && (y as usize) < img.height {
            img.pixel_mut(x as usize, y as usize)
                .copy_from_slice(&colour);
        }
    }
}

/// The unique edges of `triangles`, in first-seen order; with `axis_aligned`, only those
/// horizontal or vertical in `rest` (a lattice's squares without their diagonals).
pub fn mesh_edges(
    rest: &[[f64; 2]],
    triangles: &[[u32; 3]],
    axis_aligned: bool,
) -> Vec<[usize; 2]> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for t in triangles {
        for e in 0..3 {
            let (a, b) = (t[e] as usize, t[(e + 1) % 3] as usize);
            if a >= rest.len() || b >= rest.len() || !seen.insert((a.min(b), a.max(b))) {
                continue;
            }
            let (p, q) = (rest[a], rest[b]);
            if !axis_aligned || p[0] == q[0] || p[1] == q[1] {
                out.push([a, b]);
            }
        }
    }
    out
}

/// Draws `edges` between `positions` (pixels) on a canvas upscaled by `k`, in `colour`.
pub fn draw_edges(
    canvas: &mut Raster,
    positions: &[[f64; 2]],
    edges: &[[usize; 2]],
    k: usize,
    colour: [f32; 3],
) {
    let s = |p: [f64; 2]| [k as f64 * p[0] + 0.5, k as f64 * p[1] + 0.5];
    for &[a, b] in edges {
        if a < positions.len() && b < positions.len() {
            line(canvas, s(positions[a]), s(positions[b]), colour);
        }
    }
}

/// The ink of `source` (pixels darker than 0.8, read as grey) carried forward through a
/// point map `target_from_source` onto white paper of `width × height` (each ink pixel
/// lands on its nearest target pixel; the darkest wins).
pub fn splat(
    source: &Raster,
    width: usize,
    height: usize,
    target_from_source: impl Fn([f64; 2]) -> Option<[f64; 2]>,
) -> Raster {
    let src = grey(source);
    let mut out = Raster::filled(width, height, &[1.0]);
    for y in 0..src.height {
        for x in 0..src.width {
            let v = src.get(x, y, 0);
            if v >= INK {
                continue;
            }
            let Some(q) = target_from_source([x as f64, y as f64]) else {
                continue;
            };
            let (qx, qy) = (q[0].round(), q[1].round());
            if qx >= 0.0 && qy >= 0.0 && (qx as usize) < width && (qy as usize) < height {
                let o = out.pixel_mut(qx as usize, qy as usize);
                o[0] = o[0].min(v);
            }
        }
    }
    out
}

/// A displacement field as a colour wheel: direction to hue, length / `max` to
/// saturation (white: no displacement).
pub fn wheel(f: &Field, max: f32) -> Raster {
    let max = if max > 0.0 && max.is_finite() {
        max
    } else {
        1.0
    };
    Raster::from_fn(f.width, f.height, 3, |x, y, px| {
        let d = f.at(x, y);
        let s = (d[0].hypot(d[1]) / max).min(1.0);
        let h = (d[1].atan2(d[0]) / std::f32::consts::TAU).rem_euclid(1.0) * 6.0;
        let c = |n: f32| {
            let k = (n + h) % 6.0;
            1.0 - s * (k.min(4.0 - k).clamp(0.0, 1.0))
        };
        px.copy_from_slice(&[c(5.0), c(3.0), c(1.0)]);
    })
}

/// An image as RGB: grey replicated (the first channel of two), RGB(A) kept (alpha
/// dropped).
pub fn to_rgb(r: &Raster) -> Raster {
    match r.channels {
        1 | 2 => Raster::from_fn(r.width, r.height, 3, |x, y, px| px.fill(r.get(x, y, 0))),
        3 => r.clone(),
        _ => r.select_channels(&[0, 1, 2]),
    }
}

/// RGB images side by side, top-aligned, with a 4-pixel white gap.
pub fn strip(parts: &[Raster]) -> Raster {
    let parts: Vec<Raster> = parts.iter().map(to_rgb).collect();
    let h = parts.iter().map(|p| p.height).max().unwrap_or(1).max(1);
    let w = (parts.iter().map(|p| p.width + 4).sum::<usize>()).saturating_sub(4);
    let mut out = Raster::filled(w.max(1), h, &[1.0, 1.0, 1.0]);
    let mut x0 = 0;
    for p in &parts {
        for y in 0..p.height {
            for x in 0..p.width {
                out.pixel_mut(x0 + x, y).copy_from_slice(p.pixel(x, y));
            }
        }
        x0 += p.width + 4;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wheel_is_white_at_rest_and_saturated_at_max() {
        let f = Field::from_fn(3, 1, |x, _| [x as f32 * 4.0, 0.0]);
        let w = wheel(&f, 8.0);
        assert_eq!(w.pixel(0, 0), &[1.0, 1.0, 1.0]);
        // +x at full length: red hue, fully saturated.
        assert_eq!(w.pixel(2, 0), &[1.0, 0.0, 0.0]);
        let half = w.pixel(1, 0);
        assert!((half[0] - 1.0).abs() < 1e-6 && (half[1] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn splat_carries_ink_through_the_map_and_only_ink() {
        let src = Raster::from_fn(8, 8, 1, |x, y, p| {
            p[0] = if (x, y) == (2, 3) { 0.2 } else { 0.9 }
        });
        let out = splat(&src, 8, 8, |p| Some([p[0] + 3.0, p[1] + 1.0]));
        for y in 0..8 {
            for x in 0..8 {
                let want = if (x, y) == (5, 4) { 0.2 } else { 1.0 };
                assert_eq!(out.get(x, y, 0), want, "({x}, {y})");
            }
        }
    }

    #[test]
    fn lattice_edges_skip_the_diagonals_once_each() {
        let rest = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let tris = [[0, 1, 2], [0, 2, 3]];
        assert_eq!(mesh_edges(&rest, &tris, false).len(), 5);
        assert_eq!(
            mesh_edges(&rest, &tris, true),
            vec![[0, 1], [1, 2], [2, 3], [3, 0]]
        );
    }

    #[test]
    fn strip_places_parts_with_gaps() {
        let a = Raster::filled(2, 3, &[0.0]);
        let b = Raster::filled(1, 1, &[0.5, 0.5, 0.5]);
        let s = strip(&[a, b]);
        assert_eq!((s.width, s.height, s.channels), (7, 3, 3));
        assert_eq!(s.pixel(1, 2), &[0.0; 3]);
        assert_eq!(s.pixel(3, 0), &[1.0; 3]);
        assert_eq!(s.pixel(6, 0), &[0.5; 3]);
        assert_eq!(s.pixel(6, 1), &[1.0; 3]);
    }
}
