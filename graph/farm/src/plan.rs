//! Planning a farm run: stages, work items, cache skipping, array jobs and
//! their dependencies. Pure bookkeeping over the plan and the store; nothing
//! here talks to a batch system.

use std::collections::HashMap;
use std::fmt::Write as _;

use inkgraph_graph::exec::{Engine, RunOptions};
use inkgraph_graph::hash::Hash32;
use inkgraph_graph::ix::{FrameRange, NodeIx, PortRef};
use inkgraph_graph::node::{ItemQuery, SeqInfo};
use inkgraph_graph::plan::Plan;
use inkgraph_graph::store::{item_key, RecordKind};
use inkgraph_graph::value::{Value, ValueType};

/// How a stage depends on the stage producing one of its inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StageDep {
    /// Index into [`FarmPlan::stages`].
    pub stage: usize,
    /// Item `k` needs only item `k` of the producer (both item-parallel with
    /// the same length and chunking): `aftercorr`. Otherwise the whole
    /// producer: `afterok`.
    pub aligned: bool,
}

/// One node to run, cut into work items.
#[derive(Debug, Clone)]
pub struct Stage {
    pub node: NodeIx,
    pub id: String,
    pub op: &'static str,
    pub plan_key: Hash32,
    /// `Some`: item-parallel, one item per chunk of the output sequence.
    /// `None`: one item computing the whole node.
    pub seq: Option<SeqInfo>,
    /// Sorted indices of the items to run (the rest are recorded as done).
    pub pending: Vec<u32>,
    pub deps: Vec<StageDep>,
    pub forced: bool,
}

impl Stage {
    pub fn items(&self) -> usize {
        self.seq.map_or(1, |s| s.items())
    }
    /// Frames of item `k`, for item-parallel stages.
    pub fn item_frames(&self, k: usize) -> Option<FrameRange> {
        self.seq.map(|s| s.item_frames(k))
    }
    /// Key of item `k`'s record in the store.
    pub fn item_key(&self, k: usize) -> Hash32 {
        item_key(&self.plan_key, k as u64)
    }
    /// "item 3 (frames 48..64)" or "the whole node".
    pub fn describe_item(&self, k: usize) -> String {
        match self.item_frames(k) {
            Some(r) => format!("item {k} (frames {r})"),
            None => "the whole node".to_string(),
        }
    }
}

/// One array job: some pending items of one stage.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Job {
    pub stage: usize,
    /// Array index = item - offset (arrays hold at most `array_size` indices).
    pub offset: u32,
    /// Sorted item indices.
    pub items: Vec<u32>,
    /// Jobs whose corresponding array task must succeed first (`aftercorr`).
    pub after_corr: Vec<usize>,
    /// Jobs that must succeed entirely first (`afterok`).
    pub after_ok: Vec<usize>,
}

/// The work of a farm run.
#[derive(Debug, Clone)]
pub struct FarmPlan {
    /// Stages in topological order.
    pub stages: Vec<Stage>,
    pub jobs: Vec<Job>,
    /// Nodes served from the cache (plan-key hits), in topological order.
    pub cached: Vec<NodeIx>,
    /// Items of the stages that were found done in the store.
    pub items_cached: usize,
    pub items_total: usize,
    /// Largest number of indices in one array job.
    pub array_size: u32,
}

impl FarmPlan {
    /// Plan the run of `plan` (goals, `--force` from `opts`). `array_size`
    /// bounds the indices of one array job (Slurm's `MaxArraySize` - 1).
    pub fn new(engine: &Engine, plan: &Plan, opts: &RunOptions, array_size: u32) -> FarmPlan {
        let array_size = array_size.max(1);
        let mut b = StageBuilder {
            engine,
            plan,
            opts,
            stages: Vec::new(),
            stage_of: HashMap::new(),
        };
        let mut cached = Vec::new();
        for (i, hit) in engine.dry_run(plan, opts) {
            if hit {
                cached.push(i);
            } else {
                b.push(i);
            }
        }
        let stages = b.stages;
        let items_total = stages.iter().map(Stage::items).sum();
        let items_cached = items_total - stages.iter().map(|s| s.pending.len()).sum::<usize>();
        let jobs = group_jobs(&stages, array_size);
        FarmPlan {
            stages,
            jobs,
            cached,
            items_cached,
            items_total,
            array_size,
        }
    }

    /// Jobs of stage `s`.
    pub fn jobs_of(&self, s: usize) -> impl Iterator<Item = (usize, &Job)> {
        self.jobs
            .iter()
            .enumerate()
            .filter(move |(_, j)| j.stage == s)
    }

    /// The job plan as text (`inkgraph run --dispatch slurm --dry-run`).
    pub fn describe(&self, plan: &Plan) -> String {
        let mut o = String::new();
        let _ = writeln!(
            o,
            "farm plan: {} stage(s), {} array job(s), {} of {} work item(s) to run ({} cached), {} node(s) cached",
            self.stages.len(),
            self.jobs.len(),
            self.items_total - self.items_cached,
            self.items_total,
            self.items_cached,
            self.cached.len()
        );
        for &i in &self.cached {
            let n = plan.node(i);
            let _ = writeln!(
                o,
                "cached  {:<20} {:<22} {}",
                n.id,
                n.op.spec().name,
                plan.plan_key(i).short()
            );
        }
        for (si, s) in self.stages.iter().enumerate() {
            let what = match s.seq {
                Some(q) => format!(
                    "{} item(s) of {} frame(s), {} frames",
                    s.items(),
                    q.chunk_frames,
                    q.len
                ),
                None => "1 item (whole node)".into(),
            };
            let _ = writeln!(
                o,
                "stage   {:<20} {:<22} {}: {what}; {} to run, {} cached",
                s.id,
                s.op,
                s.plan_key.short(),
                s.pending.len(),
                s.items() - s.pending.len()
            );
            for (ji, j) in self.jobs_of(si) {
                let _ = writeln!(o, "{}", describe_job(ji, j));
            }
        }
        o
    }
}

/// One job's line of the job plan: its array, items and dependencies.
fn describe_job(ji: usize, j: &Job) -> String {
    let list = |deps: &[usize]| {
        deps.iter()
            .map(|d| format!("job{d}"))
            .collect::<Vec<_>>()
            .join(":")
    };
    let mut dep = Vec::new();
    if !j.after_corr.is_empty() {
        dep.push(format!("aftercorr:{}", list(&j.after_corr)));
    }
    if !j.after_ok.is_empty() {
        dep.push(format!("afterok:{}", list(&j.after_ok)));
    }
    let dep = if dep.is_empty() {
        "none".to_string()
    } else {
        dep.join(",")
    };
    let off = if j.offset > 0 {
        format!(" (item = index + {})", j.offset)
    } else {
        String::new()
    };
    format!(
        "  job{ji:<4} --array={}{off}  {} item(s)  dependency: {dep}",
        array_spec(&j.items, j.offset),
        j.items.len()
    )
}

/// Stages in topological order, each found from the ones before it.
struct StageBuilder<'a> {
    engine: &'a Engine,
    plan: &'a Plan,
    opts: &'a RunOptions,
    stages: Vec<Stage>,
    stage_of: HashMap<NodeIx, usize>,
}

impl StageBuilder<'_> {
    /// Node `i` as the next stage, with its items, pending items and deps.
    fn push(&mut self, i: NodeIx) {
        let node = self.plan.node(i);
        let spec = node.op.spec();
        let seq = self.item_seq(i);
        let mut deps: Vec<StageDep> = Vec::new();
        for s in node.sources() {
            let Some(&st) = self.stage_of.get(&s.node) else {
                continue;
            };
            let aligned = seq.is_some() && seq == self.stages[st].seq;
            match deps.iter_mut().find(|d| d.stage == st) {
                Some(d) => d.aligned &= aligned,
                None => deps.push(StageDep { stage: st, aligned }),
            }
        }
        let forced = self.opts.force.contains(&i);
        let mut st = Stage {
            node: i,
            id: node.id.clone(),
            op: spec.name,
            plan_key: self.plan.plan_key(i),
            seq,
            pending: vec![],
            deps,
            forced,
        };
        let store = &self.engine.store;
        st.pending = match seq {
            None => vec![0],
            Some(s) => (0..s.items())
                .filter(|&k| forced || store.item_done(&st.item_key(k)).is_none())
                .map(|k| k as u32)
                .collect(),
        };
        self.stage_of.insert(i, self.stages.len());
        self.stages.push(st);
    }

    /// The output sequence of an item-parallel node, when its op can tell it
    /// before running; `None` runs the node as one item.
    fn item_seq(&self, i: NodeIx) -> Option<SeqInfo> {
        let node = self.plan.node(i);
        let spec = node.op.spec();
        let item_parallel = spec.item_parallel
            && spec.outputs.len() == 1
            && spec.outputs[0].ty == ValueType::FRAMES;
        if !item_parallel {
            return None;
        }
        let inputs: Vec<Vec<Option<SeqInfo>>> = node
            .inputs
            .iter()
            .enumerate()
            .map(|(p, conns)| {
                let is_seq = spec
                    .inputs
                    .get(p)
                    .is_some_and(|ps| ps.ty == ValueType::FRAMES);
                conns
                    .iter()
                    .map(|&src| if is_seq { self.source_seq(src) } else { None })
                    .collect()
            })
            .collect();
        let q = ItemQuery {
            inputs: &inputs,
            frames: self.plan.ctx().frames.filter(|_| spec.uses_frame_range),
            limits: self.opts.limits,
        };
        node.op.seq_info(&node.params, &q).filter(|s| s.len > 0)
    }

    /// Facts about output port `src` feeding an item-parallel consumer: from
    /// its stage when it runs in this farm run, else from its cached value.
    fn source_seq(&self, src: PortRef) -> Option<SeqInfo> {
        if let Some(&st) = self.stage_of.get(&src.node) {
            return if src.port.index() == 0 {
                self.stages[st].seq
            } else {
                None
            };
        }
        let rec = self
            .engine
            .store
            .get_record(RecordKind::Plan, &self.plan.plan_key(src.node))?;
        match self.engine.load(rec.outputs.get(src.port.index())?).ok()? {
            Value::Frames(f) => Some(SeqInfo {
                len: f.len,
                chunk_frames: f.shape.chunk_frames,
            }),
            _ => None,
        }
    }
}

/// Group each stage's pending items into array jobs: items share a job when
/// they fall in the same block of `array_size` indices and wait on the same
/// producer jobs, so every `aftercorr` names jobs that hold the corresponding
/// index (Slurm never satisfies an `aftercorr` on an index the producer lacks).
fn group_jobs(stages: &[Stage], array_size: u32) -> Vec<Job> {
    let mut jobs: Vec<Job> = Vec::new();
    // Per stage: the job holding each item (u32::MAX: not pending).
    let mut job_of: Vec<Vec<u32>> = Vec::with_capacity(stages.len());
    let mut jobs_of_stage: Vec<Vec<usize>> = Vec::with_capacity(stages.len());
    for (si, s) in stages.iter().enumerate() {
        let mut after_ok: Vec<usize> = s
            .deps
            .iter()
            .filter(|d| !d.aligned)
            .flat_map(|d| jobs_of_stage[d.stage].iter().copied())
            .collect();
        after_ok.sort();
        after_ok.dedup();
        let aligned: Vec<usize> = s
            .deps
            .iter()
            .filter(|d| d.aligned)
            .map(|d| d.stage)
            .collect();
        let mut mine = vec![u32::MAX; s.items()];
        let mut groups: HashMap<(u32, Vec<usize>), usize> = HashMap::new();
        let mut list = Vec::new();
        let mut corr = Vec::new();
        for &k in &s.pending {
            corr.clear();
            for &d in &aligned {
                let j = job_of[d][k as usize];
                if j != u32::MAX {
                    corr.push(j as usize);
                }
            }
            corr.sort();
            corr.dedup();
            let block = k / array_size;
            let ji = match groups.get(&(block, corr.clone())) {
                Some(&ji) => ji,
                None => {
                    let ji = jobs.len();
                    jobs.push(Job {
                        stage: si,
                        offset: block * array_size,
                        items: vec![],
                        after_corr: corr.clone(),
                        after_ok: after_ok.clone(),
                    });
                    groups.insert((block, corr.clone()), ji);
                    list.push(ji);
                    ji
                }
            };
            jobs[ji].items.push(k);
            mine[k as usize] = ji as u32;
        }
        job_of.push(mine);
        jobs_of_stage.push(list);
    }
    jobs
}

/// Compact `--array` list of `items - offset`: `0-9`, `3,7,10-12`.
pub fn array_spec(items: &[u32], offset: u32) -> String {
    let mut out = String::new();
    let mut i = 0;
    while i < items.len() {
        let a = items[i];
        let mut b = a;
        while i + 1 < items.len() && items[i + 1] == b + 1 {
            i += 1;
            b = items[i];
        }
        if !out.is_empty() {
            out.push(',');
        }
        if a == b {
            let _ = write!(out, "{}", a - offset);
        } else {
            let _ = write!(out, "{}-{}", a - offset, b - offset);
        }
        i += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stage(seq: Option<SeqInfo>, pending: Vec<u32>, deps: Vec<StageDep>) -> Stage {
        Stage {
            node: NodeIx::new(0),
            id: "n".into(),
            op: "op",
            plan_key: Hash32::default(),
            seq,
            pending,
            deps,
            forced: false,
        }
    }

    #[test]
    fn array_specs_compress_runs() {
        assert_eq!(array_spec(&[0, 1, 2, 3], 0), "0-3");
        assert_eq!(array_spec(&[3, 7, 10, 11, 12], 0), "3,7,10-12");
        assert_eq!(array_spec(&[1000, 1001, 1500], 1000), "0-1,500");
        assert_eq!(array_spec(&[], 0), "");
    }

    #[test]
    fn aligned_stages_chain_per_item_and_reductions_wait_for_all() {
        let q = Some(SeqInfo {
            len: 100,
            chunk_frames: 10,
        });
        let s = vec![
            stage(q, (0..10).collect(), vec![]),
            stage(
                q,
                (0..10).collect(),
                vec![StageDep {
                    stage: 0,
                    aligned: true,
                }],
            ),
            stage(
                None,
                vec![0],
                vec![StageDep {
                    stage: 1,
                    aligned: false,
                }],
            ),
        ];
        let jobs = group_jobs(&s, 1000);
        assert_eq!(jobs.len(), 3);
        assert_eq!(jobs[1].after_corr, vec![0]);
        assert!(jobs[1].after_ok.is_empty());
        assert_eq!(jobs[2].after_ok, vec![1]);
        assert_eq!(jobs[2].items, vec![0]);
    }

    #[test]
    fn resumed_items_never_wait_on_indices_the_producer_lacks() {
        // Producer: only items 3 and 7 left; consumer: 3, 7 and 9 left.
        let q = Some(SeqInfo {
            len: 100,
            chunk_frames: 10,
        });
        let s = vec![
            stage(q, vec![3, 7], vec![]),
            stage(
                q,
                vec![3, 7, 9],
                vec![StageDep {
                    stage: 0,
                    aligned: true,
                }],
            ),
        ];
        let jobs = group_jobs(&s, 1000);
        assert_eq!(jobs.len(), 3);
        assert_eq!(
            (jobs[1].items.clone(), jobs[1].after_corr.clone()),
            (vec![3, 7], vec![0])
        );
        assert_eq!(
            (jobs[2].items.clone(), jobs[2].after_corr.clone()),
            (vec![9], vec![])
        );
    }

    #[test]
    fn large_stages_split_into_blocks_with_offsets() {
        let q = Some(SeqInfo {
            len: 2500 * 4,
            chunk_frames: 4,
        });
        let s = vec![
            stage(q, (0..2500).collect(), vec![]),
            stage(
                q,
                (0..2500).collect(),
                vec![StageDep {
                    stage: 0,
                    aligned: true,
                }],
            ),
        ];
        let jobs = group_jobs(&s, 1000);
        assert_eq!(jobs.len(), 6);
        assert_eq!(
            jobs.iter().map(|j| j.offset).collect::<Vec<_>>(),
            vec![0, 1000, 2000, 0, 1000, 2000]
        );
        assert_eq!(array_spec(&jobs[2].items, jobs[2].offset), "0-499");
        // Block b of the consumer waits on block b of the producer: same offsets.
        for b in 0..3 {
            assert_eq!(jobs[3 + b].after_corr, vec![b]);
        }
    }
}
