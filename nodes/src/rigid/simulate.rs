//! `rigid.simulate`: a scene run by rapier2d.

use inkgraph_graph::{choice, node, FrameSeq, NodeError};
use inkgraph_rigid::{presets, render, simulate as sim, EventOptions, Scene};

use super::{kernel_err, write_frames, RigidTrajectory, CITE_SIM};

choice! {
    /// A scene to run when `scene` is empty.
    pub enum Preset {
        /// Use the `scene` text.
        None = "none",
        /// The style database's first drop (ball from y = 60, 60 px/s).
        BallA = "ball_a",
        /// The second drop (y = 110, 90 px/s).
        BallB = "ball_b",
        /// The third drop (y = 40, 30 px/s).
        BallC = "ball_c",
        /// The fourth drop (y = 150, 120 px/s).
        BallD = "ball_d",
        /// A held-out drop (y = 85, 75 px/s).
        HeldOut = "held_out",
        /// Two balls and a ramp (the demo target).
        TwoBallsRamp = "two_balls_ramp",
        /// A spinning box thrown onto the ground.
        Box = "box",
    }
}

fn preset(p: Preset, frames: usize) -> Option<Scene> {
    let db = presets::ball_database();
    let f = |s: &Scene| if frames > 0 { frames } else { s.frames };
    let mut s = match p {
        Preset::None => return None,
        Preset::BallA => db[0].clone(),
        Preset::BallB => db[1].clone(),
        Preset::BallC => db[2].clone(),
        Preset::BallD => db[3].clone(),
        Preset::HeldOut => presets::held_out_ball(48),
        Preset::TwoBallsRamp => presets::two_balls_and_ramp(60),
        Preset::Box => presets::bouncing_box(60.0, 70.0, 4.0, 48),
    };
    s.frames = f(&s);
    Some(s)
}

node! {
    /// Runs a 2D rigid-body scene (circles, boxes, convex polygons; static polylines) with
    /// rapier2d at `fps` × `substeps` steps per second, and records every body's centroid,
    /// velocity v, trajectory direction δ, rotation α in the trajectory frame and angle per
    /// frame, the contact events (frame, bodies, point, normal, impulse), and the proxy
    /// frames (the bodies' outlines at `size` px wide).
    pub mod simulate = "rigid.simulate", cites CITE_SIM;
    params {
        /// The scene in RON: `(bodies: [(shape: Circle(radius: 20.0), pos: (40.0, 60.0), vel: (60.0, 0.0), density: 1.0, restitution: 0.7, friction: 0.4, angle: 0.0, angvel: 0.0)], obstacles: [(points: [(0.0, 236.0), (256.0, 236.0)])], gravity: (0.0, 600.0), fps: 24.0, substeps: 8, frames: 48, size: (256, 256))`; pixels, y down. Empty: use `preset`.
        scene: String = String::new();
        /// A built-in scene, used when `scene` is empty.
        preset: Preset = Preset::None;
        /// Frames of a preset (0: the preset's own count).
        frames: usize = 0, max = 100000;
        /// Width of the proxy frames in pixels (the height follows the scene's aspect).
        size: usize = 256, min = 16, max = 4096;
        /// A contact is an event only if the body approaches at ≥ this speed (px/s).
        min_approach: f64 = 30.0, min = 0.0;
    }
    inputs {}
    outputs {
        /// The simulation.
        trajectory: RigidTrajectory,
        /// Proxy frames: every body's outline, dark on white.
        proxy: FrameSeq,
        /// The contact events.
        events: serde_json::Value,
        /// Per frame and body: pos, vel, dir (δ), rot (α), angle, angvel.
        states: serde_json::Value,
    }
    run(ctx, p, _inp) {
        let scene = if p.scene.trim().is_empty() {
            preset(p.preset, p.frames).ok_or_else(|| NodeError::param("scene", "empty, and no preset chosen"))?
        } else {
            Scene::from_ron(&p.scene).map_err(kernel_err)?
        };
        ctx.limits.check_frames("frames", scene.frames)?;
        let opts = EventOptions { min_approach: p.min_approach, ..EventOptions::default() };
        let t = sim(&scene, &opts).map_err(kernel_err)?;
        let h = (p.size as f64 * scene.size[1] as f64 / scene.size[0] as f64).round().max(1.0) as usize;
        ctx.limits.check_size("size", p.size as u64, h as u64, 1)?;
        let frames: Vec<_> = (0..t.frames()).map(|f| render::proxy_frame(&t, f, [p.size, h], true)).collect();
        let events = serde_json::to_value(&t.events).map_err(|e| NodeError::other(e.to_string()))?;
        let states = serde_json::to_value(&t.states).map_err(|e| NodeError::other(e.to_string()))?;
        Ok(Outputs { proxy: write_frames(ctx, &frames)?, trajectory: RigidTrajectory(t), events, states })
    }
}
