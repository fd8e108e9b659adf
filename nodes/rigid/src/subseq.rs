//! Sub-sequences around key events (thesis ch. 5 §4, Fig. 4, and §7: N_i = ⅔·#(e_{i−1},
//! e_{i+1}), overlap ⅔·#(e_i, e_{i+1})) and their motion descriptors for matching (§5.2:
//! arc-length resampling to N samples centred on the key event, the longer trimmed).

use crate::geom::{angle_diff, wrap, P};
use crate::trajectory::Trajectory;

/// One sub-sequence of one body: frames `start..=end` around the key frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SubSeq {
    pub body: usize,
    /// The key event's frame (the middle frame when the body has no event).
    pub key: usize,
    pub start: usize,
    pub end: usize,
    /// Whether `key` is a contact event.
    pub event: bool,
}

impl SubSeq {
    /// Frames in the sub-sequence.
    pub fn len(&self) -> usize {
        self.end - self.start + 1
    }

    /// Never empty (at least the key frame).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Whether `frame` lies in it.
    pub fn contains(&self, frame: usize) -> bool {
        (self.start..=self.end).contains(&frame)
    }
}

/// The sub-sequences of `body`: one per distinct event frame, each reaching ⅔ of the way
/// to the neighbouring events (the first from frame 0, the last to the end), so that
/// N_i = ⅔·#(e_{i−1}, e_{i+1}). With events at both ends of an interval, the parts that
/// reach into it from both sides overlap on ⅓ of it (the paper's two formulas cannot both
/// hold for sub-sequences centred on their events; the length N_i is kept). A body
/// with no event is one sub-sequence over all frames.
pub fn subsequences(t: &Trajectory, body: usize) -> Vec<SubSeq> {
    let n = t.frames();
    let mut keys: Vec<usize> = t.body_events(body).iter().map(|e| e.frame).collect();
    keys.dedup();
    if keys.is_empty() {
        return vec![SubSeq {
            body,
            key: (n - 1) / 2,
            start: 0,
            end: n - 1,
            event: false,
        }];
    }
    let m = keys.len();
    (0..m)
        .map(|i| {
            let k = keys[i];
            let start = if i == 0 {
                0
            } else {
                k - (2 * (k - keys[i - 1]) + 1) / 3
            };
            let end = if i + 1 == m {
                n - 1
            } else {
                k + (2 * (keys[i + 1] - k) + 1) / 3
            };
            SubSeq {
                body,
                key: k,
                start,
                end,
                event: true,
            }
        })
        .collect()
}

/// Stitching weights (§6 "Sub-sequence stitching"): for each frame, the sub-sequences
/// covering it and their weights. In the overlap of i and i + 1 (M frames), frame f at
/// τ = end_i − f + ½ frames from the overlap's end weighs w_i = τ/M and w_{i+1} = 1 − τ/M.
pub fn stitch_weights(subs: &[SubSeq], frame: usize) -> Vec<(usize, f64)> {
    let cover: Vec<usize> = (0..subs.len())
        .filter(|&i| subs[i].contains(frame))
        .collect();
    match cover.as_slice() {
        [i, j] => {
            let m = (subs[*i].end + 1 - subs[*j].start) as f64;
            let tau = subs[*i].end as f64 - frame as f64 + 0.5;
            let w = (tau / m).clamp(0.0, 1.0);
            vec![(*i, w), (*j, 1.0 - w)]
        }
        [i] => vec![(*i, 1.0)],
        _ => cover
            .iter()
            .map(|&i| (i, 1.0 / cover.len() as f64))
            .collect(),
    }
}

/// A sub-sequence's motion resampled by arc length: `n` samples of velocity, direction
/// δ and rotation α, half before the key event (towards `start`) and half after.
#[derive(Debug, Clone, PartialEq)]
pub struct Descriptor {
    pub vel: Vec<P>,
    pub dir: Vec<f64>,
    pub rot: Vec<f64>,
    /// Mean speed over the samples (px/s), for the damping ξ.
    pub mean_speed: f64,
}

/// Cumulative arc length of the centroid path from `key` towards `to` (inclusive).
fn arc(t: &Trajectory, body: usize, key: usize, to: usize) -> Vec<(usize, f64)> {
    let step: i64 = if to >= key { 1 } else { -1 };
    let mut out = vec![(key, 0.0)];
    let mut f = key as i64;
    while f != to as i64 {
        let g = f + step;
        let (a, b) = (t.state(f as usize, body).pos, t.state(g as usize, body).pos);
        let l = out.last().map_or(0.0, |x| x.1) + (b[0] - a[0]).hypot(b[1] - a[1]);
        out.push((g as usize, l));
        f = g;
    }
    out
}

/// Half lengths (arc, before and after the key) of a sub-sequence.
pub fn half_lengths(t: &Trajectory, s: &SubSeq) -> [f64; 2] {
    let b = arc(t, s.body, s.key, s.start);
    let a = arc(t, s.body, s.key, s.end);
    [b.last().map_or(0.0, |x| x.1), a.last().map_or(0.0, |x| x.1)]
}

/// The state interpolated at arc distance `d` along a path from `arc`.
fn sample(t: &Trajectory, body: usize, path: &[(usize, f64)], d: f64) -> (P, f64, f64) {
    let i = path
        .iter()
        .position(|x| x.1 >= d)
        .unwrap_or(path.len() - 1)
        .max(1)
        .min(path.len() - 1);
    let (f0, l0) = path[i.saturating_sub(1)];
    let (f1, l1) = path[i];
    let w = if l1 > l0 {
        ((d - l0) / (l1 - l0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (a, b) = (t.state(f0, body), t.state(f1, body));
    if path.len() == 1 {
        return (a.vel, a.dir, a.rot);
    }
    let vel = [
        a.vel[0] + w * (b.vel[0] - a.vel[0]),
        a.vel[1] + w * (b.vel[1] - a.vel[1]),
    ];
    let dir = wrap(a.dir + w * wrap(b.dir - a.dir));
    let rot = wrap(a.rot + w * wrap(b.rot - a.rot));
    (vel, dir, rot)
}

/// The descriptor of `s` with `n` samples (`n/2` on each side of the key, the key
/// itself the first "after" sample), every `step[side]` px of arc.
pub fn descriptor(t: &Trajectory, s: &SubSeq, n: usize, step: [f64; 2]) -> Descriptor {
    let before = arc(t, s.body, s.key, s.start);
    let after = arc(t, s.body, s.key, s.end);
    let h = n / 2;
    let mut samples: Vec<(P, f64, f64)> = (1..=h)
        .rev()
        .map(|j| sample(t, s.body, &before, j as f64 * step[0]))
        .collect();
    samples.extend((0..n - h).map(|j| sample(t, s.body, &after, j as f64 * step[1])));
    let mean_speed = samples.iter().map(|x| x.0[0].hypot(x.0[1])).sum::<f64>() / n as f64;
    Descriptor {
        vel: samples.iter().map(|x| x.0).collect(),
        dir: samples.iter().map(|x| x.1).collect(),
        rot: samples.iter().map(|x| x.2).collect(),
        mean_speed,
    }
}

/// Arc steps so both sub-sequences fit `n` samples: per side, the shorter half over
/// `n/2` (the longer one is trimmed).
pub fn common_steps(a: [f64; 2], b: [f64; 2], n: usize) -> [f64; 2] {
    let h = (n / 2).max(1) as f64;
    [
        a[0].min(b[0]) / h,
        a[1].min(b[1]) / (n - n / 2).max(1) as f64,
    ]
}

/// Weights of the matching metric (§5.2 Eq. 3, §7: 1, 1, 50).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lambdas {
    pub vel: f64,
    pub dir: f64,
    pub rot: f64,
    /// Pixels per velocity unit in Vel (Eq. 4); the paper's Box2D metres. Default value: 100.
    pub vel_unit: f64,
}

impl Default for Lambdas {
    fn default() -> Self {
        Lambdas {
            vel: 1.0,
            dir: 1.0,
            rot: 50.0,
            vel_unit: 100.0,
        }
    }
}

/// Diff (Eq. 3–6): λ_vel Σ‖v_s − v_t‖² + λ_dir Σ(δ_s ⊖ δ_t)² + λ_rot Σ(α_s ⊖_n α_t)²,
/// with ⊖_n aware of the rotational symmetry of order `n` (0: a circle, no Rot term).
pub fn diff(s: &Descriptor, t: &Descriptor, l: &Lambdas, symmetry: u32) -> f64 {
    let u = l.vel_unit;
    let vel: f64 = s
        .vel
        .iter()
        .zip(&t.vel)
        .map(|(a, b)| ((a[0] - b[0]) / u).powi(2) + ((a[1] - b[1]) / u).powi(2))
        .sum();
    let dir: f64 = s
        .dir
        .iter()
        .zip(&t.dir)
        .map(|(a, b)| angle_diff(*a, *b, 1).powi(2))
        .sum();
    let rot: f64 = if symmetry == 0 {
        0.0
    } else {
        s.rot
            .iter()
            .zip(&t.rot)
            .map(|(a, b)| angle_diff(*a, *b, symmetry).powi(2))
            .sum()
    };
    l.vel * vel + l.dir * dir + l.rot * rot
}
