//! The synthetic time-lapse generator node and the ground-truth evaluation node.

use inkgraph_graph::params::Choice;
use inkgraph_graph::value::{Depth, FrameSeqWriter, SeqShape};
use inkgraph_graph::{choice, node, FrameSeq, Image, NodeError, Purity, Registry, RunCtx};
use inkgraph_timelapse as tl;
use rayon::prelude::*;

use super::{frame_from_image, image_from_frame, tl_err};

choice! {
    /// Quantization of the generator's observed frames.
    pub enum Quantization {
        /// None (16-bit storage).
        Off = "none",
        /// 8-bit rounding.
        Eight = "8bit",
        /// JPEG at `jpeg_quality`.
        Jpeg = "jpeg",
    }
}

choice! {
    /// The generator's paint model.
    pub enum PaintMode {
        /// Porter-Duff over: paint colour and alpha.
        Pd = "pd",
        /// Kubelka-Munk reflectance R and transmittance T.
        Km = "km",
    }
}

node! {
    /// Synthetic time-lapse painting with ground truth: strokes of known paint and
    /// alpha (Porter-Duff) or R, T (Kubelka-Munk), held still every few strokes, a
    /// moving hand-like occluder with its shadow over part of the canvas, global
    /// colour drift, sensor noise and 8-bit or JPEG quantization. Frames are
    /// rendered in parallel and streamed.
    pub mod generate = "timelapse.generate",
        cites "Tan et al. 2015 (the method whose input it imitates); generator: utility",
        purity(Purity::Seeded);
    params {
        /// Canvas width in pixels.
        width: usize = 96, min = 8, max = 16384;
        /// Canvas height in pixels.
        height: usize = 96, min = 8, max = 16384;
        /// Number of frames.
        frames: usize = 150, min = 2;
        /// Number of strokes.
        strokes: usize = 12, min = 1, max = 1_000_000;
        /// Seed of all randomness.
        seed: u64 = 1, min = 0;
        /// Sensor noise σ per channel, [0, 1] units.
        noise: f64 = 0.002, min = 0.0, max = 0.5;
        /// Global colour drift amplitude (gain ±drift, offset ±drift/2).
        drift: f64 = 0.03, min = 0.0, max = 0.5;
        /// Draw the painter's hand and its shadow.
        occluder: bool = true;
        /// Quantization of the observed frames: "none", "8bit" or "jpeg".
        quantization: Quantization = Quantization::Eight;
        /// JPEG quality when quantization is "jpeg".
        jpeg_quality: u32 = 90, min = 1, max = 100;
        /// Paint model: "pd" (Porter-Duff over, paint + alpha) or "km" (Kubelka-Munk R, T).
        mode: PaintMode = PaintMode::Pd;
        /// Still frames per hold (holds make keyframes).
        hold_frames: usize = 6, min = 2;
        /// A hold follows every this many strokes.
        hold_every: usize = 3, min = 1;
    }
    inputs {}
    outputs {
        /// Observed frames (what a camera recorded).
        frames: FrameSeq,
        /// Clean frames: the painting alone, no hand, drift, noise or quantization.
        truth: FrameSeq,
        /// Occluder mask per frame (1 channel, 255 = hand/arm).
        occluder: FrameSeq,
        /// Strokes (paint, alpha or R/T, frames) and still runs.
        info: serde_json::Value,
    }
    run(ctx, p, _inp) {
        generate_run(ctx, p)
    }
}

fn generate_run(ctx: &RunCtx, p: &generate::Params) -> Result<generate::Outputs, NodeError> {
    ctx.limits
        .check_size("width", p.width as u64, p.height as u64, 3)?;
    ctx.limits.check_frames("frames", p.frames)?;
    let gp = tl::GeneratorParams {
        width: p.width,
        height: p.height,
        frames: p.frames,
        strokes: p.strokes,
        seed: p.seed,
        noise_sigma: p.noise as f32,
        drift: p.drift as f32,
        occluder: p.occluder,
        quantization: match p.quantization {
            Quantization::Off => tl::Quantization::None,
            Quantization::Jpeg => tl::Quantization::Jpeg(p.jpeg_quality as u8),
            Quantization::Eight => tl::Quantization::Eight,
        },
        mode: match p.mode {
            PaintMode::Km => tl::CompositeMode::KubelkaMunk,
            PaintMode::Pd => tl::CompositeMode::Over,
        },
        hold_frames: p.hold_frames,
        hold_every: p.hold_every,
        stroke_radius: p.width.min(p.height) as f32 / 24.0,
        ..tl::GeneratorParams::default()
    };
    let g = tl::Generator::new(gp).map_err(|e| tl_err(e, None))?;
    let n = g.frames();
    let depth = match p.quantization {
        Quantization::Off => Depth::U16,
        Quantization::Eight | Quantization::Jpeg => Depth::U8,
    };
    let (w, h) = (p.width as u32, p.height as u32);
    let mut obs = FrameSeqWriter::new(ctx.blobs.clone(), SeqShape::new(w, h, 3, depth));
    let mut truth = FrameSeqWriter::new(ctx.blobs.clone(), SeqShape::new(w, h, 3, Depth::U16));
    let mut occ = FrameSeqWriter::new(ctx.blobs.clone(), SeqShape::new(w, h, 1, Depth::U8));
    let batch = 32;
    for start in (0..n).step_by(batch) {
        ctx.check_cancel()?;
        let end = (start + batch).min(n);
        let frames: Vec<(tl::Raster, tl::GroundTruth)> = (start..end)
            .into_par_iter()
            .map(|t| g.frame(t).map_err(|e| tl_err(e, Some(t))))
            .collect::<Result<_, _>>()?;
        for (f, gt) in &frames {
            obs.push(&image_from_frame(f))?;
            truth.push(&image_from_frame(&gt.clean))?;
            occ.push(&Image::from_u8(
                w,
                h,
                1,
                gt.occluder
                    .iter()
                    .map(|&b| if b { 255 } else { 0 })
                    .collect(),
            ))?;
        }
        ctx.progress(end as u64, n as u64);
    }
    let strokes: Vec<serde_json::Value> = g
            .strokes()
            .iter()
            .map(|s| {
                let paint = match s.paint {
                    tl::Paint::Over { color, alpha } => serde_json::json!({"color": color, "alpha": alpha}),
                    tl::Paint::KubelkaMunk { r, t } => serde_json::json!({"r": r, "t": t}),
                };
                serde_json::json!({"paint": paint, "start_frame": s.start_frame, "end_frame": s.end_frame, "radius": s.radius})
            })
            .collect();
    let info = serde_json::json!({"frames": n, "width": p.width, "height": p.height, "mode": p.mode.name(), "still_runs": g.still_runs(), "strokes": strokes});
    Ok(generate::Outputs {
        frames: obs.finish()?,
        truth: truth.finish()?,
        occluder: occ.finish()?,
        info,
    })
}

node! {
    /// Compare cleaned frames with the ground truth: PSNR over all frames, PSNR over
    /// the still (keyframe) runs, and the fraction of occluder pixels still visible
    /// after cleaning (within the survival distance of the observed hand colour, and
    /// farther from the truth). Streams frame by frame.
    pub mod evaluate = "timelapse.evaluate", cites "utility", version(2);
    params {
        /// Lab distance (OpenCV 8-bit Lab units) beyond which a cleaned occluder pixel counts as surviving.
        survive_lab: f64 = 10.0, min = 0.0, max = 442.0;
    }
    inputs {
        /// Cleaned frames.
        cleaned: FrameSeq,
        /// Ground-truth frames (`timelapse.generate` truth).
        truth: FrameSeq,
        /// Observed frames (`timelapse.generate` frames).
        observed: FrameSeq,
        /// Occluder masks (`timelapse.generate` occluder).
        occluder: FrameSeq,
        /// Generator info (its still runs).
        info: serde_json::Value,
    }
    outputs { /// {psnr_all, psnr_keyframes, occluder_survival, occluder_pixels}
        metrics: serde_json::Value, }
    run(ctx, p, inp) {
        Ok(Outputs { metrics: evaluate_run(ctx, p, inp)? })
    }
}

fn evaluate_run(
    ctx: &RunCtx,
    p: &evaluate::Params,
    inp: evaluate::Inputs,
) -> Result<serde_json::Value, NodeError> {
    let seqs = [inp.cleaned, inp.truth, inp.observed, inp.occluder];
    let n = seqs[0].len;
    for (k, s) in seqs.iter().enumerate() {
        if s.len != n
            || s.shape.width != seqs[0].shape.width
            || s.shape.height != seqs[0].shape.height
        {
            return Err(NodeError::input(
                ["cleaned", "truth", "observed", "occluder"][k],
                format!(
                    "has {} frames of {}x{}, `cleaned` has {n} of {}x{}",
                    s.len, s.shape.width, s.shape.height, seqs[0].shape.width, seqs[0].shape.height
                ),
            ));
        }
    }
    let info = inp.info;
    let runs: Vec<(usize, usize)> = serde_json::from_value(info["still_runs"].clone())
        .map_err(|e| NodeError::input("info", format!("no still_runs: {e}")))?;
    let mut readers: Vec<_> = seqs.iter().map(|s| s.reader()).collect();
    let (mut se_all, mut n_all, mut se_key, mut n_key, mut occ_total, mut occ_surv) =
        (0.0f64, 0usize, 0.0f64, 0usize, 0.0f64, 0.0f64);
    for t in 0..n {
        ctx.check_cancel()?;
        let c = frame_from_image(&readers[0].frame(t)?, t)?;
        let g = frame_from_image(&readers[1].frame(t)?, t)?;
        let o = frame_from_image(&readers[2].frame(t)?, t)?;
        let m: Vec<bool> = readers[3]
            .frame(t)?
            .to_u8()
            .iter()
            .map(|&v| v > 127)
            .collect();
        let key = runs.iter().any(|&(s, e)| s <= t && t <= e);
        let ev = tl::evaluate(
            std::slice::from_ref(&c),
            std::slice::from_ref(&g),
            &[o],
            &[m],
            if key { &[(0, 0)] } else { &[] },
            p.survive_lab as f32,
        )
        .map_err(|e| tl_err(e, Some(t)))?;
        let se: f64 = c
            .data
            .iter()
            .zip(&g.data)
            .map(|(a, b)| ((a - b) as f64).powi(2))
            .sum();
        se_all += se;
        n_all += c.data.len();
        if key {
            se_key += se;
            n_key += c.data.len();
        }
        occ_total += ev.occluder_pixels as f64;
        occ_surv += ev.occluder_survival * ev.occluder_pixels as f64;
        ctx.progress(t as u64 + 1, n as u64);
    }
    let psnr = |se: f64, k: usize| {
        if k == 0 || se == 0.0 {
            serde_json::Value::Null
        } else {
            serde_json::json!(10.0 * (k as f64 / se).log10())
        }
    };
    let out = serde_json::json!({
        "psnr_all": psnr(se_all, n_all),
        "psnr_keyframes": psnr(se_key, n_key),
        "occluder_survival": if occ_total > 0.0 { occ_surv / occ_total } else { 0.0 },
        "occluder_pixels": occ_total as u64,
        "frames": n,
    });
    Ok(out)
}

pub fn register(reg: &mut Registry) {
    reg.register(generate::Node).register(evaluate::Node);
}
