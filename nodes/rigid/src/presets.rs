//! Scenes the demo, the tests and the benchmarks share: bouncing balls (the paper's
//! Fig. 10 database), a target with two balls and a ramp (Fig. 12), bouncing boxes.

use crate::scene::{Body, Obstacle, Scene, Shape};

fn body(shape: Shape, pos: [f64; 2], vel: [f64; 2], angvel: f64, restitution: f64) -> Body {
    Body {
        shape,
        pos,
        vel,
        angle: 0.0,
        angvel,
        density: 1.0,
        restitution,
        friction: 0.4,
    }
}

fn ground() -> Obstacle {
    Obstacle {
        points: vec![[-2000.0, 236.0], [2256.0, 236.0]],
        restitution: 0.7,
        friction: 0.5,
    }
}

/// A ball of radius 20 dropped from height `y0` (centre, px) with horizontal speed `vx`
/// onto the ground at y = 236, `frames` frames at 24 fps.
pub fn bouncing_ball(y0: f64, vx: f64, frames: usize) -> Scene {
    Scene {
        bodies: vec![body(
            Shape::Circle { radius: 20.0 },
            [40.0, y0],
            [vx, 0.0],
            0.0,
            0.7,
        )],
        obstacles: vec![ground()],
        gravity: [0.0, 600.0],
        fps: 24.0,
        substeps: 8,
        frames,
        size: [256, 256],
    }
}

/// The style database of bouncing balls: four drops of different heights and speeds.
pub fn ball_database() -> Vec<Scene> {
    vec![
        bouncing_ball(60.0, 60.0, 48),
        bouncing_ball(110.0, 90.0, 48),
        bouncing_ball(40.0, 30.0, 48),
        bouncing_ball(150.0, 120.0, 40),
    ]
}

/// The demo target: two balls (radius 20 and 16) and a ramp.
pub fn two_balls_and_ramp(frames: usize) -> Scene {
    let ramp = Obstacle {
        points: vec![[0.0, 150.0], [130.0, 205.0]],
        restitution: 0.6,
        friction: 0.4,
    };
    Scene {
        bodies: vec![
            body(
                Shape::Circle { radius: 20.0 },
                [50.0, 40.0],
                [40.0, 0.0],
                0.0,
                0.7,
            ),
            body(
                Shape::Circle { radius: 16.0 },
                [200.0, 70.0],
                [-50.0, -40.0],
                0.0,
                0.7,
            ),
        ],
        obstacles: vec![ground(), ramp],
        gravity: [0.0, 600.0],
        fps: 24.0,
        substeps: 8,
        frames,
        size: [256, 256],
    }
}

/// A held-out single-ball target unlike any database drop (for the quality figures).
pub fn held_out_ball(frames: usize) -> Scene {
    bouncing_ball(85.0, 75.0, frames)
}

/// A box (side 36) thrown with spin onto the ground.
pub fn bouncing_box(y0: f64, vx: f64, angvel: f64, frames: usize) -> Scene {
    Scene {
        bodies: vec![body(
            Shape::Box { w: 36.0, h: 36.0 },
            [40.0, y0],
            [vx, 0.0],
            angvel,
            0.5,
        )],
        obstacles: vec![ground()],
        gravity: [0.0, 600.0],
        fps: 24.0,
        substeps: 8,
        frames,
        size: [256, 256],
    }
}
