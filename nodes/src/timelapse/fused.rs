//! `timelapse.clean`: the whole cleaning pipeline (stages 1–8) in one node, streamed
//! over one scratch file ([`inkgraph_timelapse::clean_streaming`]) for videos too long
//! for the staged graph's per-stage sequences (500×500×5000 frames: 15 GB of scratch,
//! instead of eight 7.5 GB intermediates in the cache).

use std::sync::Mutex;

use inkgraph_graph::value::FrameSeqWriter;
use inkgraph_graph::{node, params, FrameSeq, NodeError, Registry, RunCtx};
use inkgraph_timelapse as tl;

use super::clean::{thresholds_report, RepairFill, StdWindow, ThresholdMode, CITE};
use super::keys::Keyframes;
use super::{frame_from_image, image_from_frame, rgb_shape, tl_err};

params! {
    /// Params of `timelapse.clean` (every stage's; Table 1 thresholds in OpenCV 8-bit Lab units).
    pub struct CleanNodeParams {
        /// Stages 2 and 4: `auto` scales the keyframe and mask thresholds by the camera noise measured on consecutive-frame Lab differences and by the frame size (`keyframe_lab`, `differing_pixels`, `mask_lab` are floors); `fixed`: those values (the paper).
        thresholds: ThresholdMode = ThresholdMode::Auto;
        /// Stages 1 and 3: ridge scale τ of the gain fit (colour units; the gain is pulled towards 1 with weight N·τ²). 0 = the paper's plain least squares.
        gain_ridge: f64 = 0.02, min = 0.0, max = 1.0;
        /// Stage 2: Lab distance above which a pixel differs between consecutive frames. Paper default 10.
        keyframe_lab: f64 = 10.0, min = 0.0, max = 442.0;
        /// Stage 2: a frame repeats its predecessor when fewer than this many pixels differ. Paper default 50.
        differing_pixels: usize = 50, min = 1;
        /// Stage 2: repeated frames needed for a keyframe. Paper default 4.
        repeats: usize = 4, min = 2, max = 1000;
        /// Stage 4: Lab distance above which a pixel changed between consecutive keyframes. Paper default 8.
        mask_lab: f64 = 8.0, min = 0.0, max = 442.0;
        /// Stage 5: moving Lab std threshold. Paper range 0.5–1.5 (Table 1).
        std_threshold: f64 = 1.0, min = 0.0, max = 100.0;
        /// Stage 5: window of the moving std, in frames. Paper default 7.
        std_window: usize = 7, min = 1, max = 255, rule = Odd;
        /// Stage 5: unstable values take the median of this many most recent stable values. Paper default 9.
        median_len: usize = 9, min = 1, max = 255;
        /// Stage 5: `either` (trailing or leading window calm) or `centred` (the paper's literal reading).
        window: StdWindow = StdWindow::Either;
        /// Stage 5: `past_future` or `past` (the paper's median of past stable values only).
        fill: RepairFill = RepairFill::PastFuture;
        /// Stage 5: Lab distance under which two colours are the same paint (`past_future` fill).
        match_lab: f64 = 8.0, min = 0.0, max = 255.0;
        /// Stage 6: temporal window in frames (odd). Paper default 15.
        bilateral_window: usize = 15, min = 1, max = 255, rule = Odd;
        /// Stage 6: domain (time) σ in frames. Paper bound 200.
        sigma_time: f64 = 200.0, min = 0.001, max = 200.0;
        /// Stage 6: cap of the adaptive range σ, 8-bit RGB units.
        max_sigma_color: f64 = 20.0, min = 0.001, max = 255.0;
        /// Stage 7: L0 weight λ. Paper default 0.001.
        lambda: f64 = 0.001, min = 1e-12, max = 1000.0;
        /// Stage 7: β growth factor κ. Paper default 1.1.
        kappa: f64 = 1.1, min = 1.0001, max = 100.0;
        /// Stage 7: final β. Default 1e5.
        beta_max: f64 = 1e5, min = 1e-9, max = 1e12;
        /// Stage 7: keep each pixel's first and last value (the paper); false: natural ends.
        fixed_ends: bool = true;
        /// Stage 8: window of the spatial median of the first frame (odd). Paper default 55.
        albedo_window: usize = 55, min = 1, max = 1023, rule = Odd;
        /// Stage 8: cap of the reflectance scale. Paper default 0.7.
        cap: f64 = 0.7, min = 0.001, max = 1.0;
        /// Frames per chunk of the scratch file (memory: about 3 chunks of frames).
        chunk_frames: usize = 32, min = 1, max = 4096;
        /// Pixels per time tile (memory: about 5 tiles × frames × 12 bytes).
        tile_pixels: usize = 4096, min = 8, max = 1048576;
    }
}

impl CleanNodeParams {
    fn kernel(&self) -> tl::CleanParams {
        tl::CleanParams {
            thresholds: self.thresholds.kernel(),
            gain_ridge: tl::pipeline::GainRidge(self.gain_ridge),
            keyframe: tl::KeyframeParams {
                lab_threshold: self.keyframe_lab as f32,
                differing_pixels: self.differing_pixels,
                repeats: self.repeats,
            },
            mask_lab_threshold: tl::pipeline::MaskThreshold(self.mask_lab as f32),
            occlusion: super::clean::occlusion_params(
                self.std_window,
                self.std_threshold,
                self.median_len,
                self.window,
                self.fill,
                self.match_lab,
            ),
            bilateral: tl::BilateralParams {
                window: self.bilateral_window,
                sigma_space: self.sigma_time as f32,
                max_sigma_color: self.max_sigma_color as f32,
            },
            l0: tl::L0Params {
                lambda: self.lambda,
                kappa: self.kappa,
                beta_max: self.beta_max,
                fixed_ends: self.fixed_ends,
            },
            illumination: tl::IlluminationParams {
                window: self.albedo_window,
                cap: self.cap as f32,
            },
            tile_pixels: tl::pipeline::TilePixels(self.tile_pixels),
        }
    }
}

/// Share of the progress bar of each pass (of 100): pass 3 (stages 4–7) dominates.
const PASS_SHARE: [(tl::Pass, u64, u64); 4] = [
    (tl::Pass::ColourKeyframes, 0, 30),
    (tl::Pass::KeyframeCorrection, 30, 5),
    (tl::Pass::Temporal, 35, 55),
    (tl::Pass::Albedo, 90, 10),
];

node! {
    /// Stages 1–8 in one node, streamed over one scratch file in the system
    /// temporary folder (frames × pixels × 12 bytes, removed at the end): for long
    /// videos, where the staged nodes would keep every intermediate sequence. Same
    /// kernels as the staged nodes; intermediates stay in f32 instead of the
    /// stages' 16-bit storage.
    pub mod fused_clean = "timelapse.clean", cites CITE;
    params (CleanNodeParams)
    inputs { /// RGB frames.
        frames: FrameSeq, }
    outputs {
        /// Cleaned frames (after stage 7).
        frames: FrameSeq,
        /// Albedo frames (stage 8).
        albedo: FrameSeq,
        /// Keyframes (chained) with their difference masks.
        keys: Keyframes,
        /// The measured noise and the keyframe and mask thresholds used.
        report: serde_json::Value,
    }
    run(ctx, p, inp) {
        clean_run(ctx, p, inp.frames)
    }
}

fn clean_run(
    ctx: &RunCtx,
    p: &CleanNodeParams,
    seq: &FrameSeq,
) -> Result<fused_clean::Outputs, NodeError> {
    let shape = rgb_shape(seq, "frames")?;
    // One scratch file per run: process, node and start time in its name (created
    // exclusively, so two runs can never share one).
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let node: String = ctx
        .node
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let opts = tl::StreamOptions {
        chunk_frames: p.chunk_frames,
        scratch: std::env::temp_dir().join(format!(
            "inkgraph-clean-{}-{node}-{stamp}.f32",
            std::process::id()
        )),
    };
    // Engine errors met inside the kernel's callbacks, reported instead of the
    // kernel's stand-in error.
    let failure: Mutex<Option<NodeError>> = Mutex::new(None);
    let stop = |e: NodeError| {
        *failure.lock().expect("failure slot") = Some(e);
        tl::TimelapseError::Inconsistent {
            what: "stopped".into(),
        }
    };
    let mut reader = seq.reader();
    let mut cleaned = FrameSeqWriter::new(ctx.blobs.clone(), shape);
    let mut albedo = FrameSeqWriter::new(ctx.blobs.clone(), shape);
    let result = tl::clean_streaming(
        seq.len,
        |t| {
            ctx.check_cancel().map_err(stop)?;
            let img = reader.frame(t).map_err(|e| stop(e.into()))?;
            frame_from_image(&img, t).map_err(stop)
        },
        &p.kernel(),
        &opts,
        |t, c, a| {
            ctx.check_cancel().map_err(stop)?;
            cleaned
                .push(&image_from_frame(c))
                .and_then(|_| albedo.push(&image_from_frame(a)))
                .map_err(|e| stop(NodeError::frame(t, e)))
        },
        |pr| {
            if let Some(&(_, start, share)) = PASS_SHARE.iter().find(|s| s.0 == pr.pass) {
                let done = start * 1000 + share * 1000 * pr.done as u64 / pr.total.max(1) as u64;
                ctx.progress(done, 100_000);
            }
        },
    );
    let summary = match result {
            Ok(s) => s,
            Err(e) => {
                return Err(match (failure.into_inner().expect("failure slot"), e) {
                    (Some(engine), _) => engine,
                    (None, tl::TimelapseError::NoKeyframes { frames, repeats, detail }) => NodeError::param(
                        "repeats",
                        format!("no keyframe found in {frames} frames: no run of {repeats} still frames; {detail} (the Lab threshold is `keyframe_lab`; `thresholds: auto` raises both to the measured noise)"),
                    ),
                    (None, e) => tl_err(e, None),
                })
            }
        };
    let report = thresholds_report(&summary.thresholds);
    let keys = Keyframes {
        frames: seq.len,
        width: shape.width as usize,
        height: shape.height as usize,
        runs: summary.keyframes.iter().map(|k| (k.start, k.end)).collect(),
        images: summary.keyframes.into_iter().map(|k| k.image).collect(),
        masks: summary.masks,
    };
    Ok(fused_clean::Outputs {
        frames: cleaned.finish()?,
        albedo: albedo.finish()?,
        keys,
        report,
    })
}

pub fn register(reg: &mut Registry) {
    reg.register(fused_clean::Node);
}
