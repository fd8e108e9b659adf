//! Generated pencil drawings with known deformations, for the registration tests, the
//! examples and the `register.example` node: polylines stroked with a grainy pencil, and
//! targets made by warping them through a known forward map with its own Newton inverse
//! (so the pencil grain moves with the drawing). Utility; no paper.

mod cases;
pub use cases::*;

use inkgraph_raster::Raster;
use std::f64::consts::PI;

pub type P = [f64; 2];

/// Deterministic per-pixel hash noise in [0, 1).
pub fn hash01(x: i64, y: i64, seed: u64) -> f64 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ seed.wrapping_mul(0x1656_67B1_9E37_79F9);
    h ^= h >> 31;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 27;
    h = h.wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^= h >> 31;
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in [0, 1): bilinear interpolation of hash values on a `cell`-px grid
/// (a pencil grain that survives blurring and downsampling).
pub fn value_noise(x: f64, y: f64, cell: f64, seed: u64) -> f64 {
    let (gx, gy) = (x / cell, y / cell);
    let (x0, y0) = (gx.floor(), gy.floor());
    let (fx, fy) = (gx - x0, gy - y0);
    let (i, j) = (x0 as i64, y0 as i64);
    let v = |a: i64, b: i64| hash01(a, b, seed);
    let top = v(i, j) * (1.0 - fx) + v(i + 1, j) * fx;
    let bot = v(i, j + 1) * (1.0 - fx) + v(i + 1, j + 1) * fx;
    top * (1.0 - fy) + bot * fy
}

/// Solves `f(p) = q` by Newton's method with a central-difference Jacobian, started one
/// fixed-point step from `q` (an independent inverse for generating warped targets).
pub fn invert(f: &impl Fn(P) -> P, q: P) -> Option<P> {
    let fq = f(q);
    let mut p = [2.0 * q[0] - fq[0], 2.0 * q[1] - fq[1]];
    for _ in 0..50 {
        let r = f(p);
        let (ex, ey) = (r[0] - q[0], r[1] - q[1]);
        if ex.hypot(ey) < 1e-9 {
            return Some(p);
        }
        let h = 1e-4;
        let (a, b) = (f([p[0] + h, p[1]]), f([p[0] - h, p[1]]));
        let (c, d) = (f([p[0], p[1] + h]), f([p[0], p[1] - h]));
        let j = [
            [(a[0] - b[0]) / (2.0 * h), (c[0] - d[0]) / (2.0 * h)],
            [(a[1] - b[1]) / (2.0 * h), (c[1] - d[1]) / (2.0 * h)],
        ];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if det.abs() < 1e-12 {
            return None;
        }
        p[0] -= (j[1][1] * ex - j[0][1] * ey) / det;
        p[1] -= (-j[1][0] * ex + j[0][0] * ey) / det;
    }
    None
}

/// `img` deformed by the forward map `f`: `out(q) = img(f⁻¹(q))` (bilinear), `fill` where
/// the preimage falls outside the image or does not exist.
pub fn warp_by(img: &Raster, f: impl Fn(P) -> P, fill: f32) -> Raster {
    Raster::from_fn(
        img.width,
        img.height,
        img.channels,
        |x, y, px| match invert(&f, [x as f64, y as f64]) {
            Some(p)
                if p[0] >= -0.5
                    && p[1] >= -0.5
                    && p[0] <= img.width as f64 - 0.5
                    && p[1] <= img.height as f64 - 0.5 =>
            {
                inkgraph_raster::sample_bilinear(img, p[0] as f32, p[1] as f32, px)
            }
            _ => px.fill(fill),
        },
    )
}

/// A small deterministic generator (splitmix64).
pub struct Rng(pub u64);
impl Rng {
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        hash01(self.0 as i64, 17, 3)
    }
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
}

fn seg_dist(p: P, a: P, b: P) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
}

/// Strokes polylines onto white paper (one channel): a pencil of `width` px whose
/// darkness has per-pixel grain (darkness 0.55–1.0).
pub fn stroke(w: usize, h: usize, lines: &[Vec<P>], width: f64, seed: u64) -> Raster {
    let mut dist = vec![f64::INFINITY; w * h];
    let r = width / 2.0 + 1.0;
    for line in lines {
        for s in line.windows(2) {
            let (a, b) = (s[0], s[1]);
            let x0 = (a[0].min(b[0]) - r).floor().max(0.0) as usize;
            let y0 = (a[1].min(b[1]) - r).floor().max(0.0) as usize;
            let x1 = ((a[0].max(b[0]) + r).ceil() as usize).min(w.saturating_sub(1));
            let y1 = ((a[1].max(b[1]) + r).ceil() as usize).min(h.saturating_sub(1));
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let d = seg_dist([x as f64, y as f64], a, b);
                    let i = y * w + x;
                    if d < dist[i] {
                        dist[i] = d;
                    }
                }
            }
        }
    }
    Raster::from_fn(w, h, 1, |x, y, px| {
        let cover = (width / 2.0 + 0.5 - dist[y * w + x]).clamp(0.0, 1.0);
        let grain = 0.55 + 0.45 * value_noise(x as f64, y as f64, 2.5, seed);
        px[0] = (1.0 - cover * grain) as f32;
    })
}

/// Even-odd point-in-polygon.
pub fn inside(poly: &[P], p: P) -> bool {
    let mut c = false;
    let n = poly.len();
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

/// The filled polygon, dilated by `pad` px (one channel, 1 inside).
pub fn fill(w: usize, h: usize, poly: &[P], pad: f64) -> Raster {
    Raster::from_fn(w, h, 1, |x, y, px| {
        let p = [x as f64, y as f64];
        let near = pad > 0.0
            && (0..poly.len()).any(|i| seg_dist(p, poly[i], poly[(i + 1) % poly.len()]) <= pad);
        px[0] = (inside(poly, p) || near) as u8 as f32;
    })
}

/// A closed polyline sampled every ≈ `step` px from a parametric curve on [0, 1).
pub fn closed(f: impl Fn(f64) -> P, n: usize) -> Vec<P> {
    let mut v: Vec<P> = (0..n).map(|i| f(i as f64 / n as f64)).collect();
    v.push(v[0]);
    v
}

/// A square outline of half-side `r` around `c`, rotated by `rot`, sampled densely.
pub fn square(c: P, r: f64, rot: f64) -> Vec<P> {
    let (s, co) = rot.sin_cos();
    closed(
        |t| {
            let k = (t * 4.0).floor();
            let f = t * 4.0 - k;
            let (x, y) = match k as i32 {
                0 => (-1.0 + 2.0 * f, -1.0),
                1 => (1.0, -1.0 + 2.0 * f),
                2 => (1.0 - 2.0 * f, 1.0),
                _ => (-1.0, 1.0 - 2.0 * f),
            };
            [c[0] + r * (co * x - s * y), c[1] + r * (s * x + co * y)]
        },
        1600,
    )
}

/// A circle outline.
pub fn circle(c: P, r: f64) -> Vec<P> {
    closed(
        |t| {
            [
                c[0] + r * (2.0 * PI * t).cos(),
                c[1] + r * (2.0 * PI * t).sin(),
            ]
        },
        1600,
    )
}

/// A cartoon-like drawing: a wobbly closed outline around `c` (mean radius `r`) and a few
/// open interior strokes. Returns (outline, all lines).
pub fn doodle(c: P, r: f64, rng: &mut Rng) -> (Vec<P>, Vec<Vec<P>>) {
    let (a2, a3, p2, p3) = (
        rng.range(0.05, 0.15),
        rng.range(0.03, 0.1),
        rng.range(0.0, 6.3),
        rng.range(0.0, 6.3),
    );
    let outline = closed(
        |t| {
            let th = 2.0 * PI * t;
            let rr = r * (1.0 + a2 * (2.0 * th + p2).sin() + a3 * (3.0 * th + p3).sin());
            [c[0] + rr * th.cos(), c[1] + 0.85 * rr * th.sin()]
        },
        2000,
    );
    let mut lines = vec![outline.clone()];
    for _ in 0..5 {
        let (ox, oy) = (rng.range(-0.5, 0.5) * r, rng.range(-0.45, 0.45) * r);
        let (ang, len, bend) = (
            rng.range(0.0, PI),
            rng.range(0.25, 0.5) * r,
            rng.range(-0.3, 0.3),
        );
        let line: Vec<P> = (0..=200)
            .map(|i| {
                let s = i as f64 / 200.0 - 0.5;
                let (dx, dy) = (ang.cos(), ang.sin());
                let off = bend * len * (1.0 - 4.0 * s * s);
                [
                    c[0] + ox + len * s * dx - off * dy,
                    c[1] + oy + len * s * dy + off * dx,
                ]
            })
            .collect();
        lines.push(line);
    }
    (outline, lines)
}

/// A smooth ARAP-like forward map around `c`: a rotation that varies smoothly across the
/// shape (a bend) plus a translation; `scale` is the shape's size.
#[derive(Debug, Clone, Copy)]
pub struct BendField {
    pub c: P,
    pub scale: f64,
    pub angle: f64,
    pub bend: f64,
    pub dir: f64,
    pub t: P,
}

impl BendField {
    pub fn random(c: P, scale: f64, rng: &mut Rng) -> BendField {
        BendField {
            c,
            scale,
            angle: rng.range(-0.2, 0.2),
            bend: rng.range(-0.06, 0.06),
            dir: rng.range(0.0, PI),
            t: [rng.range(-8.0, 8.0), rng.range(-8.0, 8.0)],
        }
    }
    pub fn apply(&self, p: P) -> P {
        let (x, y) = (p[0] - self.c[0], p[1] - self.c[1]);
        let along = (x * self.dir.cos() + y * self.dir.sin()) / self.scale;
        let a = self.angle + self.bend * along;
        let (s, co) = a.sin_cos();
        [
            self.c[0] + co * x - s * y + self.t[0],
            self.c[1] + s * x + co * y + self.t[1],
        ]
    }
}

pub fn map_lines(lines: &[Vec<P>], f: impl Fn(P) -> P) -> Vec<Vec<P>> {
    lines
        .iter()
        .map(|l| l.iter().map(|&p| f(p)).collect())
        .collect()
}

/// Paints `top` (a layer drawn on white) over `base` inside `mask` (the layer is opaque
/// paper inside its outline).
pub fn over(base: &Raster, top: &Raster, mask: &Raster) -> Raster {
    let mut out = base.clone();
    for i in 0..out.data.len() {
        if mask.data[i] > 0.5 {
            out.data[i] = top.data[i];
        }
    }
    out
}
