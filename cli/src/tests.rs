//! The CLI end to end in process, with one extra op: a kernel error's source
//! chain reaches the CLI's text (the run report it writes, the line it prints).

use clap::Parser;
use inkgraph_graph::{node, NodeError};

use super::{Cli, Cmd};

/// A kernel error that displays only itself and returns its cause.
#[derive(Debug)]
struct SolveError {
    layer: usize,
    source: std::io::Error,
}

impl std::fmt::Display for SolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the solve of layer {} failed", self.layer)
    }
}

impl std::error::Error for SolveError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

node! {
    /// Fails with a kernel error on its input.
    pub mod kfail = "test.kernel_fail", cites "utility";
    params {}
    inputs {}
    outputs { /// Never produced.
        v: f64, }
    run(_ctx, _p, _inp) {
        let source = std::io::Error::other("the scratch disk is full");
        Err(NodeError::input("mask", SolveError { layer: 2, source }))
    }
}

#[test]
fn a_kernel_errors_source_chain_reaches_the_cli_report() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("g.ron");
    std::fs::write(
        &g,
        r#"Graph(version: 1, nodes: { "k": Node(op: "test.kernel_fail") }, outputs: { "k": "k.v" })"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    let cache = dir.path().join("cache");
    let args = [
        "inkgraph".as_ref(),
        "run".as_ref(),
        g.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--cache-dir".as_ref(),
        cache.as_os_str(),
        "--quiet".as_ref(),
    ];
    let Cmd::Run(a) = Cli::try_parse_from(args).unwrap().cmd else {
        panic!("not a run");
    };
    let mut reg = inkgraph_nodes::registry();
    reg.register(kfail::Node);
    assert_eq!(crate::run::run(&reg, a).unwrap(), 1, "the run fails");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report").join("report.json")).unwrap())
            .unwrap();
    let node = report["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["node"] == "k")
        .unwrap();
    assert_eq!(
        node["error"],
        "input `mask`: the solve of layer 2 failed: the scratch disk is full"
    );
}

#[test]
fn top_level_errors_print_each_cause_once() {
    let e =
        anyhow::Error::new(std::io::Error::other("disk full")).context("writing the run report");
    assert_eq!(super::error_text(&e), "writing the run report: disk full");
    // An error that displays its source already is not repeated.
    let e = anyhow::Error::new(NodeError::input("mask", "not connected"));
    assert_eq!(super::error_text(&e), "input `mask`: not connected");
}
