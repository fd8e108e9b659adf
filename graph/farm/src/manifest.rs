//! The run manifest: what a worker needs to rebuild the submitter's plan (the
//! same graph file, overrides, frame range, limits and run nonce) and which
//! stages it may be asked to compute. Written once per submission as JSON next
//! to the job scripts, on the shared filesystem.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{shown, ManifestError};

use inkgraph_graph::hash::Hash32;
use inkgraph_graph::node::{Limits, SeqInfo};

/// Where the plan came from, as the submitting command was given it.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct JobSource {
    /// The graph file (absolute).
    pub graph: PathBuf,
    /// `--set node.param=value` overrides, in order.
    pub sets: Vec<String>,
    /// Sweep variant label (empty without a sweep).
    pub variant: String,
    /// `--max-sweep`.
    pub max_sweep: usize,
}

/// One stage as the worker sees it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ManifestStage {
    pub node: String,
    pub op: String,
    /// The plan key the submitter computed; a worker refuses to run when its own differs.
    pub plan_key: Hash32,
    /// Item-parallel stages: the output sequence (one item per chunk).
    pub seq: Option<SeqInfo>,
    /// Producers whose item `k` is all that item `k` of this stage reads.
    pub aligned_inputs: Vec<String>,
    pub forced: bool,
    /// Folder of this stage's item logs.
    pub log_dir: PathBuf,
}

/// Everything a worker needs.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    pub v: u32,
    pub source: JobSource,
    pub frames: Option<(usize, usize)>,
    pub run_nonce: u64,
    pub max_dimension: u32,
    pub max_image_bytes: u64,
    pub max_frames: usize,
    /// The shared store (absolute).
    pub cache_dir: PathBuf,
    pub stages: Vec<ManifestStage>,
}

impl Manifest {
    pub fn limits(&self) -> Limits {
        Limits {
            max_dimension: self.max_dimension,
            max_image_bytes: self.max_image_bytes,
            max_frames: self.max_frames,
        }
    }

    pub fn read(path: &Path) -> Result<Manifest, ManifestError> {
        let b = std::fs::read(path).map_err(|source| ManifestError::Read {
            path: shown(path),
            source,
        })?;
        let m: Manifest = serde_json::from_slice(&b).map_err(|source| ManifestError::Parse {
            path: shown(path),
            source,
        })?;
        if m.v != 1 {
            return Err(ManifestError::Version {
                path: shown(path),
                v: m.v,
            });
        }
        Ok(m)
    }

    /// Write atomically (temp file + rename).
    pub fn write(&self, path: &Path) -> Result<(), ManifestError> {
        let tmp = path.with_extension("json.tmp");
        let body = serde_json::to_vec_pretty(self).expect("manifest json");
        std::fs::write(&tmp, body)
            .and_then(|_| std::fs::rename(&tmp, path))
            .map_err(|source| ManifestError::Write {
                path: shown(path),
                source,
            })
    }
}
