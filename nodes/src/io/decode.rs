//! `io.decode_video`: decode a video held as a `File` value (for example the MP4 that
//! `io.preview` encodes) through the same FFmpeg path as `io.load_frames`, so a graph can
//! take generated frames through a real codec and back without leaving the engine.

use std::sync::atomic::{AtomicU64, Ordering};

use inkgraph_graph::value::{Depth, FileBlob, FrameSeqWriter, SeqShape};
use inkgraph_graph::{node, FrameSeq, NodeError, RunCtx};

use super::video;

node! {
    /// Decode a video file value (e.g. the MP4 of `io.preview`) into RGB8 frames
    /// via the ffmpeg program, exactly as `io.load_frames` decodes a video file.
    pub mod decode_video = "io.decode_video", cites "utility";
    params {
        /// Most frames to decode (0: all).
        max_frames: usize = 0, min = 0;
    }
    inputs { /// An encoded video (mp4, mov, mkv, avi, webm).
        file: FileBlob, }
    outputs { /// The decoded frames, chunked in the store.
        frames: FrameSeq, }
    run(ctx, p, inp) {
        Ok(Outputs { frames: decode(ctx, p, inp.file)? })
    }
}

/// A private scratch file that is removed when dropped.
struct Scratch(std::path::PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn scratch_path(ext: &str) -> std::path::PathBuf {
    static SEQ: AtomicU64 = AtomicU64::new(0);
    let n = SEQ.fetch_add(1, Ordering::Relaxed);
    let ext: String = ext.chars().filter(|c| c.is_ascii_alphanumeric()).collect();
    std::env::temp_dir().join(format!(
        "inkgraph-decode-{}-{n}.{}",
        std::process::id(),
        if ext.is_empty() { "mp4" } else { &ext }
    ))
}

fn decode(ctx: &RunCtx, p: &decode_video::Params, file: &FileBlob) -> Result<FrameSeq, NodeError> {
    if !video::is_video(std::path::Path::new(&format!("x.{}", file.ext))) {
        return Err(NodeError::input(
            "file",
            format!(
                "a `.{}` file is not a video this node decodes (mp4, mov, mkv, avi, webm)",
                file.ext
            ),
        ));
    }
    let tmp = Scratch(scratch_path(&file.ext));
    std::fs::write(&tmp.0, &file.bytes).map_err(|e| NodeError::file(&tmp.0, e))?;
    // Errors name the input port, not the private scratch file.
    let undecodable = |e: NodeError| {
        NodeError::input("file", format!("not a decodable .{} video: {e}", file.ext))
    };
    let (w, h) = video::probe(&tmp.0).map_err(undecodable)?;
    ctx.limits.check_size("file", w as u64, h as u64, 3)?;
    let limit = match p.max_frames {
        0 => ctx.limits.max_frames,
        m => m.min(ctx.limits.max_frames),
    };
    let mut writer = FrameSeqWriter::new(ctx.blobs.clone(), SeqShape::new(w, h, 3, Depth::U8));
    video::decode(&tmp.0, 0, None, |i, img| {
        ctx.check_cancel()?;
        writer.push(&img).map_err(|e| NodeError::frame(i, e))?;
        Ok(writer.len() < limit)
    })
    .map_err(|e| match e {
        NodeError::Frame { .. } => e,
        e => undecodable(e),
    })?;
    Ok(writer.finish()?)
}
