//! The `Warp` value: what a registration found and `warp.apply` applies, a map from a
//! source image into a target frame of `width × height` pixels.

use std::any::Any;
use std::sync::Arc;

use inkgraph_graph::value::{CustomValue, DecodeError, Reader, Writer};
use inkgraph_graph::{custom_port, ValueType};
use inkgraph_register::quadratic::Quadratic;
use inkgraph_register::warp::{Field, TriMesh};

/// Port type of [`Warp`].
pub const WARP: ValueType = ValueType("Warp");

custom_port!(Warp = WARP);

/// One layer's mesh: rest vertices in the source, the same vertices deformed in the
/// target, and triangles (an ARAP lattice: two per square).
#[derive(Debug, Clone, PartialEq)]
pub struct MeshLayer {
    pub rest: Vec<[f64; 2]>,
    pub deformed: Vec<[f64; 2]>,
    pub triangles: Vec<[u32; 3]>,
}

impl MeshLayer {
    /// The rest mesh (source positions and the triangles).
    pub fn rest_mesh(&self) -> TriMesh {
        TriMesh {
            positions: self.rest.clone(),
            triangles: self.triangles.clone(),
        }
    }
}

/// How a warp maps the source into the target frame.
#[derive(Debug, Clone, PartialEq)]
pub enum WarpKind {
    /// Piecewise-affine meshes, one per layer, back to front (later layers cover earlier
    /// ones where they overlap in the target).
    Meshes(Vec<MeshLayer>),
    /// One quadratic deformation `D` (source → target; applied through its Newton inverse).
    Quadratic(Quadratic),
    /// A dense field on the target grid: target pixel `x` reads the source at `x + d(x)`.
    Field(Field),
}

/// A registration's result: a map from a source image into a `width × height` target.
#[derive(Debug, Clone, PartialEq)]
pub struct Warp {
    pub width: usize,
    pub height: usize,
    pub kind: WarpKind,
}

impl Warp {
    /// What the warp is, in a word (for errors).
    pub fn kind_name(&self) -> &'static str {
        match self.kind {
            WarpKind::Meshes(_) => "mesh",
            WarpKind::Quadratic(_) => "quadratic",
            WarpKind::Field(_) => "field",
        }
    }
}

fn points(w: &mut Writer, ps: &[[f64; 2]]) {
    w.u64(ps.len() as u64);
    ps.iter().flatten().for_each(|&x| w.f64(x));
}

fn read_points(r: &mut Reader<'_>) -> Result<Vec<[f64; 2]>, DecodeError> {
    let n = r.len(16)?;
    (0..n).map(|_| Ok([r.f64()?, r.f64()?])).collect()
}

impl CustomValue for Warp {
    fn type_name(&self) -> &'static str {
        WARP.0
    }
    fn encode(&self, w: &mut Writer) {
        w.u64(self.width as u64);
        w.u64(self.height as u64);
        match &self.kind {
            WarpKind::Meshes(layers) => {
                w.u8(0);
                w.u64(layers.len() as u64);
                for l in layers {
                    points(w, &l.rest);
                    points(w, &l.deformed);
                    w.u32s(&l.triangles.iter().flatten().copied().collect::<Vec<_>>());
                }
            }
            WarpKind::Quadratic(q) => {
                w.u8(1);
                q.d.iter().flatten().for_each(|&x| w.f64(x));
            }
            WarpKind::Field(f) => {
                w.u8(2);
                w.f32s(&f.data.iter().flatten().copied().collect::<Vec<_>>());
            }
        }
    }
    fn byte_size(&self) -> usize {
        match &self.kind {
            WarpKind::Meshes(l) => l
                .iter()
                .map(|l| 32 * l.rest.len() + 12 * l.triangles.len())
                .sum(),
            WarpKind::Quadratic(_) => 96,
            WarpKind::Field(f) => 8 * f.data.len(),
        }
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// Decodes a [`Warp`]; malformed bytes (lengths that do not match, indices out of range)
/// are errors.
pub fn decode_warp(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    let bad = |m: &str| DecodeError::Invalid(format!("warp: {m}"));
    let width = usize::try_from(r.u64()?).map_err(|_| bad("width"))?;
    let height = usize::try_from(r.u64()?).map_err(|_| bad("height"))?;
    let kind = match r.u8()? {
        0 => {
            let n = r.len(24)?;
            let mut layers = Vec::with_capacity(n);
            for _ in 0..n {
                let rest = read_points(r)?;
                let deformed = read_points(r)?;
                let t = r.u32s()?;
                if deformed.len() != rest.len() || t.len() % 3 != 0 {
                    return Err(bad("mesh arrays do not match"));
                }
                if t.iter().any(|&i| i as usize >= rest.len()) {
                    return Err(bad("triangle index out of range"));
                }
                let triangles = t.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
                layers.push(MeshLayer {
                    rest,
                    deformed,
                    triangles,
                });
            }
            WarpKind::Meshes(layers)
        }
        1 => {
            let mut d = [[0.0; 6]; 2];
            for v in d.iter_mut().flatten() {
                *v = r.f64()?;
            }
            WarpKind::Quadratic(Quadratic { d })
        }
        2 => {
            let v = r.f32s()?;
            if width.checked_mul(height).and_then(|n| n.checked_mul(2)) != Some(v.len()) {
                return Err(bad("field length does not match its size"));
            }
            WarpKind::Field(Field {
                width,
                height,
                data: v.chunks_exact(2).map(|c| [c[0], c[1]]).collect(),
            })
        }
        k => return Err(bad(&format!("unknown kind {k}"))),
    };
    Ok(Arc::new(Warp {
        width,
        height,
        kind,
    }))
}
