//! Farm dispatch: running a plan as work items on a cluster's batch system.
//!
//! A node that must run is a *stage*. An item-parallel node (see
//! [`OpSpec::item_parallel`](inkgraph_graph::OpSpec)) whose output length is known
//! before running is cut into one work item per output chunk; any other node is
//! one item. [`FarmPlan`] skips items already recorded in the store, and groups
//! the rest into array jobs with their dependencies: item `k` of an aligned
//! item-parallel consumer waits only for item `k` of its producer (Slurm's
//! `aftercorr`); a whole-node consumer waits for every job of its producers
//! (`afterok`). Workers ([`worker`]) compute one item each against the shared
//! content-addressed store and record its result or error there; the
//! submitter assembles item-parallel outputs from their chunks, with the same
//! bytes as a local run.
//!
//! Farm-manager specific code (scripts, submission, polling) lives in
//! [`slurm`], with its one quoting function in [`shell`]; another farm manager reuses [`FarmPlan`], [`Manifest`] and
//! [`worker`] behind its own [`Dispatcher`](inkgraph_graph::dispatch::Dispatcher).

#![forbid(unsafe_code)]

pub mod error;
pub mod manifest;
pub mod plan;
mod run;
pub mod shell;
pub mod slurm;
pub mod worker;

pub use error::{ConfigError, ItemError, ManifestError, SlurmError, SubmitError};
pub use manifest::{JobSource, Manifest, ManifestStage};
pub use plan::{array_spec, FarmPlan, Job, Stage, StageDep};
pub use slurm::{SlurmConfig, SlurmDispatcher};
