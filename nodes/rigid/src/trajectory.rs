//! Per-frame physical parameters of every body (thesis ch. 5 §4): centroid, velocity v,
//! trajectory direction δ, rotation α about the centroid relative to the local
//! trajectory frame, absolute angle; and the contact events that are the key poses.

use serde::{Deserialize, Serialize};

use crate::geom::{wrap, P};
use crate::scene::Scene;

/// One body in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Centroid (px).
    pub pos: P,
    /// Centroid velocity v (px/s).
    pub vel: P,
    /// Absolute angle of the body (rad, unwrapped over time).
    pub angle: f64,
    /// Angular velocity (rad/s).
    pub angvel: f64,
    /// Trajectory direction δ = atg(v) (rad, in (−π, π]); held from the last frame that
    /// moved when |v| is below 1e-6 px/s.
    pub dir: f64,
    /// Rotation α about the centroid in the trajectory frame: `angle − δ`, in (−π, π].
    pub rot: f64,
}

impl State {
    /// |v| (px/s).
    pub fn speed(&self) -> f64 {
        self.vel[0].hypot(self.vel[1])
    }
}

/// What a body touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Other {
    /// Another body (index).
    Body(usize),
    /// A static obstacle (index).
    Obstacle(usize),
}

/// A contact event: the first frame of a contact between a body and something.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Frame at which the contact starts (the key pose).
    pub frame: usize,
    /// The body (index).
    pub body: usize,
    /// What it hit.
    pub other: Other,
    /// Contact point (px).
    pub point: P,
    /// Contact normal, unit, pointing from the obstacle (or other body) into `body`.
    pub normal: P,
    /// Normal impulse accumulated over the frame's steps (mass·px/s).
    pub impulse: f64,
    /// Speed of the body into the contact just before it (px/s, ≥ 0).
    pub approach: f64,
}

/// The simulation's result: the scene, the states `states[frame][body]`, the events.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    pub scene: Scene,
    pub states: Vec<Vec<State>>,
    pub events: Vec<Event>,
}

impl Trajectory {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.states.len()
    }

    /// Number of bodies.
    pub fn bodies(&self) -> usize {
        self.scene.bodies.len()
    }

    /// The state of `body` at `frame`.
    pub fn state(&self, frame: usize, body: usize) -> &State {
        &self.states[frame][body]
    }

    /// The events of one body, in frame order.
    pub fn body_events(&self, body: usize) -> Vec<Event> {
        self.events
            .iter()
            .filter(|e| e.body == body)
            .copied()
            .collect()
    }

    /// Where the drawing must touch at a contact: the obstacle's surface nearest to the
    /// contact point (the solver's point lies on the penetrating body), or the point itself
    /// between two bodies.
    pub fn contact_surface(&self, e: &Event) -> P {
        let Other::Obstacle(k) = e.other else {
            return e.point;
        };
        let line = &self.scene.obstacles[k].points;
        line.windows(2)
            .map(|s| closest_on_segment(e.point, s[0], s[1]))
            .min_by(|a, b| dist(a, &e.point).total_cmp(&dist(b, &e.point)))
            .unwrap_or(e.point)
    }

    /// Canonical bytes (RON of the whole value; floats are written exactly, so equal
    /// trajectories give equal bytes).
    pub fn to_ron(&self) -> String {
        ron::ser::to_string(self).expect("a trajectory serializes")
    }

    /// Reads [`Trajectory::to_ron`].
    pub fn from_ron(s: &str) -> Result<Trajectory, crate::RigidError> {
        ron::from_str(s).map_err(|e| crate::RigidError::Parse(e.to_string()))
    }
}

/// Fills δ and α from velocities and angles: δ holds its last defined value while the
/// body is still (and takes the first defined one before it first moves).
pub fn derive_directions(states: &mut [Vec<State>]) {
    let bodies = states.first().map_or(0, |f| f.len());
    for b in 0..bodies {
        let first = states
            .iter()
            .find(|f| f[b].speed() > 1e-6)
            .map_or(0.0, |f| f[b].vel[1].atan2(f[b].vel[0]));
        let mut last = first;
        for f in states.iter_mut() {
            let s = &mut f[b];
            if s.speed() > 1e-6 {
                last = s.vel[1].atan2(s.vel[0]);
            }
            s.dir = wrap(last);
            s.rot = wrap(s.angle - s.dir);
        }
    }
}

fn dist(a: &P, b: &P) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn closest_on_segment(p: P, a: P, b: P) -> P {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    [a[0] + t * dx, a[1] + t * dy]
}
