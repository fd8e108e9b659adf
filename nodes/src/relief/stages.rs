//! Geometry stages of Dvorožňák et al. 2018 as separate nodes: meshing (§3
//! "Meshing"), correspondences and Robin α (§3.1–3.2), operators and
//! re-connection (§3.1, §3.3), and the Poisson inflation (§3.1, Eq. 1–2).

use inkgraph_graph::{choice, node, NodeError};
use inkgraph_relief as rl;
use rayon::prelude::*;

use super::values::{Boundary, Cons, Inflation, Meshes, Ops};
use super::{rl_err, Parts, CITE};

node! {
    /// Contour tracing with Douglas–Peucker simplification, then conforming
    /// constrained Delaunay meshing with quality refinement of every part on one
    /// shared planar graph: each part's mesh holds the boundary vertices of the
    /// parts overlapping it, which gives the correspondence sets C=, C≤, C≥.
    pub mod mesh = "relief.mesh", cites CITE;
    params {
        /// Douglas–Peucker tolerance of the traced contours, px.
        simplify: f64 = 0.75, min = 0.0, max = 100.0;
        /// Largest triangle area in px² (quality refinement; the paper's meshes use about 25).
        max_area: f64 = 25.0, min = 0.5, max = 1e6;
        /// Smallest triangle angle in degrees (Ruppert refinement converges up to about 33).
        min_angle: f64 = 30.0, min = 0.0, max = 33.0;
    }
    inputs { /// Part masks and annotation.
        parts: Parts, }
    outputs { /// Part meshes with the shared vertex ids, the annotation and the image size.
        mesh: Meshes, }
    run(_ctx, p, inp) {
        Ok(Outputs { mesh: mesh_parts(p, inp.parts)? })
    }
}

fn mesh_parts(p: &mesh::Params, parts: &Parts) -> Result<Meshes, NodeError> {
    let names = rl::validate_inputs(&parts.parts, &parts.annotation).map_err(rl_err)?;
    let polys = parts
        .parts
        .par_iter()
        .map(|m| rl::trace::trace(m, p.simplify))
        .collect::<Result<Vec<_>, _>>()
        .map_err(rl_err)?;
    let overlaps = rl::constraints::overlapping_pairs(&parts.parts);
    let opts = rl::mesh::MeshOptions {
        max_area: p.max_area,
        min_angle_deg: p.min_angle,
    };
    let mesh = rl::mesh::mesh_parts(&names, &polys, &overlaps, &opts).map_err(rl_err)?;
    Ok(Meshes {
        mesh,
        annotation: parts.annotation.clone(),
        width: parts.parts[0].width,
        height: parts.parts[0].height,
    })
}

node! {
    /// Correspondence sets from the shared vertices of overlapping parts: C= (merge
    /// lines and Equal relations, enforced by welding), C≤/C≥ from the depth order
    /// (h_front ≥ h_back + margin), and the Robin α of every outline vertex (α in
    /// the annotation's alpha_merge range, default [0, 0.2], on the top part's
    /// outline along a merge line, the part's alpha, default 1, elsewhere).
    pub mod constraints = "relief.constraints", cites CITE, version(2);
    params {
        /// Depth margin of the inequalities C≤/C≥ (h_front ≥ h_back + margin), px; 0 is the paper's plain inequalities (Eq. 13).
        margin: f64 = 0.0, min = 0.0, max = 1e4;
        /// "linear": the paper's rule (α from alpha_merge.0 at a merge line's middle to alpha_merge.1 at its ends, then linearly to the part's alpha at the bottom part's border); "smoothstep": smooth ramps over `alpha_ramp` px at the merge lines' ends.
        alpha_rule: AlphaRuleChoice = AlphaRuleChoice::Linear;
        /// Arclength (px) of the smoothstep α ramps at the ends of each merge line (alpha_rule "smoothstep").
        alpha_ramp: f64 = 12.0, min = 0.0, max = 1e4;
    }
    inputs { /// Part meshes.
        mesh: Meshes, }
    outputs { /// C=, C≤, C≥ and α.
        constraints: Cons, }
    run(_ctx, p, inp) {
        let m = inp.mesh;
        let rule = match p.alpha_rule {
            AlphaRuleChoice::Linear => rl::constraints::AlphaRule::Linear,
            AlphaRuleChoice::Smoothstep => rl::constraints::AlphaRule::Smoothstep(p.alpha_ramp),
        };
        let cons = rl::constraints::build_constraints(&m.mesh, &m.annotation, p.margin, rule)
            .map_err(rl_err)?;
        Ok(Outputs { constraints: Cons { cons } })
    }
}

choice! {
    /// The Robin α rule along merging outlines.
    pub enum AlphaRuleChoice {
        /// The paper's linear interpolation (§4).
        Linear = "linear",
        /// Smoothstep ramps at the merge lines' ends.
        Smoothstep = "smoothstep",
    }
}

choice! {
    /// The lumped mass of the operators.
    pub enum Mass {
        /// Mixed Voronoi areas (Meyer et al. 2002).
        Voronoi = "voronoi",
        /// A third of the incident areas.
        Barycentric = "barycentric",
    }
}

impl From<Mass> for rl::operators::MassKind {
    fn from(m: Mass) -> rl::operators::MassKind {
        match m {
            Mass::Voronoi => rl::operators::MassKind::Voronoi,
            Mass::Barycentric => rl::operators::MassKind::Barycentric,
        }
    }
}

node! {
    /// Per part: the cotangent Laplacian (positive semi-definite), the lumped mass
    /// matrix and the lumped boundary length; and the re-connection along the merge
    /// lines: each part's Laplacian and mass over the triangles kept in the
    /// seamless mesh (bottom triangles covered by a top part merging into them are
    /// removed).
    pub mod operators = "relief.operators", cites CITE;
    params {
        /// Lumped mass: "voronoi" (mixed Voronoi areas, Meyer et al. 2002) or "barycentric" (a third of the incident areas).
        mass: Mass = Mass::Voronoi;
    }
    inputs { /// Part meshes.
        mesh: Meshes, }
    outputs { /// L, M and boundary mass per part; re-connected Laplacians and kept masses.
        operators: Ops, }
    run(_ctx, p, inp) {
        let (m, mass) = (inp.mesh, p.mass.into());
        let ops = m
            .mesh
            .parts
            .par_iter()
            .map(|q| rl::operators::operators(&q.vertices, &q.triangles, mass))
            .collect();
        let merges = m.merges();
        let reconnected = rl::seamless::seamless_laplacians(&m.mesh, &merges);
        let kept_mass = rl::seamless::kept_masses(&m.mesh, &merges, mass);
        Ok(Outputs { operators: Ops { mass, ops, reconnected, kept_mass } })
    }
}

node! {
    /// Poisson inflation of every part, L f̃ = M c with Robin boundary conditions (c
    /// and d per part from the annotation), then the semi-elliptic profile
    /// f = d·sqrt(f̃).
    pub mod inflate = "relief.inflate", cites CITE;
    params {
        /// "robin": α f̃ + (1−α) ∂f̃/∂n = 0 with the α of the constraints (the paper); "dirichlet": f̃ = 0 on every outline (α = 1, as Ink-and-Ray inflates each part alone).
        boundary: Boundary = Boundary::Robin;
    }
    inputs {
        /// Part meshes (names, c and d).
        mesh: Meshes,
        /// Operators of the same meshes.
        operators: Ops,
        /// Constraints of the same meshes (the Robin α).
        constraints: Cons,
    }
    outputs { /// f per part.
        inflation: Inflation, }
    run(_ctx, p, inp) {
        Ok(Outputs { inflation: inflate_parts(p.boundary, inp.mesh, inp.operators, inp.constraints)? })
    }
}

fn inflate_parts(
    boundary: Boundary,
    m: &Meshes,
    o: &Ops,
    c: &Cons,
) -> Result<Inflation, NodeError> {
    check_same_mesh(m, Some(o), Some(c))?;
    let (cs, ds) = m.c_d();
    let f = (0..m.mesh.parts.len())
        .into_par_iter()
        .map(|k| {
            let one;
            let alpha = match boundary {
                Boundary::Dirichlet => {
                    one = vec![1.0; o.ops[k].m.len()];
                    &one
                }
                Boundary::Robin => &c.cons.alpha[k],
            };
            rl::inflate::inflate(&m.mesh.parts[k].name, &o.ops[k], alpha, cs[k], ds[k]).map(|i| i.f)
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(rl_err)?;
    Ok(Inflation { boundary, f })
}

/// Inputs wired from different drawings or meshes would index out of range in
/// the kernels: refuse them, naming the port.
pub(super) fn check_same_mesh(
    m: &Meshes,
    o: Option<&Ops>,
    c: Option<&Cons>,
) -> Result<(), NodeError> {
    let sizes: Vec<usize> = m.mesh.parts.iter().map(|p| p.vertices.len()).collect();
    if let Some(o) = o {
        let ok =
            o.ops.len() == sizes.len() && o.ops.iter().zip(&sizes).all(|(q, &n)| q.m.len() == n);
        if !ok {
            return Err(NodeError::input(
                "operators",
                "computed from another mesh than `mesh`",
            ));
        }
    }
    if let Some(c) = c {
        let ok = c.cons.offsets.len() == sizes.len() + 1
            && c.cons
                .offsets
                .windows(2)
                .zip(&sizes)
                .all(|(w, &n)| w[1] - w[0] == n);
        if !ok {
            return Err(NodeError::input(
                "constraints",
                "computed from another mesh than `mesh`",
            ));
        }
    }
    Ok(())
}
