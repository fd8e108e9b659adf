//! Intermediate values of the staged relief pipeline (Dvorožňák et al. 2018) and
//! their canonical encodings.
//!
//! Each encoding starts with a format version byte ([`FORMAT`]); decoders refuse
//! other versions and check every length and index, so a hostile or stale cache
//! entry is a decode error, never a panic. Floats are stored by bit pattern and
//! every vector in its kernel order, so equal values give equal bytes and a value
//! read back from the cache is bit-identical to the one computed.

use std::any::Any;
use std::sync::Arc;

use inkgraph_graph::params::Choice;
use inkgraph_graph::value::{CustomValue, DecodeError, Reader, Writer};
use inkgraph_graph::ValueType;
use inkgraph_relief as rl;
use rl::constraints::{Constraints, Inequality};
use rl::mesh::{DrawingMesh, PartMesh};
use rl::operators::{MassKind, Operators};
use rl::sparse::Csc;

/// Format version of every encoding in this module.
pub const FORMAT: u8 = 2;

/// Port type of [`Meshes`].
pub const MESHES: ValueType = ValueType("ReliefMeshes");
/// Port type of [`Ops`].
pub const OPERATORS: ValueType = ValueType("ReliefOperators");
/// Port type of [`Cons`].
pub const CONSTRAINTS: ValueType = ValueType("ReliefConstraints");
/// Port type of [`Inflation`].
pub const INFLATION: ValueType = ValueType("ReliefInflation");
/// Port type of [`Solution`].
pub const SOLUTION: ValueType = ValueType("ReliefSolution");

inkgraph_graph::custom_port!(Meshes = MESHES);
inkgraph_graph::custom_port!(Ops = OPERATORS);
inkgraph_graph::custom_port!(Cons = CONSTRAINTS);
inkgraph_graph::custom_port!(Inflation = INFLATION);
inkgraph_graph::custom_port!(Solution = SOLUTION);

/// The part meshes of a drawing (shared PSLG, so C=, C≤, C≥ correspond by vertex
/// id) with the annotation and image size the later stages need.
#[derive(Debug, Clone, PartialEq)]
pub struct Meshes {
    pub mesh: DrawingMesh,
    pub annotation: rl::Annotation,
    pub width: usize,
    pub height: usize,
}

impl Meshes {
    pub fn names(&self) -> Vec<String> {
        self.mesh.parts.iter().map(|p| p.name.clone()).collect()
    }
    /// Merge lines as (top, bottom) part indices.
    pub fn merges(&self) -> Vec<(usize, usize)> {
        let names = self.names();
        let idx = |n: &str| names.iter().position(|m| m == n).unwrap_or(0);
        self.annotation
            .merges
            .iter()
            .map(|m| (idx(&m.top), idx(&m.bottom)))
            .collect()
    }
    /// Per-part c and d from the annotation.
    pub fn c_d(&self) -> (Vec<f64>, Vec<f64>) {
        let names = self.names();
        (
            names.iter().map(|n| self.annotation.params(n).c).collect(),
            names.iter().map(|n| self.annotation.params(n).d).collect(),
        )
    }
}

/// Per-part operators plus the re-connected Laplacians and kept masses.
#[derive(Debug, Clone, PartialEq)]
pub struct Ops {
    pub mass: MassKind,
    pub ops: Vec<Operators>,
    /// Each part's Laplacian over its triangles kept in the re-connected mesh.
    pub reconnected: Vec<Csc>,
    /// Each part's lumped mass over its kept triangles.
    pub kept_mass: Vec<Vec<f64>>,
}

/// The correspondence sets C=, C≤, C≥ and the Robin α.
#[derive(Debug, Clone, PartialEq)]
pub struct Cons {
    pub cons: Constraints,
}

inkgraph_graph::choice! {
    /// The inflation's boundary condition.
    pub enum Boundary {
        /// α f̃ + (1−α) ∂f̃/∂n = 0 with the α of the constraints (the paper).
        Robin = "robin",
        /// f̃ = 0 on every outline (α = 1, as Ink-and-Ray inflates each part alone).
        Dirichlet = "dirichlet",
    }
}

/// Per-part inflation f = d·sqrt(f̃) and the boundary condition used.
#[derive(Debug, Clone, PartialEq)]
pub struct Inflation {
    pub boundary: Boundary,
    pub f: Vec<Vec<f64>>,
}

/// Welded heights of a solver and its figures (a JSON object, keys sorted).
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// "qp", "nonlinear" or "inkandray".
    pub method: String,
    pub h: Vec<f64>,
    pub stats: serde_json::Value,
}

fn bad(what: &str) -> DecodeError {
    DecodeError::Invalid(what.to_string())
}

fn version(r: &mut Reader<'_>, ty: &str) -> Result<(), DecodeError> {
    match r.u8()? {
        FORMAT => Ok(()),
        v => Err(DecodeError::Invalid(format!(
            "{ty} format version {v} (this build reads {FORMAT})"
        ))),
    }
}

fn w_f64s(w: &mut Writer, v: &[f64]) {
    w.u64(v.len() as u64);
    v.iter().for_each(|&x| w.f64(x));
}
fn r_f64s(r: &mut Reader<'_>) -> Result<Vec<f64>, DecodeError> {
    let n = r.len(8)?;
    (0..n).map(|_| r.f64()).collect()
}
fn w_idx(w: &mut Writer, v: &[usize]) {
    w.u64(v.len() as u64);
    v.iter().for_each(|&x| w.u64(x as u64));
}
/// Indices, each below `bound`.
fn r_idx(r: &mut Reader<'_>, bound: usize) -> Result<Vec<usize>, DecodeError> {
    let n = r.len(8)?;
    (0..n).map(|_| r_one(r, bound)).collect()
}
fn r_one(r: &mut Reader<'_>, bound: usize) -> Result<usize, DecodeError> {
    let i = r.u64()?;
    if i >= bound as u64 {
        return Err(bad("index out of range"));
    }
    Ok(i as usize)
}
fn w_pts(w: &mut Writer, v: &[[f64; 2]]) {
    w.u64(v.len() as u64);
    v.iter().flatten().for_each(|&x| w.f64(x));
}
fn r_pts(r: &mut Reader<'_>) -> Result<Vec<[f64; 2]>, DecodeError> {
    let n = r.len(16)?;
    (0..n).map(|_| Ok([r.f64()?, r.f64()?])).collect()
}
fn w_pairs(w: &mut Writer, v: &[(usize, usize)]) {
    w.u64(v.len() as u64);
    for &(a, b) in v {
        w.u64(a as u64);
        w.u64(b as u64);
    }
}
fn r_pairs(r: &mut Reader<'_>, bound: usize) -> Result<Vec<(usize, usize)>, DecodeError> {
    let n = r.len(16)?;
    (0..n)
        .map(|_| Ok((r_one(r, bound)?, r_one(r, bound)?)))
        .collect()
}

fn w_csc(w: &mut Writer, m: &Csc) {
    w.u64(m.n as u64);
    w_idx(w, &m.col_ptr);
    w_idx(w, &m.row_idx);
    w_f64s(w, &m.values);
}
fn r_csc(r: &mut Reader<'_>) -> Result<Csc, DecodeError> {
    let n = r.u64()? as usize;
    let col_ptr = r_idx(r, usize::MAX)?;
    let row_idx = r_idx(r, n)?;
    let values = r_f64s(r)?;
    let ok = col_ptr.len() == n.saturating_add(1)
        && col_ptr.first() == Some(&0)
        && col_ptr.windows(2).all(|p| p[0] <= p[1])
        && col_ptr.last() == Some(&row_idx.len())
        && values.len() == row_idx.len();
    if !ok {
        return Err(bad("sparse matrix structure"));
    }
    Ok(Csc {
        n,
        col_ptr,
        row_idx,
        values,
    })
}

macro_rules! custom {
    ($t:ty, $ty:expr, $size:expr) => {
        impl CustomValue for $t {
            fn type_name(&self) -> &'static str {
                $ty.0
            }
            fn encode(&self, w: &mut Writer) {
                w.u8(FORMAT);
                self.write(w);
            }
            fn byte_size(&self) -> usize {
                let f: fn(&$t) -> usize = $size;
                f(self)
            }
            fn as_any(&self) -> &dyn Any {
                self
            }
        }
    };
}

custom!(Meshes, MESHES, |m| m
    .mesh
    .parts
    .iter()
    .map(|p| p.vertices.len() * 32 + p.triangles.len() * 24)
    .sum());
custom!(Ops, OPERATORS, |o| o
    .ops
    .iter()
    .map(|p| p.l.values.len() * 32 + p.m.len() * 24)
    .sum());
custom!(Cons, CONSTRAINTS, |c| c.cons.weld.len() * 40);
custom!(Inflation, INFLATION, |i| i
    .f
    .iter()
    .map(|f| f.len() * 8)
    .sum());
custom!(Solution, SOLUTION, |s| s.h.len() * 8);

impl Meshes {
    fn write(&self, w: &mut Writer) {
        w.str(&self.annotation.to_ron());
        w.u64(self.width as u64);
        w.u64(self.height as u64);
        let m = &self.mesh;
        w_pts(w, &m.points);
        w.u64(m.loops.len() as u64);
        m.loops.iter().for_each(|l| w_idx(w, l));
        w_pairs(w, &m.overlaps);
        w.u64(m.parts.len() as u64);
        for p in &m.parts {
            w.str(&p.name);
            w_pts(w, &p.vertices);
            w.u64(p.triangles.len() as u64);
            p.triangles.iter().flatten().for_each(|&i| w.u64(i as u64));
            w.u64(p.global.len() as u64);
            for g in &p.global {
                // u64::MAX marks a Steiner point (no PSLG id).
                w.u64(g.map_or(u64::MAX, |g| g as u64));
            }
            w_idx(w, &p.boundary);
        }
    }
}

pub fn decode_meshes(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    version(r, MESHES.0)?;
    let annotation =
        rl::Annotation::from_ron(&r.str()?).map_err(|e| DecodeError::Invalid(e.to_string()))?;
    let (width, height) = (r.u64()? as usize, r.u64()? as usize);
    let points = r_pts(r)?;
    let nl = r.len(8)?;
    let loops = (0..nl)
        .map(|_| r_idx(r, points.len()))
        .collect::<Result<Vec<_>, _>>()?;
    // one loop per part (checked below), so part indices are below `nl`
    let overlaps = r_pairs(r, nl)?;
    let np = r.len(8)?;
    let mut parts = Vec::with_capacity(np);
    for _ in 0..np {
        let name = r.str()?;
        let vertices = r_pts(r)?;
        let nv = vertices.len();
        let nt = r.len(24)?;
        let triangles = (0..nt)
            .map(|_| Ok([r_one(r, nv)?, r_one(r, nv)?, r_one(r, nv)?]))
            .collect::<Result<Vec<_>, DecodeError>>()?;
        let ng = r.len(8)?;
        if ng != nv {
            return Err(bad("part mesh: PSLG ids do not match the vertices"));
        }
        let global = (0..ng)
            .map(|_| match r.u64()? {
                u64::MAX => Ok(None),
                g if g < points.len() as u64 => Ok(Some(g as usize)),
                _ => Err(bad("PSLG id out of range")),
            })
            .collect::<Result<Vec<_>, DecodeError>>()?;
        let boundary = r_idx(r, nv)?;
        parts.push(PartMesh {
            name,
            vertices,
            triangles,
            global,
            boundary,
        });
    }
    if loops.len() != parts.len() {
        return Err(bad("one outline loop per part expected"));
    }
    Ok(Arc::new(Meshes {
        mesh: DrawingMesh {
            parts,
            points,
            loops,
            overlaps,
        },
        annotation,
        width,
        height,
    }))
}

impl Ops {
    fn write(&self, w: &mut Writer) {
        w.u8(match self.mass {
            MassKind::Voronoi => 0,
            MassKind::Barycentric => 1,
        });
        w.u64(self.ops.len() as u64);
        for o in &self.ops {
            w_csc(w, &o.l);
            w_f64s(w, &o.m);
            w_f64s(w, &o.b);
        }
        self.reconnected.iter().for_each(|l| w_csc(w, l));
        self.kept_mass.iter().for_each(|m| w_f64s(w, m));
    }
}

pub fn decode_ops(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    version(r, OPERATORS.0)?;
    let mass = match r.u8()? {
        0 => MassKind::Voronoi,
        1 => MassKind::Barycentric,
        _ => return Err(bad("mass kind")),
    };
    let np = r.len(8)?;
    let mut ops = Vec::with_capacity(np);
    for _ in 0..np {
        let (l, m, b) = (r_csc(r)?, r_f64s(r)?, r_f64s(r)?);
        if m.len() != l.n || b.len() != l.n {
            return Err(bad("operators: mass and Laplacian sizes differ"));
        }
        ops.push(Operators { l, m, b });
    }
    let reconnected = (0..np).map(|_| r_csc(r)).collect::<Result<Vec<_>, _>>()?;
    let kept_mass = (0..np).map(|_| r_f64s(r)).collect::<Result<Vec<_>, _>>()?;
    for k in 0..np {
        if reconnected[k].n != ops[k].l.n || kept_mass[k].len() != ops[k].l.n {
            return Err(bad("operators: re-connected sizes differ"));
        }
    }
    Ok(Arc::new(Ops {
        mass,
        ops,
        reconnected,
        kept_mass,
    }))
}

impl Cons {
    fn write(&self, w: &mut Writer) {
        let c = &self.cons;
        w_idx(w, &c.offsets);
        w.u64(c.n_welded as u64);
        w_idx(w, &c.weld);
        w_pairs(w, &c.equalities);
        w_pairs(w, &c.merge_pairs);
        w.u64(c.inequalities.len() as u64);
        for q in &c.inequalities {
            [q.front, q.back, q.front_part, q.back_part]
                .iter()
                .for_each(|&i| w.u64(i as u64));
        }
        w.f64(c.margin);
        w.u64(c.alpha.len() as u64);
        c.alpha.iter().for_each(|a| w_f64s(w, a));
        c.merged
            .iter()
            .for_each(|m| w.bytes(&m.iter().map(|&b| b as u8).collect::<Vec<_>>()));
        c.over_bottom
            .iter()
            .for_each(|m| w.bytes(&m.iter().map(|&b| b as u8).collect::<Vec<_>>()));
    }
}

pub fn decode_cons(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    version(r, CONSTRAINTS.0)?;
    let offsets = r_idx(r, usize::MAX)?;
    if offsets.first() != Some(&0) || offsets.windows(2).any(|p| p[0] > p[1]) {
        return Err(bad("constraint offsets"));
    }
    let n = *offsets.last().unwrap_or(&0);
    let np = offsets.len() - 1;
    let n_welded = r.u64()? as usize;
    let weld = r_idx(r, n_welded)?;
    if weld.len() != n {
        return Err(bad("weld map length"));
    }
    let equalities = r_pairs(r, n)?;
    let merge_pairs = r_pairs(r, n)?;
    let ni = r.len(32)?;
    let inequalities = (0..ni)
        .map(|_| {
            Ok(Inequality {
                front: r_one(r, n)?,
                back: r_one(r, n)?,
                front_part: r_one(r, np)?,
                back_part: r_one(r, np)?,
            })
        })
        .collect::<Result<Vec<_>, DecodeError>>()?;
    let margin = r.f64()?;
    if r.u64()? != np as u64 {
        return Err(bad("one α vector per part expected"));
    }
    let mut alpha = Vec::with_capacity(np);
    let mut merged = Vec::with_capacity(np);
    for k in 0..np {
        let a = r_f64s(r)?;
        if a.len() != offsets[k + 1] - offsets[k] {
            return Err(bad("α length"));
        }
        alpha.push(a);
    }
    for a in &alpha {
        let m: Vec<bool> = r.bytes()?.iter().map(|&b| b != 0).collect();
        if m.len() != a.len() {
            return Err(bad("merged flags length"));
        }
        merged.push(m);
    }
    let mut over_bottom = Vec::with_capacity(np);
    for a in &alpha {
        let m: Vec<bool> = r.bytes()?.iter().map(|&b| b != 0).collect();
        if m.len() != a.len() {
            return Err(bad("over-bottom flags length"));
        }
        over_bottom.push(m);
    }
    Ok(Arc::new(Cons {
        cons: Constraints {
            offsets,
            weld,
            n_welded,
            equalities,
            merge_pairs,
            inequalities,
            margin,
            alpha,
            merged,
            over_bottom,
        },
    }))
}

impl Inflation {
    fn write(&self, w: &mut Writer) {
        w.str(self.boundary.name());
        w.u64(self.f.len() as u64);
        self.f.iter().for_each(|f| w_f64s(w, f));
    }
}

pub fn decode_inflation(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    version(r, INFLATION.0)?;
    let boundary = r.str()?;
    let boundary = Boundary::from_name(&boundary)
        .ok_or_else(|| DecodeError::Invalid(format!("unknown boundary {boundary:?}")))?;
    let np = r.len(8)?;
    let f = (0..np).map(|_| r_f64s(r)).collect::<Result<Vec<_>, _>>()?;
    Ok(Arc::new(Inflation { boundary, f }))
}

impl Solution {
    fn write(&self, w: &mut Writer) {
        w.str(&self.method);
        w_f64s(w, &self.h);
        w.str(&serde_json::to_string(&self.stats).expect("json"));
    }
}

pub fn decode_solution(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    version(r, SOLUTION.0)?;
    let method = r.str()?;
    let h = r_f64s(r)?;
    let stats = serde_json::from_str(&r.str()?)
        .map_err(|e| DecodeError::Invalid(format!("solution figures: {e}")))?;
    Ok(Arc::new(Solution { method, h, stats }))
}
