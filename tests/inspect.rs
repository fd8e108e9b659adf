//! `diff`, `explain`, `graph dot`, `nodes describe` and `compare`.

mod common;

use std::collections::BTreeSet;

use common::*;

/// PIPELINE with a stronger noise: noisy, den and after differ.
fn variant_b() -> String {
    PIPELINE.replace("sigma: 0.1", "sigma: 0.25")
}

/// The nodes `diff` lists under "running B after A".
fn diff_rerun(o: &Out) -> BTreeSet<String> {
    let tail = o
        .stdout
        .split("\nrunning ")
        .nth(1)
        .unwrap_or_else(|| panic!("no re-run list:\n{}", o.stdout));
    tail.lines()
        .skip(1)
        .filter(|l| l.starts_with("  "))
        .map(|l| l.split_whitespace().next().unwrap().to_string())
        .collect()
}

#[test]
fn diff_names_the_param_and_exactly_the_nodes_that_rerun() {
    let ws = Ws::new();
    ws.write("a.ron", PIPELINE);
    ws.write("b.ron", &variant_b());
    ws.run_ok("a.ron", "cache", "out", &[]);
    let o = ws.inkgraph(&["diff", "a.ron", "b.ron", "--cache-dir", "cache"]);
    o.expect_code(0);
    o.expect_contains(&["~ noisy.sigma: 0.1 -> 0.25", "3 of 6 node(s) differ"]);
    let changed: Vec<&str> = o
        .stdout
        .lines()
        .filter(|l| l.starts_with("~ ") || l.starts_with("+ ") || l.starts_with("- "))
        .collect();
    assert_eq!(
        changed,
        ["~ noisy.sigma: 0.1 -> 0.25"],
        "only the one param is reported changed:\n{}",
        o.stdout
    );
    let listed = diff_rerun(&o);
    assert_eq!(listed, set(&["noisy", "den", "after"]), "{}", o.stdout);
    assert!(
        o.stdout
            .lines()
            .filter(|l| l.starts_with("  "))
            .all(|l| l.ends_with("will run")),
        "{}",
        o.stdout
    );
    // The prediction is what the run does.
    let r = ws.run_ok("b.ron", "cache", "out_b", &[]);
    assert_eq!(r.ran(), listed);
    // Afterwards the same nodes differ from A, but are cached already.
    let o = ws.inkgraph(&["diff", "a.ron", "b.ron", "--cache-dir", "cache"]);
    assert_eq!(diff_rerun(&o), listed);
    assert!(
        o.stdout
            .lines()
            .filter(|l| l.starts_with("  "))
            .all(|l| l.ends_with("cached already")),
        "{}",
        o.stdout
    );
    // A graph against itself: nothing.
    let o = ws.inkgraph(&["diff", "a.ron", "a.ron", "--cache-dir", "cache"]);
    assert!(diff_rerun(&o).is_empty(), "{}", o.stdout);
    o.expect_contains(&["0 of 6 node(s) differ"]);
    // Ops and nodes added or removed are named.
    ws.write("c.ron", &PIPELINE.replace(r#""grad": Node(op: "gen.pattern", params: (width: 40, height: 32, kind: "gradient")),"#, r#""grad": Node(op: "gen.pattern", params: (width: 40, height: 32, kind: "gradient")),
        "extra": Node(op: "math.constant", params: (value: 2.0)),"#));
    let o = ws.inkgraph(&["diff", "a.ron", "c.ron", "--cache-dir", "cache"]);
    o.expect_contains(&["+ node extra (math.constant)"]);
}

#[test]
fn explain_says_hit_for_cached_and_run_with_the_reason_for_changed() {
    let ws = Ws::new();
    ws.write("a.ron", PIPELINE);
    ws.write("b.ron", &variant_b());
    ws.run_ok("a.ron", "cache", "out", &[]);
    let o = ws.inkgraph(&["explain", "a.ron", "den", "--cache-dir", "cache"]);
    o.expect_code(0);
    o.expect_contains(&["node `den`", "radius = 1", "cache HIT"]);
    assert!(!o.stdout.contains("will RUN"), "{}", o.stdout);
    // The changed node: its own params changed, its input is cached.
    let o = ws.inkgraph(&["explain", "b.ron", "noisy", "--cache-dir", "cache"]);
    o.expect_code(0);
    o.expect_contains(&[
        "node `noisy`",
        "sigma = 0.25",
        "clean.image",
        "cached",
        "will RUN",
        "param",
    ]);
    assert!(!o.stdout.contains("HIT"), "{}", o.stdout);
    // Downstream of it: runs because noisy is not cached.
    let o = ws.inkgraph(&["explain", "b.ron", "den", "--cache-dir", "cache"]);
    o.expect_contains(&["will RUN", "upstream node(s) noisy are not cached"]);
    // Untouched by the change.
    let o = ws.inkgraph(&["explain", "b.ron", "gm", "--cache-dir", "cache"]);
    o.expect_contains(&["cache HIT"]);
    // After running B, its changed node is a hit too.
    ws.run_ok("b.ron", "cache", "out_b", &[]);
    ws.inkgraph(&["explain", "b.ron", "noisy", "--cache-dir", "cache"])
        .expect_contains(&["cache HIT"]);
    // A node that does not exist.
    let o = ws.inkgraph(&["explain", "a.ron", "nosuch", "--cache-dir", "cache"]);
    assert_eq!(o.code, 2);
    o.expect_contains(&["no node `nosuch`"]);
}

#[test]
fn graph_dot_has_every_edge() {
    let ws = Ws::new();
    ws.write("a.ron", PIPELINE);
    let o = ws.inkgraph(&["graph", "dot", "a.ron"]);
    o.expect_code(0);
    assert!(o.stdout.trim_start().starts_with("digraph"), "{}", o.stdout);
    assert!(o.stdout.trim_end().ends_with('}'));
    for edge in [
        r#""clean" -> "noisy" [label="image→image"]"#,
        r#""noisy" -> "den" [label="image→image"]"#,
        r#""den" -> "after" [label="image→a"]"#,
        r#""clean" -> "after" [label="image→b"]"#,
        r#""grad" -> "gm" [label="image→image"]"#,
        r#""den" -> "out:den""#,
        r#""after" -> "out:after""#,
        r#""gm" -> "out:gm""#,
    ] {
        assert!(o.stdout.contains(edge), "missing {edge}\n{}", o.stdout);
    }
    let node_edges = o
        .stdout
        .lines()
        .filter(|l| l.contains("->") && !l.contains("out:"))
        .count();
    assert_eq!(node_edges, 5, "{}", o.stdout);
    for n in PIPELINE_NODES {
        assert!(
            o.stdout.contains(&format!("\"{n}\" [label=")),
            "node {n}\n{}",
            o.stdout
        );
    }
}

#[test]
fn nodes_describe_json_lists_params_with_default_and_range() {
    let ws = Ws::new();
    let o = ws.inkgraph(&["nodes", "describe", "filter.median", "--json"]);
    o.expect_code(0);
    let v: serde_json::Value =
        serde_json::from_str(&o.stdout).unwrap_or_else(|e| panic!("{e}\n{}", o.stdout));
    assert_eq!(v["name"], "filter.median");
    assert_eq!(v["inputs"][0]["name"], "image");
    assert_eq!(v["inputs"][0]["ty"], "Image");
    assert_eq!(v["outputs"][0]["name"], "image");
    let params = v["params"].as_array().unwrap();
    let radius = params
        .iter()
        .find(|p| p["name"] == "radius")
        .expect("radius param");
    assert_eq!(radius["kind"], "int");
    assert_eq!(radius["default"], 1);
    assert_eq!(radius["min"], 0.0);
    assert_eq!(radius["max"], 32.0);
    assert!(!radius["doc"].as_str().unwrap().is_empty());
    // A required param has no default.
    let o = ws.inkgraph(&["nodes", "describe", "io.load_image", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    let path = v["params"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "path")
        .unwrap()
        .clone();
    assert!(path["default"].is_null(), "{path}");
    // Unknown ops get a suggestion.
    let o = ws.inkgraph(&["nodes", "describe", "filter.medain"]);
    assert_eq!(o.code, 2);
    o.expect_contains(&["did you mean `filter.median`?"]);
    // Every op of `nodes list --json` describes itself: its name, a summary,
    // typed ports and documented params.
    let o = ws.inkgraph(&["nodes", "list", "--json"]);
    let all: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    let all = all.as_array().unwrap();
    assert!(all.len() >= 30, "{} ops", all.len());
    assert!(all.iter().any(|op| op["name"] == "filter.median"));
    for op in all {
        let name = op["name"].as_str().unwrap();
        let o = ws.inkgraph(&["nodes", "describe", name, "--json"]);
        o.expect_code(0);
        let v: serde_json::Value =
            serde_json::from_str(&o.stdout).unwrap_or_else(|e| panic!("{name}: {e}\n{}", o.stdout));
        assert_eq!(v["name"], name);
        assert!(
            v["doc"].as_str().is_some_and(|d| !d.is_empty()),
            "{name}: {v}"
        );
        assert!(
            !v["outputs"].as_array().unwrap().is_empty(),
            "{name}: no outputs"
        );
        for port in v["inputs"]
            .as_array()
            .unwrap()
            .iter()
            .chain(v["outputs"].as_array().unwrap())
        {
            assert!(
                port["name"].as_str().is_some_and(|n| !n.is_empty()),
                "{name}: {port}"
            );
            assert!(
                port["ty"].as_str().is_some_and(|t| !t.is_empty()),
                "{name}: {port}"
            );
        }
        for p in v["params"].as_array().unwrap() {
            assert!(p["kind"].as_str().is_some(), "{name}: {p}");
            assert!(
                p["doc"].as_str().is_some_and(|d| !d.is_empty()),
                "{name}: param {p} has no doc"
            );
        }
    }
}

#[test]
fn compare_writes_compare_json_and_a_sheet_png() {
    let ws = Ws::new();
    ws.write("a.ron", PIPELINE);
    ws.write("b.ron", &variant_b());
    let o = ws.inkgraph(&[
        "compare",
        "a.ron",
        "b.ron",
        "--cache-dir",
        "cache",
        "--out",
        "cmp",
        "--threads",
        "2",
    ]);
    o.expect_code(0);
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(ws.path("cmp/compare.json")).expect("compare.json"))
            .unwrap();
    // den differs: finite PSNR, SSIM below 1, a sheet.
    let den = &v["den"];
    assert!(den["psnr"].as_f64().unwrap() > 10.0, "{v:#}");
    assert!(den["ssim"].as_f64().unwrap() < 1.0);
    assert!(den["max_abs_diff"].as_f64().unwrap() > 0.0);
    assert_eq!(den["frames_compared"], 1);
    // gm is the same in both: identical.
    assert!(v["gm"]["psnr"].is_null(), "{v:#}");
    assert_eq!(v["gm"]["max_abs_diff"], 0.0);
    // Tables are reported side by side.
    assert!(
        v["after"]["a"]["psnr"].as_f64().unwrap() > v["after"]["b"]["psnr"].as_f64().unwrap(),
        "less noise, better PSNR: {v:#}"
    );
    // The sheet: A on top of B, one 48x40 cell each with a one-line caption
    // (9 px of text and 2 of margin), readable as PNG.
    let sheet = image::open(ws.path("cmp/den.png")).expect("den.png is a PNG");
    assert_eq!(
        (sheet.width(), sheet.height()),
        (48 + 8, 2 * (40 + 11) + 12)
    );
    assert!(ws.path("cmp/gm.png").is_file());
}
