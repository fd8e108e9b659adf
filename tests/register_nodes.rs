//! The registration and morphing nodes end to end (graphs/examples/register.ron): each
//! registration recovers its generated case's known warp to the issue's targets through
//! the graph, the pictures have their sizes, the morph strip starts and ends at the
//! inputs, the run gives the same bytes at 1 and 2 threads, and bad input fails in the
//! node that gets it, naming the node and the port.

mod common;

use std::path::{Path, PathBuf};

use common::mem::{get, run_in_memory, table};
use common::*;
use inkgraph_graph::value::encode;
use inkgraph_graph::{Mesh, Value};
use inkgraph_nodes::register::{Warp, WarpKind};

fn graph() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .join("graphs/examples/register.ron")
}

fn warp(v: &Value) -> &Warp {
    v.custom::<Warp>().expect("a Warp")
}

fn pixels(v: &Value) -> (u32, u32, Vec<f32>) {
    match v {
        Value::Image(i) => (i.width, i.height, i.to_f32()),
        _ => panic!("not an image"),
    }
}

fn mesh(v: &Value) -> &Mesh {
    match v {
        Value::Mesh(m) => m,
        _ => panic!("not a mesh"),
    }
}

/// Mean over the lattice vertices of |q + d(q) − r|: the deformed vertex `q` carried back
/// by the true field (target → source) against its rest position `r`.
fn lattice_error(w: &Warp, truth: &Warp, identity: bool) -> f64 {
    let (WarpKind::Meshes(layers), WarpKind::Field(d)) = (&w.kind, &truth.kind) else {
        panic!("a mesh warp and a true field");
    };
    let l = &layers[0];
    let sum: f64 = l
        .rest
        .iter()
        .zip(&l.deformed)
        .map(|(r, q)| {
            let q = if identity { *r } else { *q };
            let u = d.sample(q[0] as f32, q[1] as f32);
            (q[0] + u[0] as f64 - r[0]).hypot(q[1] + u[1] as f64 - r[1])
        })
        .sum();
    sum / l.rest.len() as f64
}

#[test]
fn the_example_graph_recovers_its_known_warps_at_any_thread_count() {
    let outs = run_in_memory(&graph(), &[], 2);

    // ARAP: mean control-point error ≤ 1 px (issue 14's target).
    let (w, truth) = (
        warp(get(&outs, "arap_warp")),
        warp(get(&outs, "doodle_truth")),
    );
    let (err, none) = (
        lattice_error(w, truth, false),
        lattice_error(w, truth, true),
    );
    assert!(
        err <= 1.0 && none > 3.0,
        "ARAP {err:.3} px (identity {none:.2} px)"
    );

    // The source carried by the warp matches the target inside the target's shape
    // better than the source itself does.
    let (_, _, applied) = pixels(get(&outs, "applied"));
    let (_, _, cov) = pixels(get(&outs, "applied_coverage"));
    let (_, _, src) = pixels(get(&outs, "doodle_source"));
    let (_, _, tgt) = pixels(get(&outs, "doodle_target"));
    let (_, _, inside) = pixels(get(&outs, "doodle_target_mask"));
    let diff = |a: &[f32]| -> f64 {
        let n = inside.iter().filter(|&&m| m > 0.5).count() as f64;
        (0..a.len())
            .filter(|&i| inside[i] > 0.5)
            .map(|i| (a[i] - tgt[i]).abs() as f64)
            .sum::<f64>()
            / n
    };
    let composited: Vec<f32> = (0..applied.len())
        .map(|i| cov[i] * applied[i] + (1.0 - cov[i]))
        .collect();
    let (after, before) = (diff(&composited), diff(&src));
    assert!(
        after < 0.5 * before,
        "warped source vs target {after:.4}, source vs target {before:.4}"
    );

    // Quadratic: D within 2 % of the truth in the shape's frame (centre 128, half-side 48).
    let (WarpKind::Quadratic(d), WarpKind::Quadratic(t)) = (
        &warp(get(&outs, "quadratic_warp")).kind,
        &warp(get(&outs, "square_truth")).kind,
    ) else {
        panic!("quadratic warps");
    };
    let rel = d
        .in_frame([128.0, 128.0], 48.0)
        .relative_error(&t.in_frame([128.0, 128.0], 48.0));
    assert!(rel <= 0.02, "quadratic: D within {:.2} %", 100.0 * rel);
    let dt = table(get(&outs, "quadratic_d"));
    assert_eq!(dt["d"][0].as_array().unwrap().len(), 6);
    assert!(dt["points"].as_u64().unwrap() >= 6);

    // Dense: mean endpoint error ≤ 0.5 px inside the shape.
    let (WarpKind::Field(f), WarpKind::Field(tf)) = (
        &warp(get(&outs, "dense_warp")).kind,
        &warp(get(&outs, "blob_truth")).kind,
    ) else {
        panic!("fields");
    };
    let (_, _, shape) = pixels(get(&outs, "blob_target_mask"));
    let inside: Vec<usize> = (0..shape.len()).filter(|&i| shape[i] > 0.5).collect();
    let epe = inside
        .iter()
        .map(|&i| ((f.data[i][0] - tf.data[i][0]).hypot(f.data[i][1] - tf.data[i][1])) as f64)
        .sum::<f64>()
        / inside.len() as f64;
    assert!(epe <= 0.5, "dense: mean endpoint error {epe:.3} px");

    // Layered: one lattice per layer.
    match &warp(get(&outs, "layered_warp")).kind {
        WarpKind::Meshes(l) => assert_eq!(l.len(), 2),
        _ => panic!("layered meshes"),
    }

    // Pictures: the registrations' at twice the target's size, RGB.
    for name in [
        "arap_before",
        "arap_after",
        "arap_lattice",
        "layered_after",
        "layered_lattice",
        "quadratic_after",
    ] {
        let (w, h, px) = pixels(get(&outs, name));
        assert_eq!((w, h, px.len()), (512, 512, 512 * 512 * 3), "{name}");
    }
    let (w, h, _) = pixels(get(&outs, "dense_wheel"));
    assert_eq!((w, h), (128, 128));

    // The strip runs from image 0 (w = e₀) to image 1 (w = e₁): 5 frames of 128 px.
    let (sw, sh, strip) = pixels(get(&outs, "morph_strip"));
    assert_eq!((sw, sh), (5 * 128 + 4 * 4, 128));
    let (_, _, b_src) = pixels(get(&outs, "blob_source"));
    let (_, _, b_tgt) = pixels(get(&outs, "blob_target"));
    for y in 0..128usize {
        for x in 0..128usize {
            let first = strip[(y * sw as usize + x) * 3];
            let last = strip[(y * sw as usize + x + 4 * 132) * 3];
            assert_eq!(first, b_tgt[y * 128 + x], "strip start at ({x}, {y})");
            assert_eq!(last, b_src[y * 128 + x], "strip end at ({x}, {y})");
        }
    }

    // N-way ARAP halfway between the rest and the deformed lattice: every vertex between.
    let (rest, moved, half) = (
        &warp(get(&outs, "arap_warp")).kind,
        mesh(get(&outs, "arap_mesh")),
        mesh(get(&outs, "nway_arap")),
    );
    let WarpKind::Meshes(l) = rest else { panic!() };
    assert_eq!(half.triangles, moved.triangles);
    let mean_gap: f64 = half
        .positions
        .iter()
        .zip(&l[0].rest)
        .zip(&moved.positions)
        .map(|((h, r), m)| {
            let mid = [(r[0] + m[0] as f64) / 2.0, (r[1] + m[1] as f64) / 2.0];
            (h[0] as f64 - mid[0]).hypot(h[1] as f64 - mid[1])
        })
        .sum::<f64>()
        / half.positions.len() as f64;
    assert!(
        mean_gap < 1.0,
        "N-way ARAP ½: {mean_gap:.3} px from the vertex midpoints"
    );

    // Same bytes at 1 thread.
    let one = run_in_memory(&graph(), &[], 1);
    for ((name, a), (_, b)) in outs.iter().zip(&one) {
        assert_eq!(
            encode(a),
            encode(b),
            "{name} differs between 2 threads and 1"
        );
    }
}

#[test]
fn images_of_different_sizes_fail_in_the_registration_naming_node_and_port() {
    let ws = Ws::new();
    let g = ws.write(
        "g.ron",
        r#"Graph(version: 1, nodes: {
    "small": Node(op: "register.example", params: (case: "arap", seed: 1, size: 128)),
    "big":   Node(op: "register.example", params: (case: "arap", seed: 1, size: 192)),
    "reg":   Node(op: "register.arap", inputs: (source: "small.source", mask: "small.mask", target: "big.target")),
  },
  outputs: { "after": "reg.after" },
)"#,
    );
    let r = ws.run(&g.display().to_string(), "cache", "out", &[]);
    r.out.expect_code(1);
    let errs = r.errors();
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert_eq!(errs[0].0, "reg", "the error names the node");
    for needle in ["input `target`", "source is 128x128 but target is 192x192"] {
        assert!(
            errs[0].1.contains(needle),
            "{:?} lacks {needle:?}",
            errs[0].1
        );
    }
}
