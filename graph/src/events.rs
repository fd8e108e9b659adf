//! The run's event stream: the CLI draws bars from it, `--json` prints it.

use serde::Serialize;

use crate::hash::Hash32;
use crate::ix::NodeIx;
use crate::memo::MemoStats;
use crate::plan::Plan;

/// How a node's outputs were obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The op ran.
    Ran,
    /// Plan-key hit: nothing upstream had to run.
    Cached,
    /// Exec-key hit after upstream ran and produced identical bytes (early cutoff).
    Cutoff,
    /// The op failed (or panicked).
    Failed,
    /// Not run: an input failed or the run was stopped first.
    NotRun,
}

impl Status {
    pub fn cached(self) -> bool {
        matches!(self, Status::Cached | Status::Cutoff)
    }
    /// The name in JSON events and reports: `ran`, `cached`, `cutoff`,
    /// `failed`, `not_run`.
    pub fn name(self) -> &'static str {
        match self {
            Status::Ran => "ran",
            Status::Cached => "cached",
            Status::Cutoff => "cutoff",
            Status::Failed => "failed",
            Status::NotRun => "not_run",
        }
    }
    /// Whether the node's outputs exist after the run.
    pub fn ok(self) -> bool {
        matches!(self, Status::Ran | Status::Cached | Status::Cutoff)
    }
}

/// One event of a run.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    RunStart {
        nodes: usize,
        to_run: usize,
    },
    NodeStart {
        node: String,
        op: String,
    },
    Progress {
        node: String,
        done: u64,
        total: u64,
    },
    NodeDone {
        node: String,
        op: String,
        cached: bool,
        status: Status,
        ms: f64,
        bytes: u64,
        /// Memo items hit and computed ([`crate::RunCtx::memo`]); absent when none.
        #[serde(skip_serializing_if = "MemoStats::is_empty")]
        memo: MemoStats,
    },
    /// One [`crate::RunCtx::memo`] call: item `item` of `scope` was served
    /// from the store (`hit`) or computed.
    Memo {
        node: String,
        scope: String,
        item: Hash32,
        hit: bool,
    },
    Error {
        node: String,
        message: String,
    },
    RunDone {
        ok: bool,
        #[serde(flatten)]
        summary: Summary,
    },
}

/// Per-node outcome, for the run report.
#[derive(Debug, Clone, Serialize)]
pub struct NodeReport {
    pub node: String,
    pub op: String,
    pub status: Status,
    pub ms: f64,
    pub bytes: u64,
    pub plan_key: Hash32,
    pub exec_key: Option<Hash32>,
    pub outputs: Vec<Hash32>,
    pub error: Option<String>,
    /// Memo items hit and computed; absent when the node memoized nothing.
    #[serde(skip_serializing_if = "MemoStats::is_empty")]
    pub memo: MemoStats,
}

impl NodeReport {
    /// The one constructor: a node of `plan` with a status and nothing else
    /// (no outputs, no time); [`NodeReport::outputs`] and
    /// [`NodeReport::error`] add the rest.
    pub fn new(plan: &Plan, i: NodeIx, status: Status) -> NodeReport {
        let node = plan.node(i);
        NodeReport {
            node: node.id.clone(),
            op: node.op.spec().name.to_string(),
            status,
            ms: 0.0,
            bytes: 0,
            plan_key: plan.plan_key(i),
            exec_key: None,
            outputs: vec![],
            error: None,
            memo: MemoStats::default(),
        }
    }

    /// The outputs the node produced (or found in the cache).
    pub fn outputs(mut self, exec_key: Hash32, outputs: Vec<Hash32>, ms: f64, bytes: u64) -> Self {
        self.exec_key = Some(exec_key);
        self.outputs = outputs;
        self.ms = ms;
        self.bytes = bytes;
        self
    }

    /// The memo items the node's run hit and computed.
    pub fn memo(mut self, memo: MemoStats) -> Self {
        self.memo = memo;
        self
    }

    /// Why the node failed.
    pub fn error(mut self, message: impl Into<String>) -> Self {
        self.error = Some(message.into());
        self
    }

    /// The `node_done` event of this report.
    pub fn done_event(&self) -> Event {
        Event::NodeDone {
            node: self.node.clone(),
            op: self.op.clone(),
            cached: self.status.cached(),
            status: self.status,
            ms: self.ms,
            bytes: self.bytes,
            memo: self.memo,
        }
    }
}

/// How many nodes of a run ran, came from the cache (plan-key hits and early
/// cutoffs), failed, or did not run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Summary {
    pub ran: usize,
    pub cached: usize,
    pub failed: usize,
    pub not_run: usize,
}

impl Summary {
    pub fn of(nodes: &[NodeReport]) -> Summary {
        let mut s = Summary::default();
        for n in nodes {
            match n.status {
                Status::Ran => s.ran += 1,
                Status::Cached | Status::Cutoff => s.cached += 1,
                Status::Failed => s.failed += 1,
                Status::NotRun => s.not_run += 1,
            }
        }
        s
    }
}

impl std::fmt::Display for Summary {
    /// `3 ran, 2 cached`, then `, 1 failed, 2 not run` where there are any.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ran, {} cached", self.ran, self.cached)?;
        if self.failed > 0 || self.not_run > 0 {
            write!(f, ", {} failed, {} not run", self.failed, self.not_run)?;
        }
        Ok(())
    }
}
