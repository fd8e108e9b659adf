//! Expressive 2D rigid bodies (Dvorožňák et al. 2017, thesis ch. 5) as nodes over the
//! `inkgraph-rigid` kernels:
//!
//! - `rigid.simulate`: a RON scene (or a preset) run by rapier2d → trajectory, proxy
//!   frames, events and per-frame states;
//! - `rigid.generate_style`: the artist model with ground truth → style pairs and the
//!   held-out target stylized by the same model;
//! - `rigid.load_exemplars`: drawn PNG frames and a RON manifest → style pairs;
//! - `rigid.analyse`: one quadratic D per exemplar (§5.1) and its residual (§6), each
//!   exemplar its own work item;
//! - `rigid.synthesize`: matching, polar blend, augmentation, damping, stitching,
//!   contact adjustment, residual morph (§5.2, §6) → D-only and D + R frames, the
//!   neighbour table;
//! - `rigid.compare`: silhouette IoU and chamfer distance against ground truth, the
//!   contact sheet and the onion skin.

use inkgraph_graph::value::{Depth, FrameSeqWriter, SeqShape};
use inkgraph_graph::{FrameSeq, Image, NodeError, Registry, RunCtx};
use inkgraph_raster::Raster;

mod analyse;
mod compare;
mod load;
mod simulate;
mod style;
mod synthesize;
pub mod values;

pub use values::{RigidAnalysis, RigidTrajectory, StylePairs, ANALYSIS, PAIRS, TRAJECTORY};

const CITE: &str = "Dvorožňák, Bénard, Barla, Wang, Sýkora: Example-based expressive animation of 2D rigid bodies, ACM ToG 36(4) (SIGGRAPH 2017); thesis ch. 5";
const CITE_SIM: &str = "Dvorožňák et al. 2017 (thesis ch. 5 §4: rigid-body simulation, events as key poses); simulation by rapier2d";
const CITE_ANALYSIS: &str = "Dvorožňák et al. 2017 (thesis ch. 5 §5.1 quadratic deformation after Müller et al. 2005, §6 residual)";
const CITE_SYNTH: &str = "Dvorožňák et al. 2017 (thesis ch. 5 §5.2 matching, polar blend, augmentation, damping; §6 residual n-way morph after Lee et al. 1998 with Glocker et al. 2008 registration, stitching, contact adjustment)";

/// A kernel error as a node error on `what` (a param or port).
fn kernel_err(e: inkgraph_rigid::RigidError) -> NodeError {
    use inkgraph_rigid::RigidError as E;
    match &e {
        E::Parse(_) | E::Invalid { .. } | E::NonConvex { .. } | E::Overlap { .. } => {
            NodeError::param("scene", e)
        }
        E::Exemplar { .. } => NodeError::input("pairs", e),
        E::Register { .. } => NodeError::other(e.to_string()),
    }
}

/// One-channel rasters as an 8-bit frame sequence.
fn write_frames(ctx: &RunCtx, frames: &[Raster]) -> Result<FrameSeq, NodeError> {
    let (w, h) = frames.first().map_or((1, 1), |f| (f.width, f.height));
    let mut out = FrameSeqWriter::new(
        ctx.blobs.clone(),
        SeqShape::new(w as u32, h as u32, 1, Depth::U8),
    );
    for f in frames {
        out.push(&to_u8(f))?;
    }
    Ok(out.finish()?)
}

/// A raster as an 8-bit image.
fn to_u8(r: &Raster) -> Image {
    Image::from_u8(
        r.width as u32,
        r.height as u32,
        r.channels as u8,
        r.data
            .iter()
            .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
            .collect(),
    )
}

/// Every frame of a sequence as one grey raster.
fn read_frames(seq: &FrameSeq, port: &str) -> Result<Vec<Raster>, NodeError> {
    let mut r = seq.reader();
    (0..seq.len)
        .map(|i| {
            let img = r.frame(i).map_err(|e| NodeError::input(port, e))?;
            Ok(inkgraph_rigid::analysis::grey(
                &crate::convert::raster_from_image(&img),
            ))
        })
        .collect()
}

pub fn register(reg: &mut Registry) {
    reg.register_type(TRAJECTORY.0, "A rigid-body simulation: the scene, per-frame centroid, velocity, trajectory direction δ, rotation α and angle of every body, and the contact events (thesis ch. 5 §4).", values::decode_trajectory, None);
    reg.register_type(PAIRS.0, "Style pairs: source simulations and drawn exemplar frames, each naming its source, frame and body (thesis ch. 5 §3).", values::decode_pairs, None);
    reg.register_type(
        ANALYSIS.0,
        "Style pairs with one quadratic deformation D per exemplar (thesis ch. 5 §5.1).",
        values::decode_analysis,
        None,
    );
    reg.register(simulate::simulate::Node)
        .register(style::generate_style::Node)
        .register(load::load_exemplars::Node)
        .register(analyse::analyse::Node)
        .register(synthesize::synthesize::Node)
        .register(compare::compare::Node);
}
