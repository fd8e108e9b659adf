//! Small plane geometry: polygons, separating-axis overlap, angles (the ⊖ of thesis ch. 5
//! Eq. 5–6, with the symmetry-aware variant of §5.2 "Data augmentation").

use std::f64::consts::{PI, TAU};

/// A point or vector in pixels.
pub type P = [f64; 2];

/// Signed area (positive when counter-clockwise in y-down pixels, i.e. x turning to y).
pub fn area(poly: &[P]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0
}

/// Area centroid of a simple polygon (the vertex mean if it has no area).
pub fn centroid(poly: &[P]) -> P {
    let a = area(poly);
    let n = poly.len();
    if a.abs() < 1e-12 {
        let s = poly
            .iter()
            .fold([0.0; 2], |s, p| [s[0] + p[0], s[1] + p[1]]);
        return [s[0] / n as f64, s[1] / n as f64];
    }
    let mut c = [0.0; 2];
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        let k = p[0] * q[1] - q[0] * p[1];
        c[0] += (p[0] + q[0]) * k;
        c[1] += (p[1] + q[1]) * k;
    }
    [c[0] / (6.0 * a), c[1] / (6.0 * a)]
}

/// The first vertex where a polygon turns the other way (None if convex). Collinear
/// vertices are allowed.
pub fn non_convex_vertex(poly: &[P]) -> Option<usize> {
    let n = poly.len();
    let sign = area(poly).signum();
    (0..n).find(|&i| {
        let (a, b, c) = (poly[(i + n - 1) % n], poly[i], poly[(i + 1) % n]);
        let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        cross * sign < -1e-9 * (1.0 + cross.abs())
    })
}

/// `R(angle)·p + c` for every point.
pub fn place(local: &[P], c: P, angle: f64) -> Vec<P> {
    let (s, co) = angle.sin_cos();
    local
        .iter()
        .map(|p| [c[0] + co * p[0] - s * p[1], c[1] + s * p[0] + co * p[1]])
        .collect()
}

fn project(poly: &[P], axis: P) -> (f64, f64) {
    poly.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            let d = p[0] * axis[0] + p[1] * axis[1];
            (lo.min(d), hi.max(d))
        })
}

fn edge_normals(poly: &[P]) -> Vec<P> {
    let n = poly.len();
    let m = if n == 2 { 1 } else { n };
    (0..m)
        .filter_map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let l = dx.hypot(dy);
            (l > 1e-12).then(|| [-dy / l, dx / l])
        })
        .collect()
}

/// Penetration depth of two convex polygons (a segment is a 2-vertex polygon) by the
/// separating-axis test: None when they are apart or only touch (≤ 0.01 px).
pub fn convex_overlap(a: &[P], b: &[P]) -> Option<f64> {
    let mut depth = f64::INFINITY;
    for axis in edge_normals(a).into_iter().chain(edge_normals(b)) {
        let (a0, a1) = project(a, axis);
        let (b0, b1) = project(b, axis);
        depth = depth.min((a1 - b0).min(b1 - a0));
        if depth <= 0.01 {
            return None;
        }
    }
    Some(depth)
}

/// The deepest penetration of a convex polygon by any segment of a polyline (0 if none).
pub fn polyline_penetration(poly: &[P], line: &[P]) -> f64 {
    line.windows(2)
        .filter_map(|s| convex_overlap(poly, s))
        .fold(0.0, f64::max)
}

/// `a` wrapped into (−π, π].
pub fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r > PI {
        r - TAU
    } else {
        r
    }
}

/// The smallest difference `a ⊖ b` (thesis Eq. 5); with rotational symmetry of order
/// `n ≥ 1`, angles `k·2π/n` apart count as equal (§5.2). Order 0 (a circle) gives 0.
pub fn angle_diff(a: f64, b: f64, n: u32) -> f64 {
    match n {
        0 => 0.0,
        1 => wrap(a - b),
        n => {
            let period = TAU / n as f64;
            let r = (a - b).rem_euclid(period);
            if r > period / 2.0 {
                r - period
            } else {
                r
            }
        }
    }
}

/// Distance from `p` to the segment `ab`.
pub fn seg_dist(p: P, a: P, b: P) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn square_is_convex_and_arrow_is_not() {
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert_eq!(non_convex_vertex(&sq), None);
        let arrow = [[0.0, 0.0], [2.0, 1.0], [4.0, 0.0], [2.0, 3.0]];
        assert_eq!(non_convex_vertex(&arrow), Some(1));
        let mut rev = sq;
        rev.reverse();
        assert_eq!(non_convex_vertex(&rev), None);
    }

    #[test]
    fn overlap_of_shifted_squares_is_the_shift() {
        let sq = |x: f64| vec![[x, 0.0], [x + 10.0, 0.0], [x + 10.0, 10.0], [x, 10.0]];
        assert!((convex_overlap(&sq(0.0), &sq(7.0)).unwrap() - 3.0).abs() < 1e-12);
        assert_eq!(convex_overlap(&sq(0.0), &sq(10.0)), None);
        assert_eq!(convex_overlap(&sq(0.0), &sq(12.0)), None);
        let ground = [[-50.0, 9.0], [50.0, 9.0]];
        assert!((polyline_penetration(&sq(0.0), &ground) - 1.0).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn angle_diff_is_the_nearest_equivalent(a in -10.0f64..10.0, b in -10.0f64..10.0, n in 1u32..6) {
            let d = angle_diff(a, b, n);
            let period = TAU / n as f64;
            // Naive: the smallest |a − b − k·period| over k.
            let best = (-40..40)
                .map(|k| (a - b - k as f64 * period).abs())
                .fold(f64::INFINITY, f64::min);
            prop_assert!((d.abs() - best).abs() < 1e-9);
        }

        #[test]
        fn centroid_of_a_placed_polygon_is_its_position(c0 in -50.0f64..50.0, c1 in -50.0f64..50.0, ang in -4.0f64..4.0) {
            let local = vec![[-3.0, -2.0], [5.0, -2.0], [5.0, 4.0], [-3.0, 4.0]];
            let lc = centroid(&local);
            let local: Vec<P> = local.iter().map(|p| [p[0] - lc[0], p[1] - lc[1]]).collect();
            let c = centroid(&place(&local, [c0, c1], ang));
            prop_assert!((c[0] - c0).abs() < 1e-9 && (c[1] - c1).abs() < 1e-9);
        }
    }
}
