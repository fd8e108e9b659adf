//! The ground-truth cases shared by the tests, the examples and the `register.example` node.

use super::*;
use crate::quadratic::Quadratic;
use inkgraph_raster::Raster;

pub struct QuadCase {
    pub source: Raster,
    pub mask: Raster,
    pub target: Raster,
    pub truth: Quadratic,
    pub outline: Vec<P>,
    pub c: P,
    pub r: f64,
}

/// A known quadratic in the unit frame of the shape: rotation, a ±(25–40) % stretch along
/// a random direction, bend (Q) and twist (m), translation.
pub fn random_truth(rng: &mut Rng) -> Quadratic {
    let th = rng.range(-0.3, 0.3);
    let phi = rng.range(0.0, std::f64::consts::PI);
    let mag = rng.range(0.25, 0.4);
    let k = if rng.unit() < 0.5 {
        1.0 + mag
    } else {
        1.0 - mag
    };
    let (kp, kq) = (k, 1.0 / k.sqrt());
    let (s, c) = phi.sin_cos();
    // R(φ) diag(kp, kq) R(φ)ᵀ
    let u = [
        [c * c * kp + s * s * kq, c * s * (kp - kq)],
        [c * s * (kp - kq), s * s * kp + c * c * kq],
    ];
    let (st, ct) = th.sin_cos();
    let a = [
        [ct * u[0][0] - st * u[1][0], ct * u[0][1] - st * u[1][1]],
        [st * u[0][0] + ct * u[1][0], st * u[0][1] + ct * u[1][1]],
    ];
    let mut q = || rng.range(-0.15, 0.15);
    Quadratic {
        d: [
            [a[0][0], a[0][1], q(), q(), q(), q() * 0.6],
            [a[1][0], a[1][1], q(), q(), q(), q() * 0.6],
        ],
    }
}

pub fn quadratic_case(seed: u64) -> QuadCase {
    let mut rng = Rng(seed);
    let (c, r) = ([128.0, 128.0], 48.0);
    let outline = square(c, r, rng.range(-0.3, 0.3));
    let du = random_truth(&mut rng);
    let truth = Quadratic::from_frame(&du, c, r);
    let source = stroke(256, 256, std::slice::from_ref(&outline), 2.5, seed);
    let mask = fill(256, 256, &outline[..outline.len() - 1], 4.0);
    // The textured outline warped by the truth (the pencil grain moves with it).
    let target = warp_by(&source, |p| truth.apply(p), 1.0);
    QuadCase {
        source,
        mask,
        target,
        truth,
        outline,
        c,
        r,
    }
}

pub struct ArapCase {
    pub source: Raster,
    pub mask: Raster,
    pub target: Raster,
    pub field: BendField,
}

/// A doodle at `size`² under a random bend field whose largest displacement over the
/// shape is at most 20 px.
pub fn arap_case(seed: u64, size: usize) -> ArapCase {
    let mut rng = Rng(seed);
    let s = size as f64;
    let c = [s / 2.0, s / 2.0];
    let (outline, lines) = doodle(c, 0.3 * s, &mut rng);
    let mut field = BendField::random(c, 0.3 * s, &mut rng);
    let mask = fill(size, size, &outline[..outline.len() - 1], 4.0);
    // Scale the field down until its largest displacement over the shape is ≤ 20 px.
    loop {
        let mut worst: f64 = 0.0;
        for y in (0..size).step_by(4) {
            for x in (0..size).step_by(4) {
                if mask.get(x, y, 0) > 0.5 {
                    let p = [x as f64, y as f64];
                    let q = field.apply(p);
                    worst = worst.max((q[0] - p[0]).hypot(q[1] - p[1]));
                }
            }
        }
        if worst <= 20.0 {
            break;
        }
        field.angle *= 0.9;
        field.bend *= 0.9;
        field.t = [field.t[0] * 0.9, field.t[1] * 0.9];
    }
    let source = stroke(size, size, &lines, 2.5, seed);
    let target = warp_by(&source, |p| field.apply(p), 1.0);
    ArapCase {
        source,
        mask,
        target,
        field,
    }
}

/// Two layers: a large back doodle and a smaller front one, opaque paper inside its
/// outline, overlapping it; each moves by its own field; the target is the composite.
pub struct Layered {
    pub back: Raster,
    pub back_mask: Raster,
    pub front: Raster,
    pub front_mask: Raster,
    pub source: Raster,
    pub source_mask: Raster,
    pub target: Raster,
    pub fb: BendField,
    pub ff: BendField,
}

pub fn layered_case(seed: u64) -> Layered {
    let mut rng = Rng(seed);
    let (cb, cf) = ([120.0, 128.0], [172.0, 118.0]);
    let (ob, lb) = doodle(cb, 72.0, &mut rng);
    let (of, lf) = doodle(cf, 40.0, &mut rng);
    let mut fb = BendField::random(cb, 72.0, &mut rng);
    let mut ff = BendField::random(cf, 40.0, &mut rng);
    // Move the layers clearly differently: opposite translations.
    fb.t = [-7.0, 4.0];
    ff.t = [8.0, -6.0];
    fb.bend *= 0.5;
    ff.bend *= 0.5;
    let (w, h) = (256, 256);
    let back = stroke(w, h, &lb, 2.5, seed);
    let front = stroke(w, h, &lf, 2.5, seed + 1);
    let back_mask = fill(w, h, &ob[..ob.len() - 1], 4.0);
    let front_mask = fill(w, h, &of[..of.len() - 1], 4.0);
    let front_fill = fill(w, h, &of[..of.len() - 1], 1.5);
    let source = over(&back, &front, &front_fill);
    let source_mask = Raster::from_fn(w, h, 1, |x, y, p| {
        p[0] = back_mask.get(x, y, 0).max(front_mask.get(x, y, 0))
    });
    let tb = warp_by(&back, |p| fb.apply(p), 1.0);
    let tf = warp_by(&front, |p| ff.apply(p), 1.0);
    let tfill = warp_by(&front_fill, |p| ff.apply(p), 0.0);
    let target = over(&tb, &tf, &tfill);
    Layered {
        back,
        back_mask,
        front,
        front_mask,
        source,
        source_mask,
        target,
        fb,
        ff,
    }
}
