//! The farm's error types: the Slurm config, the manifest, submission and
//! one work item. Each keeps the error that caused it as its source.

use std::path::Path;

use inkgraph_graph::error::NodeError;
use inkgraph_graph::hash::Hash32;
use inkgraph_graph::store::StoreError;
use thiserror::Error;

use crate::shell::QuoteError;

/// A Slurm config that cannot be read or is refused.
#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    /// An error of the config file `path`.
    #[error("{path}: {source}")]
    In {
        path: String,
        source: Box<ConfigError>,
    },
    #[error(transparent)]
    Parse(#[from] ron::error::SpannedError),
    #[error("array_size must be at least 1")]
    ArraySize,
    #[error("max_array must be at least 1")]
    MaxArray,
    #[error("{0}")]
    JobName(String),
    #[error("{what} {shown} must be one word without spaces or control characters")]
    Setting { what: &'static str, shown: String },
    #[error("sbatch argument {0} must be one option (`--name=value`) without control characters")]
    SbatchArg(String),
}

/// A manifest that cannot be read or written.
#[derive(Debug, Error)]
pub enum ManifestError {
    #[error("cannot read the manifest {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: not an inkgraph manifest: {source}")]
    Parse {
        path: String,
        source: serde_json::Error,
    },
    #[error("{path}: manifest version {v} is not supported")]
    Version { path: String, v: u32 },
    #[error("cannot write {path}: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
}

/// Why a farm run could not be prepared or submitted (it fails as a whole).
#[derive(Debug, Error)]
pub enum SubmitError {
    #[error("slurm config: {0}")]
    Config(#[source] ConfigError),
    #[error("the Slurm dispatcher needs an on-disk store on a shared filesystem (--cache-dir)")]
    NoSharedStore,
    #[error("cannot locate the inkgraph binary for the workers: {0}")]
    CurrentExe(#[source] std::io::Error),
    #[error("cannot create {path}: {source}")]
    Mkdir {
        path: String,
        source: std::io::Error,
    },
    #[error("cannot write {path}: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Manifest(#[from] ManifestError),
    #[error(transparent)]
    Script(#[from] QuoteError),
    #[error(transparent)]
    Slurm(#[from] SlurmError),
}

/// A Slurm command that failed.
#[derive(Debug, Error)]
pub enum SlurmError {
    #[error("cannot run sbatch: {0} (is Slurm installed and on PATH?)")]
    SpawnSbatch(#[source] std::io::Error),
    #[error("sbatch {script} failed: {output}")]
    Sbatch { script: String, output: String },
    #[error("sbatch printed no job id: {0:?}")]
    NoJobId(String),
    #[error("cannot run squeue: {0}")]
    SpawnSqueue(#[source] std::io::Error),
    #[error("squeue failed: {0}")]
    Squeue(String),
}

/// Why one work item did not produce its result.
#[derive(Debug, Error)]
pub enum ItemError {
    #[error("the graph has no node `{0}` (was the graph file edited after submission?)")]
    NoNode(String),
    #[error("node `{node}`: its plan key is {} here but {} at submission; the graph, its inputs or the overrides changed since (re-run `inkgraph run` to resubmit)", here.short(), then.short())]
    PlanKey {
        node: String,
        here: Hash32,
        then: Hash32,
    },
    #[error("thread pool: {0}")]
    Pool(#[from] rayon::ThreadPoolBuildError),
    /// The node failed on this item (`what`: "item 3 (frames 48..64)" or
    /// "the whole node"); the failure was recorded.
    #[error("node `{node}`, {what}: {source}")]
    Failed {
        node: String,
        what: String,
        source: NodeError,
    },
    #[error("node `{node}`: cannot record item {item}: {source}")]
    Record {
        node: String,
        item: usize,
        source: StoreError,
    },
    /// The item failed, and recording its failure failed too.
    #[error("{failure} (and recording the failure failed: {source})")]
    RecordFailure {
        failure: Box<ItemError>,
        source: StoreError,
    },
}

/// `path` as error messages show it.
pub(crate) fn shown(path: &Path) -> String {
    path.display().to_string()
}
