//! Node errors keep their typed sources: a kernel error's own causes reach the
//! failure message of the run (which the CLI prints), each cause once.

use std::sync::Arc;

use inkgraph_graph::doc::DocLimits;
use inkgraph_graph::plan::{Plan, PlanCtx};
use inkgraph_graph::store::Store;
use inkgraph_graph::{chain, node, session, Engine, Event, NodeError, Registry, RunOptions};

/// A kernel error in the style of the API guidelines: it displays only itself
/// and returns its cause from `source()`.
#[derive(Debug, thiserror::Error)]
#[error("the solve of layer {layer} failed")]
struct SolveError {
    layer: usize,
    source: std::io::Error,
}

/// A kernel error that displays its source too (as many do).
#[derive(Debug, thiserror::Error)]
#[error("stroke {stroke}: {source}")]
struct StrokeError {
    stroke: usize,
    source: SolveError,
}

fn solve_failure() -> SolveError {
    SolveError {
        layer: 2,
        source: std::io::Error::other("the scratch disk is full"),
    }
}

node! {
    /// Fails with a kernel error on its input.
    pub mod kfail = "t.kernel_fail", cites "utility";
    params {
        /// Which kind of failure.
        nested: bool = false;
    }
    inputs {}
    outputs { /// Never produced.
        v: f64, }
    run(_ctx, p, _inp) {
        let e = solve_failure();
        if p.nested {
            return Err(NodeError::frame(7, StrokeError { stroke: 3, source: e }));
        }
        Err(NodeError::input("mask", e))
    }
}

#[test]
fn chain_prints_each_cause_once() {
    let e = NodeError::input("mask", solve_failure());
    assert_eq!(e.to_string(), "input `mask`: the solve of layer 2 failed");
    assert_eq!(
        chain(&e),
        "input `mask`: the solve of layer 2 failed: the scratch disk is full"
    );
    // A plain message is not repeated.
    assert_eq!(
        chain(&NodeError::param("sigma", "must be > 0")),
        "param `sigma`: must be > 0"
    );
    // The kernel's error stays typed.
    let kept = e
        .kernel_source()
        .and_then(|s| s.downcast_ref::<SolveError>());
    assert_eq!(kept.map(|k| k.layer), Some(2));
    let e = NodeError::kernel(solve_failure());
    assert_eq!(
        chain(&e),
        "the solve of layer 2 failed: the scratch disk is full"
    );
}

fn run(nested: bool) -> (String, String) {
    let dir = tempfile::tempdir().unwrap();
    let g = format!(
        r#"Graph(version: 1, nodes: {{ "k": Node(op: "t.kernel_fail", params: (nested: {nested})) }}, outputs: {{ "k": "k.v" }})"#
    );
    std::fs::write(dir.path().join("g.ron"), g).unwrap();
    let mut reg = Registry::new();
    reg.register(kfail::Node);
    let reg = Arc::new(reg);
    let l = session::load(&dir.path().join("g.ron"), &[], DocLimits::default())
        .unwrap_or_else(|e| panic!("{}", e.render(false)));
    let v = session::variants(&l, &reg, &DocLimits::default())
        .unwrap_or_else(|d| panic!("{}", d.render(&l.sources, false)));
    let store = Arc::new(Store::in_memory(1 << 20));
    let plan = Plan::new(
        v.into_iter().next().unwrap().graph,
        PlanCtx::default(),
        &store,
    )
    .unwrap();
    let (tx, rx) = crossbeam_channel::unbounded();
    let opts = RunOptions {
        events: Some(tx),
        ..RunOptions::default()
    };
    let out = Engine::new(reg, store).run(&plan, &opts);
    drop(opts);
    assert!(!out.ok);
    let event = rx
        .iter()
        .find_map(|e| match e {
            Event::Error { node, message } if node == "k" => Some(message),
            _ => None,
        })
        .expect("an error event");
    (out.nodes[0].error.clone().unwrap(), event)
}

#[test]
fn a_kernel_errors_causes_reach_the_run_report_and_events() {
    let (report, event) = run(false);
    assert_eq!(
        report,
        "input `mask`: the solve of layer 2 failed: the scratch disk is full"
    );
    assert_eq!(event, report);
    // Sources that are displayed already are not repeated.
    let (report, _) = run(true);
    assert_eq!(
        report,
        "frame 7: stroke 3: the solve of layer 2 failed: the scratch disk is full"
    );
}
