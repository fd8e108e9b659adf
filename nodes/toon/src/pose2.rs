//! The 2D skeletal pose of ToonSynth §3.1: "a root joint position, lengths of skeleton
//! bones and their rotations in the ancestor bone's reference frame", with the pose
//! difference `P_p = S_p ⊖ S_o` and its application to a target pose (Fig. 7).
//!
//! Bone `j` runs from `parent(j)` to `j`. Its rotation is its direction's angle minus its
//! parent bone's (or absolute, for children of the root).

use serde::{Deserialize, Serialize};

use crate::motion::Skeleton;
use crate::ToonError;

/// A 2D pose in the bone representation. Entries of the root are unused (zero).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pose2 {
    pub root: [f64; 2],
    pub length: Vec<f64>,
    pub angle: Vec<f64>,
}

/// The difference of two poses, `P_p = S_p ⊖ S_o`: root offset, bone length change, bone
/// rotation change (wrapped to (−π, π]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseDelta {
    pub root: [f64; 2],
    pub length: Vec<f64>,
    pub angle: Vec<f64>,
}

/// `a` wrapped to (−π, π].
pub fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a - t * (a / t).round();
    if r <= -std::f64::consts::PI {
        r + t
    } else {
        r
    }
}

fn direction(a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    ((dx * dx + dy * dy).sqrt(), dy.atan2(dx))
}

impl Pose2 {
    /// The pose of joint positions `p` on `s` (root first, parents before children).
    pub fn from_positions(s: &Skeleton, p: &[[f64; 2]]) -> Pose2 {
        let n = s.len();
        let (mut length, mut abs, mut angle) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut root = [0.0; 2];
        for j in 0..n {
            match s.parents[j] {
                None => root = p[j],
                Some(q) => {
                    let (l, a) = direction(p[q], p[j]);
                    length[j] = l;
                    abs[j] = a;
                    angle[j] = match s.parents[q] {
                        None => a,
                        Some(_) => wrap(a - abs[q]),
                    };
                }
            }
        }
        Pose2 {
            root,
            length,
            angle,
        }
    }

    /// Joint positions (2D forward kinematics).
    pub fn positions(&self, s: &Skeleton) -> Vec<[f64; 2]> {
        let n = s.len();
        let (mut p, mut abs) = (vec![[0.0; 2]; n], vec![0.0; n]);
        for j in 0..n {
            match s.parents[j] {
                None => p[j] = self.root,
                Some(q) => {
                    abs[j] = match s.parents[q] {
                        None => self.angle[j],
                        Some(_) => abs[q] + self.angle[j],
                    };
                    let l = self.length[j];
                    p[j] = [p[q][0] + l * abs[j].cos(), p[q][1] + l * abs[j].sin()];
                }
            }
        }
        p
    }

    /// `self ⊖ base`.
    pub fn minus(&self, base: &Pose2) -> PoseDelta {
        PoseDelta {
            root: [self.root[0] - base.root[0], self.root[1] - base.root[1]],
            length: self
                .length
                .iter()
                .zip(&base.length)
                .map(|(a, b)| a - b)
                .collect(),
            angle: self
                .angle
                .iter()
                .zip(&base.angle)
                .map(|(a, b)| wrap(a - b))
                .collect(),
        }
    }

    /// `self ⊕ d`: the stylized pose of this (target) pose. Lengths stay non-negative.
    pub fn plus(&self, d: &PoseDelta) -> Pose2 {
        Pose2 {
            root: [self.root[0] + d.root[0], self.root[1] + d.root[1]],
            length: self
                .length
                .iter()
                .zip(&d.length)
                .map(|(a, b)| (a + b).max(0.0))
                .collect(),
            angle: self
                .angle
                .iter()
                .zip(&d.angle)
                .map(|(a, b)| a + b)
                .collect(),
        }
    }
}

impl PoseDelta {
    /// The linear blend `Σ w_k d_k` (weights are normalised to sum 1). Fails on no deltas,
    /// negative weights, weights summing to zero, or deltas of different skeletons.
    pub fn blend(ds: &[&PoseDelta], w: &[f64]) -> Result<PoseDelta, ToonError> {
        let bad = |d: String| ToonError::Param {
            param: "weights".into(),
            detail: d,
        };
        if ds.is_empty() || ds.len() != w.len() {
            return Err(bad(format!("{} deltas and {} weights", ds.len(), w.len())));
        }
        if w.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(bad(format!("must be finite and non-negative: {w:?}")));
        }
        let sum: f64 = w.iter().sum();
        if sum <= 0.0 {
            return Err(bad("sum to zero".into()));
        }
        let n = ds[0].length.len();
        if ds.iter().any(|d| d.length.len() != n || d.angle.len() != n) {
            return Err(bad("deltas of skeletons of different sizes".into()));
        }
        let mut out = PoseDelta {
            root: [0.0; 2],
            length: vec![0.0; n],
            angle: vec![0.0; n],
        };
        for (d, &wk) in ds.iter().zip(w) {
            let a = wk / sum;
            out.root[0] += a * d.root[0];
            out.root[1] += a * d.root[1];
            for j in 0..n {
                out.length[j] += a * d.length[j];
                out.angle[j] += a * d.angle[j];
            }
        }
        Ok(out)
    }
}

/// A skeletal frame retargeted onto a drawn character: the frame's root position and bone
/// rotations, with the drawing's bone lengths (`rest`) foreshortened as the frame's
/// projection foreshortens them (`projected / (scale · length_3d)`). The drawing keeps its
/// proportions; the motion keeps its angles.
pub fn retarget_onto(rest: &Pose2, frame: &Pose2, length_3d: &[f64], scale: f64) -> Pose2 {
    let length = rest
        .length
        .iter()
        .zip(&frame.length)
        .zip(length_3d)
        .map(|((&r, &p), &l)| {
            if l > 1e-12 {
                r * (p / (scale * l)).min(1.0)
            } else {
                r
            }
        })
        .collect();
    Pose2 {
        root: frame.root,
        length,
        angle: frame.angle.clone(),
    }
}
