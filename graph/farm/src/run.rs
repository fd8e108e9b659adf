//! One Slurm run, phase by phase: serve the cached nodes, write the manifest
//! and scripts, submit the array jobs in dependency order, wait on the queue
//! and the item records, then turn each stage's items into a node report.

use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use inkgraph_graph::events::{Event, NodeReport, Status, Summary};
use inkgraph_graph::exec::{Engine, RunOptions, RunOutcome};
use inkgraph_graph::ix::{NodeIx, PortIx, PortRef};
use inkgraph_graph::memo::MemoStats;
use inkgraph_graph::plan::Plan;
use inkgraph_graph::store::RecordKind;

use crate::manifest::Manifest;
use crate::plan::{FarmPlan, Job, Stage};
use crate::slurm::{dead_tasks, safe_name, shared_root, task_of, ItemState, SlurmDispatcher};
use crate::worker::ensure_record;

/// How a pending item ended.
enum ItemEnd {
    Failed {
        message: String,
        log: Option<String>,
    },
    /// No record: it never ran (an input failed) or its task died.
    Missing { ran: bool, log: String },
}

/// The state of one dispatch.
pub(crate) struct SlurmRun<'a> {
    d: &'a SlurmDispatcher,
    engine: &'a Engine,
    plan: &'a Plan,
    opts: &'a RunOptions,
    fp: FarmPlan,
    reports: HashMap<NodeIx, NodeReport>,
}

/// The files of a run: its folder, the worker binary and the manifest.
struct Prepared {
    run_dir: PathBuf,
    exe: PathBuf,
    manifest: Manifest,
    mpath: PathBuf,
}

impl<'a> SlurmRun<'a> {
    /// Run `plan` on Slurm; every failure before submission fails the whole run.
    pub(crate) fn dispatch(
        d: &'a SlurmDispatcher,
        engine: &'a Engine,
        plan: &'a Plan,
        opts: &'a RunOptions,
    ) -> RunOutcome {
        let t0 = Instant::now();
        let fp = d.plan(engine, plan, opts);
        let plan_ms = t0.elapsed().as_secs_f64() * 1e3;
        let mut run = SlurmRun {
            d,
            engine,
            plan,
            opts,
            fp,
            reports: HashMap::new(),
        };
        let prep = d
            .config
            .check()
            .map_err(|e| format!("slurm config: {e}"))
            .and_then(|_| run.prepare());
        let prep = match prep {
            Ok(p) => p,
            Err(e) => return run.fail_all(e),
        };
        run.emit(Event::RunStart {
            nodes: run.fp.cached.len() + run.fp.stages.len(),
            to_run: run.fp.stages.len(),
        });
        run.report_cached();
        let ids = match run.submit(&prep) {
            Ok(ids) => ids,
            Err(e) => return run.fail_all(e),
        };
        run.note_submitted(&ids, &prep, t0, plan_ms);
        let cancelled = run.wait(&ids);
        let mut failed: HashSet<NodeIx> = HashSet::new();
        let mut sacct = None;
        for si in 0..run.fp.stages.len() {
            let rep = run.stage_report(si, &prep, &ids, cancelled, &failed, &mut sacct);
            let node = run.fp.stages[si].node;
            if rep.status != Status::Ran {
                failed.insert(node);
            }
            run.emit(rep.done_event());
            run.reports.insert(node, rep);
        }
        run.outcome(cancelled)
    }

    fn emit(&self, e: Event) {
        if let Some(tx) = &self.opts.events {
            let _ = tx.send(e);
        }
    }

    /// The run fails as a whole: one error, nothing ran.
    fn fail_all(&self, message: String) -> RunOutcome {
        self.emit(Event::Error {
            node: "(slurm)".into(),
            message,
        });
        self.emit(Event::RunDone {
            ok: false,
            summary: Summary::default(),
        });
        RunOutcome {
            ok: false,
            cancelled: false,
            nodes: vec![],
            port_ids: HashMap::new(),
            values: HashMap::new(),
        }
    }

    /// Reports of the plan-key hits.
    fn report_cached(&mut self) {
        for &i in &self.fp.cached {
            let r = self
                .engine
                .store
                .get_record(RecordKind::Plan, &self.plan.plan_key(i));
            let mut rep = NodeReport::new(self.plan, i, Status::Cached);
            if let Some(r) = r {
                let bytes = r.sizes.iter().sum();
                rep = rep.outputs(r.exec_key, r.outputs, 0.0, bytes);
            }
            self.emit(rep.done_event());
            self.reports.insert(i, rep);
        }
    }

    /// Write the manifest; clear stale records of the items to run.
    fn prepare(&self) -> Result<Prepared, String> {
        let root = shared_root(self.engine);
        if root.as_os_str().is_empty() {
            return Err(
                "the Slurm dispatcher needs an on-disk store on a shared filesystem (--cache-dir)"
                    .into(),
            );
        }
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_millis())
            .unwrap_or(0);
        let run_dir = root
            .join("farm")
            .join(format!("{stamp}-{}", std::process::id()));
        let exe = match self.d.config.worker.clone() {
            Some(p) => p,
            None => std::env::current_exe()
                .map_err(|e| format!("cannot locate the inkgraph binary for the workers: {e}"))?,
        };
        let manifest = self.d.manifest(self.engine, self.plan, self.opts, &self.fp);
        let mpath = run_dir.join("manifest.json");
        let mkdir = |p: &std::path::Path| {
            std::fs::create_dir_all(p).map_err(|e| format!("cannot create {}: {e}", p.display()))
        };
        mkdir(&run_dir)?;
        for ms in &manifest.stages {
            mkdir(&ms.log_dir)?;
        }
        manifest.write(&mpath)?;
        for s in &self.fp.stages {
            for &k in &s.pending {
                self.engine.store.remove_item(&s.item_key(k as usize));
            }
        }
        Ok(Prepared {
            run_dir,
            exe,
            manifest,
            mpath,
        })
    }

    /// Submit in order (every dependency names an earlier job); on a failure,
    /// cancel what was submitted.
    fn submit(&self, prep: &Prepared) -> Result<Vec<String>, String> {
        let mut ids: Vec<String> = Vec::with_capacity(self.fp.jobs.len());
        for (ji, j) in self.fp.jobs.iter().enumerate() {
            match self.submit_job(prep, ji, j, &ids) {
                Ok(id) => ids.push(id),
                Err(e) => {
                    self.d.scancel(&ids);
                    return Err(e);
                }
            }
        }
        Ok(ids)
    }

    fn submit_job(
        &self,
        prep: &Prepared,
        ji: usize,
        j: &Job,
        ids: &[String],
    ) -> Result<String, String> {
        let s = &self.fp.stages[j.stage];
        let spath = prep
            .run_dir
            .join(format!("job{ji}-{}.sbatch", safe_name(&s.id)));
        let log_dir = &prep.manifest.stages[j.stage].log_dir;
        let text = self
            .d
            .script(&self.fp, j, &prep.mpath, log_dir, &prep.exe)
            .map_err(|e| e.to_string())?;
        let options = self.d.sbatch_options(&self.fp, j, log_dir);
        std::fs::write(&spath, text)
            .map_err(|e| format!("cannot write {}: {e}", spath.display()))?;
        self.d.sbatch(&spath, &options, &dependency_arg(j, ids))
    }

    fn note_submitted(&self, ids: &[String], prep: &Prepared, t0: Instant, plan_ms: f64) {
        if !ids.is_empty() {
            let shown = if ids.len() > 8 {
                format!(
                    "{} … {}",
                    ids[..4].join(", "),
                    ids[ids.len() - 2..].join(", ")
                )
            } else {
                ids.join(", ")
            };
            self.d.note(&format!(
                "submitted {} array job(s) ({shown}), {} work item(s) ({} cached) in {:.0} ms (planning {plan_ms:.0} ms); scripts in {}",
                ids.len(),
                self.fp.items_total - self.fp.items_cached,
                self.fp.items_cached,
                t0.elapsed().as_secs_f64() * 1e3,
                prep.run_dir.display()
            ));
        }
        for s in &self.fp.stages {
            if !s.pending.is_empty() {
                self.emit(Event::NodeStart {
                    node: s.id.clone(),
                    op: s.op.to_string(),
                });
            }
        }
    }

    /// Poll the queue, then the records of unfinished items (in that order: a
    /// task gone from the queue has written its record), until no job is
    /// left. Whether the run was cancelled.
    fn wait(&self, ids: &[String]) -> bool {
        let mut state: Vec<Vec<ItemState>> = self
            .fp
            .stages
            .iter()
            .map(|s| vec![ItemState::Unknown; s.pending.len()])
            .collect();
        let job_index: HashMap<&str, usize> = ids
            .iter()
            .enumerate()
            .map(|(i, id)| (id.as_str(), i))
            .collect();
        let mut squeue_failures = 0;
        let poll = Duration::from_millis(self.d.config.poll_ms.max(10));
        let mut live: Vec<String> = ids.to_vec();
        while !live.is_empty() {
            if self.opts.cancel.load(Ordering::Relaxed) {
                self.d.note("cancelling the submitted jobs");
                self.d.scancel(ids);
                return true;
            }
            let q = SlurmDispatcher::squeue(&live);
            self.poll_items(&mut state);
            match q {
                Ok(q) => {
                    squeue_failures = 0;
                    let present: HashSet<&str> = q.iter().map(|e| e.job.as_str()).collect();
                    live.retain(|id| present.contains(id.as_str()));
                    if self.all_stuck(&q, &job_index, &state) {
                        self.d.note(&format!(
                            "cancelling job(s) {} whose inputs failed",
                            live.join(", ")
                        ));
                        self.d.scancel(&live);
                        break;
                    }
                }
                Err(e) => {
                    squeue_failures += 1;
                    if squeue_failures >= 30 {
                        self.d.note(&format!(
                            "giving up on the queue after {squeue_failures} failed polls: {e}"
                        ));
                        self.d.scancel(ids);
                        break;
                    }
                }
            }
            if live.is_empty() {
                break;
            }
            std::thread::sleep(poll);
        }
        false
    }

    /// Read the records of items not known yet; a progress event per stage
    /// that advanced.
    fn poll_items(&self, state: &mut [Vec<ItemState>]) {
        let store = &self.engine.store;
        for (si, s) in self.fp.stages.iter().enumerate() {
            let mut advanced = false;
            for (n, &k) in s.pending.iter().enumerate() {
                let key = s.item_key(k as usize);
                if state[si][n] == ItemState::Unknown && store.has_item(&key) {
                    state[si][n] = match store.get_item(&key) {
                        Some(r) if r.ok => ItemState::Ok,
                        _ => ItemState::Failed,
                    };
                    advanced = true;
                }
            }
            if advanced {
                let done = state[si]
                    .iter()
                    .filter(|s| **s != ItemState::Unknown)
                    .count();
                self.emit(Event::Progress {
                    node: s.id.clone(),
                    done: done as u64,
                    total: s.pending.len() as u64,
                });
            }
        }
    }

    /// Whether every task still queued can never start (an input item failed).
    fn all_stuck(
        &self,
        q: &[crate::slurm::QueueEntry],
        job_index: &HashMap<&str, usize>,
        state: &[Vec<ItemState>],
    ) -> bool {
        let mut queued: HashMap<(usize, u32), &str> = HashMap::new();
        for e in q {
            let Some(&ji) = job_index.get(e.job.as_str()) else {
                continue;
            };
            let j = &self.fp.jobs[ji];
            let reason = if e.state == "PD" {
                e.reason.as_str()
            } else {
                "running"
            };
            match &e.tasks {
                Some(t) => t.iter().for_each(|&a| {
                    queued.insert((ji, a + j.offset), reason);
                }),
                None => j.items.iter().for_each(|&k| {
                    queued.insert((ji, k), reason);
                }),
            }
        }
        let dead = dead_tasks(&self.fp, &queued, |si, n| state[si][n]);
        !queued.is_empty()
            && queued
                .keys()
                .all(|(ji, k)| dead[*ji][self.fp.jobs[*ji].items.binary_search(k).unwrap_or(0)])
    }

    /// How each pending item of stage `s` ended, the done ones left out.
    fn item_ends(&self, s: &Stage, prep: &Prepared, si: usize) -> Vec<(u32, ItemEnd)> {
        let log_dir = &prep.manifest.stages[si].log_dir;
        let mut ends = Vec::new();
        for &k in &s.pending {
            let end = match self.engine.store.get_item(&s.item_key(k as usize)) {
                Some(r) if r.ok => continue,
                Some(r) => ItemEnd::Failed {
                    message: r.error.unwrap_or_else(|| "failed".into()),
                    log: r.log,
                },
                None => {
                    let log = log_dir.join(format!("item-{k}.log"));
                    ItemEnd::Missing {
                        ran: log.exists(),
                        log: log.display().to_string(),
                    }
                }
            };
            ends.push((k, end));
        }
        ends
    }

    /// One message per failed item, and how many items never ran.
    fn item_errors(
        &self,
        si: usize,
        ends: &[(u32, ItemEnd)],
        ids: &[String],
        sacct: &mut Option<HashMap<String, String>>,
    ) -> (Vec<String>, usize) {
        let s = &self.fp.stages[si];
        let mut errors = Vec::new();
        let mut not_run = 0;
        for (k, e) in ends {
            match e {
                ItemEnd::Failed { message, log } => {
                    // The renderer names the node already.
                    let m = message
                        .strip_prefix(&format!("node `{}`, ", s.id))
                        .unwrap_or(message);
                    errors.push(format!("{m}; log: {}", log.as_deref().unwrap_or("none")))
                }
                ItemEnd::Missing { ran: true, log } => {
                    // Ask accounting (when the cluster has it) how the task ended.
                    let state = task_of(&self.fp, ids, si, *k).and_then(|t| {
                        sacct
                            .get_or_insert_with(|| SlurmDispatcher::sacct(ids))
                            .get(&t)
                            .cloned()
                    });
                    let how = state.map_or_else(
                        || "killed? time or memory limit?".to_string(),
                        |st| format!("Slurm state {st}"),
                    );
                    errors.push(format!(
                        "{}: the task ended without recording a result ({how}); log: {log}",
                        s.describe_item(*k as usize)
                    ))
                }
                ItemEnd::Missing { ran: false, .. } => not_run += 1,
            }
        }
        (errors, not_run)
    }

    /// Stage `si`'s node report, from its items' records.
    fn stage_report(
        &self,
        si: usize,
        prep: &Prepared,
        ids: &[String],
        cancelled: bool,
        failed: &HashSet<NodeIx>,
        sacct: &mut Option<HashMap<String, String>>,
    ) -> NodeReport {
        let s = &self.fp.stages[si];
        let ends = self.item_ends(s, prep, si);
        let upstream_failed = self
            .plan
            .node(s.node)
            .sources()
            .any(|src| failed.contains(&src.node));
        let (errors, not_run) = self.item_errors(si, &ends, ids, sacct);
        let rec = if ends.is_empty() && !cancelled {
            ensure_record(self.engine, self.plan, s.node)
        } else {
            None
        };
        let (status, error) = if rec.is_some() {
            (Status::Ran, None)
        } else if !errors.is_empty() {
            (Status::Failed, Some(self.failed_items(s, &errors, not_run)))
        } else if ends.is_empty() && !cancelled {
            (Status::Failed, Some(self.error(s, format!("node `{}`: all items are recorded but its output could not be assembled from them (inputs missing from the store?)", s.id))))
        } else if !upstream_failed && !cancelled {
            (Status::Failed, Some(self.error(s, format!("node `{}`: {not_run} item(s) did not run (their jobs were cancelled or left the queue without a result)", s.id))))
        } else {
            (Status::NotRun, None)
        };
        let mut rep = NodeReport::new(self.plan, s.node, status).memo(self.stage_memo(s));
        if let Some(r) = rec {
            let bytes = r.sizes.iter().sum();
            rep = rep.outputs(r.exec_key, r.outputs, r.ms, bytes);
        }
        if let Some(e) = error {
            rep = rep.error(e);
        }
        rep
    }

    /// The memo items stage `s`'s items of this run hit and computed, from
    /// their records.
    fn stage_memo(&self, s: &Stage) -> MemoStats {
        let mut m = MemoStats::default();
        for &k in &s.pending {
            if let Some(r) = self.engine.store.get_item(&s.item_key(k as usize)) {
                m += r.memo;
            }
        }
        m
    }

    /// Emit `message` as stage `s`'s error, and return it.
    fn error(&self, s: &Stage, message: String) -> String {
        self.emit(Event::Error {
            node: s.id.clone(),
            message: message.clone(),
        });
        message
    }

    /// Emit the first 20 item errors; the node's one-line summary of them.
    fn failed_items(&self, s: &Stage, errors: &[String], not_run: usize) -> String {
        for m in errors.iter().take(20) {
            self.error(s, m.clone());
        }
        if errors.len() > 20 {
            self.error(
                s,
                format!("… and {} more failed item(s)", errors.len() - 20),
            );
        }
        let more = if not_run > 0 {
            format!("; {not_run} item(s) did not run")
        } else {
            String::new()
        };
        format!(
            "{} of {} item(s) failed{more}; first: {}",
            errors.len(),
            s.items(),
            errors[0]
        )
    }

    /// Every report in topological order, with the output ids.
    fn outcome(mut self, cancelled: bool) -> RunOutcome {
        let mut nodes = Vec::new();
        let mut port_ids = HashMap::new();
        for &i in self.plan.order() {
            if let Some(r) = self.reports.remove(&i) {
                for (p, id) in r.outputs.iter().enumerate() {
                    port_ids.insert(PortRef::new(i, PortIx::new(p)), *id);
                }
                nodes.push(r);
            }
        }
        let ok = !cancelled && nodes.iter().all(|r| r.status.ok());
        self.emit(Event::RunDone {
            ok,
            summary: Summary::of(&nodes),
        });
        RunOutcome {
            ok,
            cancelled,
            nodes,
            port_ids,
            values: HashMap::new(),
        }
    }
}

/// sbatch's `--dependency` value for job `j`: `aftercorr` and `afterok` on
/// earlier jobs' ids.
fn dependency_arg(j: &Job, ids: &[String]) -> String {
    let list = |deps: &[usize]| {
        deps.iter()
            .map(|&d| ids[d].as_str())
            .collect::<Vec<_>>()
            .join(":")
    };
    let mut deps = Vec::new();
    if !j.after_corr.is_empty() {
        deps.push(format!("aftercorr:{}", list(&j.after_corr)));
    }
    if !j.after_ok.is_empty() {
        deps.push(format!("afterok:{}", list(&j.after_ok)));
    }
    deps.join(",")
}
