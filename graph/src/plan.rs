//! The compiled plan: topological order and plan keys, known without running.
//!
//! Plan key = BLAKE3(op, op version, canonical params after defaults — floats by
//! bit pattern, sorted by name; external files by *content* hash, not path —
//! declared context such as the frame range, and the inputs' plan keys).
//! The exec key is the same hash with the inputs' content ids in place of their
//! plan keys; it is computed by the executor once inputs exist. Node ids,
//! comments, formatting and param order never enter a key, except the input
//! connections' `node.port` names of an op that declares `names_inputs`
//! (contact sheets caption their cells with them).

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::doc::{Diag, Diags};
use crate::hash::Hash32;
use crate::ix::{FrameRange, NodeIx, PortIx};
use crate::node::Purity;
use crate::params::{ParamKind, ParamValue};
use crate::store::Store;
use crate::validate::{NamedOutput, ValidGraph, ValidNode};

/// Planning failures (external files), naming node, param and path.
#[derive(Debug, Error)]
pub enum PlanError {
    #[error("node `{node}`, param `{param}`: {source}")]
    File {
        node: String,
        param: String,
        #[source]
        source: FileError,
    },
}

/// Why an external file (or glob pattern) a path param names cannot be used.
#[derive(Debug, Error)]
pub enum FileError {
    #[error("file not found: {}", .0.display())]
    NotFound(PathBuf),
    /// Devices and FIFOs (`/dev/zero`, a named pipe) would be read forever.
    #[error("{} is not a regular file", .0.display())]
    NotRegular(PathBuf),
    #[error("bad pattern `{pattern}`: {source}")]
    Pattern {
        pattern: String,
        #[source]
        source: glob::PatternError,
    },
    #[error("no files match `{0}`")]
    NoMatch(String),
    #[error("cannot read {}: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Context that may enter keys.
#[derive(Debug, Clone, Default)]
pub struct PlanCtx {
    pub frames: Option<FrameRange>,
    /// Mixed into impure nodes' plan keys so they never hit.
    pub run_nonce: u64,
}

/// A validated graph with its order and keys. Read it through its methods.
pub struct Plan {
    pub(crate) graph: ValidGraph,
    /// Topological order (document order among independent nodes).
    pub(crate) order: Vec<NodeIx>,
    pub(crate) plan_keys: Vec<Hash32>,
    /// Per node: content hashes of the external files its path params name.
    pub(crate) file_hashes: Vec<Vec<(String, Hash32)>>,
    pub(crate) ctx: PlanCtx,
}

const KEY_SCHEMA: &[u8] = b"inkgraph-key-v1";

impl Plan {
    /// Compile: order the nodes and compute every plan key.
    pub fn new(graph: ValidGraph, ctx: PlanCtx, store: &Store) -> Result<Plan, PlanError> {
        let n = graph.nodes.len();
        let order = topological_order(&graph);
        let file_hashes = external_file_hashes(&graph, store)?;
        let mut plan = Plan {
            graph,
            order,
            plan_keys: vec![Hash32::default(); n],
            file_hashes,
            ctx,
        };
        for k in 0..n {
            let i = plan.order[k];
            let inputs: Vec<Vec<Hash32>> = plan
                .node(i)
                .inputs
                .iter()
                .map(|p| {
                    p.iter()
                        .map(|s| port_key(&plan.plan_key(s.node), s.port))
                        .collect()
                })
                .collect();
            plan.plan_keys[i.index()] = plan.key(i, b"plan", &inputs);
        }
        Ok(plan)
    }

    /// The validated graph the plan was compiled from.
    pub fn graph(&self) -> &ValidGraph {
        &self.graph
    }
    pub fn node(&self, i: NodeIx) -> &ValidNode {
        self.graph.node(i)
    }
    pub fn len(&self) -> usize {
        self.graph.nodes.len()
    }
    pub fn is_empty(&self) -> bool {
        self.graph.nodes.is_empty()
    }
    pub fn index_of(&self, id: &str) -> Option<NodeIx> {
        self.graph.index_of(id)
    }
    /// Topological order (document order among independent nodes).
    pub fn order(&self) -> &[NodeIx] {
        &self.order
    }
    pub fn plan_key(&self, i: NodeIx) -> Hash32 {
        self.plan_keys[i.index()]
    }
    /// Every node's plan key, in document order.
    pub fn plan_keys(&self) -> &[Hash32] {
        &self.plan_keys
    }
    pub fn outputs(&self) -> &[NamedOutput] {
        &self.graph.outputs
    }
    pub fn ctx(&self) -> &PlanCtx {
        &self.ctx
    }
    /// Content hashes of the external files node `i`'s path params name.
    pub fn file_hashes(&self, i: NodeIx) -> &[(String, Hash32)] {
        &self.file_hashes[i]
    }

    /// Hash of a node with the given per-port input ids (plan keys of inputs'
    /// ports, or content ids).
    pub fn key(&self, i: NodeIx, kind: &[u8], inputs: &[Vec<Hash32>]) -> Hash32 {
        let v = self.node(i);
        let spec = v.op.spec();
        let mut h = blake3::Hasher::new();
        h.update(KEY_SCHEMA);
        h.update(kind);
        h.update(&(spec.name.len() as u64).to_le_bytes());
        h.update(spec.name.as_bytes());
        h.update(&spec.version.to_le_bytes());
        for (name, val) in &v.params {
            h.update(&(name.len() as u64).to_le_bytes());
            h.update(name.as_bytes());
            match self.file_hashes[i.index()].iter().find(|(p, _)| p == name) {
                Some((_, fh)) => {
                    h.update(b"file");
                    h.update(&fh.0);
                }
                None => val.hash_into(&mut h),
            }
        }
        if spec.uses_frame_range {
            match self.ctx.frames {
                Some(r) => {
                    h.update(b"frames");
                    h.update(&(r.start as u64).to_le_bytes());
                    h.update(&(r.end as u64).to_le_bytes());
                }
                None => {
                    h.update(b"allframes");
                }
            }
        }
        if spec.names_inputs {
            h.update(b"names");
            for port in self.input_names(i) {
                h.update(&(port.len() as u64).to_le_bytes());
                for name in port {
                    h.update(&(name.len() as u64).to_le_bytes());
                    h.update(name.as_bytes());
                }
            }
        }
        if spec.purity == Purity::Impure {
            h.update(b"impure");
            h.update(&self.ctx.run_nonce.to_le_bytes());
        }
        for port in inputs {
            h.update(&(port.len() as u64).to_le_bytes());
            for k in port {
                h.update(&k.0);
            }
        }
        h.finalize().into()
    }

    /// Per input port of node `i`, per connection: `node.port` of the source.
    pub fn input_names(&self, i: NodeIx) -> Vec<Vec<String>> {
        self.node(i)
            .inputs
            .iter()
            .map(|port| {
                port.iter()
                    .map(|src| {
                        let s = self.node(src.node);
                        format!("{}.{}", s.id, s.op.spec().outputs[src.port.index()].name)
                    })
                    .collect()
            })
            .collect()
    }

    /// Nodes needed for `goals`, in topological order.
    pub fn upstream_of(&self, goals: &[NodeIx]) -> Vec<NodeIx> {
        let mut need = vec![false; self.len()];
        let mut stack = goals.to_vec();
        while let Some(i) = stack.pop() {
            if std::mem::replace(&mut need[i.index()], true) {
                continue;
            }
            stack.extend(self.node(i).sources().map(|s| s.node));
        }
        self.order
            .iter()
            .copied()
            .filter(|i| need[i.index()])
            .collect()
    }

    /// Node indices feeding the named outputs.
    pub fn output_nodes(&self) -> Vec<NodeIx> {
        let mut v: Vec<NodeIx> = self.outputs().iter().map(|o| o.src.node).collect();
        v.sort();
        v.dedup();
        v
    }
}

/// Kahn's algorithm, always taking the lowest document index: deterministic.
fn topological_order(graph: &ValidGraph) -> Vec<NodeIx> {
    let n = graph.nodes.len();
    let mut indeg: Vec<usize> = graph.nodes.iter().map(|v| v.sources().count()).collect();
    let mut users: Vec<Vec<NodeIx>> = vec![vec![]; n];
    for i in graph.indices() {
        for src in graph.node(i).sources() {
            users[src.node.index()].push(i);
        }
    }
    let mut ready: std::collections::BTreeSet<NodeIx> =
        graph.indices().filter(|i| indeg[i.index()] == 0).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(i) = ready.pop_first() {
        order.push(i);
        for &u in &users[i.index()] {
            indeg[u.index()] -= 1;
            if indeg[u.index()] == 0 {
                ready.insert(u);
            }
        }
    }
    assert_eq!(order.len(), n, "validated graphs are acyclic");
    order
}

/// Per node: the content hash of each file its path params name.
fn external_file_hashes(
    graph: &ValidGraph,
    store: &Store,
) -> Result<Vec<Vec<(String, Hash32)>>, PlanError> {
    let mut file_hashes = vec![Vec::new(); graph.nodes.len()];
    for (i, v) in graph.nodes.iter().enumerate() {
        for spec in v.op.params() {
            if spec.kind != ParamKind::Path {
                continue;
            }
            if let Some(ParamValue::Str(p)) = v.params.get(spec.name) {
                let h = hash_path(store, Path::new(p)).map_err(|source| PlanError::File {
                    node: v.id.clone(),
                    param: spec.name.to_string(),
                    source,
                })?;
                file_hashes[i].push((spec.name.to_string(), h));
            }
        }
    }
    Ok(file_hashes)
}

/// Identity of one output port of a node with key `k`.
pub fn port_key(k: &Hash32, port: PortIx) -> Hash32 {
    if port.index() == 0 {
        return *k;
    }
    let mut h = blake3::Hasher::new();
    h.update(&k.0);
    h.update(&(port.index() as u64).to_le_bytes());
    h.finalize().into()
}

/// Content hash of a file, or of the files a glob pattern matches (in name order).
pub fn hash_path(store: &Store, p: &Path) -> Result<Hash32, FileError> {
    let read = |f: &Path| {
        store.file_hash(f).map_err(|source| FileError::Read {
            path: f.to_path_buf(),
            source,
        })
    };
    let files = expand_files(p)?;
    if files.len() == 1 && files[0] == p {
        return read(p);
    }
    let mut h = blake3::Hasher::new();
    for f in &files {
        let fh = read(f)?;
        h.update(&fh.0);
    }
    Ok(h.finalize().into())
}

/// Every path param of `graph` that names a missing or unreadable file, or a
/// glob pattern matching nothing, as a diagnostic at the param's value with
/// the node and param. Validation itself reads no file; this does (planning
/// would fail on the same files, without a location).
pub fn check_files(graph: &ValidGraph) -> Diags {
    let mut diags = Diags::default();
    for f in &graph.files {
        if let Err(e) = expand_files(&f.path) {
            diags.push(
                Diag::new(f.span, e.to_string())
                    .node(&f.node)
                    .field(&f.param),
            );
        }
    }
    diags
}

/// A path, or the sorted files of a glob pattern (`*`, `?`, `[..]`).
pub fn expand_files(p: &Path) -> Result<Vec<PathBuf>, FileError> {
    let s = p.to_string_lossy();
    if !s.contains(['*', '?', '[']) {
        if !p.exists() {
            return Err(FileError::NotFound(p.to_path_buf()));
        }
        if !p.is_file() {
            return Err(FileError::NotRegular(p.to_path_buf()));
        }
        return Ok(vec![p.to_path_buf()]);
    }
    let mut files: Vec<PathBuf> = glob::glob(&s)
        .map_err(|source| FileError::Pattern {
            pattern: s.to_string(),
            source,
        })?
        .filter_map(Result::ok)
        .filter(|f| f.is_file())
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(FileError::NoMatch(s.to_string()));
    }
    Ok(files)
}
