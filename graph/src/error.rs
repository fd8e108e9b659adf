//! [`NodeError`]: a node failure located by input, param, frame or file, with
//! the typed error that caused it kept as its [`source`](std::error::Error::source);
//! [`chain`] renders an error with its sources for messages and reports.

use std::error::Error as StdError;

use thiserror::Error;

use crate::params::MissingParam;
use crate::store::StoreError;

/// Any error, boxed: the source a [`NodeError`] keeps. `String`, `&str` and
/// every error type convert into it with `.into()` (or through the
/// constructors of [`NodeError`]).
pub type BoxError = Box<dyn StdError + Send + Sync + 'static>;

/// A node failure. The engine adds the node id.
///
/// Each located variant displays its location and its source's text
/// (`input `mask`: the mask is empty`), and returns the source from
/// [`source`](std::error::Error::source), so a kernel error (RegisterError,
/// SynthError, ReliefError, ...) stays typed: [`NodeError::kernel_source`]
/// reaches it, and [`chain`] prints its own sources too.
#[derive(Debug, Error)]
pub enum NodeError {
    #[error("input `{port}`: {source}")]
    Input {
        port: String,
        #[source]
        source: BoxError,
    },
    #[error("param `{param}`: {source}")]
    Param {
        param: String,
        #[source]
        source: BoxError,
    },
    #[error("frame {frame}: {source}")]
    Frame {
        frame: usize,
        #[source]
        source: BoxError,
    },
    #[error("{path}: {source}")]
    File {
        path: String,
        #[source]
        source: BoxError,
    },
    #[error("cancelled")]
    Cancelled,
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The params the run got are not the op's (a programming error of the caller).
    #[error(transparent)]
    Params(#[from] MissingParam),
    /// The op broke its own declaration (an engine check).
    #[error(transparent)]
    Contract(#[from] ContractError),
    /// A kernel's error, or any failure with no better location: displayed as
    /// the error itself, whose sources stay reachable.
    #[error(transparent)]
    Other(BoxError),
}

/// An op's result contradicts its declaration, or its run went wrong in a way
/// the engine detects.
#[derive(Debug, Error)]
pub enum ContractError {
    #[error("op returned {returned} outputs, its spec declares {declared}")]
    OutputCount { returned: usize, declared: usize },
    #[error("output `{port}`: produced {produced}, declared {declared}")]
    OutputType {
        port: &'static str,
        produced: String,
        declared: String,
    },
    #[error("op computed {computed} frames for frames {from}..{to}")]
    FrameCount {
        computed: usize,
        from: usize,
        to: usize,
    },
    #[error("this op is not item-parallel")]
    NotItemParallel,
    #[error("item {item} is outside the node's {items} items")]
    ItemOutside { item: usize, items: usize },
    #[error("the op wrote chunks of {wrote} frames, it announced {announced}")]
    ChunkFrames { wrote: u32, announced: u32 },
    #[error("frames {from}..{to} do not fill exactly one chunk")]
    ChunkFill { from: usize, to: usize },
    #[error("memo `{scope}`: cannot serialize the result: {source}")]
    MemoSerialize {
        scope: String,
        source: serde_json::Error,
    },
    #[error("the node panicked: {0}")]
    Panicked(String),
    #[error("cache verification failed: {0} outputs recomputed, the cache holds {1}")]
    VerifyCount(usize, usize),
    #[error("cache verification failed: output `{port}` recomputed to {recomputed}, the cache holds {cached}")]
    VerifyOutput {
        port: &'static str,
        recomputed: String,
        cached: String,
    },
}

impl NodeError {
    /// A bad param value.
    pub fn param(param: &str, source: impl Into<BoxError>) -> NodeError {
        NodeError::Param {
            param: param.to_string(),
            source: source.into(),
        }
    }
    /// A bad or missing input.
    pub fn input(port: &str, source: impl Into<BoxError>) -> NodeError {
        NodeError::Input {
            port: port.to_string(),
            source: source.into(),
        }
    }
    /// A failure in frame `frame` of a sequence.
    pub fn frame(frame: usize, source: impl Into<BoxError>) -> NodeError {
        NodeError::Frame {
            frame,
            source: source.into(),
        }
    }
    /// A file that cannot be read, decoded or written.
    pub fn file(path: &std::path::Path, source: impl Into<BoxError>) -> NodeError {
        NodeError::File {
            path: path.display().to_string(),
            source: source.into(),
        }
    }
    /// Any other failure.
    pub fn other(source: impl Into<BoxError>) -> NodeError {
        NodeError::Other(source.into())
    }
    /// A kernel crate's error, kept whole: `kernel(..).map_err(NodeError::kernel)?`.
    pub fn kernel<E: StdError + Send + Sync + 'static>(e: E) -> NodeError {
        NodeError::Other(Box::new(e))
    }

    /// The error this one wraps (a kernel's error, an I/O error, or a boxed
    /// message), for `downcast_ref`; `None` for engine errors.
    pub fn kernel_source(&self) -> Option<&(dyn StdError + Send + Sync + 'static)> {
        match self {
            NodeError::Input { source, .. }
            | NodeError::Param { source, .. }
            | NodeError::Frame { source, .. }
            | NodeError::File { source, .. }
            | NodeError::Other(source) => Some(&**source),
            _ => None,
        }
    }
}

/// `e` and its sources joined by `: `, each source once: a source whose text
/// already ends the message (an error that displays its source) is skipped.
/// The engine renders node failures with it; the CLI prints it.
pub fn chain(e: &(dyn StdError + 'static)) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        let t = c.to_string();
        if !t.is_empty() && !s.ends_with(&t) {
            s.push_str(": ");
            s.push_str(&t);
        }
        cur = c.source();
    }
    s
}
