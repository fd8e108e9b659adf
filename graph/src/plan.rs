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
use crate::node::Purity;
use crate::params::{ParamKind, ParamValue};
use crate::store::Store;
use crate::validate::ValidGraph;

/// Planning failures (external files), naming node, param and path.
#[derive(Debug, Error)]
pub enum PlanError {
    #[error("node `{node}`, param `{param}`: {message}")]
    File {
        node: String,
        param: String,
        message: String,
    },
}

/// Context that may enter keys.
#[derive(Debug, Clone, Default)]
pub struct PlanCtx {
    pub frames: Option<(usize, usize)>,
    /// Mixed into impure nodes' plan keys so they never hit.
    pub run_nonce: u64,
}

/// A validated graph with its order and keys.
pub struct Plan {
    pub graph: ValidGraph,
    /// Topological order (document order among independent nodes).
    pub order: Vec<usize>,
    pub plan_keys: Vec<Hash32>,
    /// Per node: content hashes of the external files its path params name.
    pub file_hashes: Vec<Vec<(String, Hash32)>>,
    pub ctx: PlanCtx,
}

const KEY_SCHEMA: &[u8] = b"inkgraph-key-v1";

impl Plan {
    /// Compile: order the nodes and compute every plan key.
    pub fn new(graph: ValidGraph, ctx: PlanCtx, store: &Store) -> Result<Plan, PlanError> {
        let n = graph.nodes.len();
        let mut indeg: Vec<usize> = graph
            .nodes
            .iter()
            .map(|v| v.inputs.iter().flatten().count())
            .collect();
        let mut users: Vec<Vec<usize>> = vec![vec![]; n];
        for (i, v) in graph.nodes.iter().enumerate() {
            for (src, _) in v.inputs.iter().flatten() {
                users[*src].push(i);
            }
        }
        // Kahn's algorithm, always taking the lowest document index: deterministic.
        let mut ready: std::collections::BTreeSet<usize> =
            (0..n).filter(|&i| indeg[i] == 0).collect();
        let mut order = Vec::with_capacity(n);
        while let Some(i) = ready.pop_first() {
            order.push(i);
            for &u in &users[i] {
                indeg[u] -= 1;
                if indeg[u] == 0 {
                    ready.insert(u);
                }
            }
        }
        assert_eq!(order.len(), n, "validated graphs are acyclic");
        let mut file_hashes = vec![Vec::new(); n];
        for (i, v) in graph.nodes.iter().enumerate() {
            for spec in v.op.params() {
                if spec.kind != ParamKind::Path {
                    continue;
                }
                if let Some(ParamValue::Str(p)) = v.params.get(spec.name) {
                    let h = hash_path(store, Path::new(p)).map_err(|message| PlanError::File {
                        node: v.id.clone(),
                        param: spec.name.to_string(),
                        message,
                    })?;
                    file_hashes[i].push((spec.name.to_string(), h));
                }
            }
        }
        let mut plan = Plan {
            graph,
            order,
            plan_keys: vec![Hash32::default(); n],
            file_hashes,
            ctx,
        };
        for k in 0..n {
            let i = plan.order[k];
            let inputs: Vec<Vec<Hash32>> = plan.graph.nodes[i]
                .inputs
                .iter()
                .map(|p| {
                    p.iter()
                        .map(|(s, o)| port_key(&plan.plan_keys[*s], *o))
                        .collect()
                })
                .collect();
            plan.plan_keys[i] = plan.key(i, b"plan", &inputs);
        }
        Ok(plan)
    }

    /// Hash of a node with the given per-port input ids (plan keys of inputs'
    /// ports, or content ids).
    pub fn key(&self, i: usize, kind: &[u8], inputs: &[Vec<Hash32>]) -> Hash32 {
        let v = &self.graph.nodes[i];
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
            match self.file_hashes[i].iter().find(|(p, _)| p == name) {
                Some((_, fh)) => {
                    h.update(b"file");
                    h.update(&fh.0);
                }
                None => val.hash_into(&mut h),
            }
        }
        if spec.uses_frame_range {
            match self.ctx.frames {
                Some((a, b)) => {
                    h.update(b"frames");
                    h.update(&(a as u64).to_le_bytes());
                    h.update(&(b as u64).to_le_bytes());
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
    pub fn input_names(&self, i: usize) -> Vec<Vec<String>> {
        let nodes = &self.graph.nodes;
        nodes[i]
            .inputs
            .iter()
            .map(|port| {
                port.iter()
                    .map(|&(s, o)| {
                        format!("{}.{}", nodes[s].id, nodes[s].op.spec().outputs[o].name)
                    })
                    .collect()
            })
            .collect()
    }

    /// Nodes needed for `goals`, in topological order.
    pub fn upstream_of(&self, goals: &[usize]) -> Vec<usize> {
        let mut need = vec![false; self.graph.nodes.len()];
        let mut stack = goals.to_vec();
        while let Some(i) = stack.pop() {
            if std::mem::replace(&mut need[i], true) {
                continue;
            }
            stack.extend(self.graph.nodes[i].inputs.iter().flatten().map(|(s, _)| *s));
        }
        self.order.iter().copied().filter(|&i| need[i]).collect()
    }

    /// Node indices feeding the named outputs.
    pub fn output_nodes(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self.graph.outputs.iter().map(|(_, n, _)| *n).collect();
        v.sort();
        v.dedup();
        v
    }
}

/// Identity of one output port of a node with key `k`.
pub fn port_key(k: &Hash32, port: usize) -> Hash32 {
    if port == 0 {
        return *k;
    }
    let mut h = blake3::Hasher::new();
    h.update(&k.0);
    h.update(&(port as u64).to_le_bytes());
    h.finalize().into()
}

/// Content hash of a file, or of the files a glob pattern matches (in name order).
pub fn hash_path(store: &Store, p: &Path) -> Result<Hash32, String> {
    let files = expand_files(p)?;
    if files.len() == 1 && files[0] == p {
        return store
            .file_hash(p)
            .map_err(|e| format!("cannot read {}: {e}", p.display()));
    }
    let mut h = blake3::Hasher::new();
    for f in &files {
        let fh = store
            .file_hash(f)
            .map_err(|e| format!("cannot read {}: {e}", f.display()))?;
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
        if let Err(message) = expand_files(&f.path) {
            diags.push(Diag::new(f.span, message).node(&f.node).field(&f.param));
        }
    }
    diags
}

/// A path, or the sorted files of a glob pattern (`*`, `?`, `[..]`).
pub fn expand_files(p: &Path) -> Result<Vec<PathBuf>, String> {
    let s = p.to_string_lossy();
    if !s.contains(['*', '?', '[']) {
        if !p.exists() {
            return Err(format!("file not found: {}", p.display()));
        }
        // Devices and FIFOs (`/dev/zero`, a named pipe) would be read forever.
        if !p.is_file() {
            return Err(format!("{} is not a regular file", p.display()));
        }
        return Ok(vec![p.to_path_buf()]);
    }
    let mut files: Vec<PathBuf> = glob::glob(&s)
        .map_err(|e| format!("bad pattern `{s}`: {e}"))?
        .filter_map(Result::ok)
        .filter(|f| f.is_file())
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(format!("no files match `{s}`"));
    }
    Ok(files)
}
