//! The op registry: built by the caller and passed in (no global state).

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::Serialize;

use crate::doc::diag::nearest;
use crate::node::{DynOp, Op, OpEntry, OpSpec};
use crate::params::{ParamSpec, Params};
use crate::value::{Codecs, CustomDecoder, Value};

/// Writes a custom value to files under an output folder.
pub type CustomExporter =
    fn(&Value, &std::path::Path, &str) -> std::io::Result<Vec<std::path::PathBuf>>;

/// Preview pictures of a custom value for the run report: `(name suffix, image)`
/// pairs, e.g. a few layers of a layer stack or a render of a mesh.
pub type CustomPreview = fn(&Value) -> Vec<(String, crate::value::Image)>;

/// Known ops and custom value types.
#[derive(Default, Clone)]
pub struct Registry {
    ops: BTreeMap<&'static str, Arc<dyn DynOp>>,
    pub codecs: Codecs,
    exporters: BTreeMap<&'static str, CustomExporter>,
    previews: BTreeMap<&'static str, CustomPreview>,
    type_docs: BTreeMap<&'static str, &'static str>,
}

/// An op's full schema, as printed by `inkgraph nodes describe`.
#[derive(Debug, Serialize)]
pub struct OpSchema<'a> {
    #[serde(flatten)]
    pub spec: &'a OpSpec,
    pub params: &'a [ParamSpec],
}

impl Registry {
    pub fn new() -> Registry {
        Registry::default()
    }

    /// Add an op. Panics on a duplicate name (a programming error in setup).
    pub fn register<O: Op>(&mut self, op: O) -> &mut Self {
        let spec = op.spec();
        let params = O::Params::schema();
        let name = spec.name;
        let entry = OpEntry { op, spec, params };
        assert!(
            self.ops.insert(name, Arc::new(entry)).is_none(),
            "op `{name}` registered twice"
        );
        self
    }

    /// Add a custom value type with its decoder and optional exporter.
    pub fn register_type(
        &mut self,
        name: &'static str,
        doc: &'static str,
        decode: CustomDecoder,
        export: Option<CustomExporter>,
    ) -> &mut Self {
        self.codecs.custom.insert(name, decode);
        self.type_docs.insert(name, doc);
        if let Some(e) = export {
            self.exporters.insert(name, e);
        }
        self
    }

    /// Add the report's preview of a custom value type (registered or not yet).
    pub fn register_preview(&mut self, name: &'static str, preview: CustomPreview) -> &mut Self {
        self.previews.insert(name, preview);
        self
    }

    pub fn get(&self, name: &str) -> Option<&Arc<dyn DynOp>> {
        self.ops.get(name)
    }

    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.ops.keys().copied()
    }

    pub fn ops(&self) -> impl Iterator<Item = &Arc<dyn DynOp>> {
        self.ops.values()
    }

    /// The registered op nearest to an unknown name.
    pub fn suggest(&self, name: &str) -> Option<&'static str> {
        nearest(name, self.ops.keys().copied())
    }

    pub fn schema(&self, name: &str) -> Option<OpSchema<'_>> {
        self.ops.get(name).map(|o| OpSchema {
            spec: o.spec(),
            params: o.params(),
        })
    }

    pub fn exporter(&self, ty: &str) -> Option<CustomExporter> {
        self.exporters.get(ty).copied()
    }

    pub fn preview(&self, ty: &str) -> Option<CustomPreview> {
        self.previews.get(ty).copied()
    }

    pub fn type_docs(&self) -> &BTreeMap<&'static str, &'static str> {
        &self.type_docs
    }
}
