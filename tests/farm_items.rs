//! The farm's work-item API in process, no batch system: plan the items,
//! run each through `worker::run_item` with a [`Faults`] the test implements,
//! and check exactly which items a re-plan leaves to run and that the
//! assembled outputs equal a local run's bytes.

mod slurm_util;

use std::path::Path;
use std::sync::Arc;

use inkgraph_farm::manifest::{JobSource, Manifest};
use inkgraph_farm::plan::FarmPlan;
use inkgraph_farm::slurm::{SlurmConfig, SlurmDispatcher};
use inkgraph_farm::worker::{ensure_record, run_item, Faults, ItemJob, NoFaults};
use inkgraph_graph::doc::DocLimits;
use inkgraph_graph::plan::{Plan, PlanCtx};
use inkgraph_graph::session;
use inkgraph_graph::store::Store;
use inkgraph_graph::{chain, Engine, RunOptions};

use slurm_util::{write_frames, GRAPH};

/// Fails one item of one node, as a worker crash that still records would.
struct FailItem(&'static str, usize);

impl Faults for FailItem {
    fn inject(&self, node: &str, item: usize) -> Option<String> {
        (node == self.0 && item == self.1).then(|| format!("injected failure of {node}:{item}"))
    }
}

fn plan_of(dir: &Path, store: &Arc<Store>) -> Plan {
    let l = session::load(&dir.join("g.ron"), &[], DocLimits::default())
        .unwrap_or_else(|e| panic!("{}", e.render(false)));
    let v = session::variants(&l, &inkgraph_nodes::registry(), &DocLimits::default())
        .unwrap_or_else(|d| panic!("{}", d.render(&l.sources, false)));
    Plan::new(
        v.into_iter().next().unwrap().graph,
        PlanCtx::default(),
        store,
    )
    .unwrap()
}

/// Plan the farm run and run every pending item in stage order, the way
/// Slurm would with dependencies honoured; per stage, the items that failed.
fn run_all(
    engine: &Engine,
    plan: &Plan,
    dir: &Path,
    faults: &dyn Faults,
) -> (FarmPlan, Vec<Vec<(usize, String)>>) {
    let opts = RunOptions::default();
    let d = SlurmDispatcher::new(
        SlurmConfig::default(),
        JobSource {
            graph: dir.join("g.ron"),
            sets: vec![],
            variant: String::new(),
            max_sweep: 64,
        },
    );
    let fp = d.plan(engine, plan, &opts);
    let m: Manifest = d.manifest(engine, plan, &opts, &fp);
    let mut failed = vec![];
    for (s, ms) in fp.stages.iter().zip(&m.stages) {
        let mut f = vec![];
        for &k in &s.pending {
            let job = ItemJob {
                manifest: &m,
                stage: ms,
                item: k as usize,
                log: None,
                threads: 1,
                faults,
            };
            if let Err(e) = run_item(engine, plan, &job) {
                f.push((k as usize, chain(&e)));
            }
        }
        failed.push(f);
    }
    (fp, failed)
}

fn pending(fp: &FarmPlan) -> Vec<(String, Vec<u32>)> {
    fp.stages
        .iter()
        .map(|s| (s.id.clone(), s.pending.clone()))
        .collect()
}

#[test]
fn an_injected_item_failure_is_recorded_and_only_its_items_run_again() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_frames(dir, 40);
    std::fs::write(dir.join("g.ron"), GRAPH).unwrap();
    let store = Arc::new(Store::open(&dir.join("shared"), 1 << 28).unwrap());
    let engine = Engine::new(Arc::new(inkgraph_nodes::registry()), store.clone());
    let plan = plan_of(dir, &store);

    let (fp, failed) = run_all(&engine, &plan, dir, &FailItem("m1", 2));
    let all: Vec<(String, Vec<u32>)> = ["load", "m1", "m2"]
        .iter()
        .map(|n| (n.to_string(), (0..3).collect()))
        .chain(["last", "gif"].iter().map(|n| (n.to_string(), vec![0])))
        .collect();
    assert_eq!(pending(&fp), all);
    let ids: Vec<&str> = fp.stages.iter().map(|s| s.id.as_str()).collect();
    let at = |id: &str| ids.iter().position(|s| *s == id).unwrap();
    // The injected failure, named with its node, item and frames; the item of
    // m2 that reads it and both whole-node consumers fail for want of input.
    assert_eq!(failed[at("m1")].len(), 1);
    let (k, e) = &failed[at("m1")][0];
    assert_eq!(*k, 2);
    assert_eq!(
        e,
        "node `m1`, item 2 (frames 32..40): injected failure of m1:2"
    );
    let rec = store
        .get_item(&fp.stages[at("m1")].item_key(2))
        .expect("the failure is recorded");
    assert!(!rec.ok && rec.error.as_deref() == Some(e.as_str()));
    assert_eq!(
        failed[at("m2")].iter().map(|f| f.0).collect::<Vec<_>>(),
        [2]
    );
    assert!(failed[at("m2")][0]
        .1
        .contains("item 2 of node `m1` is not in the store"));
    assert_eq!(failed[at("last")].len(), 1);
    assert_eq!(failed[at("gif")].len(), 1);
    assert!(failed[at("load")].is_empty());

    // A re-plan keeps every item that succeeded; no fault this time.
    let (fp2, failed2) = run_all(&engine, &plan, dir, &NoFaults);
    let want: Vec<(String, Vec<u32>)> = [
        ("load", vec![]),
        ("m1", vec![2]),
        ("m2", vec![2]),
        ("last", vec![0]),
        ("gif", vec![0]),
    ]
    .into_iter()
    .map(|(n, p)| (n.to_string(), p))
    .collect();
    assert_eq!(pending(&fp2), want);
    assert!(failed2.iter().all(|f| f.is_empty()), "{failed2:?}");

    // The outputs assembled from the items are a local run's bytes.
    let local_store = Arc::new(Store::in_memory(1 << 28));
    let local = Engine::new(Arc::new(inkgraph_nodes::registry()), local_store.clone());
    let lplan = plan_of(dir, &local_store);
    let out = local.run(&lplan, &RunOptions::default());
    assert!(out.ok);
    for o in plan.outputs() {
        let farm = ensure_record(&engine, &plan, o.src.node).expect("assembled");
        assert_eq!(
            farm.outputs[o.src.port.index()],
            out.port_ids[&o.src],
            "output `{}`",
            o.name
        );
    }
}
