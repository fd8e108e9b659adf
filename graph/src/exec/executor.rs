//! Executors: when, and on which thread, each scheduled node runs.
//!
//! As in bevy's `schedule/executor`, the compiled work (a [`Schedule`]) is
//! kept apart from the strategy that runs it: one [`Executor`] trait with
//! `init` and `run`, and two implementations. [`SingleThreaded`] runs the
//! nodes one at a time in topological order; [`MultiThreaded`] runs every
//! ready node at once on a rayon pool, from a coordinator on the calling
//! thread. Both leave the bookkeeping (slots, reports, events, failure
//! propagation, cancellation) to [`RunState`], so they differ only in
//! scheduling, and give the same bytes.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::events::{Event, NodeReport, Status};
use crate::ix::NodeIx;
use crate::node::NodeError;
use crate::plan::Plan;
use crate::store::Record;

use super::node::{Done, Slots};
use super::{Engine, RunOptions};

/// Which executor runs a plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExecutorKind {
    SingleThreaded,
    MultiThreaded,
}

impl ExecutorKind {
    /// A new executor of this kind with `threads` workers for the nodes'
    /// data-parallel work (the single-threaded one uses one).
    pub fn build(self, threads: usize) -> Box<dyn Executor> {
        match self {
            ExecutorKind::SingleThreaded => Box::new(SingleThreaded::default()),
            ExecutorKind::MultiThreaded => Box::new(MultiThreaded::new(threads)),
        }
    }
}

/// The nodes of a run that must execute, and who waits for whom.
pub struct Schedule {
    /// In topological order.
    pub(crate) nodes: Vec<NodeIx>,
    /// Per plan node: how many scheduled nodes it reads.
    pub(crate) waits: Vec<usize>,
    /// Per plan node: the scheduled nodes that read it.
    pub(crate) users: Vec<Vec<NodeIx>>,
}

impl Schedule {
    /// `to_run`, in topological order, out of the plan's nodes.
    pub(crate) fn new(plan: &Plan, to_run: &[NodeIx]) -> Schedule {
        let n = plan.len();
        let mut in_run = vec![false; n];
        for &i in to_run {
            in_run[i] = true;
        }
        let mut waits = vec![0; n];
        let mut users = vec![vec![]; n];
        for &i in to_run {
            for s in plan.node(i).sources() {
                if in_run[s.node] {
                    waits[i] += 1;
                    users[s.node].push(i);
                }
            }
        }
        Schedule {
            nodes: to_run.to_vec(),
            waits,
            users,
        }
    }
}

/// Runs one scheduled node; shared by every worker thread.
pub struct Job<'a> {
    pub(crate) engine: &'a Engine,
    pub(crate) plan: &'a Plan,
    pub(crate) slots: &'a Slots,
    pub(crate) opts: &'a RunOptions,
    /// Per plan node: the cache record to compare with (`--verify-cache`).
    pub(crate) verify: Vec<Option<Record>>,
}

/// The outcome of one node, as an executor passes it back to [`RunState`].
pub struct NodeResult(Result<Done, NodeError>);

impl Job<'_> {
    /// Run node `i`; a panic in the op is its error.
    pub fn exec(&self, i: NodeIx) -> NodeResult {
        let r = catch_unwind(AssertUnwindSafe(|| {
            self.engine
                .exec_node(self.plan, i, self.slots, self.verify[i].as_ref(), self.opts)
        }));
        NodeResult(r.unwrap_or_else(|p| {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(NodeError::other(format!("the node panicked: {msg}")))
        }))
    }
}

/// The coordinator's bookkeeping: what each node still waits for, the
/// reports, the events. A node that fails (or stops) releases none of its
/// users, so nothing downstream of it ever becomes ready.
pub struct RunState<'a> {
    plan: &'a Plan,
    slots: &'a Slots,
    cancel: &'a AtomicBool,
    emit: &'a (dyn Fn(Event) + Sync),
    waits: Vec<usize>,
    pub(crate) reports: Vec<Option<NodeReport>>,
    pub(crate) cancelled: bool,
}

impl<'a> RunState<'a> {
    pub(crate) fn new(
        plan: &'a Plan,
        schedule: &Schedule,
        slots: &'a Slots,
        cancel: &'a AtomicBool,
        emit: &'a (dyn Fn(Event) + Sync),
    ) -> RunState<'a> {
        RunState {
            plan,
            slots,
            cancel,
            emit,
            waits: schedule.waits.clone(),
            reports: (0..plan.len()).map(|_| None).collect(),
            cancelled: false,
        }
    }

    /// Whether node `i` may start now: all its inputs succeeded, and the run
    /// was not stopped.
    pub fn ready(&self, i: NodeIx) -> bool {
        self.waits[i] == 0 && !self.cancel.load(Ordering::Relaxed)
    }

    /// The executor is starting node `i`.
    pub fn start(&self, i: NodeIx) {
        let node = self.plan.node(i);
        (self.emit)(Event::NodeStart {
            node: node.id.clone(),
            op: node.op.spec().name.to_string(),
        });
    }

    /// Node `i` finished: report it and fill its slot; the users that became
    /// ready (none if it failed).
    pub fn finish(&mut self, schedule: &Schedule, i: NodeIx, r: NodeResult) -> Vec<NodeIx> {
        let rep = match r.0 {
            Ok(d) => {
                let rep = NodeReport::new(self.plan, i, d.status)
                    .outputs(d.exec_key, d.ids.clone(), d.ms, d.bytes)
                    .memo(d.memo);
                self.slots.set(i, d.into_slot());
                rep
            }
            Err(NodeError::Cancelled) => {
                self.cancelled = true;
                NodeReport::new(self.plan, i, Status::NotRun)
            }
            Err(e) => {
                let message = e.to_string();
                (self.emit)(Event::Error {
                    node: self.plan.node(i).id.clone(),
                    message: message.clone(),
                });
                NodeReport::new(self.plan, i, Status::Failed).error(message)
            }
        };
        let ok = rep.status.ok();
        (self.emit)(rep.done_event());
        self.reports[i] = Some(rep);
        if !ok {
            return vec![];
        }
        let mut ready = Vec::new();
        for &u in &schedule.users[i] {
            self.waits[u] -= 1;
            if self.ready(u) {
                ready.push(u);
            }
        }
        ready
    }
}

/// Runs the nodes of a [`Schedule`] (bevy's `SystemExecutor`).
pub trait Executor: Send {
    fn kind(&self) -> ExecutorKind;
    /// Prepare to run `schedule` (the worker pool, buffers).
    fn init(&mut self, schedule: &Schedule);
    /// Run every node of `schedule` whose inputs succeeded, through `job`,
    /// reporting each to `state`.
    fn run(&mut self, schedule: &Schedule, job: &Job, state: &mut RunState);
}

/// The worker threads a run with `--threads requested` uses (0: one per core).
pub fn worker_threads(requested: usize) -> usize {
    if requested == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        requested
    }
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(worker_threads(threads))
        .thread_name(|i| format!("inkgraph-{i}"))
        .build()
        .expect("thread pool")
}

/// One node at a time, in topological order, on a one-thread pool (so the
/// nodes' own `par_iter` work runs sequentially too).
#[derive(Default)]
pub struct SingleThreaded {
    pool: Option<rayon::ThreadPool>,
}

impl Executor for SingleThreaded {
    fn kind(&self) -> ExecutorKind {
        ExecutorKind::SingleThreaded
    }

    fn init(&mut self, _: &Schedule) {
        self.pool.get_or_insert_with(|| pool(1));
    }

    fn run(&mut self, schedule: &Schedule, job: &Job, state: &mut RunState) {
        let pool = self.pool.get_or_insert_with(|| pool(1));
        pool.install(|| {
            for &i in &schedule.nodes {
                if state.ready(i) {
                    state.start(i);
                    let r = job.exec(i);
                    state.finish(schedule, i, r);
                }
            }
        });
    }
}

/// Every ready node at once on a rayon pool of `threads` workers (0: one per
/// core), which also runs the nodes' data-parallel work; the coordinator on
/// the calling thread starts users as their inputs finish.
pub struct MultiThreaded {
    threads: usize,
    pool: Option<rayon::ThreadPool>,
}

impl MultiThreaded {
    pub fn new(threads: usize) -> MultiThreaded {
        MultiThreaded {
            threads,
            pool: None,
        }
    }
}

impl Executor for MultiThreaded {
    fn kind(&self) -> ExecutorKind {
        ExecutorKind::MultiThreaded
    }

    fn init(&mut self, _: &Schedule) {
        let threads = self.threads;
        self.pool.get_or_insert_with(|| pool(threads));
    }

    fn run(&mut self, schedule: &Schedule, job: &Job, state: &mut RunState) {
        let threads = self.threads;
        let pool = self.pool.get_or_insert_with(|| pool(threads));
        let (tx, rx) = crossbeam_channel::unbounded::<(NodeIx, NodeResult)>();
        pool.in_place_scope(|s| {
            let spawn = |i: NodeIx, state: &RunState| {
                state.start(i);
                let tx = tx.clone();
                s.spawn(move |_| {
                    let _ = tx.send((i, job.exec(i)));
                });
            };
            let mut inflight = 0;
            for &i in &schedule.nodes {
                if state.ready(i) {
                    spawn(i, state);
                    inflight += 1;
                }
            }
            while inflight > 0 {
                let (i, r) = rx.recv().expect("workers alive");
                inflight -= 1;
                for u in state.finish(schedule, i, r) {
                    spawn(u, state);
                    inflight += 1;
                }
            }
        });
    }
}
