//! General-purpose nodes: generators, filters, metrics, contact sheets, scalars.

pub mod font;
pub mod kernels;
pub mod sheet;

use inkgraph_graph::ports::List;
use inkgraph_graph::value::{FrameSeqWriter, SeqShape};
use inkgraph_graph::{
    choice, node, FrameSeq, Image, ItemFrames, NodeError, Purity, Registry, RunCtx, SeqInfo,
};
use inkgraph_raster::{max_abs_diff, median_filter, psnr_slices};
use rayon::prelude::*;

use crate::convert::{image_from_raster, raster_from_image};
pub use kernels::PatternKind;

node! {
    /// Generate a procedural RGB test image (f32 in [0, 1]): coloured soft disks,
    /// a checkerboard, a gradient or rings.
    pub mod pattern = "gen.pattern", cites "utility", purity(Purity::Seeded);
    params {
        /// Width in pixels.
        width: u32 = 256, min = 1, max = 65536;
        /// Height in pixels.
        height: u32 = 256, min = 1, max = 65536;
        /// The pattern.
        kind: PatternKind = PatternKind::Disks;
        /// Seed of the disk placement.
        seed: u64 = 1, min = 0;
    }
    inputs {}
    outputs { /// The generated image.
        image: Image, }
    run(ctx, p, _inp) {
        ctx.limits.check_size("width", p.width as u64, p.height as u64, 3)?;
        let d = kernels::pattern(p.kind, p.width as usize, p.height as usize, p.seed, 0.0);
        Ok(Outputs { image: Image::from_f32(p.width, p.height, 3, d) })
    }
}

choice! {
    /// The animated patterns of `gen.frames`.
    pub enum FramesKind { Disks = "disks", Rings = "rings" }
}

impl From<FramesKind> for PatternKind {
    fn from(k: FramesKind) -> PatternKind {
        match k {
            FramesKind::Disks => PatternKind::Disks,
            FramesKind::Rings => PatternKind::Rings,
        }
    }
}

node! {
    /// Generate an animated procedural frame sequence (moving disks or rings),
    /// optionally with seeded noise. Frames are generated in parallel.
    pub mod gen_frames = "gen.frames", cites "utility", purity(Purity::Seeded), item_parallel;
    params {
        /// Width in pixels.
        width: u32 = 128, min = 1, max = 65536;
        /// Height in pixels.
        height: u32 = 128, min = 1, max = 65536;
        /// Number of frames.
        frames: usize = 24, min = 1;
        /// The animation: moving disks or animated rings.
        kind: FramesKind = FramesKind::Disks;
        /// Seed.
        seed: u64 = 1, min = 0;
        /// Noise σ added to each frame (0: none).
        noise: f64 = 0.0, min = 0.0, max = 1.0;
    }
    inputs {}
    outputs { /// The generated frames.
        frames: FrameSeq, }
    run(ctx, p, _inp) {
        check_gen_frames(ctx, p)?;
        let frames = map_frames_parallel(ctx, p.frames, gen_frames_shape(p), |i| Ok(gen_frame(p, i)))?;
        Ok(Outputs { frames })
    }
    seq_info(p, q) {
        (p.frames <= q.limits.max_frames).then(|| SeqInfo {
            len: p.frames,
            chunk_frames: gen_frames_shape(p).chunk_frames,
        })
    }
    run_frames(ctx, p, _inp, from, to) {
        check_gen_frames(ctx, p)?;
        let frames = (from..to.min(p.frames)).into_par_iter().map(|i| gen_frame(p, i)).collect();
        Ok(ItemFrames { shape: gen_frames_shape(p), frames })
    }
}

fn check_gen_frames(ctx: &RunCtx, p: &gen_frames::Params) -> Result<(), NodeError> {
    ctx.limits
        .check_size("width", p.width as u64, p.height as u64, 3)?;
    ctx.limits.check_frames("frames", p.frames)
}

fn gen_frames_shape(p: &gen_frames::Params) -> SeqShape {
    SeqShape::new(p.width, p.height, 3, inkgraph_graph::value::Depth::U8)
}

/// Frame `i` of `gen.frames`.
fn gen_frame(p: &gen_frames::Params, i: usize) -> Image {
    let (w, h) = (p.width as usize, p.height as usize);
    let t = i as f32 / p.frames as f32;
    let mut d = kernels::pattern(p.kind.into(), w, h, p.seed, t);
    if p.noise > 0.0 {
        d = kernels::add_noise(
            &d,
            w,
            3,
            p.noise as f32,
            p.seed.wrapping_add(i as u64 * 7919),
        );
    }
    Image::from_f32(p.width, p.height, 3, d)
}

/// Produce `n` frames with `f` in parallel batches and write them in order.
/// Memory holds one batch; output is independent of the thread count.
pub fn map_frames_parallel(
    ctx: &RunCtx,
    n: usize,
    shape: SeqShape,
    f: impl Fn(usize) -> Result<Image, NodeError> + Sync,
) -> Result<inkgraph_graph::FrameSeq, NodeError> {
    let mut w = FrameSeqWriter::new(ctx.blobs.clone(), shape);
    let batch = (rayon::current_num_threads() * 4).max(shape.chunk_frames as usize);
    let mut start = 0;
    while start < n {
        ctx.check_cancel()?;
        let end = (start + batch).min(n);
        let frames: Vec<Image> = (start..end)
            .into_par_iter()
            .map(&f)
            .collect::<Result<_, _>>()?;
        for img in &frames {
            w.push(img)?;
        }
        start = end;
        ctx.progress(start as u64, n as u64);
    }
    Ok(w.finish()?)
}

node! {
    /// Add seeded Gaussian noise, clamped to [0, 1].
    pub mod add_noise = "image.add_noise", cites "utility", purity(Purity::Seeded);
    params {
        /// Standard deviation of the Gaussian noise, in [0, 1] intensity units.
        sigma: f64 = 0.05, min = 0.0, max = 1.0;
        /// Seed of the noise.
        seed: u64 = 7, min = 0;
    }
    inputs { /// Input image.
        image: Image, }
    outputs { /// Noisy image (f32).
        image: Image, }
    run(_ctx, p, inp) {
        let (img, seed) = (inp.image, p.seed);
        let d = kernels::add_noise(&img.f32_cow(), img.width as usize, img.channels as usize, p.sigma as f32, seed);
        Ok(Outputs { image: Image::from_f32(img.width, img.height, img.channels, d) })
    }
}

node! {
    /// Spatial median filter per channel over a (2r+1)² window with clamped borders.
    pub mod median = "filter.median", cites "utility";
    params { /// Window radius in pixels: the window is (2r+1)².
        radius: u32 = 1, min = 0, max = 32; }
    inputs { image: Image = "Input image." }
    outputs { image: Image = "Filtered image (f32)." }
    run(_ctx, p, inp) {
        let out = median_filter(&raster_from_image(inp.image), p.radius as usize);
        Ok(Outputs { image: image_from_raster(out) })
    }
}

node! {
    /// Spatial median filter on every frame of a sequence; frames are processed in parallel.
    pub mod frames_median = "frames.median", cites "utility", item_parallel;
    params (median::Params)
    inputs { /// Input frames.
        frames: FrameSeq, }
    outputs { /// Filtered frames.
        frames: FrameSeq, }
    run(ctx, p, inp) {
        let seq = inp.frames;
        let frames = map_frames_parallel(ctx, seq.len, seq.shape, |i| median_frame(seq, i, p.radius))?;
        Ok(Outputs { frames })
    }
    seq_info(_p, q) {
        Seqs::of(q).frames
    }
    run_frames(_ctx, p, inp, from, to) {
        let seq = inp.frames;
        let frames = (from..to.min(seq.len))
            .into_par_iter()
            .map(|i| median_frame(seq, i, p.radius))
            .collect::<Result<_, _>>()?;
        Ok(ItemFrames { shape: seq.shape, frames })
    }
}

/// Frame `i` of `frames.median`: one frame filtered single-threaded (the
/// parallelism is across frames).
fn median_frame(seq: &inkgraph_graph::FrameSeq, i: usize, radius: u32) -> Result<Image, NodeError> {
    let f = raster_from_image(&seq.frame(i)?);
    Ok(image_from_raster(median_filter(&f, radius as usize)))
}

node! {
    /// Take one frame of a sequence as an image.
    pub mod pick = "frames.pick", cites "utility";
    params {
        /// Frame index; negative counts from the end (-1 is the last frame).
        index: i64 = 0;
    }
    inputs { /// Input frames.
        frames: FrameSeq, }
    outputs { /// The frame.
        image: Image, }
    run(_ctx, p, inp) {
        let seq = inp.frames;
        let i = if p.index < 0 { seq.len as i64 + p.index } else { p.index };
        if i < 0 || i as usize >= seq.len {
            let msg = format!("frame {} is outside the sequence of {} frames", p.index, seq.len);
            return Err(NodeError::param("index", msg));
        }
        Ok(Outputs { image: seq.frame(i as usize)? })
    }
}

node! {
    /// Compare two images of the same shape: PSNR (dB, peak 1), mean SSIM
    /// (Wang et al. 2004) and the largest absolute difference.
    pub mod compare = "metrics.compare", cites "Wang et al. 2004 (SSIM); PSNR: utility";
    params {}
    inputs {
        /// First image.
        a: Image,
        /// Second image (the reference).
        b: Image,
    }
    outputs { /// {psnr, ssim, max_abs_diff}
        metrics: serde_json::Value, }
    run(_ctx, _p, inp) {
        let (a, b) = (inp.a, inp.b);
        if !a.same_shape(b) {
            let msg = format!("is {}x{}x{}, `a` is {}x{}x{}", b.width, b.height, b.channels, a.width, a.height, a.channels);
            return Err(NodeError::input("b", msg));
        }
        Ok(Outputs { metrics: image_metrics(a, b) })
    }
}

/// `{psnr, ssim, max_abs_diff}` of two same-shape images (PSNR ∞ is reported as null).
pub fn image_metrics(a: &Image, b: &Image) -> serde_json::Value {
    let (fa, fb) = (a.f32_cow(), b.f32_cow());
    let psnr = psnr_slices(&fa, &fb);
    serde_json::json!({
        "psnr": if psnr.is_finite() { serde_json::json!(psnr) } else { serde_json::Value::Null },
        "ssim": kernels::ssim(&fa, &fb, a.width as usize, a.height as usize, a.channels as usize),
        "max_abs_diff": max_abs_diff(&fa, &fb),
    })
}

node! {
    /// A scalar constant.
    pub mod constant = "math.constant", cites "utility";
    params {
        /// The value.
        value: f64 = 0.0;
    }
    inputs {}
    outputs { /// The value.
        value: f64, }
    run(_ctx, p, _inp) {
        Ok(Outputs { value: p.value })
    }
}

node! {
    /// Sum of the input scalars plus `offset`.
    pub mod add = "math.add", cites "utility";
    params {
        /// Added to the sum of the inputs.
        offset: f64 = 0.0;
    }
    inputs { /// Scalars to add.
        values: List<f64>, }
    outputs { /// The sum.
        value: f64, }
    run(_ctx, p, inp) {
        Ok(Outputs { value: inp.values.iter().fold(p.offset, |s, x| s + x) })
    }
}

/// Register the general-purpose nodes.
pub fn register(reg: &mut Registry) {
    reg.register(pattern::Node)
        .register(gen_frames::Node)
        .register(add_noise::Node)
        .register(median::Node)
        .register(frames_median::Node)
        .register(pick::Node)
        .register(compare::Node)
        .register(constant::Node)
        .register(add::Node)
        .register(sheet::contact_sheet::Node);
}
