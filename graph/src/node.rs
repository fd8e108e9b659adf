//! The node contract: typed ports and params, a version, a purity, and a run
//! function over resolved inputs.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use serde::Serialize;
use thiserror::Error;

use crate::ix::FrameRange;
use crate::memo::Memo;
use crate::params::{MissingParam, NodeParams, ParamMap, ParamSpec, Params};
use crate::store::{Blobs, StoreError};
use crate::value::{FrameSeq, Image, Mesh, Value, ValueType};

/// How a node's result depends on its inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Purity {
    /// Output is a function of inputs and params: cached.
    Pure,
    /// Output is a function of inputs, params and an explicit `seed` param: cached.
    Seeded,
    /// Output may change between runs (clock, network, devices): never cached.
    Impure,
}

/// One input or output port.
#[derive(Debug, Clone, Serialize)]
pub struct PortSpec {
    pub name: &'static str,
    pub ty: ValueType,
    pub doc: &'static str,
    /// Inputs only: may be left unconnected.
    pub optional: bool,
    /// Inputs only: takes a list of connections.
    pub variadic: bool,
}

impl PortSpec {
    pub fn new(name: &'static str, ty: ValueType, doc: &'static str) -> PortSpec {
        PortSpec {
            name,
            ty,
            doc,
            optional: false,
            variadic: false,
        }
    }
    pub fn optional(mut self) -> PortSpec {
        self.optional = true;
        self
    }
    pub fn variadic(mut self) -> PortSpec {
        self.variadic = true;
        self
    }
}

/// Everything about an op except its params (those come from its params type).
#[derive(Debug, Clone, Serialize)]
pub struct OpSpec {
    /// Dotted name, e.g. `filter.gaussian_blur`.
    pub name: &'static str,
    /// Bump when the output for the same inputs changes; enters every cache key.
    pub version: u32,
    pub purity: Purity,
    pub doc: &'static str,
    /// The paper or reference the kernel implements.
    pub cites: &'static str,
    pub inputs: Vec<PortSpec>,
    pub outputs: Vec<PortSpec>,
    /// Whether the op honours `--frames A..B` (the range enters its keys).
    pub uses_frame_range: bool,
    /// Item-parallel: output frame `i` depends only on frame `i` of each
    /// FrameSeq input (plus whole non-sequence inputs and params), so a farm
    /// can compute the output chunk by chunk ([`Op::seq_info`], [`Op::run_frames`]).
    pub item_parallel: bool,
    /// The op reads the names (`node.port`) of its input connections, e.g. to
    /// caption them ([`RunCtx::input_names`]); the names enter its keys.
    pub names_inputs: bool,
}

impl OpSpec {
    pub fn new(name: &'static str, doc: &'static str) -> OpSpec {
        OpSpec {
            name,
            version: 1,
            purity: Purity::Pure,
            doc,
            cites: "",
            inputs: vec![],
            outputs: vec![],
            uses_frame_range: false,
            item_parallel: false,
            names_inputs: false,
        }
    }
    pub fn version(mut self, v: u32) -> Self {
        self.version = v;
        self
    }
    pub fn purity(mut self, p: Purity) -> Self {
        self.purity = p;
        self
    }
    pub fn cites(mut self, c: &'static str) -> Self {
        self.cites = c;
        self
    }
    pub fn input(mut self, p: PortSpec) -> Self {
        self.inputs.push(p);
        self
    }
    pub fn output(mut self, p: PortSpec) -> Self {
        self.outputs.push(p);
        self
    }
    pub fn frame_range(mut self) -> Self {
        self.uses_frame_range = true;
        self
    }
    /// Declare that the op reads its input connections' names (they enter its keys).
    pub fn names_inputs(mut self) -> Self {
        self.names_inputs = true;
        self
    }
    /// Declare the op item-parallel (one FrameSeq output; implement
    /// [`Op::seq_info`] and [`Op::run_frames`]).
    pub fn item_parallel(mut self) -> Self {
        self.item_parallel = true;
        self
    }
}

/// Facts about a frame sequence known before its frames are computed: what a
/// farm dispatcher needs to cut a node into work items (one per chunk).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct SeqInfo {
    pub len: usize,
    pub chunk_frames: u32,
}

impl SeqInfo {
    /// Work items: one per chunk of `chunk_frames` frames.
    pub fn items(&self) -> usize {
        self.len.div_ceil(self.chunk_frames.max(1) as usize)
    }
    /// Frames of item `k`.
    pub fn item_frames(&self, k: usize) -> FrameRange {
        let c = self.chunk_frames as usize;
        FrameRange::clamped(k * c, (k + 1) * c, self.len)
    }
}

/// What an item-parallel op may consult to tell its output sequence before running.
pub struct ItemQuery<'a> {
    /// Per input port, per connection: the input sequence's facts when known
    /// (`None` for non-sequence inputs and sequences not known yet).
    pub inputs: &'a [Vec<Option<SeqInfo>>],
    /// `--frames A..B`, for ops with `uses_frame_range`.
    pub frames: Option<FrameRange>,
    pub limits: Limits,
}

impl ItemQuery<'_> {
    /// The first connection of port `i`, when known.
    pub fn input(&self, i: usize) -> Option<SeqInfo> {
        self.inputs
            .get(i)
            .and_then(|p| p.first().copied().flatten())
    }
}

/// Frames `from..to` of an item-parallel op's output, with the output's shape.
pub struct ItemFrames {
    pub shape: crate::value::SeqShape,
    pub frames: Vec<Image>,
}

/// A node failure. The engine adds the node id.
#[derive(Debug, Error)]
pub enum NodeError {
    #[error("input `{port}`: {message}")]
    Input { port: String, message: String },
    #[error("param `{param}`: {message}")]
    Param { param: String, message: String },
    #[error("frame {frame}: {message}")]
    Frame { frame: usize, message: String },
    #[error("{path}: {message}")]
    File { path: String, message: String },
    #[error("cancelled")]
    Cancelled,
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The params the run got are not the op's (a programming error of the caller).
    #[error(transparent)]
    Params(#[from] MissingParam),
    #[error("{0}")]
    Other(String),
}

impl NodeError {
    pub fn param(param: &str, message: impl std::fmt::Display) -> NodeError {
        NodeError::Param {
            param: param.to_string(),
            message: message.to_string(),
        }
    }
    pub fn input(port: &str, message: impl std::fmt::Display) -> NodeError {
        NodeError::Input {
            port: port.to_string(),
            message: message.to_string(),
        }
    }
    pub fn file(path: &std::path::Path, message: impl std::fmt::Display) -> NodeError {
        NodeError::File {
            path: path.display().to_string(),
            message: message.to_string(),
        }
    }
    pub fn other(m: impl Into<String>) -> NodeError {
        NodeError::Other(m.into())
    }
}

/// Limits on what nodes may generate or decode.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Limits {
    /// Largest image width or height accepted by decoders and generators.
    pub max_dimension: u32,
    /// Largest decoded image in bytes.
    pub max_image_bytes: u64,
    /// Most frames a generator or loader may produce.
    pub max_frames: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_dimension: 16384,
            max_image_bytes: 1 << 30,
            max_frames: 100_000,
        }
    }
}

impl Limits {
    /// Check a requested image size, naming the param.
    pub fn check_size(&self, param: &str, w: u64, h: u64, channels: u64) -> Result<(), NodeError> {
        if w == 0 || h == 0 {
            return Err(NodeError::param(param, format!("size {w}x{h} is empty")));
        }
        if w > self.max_dimension as u64 || h > self.max_dimension as u64 {
            return Err(NodeError::param(param, format!("size {w}x{h} exceeds the limit of {} pixels per side (raise it with --max-dimension)", self.max_dimension)));
        }
        if w * h * channels * 4 > self.max_image_bytes {
            return Err(NodeError::param(
                param,
                format!(
                    "size {w}x{h}x{channels} exceeds the image memory limit of {} bytes",
                    self.max_image_bytes
                ),
            ));
        }
        Ok(())
    }

    pub fn check_frames(&self, param: &str, n: usize) -> Result<(), NodeError> {
        if n > self.max_frames {
            return Err(NodeError::param(
                param,
                format!(
                    "{n} frames exceeds the limit of {} (raise it with --max-frames)",
                    self.max_frames
                ),
            ));
        }
        Ok(())
    }
}

/// What a running node may use: the store for out-of-core data, progress,
/// cancellation, the requested frame range and limits. Nothing global.
pub struct RunCtx<'a> {
    pub node: &'a str,
    pub op: &'a str,
    pub blobs: Arc<dyn Blobs>,
    pub cancel: &'a AtomicBool,
    pub progress: &'a (dyn Fn(u64, u64) + Sync),
    /// `--frames A..B`, for ops with `uses_frame_range`.
    pub frames: Option<FrameRange>,
    pub limits: Limits,
    /// Folder of the graph file (relative paths are already resolved).
    pub base_dir: PathBuf,
    /// Per input port, per connection: `node.port` of the source, for ops
    /// with `names_inputs` (empty otherwise).
    pub input_names: Vec<Vec<String>>,
    /// Content-keyed sub-results of this run; use [`RunCtx::memo`].
    pub memos: Memo,
}

impl RunCtx<'_> {
    /// Report progress: `done` of `total` work items.
    pub fn progress(&self, done: u64, total: u64) {
        (self.progress)(done, total)
    }

    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// Content-keyed sub-result cache for work items inside one node run (e.g.
    /// one registration per drawn exemplar frame). `scope` names the item
    /// kind, `key` is the caller's canonical bytes of everything the item
    /// depends on (the engine adds the op name and version). Returns the
    /// stored result, or runs `f` and stores its result atomically. Each call
    /// is reported as a run event ([`crate::Event::Memo`]: hit or computed,
    /// scope, item key) and counted in the node's report.
    ///
    /// Results are stored as JSON (exact for every finite float); a result
    /// that does not read back (NaN, infinities) is returned but not stored.
    /// Safe to call from many threads at once (e.g. inside `par_iter`).
    pub fn memo<T: serde::Serialize + serde::de::DeserializeOwned>(
        &self,
        scope: &str,
        key: &[u8],
        f: impl FnOnce() -> Result<T, NodeError>,
    ) -> Result<T, NodeError> {
        self.memos.run(scope, key, f)
    }

    /// `Err(Cancelled)` once Ctrl-C was pressed; call between work items.
    pub fn check_cancel(&self) -> Result<(), NodeError> {
        if self.cancelled() {
            Err(NodeError::Cancelled)
        } else {
            Ok(())
        }
    }
}

/// Input values in port order; variadic ports hold several.
pub struct Inputs<'a> {
    pub ports: &'a [PortSpec],
    pub values: Vec<Vec<Value>>,
}

impl Inputs<'_> {
    fn name(&self, i: usize) -> &'static str {
        self.ports.get(i).map_or("?", |p| p.name)
    }

    pub fn get(&self, i: usize) -> Option<&Value> {
        self.values.get(i).and_then(|v| v.first())
    }

    pub fn many(&self, i: usize) -> &[Value] {
        self.values.get(i).map_or(&[], |v| v.as_slice())
    }

    fn req(&self, i: usize) -> Result<&Value, NodeError> {
        self.get(i)
            .ok_or_else(|| NodeError::input(self.name(i), "not connected"))
    }

    fn wrong(&self, i: usize, v: &Value, want: ValueType) -> NodeError {
        NodeError::input(
            self.name(i),
            format!("found {}, expected {want}", v.value_type()),
        )
    }

    pub fn image(&self, i: usize) -> Result<&Arc<Image>, NodeError> {
        match self.req(i)? {
            Value::Image(x) => Ok(x),
            v => Err(self.wrong(i, v, ValueType::IMAGE)),
        }
    }

    pub fn frames(&self, i: usize) -> Result<&Arc<FrameSeq>, NodeError> {
        match self.req(i)? {
            Value::Frames(x) => Ok(x),
            v => Err(self.wrong(i, v, ValueType::FRAMES)),
        }
    }

    pub fn mesh(&self, i: usize) -> Result<&Arc<Mesh>, NodeError> {
        match self.req(i)? {
            Value::Mesh(x) => Ok(x),
            v => Err(self.wrong(i, v, ValueType::MESH)),
        }
    }

    pub fn scalar(&self, i: usize) -> Result<f64, NodeError> {
        match self.req(i)? {
            Value::Scalar(x) => Ok(*x),
            v => Err(self.wrong(i, v, ValueType::SCALAR)),
        }
    }

    pub fn custom<T: 'static>(&self, i: usize, ty: ValueType) -> Result<&T, NodeError> {
        let v = self.req(i)?;
        v.custom::<T>().ok_or_else(|| self.wrong(i, v, ty))
    }

    /// All images of a variadic port.
    pub fn images(&self, i: usize) -> Result<Vec<&Arc<Image>>, NodeError> {
        self.many(i)
            .iter()
            .map(|v| match v {
                Value::Image(x) => Ok(x),
                v => Err(self.wrong(i, v, ValueType::IMAGE)),
            })
            .collect()
    }
}

/// A typed node. Keep `run` thin: convert values, call a kernel, wrap results.
pub trait Op: Send + Sync + 'static {
    type Params: Params;
    fn spec(&self) -> OpSpec;
    fn run(&self, ctx: &RunCtx, p: &Self::Params, inputs: &Inputs)
        -> Result<Vec<Value>, NodeError>;

    /// Item-parallel ops: the output sequence's length and chunking, known from
    /// params and input facts without computing anything; `None` when it cannot
    /// be known in advance (a farm then runs the node as one work item).
    fn seq_info(&self, _p: &Self::Params, _q: &ItemQuery) -> Option<SeqInfo> {
        None
    }

    /// Item-parallel ops: output frames `from..to` (one chunk), identical to
    /// those frames of [`Op::run`]'s output, with the output shape. Sequence
    /// inputs may hold only the chunks covering `from..to`.
    fn run_frames(
        &self,
        _ctx: &RunCtx,
        _p: &Self::Params,
        _inputs: &Inputs,
        _from: usize,
        _to: usize,
    ) -> Result<ItemFrames, NodeError> {
        Err(NodeError::other("this op is not item-parallel"))
    }
}

/// The object-safe form of [`Op`] held by the registry.
pub trait DynOp: Send + Sync {
    fn spec(&self) -> &OpSpec;
    fn params(&self) -> &[ParamSpec];
    /// Convert a validated map into the op's typed params, once (at validation).
    fn typed_params(&self, map: ParamMap) -> Result<NodeParams, MissingParam>;
    fn run(
        &self,
        ctx: &RunCtx,
        params: &NodeParams,
        inputs: &Inputs,
    ) -> Result<Vec<Value>, NodeError>;
    /// See [`Op::seq_info`].
    fn seq_info(&self, params: &NodeParams, q: &ItemQuery) -> Option<SeqInfo>;
    /// See [`Op::run_frames`].
    fn run_frames(
        &self,
        ctx: &RunCtx,
        params: &NodeParams,
        inputs: &Inputs,
        from: usize,
        to: usize,
    ) -> Result<ItemFrames, NodeError>;
}

pub(crate) struct OpEntry<O: Op> {
    pub op: O,
    pub spec: OpSpec,
    pub params: Vec<ParamSpec>,
}

impl<O: Op> DynOp for OpEntry<O> {
    fn spec(&self) -> &OpSpec {
        &self.spec
    }
    fn params(&self) -> &[ParamSpec] {
        &self.params
    }
    fn typed_params(&self, map: ParamMap) -> Result<NodeParams, MissingParam> {
        NodeParams::new::<O::Params>(map)
    }
    fn run(
        &self,
        ctx: &RunCtx,
        params: &NodeParams,
        inputs: &Inputs,
    ) -> Result<Vec<Value>, NodeError> {
        let out = self.op.run(ctx, typed::<O>(params)?, inputs)?;
        if out.len() != self.spec.outputs.len() {
            return Err(NodeError::other(format!(
                "op returned {} outputs, its spec declares {}",
                out.len(),
                self.spec.outputs.len()
            )));
        }
        for (v, port) in out.iter().zip(&self.spec.outputs) {
            if !port.ty.accepts(v.value_type()) {
                return Err(NodeError::other(format!(
                    "output `{}`: produced {}, declared {}",
                    port.name,
                    v.value_type(),
                    port.ty
                )));
            }
        }
        Ok(out)
    }
    fn seq_info(&self, params: &NodeParams, q: &ItemQuery) -> Option<SeqInfo> {
        if !self.spec.item_parallel {
            return None;
        }
        let p = typed::<O>(params).ok()?;
        self.op.seq_info(p, q).filter(|s| s.chunk_frames > 0)
    }
    fn run_frames(
        &self,
        ctx: &RunCtx,
        params: &NodeParams,
        inputs: &Inputs,
        from: usize,
        to: usize,
    ) -> Result<ItemFrames, NodeError> {
        let out = self
            .op
            .run_frames(ctx, typed::<O>(params)?, inputs, from, to)?;
        if out.frames.len() != to - from {
            return Err(NodeError::other(format!(
                "op computed {} frames for frames {from}..{to}",
                out.frames.len()
            )));
        }
        Ok(out)
    }
}

/// The typed params of `O` held by validated params.
fn typed<O: Op>(params: &NodeParams) -> Result<&O::Params, MissingParam> {
    // Validation builds the struct of the node's own op; a map of another op's
    // params lacks some field, and that field is named.
    params.typed::<O::Params>().ok_or_else(|| {
        let missing = O::Params::schema()
            .iter()
            .find(|s| !params.contains_key(s.name))
            .map_or("?", |s| s.name);
        MissingParam(missing)
    })
}
