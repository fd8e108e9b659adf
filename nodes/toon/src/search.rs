//! Search and vote over sub-sequences of skeletal poses (ToonSynth §3.2, Fig. 5).
//!
//! For every target frame `k` the *search* finds the source frame `i` whose sub-sequence
//! `S_o[i−N ..= i+N]` is nearest to `T_o[k−N ..= k+N]` by the pose distance of Kovar et
//! al. 2002: the summed squared distances between the point clouds of the joints'
//! positions over the window, after removing global translation (the clouds' centroids are
//! aligned, which is the optimal translation). Windows are clamped at the clip's ends.
//! The *vote* then gives target frame `k`, from every target window `k'` covering it, the
//! source frame `i(k') + (k − k')`, with equal weights.

use crate::rig::Motion2;
use crate::ToonError;

/// Frames of the window around `k`, clamped to `0..len`.
fn window(k: usize, n: usize, len: usize) -> impl Iterator<Item = usize> {
    let k = k as i64;
    (k - n as i64..=k + n as i64).map(move |f| f.clamp(0, len as i64 - 1) as usize)
}

/// A window's points, centred on their centroid.
fn cloud(m: &Motion2, k: usize, n: usize) -> Vec<[f64; 2]> {
    let mut pts: Vec<[f64; 2]> = window(k, n, m.frames.len())
        .flat_map(|f| m.frames[f].iter().copied())
        .collect();
    let c = pts.iter().fold([0.0; 2], |a, p| [a[0] + p[0], a[1] + p[1]]);
    let c = [c[0] / pts.len() as f64, c[1] / pts.len() as f64];
    for p in &mut pts {
        p[0] -= c[0];
        p[1] -= c[1];
    }
    pts
}

/// Kovar et al.'s distance between source window `i` and target window `k`.
pub fn distance(src: &Motion2, i: usize, tgt: &Motion2, k: usize, n: usize) -> f64 {
    let (a, b) = (cloud(src, i, n), cloud(tgt, k, n));
    a.iter()
        .zip(&b)
        .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
        .sum()
}

fn check(src: &Motion2, tgt: &Motion2) -> Result<(), ToonError> {
    crate::rig::same_topology(&src.skeleton, &tgt.skeleton)?;
    for (name, m) in [("source", src), ("target", tgt)] {
        if m.frames.is_empty() {
            return Err(ToonError::Frames {
                input: name.into(),
                detail: "has no frames".into(),
            });
        }
    }
    Ok(())
}

/// The search step: per target frame, the nearest source frame and its distance (ties go
/// to the earliest source frame).
pub fn search(src: &Motion2, tgt: &Motion2, n: usize) -> Result<Vec<(usize, f64)>, ToonError> {
    check(src, tgt)?;
    let srcs: Vec<Vec<[f64; 2]>> = (0..src.frames.len()).map(|i| cloud(src, i, n)).collect();
    Ok((0..tgt.frames.len())
        .map(|k| {
            let b = cloud(tgt, k, n);
            let mut best = (0, f64::INFINITY);
            for (i, a) in srcs.iter().enumerate() {
                let d: f64 = a
                    .iter()
                    .zip(&b)
                    .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
                    .sum();
                if d < best.1 {
                    best = (i, d);
                }
            }
            best
        })
        .collect())
}

/// The vote step: per target frame, the source frames covering it with their weights
/// (summing to 1, sorted by source frame).
pub fn vote(matches: &[usize], n: usize, src_len: usize) -> Vec<Vec<(usize, f64)>> {
    let len = matches.len();
    (0..len)
        .map(|k| {
            let mut got: Vec<(usize, usize)> = Vec::new();
            let (lo, hi) = (k.saturating_sub(n), (k + n).min(len - 1));
            for (kp, &m) in matches.iter().enumerate().take(hi + 1).skip(lo) {
                let f = (m as i64 + k as i64 - kp as i64).clamp(0, src_len as i64 - 1) as usize;
                match got.iter_mut().find(|(s, _)| *s == f) {
                    Some(e) => e.1 += 1,
                    None => got.push((f, 1)),
                }
            }
            got.sort_by_key(|e| e.0);
            let total = (hi - lo + 1) as f64;
            got.into_iter()
                .map(|(f, c)| (f, c as f64 / total))
                .collect()
        })
        .collect()
}
