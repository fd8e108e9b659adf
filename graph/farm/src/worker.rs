//! The worker side of a farm run: compute one work item against the shared
//! store and record its result or error; assemble item-parallel outputs from
//! their recorded chunks.
//!
//! Failures can be injected through [`Faults`], which tests implement; the
//! CLI's worker passes [`NoFaults`]. Nothing here reads the environment.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use inkgraph_graph::exec::{Engine, RunOptions, Slot, Slots};
use inkgraph_graph::hash::{ContentId, Hash32};
use inkgraph_graph::ix::{FrameRange, NodeIx, PortRef};
use inkgraph_graph::memo::MemoStats;
use inkgraph_graph::node::{Inputs, NodeError, Purity, SeqInfo};
use inkgraph_graph::plan::Plan;
use inkgraph_graph::store::{item_key, Blobs, ItemRecord, Record, RecordKind, ShapeRec};
use inkgraph_graph::value::{self, FrameSeq, FrameSeqWriter, Value};

use crate::manifest::{Manifest, ManifestStage};

/// The record of node `i`'s outputs: its plan record, or, for an item-parallel
/// node whose items are all recorded, the record assembled from them (written
/// to the store, with the same content ids a local run produces). `None` when
/// the node's results are not (all) in the store.
pub fn ensure_record(engine: &Engine, plan: &Plan, i: NodeIx) -> Option<Record> {
    let pk = plan.plan_key(i);
    if let Some(r) = engine
        .store
        .get_record(RecordKind::Plan, &pk)
        .filter(|r| engine.store.record_complete(r))
    {
        return Some(r);
    }
    let node = plan.node(i);
    let spec = node.op.spec();
    if !spec.item_parallel {
        return None;
    }
    let first = engine.store.item_done(&item_key(&pk, 0))?;
    let shape = first.shape?.shape()?;
    let seq = SeqInfo {
        len: first.len as usize,
        chunk_frames: shape.chunk_frames,
    };
    let mut blocks = Vec::with_capacity(seq.items() * shape.tile_count());
    let mut ms = 0.0;
    for k in 0..seq.items() {
        let r = if k == 0 {
            first.clone()
        } else {
            engine.store.item_done(&item_key(&pk, k as u64))?
        };
        if r.shape != first.shape || r.len != first.len || r.blocks.len() != shape.tile_count() {
            return None;
        }
        ms += r.ms;
        blocks.extend(r.blocks);
    }
    let fs = FrameSeq::from_blocks(shape, seq.len, blocks, engine.blobs()).ok()?;
    let mut ids: Vec<Vec<Hash32>> = Vec::with_capacity(node.inputs.len());
    for port in &node.inputs {
        let mut pi = Vec::with_capacity(port.len());
        for &src in port {
            pi.push(
                *ensure_record(engine, plan, src.node)?
                    .outputs
                    .get(src.port.index())?,
            );
        }
        ids.push(pi);
    }
    let exec_key = plan.key(i, b"exec", &ids);
    let refs = fs.blocks.clone();
    let v = Value::Frames(Arc::new(fs));
    let id = engine.store.put_blob(&value::encode(&v)).ok()?;
    let rec = Record::new(
        spec.name,
        exec_key,
        vec![id],
        refs,
        vec![v.data_size() as u64],
        ms,
    );
    engine
        .store
        .put_record(RecordKind::Action, &exec_key, &rec)
        .ok()?;
    engine.store.put_record(RecordKind::Plan, &pk, &rec).ok()?;
    Some(rec)
}

/// Failure injection: which work items fail on purpose, and with what
/// message. The failure is recorded like any other, so tests can provoke one
/// deterministically and check what a re-run redoes.
pub trait Faults: Sync {
    fn inject(&self, node: &str, item: usize) -> Option<String>;
}

/// No failure is injected (every real worker).
pub struct NoFaults;

impl Faults for NoFaults {
    fn inject(&self, _: &str, _: usize) -> Option<String> {
        None
    }
}

/// What to run: stage `stage` of the manifest, item `item`.
pub struct ItemJob<'a> {
    pub manifest: &'a Manifest,
    pub stage: &'a ManifestStage,
    pub item: usize,
    /// The item's log file, recorded with the result.
    pub log: Option<&'a Path>,
    /// Worker threads (0: one per core).
    pub threads: usize,
    pub faults: &'a dyn Faults,
}

/// Compute one work item and record its outcome in the store. The error
/// message (also recorded) names the node, item, frames and log.
pub fn run_item(engine: &Engine, plan: &Plan, job: &ItemJob) -> Result<ItemRecord, String> {
    let st = job.stage;
    let i = plan.index_of(&st.node).ok_or_else(|| {
        format!(
            "the graph has no node `{}` (was the graph file edited after submission?)",
            st.node
        )
    })?;
    if plan.plan_key(i) != st.plan_key {
        return Err(format!(
            "node `{}`: its plan key is {} here but {} at submission; the graph, its inputs or the overrides changed since (re-run `inkgraph run` to resubmit)",
            st.node,
            plan.plan_key(i).short(),
            st.plan_key.short()
        ));
    }
    let t0 = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(job.threads)
        .build()
        .map_err(|e| format!("thread pool: {e}"))?;
    let res = pool.install(|| compute(engine, plan, i, job));
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_default();
    let node = plan.node(i);
    let mut rec = ItemRecord {
        v: 1,
        op: node.op.spec().name.to_string(),
        node: st.node.clone(),
        item: job.item as u64,
        frames: st
            .seq
            .map(|s| s.item_frames(job.item))
            .map(|r| (r.start as u64, r.end as u64)),
        ok: false,
        shape: None,
        len: 0,
        blocks: vec![],
        error: None,
        log: job.log.map(|p| p.display().to_string()),
        host,
        ms,
        memo: MemoStats::default(),
    };
    let key = item_key(&st.plan_key, job.item as u64);
    match res {
        Ok((shape, len, blocks, memo)) => {
            rec.ok = true;
            rec.shape = shape;
            rec.len = len;
            rec.blocks = blocks;
            rec.memo = memo;
            engine
                .store
                .put_item(&key, &rec)
                .map_err(|e| format!("node `{}`: cannot record item {}: {e}", st.node, job.item))?;
            Ok(rec)
        }
        Err(e) => {
            let what = match rec.frames {
                Some((a, b)) => format!("item {} (frames {a}..{b})", job.item),
                None => "the whole node".to_string(),
            };
            let msg = format!("node `{}`, {what}: {e}", st.node);
            rec.error = Some(msg.clone());
            if let Err(we) = engine.store.put_item(&key, &rec) {
                return Err(format!("{msg} (and recording the failure failed: {we})"));
            }
            Err(msg)
        }
    }
}

/// An item's output: its shape, length and blocks (item-parallel items), and
/// the memo items it hit and computed.
type ItemOut = (Option<ShapeRec>, u64, Vec<ContentId>, MemoStats);

fn compute(engine: &Engine, plan: &Plan, i: NodeIx, job: &ItemJob) -> Result<ItemOut, NodeError> {
    let st = job.stage;
    if let Some(m) = job.faults.inject(&st.node, job.item) {
        return Err(NodeError::other(m));
    }
    let opts = RunOptions {
        threads: job.threads,
        force: if st.forced { vec![i] } else { vec![] },
        limits: job.manifest.limits(),
        ..RunOptions::default()
    };
    match st.seq {
        None => compute_whole(engine, plan, i, &opts),
        Some(seq) => compute_chunk(engine, plan, i, job, seq, &opts),
    }
}

/// A whole node, whose inputs are complete in the store.
fn compute_whole(
    engine: &Engine,
    plan: &Plan,
    i: NodeIx,
    opts: &RunOptions,
) -> Result<ItemOut, NodeError> {
    let node = plan.node(i);
    let spec = node.op.spec();
    let slots = Slots::new(plan.len());
    for (p, port) in node.inputs.iter().enumerate() {
        for src in port {
            let r = ensure_record(engine, plan, src.node).ok_or_else(|| {
                missing_input(plan, spec.inputs.get(p).map_or("?", |x| x.name), src.node)
            })?;
            slots.set(src.node, Slot::ids(r.outputs));
        }
    }
    let d = engine.exec_node(plan, i, &slots, None, opts)?;
    if spec.purity == Purity::Impure {
        // The engine caches no impure result, but the farm passes results
        // through the store: record it under this run's (nonce'd) plan key.
        let refs = d
            .values
            .iter()
            .filter_map(|v| match v {
                Value::Frames(f) => Some(f.blocks.clone()),
                _ => None,
            })
            .flatten()
            .collect();
        let sizes = d.values.iter().map(|v| v.data_size() as u64).collect();
        let rec = Record::new(spec.name, d.exec_key, d.ids.clone(), refs, sizes, d.ms);
        engine
            .store
            .put_record(RecordKind::Plan, &plan.plan_key(i), &rec)?;
    }
    Ok((None, 0, vec![], d.memo))
}

/// One chunk of an item-parallel node, written as that chunk's blocks.
fn compute_chunk(
    engine: &Engine,
    plan: &Plan,
    i: NodeIx,
    job: &ItemJob,
    seq: SeqInfo,
    opts: &RunOptions,
) -> Result<ItemOut, NodeError> {
    let node = plan.node(i);
    let spec = node.op.spec();
    let FrameRange {
        start: from,
        end: to,
    } = seq.item_frames(job.item);
    if job.item >= seq.items() {
        return Err(NodeError::other(format!(
            "item {} is outside the node's {} items",
            job.item,
            seq.items()
        )));
    }
    let values = chunk_inputs(engine, plan, i, job)?;
    let progress = |_: u64, _: u64| {};
    let ctx = engine.ctx(plan, i, opts, &progress);
    let inputs = Inputs {
        ports: &spec.inputs,
        values,
    };
    let out = node.op.run_frames(&ctx, &node.params, &inputs, from, to)?;
    if out.shape.chunk_frames != seq.chunk_frames {
        return Err(NodeError::other(format!(
            "the op wrote chunks of {} frames, it announced {}",
            out.shape.chunk_frames, seq.chunk_frames
        )));
    }
    let mut w = FrameSeqWriter::new(engine.blobs(), out.shape);
    for (k, f) in out.frames.iter().enumerate() {
        w.push(f).map_err(|e| NodeError::Frame {
            frame: from + k,
            message: e.to_string(),
        })?;
    }
    let part = w.finish()?;
    if part.blocks.len() != out.shape.tile_count() {
        return Err(NodeError::other(format!(
            "frames {from}..{to} do not fill exactly one chunk"
        )));
    }
    Ok((
        Some(out.shape.into()),
        seq.len as u64,
        part.blocks,
        ctx.memos.stats(),
    ))
}

/// The inputs of one chunk: whole values from the store, or (aligned
/// producers) this item's chunk only.
fn chunk_inputs(
    engine: &Engine,
    plan: &Plan,
    i: NodeIx,
    job: &ItemJob,
) -> Result<Vec<Vec<Value>>, NodeError> {
    let node = plan.node(i);
    let spec = node.op.spec();
    let st = job.stage;
    let mut values = Vec::with_capacity(node.inputs.len());
    for (p, port) in node.inputs.iter().enumerate() {
        let pname = spec.inputs.get(p).map_or("?", |x| x.name);
        let mut pv = Vec::with_capacity(port.len());
        for &PortRef { node: s, port: o } in port {
            let o = o.index();
            let sid = &plan.node(s).id;
            let whole = engine
                .store
                .get_record(RecordKind::Plan, &plan.plan_key(s))
                .filter(|r| engine.store.record_complete(r));
            let v = match whole {
                Some(r) => engine.load(&r.outputs[o])?,
                None if st.aligned_inputs.contains(sid) => chunk_view(engine, plan, s, job.item)
                    .ok_or_else(|| {
                        NodeError::input(
                            pname,
                            format!(
                                "item {} of node `{sid}` is not in the store (did it fail?)",
                                job.item
                            ),
                        )
                    })?,
                None => {
                    let r = ensure_record(engine, plan, s)
                        .ok_or_else(|| missing_input(plan, pname, s))?;
                    engine.load(&r.outputs[o])?
                }
            };
            pv.push(v);
        }
        values.push(pv);
    }
    Ok(values)
}

fn missing_input(plan: &Plan, port: &str, s: NodeIx) -> NodeError {
    NodeError::input(
        port,
        format!(
            "the output of node `{}` is not in the store (did its job fail?)",
            plan.node(s).id
        ),
    )
}

/// Node `s`'s sequence with only item `k`'s chunk readable (the other blocks
/// are placeholders that fail when read), from `s`'s item record.
fn chunk_view(engine: &Engine, plan: &Plan, s: NodeIx, k: usize) -> Option<Value> {
    let r = engine
        .store
        .item_done(&item_key(&plan.plan_key(s), k as u64))?;
    let shape = r.shape?.shape()?;
    let tiles = shape.tile_count();
    if r.blocks.len() != tiles {
        return None;
    }
    let n = (r.len as usize).div_ceil(shape.chunk_frames as usize);
    let mut blocks = vec![Hash32::default(); n * tiles];
    blocks
        .get_mut(k * tiles..(k + 1) * tiles)?
        .copy_from_slice(&r.blocks);
    let fs = FrameSeq::from_blocks(shape, r.len as usize, blocks, engine.blobs()).ok()?;
    Some(Value::Frames(Arc::new(fs)))
}
