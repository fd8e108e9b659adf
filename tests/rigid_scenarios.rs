//! Expressive rigid bodies end to end through the CLI (graphs/examples/rigid_*.ron),
//! asserting from the run's events which nodes and work items ran:
//! - offline: the database is analysed once; a new target re-runs only its simulation
//!   and the synthesis;
//! - interactive: adding one drawn frame to the manifest re-registers that frame alone
//!   (memo: the others hit) and re-runs the synthesis, nothing else;
//! - bad input: a manifest naming a frame the simulation lacks, and a drawing of the
//!   wrong size, fail naming the manifest, entry and file.

mod common;

use std::path::Path;

use common::*;
use inkgraph_rigid::style::{draw_all, Style};
use inkgraph_rigid::{presets, simulate, EventOptions};

fn copy_graph(ws: &Ws, name: &str) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .join("graphs/examples")
        .join(name);
    ws.write(name, &std::fs::read_to_string(src).unwrap());
}

/// The memo counts (hit, computed) a node reported.
fn memo(r: &Run, node: &str) -> (u64, u64) {
    let e = r
        .events
        .iter()
        .find(|e| e["event"] == "node_done" && e["node"] == node)
        .unwrap_or_else(|| panic!("no node_done for {node}"));
    (
        e["memo"]["hit"].as_u64().unwrap_or(0),
        e["memo"]["computed"].as_u64().unwrap_or(0),
    )
}

#[test]
fn offline_a_new_target_reruns_only_its_simulation_and_the_synthesis() {
    let ws = Ws::new();
    copy_graph(&ws, "rigid_offline.ron");
    let r = ws.run_ok("rigid_offline.ron", "cache", "out", &[]);
    assert_ran(
        &r,
        &["ball_a", "ball_c", "artist", "analysis", "target", "synth"],
        "first run",
    );
    assert_eq!(
        memo(&r, "analysis"),
        (0, 48),
        "every drawn frame registered once"
    );
    let r = ws.run_ok(
        "rigid_offline.ron",
        "cache",
        "out2",
        &["--set", "target.preset=two_balls_ramp"],
    );
    assert_ran(&r, &["target", "synth"], "new target");
}

/// Writes the artist model's drawings of `frames` of the interactive target and a
/// manifest naming them.
fn draw_manifest(ws: &Ws, frames: &[usize]) {
    let t = simulate(&presets::held_out_ball(24), &EventOptions::default()).unwrap();
    let drawn = draw_all(&t, 0, &Style::default(), [128, 128]);
    std::fs::create_dir_all(ws.path("ex")).unwrap();
    let mut entries = Vec::new();
    for &f in frames {
        let name = format!("ball_{f:03}.png");
        drawn[f]
            .image
            .to_dynamic()
            .to_luma8()
            .save(ws.path(&format!("ex/{name}")))
            .unwrap();
        entries.push(format!(
            "(image: \"{name}\", source: 0, frame: {f}, body: 0)"
        ));
    }
    ws.write("ex/drawings.manifest", &format!("[{}]", entries.join(", ")));
}

#[test]
fn interactive_one_more_drawing_reregisters_that_drawing_alone() {
    let ws = Ws::new();
    copy_graph(&ws, "rigid_interactive.ron");
    draw_manifest(&ws, &[15, 16, 19]);
    let r = ws.run_ok("rigid_interactive.ron", "cache", "out", &[]);
    assert_ran(&r, &["target", "drawn", "analysis", "synth"], "first run");
    assert_eq!(memo(&r, "analysis"), (0, 3));
    draw_manifest(&ws, &[15, 16, 19, 8]);
    let r = ws.run_ok("rigid_interactive.ron", "cache", "out2", &[]);
    assert_ran(&r, &["drawn", "analysis", "synth"], "one drawing added");
    assert_eq!(
        memo(&r, "analysis"),
        (3, 1),
        "the three old drawings hit, the new one is registered"
    );
}

#[test]
fn a_manifest_naming_a_missing_frame_or_a_wrong_size_drawing_is_refused() {
    let ws = Ws::new();
    copy_graph(&ws, "rigid_interactive.ron");
    draw_manifest(&ws, &[15]);
    ws.write(
        "ex/drawings.manifest",
        "[(image: \"ball_015.png\", frame: 40)]",
    );
    let r = ws.run("rigid_interactive.ron", "cache", "out", &[]);
    r.out.expect_contains(&[
        "drawings.manifest",
        "entry 0 (ball_015.png)",
        "frame 40 is past the simulation's 24 frames",
    ]);
    png(&ws.path("ex/small.png"), 64, 64, 255);
    ws.write(
        "ex/drawings.manifest",
        "[(image: \"ball_015.png\", frame: 15), (image: \"small.png\", frame: 3)]",
    );
    let r = ws.run("rigid_interactive.ron", "cache", "out", &[]);
    r.out.expect_contains(&[
        "drawings.manifest",
        "entry 1 (small.png)",
        "64×64, entry 0's is 128×128",
    ]);
}

#[test]
fn a_bad_scene_fails_in_its_node_naming_the_param_and_the_bodies() {
    let ws = Ws::new();
    let scene = |bodies: &str| {
        format!(
        "Graph(version: 1, nodes: {{ \"sim\": Node(op: \"rigid.simulate\", params: (scene: \"(bodies: [{bodies}], frames: 5)\")) }}, outputs: {{ \"t\": \"sim.events\" }})"
    )
    };
    let ball = |x: f64| format!("(shape: Circle(radius: 20.0), pos: ({x}, 100.0))");
    ws.write(
        "overlap.ron",
        &scene(&format!("{}, {}", ball(100.0), ball(130.0))),
    );
    let r = ws.run("overlap.ron", "cache", "out", &[]);
    r.out
        .expect_contains(&["sim", "scene", "bodies[0] and bodies[1] overlap at frame 0"]);
    let poly = "(shape: Polygon(points: [(0.0, 0.0), (20.0, 10.0), (40.0, 0.0), (20.0, 30.0)]), pos: (100.0, 100.0))";
    ws.write("concave.ron", &scene(poly));
    let r = ws.run("concave.ron", "cache", "out", &[]);
    r.out
        .expect_contains(&["sim", "bodies[0].points: the polygon is not convex"]);
}
