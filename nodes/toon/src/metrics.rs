//! The figures ToonSynth's results are judged by against a ground truth (issue 16's
//! metrics): silhouette IoU and joint position error.

/// Intersection over union of two silhouettes given as per-pixel labels (non-zero is
/// inside). 1 when both are empty.
pub fn silhouette_iou(a: &[u8], b: &[u8]) -> f64 {
    let (i, u) = a.iter().zip(b).fold((0usize, 0usize), |(i, u), (&x, &y)| {
        (i + (x > 0 && y > 0) as usize, u + (x > 0 || y > 0) as usize)
    });
    if u == 0 {
        1.0
    } else {
        i as f64 / u as f64
    }
}

/// Root-mean-square distance between corresponding joints, px.
pub fn joint_rms(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let n = a.len().min(b.len()).max(1);
    (a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt()
}
