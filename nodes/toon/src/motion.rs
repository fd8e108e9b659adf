//! Skeletal motion in 3D: the rest skeleton, per-frame local rotations and translations,
//! forward kinematics, and resampling in time (slow motion is ToonSynth's inbetweening
//! case, thesis ch. 6 §4).

use glam::{DQuat, DVec3, EulerRot};
use serde::{Deserialize, Serialize};

use crate::bvh::{Bvh, Channel};
use crate::ToonError;

/// The joint hierarchy: names and parents (parents come before children).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
}

impl Skeleton {
    pub fn len(&self) -> usize {
        self.names.len()
    }
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

/// One frame: each joint's local translation (offset plus position channels) and local
/// rotation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pose3 {
    pub translation: Vec<DVec3>,
    pub rotation: Vec<DQuat>,
}

/// A skeletal animation in 3D.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Motion3 {
    pub skeleton: Skeleton,
    pub fps: f64,
    pub poses: Vec<Pose3>,
}

fn axis_rotation(ch: Channel, degrees: f64) -> DQuat {
    let a = degrees.to_radians();
    match ch {
        Channel::Xrotation => DQuat::from_rotation_x(a),
        Channel::Yrotation => DQuat::from_rotation_y(a),
        Channel::Zrotation => DQuat::from_rotation_z(a),
        _ => DQuat::IDENTITY,
    }
}

impl Motion3 {
    /// The motion a BVH file holds (rotation channels composed in the listed order).
    pub fn from_bvh(b: &Bvh) -> Motion3 {
        let starts = b.channel_starts();
        let poses = b
            .frames
            .iter()
            .map(|row| {
                let mut pose = Pose3 {
                    translation: Vec::with_capacity(b.joints.len()),
                    rotation: Vec::with_capacity(b.joints.len()),
                };
                for (j, joint) in b.joints.iter().enumerate() {
                    let (mut t, mut r) = (joint.offset, DQuat::IDENTITY);
                    for (k, &ch) in joint.channels.iter().enumerate() {
                        let v = row[starts[j] + k];
                        match ch {
                            Channel::Xposition => t.x += v,
                            Channel::Yposition => t.y += v,
                            Channel::Zposition => t.z += v,
                            _ => r *= axis_rotation(ch, v),
                        }
                    }
                    pose.translation.push(t);
                    pose.rotation.push(r.normalize());
                }
                pose
            })
            .collect();
        Motion3 {
            skeleton: Skeleton {
                names: b.joints.iter().map(|j| j.name.clone()).collect(),
                parents: b.joints.iter().map(|j| j.parent).collect(),
            },
            fps: b.fps(),
            poses,
        }
    }

    /// World positions of every joint at frame `f` (forward kinematics).
    pub fn world(&self, f: usize) -> Vec<DVec3> {
        fk(&self.skeleton, &self.poses[f])
    }

    /// Duration in seconds from the first to the last frame.
    pub fn duration(&self) -> f64 {
        self.poses.len().saturating_sub(1) as f64 / self.fps
    }

    /// The motion resampled at `fps`, played `speed` times as fast (0.5 is slow motion):
    /// rotations slerped, translations interpolated linearly between neighbour frames.
    pub fn resample(&self, fps: f64, speed: f64) -> Result<Motion3, ToonError> {
        for (param, v) in [("fps", fps), ("speed", speed)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ToonError::Param {
                    param: param.into(),
                    detail: format!("must be positive, got {v}"),
                });
            }
        }
        if self.poses.is_empty() {
            return Err(ToonError::Frames {
                input: "motion".into(),
                detail: "has no frames".into(),
            });
        }
        let span = self.duration() / speed;
        let n = (span * fps + 1e-9).floor() as usize + 1;
        let poses = (0..n)
            .map(|k| self.pose_at(k as f64 / fps * speed * self.fps))
            .collect();
        Ok(Motion3 {
            skeleton: self.skeleton.clone(),
            fps,
            poses,
        })
    }

    /// The pose at fractional source frame `s` (clamped to the clip).
    pub fn pose_at(&self, s: f64) -> Pose3 {
        let last = self.poses.len() - 1;
        let s = s.clamp(0.0, last as f64);
        let i = (s.floor() as usize).min(last);
        let t = s - i as f64;
        let (a, b) = (&self.poses[i], &self.poses[(i + 1).min(last)]);
        if t == 0.0 {
            return a.clone();
        }
        Pose3 {
            translation: a
                .translation
                .iter()
                .zip(&b.translation)
                .map(|(p, q)| p.lerp(*q, t))
                .collect(),
            rotation: a
                .rotation
                .iter()
                .zip(&b.rotation)
                .map(|(p, q)| p.slerp(*q, t))
                .collect(),
        }
    }
}

/// Forward kinematics: world positions of every joint of `pose`.
pub fn fk(s: &Skeleton, pose: &Pose3) -> Vec<DVec3> {
    let mut pos = Vec::with_capacity(s.len());
    let mut rot: Vec<DQuat> = Vec::with_capacity(s.len());
    for j in 0..s.len() {
        let (p, r) = match s.parents[j] {
            None => (pose.translation[j], pose.rotation[j]),
            Some(q) => (
                pos[q] + rot[q] * pose.translation[j],
                rot[q] * pose.rotation[j],
            ),
        };
        pos.push(p);
        rot.push(r);
    }
    pos
}

/// The Euler angles of a rotation in BVH `ZYX` channel order, in degrees (for tests and
/// writing).
pub fn zyx_degrees(q: DQuat) -> [f64; 3] {
    let (z, y, x) = q.to_euler(EulerRot::ZYX);
    [z.to_degrees(), y.to_degrees(), x.to_degrees()]
}
