//! Correspondence sets C=, C≤, C≥ and per-vertex Robin α (paper §3.2).
//!
//! Vertices shared by overlapping parts (same PSLG id) are in correspondence. Merge-line
//! vertices and `Equal` relations give equalities (C=), which are enforced exactly by
//! welding the two vertices into one unknown; the depth order gives inequalities (C≤/C≥)
//! `h_front ≥ h_back + margin`.

use crate::annotation::{Annotation, PartMask, Relation};
use crate::error::{ReliefError, Result};
use crate::mesh::DrawingMesh;
use std::collections::HashMap;

/// One inequality `h[front] ≥ h[back] + margin` on disjoint-union vertex indices.
#[derive(Clone, Debug, PartialEq)]
pub struct Inequality {
    pub front: usize,
    pub back: usize,
    /// Index of the front part.
    pub front_part: usize,
    /// Index of the back part.
    pub back_part: usize,
}

/// Constraint data of a drawing over the disjoint union of all part vertices.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraints {
    /// Start of each part's vertices in the disjoint union (len = parts + 1).
    pub offsets: Vec<usize>,
    /// Disjoint-union index → welded unknown.
    pub weld: Vec<usize>,
    /// Number of welded unknowns.
    pub n_welded: usize,
    /// Equalities (C=) as disjoint-union pairs.
    pub equalities: Vec<(usize, usize)>,
    /// The subset of equalities from merge lines: (top vertex, bottom vertex).
    pub merge_pairs: Vec<(usize, usize)>,
    /// Inequalities (C≤ and C≥, both written as front ≥ back + margin).
    pub inequalities: Vec<Inequality>,
    /// Margin of the inequalities (px).
    pub margin: f64,
    /// Robin α per part vertex (only boundary entries matter).
    pub alpha: Vec<Vec<f64>>,
    /// Per part vertex: lies on a merge line as the top part.
    pub merged: Vec<Vec<bool>>,
    /// Per part vertex: an outline vertex of a top part lying over a bottom part it
    /// merges into (merge lines included): the paper's subset B (§4) of the movable
    /// inflation boundary.
    pub over_bottom: Vec<Vec<bool>>,
}

impl Constraints {
    /// Part and local vertex of a disjoint-union index.
    pub fn locate(&self, g: usize) -> (usize, usize) {
        let p = self.offsets.partition_point(|&o| o <= g) - 1;
        (p, g - self.offsets[p])
    }
}

/// How the Robin α (Eq. 9) runs along a top part's outline where it merges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaRule {
    /// The paper's rule (§4, "We use the same technique for specification of Robin
    /// boundary conditions"): on the merge line (the interconnection line) α lies in the
    /// part's `alpha_merge` range, default [0, 0.2] — linear in arclength from
    /// `alpha_merge.0` at the middle of each merge run to `alpha_merge.1` at its end
    /// vertices; on
    /// the rest of the outline over the bottom part it is interpolated linearly from
    /// `alpha_merge.1` at the merge line to the part's `alpha` (default 1) at the first
    /// outline vertex outside the bottom part (its border); elsewhere `alpha`. Where the
    /// merge line runs up to the bottom's border, α steps from 0.2 to 1 over one edge.
    Linear,
    /// Smoothstep ramps over this arclength (px): on the merge line α rises from
    /// `alpha_merge.0` to `alpha_merge.1` over the last `ramp` px before its ends, and past
    /// the ends on to `alpha` over another `ramp` px, so α has no step.
    Smoothstep(f64),
}

impl Default for AlphaRule {
    /// The paper's linear rule.
    fn default() -> Self {
        AlphaRule::Linear
    }
}

/// Part pairs (a < b) whose masks share at least one pixel.
pub fn overlapping_pairs(masks: &[PartMask]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for a in 0..masks.len() {
        for b in a + 1..masks.len() {
            let hit = masks[a]
                .data
                .iter()
                .zip(&masks[b].data)
                .any(|(&x, &y)| x && y);
            if hit {
                out.push((a, b));
            }
        }
    }
    out
}

fn find(p: &mut [usize], mut i: usize) -> usize {
    while p[i] != i {
        p[i] = p[p[i]];
        i = p[i];
    }
    i
}

fn dist_to_polyline(p: [f64; 2], line: &[(f64, f64)]) -> f64 {
    if line.len() == 1 {
        return (p[0] - line[0].0).hypot(p[1] - line[0].1);
    }
    let mut best = f64::INFINITY;
    for w in line.windows(2) {
        let (a, b) = ([w[0].0, w[0].1], [w[1].0, w[1].1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l2 = dx * dx + dy * dy;
        let t = if l2 > 0.0 {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        best = best.min((a[0] + t * dx - p[0]).hypot(a[1] + t * dy - p[1]));
    }
    best
}

/// Builds C=, C≤, C≥ and the Robin α of every part (paper §3.1–3.3, Eq. 13 and §4's
/// α rule, see [`AlphaRule`]). `margin` is the depth gap of the inequalities (px; 0 is
/// the paper's plain `h_front ≥ h_back`).
pub fn build_constraints(
    dm: &DrawingMesh,
    ann: &Annotation,
    margin: f64,
    rule: AlphaRule,
) -> Result<Constraints> {
    let names: Vec<String> = dm.parts.iter().map(|p| p.name.clone()).collect();
    let idx = |n: &str| names.iter().position(|m| m == n);
    let np = dm.parts.len();
    let mut offsets = vec![0usize];
    for p in &dm.parts {
        offsets.push(offsets.last().copied().unwrap_or(0) + p.vertices.len());
    }
    let n = offsets[np];
    // global id -> local per part
    let maps: Vec<HashMap<usize, usize>> = dm
        .parts
        .iter()
        .map(|p| {
            p.global
                .iter()
                .enumerate()
                .filter_map(|(i, g)| g.map(|g| (g, i)))
                .collect()
        })
        .collect();
    let overlaps = |a: usize, b: usize| dm.overlaps.contains(&(a.min(b), a.max(b)));
    // merges
    let mut merged: Vec<Vec<bool>> = dm
        .parts
        .iter()
        .map(|p| vec![false; p.vertices.len()])
        .collect();
    let mut merge_pairs = Vec::new();
    let mut merge_of = HashMap::new(); // (top, bottom) present
    for m in &ann.merges {
        let (t, b) = match (idx(&m.top), idx(&m.bottom)) {
            (Some(t), Some(b)) => (t, b),
            (None, _) => {
                return Err(ReliefError::MissingPart {
                    part: m.top.clone(),
                    context: "merge".into(),
                })
            }
            (_, None) => {
                return Err(ReliefError::MissingPart {
                    part: m.bottom.clone(),
                    context: "merge".into(),
                })
            }
        };
        if t == b || !overlaps(t, b) {
            return Err(ReliefError::MergeWithoutOverlap {
                top: m.top.clone(),
                bottom: m.bottom.clone(),
            });
        }
        merge_of.insert((t, b), ());
        let mut count = 0;
        for &i in &dm.parts[t].boundary {
            let Some(g) = dm.parts[t].global[i] else {
                continue;
            };
            let Some(&j) = maps[b].get(&g) else { continue };
            let p = dm.parts[t].vertices[i];
            let sel = match &m.polyline {
                None => true,
                Some(line) if line.is_empty() => true,
                Some(line) => dist_to_polyline(p, line) <= m.radius,
            };
            if sel {
                merged[t][i] = true;
                merge_pairs.push((offsets[t] + i, offsets[b] + j));
                count += 1;
            }
        }
        if count == 0 {
            return Err(ReliefError::EmptyMerge {
                top: m.top.clone(),
                bottom: m.bottom.clone(),
            });
        }
    }
    let mut equalities = merge_pairs.clone();
    let mut inequalities = Vec::new();
    // vertices of a bottom part covered by a top part merging into it are not in the
    // seamless mesh (paper §3.3): an inequality there would compare with a height that
    // does not exist (in the QP it is pinned to the unshifted f by the tie-breaker)
    // (a vertex is covered when it lies inside the outline of a part merging into its own;
    // checked only for the vertices shared by two parts, the candidates of a row)
    let outline: Vec<Vec<[f64; 2]>> = dm
        .parts
        .iter()
        .map(|p| p.boundary.iter().map(|&i| p.vertices[i]).collect())
        .collect();
    let covered = |p: usize, i: usize| {
        let v = dm.parts[p].vertices[i];
        merge_of
            .keys()
            .any(|&(t, b)| b == p && crate::trace::point_in_polygon(v, &outline[t]))
    };
    for &(a, b) in &dm.overlaps {
        let rel = ann.relation(&names[a], &names[b]);
        let merged_pair = merge_of.contains_key(&(a, b)) || merge_of.contains_key(&(b, a));
        let rel = match rel {
            Some(r) => r,
            None if merged_pair => {
                if merge_of.contains_key(&(a, b)) {
                    Relation::Above
                } else {
                    Relation::Below
                }
            }
            None => {
                return Err(ReliefError::NoDepthRelation {
                    a: names[a].clone(),
                    b: names[b].clone(),
                })
            }
        };
        let mut shared: Vec<(usize, usize)> = maps[a]
            .iter()
            .filter_map(|(g, &i)| maps[b].get(g).map(|&j| (i, j)))
            .collect();
        shared.sort_unstable();
        for (i, j) in shared {
            if merged[a][i] || merged[b][j] {
                continue; // already an equality from a merge line
            }
            if rel != Relation::Equal && (covered(a, i) || covered(b, j)) {
                continue; // covered by a merging top part: no surface to order against
            }
            let (ga, gb) = (offsets[a] + i, offsets[b] + j);
            match rel {
                Relation::Equal => equalities.push((ga, gb)),
                Relation::Above => inequalities.push(Inequality {
                    front: ga,
                    back: gb,
                    front_part: a,
                    back_part: b,
                }),
                Relation::Below => inequalities.push(Inequality {
                    front: gb,
                    back: ga,
                    front_part: b,
                    back_part: a,
                }),
            }
        }
    }
    // weld equalities
    let mut parent: Vec<usize> = (0..n).collect();
    for &(x, y) in &equalities {
        let (rx, ry) = (find(&mut parent, x), find(&mut parent, y));
        if rx != ry {
            parent[rx.max(ry)] = rx.min(ry);
        }
    }
    let mut weld = vec![0usize; n];
    let mut id_of_root = vec![usize::MAX; n];
    let mut n_welded = 0;
    for i in 0..n {
        let r = find(&mut parent, i);
        if id_of_root[r] == usize::MAX {
            id_of_root[r] = n_welded;
            n_welded += 1;
        }
        weld[i] = id_of_root[r];
    }
    // outline vertices of each part over a bottom part it merges into (the paper's B)
    let over_bottom: Vec<Vec<bool>> = dm
        .parts
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let mut ob = vec![false; p.vertices.len()];
            for &i in &p.boundary {
                ob[i] = merged[k][i]
                    || p.global[i].is_some_and(|g| {
                        merge_of
                            .keys()
                            .any(|&(t, b)| t == k && maps[b].contains_key(&g))
                    });
            }
            ob
        })
        .collect();
    // Robin alpha along each outline
    let alpha = dm
        .parts
        .iter()
        .enumerate()
        .map(|(k, p)| outline_alpha(p, &merged[k], &over_bottom[k], ann.params(&p.name), rule))
        .collect();
    // equality-welded pairs that carry an inequality are contradictions
    for q in &inequalities {
        if weld[q.front] == weld[q.back] && margin > 0.0 {
            return Err(ReliefError::Infeasible {
                detail: format!(
                    "`{}` must lie in front of `{}` at ({:.1}, {:.1}) where an equality (merge or Equal) joins them",
                    names[q.front_part],
                    names[q.back_part],
                    dm.parts[q.front_part].vertices[q.front - offsets[q.front_part]][0],
                    dm.parts[q.front_part].vertices[q.front - offsets[q.front_part]][1]
                ),
            });
        }
    }
    Ok(Constraints {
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
    })
}

/// Arclength distance along the closed outline `lp` of `p` from every outline position
/// to the nearest one where `src` holds (∞ when none does).
fn loop_dist(p: &crate::mesh::PartMesh, src: &dyn Fn(usize) -> bool) -> Vec<f64> {
    let lp = &p.boundary;
    let m = lp.len();
    let seg = |s: usize| {
        let (u, v) = (p.vertices[lp[s]], p.vertices[lp[(s + 1) % m]]);
        (u[0] - v[0]).hypot(u[1] - v[1])
    };
    let mut dist = vec![f64::INFINITY; m];
    for (s, &i) in lp.iter().enumerate() {
        if src(i) {
            dist[s] = 0.0;
        }
    }
    for _ in 0..2 {
        for s in 0..m {
            let nx = (s + 1) % m;
            dist[nx] = dist[nx].min(dist[s] + seg(s));
        }
        for s in (0..m).rev() {
            let pv = (s + m - 1) % m;
            dist[pv] = dist[pv].min(dist[s] + seg(pv));
        }
    }
    dist
}

/// The Robin α of one part's vertices (1 off the outline) by `rule`; `merged` and
/// `inside` (over a bottom part this one merges into) per vertex.
fn outline_alpha(
    p: &crate::mesh::PartMesh,
    merged: &[bool],
    inside: &[bool],
    prm: crate::annotation::PartParams,
    rule: AlphaRule,
) -> Vec<f64> {
    let mut a = vec![1.0; p.vertices.len()];
    let lp = &p.boundary;
    let (lo, hi) = prm.alpha_merge;
    let dist_out = loop_dist(p, &|i| !merged[i]);
    let dist_in = loop_dist(p, &|i| merged[i]);
    match rule {
        AlphaRule::Smoothstep(ramp) => {
            let smooth = |t: f64| {
                let t = t.clamp(0.0, 1.0);
                t * t * (3.0 - 2.0 * t)
            };
            for (s, &i) in lp.iter().enumerate() {
                a[i] = if merged[i] {
                    let w = if dist_out[s].is_finite() {
                        smooth(1.0 - dist_out[s] / ramp)
                    } else {
                        1.0
                    };
                    lo + (hi - lo) * w
                } else if dist_in[s].is_finite() {
                    hi + (prm.alpha - hi) * smooth(dist_in[s] / ramp)
                } else {
                    prm.alpha
                };
            }
        }
        AlphaRule::Linear => {
            let runs = merge_run_positions(p, merged);
            let dist_border = loop_dist(p, &|i| !inside[i]);
            for (s, &i) in lp.iter().enumerate() {
                a[i] = if merged[i] {
                    match runs[s] {
                        Some((t, len)) if len > 0.0 => {
                            hi - (hi - lo) * (1.0 - (2.0 * t / len - 1.0).abs())
                        }
                        _ => hi,
                    }
                } else if inside[i] && dist_in[s].is_finite() && dist_border[s].is_finite() {
                    let t = dist_in[s] / (dist_in[s] + dist_border[s]);
                    hi + (prm.alpha - hi) * t
                } else {
                    prm.alpha
                };
            }
        }
    }
    a
}

/// Per outline position on a merge run: its arclength from the run's first vertex and the
/// run's arclength (first to last vertex); `None` off the runs and on a run that is the
/// whole outline.
fn merge_run_positions(p: &crate::mesh::PartMesh, merged: &[bool]) -> Vec<Option<(f64, f64)>> {
    let lp = &p.boundary;
    let m = lp.len();
    let seg = |s: usize| {
        let (u, v) = (p.vertices[lp[s % m]], p.vertices[lp[(s + 1) % m]]);
        (u[0] - v[0]).hypot(u[1] - v[1])
    };
    let mut out = vec![None; m];
    let Some(start) = (0..m).find(|&s| !merged[lp[s]]) else {
        return out;
    };
    let mut s = (start + 1) % m;
    while s != start {
        if merged[lp[s]] {
            let mut run = vec![(s, 0.0)];
            let mut t = 0.0;
            while merged[lp[(s + 1) % m]] {
                t += seg(s);
                s = (s + 1) % m;
                run.push((s, t));
            }
            for (r, tr) in run {
                out[r] = Some((tr, t));
            }
        }
        s = (s + 1) % m;
    }
    out
}
