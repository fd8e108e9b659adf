//! In-process engine tests with a registry of three trivial ops and the
//! executor's event log: salsa-style, each asserts exactly which nodes ran,
//! on both executors.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::Ordering;
use std::sync::Arc;

use super::*;
use crate::doc::{DocLimits, Loader, Sources};
use crate::ix::{PortIx, PortRef};
use crate::node::{Inputs, NodeError, Op, OpSpec, PortSpec, RunCtx};
use crate::params::NoParams;
use crate::plan::PlanCtx;
use crate::session;
use crate::value::ValueType;

crate::params! {
    /// Params of `t.num`.
    pub struct NumParams {
        /// The value.
        value: f64 = 0.0;
    }
}

/// `t.num`: a scalar.
struct Num;
impl Op for Num {
    type Params = NumParams;
    fn spec(&self) -> OpSpec {
        OpSpec::new("t.num", "a scalar").output(PortSpec::new("v", ValueType::SCALAR, ""))
    }
    fn run(&self, _: &RunCtx, p: &NumParams, _: &Inputs) -> Result<Vec<Value>, NodeError> {
        Ok(vec![Value::Scalar(p.value)])
    }
}

crate::params! {
    /// Params of `t.sum`.
    pub struct SumParams {
        /// Added to the sum.
        offset: f64 = 0.0;
        /// Round the result down (so different inputs give equal outputs).
        floor: bool = false;
        /// Fail instead.
        fail: bool = false;
        /// Raise the run's cancel flag (as Ctrl-C would) and finish.
        stop: bool = false;
    }
}

/// `t.sum`: the sum of its inputs plus `offset`.
struct Sum;
impl Op for Sum {
    type Params = SumParams;
    fn spec(&self) -> OpSpec {
        OpSpec::new("t.sum", "a sum")
            .input(
                PortSpec::new("xs", ValueType::SCALAR, "")
                    .variadic()
                    .optional(),
            )
            .output(PortSpec::new("v", ValueType::SCALAR, ""))
    }
    fn run(&self, ctx: &RunCtx, p: &SumParams, inp: &Inputs) -> Result<Vec<Value>, NodeError> {
        if p.fail {
            return Err(NodeError::other("failed on purpose"));
        }
        if p.stop {
            ctx.cancel.store(true, Ordering::SeqCst);
        }
        let mut s = p.offset;
        for v in inp.many(0) {
            if let Value::Scalar(x) = v {
                s += x;
            }
        }
        Ok(vec![Value::Scalar(if p.floor { s.floor() } else { s })])
    }
}

/// An op whose output count is a constructor argument, same name and version.
struct Outs(usize);
impl Op for Outs {
    type Params = NoParams;
    fn spec(&self) -> OpSpec {
        (0..self.0).fold(OpSpec::new("test.outs", "n scalars"), |s, _| {
            s.output(PortSpec::new("v", ValueType::SCALAR, ""))
        })
    }
    fn run(&self, _: &RunCtx, _: &NoParams, _: &Inputs) -> Result<Vec<Value>, NodeError> {
        Ok((0..self.0).map(|i| Value::Scalar(i as f64)).collect())
    }
}

fn registry() -> Arc<Registry> {
    let mut reg = Registry::new();
    reg.register(Num);
    reg.register(Sum);
    Arc::new(reg)
}

const KINDS: [ExecutorKind; 2] = [ExecutorKind::SingleThreaded, ExecutorKind::MultiThreaded];

/// Graph files in a temporary folder, one store, runs with an event log.
struct Bench {
    dir: tempfile::TempDir,
    reg: Arc<Registry>,
    store: Arc<Store>,
    kind: ExecutorKind,
}

/// One run: its outcome and what the executor reported.
struct Log {
    out: RunOutcome,
    events: Vec<Event>,
}

impl Log {
    /// Node id → status, from the `node_done` events (each node once).
    fn statuses(&self) -> BTreeMap<String, Status> {
        let mut m = BTreeMap::new();
        for e in &self.events {
            if let Event::NodeDone { node, status, .. } = e {
                assert!(
                    m.insert(node.clone(), *status).is_none(),
                    "{node} done twice"
                );
            }
        }
        m
    }
    /// Nodes whose op ran, sorted.
    fn ran(&self) -> Vec<String> {
        self.with(Status::Ran)
    }
    fn with(&self, st: Status) -> Vec<String> {
        let s = self.statuses();
        s.into_iter()
            .filter(|(_, v)| *v == st)
            .map(|(k, _)| k)
            .collect()
    }
    /// Nodes started, in the order the executor started them.
    fn started(&self) -> Vec<String> {
        self.events
            .iter()
            .filter_map(|e| match e {
                Event::NodeStart { node, .. } => Some(node.clone()),
                _ => None,
            })
            .collect()
    }
}

impl Bench {
    fn new(kind: ExecutorKind) -> Bench {
        Bench {
            dir: tempfile::tempdir().unwrap(),
            reg: registry(),
            store: Arc::new(Store::in_memory(1 << 20)),
            kind,
        }
    }

    fn write(&self, name: &str, text: &str) {
        std::fs::write(self.dir.path().join(name), text).unwrap();
    }

    fn plan(&self, name: &str, sets: &[&str]) -> Plan {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let l = session::load(&self.dir.path().join(name), &sets, DocLimits::default())
            .unwrap_or_else(|e| panic!("{}", e.render(false)));
        let v = session::variants(&l, &self.reg, &DocLimits::default())
            .unwrap_or_else(|d| panic!("{}", d.render(&l.sources, false)));
        let g = v.into_iter().next().unwrap().graph;
        Plan::new(g, PlanCtx::default(), &self.store).unwrap()
    }

    fn run_plan(&self, plan: &Plan, opts: RunOptions) -> Log {
        let (tx, rx) = crossbeam_channel::unbounded();
        let opts = RunOptions {
            threads: 2,
            events: Some(tx),
            executor: Some(self.kind),
            ..opts
        };
        let out = Engine::new(self.reg.clone(), self.store.clone()).run(plan, &opts);
        drop(opts);
        Log {
            out,
            events: rx.into_iter().collect(),
        }
    }

    fn run(&self, name: &str, sets: &[&str]) -> Log {
        self.run_plan(&self.plan(name, sets), RunOptions::default())
    }
}

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// a ─▶ b ─▶ c, a ─▶ d.
const CHAIN: &str = r#"Graph(version: 1, nodes: {
    "a": Node(op: "t.num", params: (value: 1.25)),
    "b": Node(op: "t.sum", params: (floor: true), inputs: (xs: ["a"])),
    "c": Node(op: "t.sum", params: (offset: 10.0), inputs: (xs: ["b"])),
    "d": Node(op: "t.sum", params: (offset: 100.0), inputs: (xs: ["a"])),
}, outputs: { "c": "c.v", "d": "d.v" })"#;

#[test]
fn plan_keys_ignore_ids_comments_layout_and_param_order() {
    let b = Bench::new(ExecutorKind::SingleThreaded);
    b.write("g.ron", CHAIN);
    b.write(
        "same.ron",
        r#"// the same graph, renamed, reordered and reformatted
Graph(version: 1, outputs: { "out": "z.v", "other": "w.v" }, nodes: {
    "w": Node(op: "t.sum", inputs: (xs: ["x"]), params: (offset: 100.0)),
    "x": Node(op: "t.num", params: (value: 1.25)),   // a comment
    "z": Node(op: "t.sum", params: (offset: 10.0), inputs: (xs: ["y"])),
    "y": Node(op: "t.sum", params: (floor: true, fail: false), inputs: (xs: ["x"])),
})"#,
    );
    let (p, q) = (b.plan("g.ron", &[]), b.plan("same.ron", &[]));
    let key = |p: &Plan, id: &str| p.plan_keys[p.graph.index_of(id).unwrap()];
    for (x, y) in [("a", "x"), ("b", "y"), ("c", "z"), ("d", "w")] {
        assert_eq!(key(&p, x), key(&q, y), "{x} vs {y}");
    }
    // Run one; the other is then served whole from the cache.
    assert_eq!(b.run("g.ron", &[]).ran(), names(&["a", "b", "c", "d"]));
    let again = b.run("same.ron", &[]);
    assert_eq!(again.ran(), Vec::<String>::new());
    assert_eq!(
        again.with(Status::Cached),
        names(&["w", "z"]),
        "goals hit; nothing upstream touched"
    );
    // A param changes its node's key and everything downstream, nothing else.
    let r = b.plan("g.ron", &["b.offset=1"]);
    for (id, same) in [("a", true), ("b", false), ("c", false), ("d", true)] {
        assert_eq!(key(&p, id) == key(&r, id), same, "{id}");
    }
}

#[test]
fn early_cutoff_stops_at_equal_bytes() {
    for kind in KINDS {
        let b = Bench::new(kind);
        b.write("g.ron", CHAIN);
        assert_eq!(b.run("g.ron", &[]).ran(), names(&["a", "b", "c", "d"]));
        // 1.75 floors to the same 1 as 1.25: `c` is cut off; `d` reads `a` itself.
        let r = b.run("g.ron", &["a.value=1.75"]);
        assert_eq!(r.ran(), names(&["a", "b", "d"]), "{kind:?}");
        assert_eq!(r.with(Status::Cutoff), names(&["c"]), "{kind:?}");
        // 2.5 floors to 2: `c` runs.
        let r = b.run("g.ron", &["a.value=2.5"]);
        assert_eq!(r.ran(), names(&["a", "b", "c", "d"]), "{kind:?}");
    }
}

#[test]
fn ablations_re_run_only_what_they_change() {
    for kind in KINDS {
        let b = Bench::new(kind);
        b.write("base.ron", CHAIN);
        b.write(
            "set.ron",
            r#"Graph(version: 1, extends: "base.ron", set: { "c.offset": 20.0 })"#,
        );
        b.write(
            "swap.ron",
            r#"Graph(version: 1, extends: "base.ron",
                swap: { "d": Node(op: "t.sum", params: (offset: 5.0)) })"#,
        );
        assert_eq!(b.run("base.ron", &[]).ran(), names(&["a", "b", "c", "d"]));
        let r = b.run("set.ron", &[]);
        assert_eq!(r.ran(), names(&["c"]), "{kind:?}");
        assert_eq!(r.with(Status::Cached), names(&["b", "d"]), "{kind:?}");
        // The swapped node keeps its inputs; only it runs.
        let r = b.run("swap.ron", &[]);
        assert_eq!(r.ran(), names(&["d"]), "{kind:?}");
        assert_eq!(r.with(Status::Cached), names(&["a", "c"]), "{kind:?}");
        // Back to the base: all cached.
        assert_eq!(b.run("base.ron", &[]).ran(), Vec::<String>::new());
    }
}

/// a ─▶ f ─▶ g ─▶ h, a ─▶ k.
const FAILING: &str = r#"Graph(version: 1, nodes: {
    "a": Node(op: "t.num", params: (value: 1.0)),
    "f": Node(op: "t.sum", params: (fail: true), inputs: (xs: ["a"])),
    "g": Node(op: "t.sum", params: (offset: 1.0), inputs: (xs: ["f"])),
    "h": Node(op: "t.sum", inputs: (xs: ["g", "a"])),
    "k": Node(op: "t.sum", params: (offset: 2.0), inputs: (xs: ["a"])),
}, outputs: { "h": "h.v", "k": "k.v" })"#;

#[test]
fn a_failure_stops_exactly_its_downstream() {
    for kind in KINDS {
        let b = Bench::new(kind);
        b.write("g.ron", FAILING);
        let r = b.run("g.ron", &[]);
        assert!(!r.out.ok && !r.out.cancelled);
        assert_eq!(r.ran(), names(&["a", "k"]), "{kind:?}");
        assert_eq!(r.with(Status::Failed), names(&["f"]));
        assert_eq!(r.with(Status::NotRun), names(&["g", "h"]));
        let mut started = r.started();
        started.sort();
        assert_eq!(started, names(&["a", "f", "k"]), "{kind:?}");
        let errors: Vec<_> = r
            .events
            .iter()
            .filter_map(|e| match e {
                Event::Error { node, message } => Some((node.as_str(), message.as_str())),
                _ => None,
            })
            .collect();
        assert_eq!(errors, [("f", "failed on purpose")]);
        match r.events.last() {
            Some(Event::RunDone { ok: false, summary }) => assert_eq!(
                *summary,
                Summary {
                    ran: 2,
                    cached: 0,
                    failed: 1,
                    not_run: 2
                }
            ),
            e => panic!("last event {e:?}"),
        }
        // Fixed: what failed and what it blocked run; the rest is cached.
        let r = b.run("g.ron", &["f.fail=false"]);
        assert!(r.out.ok);
        assert_eq!(r.ran(), names(&["f", "g", "h"]), "{kind:?}");
        assert_eq!(r.with(Status::Cached), names(&["a", "k"]), "{kind:?}");
    }
}

#[test]
fn cancellation_keeps_what_finished() {
    for kind in KINDS {
        let b = Bench::new(kind);
        b.write(
            "g.ron",
            r#"Graph(version: 1, nodes: {
    "a": Node(op: "t.num", params: (value: 1.0)),
    "s": Node(op: "t.sum", params: (stop: true), inputs: (xs: ["a"])),
    "t": Node(op: "t.sum", params: (offset: 1.0), inputs: (xs: ["s"])),
    "u": Node(op: "t.sum", params: (offset: 2.0), inputs: (xs: ["t"])),
}, outputs: { "u": "u.v" })"#,
        );
        let plan = b.plan("g.ron", &[]);
        let r = b.run_plan(&plan, RunOptions::default());
        assert!(r.out.cancelled && !r.out.ok, "{kind:?}");
        assert_eq!(r.ran(), names(&["a", "s"]), "{kind:?}");
        assert_eq!(r.with(Status::NotRun), names(&["t", "u"]), "{kind:?}");
        assert_eq!(
            r.started(),
            names(&["a", "s"]),
            "nothing starts after the stop"
        );
        // A run that is cancelled before it starts runs nothing.
        let opts = RunOptions::default();
        opts.cancel.store(true, Ordering::SeqCst);
        let r = b.run_plan(&plan, opts);
        assert!(r.out.cancelled);
        assert_eq!(r.ran(), Vec::<String>::new());
        assert_eq!(r.with(Status::NotRun), names(&["t", "u"]), "{kind:?}");
        // Resumed: the finished nodes are cached.
        let plan = b.plan("g.ron", &[]);
        let r = b.run_plan(&plan, RunOptions::default());
        assert_eq!(r.ran(), names(&["t", "u"]), "{kind:?}");
        assert_eq!(r.with(Status::Cached), names(&["s"]), "{kind:?}");
        assert!(r.out.ok && !r.out.cancelled);
    }
}

/// A diamond with a wide middle: both executors give the same outputs,
/// statuses and reports.
#[test]
fn both_executors_give_identical_results() {
    let mut text = String::from(
        "Graph(version: 1, nodes: {\n  \"src\": Node(op: \"t.num\", params: (value: 0.5)),\n",
    );
    let mut mids = Vec::new();
    for k in 0..16 {
        text.push_str(&format!(
            "  \"m{k}\": Node(op: \"t.sum\", params: (offset: {k}.0), inputs: (xs: [\"src\"])),\n"
        ));
        mids.push(format!("\"m{k}\""));
    }
    text.push_str(&format!(
        "  \"join\": Node(op: \"t.sum\", inputs: (xs: [{}])),\n}}, outputs: {{ \"j\": \"join.v\", \"m3\": \"m3.v\" }})",
        mids.join(", ")
    ));
    let runs: Vec<(Log, Plan)> = KINDS
        .iter()
        .map(|&kind| {
            let b = Bench::new(kind);
            b.write("g.ron", &text);
            let p = b.plan("g.ron", &[]);
            (b.run_plan(&p, RunOptions::default()), p)
        })
        .collect();
    let (s, m) = (&runs[0].0, &runs[1].0);
    assert!(s.out.ok && m.out.ok);
    assert_eq!(s.out.port_ids, m.out.port_ids);
    assert_eq!(s.statuses(), m.statuses());
    assert_eq!(s.ran().len(), 18);
    let j = runs[0].1.graph.index_of("join").unwrap();
    let want: f64 = (0..16).map(|k| 0.5 + k as f64).sum();
    assert!(
        matches!(s.out.values[&PortRef::new(j, PortIx::new(0))], Value::Scalar(x) if x == want)
    );
    let strip = |l: &Log| -> Vec<(String, Status, Vec<Hash32>)> {
        l.out
            .nodes
            .iter()
            .map(|n| (n.node.clone(), n.status, n.outputs.clone()))
            .collect()
    };
    assert_eq!(
        strip(s),
        strip(m),
        "reports in the same (topological) order"
    );
    // The single-threaded executor starts nodes in topological order.
    assert_eq!(s.started()[0], "src");
    assert_eq!(s.started().last().unwrap(), "join");
}

fn plan_with(outs: usize, store: &Store) -> (Registry, Plan) {
    let mut reg = Registry::new();
    reg.register(Outs(outs));
    let mut s = Sources::default();
    let mut l = Loader {
        sources: &mut s,
        limits: DocLimits::default(),
    };
    let text =
        r#"Graph(version: 1, nodes: { "a": Node(op: "test.outs") }, outputs: { "o": "a.v" })"#;
    let (_, v) = l.parse_text(Path::new("t.ron"), text.into()).unwrap();
    let doc = l.build(Path::new("t.ron"), v, 0).unwrap();
    let g = crate::validate::validate(&doc, &reg).unwrap();
    let p = Plan::new(g, PlanCtx::default(), store).unwrap();
    (reg, p)
}

/// Regression: an op that gained an output without a version bump found its
/// old one-output record and the run panicked indexing the missing port.
#[test]
fn a_record_with_the_wrong_output_count_is_a_miss() {
    let store = Arc::new(Store::in_memory(1 << 20));
    let (r1, p1) = plan_with(1, &store);
    assert!(
        Engine::new(Arc::new(r1), store.clone())
            .run(&p1, &RunOptions::default())
            .ok
    );
    let (r2, p2) = plan_with(2, &store);
    assert_eq!(
        p1.plan_keys, p2.plan_keys,
        "same op, version and params: same key"
    );
    let out = Engine::new(Arc::new(r2), store).run(&p2, &RunOptions::default());
    assert!(out.ok);
    assert_eq!(out.ids_with(Status::Ran), vec!["a".to_string()]);
}
