//! The memo in engine runs: a node whose items are its inputs re-runs exactly
//! the items whose input changed, on both executors, at any thread count; a
//! damaged memo entry is recomputed; `--force` recomputes every item.

use std::collections::BTreeMap;
use std::sync::Arc;

use rayon::prelude::*;

use super::*;
use crate::doc::DocLimits;
use crate::memo::{memo_key, MemoStats};
use crate::node::{Inputs, NodeError, Op, OpSpec, PortSpec, RunCtx};
use crate::params::NoParams;
use crate::plan::PlanCtx;
use crate::session;
use crate::value::ValueType;

crate::params! {
    /// Params of `m.num`.
    pub struct NumParams {
        /// The value.
        value: f64 = 0.0;
    }
}

/// `m.num`: a scalar.
struct Num;
impl Op for Num {
    type Params = NumParams;
    fn spec(&self) -> OpSpec {
        OpSpec::new("m.num", "a scalar").output(PortSpec::new("v", ValueType::SCALAR, ""))
    }
    fn run(&self, _: &RunCtx, p: &NumParams, _: &Inputs) -> Result<Vec<Value>, NodeError> {
        Ok(vec![Value::Scalar(p.value)])
    }
}

/// One item's result: a struct, so the memo's serialization is exercised.
#[derive(serde::Serialize, serde::Deserialize)]
struct Item {
    square: f64,
    parts: Vec<f32>,
}

/// `m.squares`: the sum of its inputs' squares, one memo item per input
/// (keyed by the input's bits), computed in parallel.
struct Squares;
impl Op for Squares {
    type Params = NoParams;
    fn spec(&self) -> OpSpec {
        OpSpec::new("m.squares", "a sum of squares")
            .version(2)
            .input(PortSpec::new("xs", ValueType::SCALAR, "").variadic())
            .output(PortSpec::new("v", ValueType::SCALAR, ""))
    }
    fn run(&self, ctx: &RunCtx, _: &NoParams, inp: &Inputs) -> Result<Vec<Value>, NodeError> {
        let xs: Vec<f64> = inp.many(0).iter().filter_map(scalar).collect();
        let items: Vec<Item> = xs
            .par_iter()
            .map(|x| {
                ctx.memo("square", &x.to_le_bytes(), || {
                    Ok(Item {
                        square: x * x,
                        parts: vec![*x as f32; 3],
                    })
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(vec![Value::Scalar(items.iter().map(|i| i.square).sum())])
    }
}

fn scalar(v: &Value) -> Option<f64> {
    match v {
        Value::Scalar(x) => Some(*x),
        _ => None,
    }
}

const GRAPH: &str = r#"Graph(version: 1, nodes: {
    "a": Node(op: "m.num", params: (value: 1.5)),
    "b": Node(op: "m.num", params: (value: 2.0)),
    "c": Node(op: "m.num", params: (value: -3.0)),
    "d": Node(op: "m.num", params: (value: 1.5)),
    "s": Node(op: "m.squares", inputs: (xs: ["a", "b", "c", "d"])),
}, outputs: { "s": "s.v" })"#;

/// A graph file and a disk store in a temporary folder.
struct Fixture {
    dir: tempfile::TempDir,
    reg: Arc<Registry>,
    store: Arc<Store>,
}

/// One run's memo events (item → hit), node report and output.
struct MemoLog {
    items: BTreeMap<Hash32, bool>,
    report: MemoStats,
    sum: f64,
}

impl Fixture {
    fn new() -> Fixture {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("g.ron"), GRAPH).unwrap();
        let store = Arc::new(Store::open(&dir.path().join("cache"), 1 << 20).unwrap());
        let mut reg = Registry::new();
        reg.register(Num);
        reg.register(Squares);
        Fixture {
            dir,
            reg: Arc::new(reg),
            store,
        }
    }

    fn plan(&self, sets: &[&str]) -> Plan {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let l = session::load(&self.dir.path().join("g.ron"), &sets, DocLimits::default())
            .unwrap_or_else(|e| panic!("{}", e.render(false)));
        let v = session::variants(&l, &self.reg, &DocLimits::default())
            .unwrap_or_else(|d| panic!("{}", d.render(&l.sources, false)));
        let g = v.into_iter().next().unwrap().graph;
        Plan::new(g, PlanCtx::default(), &self.store).unwrap()
    }

    fn run(&self, kind: ExecutorKind, threads: usize, sets: &[&str], force: bool) -> MemoLog {
        let plan = self.plan(sets);
        let (tx, rx) = crossbeam_channel::unbounded();
        let s = plan.index_of("s").unwrap();
        let opts = RunOptions {
            threads,
            events: Some(tx),
            executor: Some(kind),
            force: if force { vec![s] } else { vec![] },
            ..RunOptions::default()
        };
        let out = Engine::new(self.reg.clone(), self.store.clone()).run(&plan, &opts);
        drop(opts);
        assert!(out.ok);
        let mut items = BTreeMap::new();
        let mut done = None;
        for e in rx {
            match e {
                Event::Memo {
                    node, item, hit, ..
                } => {
                    assert_eq!(node, "s");
                    // An item repeated within the run (`a` and `d`) is computed once.
                    let e = items.entry(item).or_insert(true);
                    assert!(*e || hit, "an item computed twice");
                    *e &= hit;
                }
                Event::NodeDone { node, memo, .. } if node == "s" => done = Some(memo),
                _ => {}
            }
        }
        let rep = out.nodes.iter().find(|r| r.node == "s").unwrap();
        assert_eq!(Some(rep.memo), done, "report and node_done event agree");
        let sum = match out.values.get(&PortRef::new(s, crate::ix::PortIx::new(0))) {
            Some(v) => scalar(v),
            None => scalar(
                &Engine::new(self.reg.clone(), self.store.clone())
                    .load(&rep.outputs[0])
                    .unwrap(),
            ),
        }
        .unwrap();
        MemoLog {
            items,
            report: rep.memo,
            sum,
        }
    }
}

/// The memo key of `m.squares`'s item for input `x`.
fn item(x: f64) -> Hash32 {
    memo_key("m.squares", 2, "square", &x.to_le_bytes())
}

/// Item → hit, for the listed (input, hit) pairs.
fn want(pairs: &[(f64, bool)]) -> BTreeMap<Hash32, bool> {
    pairs.iter().map(|&(x, hit)| (item(x), hit)).collect()
}

const KINDS: [(ExecutorKind, usize); 4] = [
    (ExecutorKind::SingleThreaded, 1),
    (ExecutorKind::MultiThreaded, 1),
    (ExecutorKind::MultiThreaded, 2),
    (ExecutorKind::MultiThreaded, 8),
];

#[test]
fn a_changed_input_recomputes_exactly_its_item() {
    for (kind, threads) in KINDS {
        let f = Fixture::new();
        let r = f.run(kind, threads, &[], false);
        assert_eq!(r.items, want(&[(1.5, false), (2.0, false), (-3.0, false)]));
        assert_eq!(
            r.report,
            MemoStats {
                hit: 1,
                computed: 3
            },
            "{kind:?}"
        );
        assert_eq!(r.sum, 1.5 * 1.5 * 2.0 + 4.0 + 9.0);
        let r = f.run(kind, threads, &["b.value=0.25"], false);
        assert_eq!(r.items, want(&[(1.5, true), (0.25, false), (-3.0, true)]));
        assert_eq!(
            r.report,
            MemoStats {
                hit: 3,
                computed: 1
            },
            "{kind:?}"
        );
        assert_eq!(r.sum, 1.5 * 1.5 * 2.0 + 0.0625 + 9.0);
        // Back to the first values: a plan-key hit, no item touched.
        let r = f.run(kind, threads, &[], false);
        assert!(r.items.is_empty() && r.report.is_empty());
        // `--force s`: the node runs and recomputes every distinct item once.
        let r = f.run(kind, threads, &[], true);
        assert_eq!(r.items, want(&[(1.5, false), (2.0, false), (-3.0, false)]));
        assert_eq!(
            r.report,
            MemoStats {
                hit: 1,
                computed: 3
            },
            "{kind:?}"
        );
    }
}

#[test]
fn a_damaged_memo_entry_is_recomputed() {
    let f = Fixture::new();
    f.run(ExecutorKind::MultiThreaded, 2, &[], false);
    let key = item(2.0);
    let rec = f.store.entry_path("memo", &key);
    let mut b = std::fs::read(&rec).unwrap();
    let n = b.len();
    b.truncate(n - 5);
    std::fs::write(&rec, b).unwrap();
    let blob = f
        .store
        .get_record(RecordKind::Memo, &item(-3.0))
        .unwrap()
        .outputs[0];
    std::fs::write(f.store.entry_path("objects", &blob), b"{}").unwrap();
    let r = f.run(ExecutorKind::MultiThreaded, 2, &["d.value=1.0"], false);
    assert_eq!(
        r.items,
        want(&[(1.5, true), (2.0, false), (-3.0, false), (1.0, false)])
    );
    assert_eq!(r.sum, 2.25 + 4.0 + 9.0 + 1.0);
    // Stored again: the next change hits them.
    let r = f.run(ExecutorKind::SingleThreaded, 1, &["d.value=7.0"], false);
    assert_eq!(
        r.items,
        want(&[(1.5, true), (2.0, true), (-3.0, true), (7.0, false)])
    );
}

#[test]
fn executors_and_thread_counts_give_the_same_items_and_bytes() {
    let runs: Vec<(BTreeMap<Hash32, bool>, MemoStats, u64)> = KINDS
        .iter()
        .map(|&(kind, threads)| {
            let f = Fixture::new();
            f.run(kind, threads, &[], false);
            let r = f.run(kind, threads, &["c.value=4.0", "a.value=2.0"], false);
            (r.items, r.report, r.sum.to_bits())
        })
        .collect();
    for r in &runs[1..] {
        assert_eq!(r, &runs[0]);
    }
    assert_eq!(
        runs[0].0,
        want(&[(2.0, true), (4.0, false), (1.5, true)]),
        "a=2 is b's item, stored by the first run; c=4 is new"
    );
}
