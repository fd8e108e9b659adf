//! Pits near the movable boundary B (Dvorožňák et al. 2018, Fig. 4, 5 and 9): depressions of
//! the relief inside a top part's outline close to where it overlaps the bottom part.
//!
//! Depth of a depression by priority flood (Barnes, Lehman and Mulla, "Priority-flood: an
//! optimal depression-filling and watershed-labeling algorithm for digital elevation
//! models", Computers & Geosciences 62, 2014, Alg. 1, on the mesh's vertex graph): water
//! poured on the relief drains off its outline; the filled height `F(v)` is the lowest, over
//! paths from v to the outline, of the highest z on the path, and `F(v) − z(v)` is the
//! depth of the pit v lies in (0 where water runs off). A pit vertex is one in the band
//! whose depth exceeds ε.

use crate::constraints::Constraints;
use crate::mesh::DrawingMesh;
use crate::seamless::{edge_faces, ReliefMesh};
use crate::trace::seg_dist;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Pits found by [`pits_near_b`].
#[derive(Clone, Debug, PartialEq)]
pub struct PitReport {
    /// Vertices in the band deeper than ε.
    pub vertices: usize,
    /// Connected pits (components of those vertices in the mesh).
    pub count: usize,
    /// Largest depth in the band (px), ε or not.
    pub deepest: f64,
    /// Vertices in the band.
    pub band_vertices: usize,
}

#[derive(PartialEq)]
struct Item(f64, usize);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Item {
    // min-heap on height, ties by index (deterministic)
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

/// Vertex neighbours and outline flags of a relief mesh.
fn graph(m: &ReliefMesh) -> (Vec<Vec<usize>>, Vec<bool>) {
    let ef = edge_faces(m);
    let n = m.positions.len();
    let mut nb = vec![Vec::new(); n];
    let mut outline = vec![false; n];
    let mut edges: Vec<(&[usize; 2], usize)> = ef.iter().map(|(e, f)| (e, f.len())).collect();
    edges.sort_unstable();
    for (e, faces) in edges {
        if faces == 1 {
            outline[e[0]] = true;
            outline[e[1]] = true;
        }
        nb[e[0]].push(e[1]);
        nb[e[1]].push(e[0]);
    }
    (nb, outline)
}

/// The depth `F(v) − z(v)` of every vertex (module docs); vertices of no triangle get 0.
pub fn depression_depth(m: &ReliefMesh) -> Vec<f64> {
    let (nb, outline) = graph(m);
    let n = m.positions.len();
    let z = |i: usize| m.positions[i][2];
    let mut fill = vec![f64::NAN; n];
    let mut heap = BinaryHeap::new();
    for i in 0..n {
        if outline[i] {
            fill[i] = z(i);
            heap.push(Item(z(i), i));
        }
    }
    while let Some(Item(level, i)) = heap.pop() {
        for &j in &nb[i] {
            if fill[j].is_nan() {
                fill[j] = z(j).max(level);
                heap.push(Item(fill[j], j));
            }
        }
    }
    (0..n)
        .map(|i| {
            if fill[i].is_nan() {
                0.0
            } else {
                fill[i] - z(i)
            }
        })
        .collect()
}

/// Pits in the band of width `band` (px) inside each top part's outline along its part of
/// B ([`Constraints::over_bottom`]): the welded vertices of the top part's kept triangles
/// within `band` of a B edge, deeper than `eps` (px).
pub fn pits_near_b(
    m: &ReliefMesh,
    dm: &DrawingMesh,
    cons: &Constraints,
    band: f64,
    eps: f64,
) -> PitReport {
    let depth = depression_depth(m);
    let n = m.positions.len();
    let mut in_band = vec![false; n];
    for (k, p) in dm.parts.iter().enumerate() {
        let lp = &p.boundary;
        let segs: Vec<([f64; 2], [f64; 2])> = (0..lp.len())
            .filter(|&s| {
                let (i, j) = (lp[s], lp[(s + 1) % lp.len()]);
                cons.over_bottom[k][i] && cons.over_bottom[k][j]
            })
            .map(|s| (p.vertices[lp[s]], p.vertices[lp[(s + 1) % lp.len()]]))
            .collect();
        if segs.is_empty() {
            continue;
        }
        let used: Vec<bool> = {
            let mut u = vec![false; n];
            for (t, &tp) in m.triangles.iter().zip(&m.tri_part) {
                if tp == k {
                    t.iter().for_each(|&v| u[v] = true);
                }
            }
            u
        };
        for (i, v) in p.vertices.iter().enumerate() {
            let w = cons.weld[cons.offsets[k] + i];
            if used[w] && segs.iter().any(|&(a, b)| seg_dist(*v, a, b) <= band) {
                in_band[w] = true;
            }
        }
    }
    let (nb, _) = graph(m);
    let deep: Vec<bool> = (0..n).map(|i| in_band[i] && depth[i] > eps).collect();
    let mut seen = vec![false; n];
    let mut count = 0;
    for s in 0..n {
        if !deep[s] || seen[s] {
            continue;
        }
        count += 1;
        let mut stack = vec![s];
        seen[s] = true;
        while let Some(i) = stack.pop() {
            for &j in &nb[i] {
                if deep[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
    }
    PitReport {
        vertices: deep.iter().filter(|&&d| d).count(),
        count,
        deepest: (0..n)
            .filter(|&i| in_band[i])
            .map(|i| depth[i])
            .fold(0.0, f64::max),
        band_vertices: in_band.iter().filter(|&&b| b).count(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dome with one dent of known depth: the flood finds exactly it.
    #[test]
    fn priority_flood_measures_a_known_dent() {
        let (nx, ny) = (10usize, 10usize);
        let id = |i: usize, j: usize| j * (nx + 1) + i;
        let mut positions = Vec::new();
        for j in 0..=ny {
            for i in 0..=nx {
                // a dome: water runs off everywhere
                let (x, y) = (i as f64 - 5.0, j as f64 - 5.0);
                positions.push([i as f64, j as f64, 50.0 - x * x - y * y]);
            }
        }
        // dent at (5, 5): 3 px below its lowest neighbour, the diagonal ones at z = 48
        // (the triangles' diagonals join (4, 4) and (6, 6) to it)
        positions[id(5, 5)][2] = 45.0;
        let mut triangles = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
            }
        }
        let m = ReliefMesh {
            uvs: vec![[0.0; 2]; positions.len()],
            tri_part: vec![0; triangles.len()],
            positions,
            triangles,
            seam_edges: Vec::new(),
        };
        let d = depression_depth(&m);
        assert!((d[id(5, 5)] - 3.0).abs() < 1e-12, "{}", d[id(5, 5)]);
        assert_eq!(d.iter().filter(|&&v| v > 0.0).count(), 1);
    }
}
