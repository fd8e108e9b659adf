//! Time-lapse painting decomposition (Tan, Dvorožňák, Sýkora & Gingold,
//! SIGGRAPH 2015) as nodes over the `inkgraph-timelapse` (cleaning) and
//! `inkgraph-layers` (decomposition, store, edits) kernels.
//!
//! Videos stream through the engine's chunked [`FrameSeq`]: frame-major stages
//! (colour correction, keyframes, albedo) read one chunk at a time, temporal
//! stages (interpolation, occlusion repair, bilateral, L0) work on one spatial
//! tile over all frames at a time. Lab thresholds are in OpenCV 8-bit Lab units
//! (L scaled to 0..255, a and b offset by +128), as in the paper's Table 1.

pub mod clean;
pub mod fused;
pub mod generate;
pub mod keys;
pub mod layers;

use inkgraph_graph::value::{Depth, SeqShape, TileSeqWriter};
use inkgraph_graph::{FrameSeq, NodeError, Registry, RunCtx};
use inkgraph_timelapse::{TimeTile, TimelapseError};

pub use crate::convert::{frame_from_image, image_from_frame};

/// Storage depth of intermediate cleaned sequences (16 bits: no visible
/// quantization between stages, half the bytes of f32).
pub const STAGE_DEPTH: Depth = Depth::U16;

/// A kernel error of frame `frame`, or of the node when `None`.
pub fn tl_err(e: TimelapseError, frame: Option<usize>) -> NodeError {
    match (e, frame) {
        (
            TimelapseError::ParamOutOfRange {
                param,
                value,
                range,
            },
            _,
        ) => NodeError::param(param, format!("{value} is out of range {range}")),
        (e, Some(frame)) => NodeError::Frame {
            frame,
            message: e.to_string(),
        },
        (e, None) => NodeError::other(e.to_string()),
    }
}

/// Check a sequence is RGB(A) and return its shape for a 3-channel output.
pub fn rgb_shape(seq: &FrameSeq, port: &str) -> Result<SeqShape, NodeError> {
    if seq.shape.channels < 3 {
        return Err(NodeError::input(
            port,
            format!(
                "expected RGB frames, found {} channel(s)",
                seq.shape.channels
            ),
        ));
    }
    Ok(SeqShape {
        channels: 3,
        depth: STAGE_DEPTH,
        ..seq.shape
    })
}

/// Run a temporal kernel over every spatial tile of `seq` (all frames at once
/// per tile: pixel-major), writing the result tile by tile. Tiles run one after
/// the other; each kernel is data-parallel inside its tile.
pub fn map_tiles(
    ctx: &RunCtx,
    seq: &FrameSeq,
    f: impl Fn(&mut TimeTile) -> Result<(), NodeError>,
) -> Result<FrameSeq, NodeError> {
    let shape = rgb_shape(seq, "frames")?;
    let writer = TileSeqWriter::new(ctx.blobs.clone(), shape, seq.len);
    let n = shape.tile_count();
    for t in 0..n {
        ctx.check_cancel()?;
        let series = seq.tile_series(t, 0, seq.len)?;
        let rect = series.rect;
        let mut pm = series.pixel_major();
        if series.channels != 3 {
            pm = pm
                .chunks_exact(series.channels)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect();
        }
        let ids: Vec<usize> = (0..rect.3 as usize)
            .flat_map(|y| {
                (0..rect.2 as usize).map(move |x| {
                    (rect.1 as usize + y) * shape.width as usize + rect.0 as usize + x
                })
            })
            .collect();
        let mut tile = TimeTile::new(ids, seq.len, pm).map_err(|e| tl_err(e, None))?;
        f(&mut tile)?;
        let out = inkgraph_graph::value::TileSeries::from_pixel_major(rect, seq.len, 3, &tile.data);
        writer.put_tile(t, &out)?;
        ctx.progress(t as u64 + 1, n as u64);
    }
    Ok(writer.finish()?)
}

/// Register the time-lapse nodes and value types.
pub fn register(reg: &mut Registry) {
    keys::register_types(reg);
    generate::register(reg);
    clean::register(reg);
    fused::register(reg);
    layers::register(reg);
}
