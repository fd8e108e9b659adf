//! `warp.apply`: any [`Warp`] applied to an image by backward mapping.

use inkgraph_graph::{choice, node, Image, NodeError};
use inkgraph_raster::{Filter, Raster};
use inkgraph_register::quadratic::{inverse_map, NewtonOptions};
use inkgraph_register::warp::{
    warp_by_field, warp_by_map, warp_by_mesh, Outside, TriMesh, WarpOptions, Warped,
};
use inkgraph_register::RegisterError;

use super::errors::{node_err, pairs, Names};
use super::{image, raster, MeshLayer, Warp, WarpKind};

/// `warp` applied to `src` (and its `mask`): the image in the warp's target frame and its
/// coverage, and how many target pixels had no source (the quadratic's Newton inverse
/// failed). `layer` picks one mesh of a layered warp (all of them, back to front, when
/// `None`).
pub(super) fn apply_warp(
    src: &Raster,
    mask: Option<&Raster>,
    warp: &Warp,
    opts: &WarpOptions,
    layer: Option<usize>,
) -> Result<(Warped, usize), RegisterError> {
    let (w, h) = (warp.width, warp.height);
    match &warp.kind {
        WarpKind::Meshes(layers) => {
            let picked: Vec<&MeshLayer> = match layer {
                None => layers.iter().collect(),
                Some(k) => vec![layers.get(k).ok_or_else(|| RegisterError::Invalid {
                    input: "layer".into(),
                    detail: format!("layer {k} of a warp with {} layer(s)", layers.len()),
                })?],
            };
            let (rest, deformed) = combined(&picked);
            Ok((warp_by_mesh(src, mask, &rest, &deformed, w, h, opts)?, 0))
        }
        WarpKind::Quadratic(d) => {
            d.validate("warp")?;
            let inv = inverse_map(d, w, h, NewtonOptions::default());
            let out = warp_by_map(src, mask, w, h, opts, |x, y| {
                let p = inv.source[y * w + x];
                (!p[0].is_nan()).then_some([p[0] as f32, p[1] as f32])
            })?;
            Ok((out, inv.failed.len()))
        }
        WarpKind::Field(f) => Ok((warp_by_field(src, mask, f, opts)?, 0)),
    }
}

/// The layers' meshes as one (later layers' triangles last, so they cover earlier ones).
fn combined(layers: &[&MeshLayer]) -> (TriMesh, Vec<[f64; 2]>) {
    let mut rest = TriMesh {
        positions: Vec::new(),
        triangles: Vec::new(),
    };
    let mut deformed = Vec::new();
    for l in layers {
        let base = rest.positions.len() as u32;
        rest.positions.extend_from_slice(&l.rest);
        deformed.extend_from_slice(&l.deformed);
        rest.triangles
            .extend(l.triangles.iter().map(|t| t.map(|i| i + base)));
    }
    (rest, deformed)
}

/// The warped image composited over white paper by its coverage (for pictures).
pub(super) fn over_white(w: &Warped) -> Raster {
    let (img, cov) = (&w.image, &w.coverage);
    Raster::from_fn(img.width, img.height, img.channels, |x, y, p| {
        let c = cov.get(x, y, 0);
        for (k, v) in p.iter_mut().enumerate() {
            *v = c * img.get(x, y, k) + (1.0 - c);
        }
    })
}

choice! {
    /// Reconstruction filter of a warp.
    pub enum FilterKind {
        /// Bilinear over 2×2 pixels.
        Bilinear = "bilinear",
        /// Catmull-Rom bicubic over 4×4 pixels (may overshoot).
        Bicubic = "bicubic",
    }
}

choice! {
    /// What a warp reads outside the source.
    pub enum OutsideKind {
        /// The border replicated.
        Clamp = "clamp",
        /// Nothing: zero colour and coverage.
        Transparent = "transparent",
    }
}

node! {
    /// Applies a warp to an image by backward mapping: every target pixel reads the source
    /// where the warp sends it back (through the mesh's triangles by barycentric
    /// coordinates, the quadratic's per-pixel Newton inverse, or the field), bilinear or
    /// bicubic. With a mask or an alpha channel, colours are interpolated premultiplied by
    /// the coverage, so nothing outside the shape bleeds in.
    pub mod apply = "warp.apply", cites "utility";
    params {
        /// "bilinear" or "bicubic" (Catmull-Rom).
        filter: FilterKind = FilterKind::Bilinear;
        /// Reads outside the source: "clamp" (the border replicated) or "transparent" (zero coverage).
        outside: OutsideKind = OutsideKind::Clamp;
        /// The image's last channel is alpha (images with 2 or 4 channels).
        alpha: bool = false;
        /// Which mesh of a layered warp (0 = back); -1 applies every layer, later ones on top.
        layer: i64 = -1, min = -1, max = 1000;
    }
    inputs {
        /// The image in the source frame.
        image: Image,
        /// Its mask (1 channel, the image's size, inside where > 0.5), optional.
        mask: Option<Image>,
        /// The warp (from a registration).
        warp: Warp,
    }
    outputs {
        /// The image in the warp's target frame.
        image: Image,
        /// Where the source covers the target (mask · alpha, interpolated), 1 channel.
        coverage: Image,
        /// Figures: size, warp kind, pixels without a source.
        report: serde_json::Value,
    }
    run(_ctx, p, inp) {
        let src = raster(inp.image);
        let mask = inp.mask.map(|m| crate::register::mask(m));
        let ch = src.channels;
        if p.alpha && !(ch == 2 || ch == 4) {
            return Err(NodeError::param("alpha", format!("the image has {ch} channel(s); alpha needs 2 or 4")));
        }
        let opts = WarpOptions {
            filter: match p.filter {
                FilterKind::Bilinear => Filter::Bilinear,
                FilterKind::Bicubic => Filter::Bicubic,
            },
            alpha: p.alpha.then_some(ch - 1),
            outside: match p.outside {
                OutsideKind::Clamp => Outside::Clamp,
                OutsideKind::Transparent => Outside::Transparent,
            },
        };
        let layer = usize::try_from(p.layer).ok();
        let renames = pairs(&[("src", "image"), ("target", "warp"), ("mesh", "warp")]);
        let names = Names { renames: &renames, params: &["layer", "alpha"] };
        let (out, failed) = apply_warp(&src, mask.as_ref(), inp.warp, &opts, layer)
            .map_err(|e| node_err(e, &names))?;
        let report = serde_json::json!({
            "width": inp.warp.width,
            "height": inp.warp.height,
            "kind": inp.warp.kind_name(),
            "pixels_without_source": failed,
        });
        Ok(Outputs { image: image(out.image), coverage: image(out.coverage), report })
    }
}
