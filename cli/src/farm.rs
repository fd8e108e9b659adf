//! `inkgraph run --dispatch slurm …` flags and `inkgraph worker`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use inkgraph_farm::worker::{run_item, ItemJob, NoFaults};
use inkgraph_farm::{JobSource, Manifest, SlurmConfig, SlurmDispatcher};
use inkgraph_graph::dispatch::{Dispatcher, LocalDispatcher};
use inkgraph_graph::plan::{Plan, PlanCtx};
use inkgraph_graph::session::Variant;
use inkgraph_graph::store::{item_key, ItemRecord};
use inkgraph_graph::{Engine, FrameRange, Registry};

use crate::common;
use crate::GraphArgs;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DispatchKind {
    /// This machine.
    Local,
    /// Array jobs on a Slurm cluster (the cache dir must be on a filesystem the nodes share).
    Slurm,
}

/// Where `inkgraph run` runs the work, and the Slurm settings.
#[derive(Args, Debug, Clone)]
pub struct FarmArgs {
    /// Where to run: `local` or `slurm`.
    #[arg(long, value_enum, default_value = "local")]
    pub dispatch: DispatchKind,
    /// Slurm settings file (RON), e.g. `(partition: "debug", time: "00:30:00", mem: "4G")`; flags override it.
    #[arg(long, value_name = "FILE")]
    pub slurm_config: Option<PathBuf>,
    /// Slurm partition.
    #[arg(long, value_name = "P")]
    pub partition: Option<String>,
    /// Most tasks of one array job running at once (`--array=…%N`).
    #[arg(long, value_name = "N")]
    pub max_array: Option<u32>,
    /// Most indices in one array job (keep below the cluster's MaxArraySize; default 1000).
    #[arg(long, value_name = "N")]
    pub array_size: Option<u32>,
    /// Time limit per work item, e.g. 00:30:00.
    #[arg(long, value_name = "TIME")]
    pub time: Option<String>,
    /// CPUs per work item (also the worker's thread count).
    #[arg(long, value_name = "N")]
    pub cpus_per_task: Option<u32>,
    /// Memory per work item, e.g. 4G.
    #[arg(long, value_name = "SIZE")]
    pub mem: Option<String>,
    /// Extra sbatch option, passed on its command line (repeatable), e.g. --sbatch-arg=--qos=low.
    #[arg(long = "sbatch-arg", value_name = "ARG", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
    /// How often to poll squeue, in milliseconds (default 2000).
    #[arg(long, value_name = "MS")]
    pub poll_ms: Option<u64>,
}

impl FarmArgs {
    /// The Slurm config: the file, then the flags on top.
    pub fn slurm_config(&self) -> Result<SlurmConfig> {
        let mut c = match &self.slurm_config {
            Some(p) => SlurmConfig::load(p).map_err(anyhow::Error::msg)?,
            None => SlurmConfig::default(),
        };
        if let Some(p) = &self.partition {
            c.partition = Some(p.clone());
        }
        if let Some(n) = self.max_array {
            c.max_array = Some(n);
        }
        if let Some(n) = self.array_size {
            c.array_size = n;
        }
        if let Some(t) = &self.time {
            c.time = Some(t.clone());
        }
        if let Some(n) = self.cpus_per_task {
            c.cpus_per_task = Some(n);
        }
        if let Some(m) = &self.mem {
            c.mem = Some(m.clone());
        }
        c.sbatch_args.extend(self.sbatch_args.iter().cloned());
        if let Some(ms) = self.poll_ms {
            c.poll_ms = ms;
        }
        c.check()
            .map_err(|e| anyhow::anyhow!("slurm settings: {e}"))?;
        Ok(c)
    }

    /// The dispatcher for one variant of `graph`.
    pub fn dispatcher(
        &self,
        graph: &Path,
        g: &GraphArgs,
        v: &Variant,
        notes: bool,
    ) -> Result<Box<dyn Dispatcher>> {
        if self.dispatch == DispatchKind::Local {
            return Ok(Box::new(LocalDispatcher));
        }
        Ok(Box::new(self.slurm(graph, g, v, notes)?))
    }

    pub fn slurm(
        &self,
        graph: &Path,
        g: &GraphArgs,
        v: &Variant,
        notes: bool,
    ) -> Result<SlurmDispatcher> {
        let graph = std::fs::canonicalize(graph)
            .with_context(|| format!("cannot resolve {}", graph.display()))?;
        let source = JobSource {
            graph,
            sets: g.sets.clone(),
            variant: v.label.clone(),
            max_sweep: g.max_sweep,
        };
        let mut d = SlurmDispatcher::new(self.slurm_config()?, source);
        if notes {
            d.notes = Some(Box::new(|s: &str| eprintln!("slurm: {s}")));
        }
        Ok(d)
    }
}

/// `inkgraph worker`: compute one work item of a submitted run.
#[derive(Args, Debug)]
pub struct WorkerArgs {
    /// The run manifest the submitter wrote.
    #[arg(long, value_name = "FILE")]
    pub manifest: PathBuf,
    /// The stage (node id) to compute.
    #[arg(long, value_name = "NODE")]
    pub stage: String,
    /// Work item index (default: $SLURM_ARRAY_TASK_ID).
    #[arg(long, value_name = "K")]
    pub item: Option<usize>,
    /// The item's log file, recorded with its result.
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Threads (default: $SLURM_CPUS_PER_TASK, else one per core).
    #[arg(long)]
    pub threads: Option<usize>,
}

pub fn worker(reg: &Registry, a: WorkerArgs) -> Result<i32> {
    let m = Manifest::read(&a.manifest).map_err(anyhow::Error::msg)?;
    let Some(stage) = m.stages.iter().find(|s| s.node == a.stage) else {
        bail!("{}: no stage `{}`", a.manifest.display(), a.stage);
    };
    let item = match a.item {
        Some(k) => k,
        None => std::env::var("SLURM_ARRAY_TASK_ID")
            .ok()
            .and_then(|v| v.parse().ok())
            .context("no --item and no SLURM_ARRAY_TASK_ID")?,
    };
    let threads = a
        .threads
        .or_else(|| {
            std::env::var("SLURM_CPUS_PER_TASK")
                .ok()
                .and_then(|v| v.parse().ok())
        })
        .unwrap_or(0);
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    eprintln!(
        "inkgraph worker: node `{}` ({}) item {item} on {}; manifest {}",
        stage.node,
        stage.op,
        host.trim(),
        a.manifest.display()
    );
    let store = common::open_store(Some(&m.cache_dir))?;
    let engine = Engine::new(Arc::new(reg.clone()), store);
    // Rebuild the submitter's plan: same file, overrides, frame range and nonce.
    let g = GraphArgs {
        sets: m.source.sets.clone(),
        cache_dir: Some(m.cache_dir.clone()),
        frames: None,
        max_sweep: m.source.max_sweep,
    };
    let plan = (|| -> Result<Plan> {
        let Ok((_, variants)) = common::load(reg, &m.source.graph, &g) else {
            bail!(
                "the graph {} no longer validates (see above)",
                m.source.graph.display()
            );
        };
        let v = variants
            .into_iter()
            .find(|v| v.label == m.source.variant)
            .with_context(|| format!("the graph has no variant `{}` any more", m.source.variant))?;
        Plan::new(
            v.graph,
            PlanCtx {
                frames: m.frames.and_then(|(a, b)| FrameRange::new(a, b)),
                run_nonce: m.run_nonce,
            },
            &engine.store,
        )
        .map_err(|e| anyhow::anyhow!("{e}"))
    })();
    let job = ItemJob {
        manifest: &m,
        stage,
        item,
        log: a.log.as_deref(),
        threads,
        faults: &NoFaults,
    };
    let res = match plan {
        Ok(plan) => run_item(&engine, &plan, &job),
        Err(e) => {
            let msg = format!("node `{}`, item {item}: {e:#}", stage.node);
            let rec = ItemRecord {
                v: 1,
                op: stage.op.clone(),
                node: stage.node.clone(),
                item: item as u64,
                frames: None,
                ok: false,
                shape: None,
                len: 0,
                blocks: vec![],
                error: Some(msg.clone()),
                log: a.log.as_ref().map(|p| p.display().to_string()),
                host: host.trim().to_string(),
                ms: 0.0,
                memo: Default::default(),
            };
            let _ = engine
                .store
                .put_item(&item_key(&stage.plan_key, item as u64), &rec);
            Err(msg)
        }
    };
    match res {
        Ok(r) => {
            eprintln!("done in {:.1} ms: {} block(s)", r.ms, r.blocks.len());
            Ok(0)
        }
        Err(e) => {
            eprintln!("error: {e}");
            Ok(1)
        }
    }
}
