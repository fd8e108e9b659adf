//! The memo on a farm worker: a work item reads and writes the same memo
//! entries as a local run in the shared store, so an item computed by either
//! is a hit for the other, with the same output bytes; the item's record
//! counts its memo hits and computed items.

use std::path::Path;
use std::sync::Arc;

use inkgraph_farm::manifest::JobSource;
use inkgraph_farm::slurm::{SlurmConfig, SlurmDispatcher};
use inkgraph_farm::worker::{ensure_record, run_item, ItemJob, NoFaults};
use inkgraph_graph::doc::DocLimits;
use inkgraph_graph::plan::{Plan, PlanCtx};
use inkgraph_graph::store::Store;
use inkgraph_graph::{node, session, Engine, MemoStats, Registry, RunOptions};

node! {
    /// A scalar.
    pub mod num = "w.num", cites "utility";
    params {
        /// The value.
        value: f64 = 0.0;
    }
    inputs {}
    outputs { /// The value.
        v: f64, }
    run(_ctx, p, _inp) {
        Ok(Outputs { v: p.value })
    }
}

node! {
    /// The sum of cubes of its inputs, one memo item per input.
    pub mod cubes = "w.cubes", cites "utility", version(3);
    params {}
    inputs { /// The inputs.
        xs: Vec<f64>, }
    outputs { /// The sum.
        v: f64, }
    run(ctx, _p, inp) {
        let mut v = 0.0;
        for x in &inp.xs {
            v += ctx.memo("cube", &x.to_le_bytes(), || Ok(x * x * x))?;
        }
        Ok(Outputs { v })
    }
}

const GRAPH: &str = r#"Graph(version: 1, nodes: {
    "a": Node(op: "w.num", params: (value: 1.5)),
    "b": Node(op: "w.num", params: (value: 2.0)),
    "c": Node(op: "w.num", params: (value: -3.0)),
    "s": Node(op: "w.cubes", inputs: (xs: ["a", "b", "c"])),
}, outputs: { "s": "s.v" })"#;

fn registry() -> Arc<Registry> {
    let mut reg = Registry::new();
    reg.register(num::Node);
    reg.register(cubes::Node);
    Arc::new(reg)
}

fn plan_of(dir: &Path, sets: &[&str], store: &Store) -> Plan {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let l = session::load(&dir.join("g.ron"), &sets, DocLimits::default())
        .unwrap_or_else(|e| panic!("{}", e.render(false)));
    let v = session::variants(&l, &registry(), &DocLimits::default())
        .unwrap_or_else(|d| panic!("{}", d.render(&l.sources, false)));
    Plan::new(
        v.into_iter().next().unwrap().graph,
        PlanCtx::default(),
        store,
    )
    .unwrap()
}

/// Run every pending farm item of `plan`, as Slurm would; the memo counts
/// recorded by `s`'s item.
fn farm(engine: &Engine, plan: &Plan, dir: &Path, sets: &[&str]) -> MemoStats {
    let opts = RunOptions::default();
    let d = SlurmDispatcher::new(
        SlurmConfig::default(),
        JobSource {
            graph: dir.join("g.ron"),
            sets: sets.iter().map(|s| s.to_string()).collect(),
            variant: String::new(),
            max_sweep: 64,
        },
    );
    let fp = d.plan(engine, plan, &opts);
    let m = d.manifest(engine, plan, &opts, &fp);
    let mut memo = None;
    for (s, ms) in fp.stages.iter().zip(&m.stages) {
        for &k in &s.pending {
            let job = ItemJob {
                manifest: &m,
                stage: ms,
                item: k as usize,
                log: None,
                threads: 1,
                faults: &NoFaults,
            };
            let rec = run_item(engine, plan, &job).unwrap();
            if s.id == "s" {
                memo = Some(rec.memo);
            }
        }
    }
    memo.expect("s ran on the farm")
}

/// `s`'s memo counts and output id in a local run of `plan`.
fn local(engine: &Engine, plan: &Plan) -> (MemoStats, inkgraph_graph::Hash32) {
    let out = engine.run(plan, &RunOptions::default());
    assert!(out.ok);
    let r = out.nodes.iter().find(|r| r.node == "s").unwrap();
    (r.memo, r.outputs[0])
}

#[test]
fn farm_items_and_local_runs_share_memo_entries() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("g.ron"), GRAPH).unwrap();
    let store = Arc::new(Store::open(&dir.join("shared"), 1 << 24).unwrap());
    let engine = Engine::new(registry(), store.clone());

    // Local first: three items computed.
    let (memo, _) = local(&engine, &plan_of(dir, &[], &store));
    assert_eq!(
        memo,
        MemoStats {
            hit: 0,
            computed: 3
        }
    );
    // The farm with `b` changed computes exactly that item.
    let sets = ["b.value=5.0"];
    let plan = plan_of(dir, &sets, &store);
    let memo = farm(&engine, &plan, dir, &sets);
    assert_eq!(
        memo,
        MemoStats {
            hit: 2,
            computed: 1
        }
    );
    let farm_out = ensure_record(&engine, &plan, plan.index_of("s").unwrap()).unwrap();
    // A fresh local store computes the same bytes.
    let fresh = Arc::new(Store::in_memory(1 << 24));
    let fresh_engine = Engine::new(registry(), fresh.clone());
    let (memo, id) = local(&fresh_engine, &plan_of(dir, &sets, &fresh));
    assert_eq!(
        memo,
        MemoStats {
            hit: 0,
            computed: 3
        }
    );
    assert_eq!(farm_out.outputs[0], id);
    // The worker's item is a hit for a local run: only `c`'s new value runs.
    let (memo, _) = local(
        &engine,
        &plan_of(dir, &["b.value=5.0", "c.value=0.5"], &store),
    );
    assert_eq!(
        memo,
        MemoStats {
            hit: 2,
            computed: 1
        }
    );
}
