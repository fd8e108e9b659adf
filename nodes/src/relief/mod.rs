//! High-relief reconstruction (Dvorožňák et al., Expressive 2018) as nodes over
//! the `inkgraph-relief` kernels: drawings (generated, or part masks plus a RON
//! annotation) to a seamless relief mesh, previews and exports.
//!
//! Staged nodes, one per stage of the paper so each can be cached and swapped:
//! `relief.mesh` → `relief.constraints`, `relief.operators` → `relief.inflate` →
//! one solver (`relief.shift_qp`, `relief.nonlinear`, `relief.baseline`; same
//! ports) → `relief.render`, `relief.gltf`, `relief.export_obj`, `relief.metrics`.
//! `relief.reconstruct` runs the whole pipeline in one node. Intermediate values
//! are in [`values`].

use std::any::Any;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use inkgraph_graph::export::write_png;
use inkgraph_graph::params::FilePath;
use inkgraph_graph::plan::expand_files;
use inkgraph_graph::value::{CustomValue, DecodeError, Reader, Writer};
use inkgraph_graph::{
    choice, custom_port, node, Image, NodeError, Registry, RunCtx, Value, ValueType,
};
use inkgraph_relief as rl;

mod coarse;
mod output;
mod solvers;
mod stages;
#[cfg(test)]
mod tests;
pub mod values;

const CITE: &str = "Dvorožňák, Nejad, Jamriška, Jacobson, Kavan, Sýkora: Seamless Reconstruction of Part-Based High-Relief Models from Hand-Drawn Images, Expressive 2018";

/// Port type of [`Parts`].
pub const PARTS: ValueType = ValueType("ReliefParts");
/// Port type of [`Relief`].
pub const RELIEF: ValueType = ValueType("Relief");

custom_port!(Parts = PARTS);
custom_port!(Relief = RELIEF);

/// A drawing's parts (one completed mask each) and its annotation.
#[derive(Debug, Clone)]
pub struct Parts {
    pub parts: Vec<rl::PartMask>,
    pub annotation: rl::Annotation,
}

impl CustomValue for Parts {
    fn type_name(&self) -> &'static str {
        PARTS.0
    }
    fn encode(&self, w: &mut Writer) {
        w.str(&self.annotation.to_ron());
        w.u64(self.parts.len() as u64);
        for p in &self.parts {
            w.str(&p.name);
            w.u64(p.width as u64);
            w.u64(p.height as u64);
            w.bytes(&p.data.iter().map(|&b| b as u8).collect::<Vec<_>>());
        }
    }
    fn byte_size(&self) -> usize {
        self.parts.iter().map(|p| p.data.len()).sum()
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

fn decode_parts(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    let annotation =
        rl::Annotation::from_ron(&r.str()?).map_err(|e| DecodeError::Invalid(e.to_string()))?;
    let n = r.len(24)?;
    let mut parts = Vec::with_capacity(n);
    for _ in 0..n {
        let name = r.str()?;
        let (w, h) = (r.u64()? as usize, r.u64()? as usize);
        let data = r.bytes()?.iter().map(|&b| b != 0).collect();
        parts.push(
            rl::PartMask::new(&name, w, h, data)
                .map_err(|e| DecodeError::Invalid(e.to_string()))?,
        );
    }
    Ok(Arc::new(Parts { parts, annotation }))
}

/// A reconstructed relief mesh with its seams and per-triangle parts.
#[derive(Debug, Clone)]
pub struct Relief {
    pub mesh: rl::ReliefMesh,
}

impl CustomValue for Relief {
    fn type_name(&self) -> &'static str {
        RELIEF.0
    }
    fn encode(&self, w: &mut Writer) {
        let m = &self.mesh;
        w.u64(m.positions.len() as u64);
        m.positions.iter().flatten().for_each(|&x| w.f64(x));
        m.uvs.iter().flatten().for_each(|&x| w.f64(x));
        w.u64(m.triangles.len() as u64);
        m.triangles.iter().flatten().for_each(|&i| w.u32(i as u32));
        m.tri_part.iter().for_each(|&i| w.u32(i as u32));
        w.u64(m.seam_edges.len() as u64);
        m.seam_edges.iter().flatten().for_each(|&i| w.u32(i as u32));
    }
    fn byte_size(&self) -> usize {
        self.mesh.positions.len() * 40 + self.mesh.triangles.len() * 16
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

fn decode_relief(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    let nv = r.len(40)?;
    let positions = (0..nv)
        .map(|_| Ok([r.f64()?, r.f64()?, r.f64()?]))
        .collect::<Result<Vec<_>, DecodeError>>()?;
    let uvs = (0..nv)
        .map(|_| Ok([r.f64()?, r.f64()?]))
        .collect::<Result<Vec<_>, DecodeError>>()?;
    let nt = r.len(16)?;
    let idx = |r: &mut Reader<'_>| -> Result<usize, DecodeError> {
        let i = r.u32()? as usize;
        if i >= nv {
            return Err(DecodeError::Invalid(
                "relief vertex index out of range".into(),
            ));
        }
        Ok(i)
    };
    let triangles = (0..nt)
        .map(|_| Ok([idx(r)?, idx(r)?, idx(r)?]))
        .collect::<Result<Vec<_>, DecodeError>>()?;
    let tri_part = (0..nt)
        .map(|_| Ok(r.u32()? as usize))
        .collect::<Result<Vec<_>, DecodeError>>()?;
    let ns = r.len(8)?;
    let seam_edges = (0..ns)
        .map(|_| Ok([idx(r)?, idx(r)?]))
        .collect::<Result<Vec<_>, DecodeError>>()?;
    Ok(Arc::new(Relief {
        mesh: rl::ReliefMesh {
            positions,
            uvs,
            triangles,
            tri_part,
            seam_edges,
        },
    }))
}

fn export_relief(v: &Value, dir: &Path, name: &str) -> std::io::Result<Vec<PathBuf>> {
    let r = v.custom::<Relief>().expect("relief value");
    let obj = dir.join(format!("{name}.obj"));
    std::fs::write(&obj, rl::export::to_obj(&r.mesh))?;
    let gltf = dir.join(format!("{name}.gltf"));
    std::fs::write(&gltf, rl::export::to_gltf(&r.mesh, None))?;
    let prev = dir.join(format!("{name}_preview.png"));
    write_png(&preview(&r.mesh, 512, None), &prev).map_err(std::io::Error::other)?;
    Ok(vec![obj, gltf, prev])
}

fn rgb_image(img: &inkgraph_raster::Raster) -> Image {
    crate::convert::image_u8_from_raster(img)
}

/// Front and side views side by side.
fn preview(m: &rl::ReliefMesh, size: usize, tex: Option<&inkgraph_raster::Raster>) -> Image {
    let light = [-0.4, 0.5, 0.8];
    let f = rl::render::render(m, rl::render::View::Front, light, size, tex);
    let s = rl::render::render(m, rl::render::View::Side, light, size, None);
    let cells = [rgb_image(&f), rgb_image(&s)];
    crate::basic::sheet::grid(&cells, 2, 4)
}

/// Kernel errors name the part, merge line or constraint; a bad parameter becomes
/// a param error under the node's name for it.
fn rl_err(e: rl::ReliefError) -> NodeError {
    match e {
        rl::ReliefError::BadParam { name, reason } => {
            let name = match name.as_str() {
                "min_angle_deg" => "min_angle",
                n => n,
            };
            NodeError::param(name, reason)
        }
        e => NodeError::other(e.to_string()),
    }
}

choice! {
    /// The generated drawings.
    pub enum DrawingKind {
        /// Stacked parts.
        Snowman = "snowman",
        /// Ears inflated in reverse (d = −1).
        Bunny = "bunny",
        /// Fins merging into the body.
        Fish = "fish",
    }
}

node! {
    /// A procedurally generated multi-part drawing (completed part masks plus depth
    /// order and merge lines).
    pub mod drawing = "relief.drawing", cites CITE;
    params {
        /// "snowman" (stacked parts), "bunny" (ears inflated in reverse, d = −1) or "fish" (fins merging into the body).
        drawing: DrawingKind = DrawingKind::Snowman;
        /// Scale of the drawing (1: about 200 px).
        scale: f64 = 1.0, min = 0.1, max = 20.0;
    }
    inputs {}
    outputs {
        /// Part masks and annotation.
        parts: Parts,
        /// The parts as a colour image (later parts drawn on top), usable as a texture.
        labels: Image,
    }
    run(_ctx, p, _inp) {
        let d = match p.drawing {
            DrawingKind::Bunny => rl::synth::bunny(p.scale),
            DrawingKind::Fish => rl::synth::fish(p.scale),
            DrawingKind::Snowman => rl::synth::snowman(p.scale),
        };
        let labels = label_image(&d.parts, &d.annotation);
        Ok(Outputs { parts: Parts { parts: d.parts, annotation: d.annotation }, labels })
    }
}

/// Parts painted back to front in distinct colours.
fn label_image(parts: &[rl::PartMask], ann: &rl::Annotation) -> Image {
    let (w, h) = (parts[0].width, parts[0].height);
    let mut out = vec![0.95f32; w * h * 3];
    let mut order: Vec<usize> = (0..parts.len()).collect();
    order.sort_by_key(|&i| {
        ann.order
            .iter()
            .position(|n| *n == parts[i].name)
            .unwrap_or(0)
    });
    for &i in &order {
        let c = inkgraph_synth::label_color(i as u32 + 1);
        for (k, &b) in parts[i].data.iter().enumerate() {
            if b {
                out[k * 3..k * 3 + 3].copy_from_slice(&[
                    0.35 + 0.6 * c[0],
                    0.35 + 0.6 * c[1],
                    0.35 + 0.6 * c[2],
                ]);
            }
        }
    }
    Image::from_f32(w as u32, h as u32, 3, out)
}

node! {
    /// Load a drawing's part masks (one image per part, occluded areas completed;
    /// file stem = part name) and its RON annotation.
    pub mod load_parts = "relief.load_parts", cites CITE;
    params {
        /// The RON annotation (depth order/relations, merge lines, per-part c, d, α).
        annotation: FilePath;
        /// Glob of part masks; each file's stem is the part name (e.g. "parts/*.png"). Files whose stem the annotation does not name (a texture, say) are skipped. Pixels brighter than half (and opaque) are inside.
        masks: FilePath;
    }
    inputs {}
    outputs {
        /// Part masks and annotation.
        parts: Parts,
        /// The parts as a colour image.
        labels: Image,
    }
    run(ctx, p, _inp) {
        let parts = load_parts_run(ctx, p)?;
        let labels = label_image(&parts.parts, &parts.annotation);
        Ok(Outputs { parts, labels })
    }
}

fn load_parts_run(ctx: &RunCtx, p: &load_parts::Params) -> Result<Parts, NodeError> {
    let text = std::fs::read_to_string(p.annotation.as_path())
        .map_err(|e| NodeError::file(p.annotation.as_path(), e.to_string()))?;
    let annotation = rl::Annotation::from_ron(&text)
        .map_err(|e| NodeError::file(p.annotation.as_path(), e.to_string()))?;
    let mut named: Vec<&str> = annotation.order.iter().map(String::as_str).collect();
    named.extend(
        annotation
            .merges
            .iter()
            .flat_map(|m| [m.top.as_str(), m.bottom.as_str()]),
    );
    named.extend(
        annotation
            .relations
            .iter()
            .flat_map(|r| [r.a.as_str(), r.b.as_str()]),
    );
    named.extend(annotation.parts.iter().map(|q| q.name.as_str()));
    let mut parts = Vec::new();
    for f in expand_files(p.masks.as_path()).map_err(|m| NodeError::param("masks", m))? {
        let stem = f
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        if !named.is_empty() && !named.contains(&stem.as_str()) {
            continue;
        }
        let img = crate::io::image_file::read_image(&f, &ctx.limits)?;
        let name = f
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        let c = img.channels as usize;
        let v = img.to_f32();
        let data = v
            .chunks_exact(c)
            .map(|px| {
                if c == 2 || c == 4 {
                    px[c - 1] > 0.5 && px[0] > 0.5
                } else {
                    px[0] > 0.5
                }
            })
            .collect();
        parts.push(
            rl::PartMask::new(&name, img.width as usize, img.height as usize, data)
                .map_err(|e| NodeError::file(&f, e.to_string()))?,
        );
    }
    rl::validate_inputs(&parts, &annotation)
        .map_err(|e| NodeError::file(p.annotation.as_path(), e.to_string()))?;
    Ok(Parts { parts, annotation })
}

pub fn register(reg: &mut Registry) {
    reg.register_type(
        PARTS.0,
        "A drawing's completed part masks with its depth/merge annotation (Dvorožňák et al. 2018).",
        decode_parts,
        None,
    );
    reg.register_type(RELIEF.0, "A seamless relief mesh with UVs, part per triangle and seam edges (Dvorožňák et al. 2018).", decode_relief, Some(export_relief));
    reg.register_type(
        values::MESHES.0,
        "Part meshes of a drawing on one shared planar graph (C=, C≤, C≥ correspond by vertex id), with the annotation and image size.",
        values::decode_meshes,
        None,
    );
    reg.register_type(
        values::OPERATORS.0,
        "Per-part cotangent Laplacians, lumped masses and boundary lengths, with the Laplacians and masses re-connected along merge lines.",
        values::decode_ops,
        None,
    );
    reg.register_type(
        values::CONSTRAINTS.0,
        "The correspondence sets C=, C≤, C≥ (welding map and inequality rows) and the per-vertex Robin α.",
        values::decode_cons,
        None,
    );
    reg.register_type(
        values::INFLATION.0,
        "Per-part inflation heights f = d·sqrt(f̃) and the boundary condition used.",
        values::decode_inflation,
        None,
    );
    reg.register_type(
        values::SOLUTION.0,
        "Welded relief heights of a solver (QP, non-linear or Ink-and-Ray baseline) with its figures.",
        values::decode_solution,
        None,
    );
    reg.register(drawing::Node)
        .register(load_parts::Node)
        .register(stages::mesh::Node)
        .register(stages::constraints::Node)
        .register(stages::operators::Node)
        .register(stages::inflate::Node)
        .register(solvers::shift_qp::Node)
        .register(solvers::nonlinear::Node)
        .register(solvers::baseline::Node)
        .register(output::render::Node)
        .register(output::gltf::Node)
        .register(output::export_obj::Node)
        .register(output::metrics::Node)
        .register(coarse::reconstruct::Node);
}
