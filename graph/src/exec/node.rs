//! Running one node: gather its inputs from the run's slots, try the exec-key
//! early cutoff, run the op, store its outputs and record them.

use std::collections::HashMap;
use std::sync::atomic::Ordering;
use std::sync::Mutex;
use std::time::Instant;

use crate::events::{Event, Status};
use crate::hash::{ContentId, Hash32};
use crate::ix::{NodeIx, PortIx, PortRef};
use crate::memo::{Memo, MemoStats};
use crate::node::{Inputs, NodeError, OpSpec, Purity, RunCtx};
use crate::plan::Plan;
use crate::store::{Blobs, Record, RecordKind, StoreError};
use crate::value::{self, Value};

use super::{Engine, PortMap, RunOptions};

/// One node's outputs during a run: content ids, and values while in memory.
pub struct Slot {
    pub(crate) ids: Vec<ContentId>,
    pub(crate) values: Vec<Option<Value>>,
}

impl Slot {
    /// Outputs known by id only (a cache hit, or a farm input in the store).
    pub fn ids(ids: Vec<ContentId>) -> Slot {
        let values = vec![None; ids.len()];
        Slot { ids, values }
    }
}

/// The output slots of a run, one per node of the plan, filled as nodes
/// finish and read by the nodes that use them.
pub struct Slots(Vec<Mutex<Option<Slot>>>);

impl Slots {
    /// Empty slots for a plan of `n` nodes.
    pub fn new(n: usize) -> Slots {
        Slots((0..n).map(|_| Mutex::new(None)).collect())
    }

    /// Node `i`'s outputs are known.
    pub fn set(&self, i: NodeIx, slot: Slot) {
        *self.0[i.index()].lock().unwrap_or_else(|e| e.into_inner()) = Some(slot);
    }

    /// Output `port` of node `src`: its id and, when in memory, its value.
    fn get(&self, src: PortRef) -> (ContentId, Option<Value>) {
        let g = self.0[src.node.index()]
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        let s = g.as_ref().expect("inputs complete before their users");
        let p = src.port.index();
        (s.ids[p], s.values[p].clone())
    }

    /// Content ids and in-memory values of every filled (node, port).
    pub(crate) fn into_maps(self) -> (PortMap<ContentId>, PortMap<Value>) {
        let (mut ids, mut values) = (HashMap::new(), HashMap::new());
        for (i, slot) in self.0.into_iter().enumerate() {
            let Some(s) = slot.into_inner().unwrap_or_else(|e| e.into_inner()) else {
                continue;
            };
            for (p, (id, v)) in s.ids.into_iter().zip(s.values).enumerate() {
                let at = PortRef::new(NodeIx::new(i), PortIx::new(p));
                ids.insert(at, id);
                if let Some(v) = v {
                    values.insert(at, v);
                }
            }
        }
        (ids, values)
    }
}

/// What running (or cutting off) one node produced.
pub struct Done {
    /// `Ran` or `Cutoff`.
    pub status: Status,
    /// Content id of each output.
    pub ids: Vec<ContentId>,
    /// The output values when it ran (empty when cut off).
    pub values: Vec<Value>,
    pub exec_key: Hash32,
    pub ms: f64,
    pub bytes: u64,
    /// Memo items the run hit and computed (none when cut off).
    pub memo: MemoStats,
}

impl Done {
    pub(crate) fn into_slot(self) -> Slot {
        let mut values: Vec<Option<Value>> = self.values.into_iter().map(Some).collect();
        values.resize(self.ids.len(), None);
        Slot {
            ids: self.ids,
            values,
        }
    }
}

/// Per input port, the values and content ids feeding it.
type Gathered = (Vec<Vec<Value>>, Vec<Vec<Hash32>>);

impl Engine {
    /// Run node `i` with its inputs taken from `slots` (exec-key cutoff
    /// first, records written after): one node of a local run, or a farm
    /// worker's whole-node work item, whose slots come from the store.
    pub fn exec_node(
        &self,
        plan: &Plan,
        i: NodeIx,
        slots: &Slots,
        verify: Option<&Record>,
        opts: &RunOptions,
    ) -> Result<Done, NodeError> {
        let spec = plan.node(i).op.spec();
        let (values, ids) = self.gather(plan, i, slots)?;
        let exec_key = plan.key(i, b"exec", &ids);
        let cacheable = spec.purity != Purity::Impure;
        if cacheable && verify.is_none() && !opts.force.contains(&i) {
            if let Some(d) = self.cutoff(plan, i, exec_key)? {
                return Ok(d);
            }
        }
        if opts.cancel.load(Ordering::Relaxed) {
            return Err(NodeError::Cancelled);
        }
        let t0 = Instant::now();
        let (outs, memo) = self.run_op(plan, i, values, opts, verify.is_some())?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let rec = self.store_outputs(spec.name, exec_key, &outs, ms)?;
        if let Some(r) = verify {
            verified(spec, r, &rec.outputs)?;
        }
        if cacheable {
            self.record(plan, i, &rec)?;
        }
        Ok(Done {
            status: Status::Ran,
            bytes: rec.sizes.iter().sum(),
            ids: rec.outputs,
            values: outs,
            exec_key,
            ms,
            memo,
        })
    }

    fn gather(&self, plan: &Plan, i: NodeIx, slots: &Slots) -> Result<Gathered, NodeError> {
        let node = plan.node(i);
        let mut values = Vec::with_capacity(node.inputs.len());
        let mut ids = Vec::with_capacity(node.inputs.len());
        for port in &node.inputs {
            let mut pv = Vec::with_capacity(port.len());
            let mut pi = Vec::with_capacity(port.len());
            for &src in port {
                let (id, v) = slots.get(src);
                pv.push(match v {
                    Some(v) => v,
                    None => self.load(&id)?,
                });
                pi.push(id);
            }
            values.push(pv);
            ids.push(pi);
        }
        Ok((values, ids))
    }

    /// Early cutoff: the exec key's record, when complete, serves the node.
    fn cutoff(&self, plan: &Plan, i: NodeIx, exec_key: Hash32) -> Result<Option<Done>, NodeError> {
        let outputs = plan.node(i).op.spec().outputs.len();
        let Some(r) = self
            .store
            .get_record(RecordKind::Action, &exec_key)
            .filter(|r| r.outputs.len() == outputs)
            .filter(|r| self.store.record_complete(r))
            .filter(|r| self.outputs_load(r))
        else {
            return Ok(None);
        };
        self.store
            .put_record(RecordKind::Plan, &plan.plan_key(i), &r)?;
        Ok(Some(Done {
            status: Status::Cutoff,
            values: vec![],
            bytes: r.sizes.iter().sum(),
            ids: r.outputs,
            exec_key,
            ms: 0.0,
            memo: MemoStats::default(),
        }))
    }

    /// Run node `i`'s op on `values`, with progress events throttled to 50 ms;
    /// its outputs and memo counts. `verifying` recomputes every memo item.
    fn run_op(
        &self,
        plan: &Plan,
        i: NodeIx,
        values: Vec<Vec<Value>>,
        opts: &RunOptions,
        verifying: bool,
    ) -> Result<(Vec<Value>, MemoStats), NodeError> {
        let node = plan.node(i);
        let spec = node.op.spec();
        let last = Mutex::new(Instant::now());
        let progress = |done: u64, total: u64| {
            let mut l = last.lock().unwrap_or_else(|e| e.into_inner());
            if done >= total || l.elapsed().as_millis() >= 50 {
                *l = Instant::now();
                if let Some(tx) = &opts.events {
                    let _ = tx.send(Event::Progress {
                        node: node.id.clone(),
                        done,
                        total,
                    });
                }
            }
        };
        let mut ctx = self.ctx(plan, i, opts, &progress);
        if verifying {
            ctx.memos.set_refresh(true);
        }
        let inputs = Inputs {
            ports: &spec.inputs,
            values,
        };
        let outs = node.op.run(&ctx, &node.params, &inputs)?;
        Ok((outs, ctx.memos.stats()))
    }

    /// The context node `i` runs in: its ids, the store, cancel flag,
    /// progress, frame range (if the op uses it), limits, base folder, and its
    /// memo (in the store, reported on the run's events; `--force` recomputes).
    pub fn ctx<'a>(
        &self,
        plan: &'a Plan,
        i: NodeIx,
        opts: &'a RunOptions,
        progress: &'a (dyn Fn(u64, u64) + Sync),
    ) -> RunCtx<'a> {
        let node = plan.node(i);
        let spec = node.op.spec();
        RunCtx {
            node: &node.id,
            op: spec.name,
            blobs: self.blobs(),
            cancel: &opts.cancel,
            progress,
            frames: plan.ctx.frames.filter(|_| spec.uses_frame_range),
            limits: opts.limits,
            base_dir: plan.graph.base_dir.clone(),
            input_names: if spec.names_inputs {
                plan.input_names(i)
            } else {
                vec![]
            },
            memos: self.memo(plan, i, opts),
        }
    }

    /// Node `i`'s memo in this engine's store.
    fn memo(&self, plan: &Plan, i: NodeIx, opts: &RunOptions) -> Memo {
        let node = plan.node(i);
        let mut m = Memo::new(
            self.store.clone(),
            node.op.spec(),
            &node.id,
            opts.events.clone(),
        );
        m.set_refresh(opts.force.contains(&i));
        m
    }

    /// Store output values as blobs (kept in the memory tier too); the
    /// record that lists them, not yet written.
    pub fn store_outputs(
        &self,
        op: &str,
        exec_key: Hash32,
        outs: &[Value],
        ms: f64,
    ) -> Result<Record, StoreError> {
        let mut ids = Vec::with_capacity(outs.len());
        let mut refs = Vec::new();
        let mut sizes = Vec::with_capacity(outs.len());
        for v in outs {
            let id = self.store.put_blob(&value::encode(v))?;
            if let Value::Frames(f) = v {
                refs.extend(f.blocks.iter().copied());
            }
            sizes.push(v.data_size() as u64);
            self.store.mem.put(id, v.clone());
            ids.push(id);
        }
        Ok(Record::new(op, exec_key, ids, refs, sizes, ms))
    }

    /// Record node `i`'s outputs under its exec key and its plan key.
    pub fn record(&self, plan: &Plan, i: NodeIx, rec: &Record) -> Result<(), StoreError> {
        self.store
            .put_record(RecordKind::Action, &rec.exec_key, rec)?;
        self.store
            .put_record(RecordKind::Plan, &plan.plan_key(i), rec)
    }
}

/// `--verify-cache`: the recomputed outputs must be the cached ones.
fn verified(spec: &OpSpec, cached: &Record, ids: &[ContentId]) -> Result<(), NodeError> {
    let Some(port) = cached.outputs.iter().zip(ids).position(|(a, b)| a != b) else {
        if cached.outputs.len() == ids.len() {
            return Ok(());
        }
        return Err(NodeError::other(format!(
            "cache verification failed: {} outputs recomputed, the cache holds {}",
            ids.len(),
            cached.outputs.len()
        )));
    };
    Err(NodeError::other(format!(
        "cache verification failed: output `{}` recomputed to {}, the cache holds {}",
        spec.outputs.get(port).map_or("?", |p| p.name),
        ids[port].short(),
        cached.outputs[port].short()
    )))
}
