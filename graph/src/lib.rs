//! inkgraph engine: values, the node contract, the registry, RON graph
//! documents and their validation, the planner with plan/exec keys, the
//! content-addressed store, the executor and dispatchers.
//!
//! The engine knows no method: nodes live in `inkgraph-nodes`.
//!
//! Flow: [`doc::Loader`] reads a document (with `extends`) into a named
//! [`doc::GraphDoc`] → [`validate::validate`] checks it against a [`Registry`]
//! into a [`validate::ValidGraph`] → [`plan::Plan`] compiles it (order, plan
//! keys) → a [`dispatch::Dispatcher`] runs it on an [`exec::Engine`].

// Diagnostics carry spans, node/param names and help text by value; boxing them
// would only add noise to every `?`.
#![allow(clippy::result_large_err)]
#![forbid(unsafe_code)]

pub mod declare;
pub mod dispatch;
pub mod doc;
pub mod events;
pub mod exec;
pub mod export;
pub mod hash;
pub mod ix;
pub mod memo;
pub mod node;
pub mod params;
pub mod plan;
pub mod ports;
pub mod preview;
pub mod registry;
pub mod report;
pub mod session;
pub mod store;
pub mod validate;
pub mod value;

pub use events::{Event, NodeReport, Status};
pub use exec::{Engine, RunOptions, RunOutcome};
pub use hash::{ContentId, Hash32};
pub use ix::{FrameRange, NodeIx, PortIx, PortRef};
pub use memo::{memo_key, Memo, MemoStats};
pub use node::{
    Inputs, ItemFrames, ItemQuery, Limits, NodeError, Op, OpSpec, PortSpec, Purity, RunCtx, SeqInfo,
};
pub use params::{FilePath, NoParams, ParamMap, ParamValue, Params};
pub use registry::Registry;
pub use value::{FrameSeq, Image, Mesh, Pixels, Value, ValueType};
