//! I/O nodes: images, image sequences, video, previews.

mod decode;
pub mod image_file;
mod items;
pub mod video;

use inkgraph_graph::params::{Choice, FilePath};
use inkgraph_graph::plan::expand_files;
use inkgraph_graph::value::{Depth, FileBlob, FrameSeqWriter, SeqShape};
use inkgraph_graph::{choice, node, FrameSeq, Image, NodeError, RunCtx};

node! {
    /// Load an image file (PNG, JPEG, 16-bit PNG, TIFF). 16-bit stays 16-bit; alpha is kept.
    pub mod load_image = "io.load_image", cites "utility";
    params {
        /// Image file (PNG, JPEG, 16-bit PNG or TIFF), relative to the graph file.
        path: FilePath;
        /// Crop `[x, y, width, height]` in pixels; `[]` keeps the whole image.
        crop: Vec<i64> = vec![];
    }
    inputs {}
    outputs { /// The decoded image.
        image: Image, }
    run(ctx, p, _inp) {
        let img = image_file::read_image(p.path.as_path(), &ctx.limits)?;
        Ok(Outputs { image: image_file::crop(&img, &p.crop, "crop")? })
    }
}

choice! {
    /// Storage of a loaded sequence.
    pub enum FrameDepth { U8 = "u8", U16 = "u16", F32 = "f32" }
}

impl From<FrameDepth> for Depth {
    fn from(d: FrameDepth) -> Depth {
        match d {
            FrameDepth::U8 => Depth::U8,
            FrameDepth::U16 => Depth::U16,
            FrameDepth::F32 => Depth::F32,
        }
    }
}

node! {
    /// Load an image sequence (glob of PNG/JPEG/TIFF files, sorted by name) or a
    /// video (via the ffmpeg program) into an out-of-core frame sequence. Honours
    /// --frames A..B. All frames must have the same size.
    pub mod load_frames = "io.load_frames", cites "utility", frame_range, item_parallel;
    params {
        /// A glob of image files (`frames/*.png`, sorted by name) or a video file
        /// (mp4, mov, mkv, avi, webm; decoded by FFmpeg).
        path: FilePath;
        /// Crop `[x, y, width, height]` applied to every frame; `[]` for none.
        crop: Vec<i64> = vec![];
        /// Keep every n-th frame.
        step: u32 = 1, min = 1, max = 1000;
        /// Most frames to load (0: all).
        max_frames: usize = 0, min = 0;
        /// Storage of the sequence.
        depth: FrameDepth = FrameDepth::U8;
    }
    inputs {}
    outputs { /// The frames, chunked in the store.
        frames: FrameSeq, }
    run(ctx, p, _inp) {
        Ok(Outputs { frames: load_frames_run(ctx, p)? })
    }
    seq_info(p, q) {
        items::seq_info(p, q)
    }
    run_frames(ctx, p, _inp, from, to) {
        items::run_frames(ctx, p, from, to)
    }
}

fn load_frames_run(ctx: &RunCtx, p: &load_frames::Params) -> Result<FrameSeq, NodeError> {
    let path = p.path.as_path();
    let (from, to) = ctx.frames.map_or((0, None), |r| (r.start, Some(r.end)));
    let limit = if p.max_frames == 0 {
        ctx.limits.max_frames
    } else {
        p.max_frames.min(ctx.limits.max_frames)
    };
    let mut writer: Option<FrameSeqWriter> = None;
    let depth = Depth::from(p.depth);
    let mut push = |i: usize, img: Image, name: &str| -> Result<bool, NodeError> {
        ctx.check_cancel()?;
        if !(i - from).is_multiple_of(p.step as usize) {
            return Ok(true);
        }
        let img = image_file::crop(&img, &p.crop, "crop")?;
        let w = writer.get_or_insert_with(|| {
            FrameSeqWriter::new(
                ctx.blobs.clone(),
                SeqShape::new(img.width, img.height, img.channels, depth),
            )
        });
        w.push(&img)
            .map_err(|e| NodeError::frame(i, format!("{name}: {e}")))?;
        Ok(w.len() < limit)
    };
    if video::is_video(path) {
        // The decoder buffers whole frames of the size the file claims.
        let (w, h) = video::probe(path)?;
        ctx.limits.check_size("path", w as u64, h as u64, 3)?;
        video::decode(path, from, to, |i, img| {
            push(i, img, &path.display().to_string())
        })?;
    } else {
        let files = expand_files(path).map_err(|m| NodeError::param("path", m))?;
        let end = to.unwrap_or(files.len());
        if from >= files.len() || end > files.len() || from >= end {
            return Err(NodeError::param(
                "path",
                format!(
                    "frame range {from}..{end} is outside the {} frames found",
                    files.len()
                ),
            ));
        }
        let total = (end - from) as u64;
        for (i, f) in files.iter().enumerate().take(end).skip(from) {
            let img = image_file::read_image(f, &ctx.limits).map_err(|e| NodeError::frame(i, e))?;
            if !push(i, img, &f.display().to_string())? {
                break;
            }
            ctx.progress((i - from + 1) as u64, total);
        }
    }
    let w = writer.ok_or_else(|| NodeError::param("path", "no frames were read"))?;
    Ok(w.finish()?)
}

choice! {
    /// File format of a preview.
    pub enum PreviewFormat { Gif = "gif", Mp4 = "mp4" }
}

node! {
    /// Encode a frame sequence as an animated GIF or an MP4 (H.264, via ffmpeg) preview file.
    pub mod preview = "io.preview", cites "utility";
    params {
        /// GIF, or MP4 (needs the ffmpeg program).
        format: PreviewFormat = PreviewFormat::Gif;
        /// Frames per second.
        fps: f64 = 12.0, min = 0.1, max = 240.0;
        /// Longest side of the preview in pixels (frames are downscaled).
        max_size: u32 = 320, min = 16, max = 4096;
    }
    inputs { /// Frames to encode.
        frames: FrameSeq, }
    outputs { /// The encoded preview.
        file: FileBlob, }
    run(ctx, p, inp) {
        Ok(Outputs { file: preview_run(ctx, p, inp.frames)? })
    }
}

fn preview_run(ctx: &RunCtx, p: &preview::Params, seq: &FrameSeq) -> Result<FileBlob, NodeError> {
    let mut r = seq.reader();
    let n = seq.len;
    let mut frames = (0..n).map(move |i| {
        r.frame(i)
            .map(|f| inkgraph_graph::preview::thumbnail(&f, p.max_size))
            .map_err(NodeError::from)
    });
    let bytes = match p.format {
        PreviewFormat::Gif => {
            let mut out = Vec::new();
            {
                let mut enc = image::codecs::gif::GifEncoder::new_with_speed(&mut out, 10);
                enc.set_repeat(image::codecs::gif::Repeat::Infinite)
                    .map_err(NodeError::other)?;
                let delay = image::Delay::from_numer_denom_ms((1000.0 / p.fps).round() as u32, 1);
                for (i, f) in frames.by_ref().enumerate() {
                    ctx.check_cancel()?;
                    let f = f?;
                    let buf = image::RgbaImage::from_raw(f.width, f.height, f.to_rgba8())
                        .expect("rgba size");
                    enc.encode_frame(image::Frame::from_parts(buf, 0, 0, delay))
                        .map_err(|e| NodeError::frame(i, e))?;
                    ctx.progress(i as u64 + 1, n as u64);
                }
            }
            out
        }
        PreviewFormat::Mp4 => {
            let first = seq.frame(0)?;
            let t = inkgraph_graph::preview::thumbnail(&first, p.max_size);
            let scratch = std::env::temp_dir().join("inkgraph-preview");
            video::encode_mp4(&mut frames, t.width, t.height, p.fps, &scratch)?
        }
    };
    Ok(FileBlob {
        ext: p.format.name().to_string(),
        bytes,
    })
}

/// Register the I/O nodes.
pub fn register(reg: &mut inkgraph_graph::Registry) {
    reg.register(load_image::Node)
        .register(load_frames::Node)
        .register(preview::Node)
        .register(decode::decode_video::Node);
}
