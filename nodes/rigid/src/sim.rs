//! The simulation (thesis ch. 5 §4, which used Box2D): rapier2d steps the scene
//! `substeps` times per frame and records every body's state after each frame, and the
//! contact events that are the key poses.

use std::collections::BTreeMap;

use rapier2d::prelude::*;

use crate::error::RigidError;
use crate::scene::{Body, Scene, Shape};
use crate::trajectory::{derive_directions, Event, Other, State, Trajectory};

/// Options of the event detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventOptions {
    /// A contact counts as an event only if the body approached at ≥ this speed (px/s).
    /// Default value: 30.
    pub min_approach: f64,
    /// A pair must have been apart for at least this many frames before a new contact
    /// counts (resting contacts flicker). Default value: 2.
    pub gap: usize,
}

impl Default for EventOptions {
    fn default() -> Self {
        EventOptions {
            min_approach: 30.0,
            gap: 2,
        }
    }
}

fn v(p: [f64; 2]) -> Vector {
    Vector::new(p[0] as f32, p[1] as f32)
}

fn collider_of(b: &Body, i: usize) -> Result<ColliderBuilder, RigidError> {
    let c = match &b.shape {
        Shape::Circle { radius } => ColliderBuilder::ball(*radius as f32),
        Shape::Box { w, h } => ColliderBuilder::cuboid((w / 2.0) as f32, (h / 2.0) as f32),
        Shape::Polygon { .. } => {
            let pts: Vec<Vector> = b.local_outline(0).into_iter().map(v).collect();
            ColliderBuilder::convex_polyline(pts)
                .ok_or(RigidError::NonConvex { body: i, vertex: 0 })?
        }
    };
    Ok(c.density(b.density as f32)
        .restitution(b.restitution as f32)
        .friction(b.friction as f32))
}

struct World {
    world: PhysicsWorld,
    handles: Vec<RigidBodyHandle>,
    owner: BTreeMap<(u32, u32), Other>,
}

fn build(scene: &Scene) -> Result<World, RigidError> {
    let mut world = PhysicsWorld::new();
    world.gravity = v(scene.gravity);
    world.integration_parameters.dt = (1.0 / (scene.fps * scene.substeps as f64)) as f32;
    world.integration_parameters.length_unit = 10.0;
    let mut handles = Vec::new();
    let mut owner = BTreeMap::new();
    for (i, b) in scene.bodies.iter().enumerate() {
        let rb = RigidBodyBuilder::dynamic()
            .translation(v(b.pos))
            .rotation(b.angle as f32)
            .linvel(v(b.vel))
            .angvel(b.angvel as f32)
            .can_sleep(false)
            .ccd_enabled(true);
        let (h, c) = world.insert(rb, collider_of(b, i)?);
        handles.push(h);
        owner.insert(c.into_raw_parts(), Other::Body(i));
    }
    for (k, o) in scene.obstacles.iter().enumerate() {
        let pts: Vec<Vector> = o.points.iter().copied().map(v).collect();
        let c = ColliderBuilder::polyline(pts, None)
            .restitution(o.restitution as f32)
            .friction(o.friction as f32);
        let h = world.insert_collider(c, None);
        owner.insert(h.into_raw_parts(), Other::Obstacle(k));
    }
    Ok(World {
        world,
        handles,
        owner,
    })
}

/// One pair's contact within a frame: the impulse summed over steps, and the point and
/// normal (collider 1 → collider 2) of the step with the largest impulse.
#[derive(Debug, Clone, Copy)]
struct Touch {
    impulse: f64,
    best: f64,
    point: [f64; 2],
    normal: [f64; 2],
}

fn touches(w: &World, acc: &mut BTreeMap<(Other, Other), Touch>) {
    for pair in w.world.contact_pairs() {
        if !pair.has_any_active_contact() {
            continue;
        }
        let (Some(&a), Some(&b)) = (
            w.owner.get(&pair.collider1.into_raw_parts()),
            w.owner.get(&pair.collider2.into_raw_parts()),
        ) else {
            continue;
        };
        let c1 = &w.world.colliders[pair.collider1];
        let mut t = Touch {
            impulse: 0.0,
            best: -1.0,
            point: [0.0; 2],
            normal: [0.0; 2],
        };
        for m in pair.solver_manifolds() {
            let imp: f64 = m.points.iter().map(|p| p.data.impulse as f64).sum();
            t.impulse += imp;
            if let Some(p) = m.points.first() {
                if imp > t.best {
                    let q = c1.position().transform_point(p.local_p1);
                    t.best = imp;
                    t.point = [q.x as f64, q.y as f64];
                    t.normal = [m.data.normal.x as f64, m.data.normal.y as f64];
                }
            }
        }
        let e = acc.entry((a, b)).or_insert(Touch { impulse: 0.0, ..t });
        e.impulse += t.impulse;
        if t.best > e.best {
            (e.best, e.point, e.normal) = (t.best, t.point, t.normal);
        }
    }
}

fn states_of(w: &World, prev: Option<&[State]>) -> Vec<State> {
    w.handles
        .iter()
        .enumerate()
        .map(|(i, h)| {
            let rb = &w.world.bodies[*h];
            let (t, lv) = (rb.translation(), rb.linvel());
            let raw = rb.rotation().angle() as f64;
            // Unwrap the angle against the previous frame.
            let angle = prev.map_or(raw, |p| p[i].angle + crate::geom::wrap(raw - p[i].angle));
            State {
                pos: [t.x as f64, t.y as f64],
                vel: [lv.x as f64, lv.y as f64],
                angle,
                angvel: rb.angvel() as f64,
                dir: 0.0,
                rot: 0.0,
            }
        })
        .collect()
}

/// Runs the scene: `frames` states per body (frame 0 the initial state) and the events.
pub fn simulate(scene: &Scene, opts: &EventOptions) -> Result<Trajectory, RigidError> {
    scene.validate()?;
    let mut w = build(scene)?;
    let mut states = vec![states_of(&w, None)];
    states[0]
        .iter_mut()
        .zip(&scene.bodies)
        .for_each(|(s, b)| s.angle = b.angle);
    let mut last_touch: BTreeMap<(Other, Other), usize> = BTreeMap::new();
    let mut events = Vec::new();
    for f in 1..scene.frames {
        let mut acc = BTreeMap::new();
        for _ in 0..scene.substeps {
            w.world.step();
            touches(&w, &mut acc);
        }
        let now = states_of(&w, states.last().map(|s| s.as_slice()));
        for (&(a, b), t) in &acc {
            let fresh = last_touch.get(&(a, b)).is_none_or(|&l| f - l > opts.gap);
            if fresh {
                push_events(&mut events, f, a, b, t, &states[f - 1], opts);
            }
            last_touch.insert((a, b), f);
        }
        states.push(now);
    }
    derive_directions(&mut states);
    events.sort_by_key(|e: &Event| (e.frame, e.body));
    Ok(Trajectory {
        scene: scene.clone(),
        states,
        events,
    })
}

/// The events of one starting contact: one per body involved, the normal pointing into
/// that body.
fn push_events(
    out: &mut Vec<Event>,
    frame: usize,
    a: Other,
    b: Other,
    t: &Touch,
    before: &[State],
    opts: &EventOptions,
) {
    let sides = [(a, b, -1.0), (b, a, 1.0)];
    for (me, other, sign) in sides {
        let Other::Body(i) = me else { continue };
        let n = [t.normal[0] * sign, t.normal[1] * sign];
        let vel = before[i].vel;
        let other_vel = match other {
            Other::Body(j) => before[j].vel,
            Other::Obstacle(_) => [0.0; 2],
        };
        let approach = -((vel[0] - other_vel[0]) * n[0] + (vel[1] - other_vel[1]) * n[1]);
        if approach >= opts.min_approach {
            out.push(Event {
                frame,
                body: i,
                other,
                point: t.point,
                normal: n,
                impulse: t.impulse,
                approach,
            });
        }
    }
}
