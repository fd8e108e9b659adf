//! The simulation against known answers: free fall, a bounce, directions and rotations,
//! determinism, and the scene errors.

use inkgraph_rigid::{simulate, Body, EventOptions, Obstacle, Other, RigidError, Scene, Shape};

fn ball(pos: [f64; 2], vel: [f64; 2], r: f64) -> Body {
    Body {
        shape: Shape::Circle { radius: r },
        pos,
        vel,
        angle: 0.0,
        angvel: 0.0,
        density: 1.0,
        restitution: 0.5,
        friction: 0.5,
    }
}

fn scene(bodies: Vec<Body>, obstacles: Vec<Obstacle>, frames: usize) -> Scene {
    Scene {
        bodies,
        obstacles,
        gravity: [0.0, 600.0],
        fps: 24.0,
        substeps: 8,
        frames,
        size: [256, 256],
    }
}

fn ground(y: f64) -> Obstacle {
    Obstacle {
        points: vec![[-1000.0, y], [1256.0, y]],
        restitution: 0.5,
        friction: 0.5,
    }
}

#[test]
fn free_fall_follows_the_parabola() {
    let s = scene(vec![ball([128.0, 20.0], [50.0, -100.0], 10.0)], vec![], 25);
    let t = simulate(&s, &EventOptions::default()).unwrap();
    for f in [6, 12, 24] {
        let time = f as f64 / 24.0;
        let st = t.state(f, 0);
        let y = 20.0 - 100.0 * time + 0.5 * 600.0 * time * time;
        // Symplectic Euler at dt = 1/192 s: error ≤ g·dt·t/2.
        let tol = 600.0 / 192.0 * time;
        assert!(
            (st.pos[1] - y).abs() <= tol,
            "frame {f}: {} vs {y}",
            st.pos[1]
        );
        assert!((st.pos[0] - (128.0 + 50.0 * time)).abs() < 0.01);
        assert!((st.vel[1] - (-100.0 + 600.0 * time)).abs() < 0.1);
        // δ is the velocity's direction, α = angle − δ.
        assert!((st.dir - st.vel[1].atan2(st.vel[0])).abs() < 1e-9);
        assert!((inkgraph_rigid::geom::wrap(st.angle - st.dir) - st.rot).abs() < 1e-9);
    }
    assert!(t.events.is_empty());
}

#[test]
fn a_dropped_ball_hits_the_ground_once_at_the_predicted_frame() {
    // Drop 100 px onto the ground: contact after sqrt(2·100/600) = 0.577 s = frame 13.9.
    let s = scene(
        vec![ball([128.0, 100.0], [0.0, 0.0], 20.0)],
        vec![ground(220.0)],
        20,
    );
    let t = simulate(&s, &EventOptions::default()).unwrap();
    assert_eq!(t.events.len(), 1, "{:?}", t.events);
    let e = t.events[0];
    assert!((14..=15).contains(&e.frame), "frame {}", e.frame);
    assert_eq!((e.body, e.other), (0, Other::Obstacle(0)));
    assert!(
        e.normal[1] < -0.99,
        "normal {:?} should point up into the ball",
        e.normal
    );
    assert!(
        (e.point[1] - 220.0).abs() < 1.5 && (e.point[0] - 128.0).abs() < 1.5,
        "{:?}",
        e.point
    );
    let v = (2.0f64 * 600.0 * 100.0).sqrt();
    assert!(
        (e.approach - v).abs() < 0.1 * v,
        "approach {} vs {v}",
        e.approach
    );
    assert!(e.impulse > 0.0);
    // After the bounce it moves up.
    assert!(t.state(e.frame + 1, 0).vel[1] < 0.0);
}

#[test]
fn two_bodies_colliding_give_one_event_each_with_opposite_normals() {
    let a = ball([60.0, 100.0], [300.0, 0.0], 15.0);
    let b = ball([196.0, 100.0], [-300.0, 0.0], 15.0);
    let mut s = scene(vec![a, b], vec![], 12);
    s.gravity = [0.0, 0.0];
    let t = simulate(&s, &EventOptions::default()).unwrap();
    assert_eq!(t.events.len(), 2, "{:?}", t.events);
    let (e0, e1) = (t.events[0], t.events[1]);
    assert_eq!((e0.other, e1.other), (Other::Body(1), Other::Body(0)));
    assert!(
        e0.normal[0] < -0.99 && e1.normal[0] > 0.99,
        "{:?} {:?}",
        e0.normal,
        e1.normal
    );
}

#[test]
fn a_spinning_box_unwraps_its_angle() {
    let mut b = ball([128.0, 128.0], [0.0, 0.0], 1.0);
    b.shape = Shape::Box { w: 30.0, h: 20.0 };
    b.angvel = 20.0;
    let mut s = scene(vec![b], vec![], 24);
    s.gravity = [0.0, 0.0];
    let t = simulate(&s, &EventOptions::default()).unwrap();
    let last = t.state(23, 0).angle;
    // f32 rotation integration: within 0.05 % of 20 rad/s × 23/24 s.
    assert!((last - 20.0 * 23.0 / 24.0).abs() < 0.01, "{last}");
}

#[test]
fn the_same_scene_gives_the_same_bytes() {
    let mut b = ball([100.0, 60.0], [80.0, 0.0], 12.0);
    b.angvel = 3.0;
    let mut bx = ball([170.0, 90.0], [-40.0, 0.0], 1.0);
    bx.shape = Shape::Polygon {
        points: vec![[0.0, 0.0], [24.0, 0.0], [30.0, 18.0], [6.0, 22.0]],
    };
    let ramp = Obstacle {
        points: vec![[0.0, 170.0], [256.0, 230.0]],
        restitution: 0.3,
        friction: 0.6,
    };
    let s = scene(vec![b, bx], vec![ramp, ground(250.0)], 60);
    let a = simulate(&s, &EventOptions::default()).unwrap();
    let b = simulate(&s, &EventOptions::default()).unwrap();
    assert_eq!(a.to_ron(), b.to_ron());
    assert!(!a.events.is_empty());
    assert_eq!(
        inkgraph_rigid::Trajectory::from_ron(&a.to_ron()).unwrap(),
        a
    );
}

#[test]
fn overlapping_bodies_at_frame_zero_are_refused_naming_both() {
    let s = scene(
        vec![
            ball([100.0, 100.0], [0.0; 2], 20.0),
            ball([130.0, 100.0], [0.0; 2], 20.0),
        ],
        vec![],
        5,
    );
    let e = simulate(&s, &EventOptions::default()).unwrap_err();
    assert!(matches!(e, RigidError::Overlap { a: 0, .. }), "{e}");
    assert!(
        e.to_string().contains("bodies[0] and bodies[1] overlap"),
        "{e}"
    );
    let s = scene(
        vec![ball([100.0, 100.0], [0.0; 2], 20.0)],
        vec![ground(110.0)],
        5,
    );
    let e = simulate(&s, &EventOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("bodies[0] and obstacles[0] overlap"),
        "{e}"
    );
}

#[test]
fn a_non_convex_polygon_is_refused_naming_the_body_and_vertex() {
    let mut b = ball([100.0, 100.0], [0.0; 2], 1.0);
    b.shape = Shape::Polygon {
        points: vec![[0.0, 0.0], [20.0, 10.0], [40.0, 0.0], [20.0, 30.0]],
    };
    let s = scene(vec![ball([30.0, 30.0], [0.0; 2], 5.0), b], vec![], 5);
    let e = simulate(&s, &EventOptions::default()).unwrap_err();
    assert_eq!(e, RigidError::NonConvex { body: 1, vertex: 1 });
    assert!(e.to_string().starts_with("bodies[1].points"), "{e}");
}

#[test]
fn scene_ron_round_trips_and_reports_bad_values() {
    let text = r#"(bodies: [(shape: Circle(radius: 10.0), pos: (50.0, 50.0))], obstacles: [(points: [(0.0, 200.0), (256.0, 200.0)])], frames: 10)"#;
    let s = Scene::from_ron(text).unwrap();
    assert_eq!((s.fps, s.substeps, s.gravity), (24.0, 8, [0.0, 600.0]));
    assert_eq!(Scene::from_ron(&s.to_ron()).unwrap(), s);
    let bad = text.replace("radius: 10.0", "radius: -1.0");
    assert!(Scene::from_ron(&bad)
        .unwrap_err()
        .to_string()
        .starts_with("bodies[0].radius"));
    let e = Scene::from_ron("(bodies: [], frames: )").unwrap_err();
    assert!(e.to_string().contains("1:"), "position in {e}");
}
