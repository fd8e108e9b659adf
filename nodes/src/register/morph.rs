//! The morphing nodes: n-way morph of images, N-way ARAP interpolation of meshes.

use inkgraph_graph::{node, Image, Mesh, NodeError};
use inkgraph_raster::{Filter, Raster};
use inkgraph_register::morph::{normalise_weights, nway_morph, MorphParams};
use inkgraph_register::nway_arap::NwayArap;
use inkgraph_register::picture;
use inkgraph_register::warp::{Field, TriMesh};
use inkgraph_register::RegisterError;

use super::apply::FilterKind;
use super::errors::{node_err, pairs, Names};
use super::{image, raster, Warp, WarpKind, CITE_MORPH, CITE_NWAY_ARAP};
use inkgraph_graph::ports::List;

/// `weights`, or equal weights when empty, checked against `k` inputs.
fn weights_or_equal(w: &[f64], k: usize) -> Result<Vec<f64>, NodeError> {
    let w = if w.is_empty() {
        vec![1.0; k]
    } else {
        w.to_vec()
    };
    normalise_weights("weights", &w, k).map_err(|e| NodeError::param("weights", e))
}

/// The `K × K` table of fields from the `K(K − 1)` warps in row order (the diagonal
/// skipped), each a field on its row image's grid.
fn field_table(warps: &[&Warp], k: usize) -> Result<Vec<Vec<Option<Field>>>, NodeError> {
    if warps.len() != k * (k - 1) {
        return Err(NodeError::input(
            "warps",
            format!(
                "{} warp(s) for {k} images; expected K(K − 1) = {} (for each image κ, the fields to every other image κ', in order)",
                warps.len(),
                k * (k - 1)
            ),
        ));
    }
    let mut it = warps.iter().enumerate();
    let mut table = Vec::with_capacity(k);
    for a in 0..k {
        let mut row = Vec::with_capacity(k);
        for b in 0..k {
            if a == b {
                row.push(None);
                continue;
            }
            let (i, w) = it.next().expect("counted above");
            match &w.kind {
                WarpKind::Field(f) => row.push(Some(f.clone())),
                _ => {
                    return Err(NodeError::input(
                        &format!("warps[{i}]"),
                        format!(
                            "a {} warp; the morph needs dense fields (register.dense)",
                            w.kind_name()
                        ),
                    ))
                }
            }
        }
        table.push(row);
    }
    Ok(table)
}

/// Weights along the polygon `e₀ → e₁ → … → e_{K−1}`, `steps` per edge, both ends kept.
fn strip_weights(k: usize, steps: usize) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    for a in 0..k.saturating_sub(1) {
        for s in 0..steps {
            let t = s as f64 / steps as f64;
            let mut w = vec![0.0; k];
            w[a] = 1.0 - t;
            w[a + 1] = t;
            out.push(w);
        }
    }
    let mut last = vec![0.0; k];
    last[k - 1] = 1.0;
    out.push(last);
    out
}

node! {
    /// n-way morph: each image moves to the weighted in-between shape by the weighted
    /// average of its warps to the others, W_κ(p) = p + Σ w_κ' φ_κκ'(p) (applied backwards
    /// by a fixed-point inverse), and the colours are blended with the same weights.
    pub mod nway = "morph.nway", cites CITE_MORPH;
    params {
        /// One weight per image (≥ 0, not all 0; normalised); empty: equal weights.
        weights: Vec<f64> = vec![], min = 0.0;
        /// Frames per edge of the strip (e₀ → e₁ → … → e_{K−1}).
        strip: usize = 4, min = 1, max = 64;
        /// "bilinear" or "bicubic".
        filter: FilterKind = FilterKind::Bilinear;
    }
    inputs {
        /// The K images (same size and channels).
        images: Vec<Image>,
        /// K(K − 1) dense warps in row order: for image κ, to each other image κ' in turn, the register.dense of source κ' onto target κ (its field φ_κκ').
        warps: List<Warp>,
    }
    outputs {
        /// The morph at `weights`.
        image: Image,
        /// The morph across the weights e₀ → e₁ → … → e_{K−1}, side by side.
        strip: Image,
    }
    run(ctx, p, inp) {
        let images: Vec<Raster> = inp.images.iter().map(|i| raster(i)).collect();
        let k = images.len();
        let w = weights_or_equal(&p.weights, k)?;
        let table = if k > 1 { field_table(&inp.warps, k)? } else { vec![vec![None]] };
        let params = MorphParams {
            filter: match p.filter {
                FilterKind::Bilinear => Filter::Bilinear,
                FilterKind::Bicubic => Filter::Bicubic,
            },
            ..MorphParams::default()
        };
        let renames = pairs(&[]);
        let names = Names { renames: &renames, params: &["weights"] };
        let run = |w: &[f64]| nway_morph(&images, &table, w, &params).map_err(|e| node_err(e, &names));
        let out = run(&w)?;
        let ws = strip_weights(k, p.strip);
        let mut frames = Vec::with_capacity(ws.len());
        for (i, w) in ws.iter().enumerate() {
            ctx.check_cancel()?;
            frames.push(run(w)?);
            ctx.progress(i as u64 + 1, ws.len() as u64);
        }
        Ok(Outputs { image: image(out), strip: image(picture::strip(&frames)) })
    }
}

/// A mesh's 2D positions and triangles (z is ignored).
fn tri_mesh(m: &Mesh) -> TriMesh {
    TriMesh {
        positions: m
            .positions
            .iter()
            .map(|p| [p[0] as f64, p[1] as f64])
            .collect(),
        triangles: m.triangles.clone(),
    }
}

/// Wireframes of `meshes` (grey) and `result` (red), fitted into a canvas of at most
/// `size` px with a margin.
fn wireframes(meshes: &[TriMesh], result: &TriMesh, size: usize) -> Raster {
    let all = meshes.iter().chain(std::iter::once(result));
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in all.clone().flat_map(|m| &m.positions) {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let margin = 8.0;
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
    let s = (size as f64 - 2.0 * margin) / extent;
    let (w, h) = (
        ((hi[0] - lo[0]) * s + 2.0 * margin).ceil() as usize + 1,
        ((hi[1] - lo[1]) * s + 2.0 * margin).ceil() as usize + 1,
    );
    let mut canvas = Raster::filled(w, h, &[1.0, 1.0, 1.0]);
    let place = |m: &TriMesh| -> Vec<[f64; 2]> {
        m.positions
            .iter()
            .map(|p| [(p[0] - lo[0]) * s + margin, (p[1] - lo[1]) * s + margin])
            .collect()
    };
    for (m, colour) in meshes
        .iter()
        .map(|m| (m, [0.6, 0.6, 0.6]))
        .chain(std::iter::once((result, [0.85, 0.1, 0.1])))
    {
        let edges = picture::mesh_edges(&m.positions, &m.triangles, false);
        picture::draw_edges(&mut canvas, &place(m), &edges, 1, colour);
    }
    canvas
}

node! {
    /// N-way as-rigid-as-possible interpolation of N deformed copies of one triangle mesh:
    /// each triangle's affine map from the reference is polar-decomposed, the rotation
    /// angles (kept consistent across copies and neighbouring triangles) and the stretches
    /// are blended linearly with the weights, and the vertices are recovered by a
    /// least-squares (Poisson) solve factored once.
    pub mod nway_arap = "morph.nway_arap", cites CITE_NWAY_ARAP;
    params {
        /// One weight per copy (≥ 0, not all 0; normalised); empty: equal weights.
        weights: Vec<f64> = vec![], min = 0.0;
        /// Largest side of the picture, px.
        picture_size: usize = 512, min = 32, max = 8192;
    }
    inputs {
        /// The reference mesh (its positions are the rest shape; x, y used).
        reference: Mesh,
        /// The N deformed copies (the reference's triangles, moved vertices).
        copies: Vec<Mesh>,
    }
    outputs {
        /// The interpolated mesh (the reference's triangles, z = 0).
        mesh: Mesh,
        /// The copies (grey) and the interpolated mesh (red).
        picture: Image,
    }
    run(_ctx, p, inp) {
        let reference = tri_mesh(inp.reference);
        let copies: Vec<TriMesh> = inp.copies.iter().map(|m| tri_mesh(m)).collect();
        for (i, c) in copies.iter().enumerate() {
            if c.triangles != reference.triangles {
                return Err(NodeError::input(&format!("copies[{i}]"), "its triangles are not the reference's"));
            }
        }
        let w = weights_or_equal(&p.weights, copies.len())?;
        let renames = pairs(&[]);
        let names = Names { renames: &renames, params: &["weights"] };
        let err = |e: RegisterError| node_err(e, &names);
        let positions: Vec<Vec<[f64; 2]>> = copies.iter().map(|c| c.positions.clone()).collect();
        let solver = NwayArap::new(&reference, &positions).map_err(err)?;
        let out = solver.interpolate(&w).map_err(err)?;
        let result = TriMesh { positions: out, triangles: reference.triangles.clone() };
        let mesh = Mesh {
            positions: result.positions.iter().map(|p| [p[0] as f32, p[1] as f32, 0.0]).collect(),
            triangles: result.triangles.clone(),
            ..Default::default()
        };
        Ok(Outputs { mesh, picture: image(wireframes(&copies, &result, p.picture_size)) })
    }
}
