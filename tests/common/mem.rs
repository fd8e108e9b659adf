//! Running a graph in memory through the engine (no binary, no disk cache) and
//! reading its named outputs.

use std::path::Path;
use std::sync::Arc;

use inkgraph_graph::doc::DocLimits;
use inkgraph_graph::plan::{Plan, PlanCtx};
use inkgraph_graph::session;
use inkgraph_graph::store::Store;
use inkgraph_graph::{Engine, RunOptions, Value};

/// Run a graph (file + overrides) in memory; returns the named outputs.
pub fn run_in_memory(path: &Path, sets: &[&str], threads: usize) -> Vec<(String, Value)> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let l = session::load(path, &sets, DocLimits::default())
        .unwrap_or_else(|e| panic!("{}", e.render(false)));
    let reg = inkgraph_nodes::registry();
    let v = session::variants(&l, &reg, &DocLimits::default())
        .unwrap_or_else(|d| panic!("{}", d.render(&l.sources, false)));
    let store = Arc::new(Store::in_memory(1 << 30));
    let plan = Plan::new(
        v.into_iter().next().unwrap().graph,
        PlanCtx::default(),
        &store,
    )
    .unwrap();
    let e = Engine::new(Arc::new(reg), store);
    let out = e.run(
        &plan,
        &RunOptions {
            threads,
            ..Default::default()
        },
    );
    for n in &out.nodes {
        assert!(n.error.is_none(), "node {} failed: {:?}", n.node, n.error);
    }
    assert!(out.ok);
    plan.outputs()
        .iter()
        .map(|o| {
            let id = out.port_ids[&o.src];
            (
                o.name.clone(),
                out.values
                    .get(&o.src)
                    .cloned()
                    .unwrap_or_else(|| e.load(&id).unwrap()),
            )
        })
        .collect()
}

pub fn get<'a>(outs: &'a [(String, Value)], name: &str) -> &'a Value {
    &outs
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no output {name}"))
        .1
}

pub fn table(v: &Value) -> &serde_json::Value {
    match v {
        Value::Table(t) => t,
        _ => panic!("not a table"),
    }
}
