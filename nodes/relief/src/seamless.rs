//! Re-connecting parts along the merge lines into one seamless mesh (paper §3.3).
//!
//! Welded unknowns become shared vertices; triangles of a bottom part covered by a top
//! part that merges into it are removed, so the top part continues the bottom surface.

use crate::constraints::Constraints;
use crate::mesh::DrawingMesh;
use crate::trace::point_in_polygon;
use std::collections::HashMap;

/// A relief mesh in 3D: x right, y up (= −image y), z = height towards the viewer.
#[derive(Clone, Debug, PartialEq)]
pub struct ReliefMesh {
    /// 3D positions.
    pub positions: Vec<[f64; 3]>,
    /// Texture coordinates onto the drawing (u = x/W, v = 1 − y/H).
    pub uvs: Vec<[f64; 2]>,
    /// Triangles (counter-clockwise seen from +z).
    pub triangles: Vec<[usize; 3]>,
    /// Part index of each triangle.
    pub tri_part: Vec<usize>,
    /// Seam edges (vertex pairs) along merge lines.
    pub seam_edges: Vec<[usize; 2]>,
}

/// Per part, which triangles survive re-connection: a triangle of a bottom part whose
/// centroid lies inside a top part merging into it is covered and removed (paper §3.3).
pub fn kept_triangles(dm: &DrawingMesh, merges: &[(usize, usize)]) -> Vec<Vec<bool>> {
    let outline: Vec<Vec<[f64; 2]>> = dm
        .parts
        .iter()
        .map(|p| p.boundary.iter().map(|&i| p.vertices[i]).collect())
        .collect();
    dm.parts
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let tops: Vec<usize> = merges.iter().filter(|m| m.1 == k).map(|m| m.0).collect();
            p.triangles
                .iter()
                .map(|t| {
                    let c = [
                        (p.vertices[t[0]][0] + p.vertices[t[1]][0] + p.vertices[t[2]][0]) / 3.0,
                        (p.vertices[t[0]][1] + p.vertices[t[1]][1] + p.vertices[t[2]][1]) / 3.0,
                    ];
                    !tops.iter().any(|&a| point_in_polygon(c, &outline[a]))
                })
                .collect()
        })
        .collect()
}

/// Cotangent Laplacian of each part restricted to its kept triangles: assembled over the
/// disjoint union with welding, it is the Laplacian of the re-connected seamless mesh.
pub fn seamless_laplacians(dm: &DrawingMesh, merges: &[(usize, usize)]) -> Vec<crate::sparse::Csc> {
    let kept = kept_triangles(dm, merges);
    dm.parts
        .iter()
        .zip(&kept)
        .map(|(p, k)| {
            let t: Vec<[usize; 3]> = p
                .triangles
                .iter()
                .zip(k)
                .filter(|(_, &k)| k)
                .map(|(t, _)| *t)
                .collect();
            crate::operators::cotan_laplacian(&p.vertices, &t)
        })
        .collect()
}

/// Lumped (mixed Voronoi or barycentric) mass of each part restricted to its kept
/// triangles ([`kept_triangles`]): the share of every vertex's area that survives
/// re-connection (0 for vertices covered by a merging top part).
pub fn kept_masses(
    dm: &DrawingMesh,
    merges: &[(usize, usize)],
    kind: crate::operators::MassKind,
) -> Vec<Vec<f64>> {
    let kept = kept_triangles(dm, merges);
    dm.parts
        .iter()
        .zip(&kept)
        .map(|(p, k)| {
            let t: Vec<[usize; 3]> = p
                .triangles
                .iter()
                .zip(k)
                .filter(|(_, &k)| k)
                .map(|(t, _)| *t)
                .collect();
            crate::operators::mass_diagonal(&p.vertices, &t, kind)
        })
        .collect()
}

/// The back-most parts: those in front of no other part (no inequality row with them in
/// front) and merging into none (no merge line as the top part).
pub fn back_most_parts(cons: &Constraints) -> Vec<usize> {
    (0..cons.offsets.len() - 1)
        .filter(|&k| {
            !cons.inequalities.iter().any(|q| q.front_part == k)
                && !cons.merged[k].iter().any(|&m| m)
        })
        .collect()
}

/// Welded unknowns on the base plane: the outline vertices of the back-most parts
/// ([`back_most_parts`]) with Dirichlet α = 1 (held in the image plane by Eq. 9).
pub fn base_plane_vertices(dm: &DrawingMesh, cons: &Constraints) -> Vec<usize> {
    let mut out: Vec<usize> = back_most_parts(cons)
        .into_iter()
        .flat_map(|k| {
            dm.parts[k]
                .boundary
                .iter()
                .filter(move |&&i| cons.alpha[k][i] >= 1.0)
                .map(move |&i| cons.weld[cons.offsets[k] + i])
        })
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// The height of the base plane: the mean of `h` over [`base_plane_vertices`] (0 when
/// there are none). The seamless mesh subtracts it, so those outlines lie at z = 0 (all
/// of them exactly where they are level, e.g. one part alone: h = f = 0 there) and every
/// other part keeps its place relative to them.
pub fn base_plane(dm: &DrawingMesh, cons: &Constraints, h: &[f64]) -> f64 {
    let v = base_plane_vertices(dm, cons);
    if v.is_empty() {
        return 0.0;
    }
    v.iter().map(|&i| h[i]).sum::<f64>() / v.len() as f64
}

/// Builds the seamless mesh from per-part heights (welded unknowns `h`), shifted so the
/// base plane ([`base_plane`]) is z = 0.
pub fn seamless_mesh(
    dm: &DrawingMesh,
    cons: &Constraints,
    h: &[f64],
    merges: &[(usize, usize)],
    width: usize,
    height: usize,
) -> ReliefMesh {
    let nw = cons.n_welded;
    let mut pos2 = vec![[0.0; 2]; nw];
    let mut seen = vec![false; nw];
    for (k, p) in dm.parts.iter().enumerate() {
        for (i, v) in p.vertices.iter().enumerate() {
            let w = cons.weld[cons.offsets[k] + i];
            if !seen[w] {
                seen[w] = true;
                pos2[w] = *v;
            }
        }
    }
    let kept = kept_triangles(dm, merges);
    let mut triangles = Vec::new();
    let mut tri_part = Vec::new();
    for (k, p) in dm.parts.iter().enumerate() {
        for (t, _) in p.triangles.iter().zip(&kept[k]).filter(|(_, &k)| k) {
            let w = t.map(|i| cons.weld[cons.offsets[k] + i]);
            if w[0] == w[1] || w[1] == w[2] || w[0] == w[2] {
                continue;
            }
            triangles.push(w);
            tri_part.push(k);
        }
    }
    let mut seam = Vec::new();
    for &(a, _) in merges {
        let p = &dm.parts[a];
        let m = p.boundary.len();
        for s in 0..m {
            let (i, j) = (p.boundary[s], p.boundary[(s + 1) % m]);
            if cons.merged[a][i] && cons.merged[a][j] {
                let (u, v) = (
                    cons.weld[cons.offsets[a] + i],
                    cons.weld[cons.offsets[a] + j],
                );
                if u != v {
                    seam.push([u.min(v), u.max(v)]);
                }
            }
        }
    }
    seam.sort_unstable();
    seam.dedup();
    let (wf, hf) = (width.max(1) as f64, height.max(1) as f64);
    let z0 = base_plane(dm, cons, h);
    ReliefMesh {
        positions: (0..nw)
            .map(|i| [pos2[i][0], -pos2[i][1], h[i] - z0])
            .collect(),
        uvs: pos2.iter().map(|p| [p[0] / wf, 1.0 - p[1] / hf]).collect(),
        triangles,
        tri_part,
        seam_edges: seam,
    }
}

/// Unit face normal.
pub fn face_normal(p: &[[f64; 3]], t: [usize; 3]) -> [f64; 3] {
    let (a, b, c) = (p[t[0]], p[t[1]], p[t[2]]);
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-300);
    [n[0] / l, n[1] / l, n[2] / l]
}

/// Area-weighted vertex normals.
pub fn vertex_normals(m: &ReliefMesh) -> Vec<[f64; 3]> {
    let mut n = vec![[0.0; 3]; m.positions.len()];
    for t in &m.triangles {
        let p = &m.positions;
        let (a, b, c) = (p[t[0]], p[t[1]], p[t[2]]);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let fn_ = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        for &i in t {
            for d in 0..3 {
                n[i][d] += fn_[d];
            }
        }
    }
    for v in &mut n {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if l > 0.0 {
            *v = [v[0] / l, v[1] / l, v[2] / l];
        } else {
            *v = [0.0, 0.0, 1.0];
        }
    }
    n
}

/// Edge → incident triangles map.
pub fn edge_faces(m: &ReliefMesh) -> HashMap<[usize; 2], Vec<usize>> {
    let mut e: HashMap<[usize; 2], Vec<usize>> = HashMap::new();
    for (fi, t) in m.triangles.iter().enumerate() {
        for s in 0..3 {
            let (a, b) = (t[s], t[(s + 1) % 3]);
            e.entry([a.min(b), a.max(b)]).or_default().push(fi);
        }
    }
    e
}
