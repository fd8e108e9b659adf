//! The Slurm dispatcher: writes one sbatch array script per job of a
//! [`FarmPlan`], submits them in dependency order (`aftercorr` per item,
//! `afterok` for whole-node consumers), polls `squeue` and the store's item
//! records for progress, cancels what can never run after a failure, and
//! reports every failed item with its node, frames and log.
//!
//! Only `sbatch`, `squeue` and `scancel` are used (found on `PATH`);
//! accounting (`sacct`) is not needed, so clusters without it work.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::{Deserialize, Serialize};

use inkgraph_graph::dispatch::Dispatcher;
use inkgraph_graph::exec::{Engine, RunOptions, RunOutcome};
use inkgraph_graph::plan::Plan;

use crate::error::{shown, ConfigError, SlurmError};
use crate::manifest::{JobSource, Manifest, ManifestStage};
use crate::plan::{array_spec, FarmPlan, Job, Stage};
use crate::shell::{quote, QuoteError};

/// Cluster settings, from `--slurm-config FILE` (RON) and flags.
///
/// ```ron
/// (partition: "debug", time: "00:30:00", cpus_per_task: 2, mem: "4G",
///  max_array: 50, sbatch_args: ["--qos=normal"])
/// ```
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct SlurmConfig {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` per work item, e.g. "00:30:00".
    pub time: Option<String>,
    /// `--cpus-per-task` (also the worker's thread count).
    pub cpus_per_task: Option<u32>,
    /// `--mem`, e.g. "4G".
    pub mem: Option<String>,
    /// Most tasks of one array running at once (`--array=…%N`).
    pub max_array: Option<u32>,
    /// Most indices in one array job; larger stages are split (keep it below
    /// the cluster's `MaxArraySize`).
    pub array_size: u32,
    /// Extra sbatch options (`--qos=normal`), each one argument of sbatch's
    /// command line; each must start with `-`.
    pub sbatch_args: Vec<String>,
    /// How often to poll `squeue`, in milliseconds.
    pub poll_ms: u64,
    /// The `inkgraph` binary the workers run (default: this one).
    pub worker: Option<PathBuf>,
    /// Prefix of job names (the name grammar of [`inkgraph_graph::doc::names`]).
    pub job_name: String,
}

impl Default for SlurmConfig {
    fn default() -> Self {
        SlurmConfig {
            partition: None,
            time: None,
            cpus_per_task: None,
            mem: None,
            max_array: None,
            array_size: 1000,
            sbatch_args: vec![],
            poll_ms: 2000,
            worker: None,
            job_name: "inkgraph".into(),
        }
    }
}

impl SlurmConfig {
    /// Parse a RON config (`Option` fields may be written bare: `partition: "debug"`).
    pub fn from_ron(text: &str) -> Result<SlurmConfig, ConfigError> {
        let c: SlurmConfig = ron::Options::default()
            .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
            .from_str(text)?;
        c.check()?;
        Ok(c)
    }

    pub fn load(path: &Path) -> Result<SlurmConfig, ConfigError> {
        let t = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: shown(path),
            source,
        })?;
        SlurmConfig::from_ron(&t).map_err(|e| ConfigError::In {
            path: shown(path),
            source: Box::new(e),
        })
    }

    pub fn check(&self) -> Result<(), ConfigError> {
        if self.array_size == 0 {
            return Err(ConfigError::ArraySize);
        }
        if self.max_array == Some(0) {
            return Err(ConfigError::MaxArray);
        }
        if !inkgraph_graph::doc::names::is_valid_name(&self.job_name) {
            return Err(ConfigError::JobName(
                inkgraph_graph::doc::names::invalid_name_message("job_name", &self.job_name),
            ));
        }
        let settings = [
            ("partition", &self.partition),
            ("time", &self.time),
            ("mem", &self.mem),
        ];
        for (what, v) in settings {
            if let Some(v) = v {
                if v.is_empty() || v.chars().any(|c| c.is_control() || c.is_whitespace()) {
                    return Err(ConfigError::Setting {
                        what,
                        shown: inkgraph_graph::doc::names::shown(v),
                    });
                }
            }
        }
        for a in &self.sbatch_args {
            if !a.starts_with('-') || a.chars().any(char::is_control) {
                return Err(ConfigError::SbatchArg(inkgraph_graph::doc::names::shown(a)));
            }
        }
        Ok(())
    }
}

/// Receives the dispatcher's human-readable notes.
pub type Notes = Box<dyn Fn(&str) + Send + Sync>;

/// Runs a plan on Slurm. The store must be on a filesystem the compute nodes share.
pub struct SlurmDispatcher {
    pub config: SlurmConfig,
    pub source: JobSource,
    /// Human-readable notes (submitted job ids, cancellations); `None`: silent.
    pub notes: Option<Notes>,
}

/// The store's folder as workers must name it (absolute).
pub(crate) fn shared_root(engine: &Engine) -> PathBuf {
    let r = engine.store.root();
    if r.as_os_str().is_empty() {
        return PathBuf::new();
    }
    std::fs::canonicalize(r).unwrap_or_else(|_| r.to_path_buf())
}

pub(crate) fn safe_name(s: &str) -> String {
    let t: String = s
        .chars()
        .take(40)
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    t.trim_start_matches('.').to_string()
}

/// One line of `squeue -h -o '%i|%t|%r'`.
#[derive(Debug, Clone, PartialEq)]
pub struct QueueEntry {
    pub job: String,
    /// Array indices of the line (`None`: the whole job).
    pub tasks: Option<Vec<u32>>,
    pub state: String,
    pub reason: String,
}

/// Parse `squeue -h -o '%i|%t|%r'` output (`123_4|R|None`,
/// `123_[5-9,12%2]|PD|Dependency`).
pub fn parse_squeue(out: &str) -> Vec<QueueEntry> {
    out.lines()
        .filter_map(|l| {
            let mut f = l.trim().splitn(3, '|');
            let id = f.next()?.trim();
            let (job, task) = match id.split_once('_') {
                Some((j, t)) => (j, Some(t)),
                None => (id, None),
            };
            if job.is_empty() || !job.chars().all(|c| c.is_ascii_digit()) {
                return None;
            }
            let tasks = match task {
                None => None,
                Some(t) => {
                    let t = t.trim_start_matches('[').trim_end_matches(']');
                    let t = t.split('%').next().unwrap_or("");
                    let mut v = Vec::new();
                    for part in t.split(',') {
                        match part.split_once('-') {
                            Some((a, b)) => v.extend(
                                a.trim().parse::<u32>().ok()?..=b.trim().parse::<u32>().ok()?,
                            ),
                            None => v.push(part.trim().parse().ok()?),
                        }
                    }
                    Some(v)
                }
            };
            Some(QueueEntry {
                job: job.to_string(),
                tasks,
                state: f.next().unwrap_or("").trim().to_string(),
                reason: f.next().unwrap_or("").trim().to_string(),
            })
        })
        .collect()
}

/// What the store says about a pending item so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ItemState {
    Unknown,
    Ok,
    Failed,
}

/// Per job, per item (in `Job::items` order): whether the task can never
/// succeed — it failed, left the queue without a result, is pending with
/// `DependencyNeverSatisfied`, or waits on a dependency that is itself dead
/// (`afterok`: any task of the job; `aftercorr`: the corresponding task).
/// `queued`: (job index, item) → reason for pending tasks, "running" otherwise.
pub(crate) fn dead_tasks(
    fp: &FarmPlan,
    queued: &HashMap<(usize, u32), &str>,
    state: impl Fn(usize, usize) -> ItemState,
) -> Vec<Vec<bool>> {
    let mut dead: Vec<Vec<bool>> = Vec::with_capacity(fp.jobs.len());
    for (ji, j) in fp.jobs.iter().enumerate() {
        let pending = &fp.stages[j.stage].pending;
        let ok_dead: bool = j.after_ok.iter().any(|&d| dead[d].iter().any(|&x| x));
        let mut v = Vec::with_capacity(j.items.len());
        for &k in &j.items {
            let n = pending.binary_search(&k).unwrap_or(0);
            let x = match state(j.stage, n) {
                ItemState::Ok => false,
                ItemState::Failed => true,
                ItemState::Unknown => match queued.get(&(ji, k)) {
                    None => true,
                    Some(r) if r.contains("NeverSatisfied") => true,
                    Some(r) if r.starts_with("Dependency") => {
                        ok_dead
                            || j.after_corr.iter().any(|&d| {
                                fp.jobs[d].items.binary_search(&k).is_ok_and(|p| dead[d][p])
                            })
                    }
                    Some(_) => false,
                },
            };
            v.push(x);
        }
        dead.push(v);
    }
    dead
}

impl SlurmDispatcher {
    pub fn new(config: SlurmConfig, source: JobSource) -> SlurmDispatcher {
        SlurmDispatcher {
            config,
            source,
            notes: None,
        }
    }

    pub(crate) fn note(&self, s: &str) {
        if let Some(n) = &self.notes {
            n(s)
        }
    }

    /// The job plan (what `--dry-run` prints).
    pub fn plan(&self, engine: &Engine, plan: &Plan, opts: &RunOptions) -> FarmPlan {
        FarmPlan::new(engine, plan, opts, self.config.array_size)
    }

    fn log_dir(root: &Path, s: &Stage) -> PathBuf {
        root.join("logs")
            .join(format!("{}-{}", safe_name(&s.id), &s.plan_key.hex()[..16]))
    }

    /// The manifest a worker reads.
    pub fn manifest(
        &self,
        engine: &Engine,
        plan: &Plan,
        opts: &RunOptions,
        fp: &FarmPlan,
    ) -> Manifest {
        let root = shared_root(engine);
        let stages = fp
            .stages
            .iter()
            .map(|s| ManifestStage {
                node: s.id.clone(),
                op: s.op.to_string(),
                plan_key: s.plan_key,
                seq: s.seq,
                aligned_inputs: s
                    .deps
                    .iter()
                    .filter(|d| d.aligned)
                    .map(|d| fp.stages[d.stage].id.clone())
                    .collect(),
                forced: s.forced,
                log_dir: Self::log_dir(&root, s),
            })
            .collect();
        Manifest {
            v: 1,
            source: self.source.clone(),
            frames: plan.ctx().frames.map(|r| (r.start, r.end)),
            run_nonce: plan.ctx().run_nonce,
            max_dimension: opts.limits.max_dimension,
            max_image_bytes: opts.limits.max_image_bytes,
            max_frames: opts.limits.max_frames,
            cache_dir: root,
            stages,
        }
    }

    /// The sbatch script of job `j`: a fixed template whose only values are
    /// integers and words made by [`shell::quote`]. It holds no user text in
    /// comments or `#SBATCH` lines: the options that carry any (job name, log
    /// path, cluster settings) go on sbatch's command line, see
    /// [`SlurmDispatcher::sbatch_options`].
    pub fn script(
        &self,
        fp: &FarmPlan,
        j: &Job,
        manifest: &Path,
        log_dir: &Path,
        exe: &Path,
    ) -> Result<String, QuoteError> {
        let c = &self.config;
        let s = &fp.stages[j.stage];
        let log_dir = quote("the log folder", &log_dir.to_string_lossy())?;
        let exe = quote("the worker binary", &exe.to_string_lossy())?;
        let manifest = quote("the manifest path", &manifest.to_string_lossy())?;
        let stage = quote("the node id", &s.id)?;
        let throttle = c.max_array.map(|m| format!("%{m}")).unwrap_or_default();
        let threads = c
            .cpus_per_task
            .map(|n| format!(" --threads {n}"))
            .unwrap_or_default();
        let mut o = String::from("#!/bin/bash\n");
        o += &format!(
            "#SBATCH --array={}{throttle}\n",
            array_spec(&j.items, j.offset)
        );
        o += &format!(
            "# inkgraph work items, plan key {}: {} of {} item(s); the other options are on the sbatch command line.\n",
            s.plan_key.short(),
            j.items.len(),
            s.items()
        );
        o += "set -u\n";
        o += &format!("ITEM=$(( {} + SLURM_ARRAY_TASK_ID ))\n", j.offset);
        o += &format!("LOG={log_dir}/item-$ITEM.log\n");
        o += "exec >\"$LOG\" 2>&1\n";
        o += &format!(
            "exec {exe} worker --manifest {manifest} --stage {stage} --item \"$ITEM\" --log \"$LOG\"{threads}\n"
        );
        Ok(o)
    }

    /// The sbatch options of job `j`, one argv element each (never parsed by a
    /// shell): job name, output file and the cluster settings of the config.
    pub fn sbatch_options(&self, fp: &FarmPlan, j: &Job, log_dir: &Path) -> Vec<String> {
        let c = &self.config;
        let s = &fp.stages[j.stage];
        let mut a = vec![
            format!("--job-name={}-{}", safe_name(&c.job_name), safe_name(&s.id)),
            format!("--output={}/slurm-%A_%a.out", log_dir.display()),
        ];
        if let Some(p) = &c.partition {
            a.push(format!("--partition={p}"));
        }
        if let Some(t) = &c.time {
            a.push(format!("--time={t}"));
        }
        if let Some(n) = c.cpus_per_task {
            a.push(format!("--cpus-per-task={n}"));
        }
        if let Some(m) = &c.mem {
            a.push(format!("--mem={m}"));
        }
        a.extend(c.sbatch_args.iter().cloned());
        a
    }

    pub(crate) fn sbatch(
        &self,
        script: &Path,
        options: &[String],
        deps: &str,
    ) -> Result<String, SlurmError> {
        let mut cmd = Command::new("sbatch");
        cmd.arg("--parsable");
        cmd.args(options);
        if !deps.is_empty() {
            cmd.arg(format!("--dependency={deps}"));
        }
        cmd.arg(script);
        let out = cmd.output().map_err(SlurmError::SpawnSbatch)?;
        let stdout = String::from_utf8_lossy(&out.stdout);
        if !out.status.success() {
            return Err(SlurmError::Sbatch {
                script: shown(script),
                output: format!(
                    "{}{}",
                    String::from_utf8_lossy(&out.stderr).trim(),
                    stdout.trim()
                ),
            });
        }
        let id = stdout
            .trim()
            .split(';')
            .next()
            .unwrap_or("")
            .trim()
            .to_string();
        if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
            return Err(SlurmError::NoJobId(stdout.into_owned()));
        }
        Ok(id)
    }

    pub(crate) fn squeue(ids: &[String]) -> Result<Vec<QueueEntry>, SlurmError> {
        let out = Command::new("squeue")
            .args(["-h", "-o", "%i|%t|%r", "-j", &ids.join(",")])
            .output()
            .map_err(SlurmError::SpawnSqueue)?;
        let err = String::from_utf8_lossy(&out.stderr);
        if !out.status.success() {
            // Every job has left the queue (and its memory).
            if err.contains("Invalid job id") {
                return Ok(vec![]);
            }
            return Err(SlurmError::Squeue(err.trim().to_string()));
        }
        Ok(parse_squeue(&String::from_utf8_lossy(&out.stdout)))
    }

    /// `job_task → "STATE exit"` from `sacct`; empty when accounting is off.
    pub(crate) fn sacct(ids: &[String]) -> HashMap<String, String> {
        let Ok(out) = Command::new("sacct")
            .args([
                "-n",
                "-P",
                "-o",
                "JobID,State,ExitCode",
                "-j",
                &ids.join(","),
            ])
            .output()
        else {
            return HashMap::new();
        };
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter_map(|l| {
                let mut f = l.split('|');
                Some((
                    f.next()?.trim().to_string(),
                    format!(
                        "{} (exit {})",
                        f.next()?.trim(),
                        f.next().unwrap_or("?").trim()
                    ),
                ))
            })
            .collect()
    }

    pub(crate) fn scancel(&self, ids: &[String]) {
        if ids.is_empty() {
            return;
        }
        let _ = Command::new("scancel").args(ids).output();
    }
}

/// `jobid_index` of item `k` of stage `si`.
pub(crate) fn task_of(fp: &FarmPlan, ids: &[String], si: usize, k: u32) -> Option<String> {
    let (ji, j) = fp
        .jobs_of(si)
        .find(|(_, j)| j.items.binary_search(&k).is_ok())?;
    Some(format!("{}_{}", ids.get(ji)?, k - j.offset))
}

impl Dispatcher for SlurmDispatcher {
    fn name(&self) -> &'static str {
        "slurm"
    }

    fn dispatch(&self, engine: &Engine, plan: &Plan, opts: &RunOptions) -> RunOutcome {
        crate::run::SlurmRun::dispatch(self, engine, plan, opts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squeue_lines_parse() {
        let q = parse_squeue(
            "12_3|R|None\n12_[4-6,9%2]|PD|Dependency\n13|PD|DependencyNeverSatisfied\ngarbage\n",
        );
        assert_eq!(q.len(), 3);
        assert_eq!(q[0].tasks, Some(vec![3]));
        assert_eq!(
            q[1],
            QueueEntry {
                job: "12".into(),
                tasks: Some(vec![4, 5, 6, 9]),
                state: "PD".into(),
                reason: "Dependency".into()
            }
        );
        assert_eq!((q[2].job.as_str(), q[2].tasks.is_none()), ("13", true));
    }

    #[test]
    fn dead_tasks_follow_dependencies() {
        use crate::plan::{Job, Stage};
        use inkgraph_graph::node::SeqInfo;
        let st = |pending: Vec<u32>| Stage {
            node: inkgraph_graph::ix::NodeIx::new(0),
            id: "n".into(),
            op: "op",
            plan_key: Default::default(),
            seq: Some(SeqInfo {
                len: 30,
                chunk_frames: 10,
            }),
            pending,
            deps: vec![],
            forced: false,
        };
        let job = |stage, corr: Vec<usize>, ok: Vec<usize>| Job {
            stage,
            offset: 0,
            items: vec![0, 1, 2],
            after_corr: corr,
            after_ok: ok,
        };
        let fp = FarmPlan {
            stages: vec![st(vec![0, 1, 2]), st(vec![0, 1, 2]), st(vec![0, 1, 2])],
            jobs: vec![
                job(0, vec![], vec![]),
                job(1, vec![0], vec![]),
                job(2, vec![], vec![1]),
            ],
            cached: vec![],
            items_cached: 0,
            items_total: 9,
            array_size: 1000,
        };
        // Producer item 1 failed: consumer item 1 is never satisfied, consumer
        // item 2 waits on a finished producer item; the reduction waits on job 1.
        let mut q: HashMap<(usize, u32), &str> = HashMap::new();
        q.insert((1, 1), "DependencyNeverSatisfied");
        q.insert((1, 2), "Dependency");
        for k in 0..3 {
            q.insert((2, k), "Dependency");
        }
        let state = |s: usize, n: usize| match (s, n) {
            (0, 1) => ItemState::Failed,
            (0, _) | (1, 0) => ItemState::Ok,
            _ => ItemState::Unknown,
        };
        let d = dead_tasks(&fp, &q, state);
        assert_eq!(d[0], vec![false, true, false]);
        assert_eq!(d[1], vec![false, true, false]);
        assert_eq!(d[2], vec![true, true, true]);
        // Consumer item 2 may still run: not everything queued is dead.
        assert!(!q.keys().all(|(j, k)| d[*j][*k as usize]));
        // Once it fails too, everything left is dead.
        let d = dead_tasks(&fp, &q, |s, n| {
            if (s, n) == (1, 2) {
                ItemState::Failed
            } else {
                state(s, n)
            }
        });
        assert!(q.keys().all(|(j, k)| d[*j][*k as usize]));
    }

    #[test]
    fn config_reads_ron_with_bare_options_and_rejects_unknown_fields() {
        let c = SlurmConfig::from_ron(r#"(partition: "debug", time: "00:10:00", cpus_per_task: 2, mem: "2G", max_array: 8, sbatch_args: ["--qos=low"])"#).unwrap();
        assert_eq!(c.partition.as_deref(), Some("debug"));
        assert_eq!(c.cpus_per_task, Some(2));
        assert_eq!(c.array_size, 1000);
        assert_eq!(c.sbatch_args, vec!["--qos=low".to_string()]);
        let e = SlurmConfig::from_ron("(partiton: \"x\")").unwrap_err();
        assert!(matches!(e, ConfigError::Parse(_)), "{e:?}");
        assert!(e.to_string().contains("partiton"), "{e}");
        assert!(matches!(
            SlurmConfig::from_ron("(array_size: 0)"),
            Err(ConfigError::ArraySize)
        ));
    }
}
