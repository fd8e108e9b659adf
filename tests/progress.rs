//! Progress events (issue 19): a long op reports its work through
//! `ctx.progress`, so `run --json` carries more than two `progress` events for
//! it, `done` increasing, `total` fixed, ending at `total` — what the CLI's bar
//! turns into a fraction and an ETA.

mod common;

use common::Ws;

/// The time-lapse generator reports after every batch of 32 frames; at this
/// size a batch takes well over the engine's 50 ms throttle in a test build.
const GRAPH: &str = r#"Graph(version: 1, nodes: {
    "video": Node(op: "timelapse.generate", params: (width: 160, height: 160, frames: 640, strokes: 20)),
    "last":  Node(op: "viz.contact_sheet", params: (cell: 64, frames_per_seq: 1), inputs: (items: ["video.frames"])),
}, outputs: { "last": "last.image" })"#;

#[test]
fn a_long_op_reports_increasing_progress_to_its_total() {
    let ws = Ws::new();
    ws.write("g.ron", GRAPH);
    let r = ws.run_ok("g.ron", "cache", "out", &[]);
    let ev: Vec<(u64, u64)> = r
        .events
        .iter()
        .filter(|e| e["event"] == "progress" && e["node"] == "video")
        .map(|e| (e["done"].as_u64().unwrap(), e["total"].as_u64().unwrap()))
        .collect();
    assert!(ev.len() > 2, "progress events of `video`: {ev:?}");
    let total = ev[0].1;
    assert_eq!(total, 640, "{ev:?}");
    assert!(ev.iter().all(|&(_, t)| t == total), "total changed: {ev:?}");
    assert!(
        ev.windows(2).all(|w| w[0].0 < w[1].0),
        "done not increasing: {ev:?}"
    );
    assert_eq!(ev.last().unwrap().0, total, "{ev:?}");
    // Every progress event of a node falls between its start and its end.
    let at = |kind: &str| {
        r.events
            .iter()
            .position(|e| e["event"] == kind && e["node"] == "video")
            .unwrap()
    };
    let first_progress = r
        .events
        .iter()
        .position(|e| e["event"] == "progress")
        .unwrap();
    assert!(at("node_start") < first_progress && first_progress < at("node_done"));
}
