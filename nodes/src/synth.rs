//! Guided patch synthesis (StyLit, Fišer et al. 2016) and its filters, as nodes
//! over the `inkgraph-synth` kernels.

use inkgraph_graph::params::Choice;
use inkgraph_graph::value::{Depth, FrameSeqWriter, SeqShape};
use inkgraph_graph::{choice, node, params, FrameSeq, Image, NodeError, Purity, Registry, RunCtx};
use inkgraph_synth as sy;

use crate::convert::{image_from_raster, raster_from_image};

const CITE: &str = "Fišer, Jamriška, Lukáč, Shechtman, Asente, Lu, Sýkora: StyLit: Illumination-Guided Example-Based Stylization of 3D Renderings, SIGGRAPH 2016";

fn sy_err(e: sy::SynthError) -> NodeError {
    NodeError::other(e.to_string())
}

choice! {
    /// How StyLit keeps patch usage uniform.
    pub enum Uniformity { Occupancy = "occupancy", Retrieval = "retrieval" }
}

impl From<Uniformity> for sy::UniformityMode {
    fn from(u: Uniformity) -> sy::UniformityMode {
        match u {
            Uniformity::Occupancy => sy::UniformityMode::Occupancy,
            Uniformity::Retrieval => sy::UniformityMode::Retrieval,
        }
    }
}

params! {
    /// Params of `synth.stylit` and `synth.stylit_sequence` (ebsynth-compatible defaults).
    pub struct StylitNodeParams {
        /// One weight per guide pair, in order (ebsynth convention: each guide's weight is split over its channels). Empty: 1 for every pair.
        weights: Vec<f64> = vec![], min = 0.0;
        /// Patch side in pixels; odd and at least 3.
        patch_size: usize = 5, min = 3, max = 31, rule = Odd;
        /// Pyramid levels; 0 chooses automatically from the image size.
        pyramid_levels: usize = 0, min = 0, max = 32;
        /// Search–vote (EM) iterations per level.
        search_vote_iters: usize = 6, min = 1, max = 100;
        /// PatchMatch iterations per search step.
        patchmatch_iters: usize = 4, min = 1, max = 100;
        /// Uniformity weight (patch SSD units, 8-bit levels²). 0 disables uniformity.
        uniformity_weight: f64 = 3500.0, min = 0.0, max = 1e9;
        /// How patch usage is kept uniform: "occupancy" (ebsynth-style penalty normalised by the expected count) or "retrieval" (StyLit's reverse nearest-neighbour retrieval with the knee-point error budget).
        uniformity: Uniformity = Uniformity::Occupancy;
        /// Error-plateau stop: a pyramid level's EM loop ends once the patch energy changes by at most this fraction between two iterations (0: always run search_vote_iters).
        plateau: f64 = 0.0, min = 0.0, max = 1.0;
        /// Weight of the style channels in the patch distance.
        style_weight: f64 = 1.0, min = 0.0, max = 1e6;
        /// Run a final pass with 3×3 patches at the finest level.
        extra_pass_3x3: bool = false;
        /// Seed of PatchMatch.
        seed: u64 = 0, min = 0;
        /// Sequence only: Gaussian σ (pixels) on the appearance guide (the first pair); more blur, less flicker.
        appearance_blur: f64 = 0.0, min = 0.0, max = 1000.0;
        /// Sequence only: weight of the previous output as an extra temporal guide (0: off).
        temporal_weight: f64 = 0.0, min = 0.0, max = 1e9;
    }
}

fn stylit_params(p: &StylitNodeParams) -> sy::StylitParams {
    sy::StylitParams {
        patch_size: p.patch_size,
        pyramid_levels: (p.pyramid_levels > 0).then_some(p.pyramid_levels),
        search_vote_iters: p.search_vote_iters,
        patchmatch_iters: p.patchmatch_iters,
        uniformity_weight: p.uniformity_weight as f32,
        uniformity: p.uniformity.into(),
        plateau: p.plateau as f32,
        style_weight: p.style_weight as f32,
        extra_pass_3x3: p.extra_pass_3x3,
        seed: p.seed,
        output_nnf: true,
        output_error: true,
        ..sy::StylitParams::default()
    }
}

fn weights(p: &StylitNodeParams, n: usize) -> Result<Vec<f32>, NodeError> {
    if p.weights.is_empty() {
        return Ok(vec![1.0; n]);
    }
    if p.weights.len() != n {
        return Err(NodeError::param(
            "weights",
            format!("{} weights for {n} guide pairs", p.weights.len()),
        ));
    }
    Ok(p.weights.iter().map(|&w| w as f32).collect())
}

node! {
    /// Guided patch-based synthesis (StyLit): transfer the style images onto the
    /// target guides, matching patches by the weighted guide channels
    /// (source_guides[i] ↔ target_guides[i]) plus the style, coarse to fine with
    /// PatchMatch and search–vote iterations, with uniform patch usage by an
    /// occupancy penalty or StyLit's error-budget retrieval. Deterministic at any
    /// thread count for a given seed.
    pub mod stylit = "synth.stylit", cites CITE, purity(Purity::Seeded), version(2);
    params (StylitNodeParams)
    inputs {
        /// Style image(s) (e.g. RGB, or RGB then alpha); their channels are concatenated.
        style: Vec<Image>,
        /// Guides of the style exemplar, one per pair.
        source_guides: Vec<Image>,
        /// Guides of the target, one per pair; they set the output size.
        target_guides: Vec<Image>,
    }
    outputs {
        /// The synthesized image (style channels).
        image: Image,
        /// Nearest-neighbour field: source x, y of each output pixel (2 channels, pixels, f32).
        nnf: Image,
        /// Per-pixel patch error (1 channel, f32).
        error: Image,
        /// Levels, mean patch error, patch energy, max reuse, source coverage, EM iterations and retrieval rounds per level (coarsest first).
        stats: serde_json::Value,
    }
    run(ctx, p, inp) {
        stylit_run(ctx, p, inp)
    }
}

fn stylit_run(
    ctx: &RunCtx,
    p: &StylitNodeParams,
    inp: stylit::Inputs,
) -> Result<stylit::Outputs, NodeError> {
    let style: Vec<sy::Raster> = inp.style.iter().map(|i| raster_from_image(i)).collect();
    let (src, dst) = (inp.source_guides, inp.target_guides);
    if src.len() != dst.len() {
        return Err(NodeError::input(
            "target_guides",
            format!(
                "{} target guides for {} source guides: they pair up in order",
                dst.len(),
                src.len()
            ),
        ));
    }
    let w = weights(p, src.len())?;
    let guides: Vec<sy::GuidePair> = src
        .iter()
        .zip(&dst)
        .zip(&w)
        .map(|((s, t), &weight)| sy::GuidePair {
            source: raster_from_image(s),
            target: raster_from_image(t),
            weight,
        })
        .collect();
    let out = sy::stylit_with_progress(&style, &guides, &stylit_params(p), ctx.progress)
        .map_err(sy_err)?;
    let (tw, th) = (out.image.width as u32, out.image.height as u32);
    let nnf = out
        .nnf
        .as_ref()
        .map(|n| {
            Image::from_f32(
                tw,
                th,
                2,
                n.data
                    .iter()
                    .flat_map(|[x, y]| [*x as f32, *y as f32])
                    .collect(),
            )
        })
        .unwrap_or_else(|| Image::zeros(tw, th, 2));
    let err = out
        .error
        .map(image_from_raster)
        .unwrap_or_else(|| Image::zeros(tw, th, 1));
    let s = &out.stats;
    let stats = serde_json::json!({"levels": s.levels, "mean_patch_error": s.mean_patch_error, "patch_energy": s.patch_energy, "max_reuse": s.max_reuse, "source_coverage": s.source_coverage, "uniformity": p.uniformity.name(), "em_iterations": s.em_iterations, "retrieval_rounds": s.retrieval_rounds});
    // (Per-level timings are not part of the output: cached outputs must be deterministic.)
    Ok(stylit::Outputs {
        image: image_from_raster(out.image),
        nnf,
        error: err,
        stats,
    })
}

node! {
    /// StyLit over a sequence: each frame of the target guide sequences is
    /// synthesized with the same seed; flicker is controlled by blurring the
    /// appearance guide (the first pair) and optionally by the previous output as
    /// a temporal guide.
    pub mod stylit_sequence = "synth.stylit_sequence", cites CITE, purity(Purity::Seeded), version(2);
    params (StylitNodeParams)
    inputs {
        /// Style image(s).
        style: Vec<Image>,
        /// Guides of the style exemplar.
        source_guides: Vec<Image>,
        /// One frame sequence per guide pair, all the same length.
        target_guides: Vec<FrameSeq>,
    }
    outputs { /// Synthesized frames.
        frames: FrameSeq, }
    run(ctx, p, inp) {
        Ok(Outputs { frames: stylit_sequence_run(ctx, p, inp)? })
    }
}

fn stylit_sequence_run(
    ctx: &RunCtx,
    p: &StylitNodeParams,
    inp: stylit_sequence::Inputs,
) -> Result<FrameSeq, NodeError> {
    let style: Vec<sy::Raster> = inp.style.iter().map(|i| raster_from_image(i)).collect();
    let src: Vec<sy::Raster> = inp
        .source_guides
        .iter()
        .map(|i| raster_from_image(i))
        .collect();
    let seqs = inp.target_guides;
    if seqs.len() != src.len() {
        return Err(NodeError::input(
            "target_guides",
            format!(
                "{} target sequences for {} source guides",
                seqs.len(),
                src.len()
            ),
        ));
    }
    let n = seqs[0].len;
    if let Some(s) = seqs.iter().find(|s| s.len != n) {
        return Err(NodeError::input(
            "target_guides",
            format!("sequences differ in length ({} vs {n})", s.len),
        ));
    }
    ctx.limits.check_frames("target_guides", n)?;
    let w = weights(p, src.len())?;
    let frames: Vec<Vec<sy::Raster>> = (0..n)
        .map(|f| {
            seqs.iter()
                .map(|s| s.frame(f).map(|i| raster_from_image(&i)))
                .collect::<Result<Vec<_>, _>>()
        })
        .collect::<Result<_, _>>()?;
    let sp = sy::SequenceParams {
        stylit: sy::StylitParams {
            output_nnf: false,
            output_error: false,
            ..stylit_params(p)
        },
        appearance_guide: Some(0),
        appearance_blur: p.appearance_blur as f32,
        temporal_weight: p.temporal_weight as f32,
    };
    let outs = sy::stylit_sequence(&style, &src, &w, &frames, &sp).map_err(sy_err)?;
    let first = &outs[0].image;
    let mut wr = FrameSeqWriter::new(
        ctx.blobs.clone(),
        SeqShape::new(
            first.width as u32,
            first.height as u32,
            first.channels as u8,
            Depth::U8,
        ),
    );
    for (i, o) in outs.into_iter().enumerate() {
        wr.push(&image_from_raster(o.image))?;
        ctx.progress(i as u64 + 1, n as u64);
    }
    Ok(wr.finish()?)
}

node! {
    /// Flow-based difference-of-Gaussians line extraction with an edge tangent
    /// flow (Kang, Lee, Chui 2007).
    pub mod fdog = "filter.fdog", cites "Kang, Lee, Chui: Coherent Line Drawing, NPAR 2007";
    params {
        /// Edge tangent flow kernel radius μ, pixels.
        etf_radius: usize = 5, min = 1, max = 64;
        /// ETF refinement iterations.
        etf_iterations: usize = 3, min = 0, max = 20;
        /// DoG centre scale σ_c (line width), pixels; σ_s = 1.6 σ_c.
        sigma_c: f64 = 1.0, min = 0.1, max = 20.0;
        /// Smoothing along the flow σ_m (line coherence), pixels.
        sigma_m: f64 = 3.0, min = 0.1, max = 50.0;
        /// DoG surround weight ρ (noise level).
        rho: f64 = 0.99, min = 0.0, max = 1.0;
        /// Threshold τ (intensities in [0, 1]).
        tau: f64 = 0.99, min = 0.0, max = 1.0;
        /// Iterated FDoG passes.
        iterations: usize = 1, min = 1, max = 10;
    }
    inputs { /// Input image (luminance is used).
        image: Image, }
    outputs {
        /// Binary lines: 0 on lines, 1 elsewhere (1 channel).
        lines: Image,
        /// The filter response before thresholding (1 channel).
        response: Image,
    }
    run(_ctx, p, inp) {
        let fp = sy::FdogParams {
            etf_radius: p.etf_radius,
            etf_iterations: p.etf_iterations,
            sigma_c: p.sigma_c as f32,
            sigma_m: p.sigma_m as f32,
            rho: p.rho as f32,
            tau: p.tau as f32,
            fdog_iterations: p.iterations,
            ..Default::default()
        };
        let out = sy::fdog(&raster_from_image(inp.image), &fp).map_err(sy_err)?;
        Ok(Outputs { lines: image_from_raster(out.lines), response: image_from_raster(out.response) })
    }
}

node! {
    /// Joint (cross) bilateral filter: smooth `image` with spatial σ and range σ
    /// measured on a separate `guide` image, as ToonSynth does for its appearance
    /// guide (σ_space 5, σ_intensity 1).
    pub mod joint_bilateral = "filter.joint_bilateral",
        cites "Dvorožňák, Li, Lu, Kavan, Sýkora: ToonSynth, SIGGRAPH 2018; Petschnigg et al. / Eisemann & Durand 2004";
    params {
        /// Spatial σ in pixels.
        sigma_space: f64 = 5.0, min = 0.001, max = 1000.0;
        /// Range σ in 8-bit levels of the guide.
        sigma_intensity: f64 = 1.0, min = 0.001, max = 1000.0;
    }
    inputs {
        /// Image to filter.
        image: Image,
        /// Guide image (same size).
        guide: Image,
    }
    outputs { /// Filtered image.
        image: Image, }
    run(_ctx, p, inp) {
        let bp = sy::BilateralParams { sigma_space: p.sigma_space as f32, sigma_intensity: p.sigma_intensity as f32 };
        let out = sy::joint_bilateral(&raster_from_image(inp.image), &raster_from_image(inp.guide), &bp).map_err(sy_err)?;
        Ok(Outputs { image: image_from_raster(out) })
    }
}

node! {
    /// Separable Gaussian blur (sampled, normalised kernel of radius ⌈3σ⌉, clamp-to-edge borders).
    pub mod gaussian_blur = "filter.gaussian_blur", cites "utility";
    params {
        /// Standard deviation in pixels (kernel radius ⌈3σ⌉, clamp-to-edge borders). 0 copies the image.
        sigma: f64 = 2.0, min = 0.0, max = 1000.0;
    }
    inputs { /// Input image.
        image: Image, }
    outputs { /// Blurred image (f32).
        image: Image, }
    run(_ctx, p, inp) {
        let out = sy::gaussian_blur(&raster_from_image(inp.image), p.sigma as f32).map_err(sy_err)?;
        Ok(Outputs { image: image_from_raster(out) })
    }
}

node! {
    /// Guide for stroke transfer: threshold a mask channel at 0.5, then blur it
    /// (the rigid-body method's FDoG-plus-Gaussian guide when fed FDoG lines).
    pub mod stroke_mask = "guide.stroke_mask", cites "utility";
    params {
        /// Channel of the mask image to threshold at 0.5.
        channel: usize = 0, min = 0, max = 64;
        /// Gaussian σ of the blur, pixels.
        sigma: f64 = 4.0, min = 0.0, max = 1000.0;
    }
    inputs { /// Mask or line image.
        mask: Image, }
    outputs { /// Blurred 1-channel guide.
        guide: Image, }
    run(_ctx, p, inp) {
        let out = sy::stroke_mask_guide(&raster_from_image(inp.mask), p.channel, p.sigma as f32).map_err(sy_err)?;
        Ok(Outputs { guide: image_from_raster(out) })
    }
}

node! {
    /// Segmentation-label image (1 channel, integer labels as 8- or 16-bit values)
    /// to a colour guide with distinct, deterministic colours per label.
    pub mod labels = "guide.labels", cites "utility";
    params {}
    inputs { /// Label image (1 channel).
        labels: Image, }
    outputs { /// RGB guide.
        guide: Image, }
    run(_ctx, _p, inp) {
        Ok(Outputs { guide: label_guide(inp.labels)? })
    }
}

fn label_guide(img: &Image) -> Result<Image, NodeError> {
    if img.channels != 1 {
        return Err(NodeError::input(
            "labels",
            format!("expected 1 channel, found {}", img.channels),
        ));
    }
    let labels: Vec<u32> = match &img.data {
        inkgraph_graph::Pixels::U8(d) => d.iter().map(|&v| v as u32).collect(),
        inkgraph_graph::Pixels::U16(d) => d.iter().map(|&v| v as u32).collect(),
        inkgraph_graph::Pixels::F32(d) => d.iter().map(|&v| v.max(0.0).round() as u32).collect(),
    };
    let out =
        sy::label_color_guide(&labels, img.width as usize, img.height as usize).map_err(sy_err)?;
    Ok(image_from_raster(out))
}

pub fn register(reg: &mut Registry) {
    reg.register(stylit::Node)
        .register(stylit_sequence::Node)
        .register(fdog::Node)
        .register(joint_bilateral::Node)
        .register(gaussian_blur::Node)
        .register(stroke_mask::Node)
        .register(labels::Node);
}
