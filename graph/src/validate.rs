//! Validation: a named [`GraphDoc`] checked against the registry becomes a
//! [`ValidGraph`] with typed params and index-resolved connections. Every
//! problem found is reported, each with its span, node and param or port.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use petgraph::graph::DiGraph;

use crate::doc::diag::nearest;
use crate::doc::syntax::{SKind, SValue};
use crate::doc::{Conn, Diag, Diags, GraphDoc, InputRef, NodeDecl, ParamAssign, Span};
use crate::ix::{NodeIx, PortIx, PortRef};
use crate::node::{DynOp, PortSpec};
use crate::params::{NodeParams, ParamKind, ParamMap, ParamProblem, ParamSpec, ParamValue};
use crate::registry::Registry;

/// A node after validation.
#[derive(Clone)]
pub struct ValidNode {
    pub id: String,
    pub op: Arc<dyn DynOp>,
    /// The params after defaults, with the op's typed struct built from them once.
    pub params: NodeParams,
    /// Per input port: the output ports feeding it.
    pub inputs: Vec<Vec<PortRef>>,
    pub span: Span,
}

impl ValidNode {
    /// Every source port feeding this node, over all input ports.
    pub fn sources(&self) -> impl Iterator<Item = PortRef> + '_ {
        self.inputs.iter().flatten().copied()
    }
}

/// A named output of the graph: the folder name and the port it exports.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NamedOutput {
    pub name: String,
    pub src: PortRef,
}

/// A graph ready for planning. Node order is the document's.
#[derive(Clone)]
pub struct ValidGraph {
    pub nodes: Vec<ValidNode>,
    pub outputs: Vec<NamedOutput>,
    pub base_dir: PathBuf,
    /// External files the graph reads, one per path param.
    pub files: Vec<FileParam>,
}

/// A path param: the file (or glob pattern) it names and where it is written.
#[derive(Debug, Clone)]
pub struct FileParam {
    pub node: String,
    pub param: String,
    /// Resolved against the folder of the file the param was written in.
    pub path: PathBuf,
    /// The param's value in its source (a graph file or `--set`).
    pub span: Span,
}

impl ValidGraph {
    pub fn index_of(&self, id: &str) -> Option<NodeIx> {
        self.nodes.iter().position(|n| n.id == id).map(NodeIx::new)
    }
    pub fn node(&self, i: NodeIx) -> &ValidNode {
        &self.nodes[i.index()]
    }
    /// Every node index, in document order.
    pub fn indices(&self) -> impl Iterator<Item = NodeIx> {
        (0..self.nodes.len()).map(NodeIx::new)
    }
}

/// Whether a name is safe as an output folder name: the name grammar of
/// [`crate::doc::names`].
pub fn safe_output_name(name: &str) -> bool {
    crate::doc::names::is_valid_name(name)
}

/// Validate a document against the registry.
pub fn validate(doc: &GraphDoc, reg: &Registry) -> Result<ValidGraph, Diags> {
    let mut c = Checker::new(doc, reg);
    let mut nodes = Vec::new();
    for (ni, n) in doc.nodes.iter().enumerate() {
        let Some(op) = c.ops[ni].clone() else {
            continue;
        };
        let problems_before = c.diags.0.len();
        let params = c.node_params(n, &op);
        let inputs = c.node_inputs(n, &op);
        // The typed params, built once; a param left out was reported above.
        let params = match op.typed_params(params) {
            Ok(p) => p,
            Err(e) => {
                if c.diags.0.len() == problems_before {
                    c.diags.push(Diag::new(n.span, e.to_string()).node(&n.id));
                }
                continue;
            }
        };
        nodes.push(ValidNode {
            id: n.id.clone(),
            op,
            params,
            inputs,
            span: n.span,
        });
    }
    c.check_cycles(&nodes);
    let outputs = c.named_outputs();
    // Node i in document order == index i in the valid graph (an invalid node
    // makes the whole result an error, so no index shifts).
    let graph = ValidGraph {
        nodes,
        outputs,
        base_dir: c.base_dir,
        files: c.files,
    };
    c.diags.into_result(graph)
}

/// The state of one validation: the document, the resolved ops and what was found.
struct Checker<'a> {
    doc: &'a GraphDoc,
    base_dir: PathBuf,
    ids: HashMap<&'a str, usize>,
    ops: Vec<Option<Arc<dyn DynOp>>>,
    files: Vec<FileParam>,
    diags: Diags,
}

impl<'a> Checker<'a> {
    /// Resolve every node's op, reporting the unknown ones.
    fn new(doc: &'a GraphDoc, reg: &Registry) -> Checker<'a> {
        let mut diags = Diags::default();
        let ids = doc
            .nodes
            .iter()
            .enumerate()
            .map(|(i, n)| (n.id.as_str(), i))
            .collect();
        let ops = doc
            .nodes
            .iter()
            .map(|n| {
                let op = reg.get(&n.op).cloned();
                if op.is_none() {
                    let help = match reg.suggest(&n.op) {
                        Some(s) => format!("did you mean `{s}`?"),
                        None => "`inkgraph nodes list` shows every op".to_string(),
                    };
                    diags.push(
                        Diag::new(n.op_span, format!("unknown op `{}`", n.op))
                            .node(&n.id)
                            .help(help),
                    );
                }
                op
            })
            .collect();
        Checker {
            doc,
            base_dir: doc.base_dir(),
            ids,
            ops,
            files: Vec::new(),
            diags,
        }
    }

    /// The node's params, written ones converted and checked, defaults filled in.
    fn node_params(&mut self, n: &NodeDecl, op: &Arc<dyn DynOp>) -> ParamMap {
        let mut params = ParamMap::new();
        for a in &n.params {
            let Some(spec) = op.params().iter().find(|s| s.name == a.name) else {
                let names = op.params().iter().map(|p| p.name);
                let help = match nearest(&a.name, names.clone()) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => format!("params of `{}`: {}", n.op, join(names)),
                };
                self.diags.push(
                    Diag::new(
                        a.name_span,
                        format!("unknown param `{}` for op `{}`", a.name, n.op),
                    )
                    .node(&n.id)
                    .field(&a.name)
                    .help(help),
                );
                continue;
            };
            if let Some(v) = self.written_param(n, spec, a) {
                params.insert(spec.name.to_string(), v);
            }
        }
        for spec in op.params() {
            if params.contains_key(spec.name) || n.params.iter().any(|a| a.name == spec.name) {
                continue;
            }
            match &spec.default {
                Some(d) => {
                    params.insert(spec.name.to_string(), d.clone());
                }
                None => self.diags.push(
                    Diag::new(
                        n.span,
                        format!(
                            "missing required param `{}` ({})",
                            spec.name,
                            spec.kind.name()
                        ),
                    )
                    .node(&n.id)
                    .field(spec.name)
                    .help(spec.doc.clone()),
                ),
            }
        }
        params
    }

    /// One written param converted to its kind; path params are recorded as files.
    fn written_param(
        &mut self,
        n: &NodeDecl,
        spec: &ParamSpec,
        a: &ParamAssign,
    ) -> Option<ParamValue> {
        // Paths resolve against the folder of the file they were written in.
        let dir = self
            .doc
            .dirs
            .get(a.value.span.file as usize)
            .unwrap_or(&self.base_dir);
        match convert(spec, &a.value, dir) {
            Ok(v) => {
                if let (ParamKind::Path, ParamValue::Str(p)) = (spec.kind, &v) {
                    self.files.push(FileParam {
                        node: n.id.clone(),
                        param: spec.name.to_string(),
                        path: PathBuf::from(p),
                        span: a.value.span,
                    });
                }
                Some(v)
            }
            Err(e) => {
                let mut d = Diag::new(a.value.span, e.to_string())
                    .node(&n.id)
                    .field(spec.name);
                let near = a
                    .value
                    .as_str()
                    .and_then(|s| nearest(s, spec.choices.iter().copied()));
                if let Some(near) = near {
                    d = d.help(format!("did you mean \"{near}\"?"));
                }
                self.diags.push(d);
                None
            }
        }
    }

    /// Per input port, the connected output ports, each type-checked.
    fn node_inputs(&mut self, n: &NodeDecl, op: &Arc<dyn DynOp>) -> Vec<Vec<PortRef>> {
        let in_ports = &op.spec().inputs;
        let mut inputs = vec![Vec::new(); in_ports.len()];
        for (pname, pspan, r) in &n.inputs {
            let Some(pi) = in_ports.iter().position(|p| p.name == pname) else {
                let names = in_ports.iter().map(|p| p.name);
                let help = match nearest(pname, names.clone()) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => format!("inputs of `{}`: {}", n.op, join(names)),
                };
                self.diags.push(
                    Diag::new(*pspan, format!("op `{}` has no input `{pname}`", n.op))
                        .node(&n.id)
                        .field(pname)
                        .help(help),
                );
                continue;
            };
            let port = &in_ports[pi];
            if let InputRef::Many(_, s) = r {
                if !port.variadic {
                    self.diags.push(
                        Diag::new(
                            *s,
                            format!("input `{pname}` takes one connection, not a list"),
                        )
                        .node(&n.id)
                        .field(pname),
                    );
                    continue;
                }
            }
            for c in r.conns() {
                if let Some(src) = self.typed_conn(n, pname, port, c) {
                    inputs[pi].push(src);
                }
            }
        }
        for (pi, port) in in_ports.iter().enumerate() {
            if !port.optional
                && inputs[pi].is_empty()
                && !n.inputs.iter().any(|(p, _, _)| p == port.name)
            {
                self.diags.push(
                    Diag::new(
                        n.span,
                        format!("input `{}` ({}) is not connected", port.name, port.ty),
                    )
                    .node(&n.id)
                    .field(port.name)
                    .help(port.doc),
                );
            }
        }
        inputs
    }

    /// One connection into input `pname`, resolved and type-checked.
    fn typed_conn(
        &mut self,
        n: &NodeDecl,
        pname: &str,
        port: &PortSpec,
        c: &Conn,
    ) -> Option<PortRef> {
        match self.resolve_conn(c) {
            Ok(src) => {
                if let Some(sop) = &self.ops[src.node.index()] {
                    let found = sop.spec().outputs[src.port.index()].ty;
                    if !port.ty.accepts(found) {
                        self.diags.push(
                            Diag::new(
                                c.span,
                                format!("input `{pname}`: found {found}, expected {}", port.ty),
                            )
                            .node(&n.id)
                            .field(pname),
                        );
                        return None;
                    }
                }
                Some(src)
            }
            Err(Some(d)) => {
                self.diags.push(d.node(&n.id).field(pname));
                None
            }
            Err(None) => None, // source op unknown: already reported
        }
    }

    /// Report every cycle, naming its members in document order.
    fn check_cycles(&mut self, nodes: &[ValidNode]) {
        let doc = self.doc;
        let mut g = DiGraph::<usize, ()>::new();
        let idx: Vec<_> = (0..doc.nodes.len()).map(|i| g.add_node(i)).collect();
        // `nodes` may lack invalid ones; map each back to its document index.
        for vn in nodes {
            let ni = self.ids[vn.id.as_str()];
            for src in vn.sources() {
                g.add_edge(idx[src.node.index()], idx[ni], ());
            }
        }
        for scc in petgraph::algo::tarjan_scc(&g) {
            let self_loop = scc.len() == 1 && g.contains_edge(scc[0], scc[0]);
            if scc.len() > 1 || self_loop {
                let mut members: Vec<usize> = scc.iter().map(|&x| g[x]).collect();
                members.sort();
                let names: Vec<&str> = members.iter().map(|&i| doc.nodes[i].id.as_str()).collect();
                let first = &doc.nodes[members[0]];
                self.diags.push(
                    Diag::new(
                        first.span,
                        format!("cycle between nodes: {} → {}", names.join(" → "), names[0]),
                    )
                    .node(&first.id),
                );
            }
        }
    }

    /// The graph's named outputs, each name checked and its port resolved.
    fn named_outputs(&mut self) -> Vec<NamedOutput> {
        let mut outputs = Vec::new();
        for (name, span, c) in &self.doc.outputs {
            if !safe_output_name(name) {
                self.diags.push(Diag::new(
                    *span,
                    crate::doc::names::invalid_name_message("output name", name),
                ));
                continue;
            }
            match self.resolve_conn(c) {
                Ok(src) => outputs.push(NamedOutput {
                    name: name.clone(),
                    src,
                }),
                Err(Some(d)) => self.diags.push(d.field(name)),
                Err(None) => {}
            }
        }
        if self.doc.outputs.is_empty() {
            self.diags.push(
                Diag::new(self.doc.span, "the graph names no `outputs`")
                    .help("add `outputs: { \"name\": \"node.port\" }`"),
            );
        }
        outputs
    }

    /// `Err(None)`: the source node's op is unknown (already reported).
    fn resolve_conn(&self, c: &Conn) -> Result<PortRef, Option<Diag>> {
        let Some(&src) = self.ids.get(c.node.as_str()) else {
            let mut d = Diag::new(c.span, format!("no node `{}`", c.node));
            if let Some(s) = nearest(&c.node, self.doc.nodes.iter().map(|n| n.id.as_str())) {
                d = d.help(format!("did you mean `{s}`?"));
            }
            return Err(Some(d));
        };
        let Some(op) = &self.ops[src] else {
            return Err(None);
        };
        let at = |port: usize| PortRef::new(NodeIx::new(src), PortIx::new(port));
        let outs = &op.spec().outputs;
        match &c.port {
            None if outs.len() == 1 => Ok(at(0)),
            None => Err(Some(Diag::new(
                c.span,
                format!(
                    "node `{}` has {} outputs; name one: {}",
                    c.node,
                    outs.len(),
                    join(outs.iter().map(|p| format!("`{}.{}`", c.node, p.name)))
                ),
            ))),
            Some(p) => match outs.iter().position(|o| o.name == p) {
                Some(i) => Ok(at(i)),
                None => {
                    let mut d = Diag::new(
                        c.span,
                        format!("node `{}` ({}) has no output `{p}`", c.node, op.spec().name),
                    );
                    if let Some(s) = nearest(p, outs.iter().map(|o| o.name)) {
                        d = d.help(format!("did you mean `{}.{s}`?", c.node));
                    }
                    Err(Some(d))
                }
            },
        }
    }
}

fn join<S: AsRef<str>>(items: impl Iterator<Item = S>) -> String {
    items
        .map(|s| s.as_ref().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Why a written param value was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConvertError {
    #[error("expected {expected}, found {found}")]
    Kind {
        expected: &'static str,
        found: &'static str,
    },
    #[error("the path is empty")]
    EmptyPath,
    #[error(transparent)]
    Problem(#[from] ParamProblem),
}

/// Convert a written value to a param of the spec's kind and check it.
pub fn convert(spec: &ParamSpec, v: &SValue, base_dir: &Path) -> Result<ParamValue, ConvertError> {
    let wrong = || ConvertError::Kind {
        expected: spec.kind.name(),
        found: v.kind_name(),
    };
    let num = |v: &SValue| match v.kind {
        SKind::Int(i) => Some(i as f64),
        SKind::Float(f) => Some(f),
        _ => None,
    };
    let pv = match spec.kind {
        ParamKind::Bool => match v.kind {
            SKind::Bool(b) => ParamValue::Bool(b),
            _ => return Err(wrong()),
        },
        ParamKind::Int => match v.kind {
            SKind::Int(i) => ParamValue::Int(i),
            SKind::Float(f) if f.fract() == 0.0 && f.abs() < 9e15 => ParamValue::Int(f as i64),
            _ => return Err(wrong()),
        },
        ParamKind::Float => ParamValue::Float(num(v).ok_or_else(wrong)?),
        ParamKind::Str => match &v.kind {
            SKind::Str(s) | SKind::Ident(s) => ParamValue::Str(s.clone()),
            _ => return Err(wrong()),
        },
        ParamKind::Path => match &v.kind {
            SKind::Str(s) if !s.is_empty() => {
                let p = Path::new(s);
                let full = if p.is_absolute() {
                    p.to_path_buf()
                } else {
                    base_dir.join(p)
                };
                ParamValue::Str(full.display().to_string())
            }
            SKind::Str(_) => return Err(ConvertError::EmptyPath),
            _ => return Err(wrong()),
        },
        ParamKind::FloatList => match &v.kind {
            SKind::List(items) => ParamValue::FloatList(
                items
                    .iter()
                    .map(|x| num(x).ok_or_else(wrong))
                    .collect::<Result<_, _>>()?,
            ),
            _ => return Err(wrong()),
        },
        ParamKind::IntList => match &v.kind {
            SKind::List(items) => ParamValue::IntList(
                items
                    .iter()
                    .map(|x| match x.kind {
                        SKind::Int(i) => Ok(i),
                        _ => Err(wrong()),
                    })
                    .collect::<Result<_, _>>()?,
            ),
            _ => return Err(wrong()),
        },
        ParamKind::StrList => match &v.kind {
            SKind::List(items) => ParamValue::StrList(
                items
                    .iter()
                    .map(|x| x.as_str().map(String::from).ok_or_else(wrong))
                    .collect::<Result<_, _>>()?,
            ),
            _ => return Err(wrong()),
        },
    };
    spec.check(&pv)?;
    Ok(pv)
}
