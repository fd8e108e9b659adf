//! Cleaning nodes: Tan et al. 2015 §6.1, stages 1–8, streaming.

use inkgraph_graph::params::Choice as _;
use inkgraph_graph::value::FrameSeqWriter;
use inkgraph_graph::{choice, node, FrameSeq, NodeError, Registry, RunCtx};
use inkgraph_timelapse as tl;
use tl::{
    AdjacentColorCorrector, KeyframeColorCorrector, KeyframeDetector, KeyframeParams,
    TemporalContext,
};

use super::keys::Keyframes;
use super::{frame_from_image, image_from_frame, map_tiles, rgb_shape, tl_err};

pub(super) const CITE: &str = "Tan, Dvorožňák, Sýkora, Gingold: Decomposing Time-Lapse Paintings into Layers, SIGGRAPH 2015, §6.1";

/// Stream `seq` frame by frame through `f`, writing a 3-channel sequence.
fn map_stream(
    ctx: &RunCtx,
    seq: &FrameSeq,
    mut f: impl FnMut(usize, tl::Raster) -> Result<tl::Raster, NodeError>,
) -> Result<FrameSeq, NodeError> {
    let mut w = FrameSeqWriter::new(ctx.blobs.clone(), rgb_shape(seq, "frames")?);
    let mut r = seq.reader();
    for i in 0..seq.len {
        ctx.check_cancel()?;
        let fr = frame_from_image(&r.frame(i)?, i)?;
        w.push(&image_from_frame(&f(i, fr)?))?;
        ctx.progress(i as u64 + 1, seq.len as u64);
    }
    Ok(w.finish()?)
}

node! {
    /// Stage 1: per-channel linear colour correction of each frame to the previous
    /// corrected frame, by least squares over pixels whose change magnitude lies
    /// between the 1st and 2nd octile.
    pub mod color_correct = "timelapse.color_correct", cites CITE;
    params {
        /// Ridge scale τ of the gain fit (colour units): the gain is pulled towards 1 with weight N·τ², so a blank canvas' noise cannot tilt it. 0 = the paper's plain least squares.
        gain_ridge: f64 = 0.02, min = 0.0, max = 1.0;
    }
    inputs { /// RGB frames.
        frames: FrameSeq, }
    outputs { /// Colour-corrected frames.
        frames: FrameSeq, }
    run(ctx, p, inp) {
        let mut cc = AdjacentColorCorrector::with_ridge(p.gain_ridge).map_err(|e| tl_err(e, None))?;
        let frames = map_stream(ctx, inp.frames, |i, f| cc.push(&f).map_err(|e| tl_err(e, Some(i))))?;
        Ok(Outputs { frames })
    }
}

choice! {
    /// How stages 2 and 4 choose their thresholds.
    pub enum ThresholdMode {
        /// Scaled by the camera noise measured on consecutive-frame differences and by the frame size, never below the given values.
        Auto = "auto",
        /// The given values (the paper's Table 1).
        Fixed = "fixed",
    }
}

impl ThresholdMode {
    pub(super) fn kernel(self) -> tl::pipeline::Thresholds {
        match self {
            ThresholdMode::Auto => tl::pipeline::Thresholds::Auto,
            ThresholdMode::Fixed => tl::pipeline::Thresholds::Fixed,
        }
    }
}

/// The thresholds of a run as a report.
pub(super) fn thresholds_report(u: &tl::pipeline::UsedThresholds) -> serde_json::Value {
    serde_json::json!({
        "thresholds": if u.noise.is_some() { "auto" } else { "fixed" },
        "noise_sigma_lab8": u.noise.map(|n| n.sigma_lab8),
        "noise_pairs": u.noise.map(|n| n.pairs),
        "keyframe_lab": u.keyframe.lab_threshold,
        "differing_pixels": u.keyframe.differing_pixels,
        "repeats": u.keyframe.repeats,
        "mask_lab": u.mask_lab,
    })
}

node! {
    /// Stage 2: keyframe detection. A run of `repeats` consecutive frames each
    /// differing from the previous in fewer than `differing_pixels` pixels (Lab
    /// distance > `lab_threshold`) becomes a keyframe: the per-pixel average of the run.
    /// With `thresholds: auto` the Lab threshold and pixel count are raised to the
    /// measured camera noise and the frame size.
    pub mod keyframes = "timelapse.keyframes", cites CITE;
    params {
        /// `auto`: scale the thresholds by the noise measured on consecutive-frame Lab differences and by the frame size (the values below are floors); `fixed`: the values below (the paper).
        thresholds: ThresholdMode = ThresholdMode::Auto;
        /// Lab distance above which a pixel differs between consecutive frames, in OpenCV 8-bit Lab units (L 0..255, a and b offset by 128). Paper default 10.
        lab_threshold: f64 = 10.0, min = 0.0, max = 442.0;
        /// A frame "repeats" its predecessor when fewer than this many pixels differ. Paper default 50.
        differing_pixels: usize = 50, min = 0;
        /// Repeated frames needed for a keyframe. Paper default 4.
        repeats: usize = 4, min = 1, max = 1000;
    }
    inputs { /// RGB frames.
        frames: FrameSeq, }
    outputs {
        /// Keyframe runs and images (no masks yet).
        keys: Keyframes,
        /// The measured noise and the thresholds used.
        report: serde_json::Value,
    }
    run(ctx, p, inp) {
        let (keys, report) = detect_keyframes(ctx, p, inp.frames)?;
        Ok(Outputs { keys, report })
    }
}

/// Stage 2 over a stream of frames.
fn detect_keyframes(
    ctx: &RunCtx,
    p: &keyframes::Params,
    seq: &FrameSeq,
) -> Result<(Keyframes, serde_json::Value), NodeError> {
    let params = tl::CleanParams {
        thresholds: p.thresholds.kernel(),
        keyframe: KeyframeParams {
            lab_threshold: p.lab_threshold as f32,
            differing_pixels: p.differing_pixels,
            repeats: p.repeats,
        },
        ..Default::default()
    };
    params.keyframe.validate().map_err(|e| tl_err(e, None))?;
    let pixels = seq.shape.width as usize * seq.shape.height as usize;
    let mut sample = seq.reader();
    let used = tl::pipeline::UsedThresholds::keyframes(&params, seq.len, pixels, |t| {
        let img = sample
            .frame(t)
            .map_err(|e| tl::TimelapseError::Inconsistent {
                what: format!("frame {t}: {e}"),
            })?;
        frame_from_image(&img, t).map_err(|e| tl::TimelapseError::Inconsistent {
            what: format!("frame {t}: {e}"),
        })
    })
    .map_err(|e| tl_err(e, None))?;
    let mut det = KeyframeDetector::new(used.keyframe).map_err(|e| tl_err(e, None))?;
    let mut found = Vec::new();
    let mut r = seq.reader();
    for i in 0..seq.len {
        ctx.check_cancel()?;
        let f = frame_from_image(&r.frame(i)?, i)?;
        found.extend(det.push(&f).map_err(|e| tl_err(e, Some(i)))?);
        ctx.progress(i as u64 + 1, seq.len as u64);
    }
    found.extend(det.finish());
    if found.is_empty() {
        return Err(NodeError::param(
            "repeats",
            format!(
                "no keyframe found in {} frames: no run of {} still frames; {} (the Lab threshold is `lab_threshold`; `thresholds: auto` raises both to the measured noise)",
                seq.len,
                p.repeats,
                used.describe()
            ),
        ));
    }
    let k = Keyframes {
        frames: seq.len,
        width: seq.shape.width as usize,
        height: seq.shape.height as usize,
        runs: found.iter().map(|k| (k.start, k.end)).collect(),
        images: found.into_iter().map(|k| k.image).collect(),
        masks: vec![],
    };
    Ok((k, thresholds_report(&used)))
}

node! {
    /// Stage 3: colour correction of every frame against the most recent keyframe.
    /// Keyframes are chained (each corrected against the previous corrected one),
    /// so slow drift is removed back to the colours of frame 0.
    pub mod keyframe_correct = "timelapse.keyframe_correct", cites CITE, version(2);
    params {
        /// Ridge scale τ of the gain fit (as in `timelapse.color_correct`). 0 = the paper's plain least squares.
        gain_ridge: f64 = 0.02, min = 0.0, max = 1.0;
    }
    inputs {
        /// RGB frames.
        frames: FrameSeq,
        /// Keyframes from `timelapse.keyframes`.
        keys: Keyframes,
    }
    outputs {
        /// Frames corrected against their latest keyframe.
        frames: FrameSeq,
        /// The keyframes, colour-corrected (chained).
        keys: Keyframes,
    }
    run(ctx, p, inp) {
        keyframe_correct_run(ctx, p.gain_ridge, inp.frames, inp.keys)
    }
}

fn keyframe_correct_run(
    ctx: &RunCtx,
    gain_ridge: f64,
    seq: &FrameSeq,
    keys: &Keyframes,
) -> Result<keyframe_correct::Outputs, NodeError> {
    let sched = keys.schedule().map_err(|e| tl_err(e, None))?;
    let mut cc = KeyframeColorCorrector::with_ridge(gain_ridge).map_err(|e| tl_err(e, None))?;
    let mut current = usize::MAX;
    let mut corrected_keys = Vec::with_capacity(keys.images.len());
    let out = map_stream(ctx, seq, |i, f| {
        let k = sched.latest_keyframe(i);
        if k != current {
            cc.set_keyframe(keys.images[k].clone());
            current = k;
            corrected_keys.extend(cc.keyframe().cloned());
        }
        cc.push(&f).map_err(|e| tl_err(e, Some(i)))
    })?;
    if corrected_keys.len() != keys.images.len() {
        return Err(NodeError::input(
            "keys",
            format!(
                "{} keyframes, but only {} were reached by the frames",
                keys.images.len(),
                corrected_keys.len()
            ),
        ));
    }
    let k = Keyframes {
        images: corrected_keys,
        masks: vec![],
        ..keys.clone()
    };
    Ok(keyframe_correct::Outputs {
        frames: out,
        keys: k,
    })
}

node! {
    /// Stage 4: difference masks between consecutive keyframes (Lab threshold, then
    /// a 3×3 morphological closing).
    pub mod masks = "timelapse.masks", cites CITE;
    params {
        /// `auto`: per keyframe pair, raise the threshold to the noise measured on the pair's own difference; `fixed`: `lab_threshold` (the paper).
        thresholds: ThresholdMode = ThresholdMode::Auto;
        /// Lab distance (OpenCV 8-bit Lab units) above which a pixel changed between consecutive keyframes. Paper default 8.
        lab_threshold: f64 = 8.0, min = 0.0, max = 442.0;
    }
    inputs { /// Keyframes.
        keys: Keyframes, }
    outputs {
        /// Keyframes with difference masks.
        keys: Keyframes,
        /// The mask threshold used for each consecutive keyframe pair.
        report: serde_json::Value,
    }
    run(_ctx, p, inp) {
        let mut k = inp.keys.clone();
        let params = tl::CleanParams {
            thresholds: p.thresholds.kernel(),
            mask_lab_threshold: tl::pipeline::MaskThreshold(p.lab_threshold as f32),
            ..Default::default()
        };
        let mut used = tl::pipeline::UsedThresholds {
            noise: None,
            keyframe: Default::default(),
            mask_lab: Vec::new(),
        };
        k.masks = used.masks(&params, &k.images).map_err(|e| tl_err(e, None))?;
        let report = serde_json::json!({
            "thresholds": p.thresholds.name(),
            "mask_lab": used.mask_lab,
        });
        Ok(Outputs { keys: k, report })
    }
}

fn temporal_ctx(k: &Keyframes) -> Result<tl::KeyframeSchedule, NodeError> {
    if k.masks.len() + 1 != k.images.len() {
        return Err(NodeError::input(
            "keys",
            "keyframes have no difference masks: connect `timelapse.masks` first",
        ));
    }
    k.schedule().map_err(|e| tl_err(e, None))
}

fn check_len(seq: &FrameSeq, k: &Keyframes) -> Result<(), NodeError> {
    if seq.len != k.frames
        || seq.shape.width as usize != k.width
        || seq.shape.height as usize != k.height
    {
        return Err(NodeError::input(
            "keys",
            format!(
                "keyframes are of a {}-frame {}x{} video, the frames are {} of {}x{}",
                k.frames, k.width, k.height, seq.len, seq.shape.width, seq.shape.height
            ),
        ));
    }
    Ok(())
}

/// Run a temporal stage (inputs `frames`, `keys`) over every tile with the
/// keyframe context the stages 4–6 share.
fn map_temporal(
    ctx: &RunCtx,
    seq: &FrameSeq,
    k: &Keyframes,
    f: impl Fn(&mut tl::TimeTile, &TemporalContext) -> Result<(), tl::TimelapseError>,
) -> Result<FrameSeq, NodeError> {
    check_len(seq, k)?;
    let sched = temporal_ctx(k)?;
    let tc = TemporalContext {
        schedule: &sched,
        keyframes: &k.images,
        masks: &k.masks,
    };
    map_tiles(ctx, seq, |t| f(t, &tc).map_err(|e| tl_err(e, None)))
}

node! {
    /// Stage 4: outside the inter-keyframe difference masks, replace frames by the
    /// linear interpolation in time between the two keyframes; keyframe runs take
    /// their keyframe image.
    pub mod interpolate = "timelapse.interpolate", cites CITE;
    params {}
    inputs {
        /// RGB frames.
        frames: FrameSeq,
        /// Keyframes with difference masks (from `timelapse.masks`).
        keys: Keyframes,
    }
    outputs { /// Interpolated frames (observed values kept inside the masks).
        frames: FrameSeq, }
    run(ctx, _p, inp) {
        let frames = map_temporal(ctx, inp.frames, inp.keys, |t, tc| {
            *t = tl::interpolate_tile(t, tc)?;
            Ok(())
        })?;
        Ok(Outputs { frames })
    }
}

choice! {
    /// Where stage 5's moving std window sits.
    pub enum StdWindow {
        /// Stable if the trailing or the leading window is calm (a lasting paint change shows at once).
        Either = "either",
        /// One centred window (the paper's literal reading; lags each change by window/2 frames).
        Centred = "centred",
    }
}

choice! {
    /// How stage 5 fills unstable values.
    pub enum RepairFill {
        /// Past median, switching to the future median where the paint changed under the hand.
        PastFuture = "past_future",
        /// The paper's median of the most recent stable values only.
        Past = "past",
    }
}

/// Stage 5's kernel params from node params.
pub(super) fn occlusion_params(
    std_window: usize,
    std_threshold: f64,
    median_len: usize,
    window: StdWindow,
    fill: RepairFill,
    match_lab: f64,
) -> tl::OcclusionParams {
    tl::OcclusionParams {
        std_window,
        std_threshold: std_threshold as f32,
        median_len,
        window: match window {
            StdWindow::Centred => tl::StdWindow::Centred,
            StdWindow::Either => tl::StdWindow::EitherSide,
        },
        fill: match fill {
            RepairFill::Past => tl::RepairFill::Past,
            RepairFill::PastFuture => tl::RepairFill::PastAndFuture,
        },
        match_lab: match_lab as f32,
    }
}

node! {
    /// Stage 5: inside the difference masks, detect unstable values (the painter's
    /// hand, shadows) with a moving Lab standard deviation and replace them by a
    /// moving median of the most recent stable values.
    pub mod repair_occlusions = "timelapse.repair_occlusions", cites CITE, version(2);
    params {
        /// Moving Lab standard-deviation threshold (OpenCV 8-bit Lab units) above which a value is unstable. Paper range 0.5–1.5 (Table 1).
        std_threshold: f64 = 1.0, min = 0.0, max = 255.0;
        /// Window of the moving standard deviation, in frames. Paper default 7.
        std_window: usize = 7, min = 1, max = 999, rule = Odd;
        /// Unstable values are replaced by the median of this many most recent stable values. Paper default 9.
        median_len: usize = 9, min = 1, max = 999;
        /// Where the std window sits: `either` = stable if the trailing or the leading window is calm (a lasting paint change shows at once); `centred` = one centred window (the paper's literal reading; lags each change by window/2 frames).
        window: StdWindow = StdWindow::Either;
        /// How unstable values are filled: `past_future` = past median, switching to the future median where the paint changed under the hand; `past` = the paper's median of the most recent stable values only.
        fill: RepairFill = RepairFill::PastFuture;
        /// Lab distance (OpenCV 8-bit units) under which two colours are the same paint, for the `past_future` fill. Default: the mask threshold 8.
        match_lab: f64 = 8.0, min = 0.0, max = 255.0;
    }
    inputs {
        /// RGB frames.
        frames: FrameSeq,
        /// Keyframes with difference masks (from `timelapse.masks`).
        keys: Keyframes,
    }
    outputs { /// Frames with occlusions repaired.
        frames: FrameSeq, }
    run(ctx, p, inp) {
        let op = occlusion_params(p.std_window, p.std_threshold, p.median_len, p.window, p.fill, p.match_lab);
        let frames = map_temporal(ctx, inp.frames, inp.keys, |t, tc| {
            tl::repair_occlusions_tile(t, tc, &op).map(|_| ())
        })?;
        Ok(Outputs { frames })
    }
}

node! {
    /// Stage 6: adaptive bilateral filter along time inside the difference masks;
    /// the range σ adapts to each pixel's local temporal variation, capped by
    /// `max_sigma_color`.
    pub mod bilateral = "timelapse.bilateral", cites CITE;
    params {
        /// Temporal window in frames (odd). Paper default 15.
        window: usize = 15, min = 1, max = 255, rule = Odd;
        /// Domain (time) σ in frames. Paper bound 200 (nearly a box over the window).
        sigma_time: f64 = 200.0, min = 0.001, max = 200.0;
        /// Cap of the adaptive range σ, in 8-bit RGB units.
        max_sigma_color: f64 = 20.0, min = 0.001, max = 255.0;
    }
    inputs {
        /// RGB frames.
        frames: FrameSeq,
        /// Keyframes with difference masks (from `timelapse.masks`).
        keys: Keyframes,
    }
    outputs { /// Temporally filtered frames.
        frames: FrameSeq, }
    run(ctx, p, inp) {
        let bp = tl::BilateralParams {
            window: p.window,
            sigma_space: p.sigma_time as f32,
            max_sigma_color: p.max_sigma_color as f32,
        };
        let frames = map_temporal(ctx, inp.frames, inp.keys, |t, tc| {
            *t = tl::bilateral_tile(t, tc, &bp)?;
            Ok(())
        })?;
        Ok(Outputs { frames })
    }
}

node! {
    /// Stage 7: 1D L0 gradient smoothing in time of every pixel and channel over
    /// the whole video (Xu et al. 2011 half-quadratic splitting, β0 = 2λ), first and
    /// last values fixed (optionally natural ends), with a joint RGB gradient
    /// threshold. The tridiagonal system depends only on β, so it is factored once
    /// per iteration for all pixels.
    pub mod l0 = "timelapse.l0",
        cites "Tan et al. 2015 §6.1; Xu, Lu, Xu, Jia: Image Smoothing via L0 Gradient Minimization, SIGGRAPH Asia 2011",
        version(2);
    params {
        /// Smoothing weight λ (values in [0, 1]). Paper default 0.001.
        lambda: f64 = 0.001, min = 1e-12, max = 1000.0;
        /// β growth factor κ. Paper default 1.1.
        kappa: f64 = 1.1, min = 1.0001, max = 100.0;
        /// Final β. Default 1e5.
        beta_max: f64 = 1e5, min = 1e-9, max = 1e12;
        /// Keep the first and last frame of every pixel as recorded (the paper). false: natural ends (Xu et al.).
        fixed_ends: bool = true;
    }
    inputs { /// RGB frames.
        frames: FrameSeq, }
    outputs { /// L0-smoothed frames.
        frames: FrameSeq, }
    run(ctx, p, inp) {
        let seq = inp.frames;
        let lp = tl::L0Params { lambda: p.lambda, kappa: p.kappa, beta_max: p.beta_max, fixed_ends: p.fixed_ends };
        let factors = tl::L0Factors::new(seq.len, &lp).map_err(|e| tl_err(e, None))?;
        let frames = map_tiles(ctx, seq, |t| tl::l0_smooth_tile(t, &factors).map_err(|e| tl_err(e, None)))?;
        Ok(Outputs { frames })
    }
}

node! {
    /// Stage 8: illumination division. The illumination is the spatial median of
    /// the first frame's max channel, normalised by the brightest value; frames are
    /// divided by it and scaled so the paper is at most `cap` reflective.
    pub mod albedo = "timelapse.albedo", cites CITE;
    params {
        /// Window of the spatial median of the first frame (odd). Paper default 55.
        window: usize = 55, min = 1, max = 1023, rule = Odd;
        /// Cap of the reflectance scale. Paper default 0.7.
        cap: f64 = 0.7, min = 0.001, max = 1.0;
    }
    inputs { /// RGB frames.
        frames: FrameSeq, }
    outputs { /// Albedo frames.
        frames: FrameSeq, }
    run(ctx, p, inp) {
        Ok(Outputs { frames: albedo_run(ctx, p, inp.frames)? })
    }
}

fn albedo_run(ctx: &RunCtx, p: &albedo::Params, seq: &FrameSeq) -> Result<FrameSeq, NodeError> {
    let ip = tl::IlluminationParams {
        window: p.window,
        cap: p.cap as f32,
    };
    let first = frame_from_image(&seq.frame(0)?, 0)?;
    let map = tl::illumination_from_first_frame(&first, &ip).map_err(|e| tl_err(e, Some(0)))?;
    let mut scale = tl::AlbedoScale::new();
    let mut r = seq.reader();
    for i in 0..seq.len {
        scale
            .push(&frame_from_image(&r.frame(i)?, i)?, &map)
            .map_err(|e| tl_err(e, Some(i)))?;
    }
    let rho = scale.reflectance(ip.cap);
    map_stream(ctx, seq, |i, f| {
        tl::albedo_from_frame(&f, &map, rho).map_err(|e| tl_err(e, Some(i)))
    })
}

pub fn register(reg: &mut Registry) {
    reg.register(color_correct::Node)
        .register(keyframes::Node)
        .register(keyframe_correct::Node)
        .register(masks::Node)
        .register(interpolate::Node)
        .register(repair_occlusions::Node)
        .register(bilateral::Node)
        .register(l0::Node)
        .register(albedo::Node);
}
