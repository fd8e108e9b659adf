//! Drawing: proxy frames (each body's outline at a chosen resolution, thesis ch. 5 §4
//! "proxy geometry"), masks, onion skins.

use inkgraph_raster::Raster;

use crate::geom::{seg_dist, P};
use crate::trajectory::Trajectory;

/// Vertices of a circle outline in proxy frames.
pub const CIRCLE_VERTICES: usize = 96;

/// Coverage of a `width` px line at distance `d` (antialiased by one pixel).
fn cover(d: f64, width: f64) -> f64 {
    (width / 2.0 + 0.5 - d).clamp(0.0, 1.0)
}

/// Distance of every pixel to the nearest of `lines` (within `reach` px; ∞ beyond).
fn distances(w: usize, h: usize, lines: &[Vec<P>], reach: f64) -> Vec<f64> {
    let mut dist = vec![f64::INFINITY; w * h];
    for line in lines {
        for s in line.windows(2) {
            let (a, b) = (s[0], s[1]);
            let x0 = (a[0].min(b[0]) - reach).floor().max(0.0) as usize;
            let y0 = (a[1].min(b[1]) - reach).floor().max(0.0) as usize;
            let x1 = ((a[0].max(b[0]) + reach).ceil().max(0.0) as usize).min(w - 1);
            let y1 = ((a[1].max(b[1]) + reach).ceil().max(0.0) as usize).min(h - 1);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let d = seg_dist([x as f64, y as f64], a, b);
                    let i = y * w + x;
                    dist[i] = dist[i].min(d);
                }
            }
        }
    }
    dist
}

/// Dark lines on white paper (one channel): clean strokes of `width` px.
pub fn ink(w: usize, h: usize, lines: &[Vec<P>], width: f64) -> Raster {
    let dist = distances(w, h, lines, width / 2.0 + 1.0);
    Raster::from_fn(w, h, 1, |x, y, px| {
        px[0] = (1.0 - cover(dist[y * w + x], width)) as f32
    })
}

/// A closed polyline (first vertex repeated at the end).
pub fn closed(poly: &[P]) -> Vec<P> {
    let mut v = poly.to_vec();
    if let Some(&p) = poly.first() {
        v.push(p);
    }
    v
}

/// The filled polygon (even-odd), dilated by `pad` px: 1 inside.
pub fn fill(w: usize, h: usize, poly: &[P], pad: f64) -> Raster {
    let lines = [closed(poly)];
    let dist = distances(w, h, &lines, pad + 1.0);
    Raster::from_fn(w, h, 1, |x, y, px| {
        let p = [x as f64, y as f64];
        px[0] = (inside(poly, p) || dist[y * w + x] <= pad) as u8 as f32;
    })
}

/// Even-odd point in polygon.
pub fn inside(poly: &[P], p: P) -> bool {
    let n = poly.len();
    let mut c = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                c = !c;
            }
        }
    }
    c
}

/// Outline of `body` at `frame`, in the pixels of an output `size` (scaled from the scene).
pub fn body_outline(t: &Trajectory, frame: usize, body: usize, size: [usize; 2]) -> Vec<P> {
    let s = t.state(frame, body);
    let k = scale(t, size);
    t.scene.bodies[body]
        .outline_at(s.pos, s.angle, CIRCLE_VERTICES)
        .into_iter()
        .map(|p| [p[0] * k, p[1] * k])
        .collect()
}

/// Output pixels per scene pixel (by width).
pub fn scale(t: &Trajectory, size: [usize; 2]) -> f64 {
    size[0] as f64 / t.scene.size[0] as f64
}

/// The proxy frame: every body's outline (2 px lines, scaled) and, if asked, the
/// obstacles (grey), on white.
pub fn proxy_frame(t: &Trajectory, frame: usize, size: [usize; 2], obstacles: bool) -> Raster {
    let k = scale(t, size);
    let lines: Vec<Vec<P>> = (0..t.bodies())
        .map(|b| closed(&body_outline(t, frame, b, size)))
        .collect();
    let mut img = ink(size[0], size[1], &lines, 2.0 * k.max(0.5));
    if obstacles {
        let obs: Vec<Vec<P>> = t
            .scene
            .obstacles
            .iter()
            .map(|o| o.points.iter().map(|p| [p[0] * k, p[1] * k]).collect())
            .collect();
        let g = ink(size[0], size[1], &obs, 2.0 * k.max(0.5));
        img.data
            .iter_mut()
            .zip(&g.data)
            .for_each(|(a, b)| *a = a.min(0.5 + 0.5 * b));
    }
    img
}

/// Onion skin (thesis Fig. 2): the frames' dark pixels coloured from green (first) to
/// blue (last), darkest wins, over white. All frames must have one size.
pub fn onion_skin(frames: &[Raster]) -> Raster {
    let (w, h) = frames.first().map_or((1, 1), |f| (f.width, f.height));
    let mut out = Raster::filled(w, h, &[1.0, 1.0, 1.0]);
    let n = frames.len().max(2) - 1;
    for (i, f) in frames.iter().enumerate() {
        let t = i as f32 / n as f32;
        let colour = [0.0, 0.7 * (1.0 - t), 0.3 + 0.7 * t];
        for (px, v) in out.data.chunks_exact_mut(3).zip(&f.data) {
            let a = 1.0 - v.clamp(0.0, 1.0);
            if a > 0.05 {
                for c in 0..3 {
                    px[c] = px[c].min(1.0 - a * (1.0 - colour[c]));
                }
            }
        }
    }
    out
}
