//! The local executor: resolves what must run (walking back from the goals,
//! stopping at plan-key hits), then hands the rest to an [`Executor`] —
//! single-threaded, or multi-threaded on a rayon pool whose threads also run
//! each node's data-parallel work — with early cutoff on exec keys.

mod executor;
#[cfg(test)]
mod memo_tests;
mod node;
#[cfg(test)]
mod tests;

use std::collections::HashMap;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use crossbeam_channel::Sender;

pub use executor::{
    worker_threads, Executor, ExecutorKind, Job, MultiThreaded, NodeResult, RunState, Schedule,
    SingleThreaded,
};
pub use node::Done;
pub use node::{Slot, Slots};

use crate::events::{Event, NodeReport, Status, Summary};
use crate::hash::{ContentId, Hash32};
use crate::ix::{NodeIx, PortRef};
use crate::node::{Limits, Purity};
use crate::plan::Plan;
use crate::registry::Registry;
use crate::store::RecordKind;
use crate::store::{Blobs, Record, Store, StoreError};
use crate::value::{self, Value};

/// The engine: a registry and a store. Cheap to clone.
#[derive(Clone)]
pub struct Engine {
    pub registry: Arc<Registry>,
    pub store: Arc<Store>,
}

/// Something per (node, output port).
pub type PortMap<T> = HashMap<PortRef, T>;

/// How to run a plan.
#[derive(Clone)]
pub struct RunOptions {
    /// Worker threads (0: one per core).
    pub threads: usize,
    /// Nodes to re-run even on a cache hit.
    pub force: Vec<NodeIx>,
    /// Nodes to compute (default: those feeding the named outputs).
    pub goals: Option<Vec<NodeIx>>,
    /// Fraction in [0, 1] of plan-key hits to recompute and compare.
    pub verify_fraction: f64,
    pub limits: Limits,
    pub cancel: Arc<AtomicBool>,
    pub events: Option<Sender<Event>>,
    /// `None`: single-threaded for `threads == 1`, else multi-threaded.
    pub executor: Option<ExecutorKind>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            threads: 0,
            force: vec![],
            goals: None,
            verify_fraction: 0.0,
            limits: Limits::default(),
            cancel: Arc::new(AtomicBool::new(false)),
            events: None,
            executor: None,
        }
    }
}

/// What a run did.
pub struct RunOutcome {
    pub ok: bool,
    pub cancelled: bool,
    /// Reports of the nodes the run touched, in topological order.
    pub nodes: Vec<NodeReport>,
    /// Content id of each computed (node, port).
    pub port_ids: PortMap<ContentId>,
    /// Values already in memory, by (node, port).
    pub values: PortMap<Value>,
}

impl RunOutcome {
    /// Ids of nodes by status, e.g. which ran.
    pub fn ids_with(&self, st: Status) -> Vec<String> {
        self.nodes
            .iter()
            .filter(|n| n.status == st)
            .map(|n| n.node.clone())
            .collect()
    }
}

enum Todo {
    Cached(Record),
    Run { verify: Option<Record> },
}

impl Engine {
    pub fn new(registry: Arc<Registry>, store: Arc<Store>) -> Engine {
        Engine { registry, store }
    }

    /// The store as the blob interface values read their blocks through.
    pub fn blobs(&self) -> Arc<dyn Blobs> {
        self.store.clone()
    }

    /// Load a value by content id: memory tier, else store.
    pub fn load(&self, id: &ContentId) -> Result<Value, StoreError> {
        if let Some(v) = self.store.mem.get(id) {
            return Ok(v);
        }
        let bytes = self.store.get_blob(id)?;
        let v = value::decode(&bytes, &self.registry.codecs, &self.blobs())
            .map_err(|e| StoreError::Corrupt(format!("{id}: {e}")))?;
        self.store.mem.put(*id, v.clone());
        Ok(v)
    }

    /// Whether a record's outputs load (their blobs verify and decode). A
    /// damaged blob is then a cache miss, recomputed, rather than an error
    /// when a user or the export reads it; the store removes it, so the
    /// record reads as incomplete from then on. Users and the export need
    /// these values anyway, and they stay in the memory tier.
    /// Whether every output of a record decodes (hash-checked). A record whose
    /// output count differs from the op's spec (an op changed without a version
    /// bump) is filtered out before this, and is a miss too.
    fn outputs_load(&self, r: &Record) -> bool {
        r.outputs.iter().all(|id| self.load(id).is_ok())
    }

    /// Run a plan locally, on the executor `opts` names.
    pub fn run(&self, plan: &Plan, opts: &RunOptions) -> RunOutcome {
        let kind = opts.executor.unwrap_or(if opts.threads == 1 {
            ExecutorKind::SingleThreaded
        } else {
            ExecutorKind::MultiThreaded
        });
        self.run_with(plan, opts, kind.build(opts.threads).as_mut())
    }

    /// Run a plan locally on `executor`: resolve, serve the plan-key hits,
    /// run the rest, report every touched node (topological order).
    pub fn run_with(
        &self,
        plan: &Plan,
        opts: &RunOptions,
        executor: &mut dyn Executor,
    ) -> RunOutcome {
        let emit = |e: Event| {
            if let Some(tx) = &opts.events {
                let _ = tx.send(e);
            }
        };
        let goals = opts.goals.clone().unwrap_or_else(|| plan.output_nodes());
        let todo = self.resolve(plan, opts, &goals);
        let touched: Vec<NodeIx> = plan
            .order
            .iter()
            .copied()
            .filter(|&i| todo[i].is_some())
            .collect();
        let to_run: Vec<NodeIx> = touched
            .iter()
            .copied()
            .filter(|&i| matches!(todo[i], Some(Todo::Run { .. })))
            .collect();
        emit(Event::RunStart {
            nodes: touched.len(),
            to_run: to_run.len(),
        });
        let slots = Slots::new(plan.len());
        let schedule = Schedule::new(plan, &to_run);
        let mut state = RunState::new(plan, &schedule, &slots, &opts.cancel, &emit);
        let verify = serve_cached(plan, todo, &mut state, &slots, &emit);
        let job = Job {
            engine: self,
            plan,
            slots: &slots,
            opts,
            verify,
        };
        executor.init(&schedule);
        executor.run(&schedule, &job, &mut state);
        let cancelled = state.cancelled || opts.cancel.load(std::sync::atomic::Ordering::Relaxed);
        let mut reports = std::mem::take(&mut state.reports);
        drop(state);
        let nodes: Vec<NodeReport> = touched
            .iter()
            .map(|&i| {
                reports[i].take().unwrap_or_else(|| {
                    let rep = NodeReport::new(plan, i, Status::NotRun);
                    emit(rep.done_event());
                    rep
                })
            })
            .collect();
        let ok = !cancelled && nodes.iter().all(|r| r.status.ok());
        let summary = Summary::of(&nodes);
        emit(Event::RunDone { ok, summary });
        let (port_ids, values) = slots.into_maps();
        RunOutcome {
            ok,
            cancelled,
            nodes,
            port_ids,
            values,
        }
    }

    /// Walk back from the goals, stopping at complete plan-key hits.
    fn resolve(&self, plan: &Plan, opts: &RunOptions, goals: &[NodeIx]) -> Vec<Option<Todo>> {
        let n = plan.len();
        let mut todo: Vec<Option<Todo>> = (0..n).map(|_| None).collect();
        let mut stack = goals.to_vec();
        while let Some(i) = stack.pop() {
            if todo[i].is_some() {
                continue;
            }
            let node = plan.node(i);
            let cacheable = node.op.spec().purity != Purity::Impure;
            let forced = opts.force.contains(&i);
            let hit = if cacheable && !forced {
                self.store
                    .get_record(RecordKind::Plan, &plan.plan_key(i))
                    .filter(|r| r.outputs.len() == node.op.spec().outputs.len())
                    .filter(|r| self.store.record_complete(r))
                    .filter(|r| self.outputs_load(r))
            } else {
                None
            };
            match hit {
                Some(r) if !sampled(&plan.plan_key(i), opts.verify_fraction) => {
                    todo[i] = Some(Todo::Cached(r))
                }
                verify => {
                    todo[i] = Some(Todo::Run { verify });
                    stack.extend(node.sources().map(|s| s.node));
                }
            }
        }
        todo
    }

    /// What a run would do, without running: per touched node (topological
    /// order), whether it is a plan-key hit.
    pub fn dry_run(&self, plan: &Plan, opts: &RunOptions) -> Vec<(NodeIx, bool)> {
        let goals = opts.goals.clone().unwrap_or_else(|| plan.output_nodes());
        let todo = self.resolve(plan, opts, &goals);
        plan.order
            .iter()
            .filter_map(|&i| todo[i].as_ref().map(|t| (i, matches!(t, Todo::Cached(_)))))
            .collect()
    }
}

/// Report the plan-key hits and fill their slots; the records to verify
/// against, per node to run.
fn serve_cached(
    plan: &Plan,
    todo: Vec<Option<Todo>>,
    state: &mut RunState,
    slots: &Slots,
    emit: &dyn Fn(Event),
) -> Vec<Option<Record>> {
    let mut verify = vec![None; plan.len()];
    for (i, t) in plan.graph().indices().zip(todo) {
        match t {
            Some(Todo::Cached(r)) => {
                let bytes = r.sizes.iter().sum();
                let rep = NodeReport::new(plan, i, Status::Cached).outputs(
                    r.exec_key,
                    r.outputs.clone(),
                    0.0,
                    bytes,
                );
                emit(rep.done_event());
                state.reports[i] = Some(rep);
                slots.set(i, Slot::ids(r.outputs));
            }
            Some(Todo::Run { verify: v }) => verify[i] = v,
            None => {}
        }
    }
    verify
}

/// Deterministic sampling of cache hits for `--verify-cache`.
fn sampled(key: &Hash32, fraction: f64) -> bool {
    if fraction <= 0.0 {
        return false;
    }
    let x = u64::from_le_bytes(key.0[..8].try_into().unwrap()) as f64 / u64::MAX as f64;
    x < fraction
}
