//! `io.load_frames` as an item-parallel op: a farm loads each chunk of an
//! image sequence in its own work item. Frame `j` of the output is file
//! `from + j * step` of the sorted glob (the same frames, shape and bytes as
//! the whole-node load). Videos are not split: their length is only known
//! once decoded.

use inkgraph_graph::plan::expand_files;
use inkgraph_graph::value::{Depth, SeqShape};
use inkgraph_graph::{FrameRange, Image, ItemFrames, ItemQuery, NodeError, RunCtx, SeqInfo};
use rayon::prelude::*;

use super::{image_file, load_frames::Params as LoadFramesParams, video};

/// The files of the output frames, in order, honouring `--frames`, `step` and `max_frames`.
fn frame_files(
    p: &LoadFramesParams,
    frames: Option<FrameRange>,
    max_frames: usize,
) -> Option<(usize, Vec<std::path::PathBuf>)> {
    let path = p.path.as_path();
    if video::is_video(path) {
        return None;
    }
    let files = expand_files(path).ok()?;
    let (from, to) = frames.map_or((0, None), |r| (r.start, Some(r.end)));
    let end = to.unwrap_or(files.len());
    if from >= files.len() || end > files.len() || from >= end {
        return None;
    }
    let limit = if p.max_frames == 0 {
        max_frames
    } else {
        p.max_frames.min(max_frames)
    };
    let picked: Vec<_> = files
        .into_iter()
        .take(end)
        .skip(from)
        .step_by(p.step.max(1) as usize)
        .take(limit)
        .collect();
    (!picked.is_empty()).then_some((from, picked))
}

pub(super) fn seq_info(p: &LoadFramesParams, q: &ItemQuery) -> Option<SeqInfo> {
    let (_, files) = frame_files(p, q.frames, q.limits.max_frames)?;
    Some(SeqInfo {
        len: files.len(),
        chunk_frames: SeqShape::new(1, 1, 1, Depth::U8).chunk_frames,
    })
}

pub(super) fn run_frames(
    ctx: &RunCtx,
    p: &LoadFramesParams,
    from: usize,
    to: usize,
) -> Result<ItemFrames, NodeError> {
    let (first, files) = frame_files(p, ctx.frames, ctx.limits.max_frames).ok_or_else(|| {
        NodeError::param(
            "path",
            "the image sequence changed since the job was planned (or is a video)",
        )
    })?;
    let step = p.step.max(1) as usize;
    let index = |j: usize| first + j * step;
    let read = |j: usize| -> Result<Image, NodeError> {
        ctx.check_cancel()?;
        let f = &files[j];
        let img =
            image_file::read_image(f, &ctx.limits).map_err(|e| NodeError::frame(index(j), e))?;
        image_file::crop(&img, &p.crop, "crop")
    };
    // The sequence's shape is the first frame's, as in the whole-node load.
    let head = read(0)?;
    let shape = SeqShape::new(head.width, head.height, head.channels, p.depth.into());
    let to = to.min(files.len());
    let frames = (from..to)
        .into_par_iter()
        .map(|j| {
            let img = if j == 0 { head.clone() } else { read(j)? };
            if (img.width, img.height, img.channels) != (shape.width, shape.height, shape.channels)
            {
                return Err(NodeError::frame(
                    index(j),
                    format!(
                        "{}: frame is {}x{}x{}, the sequence is {}x{}x{}",
                        files[j].display(),
                        img.width,
                        img.height,
                        img.channels,
                        shape.width,
                        shape.height,
                        shape.channels
                    ),
                ));
            }
            Ok(img)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(ItemFrames { shape, frames })
}
