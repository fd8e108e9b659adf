//! Quality against ground truth (the figures): silhouette IoU and outline chamfer
//! distance of drawn frames, both read from the images (ink is darker than ½).

use inkgraph_raster::Raster;

/// Ink pixels (value < ½ in channel 0).
fn ink(img: &Raster) -> Vec<bool> {
    (0..img.width * img.height)
        .map(|i| img.data[i * img.channels] < 0.5)
        .collect()
}

/// The silhouette: every pixel not reachable from the border without crossing ink.
pub fn silhouette(img: &Raster) -> Vec<bool> {
    let (w, h) = (img.width, img.height);
    let wall = ink(img);
    let mut outside = vec![false; w * h];
    let mut stack: Vec<usize> = (0..w)
        .flat_map(|x| [x, (h - 1) * w + x])
        .chain((0..h).flat_map(|y| [y * w, y * w + w - 1]))
        .collect();
    while let Some(i) = stack.pop() {
        if outside[i] || wall[i] {
            continue;
        }
        outside[i] = true;
        let (x, y) = (i % w, i / w);
        if x > 0 {
            stack.push(i - 1);
        }
        if x + 1 < w {
            stack.push(i + 1);
        }
        if y > 0 {
            stack.push(i - w);
        }
        if y + 1 < h {
            stack.push(i + w);
        }
    }
    outside.into_iter().map(|o| !o).collect()
}

/// Intersection over union of two silhouettes (1 when both are empty).
pub fn iou(a: &Raster, b: &Raster) -> f64 {
    let (sa, sb) = (silhouette(a), silhouette(b));
    let inter = sa.iter().zip(&sb).filter(|(x, y)| **x && **y).count();
    let union = sa.iter().zip(&sb).filter(|(x, y)| **x || **y).count();
    if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    }
}

/// Outline pixels: silhouette pixels with a 4-neighbour outside it.
fn outline(img: &Raster) -> Vec<[f64; 2]> {
    let (w, h) = (img.width, img.height);
    let s = silhouette(img);
    let at = |x: i64, y: i64| {
        x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h && s[y as usize * w + x as usize]
    };
    let mut out = Vec::new();
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            if at(x, y) && !(at(x - 1, y) && at(x + 1, y) && at(x, y - 1) && at(x, y + 1)) {
                out.push([x as f64, y as f64]);
            }
        }
    }
    out
}

fn mean_nearest(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let d: f64 = a
        .iter()
        .map(|p| {
            b.iter()
                .map(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .sum();
    d / a.len().max(1) as f64
}

/// Symmetric chamfer distance of the silhouettes' outlines (px): the mean of both
/// directions' mean nearest distances. ∞ when only one image has a silhouette.
pub fn chamfer(a: &Raster, b: &Raster) -> f64 {
    let (oa, ob) = (outline(a), outline(b));
    match (oa.is_empty(), ob.is_empty()) {
        (true, true) => 0.0,
        (false, false) => 0.5 * (mean_nearest(&oa, &ob) + mean_nearest(&ob, &oa)),
        _ => f64::INFINITY,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::{closed, ink as draw};

    fn circle(c: [f64; 2], r: f64) -> Raster {
        let pts: Vec<[f64; 2]> = (0..64)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 64.0;
                [c[0] + r * a.cos(), c[1] + r * a.sin()]
            })
            .collect();
        draw(96, 96, &[closed(&pts)], 2.0)
    }

    #[test]
    fn identical_drawings_score_perfectly_and_shifts_score_their_shift() {
        let a = circle([48.0, 48.0], 20.0);
        assert_eq!(iou(&a, &a), 1.0);
        assert_eq!(chamfer(&a, &a), 0.0);
        let b = circle([51.0, 48.0], 20.0);
        let c = chamfer(&a, &b);
        // A 3 px shift of a circle: mean nearest distance 2/π·3 ≈ 1.9 px.
        assert!((c - 6.0 / std::f64::consts::PI).abs() < 0.4, "{c}");
        // Two disks of radius ≈ 21 (the outline's outer edge) 3 px apart.
        let (r, d) = (21.0f64, 3.0f64);
        let inter = 2.0 * r * r * (d / (2.0 * r)).acos() - d / 2.0 * (4.0 * r * r - d * d).sqrt();
        let truth = inter / (2.0 * std::f64::consts::PI * r * r - inter);
        let i = iou(&a, &b);
        assert!((i - truth).abs() < 0.02, "{i} vs {truth}");
    }
}
