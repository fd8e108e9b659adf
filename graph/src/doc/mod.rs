//! Graph documents: the named graph users edit, read from RON with spans.
//!
//! A document is read into [`GraphDoc`] (still names and spans, no registry
//! knowledge). `extends` chains are merged here; overrides (`set`, `--set`) and
//! node swaps are applied; `sweep` is expanded into variants. Validation against
//! the registry is [`crate::validate`].

pub mod diag;
pub mod names;
pub mod source;
pub mod syntax;

use std::path::{Path, PathBuf};

pub use diag::{Diag, Diags};
pub use source::{Location, Sources, Span};
use syntax::{SKind, SValue};

/// The newest document version this engine reads.
pub const VERSION: i64 = 1;

/// Limits on what a document may ask for.
#[derive(Debug, Clone, Copy)]
pub struct DocLimits {
    /// Most `extends` levels.
    pub max_extends_depth: usize,
    /// Most variants a `sweep` may expand to.
    pub max_sweep_variants: usize,
    /// Largest graph file in bytes.
    pub max_file_bytes: u64,
    /// Most nodes in one graph.
    pub max_nodes: usize,
}

impl Default for DocLimits {
    fn default() -> Self {
        DocLimits {
            max_extends_depth: 16,
            max_sweep_variants: 256,
            max_file_bytes: 8 << 20,
            max_nodes: 100_000,
        }
    }
}

/// A reference to an output port: `"node.port"` or `"node"` (its only output).
#[derive(Debug, Clone, PartialEq)]
pub struct Conn {
    pub node: String,
    pub port: Option<String>,
    pub span: Span,
}

/// What feeds an input port: one connection or a list (variadic ports).
#[derive(Debug, Clone, PartialEq)]
pub enum InputRef {
    One(Conn),
    Many(Vec<Conn>, Span),
}

impl InputRef {
    pub fn conns(&self) -> Vec<&Conn> {
        match self {
            InputRef::One(c) => vec![c],
            InputRef::Many(v, _) => v.iter().collect(),
        }
    }
    pub fn span(&self) -> Span {
        match self {
            InputRef::One(c) => c.span,
            InputRef::Many(_, s) => *s,
        }
    }
}

/// A param assignment with the span of its name and value.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamAssign {
    pub name: String,
    pub name_span: Span,
    pub value: SValue,
}

/// One node as written.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeDecl {
    pub id: String,
    pub id_span: Span,
    pub op: String,
    pub op_span: Span,
    pub params: Vec<ParamAssign>,
    pub inputs: Vec<(String, Span, InputRef)>,
    pub span: Span,
}

/// A merged document: nodes in file order, named outputs, sweep axes.
#[derive(Debug, Clone, Default)]
pub struct GraphDoc {
    pub path: PathBuf,
    pub description: Option<String>,
    pub nodes: Vec<NodeDecl>,
    pub outputs: Vec<(String, Span, Conn)>,
    /// `node.param` → values.
    pub sweep: Vec<(String, Span, Vec<SValue>)>,
    /// Span of the whole top-level document (for errors with no better place).
    pub span: Span,
    /// Folder of each source file, by file id: a relative path written in a base
    /// graph resolves against the base's folder, not the extending graph's.
    pub dirs: Vec<PathBuf>,
}

impl GraphDoc {
    pub fn node(&self, id: &str) -> Option<&NodeDecl> {
        self.nodes.iter().find(|n| n.id == id)
    }

    /// Directory that relative paths in this document resolve against.
    pub fn base_dir(&self) -> PathBuf {
        self.path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
    }

    /// Apply `node.param = value` (from `set:` or `--set`).
    pub fn set_param(
        &mut self,
        target: &str,
        target_span: Span,
        value: SValue,
    ) -> Result<(), Diag> {
        let (node, param) = split_target(target)
            .ok_or_else(|| Diag::new(target_span, format!("`{target}` is not `node.param`")))?;
        let n = self
            .nodes
            .iter_mut()
            .find(|n| n.id == node)
            .ok_or_else(|| {
                Diag::new(target_span, format!("no node `{node}` to set `{param}` on")).field(param)
            })?;
        match n.params.iter_mut().find(|p| p.name == param) {
            Some(p) => p.value = value,
            None => n.params.push(ParamAssign {
                name: param.to_string(),
                name_span: target_span,
                value,
            }),
        }
        Ok(())
    }

    /// Expand the sweep into `(label, document)` variants; no sweep gives one
    /// variant with an empty label.
    pub fn variants(&self, limits: &DocLimits) -> Result<Vec<(String, GraphDoc)>, Diag> {
        let mut out = vec![(
            String::new(),
            GraphDoc {
                sweep: vec![],
                ..self.clone()
            },
        )];
        for (target, span, values) in &self.sweep {
            if values.is_empty() {
                return Err(Diag::new(
                    *span,
                    format!("sweep `{target}` lists no values"),
                ));
            }
            let total = out.len().saturating_mul(values.len());
            if total > limits.max_sweep_variants {
                return Err(Diag::new(
                    *span,
                    format!(
                        "sweep `{target}` expands to {total} variants, more than the limit of {}",
                        limits.max_sweep_variants
                    ),
                )
                .field(target)
                .help("sweep fewer values, or raise the limit with --max-sweep"));
            }
            let mut next = Vec::with_capacity(total);
            for (label, doc) in &out {
                for v in values {
                    let mut d = doc.clone();
                    d.set_param(target, *span, v.clone())?;
                    let l = format!(
                        "{}{}={}",
                        if label.is_empty() { "" } else { "," },
                        target,
                        display_svalue(v)
                    );
                    next.push((format!("{label}{l}"), d));
                }
            }
            out = next;
        }
        Ok(out)
    }
}

/// `"node.param"` → `("node", "param")`, splitting at the last dot.
pub fn split_target(t: &str) -> Option<(&str, &str)> {
    let i = t.rfind('.')?;
    let (a, b) = (&t[..i], &t[i + 1..]);
    (!a.is_empty() && !b.is_empty()).then_some((a, b))
}

/// A value as short text, for sweep labels and messages.
pub fn display_svalue(v: &SValue) -> String {
    match &v.kind {
        SKind::Bool(b) => b.to_string(),
        SKind::Int(i) => i.to_string(),
        SKind::Float(f) => format!("{f}"),
        SKind::Str(s) => s.clone(),
        SKind::Char(c) => c.to_string(),
        SKind::Ident(s) => s.clone(),
        SKind::List(l) => format!(
            "[{}]",
            l.iter().map(display_svalue).collect::<Vec<_>>().join(",")
        ),
        _ => "..".to_string(),
    }
}

/// Reads documents, following `extends`, into one [`GraphDoc`].
pub struct Loader<'s> {
    pub sources: &'s mut Sources,
    pub limits: DocLimits,
}

impl Loader<'_> {
    /// Load `path` and its bases. All problems found are returned together.
    pub fn load(&mut self, path: &Path) -> Result<GraphDoc, Diags> {
        let mut doc = self.load_depth(path, 0, None)?;
        doc.dirs = self
            .sources
            .files()
            .iter()
            .map(|f| f.path.parent().map(Path::to_path_buf).unwrap_or_default())
            .collect();
        Ok(doc)
    }

    fn read(&mut self, path: &Path, from: Option<Span>) -> Result<(u32, SValue), Diags> {
        let span = from.unwrap_or_default();
        let meta = std::fs::metadata(path).map_err(|e| {
            Diags::one(Diag::file(
                span,
                from.is_none(),
                format!("cannot read graph file {}: {e}", path.display()),
            ))
        })?;
        // A device or FIFO (`/dev/zero`, a named pipe) has no length and never ends.
        if !meta.is_file() {
            return Err(Diags::one(Diag::file(
                span,
                from.is_none(),
                format!("graph file {} is not a regular file", path.display()),
            )));
        }
        if meta.len() > self.limits.max_file_bytes {
            return Err(Diags::one(Diag::file(
                span,
                from.is_none(),
                format!(
                    "graph file {} is {} bytes, over the limit of {}",
                    path.display(),
                    meta.len(),
                    self.limits.max_file_bytes
                ),
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|e| {
            Diags::one(Diag::file(
                span,
                from.is_none(),
                format!("cannot read graph file {}: {e}", path.display()),
            ))
        })?;
        self.parse_text(path, text)
    }

    /// Parse text as a document file (used for files and for tests).
    pub fn parse_text(&mut self, path: &Path, text: String) -> Result<(u32, SValue), Diags> {
        let id = self.sources.add(path, text);
        let v = syntax::parse(&self.sources.file(id).text, id)
            .map_err(|e| Diags::one(Diag::new(e.span, format!("malformed RON: {}", e.message))))?;
        Ok((id, v))
    }

    fn load_depth(
        &mut self,
        path: &Path,
        depth: usize,
        from: Option<Span>,
    ) -> Result<GraphDoc, Diags> {
        let (_, root) = self.read(path, from)?;
        self.build(path, root, depth)
    }

    /// Build a document from an already-parsed root value.
    pub fn build(&mut self, path: &Path, root: SValue, depth: usize) -> Result<GraphDoc, Diags> {
        let mut diags = Diags::default();
        let Some((name, fields)) = root.as_struct() else {
            return Err(Diags::one(Diag::new(
                root.span,
                format!(
                    "a graph document is `Graph(version: 1, nodes: {{..}}, ..)`, found {}",
                    root.kind_name()
                ),
            )));
        };
        if name.is_some_and(|n| n != "Graph") {
            diags.push(Diag::new(
                root.span,
                format!("expected `Graph(..)`, found `{}(..)`", name.unwrap()),
            ));
        }
        let mut doc = GraphDoc {
            path: path.to_path_buf(),
            span: root.span,
            ..Default::default()
        };
        let f = read_fields(fields, &mut doc, &mut diags);
        check_version(f.version, root.span, &mut diags);
        check_unique_ids(&doc, &mut diags);
        if doc.nodes.len() > self.limits.max_nodes {
            diags.push(Diag::new(
                root.span,
                format!(
                    "{} nodes is over the limit of {}",
                    doc.nodes.len(),
                    self.limits.max_nodes
                ),
            ));
        }
        if let Some((base, span)) = f.extends {
            doc = self.extend(doc, path, &base, span, depth, &mut diags);
        }
        let (swaps, sets) = (f.swaps, f.sets);
        for s in swaps {
            swap_node(&mut doc, s, &mut diags);
        }
        for (t, span, v) in sets {
            if let Err(d) = doc.set_param(&t, span, v) {
                diags.push(d);
            }
        }
        diags.into_result(doc)
    }

    /// `doc` over the base document `base` (relative to `path`'s folder).
    fn extend(
        &mut self,
        doc: GraphDoc,
        path: &Path,
        base: &str,
        span: Span,
        depth: usize,
        diags: &mut Diags,
    ) -> GraphDoc {
        if depth >= self.limits.max_extends_depth {
            diags.push(Diag::new(
                span,
                format!(
                    "`extends` chain deeper than {} (a loop?)",
                    self.limits.max_extends_depth
                ),
            ));
            return doc;
        }
        let base_path = path.parent().unwrap_or(Path::new("")).join(base);
        match self.load_depth(&base_path, depth + 1, Some(span)) {
            Ok(b) => merge(b, doc, diags),
            Err(e) => {
                diags.extend(e);
                doc
            }
        }
    }
}

/// The top-level fields of a document that are applied after its nodes.
#[derive(Default)]
struct DocFields<'v> {
    version: Option<&'v SValue>,
    extends: Option<(String, Span)>,
    sets: Vec<(String, Span, SValue)>,
    swaps: Vec<NodeDecl>,
}

/// Read every top-level field into `doc`, or into the returned [`DocFields`].
fn read_fields<'v>(
    fields: &'v syntax::Fields,
    doc: &mut GraphDoc,
    diags: &mut Diags,
) -> DocFields<'v> {
    let mut f = DocFields::default();
    for (k, v) in fields {
        match k.name.as_str() {
            "version" => f.version = Some(v),
            "description" => match v.as_str() {
                Some(s) => doc.description = Some(s.to_string()),
                None => diags.push(Diag::new(v.span, "`description` must be a string")),
            },
            "extends" => match v.as_str() {
                Some(s) => f.extends = Some((s.to_string(), v.span)),
                None => diags.push(Diag::new(
                    v.span,
                    "`extends` must be a path string, e.g. \"base.ron\"",
                )),
            },
            "nodes" => doc.nodes = node_decls(v, diags, "nodes"),
            "swap" => f.swaps = node_decls(v, diags, "swap"),
            "set" => {
                f.sets = named_entries(v, diags, "set", "`set` target")
                    .into_iter()
                    .map(|(t, s, v)| (t, s, v.clone()))
                    .collect()
            }
            "outputs" => {
                for (name, span, v) in named_entries(v, diags, "outputs", "output name") {
                    match conn(v) {
                        Ok(c) => doc.outputs.push((name, span, c)),
                        Err(d) => diags.push(d),
                    }
                }
            }
            "sweep" => {
                for (t, span, v) in named_entries(v, diags, "sweep", "`sweep` target") {
                    match &v.kind {
                        SKind::List(items) => doc.sweep.push((t, span, items.clone())),
                        _ => diags.push(Diag::new(
                            v.span,
                            format!("sweep `{t}` must be a list of values"),
                        )),
                    }
                }
            }
            other => diags.push(
                Diag::new(k.span, format!("unknown document field `{other}`")).help(
                    "fields are: version, description, extends, nodes, swap, set, outputs, sweep",
                ),
            ),
        }
    }
    f
}

fn node_decls(v: &SValue, diags: &mut Diags, field: &str) -> Vec<NodeDecl> {
    named_entries(v, diags, field, "node id")
        .into_iter()
        .filter_map(|(id, ids, nv)| node_decl(id, ids, nv, diags))
        .collect()
}

fn check_version(version: Option<&SValue>, root: Span, diags: &mut Diags) {
    match version {
        Some(v) => match v.kind {
            SKind::Int(VERSION) => {}
            SKind::Int(n) => diags.push(Diag::new(
                v.span,
                format!(
                    "document version {n} is not supported (this inkgraph reads version {VERSION})"
                ),
            )),
            _ => diags.push(Diag::new(v.span, "`version` must be an integer")),
        },
        None => diags.push(Diag::new(root, "missing `version: 1`")),
    }
}

fn check_unique_ids(doc: &GraphDoc, diags: &mut Diags) {
    let mut seen = std::collections::HashSet::new();
    for n in &doc.nodes {
        if !seen.insert(n.id.as_str()) {
            diags.push(
                Diag::new(n.id_span, format!("node id `{}` appears twice", n.id)).node(&n.id),
            );
        }
    }
}

/// Base nodes first, then the child's; child outputs override the base's.
fn merge(base: GraphDoc, child: GraphDoc, diags: &mut Diags) -> GraphDoc {
    let mut out = GraphDoc {
        path: child.path.clone(),
        description: child.description.or(base.description),
        span: child.span,
        ..Default::default()
    };
    out.nodes = base.nodes;
    for n in child.nodes {
        if out.nodes.iter().any(|b| b.id == n.id) {
            diags.push(
                Diag::new(
                    n.id_span,
                    format!("node `{}` already exists in the base graph", n.id),
                )
                .node(&n.id)
                .help("use `swap: {..}` to replace it or `set: {..}` to change its params"),
            );
        } else {
            out.nodes.push(n);
        }
    }
    out.outputs = base.outputs;
    for o in child.outputs {
        out.outputs.retain(|b| b.0 != o.0);
        out.outputs.push(o);
    }
    out.sweep = base.sweep;
    out.sweep.extend(child.sweep);
    out
}

fn swap_node(doc: &mut GraphDoc, s: NodeDecl, diags: &mut Diags) {
    let Some(n) = doc.nodes.iter_mut().find(|n| n.id == s.id) else {
        diags.push(
            Diag::new(
                s.id_span,
                format!("cannot swap `{}`: no such node in the base graph", s.id),
            )
            .node(&s.id),
        );
        return;
    };
    let same_op = n.op == s.op;
    n.op = s.op;
    n.op_span = s.op_span;
    if !same_op {
        n.params.clear();
    }
    for p in s.params {
        n.params.retain(|q| q.name != p.name);
        n.params.push(p);
    }
    for i in s.inputs {
        n.inputs.retain(|q| q.0 != i.0);
        n.inputs.push(i);
    }
}

/// [`map_entries`] whose keys are names (see [`names`]): a key that breaks the
/// grammar is reported, located at the key, and its entry dropped, so no later
/// message or file name ever holds it.
fn named_entries<'v>(
    v: &'v SValue,
    diags: &mut Diags,
    what: &str,
    name_kind: &str,
) -> Vec<(String, Span, &'v SValue)> {
    let mut out = map_entries(v, diags, what);
    // `set` and `sweep` keys are `node.param`: each part is a name.
    let target = matches!(what, "set" | "sweep");
    out.retain(|(name, span, _)| {
        let ok = if target {
            split_target(name)
                .is_some_and(|(n, p)| names::is_valid_name(n) && names::is_valid_name(p))
        } else {
            names::is_valid_name(name)
        };
        if !ok {
            let m = if target {
                format!(
                    "{name_kind} {} is not allowed: it is `node.param`, and node ids and params {}",
                    names::shown(name),
                    names::GRAMMAR
                )
            } else {
                names::invalid_name_message(name_kind, name)
            };
            diags.push(Diag::new(*span, m));
        }
        ok
    });
    out
}

fn map_entries<'v>(
    v: &'v SValue,
    diags: &mut Diags,
    what: &str,
) -> Vec<(String, Span, &'v SValue)> {
    let mut out = Vec::new();
    match &v.kind {
        SKind::Map(entries) => {
            for (k, val) in entries {
                match k.as_str() {
                    Some(s) => out.push((s.to_string(), k.span, val)),
                    None => diags.push(Diag::new(
                        k.span,
                        format!("keys of `{what}` must be strings, found {}", k.kind_name()),
                    )),
                }
            }
        }
        _ => diags.push(Diag::new(
            v.span,
            format!(
                "`{what}` must be a map `{{ \"key\": value, .. }}`, found {}",
                v.kind_name()
            ),
        )),
    }
    out
}

fn node_decl(id: String, id_span: Span, v: &SValue, diags: &mut Diags) -> Option<NodeDecl> {
    let Some((name, fields)) = v.as_struct() else {
        diags.push(
            Diag::new(
                v.span,
                format!(
                    "node `{id}` must be `Node(op: \"..\", ..)`, found {}",
                    v.kind_name()
                ),
            )
            .node(&id),
        );
        return None;
    };
    if name.is_some_and(|n| n != "Node") {
        diags.push(
            Diag::new(
                v.span,
                format!("expected `Node(..)`, found `{}(..)`", name.unwrap()),
            )
            .node(&id),
        );
    }
    let mut decl = NodeDecl {
        id: id.clone(),
        id_span,
        op: String::new(),
        op_span: v.span,
        params: vec![],
        inputs: vec![],
        span: v.span,
    };
    let mut has_op = false;
    for (k, fv) in fields {
        match k.name.as_str() {
            "op" => match fv.as_str() {
                Some(s) => {
                    decl.op = s.to_string();
                    decl.op_span = fv.span;
                    has_op = true;
                }
                None => diags.push(Diag::new(fv.span, "`op` must be a string").node(&id)),
            },
            "params" => node_params(&mut decl, fv, diags),
            "inputs" => node_inputs(&mut decl, fv, diags),
            "comment" | "doc" => {}
            other => diags.push(
                Diag::new(k.span, format!("unknown node field `{other}`"))
                    .node(&id)
                    .help("node fields are: op, params, inputs, comment"),
            ),
        }
    }
    if !has_op {
        diags.push(Diag::new(v.span, format!("node `{id}` has no `op`")).node(&id));
        return None;
    }
    Some(decl)
}

/// A node's `params: (name: value, ..)`.
fn node_params(decl: &mut NodeDecl, fv: &SValue, diags: &mut Diags) {
    match fv.as_struct() {
        Some((_, ps)) => {
            decl.params = ps
                .iter()
                .map(|(pk, pv)| ParamAssign {
                    name: pk.name.clone(),
                    name_span: pk.span,
                    value: pv.clone(),
                })
                .collect()
        }
        None => diags.push(
            Diag::new(
                fv.span,
                format!(
                    "`params` must be `(name: value, ..)`, found {}",
                    fv.kind_name()
                ),
            )
            .node(&decl.id),
        ),
    }
}

/// A node's `inputs: (port: "node.output", ..)`, a port may take a list.
fn node_inputs(decl: &mut NodeDecl, fv: &SValue, diags: &mut Diags) {
    let Some((_, ins)) = fv.as_struct() else {
        diags.push(
            Diag::new(
                fv.span,
                format!(
                    "`inputs` must be `(port: \"node.output\", ..)`, found {}",
                    fv.kind_name()
                ),
            )
            .node(&decl.id),
        );
        return;
    };
    for (ik, iv) in ins {
        let r = match &iv.kind {
            SKind::List(items) => items
                .iter()
                .map(conn)
                .collect::<Result<Vec<_>, _>>()
                .map(|c| InputRef::Many(c, iv.span)),
            _ => conn(iv).map(InputRef::One),
        };
        match r {
            Ok(r) => decl.inputs.push((ik.name.clone(), ik.span, r)),
            Err(d) => diags.push(d.node(&decl.id).field(&ik.name)),
        }
    }
}

fn conn(v: &SValue) -> Result<Conn, Diag> {
    let s = v.as_str().ok_or_else(|| {
        Diag::new(
            v.span,
            format!(
                "a connection is a string \"node.output\", found {}",
                v.kind_name()
            ),
        )
    })?;
    let (node, port) = match s.rfind('.') {
        Some(i) => (&s[..i], Some(s[i + 1..].to_string())),
        None => (s, None),
    };
    if !names::is_valid_name(node) || port.as_deref().is_some_and(|p| !names::is_valid_name(p)) {
        return Err(Diag::new(
            v.span,
            format!(
                "{} is not a connection \"node.output\": node ids and output ports {}",
                names::shown(s),
                names::GRAMMAR
            ),
        ));
    }
    Ok(Conn {
        node: node.to_string(),
        port,
        span: v.span,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load_str(text: &str) -> Result<GraphDoc, Diags> {
        let mut s = Sources::default();
        let mut l = Loader {
            sources: &mut s,
            limits: DocLimits::default(),
        };
        let (_, v) = l.parse_text(Path::new("t.ron"), text.to_string())?;
        l.build(Path::new("t.ron"), v, 0)
    }

    #[test]
    fn reads_a_document() {
        let d = load_str(r#"Graph(version: 1, nodes: { "a": Node(op: "gen", params: (w: 4)), "b": Node(op: "blur", inputs: (image: "a.image", more: ["a", "a.x"])) }, outputs: { "out": "b.image" }, sweep: { "a.w": [1, 2] })"#).unwrap();
        assert_eq!(d.nodes.len(), 2);
        assert_eq!(d.nodes[1].inputs[1].2.conns().len(), 2);
        let vs = d.variants(&DocLimits::default()).unwrap();
        assert_eq!(vs.len(), 2);
        assert_eq!(vs[1].0, "a.w=2");
    }

    #[test]
    fn collects_several_errors() {
        let e =
            load_str(r#"Graph(nodes: { "a": Node(params: ()), "b": 3 }, bogus: 1)"#).unwrap_err();
        assert!(e.0.len() >= 4, "{e:?}");
    }

    #[test]
    fn sweep_limit() {
        let d = load_str(r#"Graph(version: 1, nodes: { "a": Node(op: "g") }, sweep: { "a.x": [1,2,3,4,5,6,7,8,9,10], "a.y": [1,2,3,4,5,6,7,8,9,10], "a.z": [1,2,3] })"#).unwrap();
        let e = d.variants(&DocLimits::default()).unwrap_err();
        assert!(e.message.contains("300 variants"), "{}", e.message);
    }
}
