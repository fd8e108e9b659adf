//! The registration nodes: ARAP (one lattice, or one per layer), quadratic, dense.

use inkgraph_graph::{choice, node, Image, Mesh, NodeError};
use inkgraph_raster::{Filter, Raster};
use inkgraph_register::arap::{
    self as ra, ArapParams, Junction, Layer, Pin, Prefilter, PushParams, RegisteredLattice,
};
use inkgraph_register::dense::demons::{register_demons_with_progress, DemonsParams};
use inkgraph_register::dense::{register_dense_with_progress, DenseParams};
use inkgraph_register::picture;
use inkgraph_register::quadratic::{self as rq, QuadraticParams};
use inkgraph_register::warp::{Field, WarpOptions};
use inkgraph_register::RegisterError;

use super::apply::{apply_warp, over_white};
use super::errors::{node_err, pairs, Names};
use super::{grey, groups, image, mask, MeshLayer, Warp, WarpKind, PICTURE_SCALE};
use super::{CITE_ARAP, CITE_DENSE, CITE_LAYERED, CITE_QUADRATIC};

choice! {
    /// What block matching compares.
    pub enum PrefilterKind {
        /// A distance transform of the ink (line drawings; Felzenszwalb–Huttenlocher).
        Distance = "distance",
        /// A Gaussian blur (σ 1.5 px).
        Blur = "blur",
        /// The intensities themselves (textured images).
        Intensity = "intensity",
    }
}

fn prefilter(k: PrefilterKind) -> Prefilter {
    match k {
        PrefilterKind::Distance => Prefilter::default(),
        PrefilterKind::Blur => Prefilter::Blur { sigma: 1.5 },
        PrefilterKind::Intensity => Prefilter::Intensity,
    }
}

/// The params every ARAP node shares, as the kernel's.
#[allow(clippy::too_many_arguments)]
fn arap_params(
    spacing: usize,
    levels: usize,
    iterations: usize,
    rigidity: usize,
    block: usize,
    radius: usize,
    pre: PrefilterKind,
) -> ArapParams {
    let d = ArapParams::default();
    ArapParams {
        spacing,
        push: PushParams {
            prefilter: prefilter(pre),
            levels,
            iterations,
            block,
            radius,
            ..d.push
        },
        rigidity,
        ..d
    }
}

/// A registered lattice as one mesh layer of a warp.
fn mesh_layer(r: &RegisteredLattice) -> MeshLayer {
    let (rest, deformed, tris) = r.mesh();
    MeshLayer {
        rest: rest.to_vec(),
        deformed: deformed.to_vec(),
        triangles: tris.iter().map(|t| t.map(|i| i as u32)).collect(),
    }
}

/// A mesh layer as an engine mesh: `positions` are `pos` (z = 0), `uvs` the rest
/// positions over the source size (y down).
fn engine_mesh(l: &MeshLayer, pos: &[[f64; 2]], w: usize, h: usize) -> Mesh {
    Mesh {
        positions: pos
            .iter()
            .map(|p| [p[0] as f32, p[1] as f32, 0.0])
            .collect(),
        triangles: l.triangles.clone(),
        uvs: Some(
            l.rest
                .iter()
                .map(|p| [p[0] as f32 / w as f32, p[1] as f32 / h as f32])
                .collect(),
        ),
        ..Default::default()
    }
}

/// Lattice colours per layer (blue, green, orange, purple, then again).
const LAYER_COLOURS: [[f32; 3]; 4] = [
    [0.1, 0.3, 0.9],
    [0.1, 0.65, 0.2],
    [0.95, 0.5, 0.05],
    [0.6, 0.2, 0.7],
];

/// The deformed lattices (their squares) over the target.
fn lattice_picture(target: &Raster, layers: &[MeshLayer]) -> Image {
    let blank = Raster::filled(target.width, target.height, &[1.0]);
    let mut canvas = picture::overlay(target, &blank, PICTURE_SCALE);
    for (k, l) in layers.iter().enumerate() {
        let edges = picture::mesh_edges(&l.rest, &l.triangles, true);
        let colour = LAYER_COLOURS[k % LAYER_COLOURS.len()];
        picture::draw_edges(&mut canvas, &l.deformed, &edges, PICTURE_SCALE, colour);
    }
    image(canvas)
}

/// The source's ink over the target before (as it is) and after (through the warp).
fn before_after(
    source: &Raster,
    target: &Raster,
    warp: &Warp,
    names: &Names,
) -> Result<(Image, Image), NodeError> {
    let before = picture::overlay(target, source, PICTURE_SCALE);
    let (warped, _) = apply_warp(source, None, warp, &WarpOptions::default(), None)
        .map_err(|e| node_err(e, names))?;
    let after = picture::overlay(target, &over_white(&warped), PICTURE_SCALE);
    Ok((image(before), image(after)))
}

/// Pins `x, y, to_x, to_y` of one layer.
fn pins4(v: &[f64], layer: usize) -> Result<Vec<Pin>, NodeError> {
    Ok(groups("pins", v, 4, "x, y, to_x, to_y")?
        .into_iter()
        .map(|g| Pin {
            layer,
            at: [g[0], g[1]],
            to: [g[2], g[3]],
        })
        .collect())
}

/// The whole-number layer index of a pin or junction, or an error naming `param`.
fn layer_index(param: &str, v: f64, layers: usize) -> Result<usize, NodeError> {
    if v.fract() != 0.0 || v < 0.0 || v as usize >= layers {
        return Err(NodeError::param(
            param,
            format!("layer {v} is not one of 0..{layers}"),
        ));
    }
    Ok(v as usize)
}

const ARAP_PARAMS: &[&str] = &[
    "spacing",
    "levels",
    "iterations",
    "rigidity",
    "block",
    "radius",
    "prefilter",
    "pins",
    "junctions",
];

node! {
    /// As-rigid-as-possible image registration: the source shape (its mask) embedded in a
    /// lattice of control points; pushing (block matching of each point's neighbourhood in
    /// the target, the search radius shrinking over the iterations) alternates with
    /// regularization (each lattice square fitted to a rigid transform, shared corners
    /// averaged), coarse to fine. Pins override pushing for the squares holding them.
    pub mod arap = "register.arap", cites CITE_ARAP;
    params {
        /// Lattice square side, px (at most the shape's smaller side).
        spacing: usize = 16, min = 2, max = 512;
        /// Pyramid levels (fewer if the image is small).
        levels: usize = 3, min = 1, max = 8;
        /// Push/regularize iterations per level.
        iterations: usize = 20, min = 1, max = 1000;
        /// Regularization rounds per push (more is stiffer).
        rigidity: usize = 10, min = 1, max = 1000;
        /// Block half-size, px of each level.
        block: usize = 5, min = 1, max = 64;
        /// Search radius at the coarsest level, px of that level.
        radius: usize = 6, min = 1, max = 64;
        /// What the coarse levels compare: "distance" (distance transform, line drawings), "blur" or "intensity"; the finest level compares intensities.
        prefilter: PrefilterKind = PrefilterKind::Distance;
        /// Manual pins, 4 numbers each: source x, y, target x, y (px).
        pins: Vec<f64> = vec![];
    }
    inputs {
        /// The source drawing.
        source: Image,
        /// The source shape (1 channel or alpha, inside where > 0.5).
        mask: Image,
        /// The target frame (the source's size).
        target: Image,
    }
    outputs {
        /// The registration as a warp (the deformed lattice).
        warp: Warp,
        /// The deformed lattice as a mesh in target px (uvs: rest position over the source size).
        mesh: Mesh,
        /// The rest lattice as a mesh in source px (same triangles).
        rest: Mesh,
        /// The source's ink (red) over the target before registration.
        before: Image,
        /// The source warped onto the target (red) over the target.
        after: Image,
        /// The deformed lattice over the target.
        lattice: Image,
    }
    run(ctx, p, inp) {
        let (s, m, t) = (grey(inp.source), mask(inp.mask), grey(inp.target));
        let params = arap_params(p.spacing, p.levels, p.iterations, p.rigidity, p.block, p.radius, p.prefilter);
        let pins = pins4(&p.pins, 0)?;
        let renames = pairs(&[]);
        let names = Names { renames: &renames, params: ARAP_PARAMS };
        let layer = Layer { source: &s, mask: &m, target: &t };
        let reg = ra::register_layered_with_progress(&[layer], &[], &params, &pins, &|d, n| ctx.progress(d, n))
            .map_err(|e| node_err(e, &names))?
            .remove(0);
        let l = mesh_layer(&reg);
        let (w, h) = t.size();
        let mesh = engine_mesh(&l, &l.deformed, s.width, s.height);
        let rest = engine_mesh(&l, &l.rest, s.width, s.height);
        let lattice = lattice_picture(&t, std::slice::from_ref(&l));
        let warp = Warp { width: w, height: h, kind: WarpKind::Meshes(vec![l]) };
        let (before, after) = before_after(&s, &t, &warp, &names)?;
        Ok(Outputs { warp, mesh, rest, before, after, lattice })
    }
}

/// Junctions `a, b, x, y`.
fn junctions(v: &[f64], layers: usize) -> Result<Vec<Junction>, NodeError> {
    groups("junctions", v, 4, "layer a, layer b, x, y")?
        .into_iter()
        .map(|g| {
            Ok(Junction {
                a: layer_index("junctions", g[0], layers)?,
                b: layer_index("junctions", g[1], layers)?,
                at: [g[2], g[3]],
            })
        })
        .collect()
}

/// Pins `layer, x, y, to_x, to_y`.
fn pins5(v: &[f64], layers: usize) -> Result<Vec<Pin>, NodeError> {
    groups("pins", v, 5, "layer, x, y, to_x, to_y")?
        .into_iter()
        .map(|g| {
            Ok(Pin {
                layer: layer_index("pins", g[0], layers)?,
                at: [g[1], g[2]],
                to: [g[3], g[4]],
            })
        })
        .collect()
}

node! {
    /// Layered ARAP registration: one lattice per layer (back to front), each pushed only
    /// by its own layer's pixels inside its mask, so an occluding layer does not drag the
    /// one behind it; the lattices are joined at junctions (soft point constraints).
    pub mod arap_layered = "register.arap_layered", cites CITE_LAYERED, version(2);
    params {
        /// Lattice square side, px (at most each shape's smaller side).
        spacing: usize = 16, min = 2, max = 512;
        /// Pyramid levels (fewer if the image is small).
        levels: usize = 3, min = 1, max = 8;
        /// Push/regularize iterations per level.
        iterations: usize = 20, min = 1, max = 1000;
        /// Regularization rounds per push (more is stiffer).
        rigidity: usize = 10, min = 1, max = 1000;
        /// Block half-size, px of each level.
        block: usize = 5, min = 1, max = 64;
        /// Search radius at the coarsest level, px of that level.
        radius: usize = 6, min = 1, max = 64;
        /// What the coarse levels compare: "distance", "blur" or "intensity".
        prefilter: PrefilterKind = PrefilterKind::Distance;
        /// Manual pins, 5 numbers each: layer, source x, y, target x, y (px).
        pins: Vec<f64> = vec![];
        /// Junctions, 4 numbers each: layer a, layer b, source x, y (a point in both lattices that both must move alike).
        junctions: Vec<f64> = vec![];
        /// A layer's blocks ignore the target pixels that the layers in front cover at their meshes, and their SSD is the mean over the pixels counted; without junctions the layers are registered front to back (false: every layer matches the whole target, ToonSynth's form).
        occlusion: bool = true;
    }
    inputs {
        /// Each layer's drawing, back to front (all the target's size).
        sources: Vec<Image>,
        /// Each layer's shape, in the order of `sources`.
        masks: Vec<Image>,
        /// The target frame (the composite of all layers).
        target: Image,
    }
    outputs {
        /// The registration as a warp: one deformed lattice per layer.
        warp: Warp,
        /// The layers' ink (red) over the target before registration.
        before: Image,
        /// Each layer warped onto the target, later layers on top (red), over the target.
        after: Image,
        /// The deformed lattices over the target (back layer blue, then green, orange, purple).
        lattice: Image,
    }
    run(ctx, p, inp) {
        let n = inp.sources.len();
        if inp.masks.len() != n {
            return Err(NodeError::input("masks", format!("{} mask(s) for {n} source(s)", inp.masks.len())));
        }
        let sources: Vec<Raster> = inp.sources.iter().map(|i| grey(i)).collect();
        let masks: Vec<Raster> = inp.masks.iter().map(|i| mask(i)).collect();
        let t = grey(inp.target);
        let params = ArapParams {
            occlusion: p.occlusion,
            ..arap_params(p.spacing, p.levels, p.iterations, p.rigidity, p.block, p.radius, p.prefilter)
        };
        let pins = pins5(&p.pins, n)?;
        let joins = junctions(&p.junctions, n)?;
        let mut renames = Vec::new();
        for k in 0..n {
            for (a, b) in [("source", "sources"), ("mask", "masks")] {
                let port = if n > 1 { format!("{b}[{k}]") } else { b.to_string() };
                renames.push((format!("layers[{k}].{a}"), port.clone()));
                if n == 1 {
                    renames.push((a.to_string(), port));
                }
            }
            renames.push((format!("layers[{k}].target"), "target".to_string()));
        }
        let names = Names { renames: &renames, params: ARAP_PARAMS };
        let layers: Vec<Layer> = sources.iter().zip(&masks).map(|(s, m)| Layer { source: s, mask: m, target: &t }).collect();
        let regs = ra::register_layered_with_progress(&layers, &joins, &params, &pins, &|d, k| ctx.progress(d, k))
            .map_err(|e| node_err(e, &names))?;
        let meshes: Vec<MeshLayer> = regs.iter().map(mesh_layer).collect();
        let lattice = lattice_picture(&t, &meshes);
        let (w, h) = t.size();
        let warp = Warp { width: w, height: h, kind: WarpKind::Meshes(meshes) };
        let (before, after) = layered_before_after(&sources, &masks, &t, &warp, &names)?;
        Ok(Outputs { warp, before, after, lattice })
    }
}

/// The layers' ink before and after, each layer warped by its own mesh and composited
/// back to front by its coverage.
fn layered_before_after(
    sources: &[Raster],
    masks: &[Raster],
    target: &Raster,
    warp: &Warp,
    names: &Names,
) -> Result<(Image, Image), NodeError> {
    let (w, h) = target.size();
    let mut src = Raster::filled(w, h, &[1.0]);
    let mut out = Raster::filled(w, h, &[1.0]);
    for (k, (s, m)) in sources.iter().zip(masks).enumerate() {
        let (warped, _) = apply_warp(s, Some(m), warp, &WarpOptions::default(), Some(k))
            .map_err(|e| node_err(e, names))?;
        for i in 0..w * h {
            if m.data[i] > 0.5 {
                src.data[i] = s.data[i];
            }
            let c = warped.coverage.data[i];
            out.data[i] = c * warped.image.data[i] + (1.0 - c) * out.data[i];
        }
    }
    let before = picture::overlay(target, &src, PICTURE_SCALE);
    let after = picture::overlay(target, &out, PICTURE_SCALE);
    Ok((image(before), image(after)))
}

node! {
    /// Quadratic registration: the ARAP push loop with one quadratic deformation
    /// x' = A p + Q p² + m·xy + t (12 parameters) as the regularizer, fitted by least
    /// squares to the pushed control points in extended coordinates (x, y, x², y², xy, 1).
    /// Outputs D (2×6) and the target rectified by D (residual extraction, §6).
    pub mod quadratic = "register.quadratic", cites CITE_QUADRATIC, version(2);
    params {
        /// Control point spacing, px.
        spacing: usize = 5, min = 2, max = 512;
        /// Pyramid levels (fewer if the image is small).
        levels: usize = 3, min = 1, max = 8;
        /// Push/fit iterations per level.
        iterations: usize = 8, min = 1, max = 1000;
        /// Levenberg–Marquardt steps of the direct refinement of D on the intensities after the push/fit loop (0: the loop alone, the paper's form; not run with pins).
        direct: usize = 20, min = 0, max = 1000;
        /// What the coarse levels compare: "distance", "blur" or "intensity".
        prefilter: PrefilterKind = PrefilterKind::Distance;
        /// Manual pins, 4 numbers each: source x, y, target x, y (px).
        pins: Vec<f64> = vec![];
    }
    inputs {
        /// The source drawing.
        source: Image,
        /// The source shape (1 channel or alpha, inside where > 0.5).
        mask: Image,
        /// The target frame (the source's size).
        target: Image,
    }
    outputs {
        /// The registration as a warp (D, applied through its Newton inverse).
        warp: Warp,
        /// D as rows over (x, y, x², y², xy, 1), the control points used and the target pixels where D⁻¹ did not converge.
        d: serde_json::Value,
        /// The target rectified by D into the source frame: out(p) = target(D p̃).
        rectified: Image,
        /// The source's ink (red) over the target before registration.
        before: Image,
        /// The source warped by D (red) over the target.
        after: Image,
    }
    run(ctx, p, inp) {
        let (s, m, t) = (grey(inp.source), mask(inp.mask), grey(inp.target));
        let d = QuadraticParams::default();
        let params = QuadraticParams {
            spacing: p.spacing,
            push: PushParams { prefilter: prefilter(p.prefilter), levels: p.levels, iterations: p.iterations, ..d.push },
            direct: p.direct,
            ..d
        };
        let pins: Vec<([f64; 2], [f64; 2])> = pins4(&p.pins, 0)?.into_iter().map(|q| (q.at, q.to)).collect();
        let renames = pairs(&[("points", "mask")]);
        let names = Names { renames: &renames, params: &["spacing", "levels", "iterations", "direct", "prefilter", "pins"] };
        let reg = rq::register_with_progress(&s, &m, &t, &params, &pins, &|a, b| ctx.progress(a, b))
            .map_err(|e| node_err(e, &names))?;
        let rectified = rq::rectify(&crate::register::raster(inp.target), &reg.d, Filter::Bilinear)
            .map_err(|e| node_err(e, &names))?;
        let (w, h) = t.size();
        let warp = Warp { width: w, height: h, kind: WarpKind::Quadratic(reg.d) };
        let (before, after) = before_after(&s, &t, &warp, &names)?;
        let failed = rq::inverse_map(&reg.d, w, h, Default::default()).failed.len();
        let table = serde_json::json!({
            "d": reg.d.d,
            "points": reg.informative.iter().filter(|&&b| b).count(),
            "inverse_failed": failed,
        });
        Ok(Outputs { warp, d: table, rectified: image(rectified), before, after })
    }
}

choice! {
    /// The dense registration method.
    pub enum DenseMethod {
        /// B-spline FFD with discrete labels, TRW-S (Glocker et al. 2008).
        Mrf = "mrf",
        /// Demons (Thirion 1998), the ablation.
        Demons = "demons",
    }
}

node! {
    /// Dense deformable registration: the displacement is a cubic B-spline free-form
    /// deformation on a control grid; each control point takes a discrete displacement
    /// label (unary: local SSD; pairwise: λ‖d_p − d_q‖₁), optimized by TRW-S coarse to fine
    /// with a shrinking label range. "demons" is the ablation.
    pub mod dense = "register.dense", cites CITE_DENSE;
    params {
        /// "mrf" (Glocker et al., TRW-S) or "demons" (the ablation).
        method: DenseMethod = DenseMethod::Mrf;
        /// Control point spacing, px of each level (mrf).
        spacing: usize = 8, min = 2, max = 256;
        /// Pyramid levels.
        levels: usize = 4, min = 1, max = 10;
        /// Labelling rounds per level (mrf).
        rounds: usize = 4, min = 1, max = 100;
        /// Labels per axis and side R, (2R + 1)² labels (mrf).
        label_radius: usize = 2, min = 1, max = 7;
        /// Smoothness weight λ (mrf).
        lambda: f64 = 0.01, min = 0.0, max = 1e6;
        /// Updates per level (demons).
        iterations: usize = 60, min = 1, max = 10000;
        /// Colour wheel saturation length, px (0: the field's largest displacement).
        wheel_max: f64 = 0.0, min = 0.0, max = 1e4;
    }
    inputs {
        /// The source image (moved onto the target).
        source: Image,
        /// The target image (the source's size and channels).
        target: Image,
        /// Where the dissimilarity counts, on the target grid (optional; all pixels).
        mask: Option<Image>,
    }
    outputs {
        /// The field as a warp: target pixel x reads the source at x + d(x).
        warp: Warp,
        /// d as a 2-channel f32 image (dx, dy) on the target grid.
        field: Image,
        /// d as a colour wheel (hue: direction, saturation: length).
        wheel: Image,
        /// The source warped into the target frame.
        warped: Image,
        /// |target − warped| × 4.
        difference: Image,
    }
    run(ctx, p, inp) {
        let (s, t) = (crate::register::raster(inp.source), crate::register::raster(inp.target));
        let m = inp.mask.map(|m| mask(m));
        let renames = pairs(&[("fixed", "target"), ("moving", "source")]);
        let names = Names { renames: &renames, params: &["spacing", "levels", "rounds", "label_radius", "lambda", "iterations"] };
        let progress = |a, b| ctx.progress(a, b);
        let field = dense_field(p, &s, &t, m.as_ref(), &progress).map_err(|e| node_err(e, &names))?;
        dense_outputs(p, &s, &t, field, &names)
    }
}

fn dense_field(
    p: &dense::Params,
    s: &Raster,
    t: &Raster,
    m: Option<&Raster>,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Field, RegisterError> {
    match p.method {
        DenseMethod::Mrf => {
            let params = DenseParams {
                spacing: p.spacing,
                levels: p.levels,
                rounds: p.rounds,
                label_radius: p.label_radius,
                lambda: p.lambda as f32,
                ..DenseParams::default()
            };
            register_dense_with_progress(t, s, m, &params, progress)
        }
        DenseMethod::Demons => {
            let params = DemonsParams {
                levels: p.levels,
                iterations: p.iterations,
                ..DemonsParams::default()
            };
            register_demons_with_progress(t, s, m, &params, progress)
        }
    }
}

fn dense_outputs(
    p: &dense::Params,
    s: &Raster,
    t: &Raster,
    field: Field,
    names: &Names,
) -> Result<dense::Outputs, NodeError> {
    let max = if p.wheel_max > 0.0 {
        p.wheel_max as f32
    } else {
        field.max_norm()
    };
    let wheel = picture::wheel(&field, max);
    let as_image = Raster::from_fn(field.width, field.height, 2, |x, y, px| {
        px.copy_from_slice(&field.at(x, y))
    });
    let warp = Warp {
        width: field.width,
        height: field.height,
        kind: WarpKind::Field(field),
    };
    let (warped, _) = apply_warp(s, None, &warp, &WarpOptions::default(), None)
        .map_err(|e| node_err(e, names))?;
    let difference = Raster::from_fn(t.width, t.height, t.channels, |x, y, px| {
        for (c, v) in px.iter_mut().enumerate() {
            *v = (4.0 * (t.get(x, y, c) - warped.image.get(x, y, c)))
                .abs()
                .min(1.0);
        }
    });
    Ok(dense::Outputs {
        warp,
        field: image(as_image),
        wheel: image(wheel),
        warped: image(warped.image),
        difference: image(difference),
    })
}
