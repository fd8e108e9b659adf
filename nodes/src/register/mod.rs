//! Registration and morphing as nodes over the `inkgraph-register` kernels.
//!
//! - `register.arap`, `register.arap_layered`: ARAP image registration (Sýkora et al.
//!   2009; the layered variant of ToonSynth §3.1), with pins and junctions;
//! - `register.quadratic`: one quadratic deformation (rigid bodies §5.1, Müller et al.
//!   2005) and the target rectified by it (§6);
//! - `register.dense`: dense deformable registration (Glocker et al. 2008), demons as the
//!   ablation;
//! - `morph.nway` (Lee, Wolberg, Shin 1998) and `morph.nway_arap` (Baxter, Barla, Anjyo
//!   2009);
//! - `warp.apply`: any [`Warp`] applied to an image, with masks and alpha;
//! - `register.example`, `register.example_layered`: generated pencil drawings and
//!   textured images under known warps.
//!
//! Every registration outputs its [`Warp`] and pictures: the source's ink over the target
//! before and after, the deformed lattice over the target, or the field as a colour wheel.

use inkgraph_graph::{Image, NodeError, Registry};
use inkgraph_raster::Raster;

mod apply;
mod errors;
mod example;
mod morph;
mod registration;
#[cfg(test)]
mod tests;
pub mod values;

pub use values::{MeshLayer, Warp, WarpKind, WARP};

const CITE_ARAP: &str = "Sýkora, Dingliana, Collins: As-rigid-as-possible image registration for hand-drawn cartoon animations, NPAR 2009 (§3)";
const CITE_LAYERED: &str = "Sýkora et al., NPAR 2009; layered meshes joined at junctions after Dvorožňák et al.: ToonSynth, thesis ch. 6 §3.1";
const CITE_QUADRATIC: &str = "Dvorožňák et al.: expressive rigid bodies, thesis ch. 5 §5.1 and §6 (quadratic deformation after Müller, Heidelberger, Teschner, Gross: Meshless deformations based on shape matching, SIGGRAPH 2005 §4.3)";
const CITE_DENSE: &str = "Glocker, Komodakis, Tziritas, Navab, Paragios: Dense image registration through MRFs and efficient linear programming, Medical Image Analysis 12(6), 2008; demons: Thirion 1998";
const CITE_MORPH: &str =
    "Lee, Wolberg, Shin: Polymorph: morphing among multiple images, IEEE CG&A 18(1), 1998";
const CITE_NWAY_ARAP: &str = "Baxter, Barla, Anjyo: N-way morphing for 2D animation, Computer Animation and Virtual Worlds 20(2-3), 2009";

/// Pixels per image pixel in the pictures.
const PICTURE_SCALE: usize = 2;

/// The image's values as a raster.
fn raster(img: &Image) -> Raster {
    crate::convert::raster_from_image(img)
}

/// A raster as an `f32` image.
fn image(r: Raster) -> Image {
    crate::convert::image_from_raster(r)
}

/// What registration compares: one grey channel (the luminance of RGB, alpha dropped).
fn grey(img: &Image) -> Raster {
    let r = raster(img);
    match r.channels {
        1 => r,
        2 => r.select_channels(&[0]),
        _ => r.select_channels(&[0, 1, 2]).luminance(),
    }
}

/// A mask image as one channel: itself if grey, its alpha if it has one, else its
/// luminance. Inside where > 0.5.
fn mask(img: &Image) -> Raster {
    let r = raster(img);
    match r.channels {
        1 => r,
        2 => r.select_channels(&[1]),
        4 => r.select_channels(&[3]),
        _ => r.luminance(),
    }
}

/// A flat list param in groups of `n` numbers, or an error naming it.
fn groups<'a>(
    param: &str,
    v: &'a [f64],
    n: usize,
    what: &str,
) -> Result<Vec<&'a [f64]>, NodeError> {
    if !v.len().is_multiple_of(n) {
        return Err(NodeError::param(
            param,
            format!("{} numbers are not groups of {n} ({what})", v.len()),
        ));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(NodeError::param(param, format!("{x} is not finite")));
    }
    Ok(v.chunks_exact(n).collect())
}

pub fn register(reg: &mut Registry) {
    reg.register_type(
        WARP.0,
        "A map from a source image into a target frame: ARAP meshes (one per layer), a quadratic deformation D, or a dense displacement field (Sýkora et al. 2009, Müller et al. 2005, Glocker et al. 2008).",
        values::decode_warp,
        None,
    );
    reg.register(example::example::Node)
        .register(example::example_layered::Node)
        .register(registration::arap::Node)
        .register(registration::arap_layered::Node)
        .register(registration::quadratic::Node)
        .register(registration::dense::Node)
        .register(morph::nway::Node)
        .register(morph::nway_arap::Node)
        .register(apply::apply::Node);
}
