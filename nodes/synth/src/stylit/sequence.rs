//! Frame-by-frame synthesis of a sequence with controllable temporal flicker.
//!
//! Each frame is synthesized independently from the same exemplar with the same seed. Temporal
//! noise (flicker) is controlled by blurring the appearance guide, as in the StyLit family's
//! video use (Fišer et al. 2016, Sec. 6; Fišer et al. 2017, "Example-Based Synthesis of
//! Stylized Facial Animations", Sec. 4): a stronger blur removes the high-frequency guide detail
//! that changes from frame to frame, so consecutive frames pick more similar patches (less
//! flicker, less detail). Optionally the previous output is added as a temporal guide
//! (source: the style itself; target: the previous frame's result).

use super::params::{GuidePair, StylitOutput, StylitParams};
use super::stylit;
use crate::error::{check_range, SynthError};
use crate::gaussian::gaussian_blur;
use inkgraph_raster::Raster;

/// Parameters of [`stylit_sequence`].
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceParams {
    /// Per-frame synthesis parameters (the same seed is used for every frame).
    pub stylit: StylitParams,
    /// Index of the appearance guide among the guides whose blur is controlled. Default value:
    /// `Some(0)`.
    pub appearance_guide: Option<usize>,
    /// Gaussian σ (pixels) applied to the appearance guide, source and target alike; larger means
    /// less flicker. Default value: 0.0 (no blur).
    pub appearance_blur: f32,
    /// Weight of the temporal guide (previous output); `0` disables it. Default value: 0.0.
    pub temporal_weight: f32,
}

impl Default for SequenceParams {
    fn default() -> Self {
        SequenceParams {
            stylit: StylitParams::default(),
            appearance_guide: Some(0),
            appearance_blur: 0.0,
            temporal_weight: 0.0,
        }
    }
}

/// Synthesizes every frame of a sequence.
///
/// `source_guides[i]` pairs with `frames[f][i]` (the target guides of frame `f`) under weight
/// `weights[i]`. Errors name the frame.
pub fn stylit_sequence(
    style: &[Raster],
    source_guides: &[Raster],
    weights: &[f32],
    frames: &[Vec<Raster>],
    params: &SequenceParams,
) -> Result<Vec<StylitOutput>, SynthError> {
    if source_guides.len() != weights.len() {
        return Err(SynthError::param(
            "weights",
            weights.len(),
            &format!(
                "expected one weight per source guide ({})",
                source_guides.len()
            ),
        ));
    }
    check_range("appearance_blur", params.appearance_blur, 0.0, 1e3)?;
    check_range("temporal_weight", params.temporal_weight, 0.0, 1e9)?;
    if let Some(a) = params.appearance_guide {
        if a >= source_guides.len() {
            return Err(SynthError::param(
                "appearance_guide",
                a,
                &format!("only {} guides", source_guides.len()),
            ));
        }
    }
    let blur = |img: &Raster, i: usize| -> Result<Raster, SynthError> {
        if params.appearance_guide == Some(i) && params.appearance_blur > 0.0 {
            gaussian_blur(img, params.appearance_blur)
        } else {
            Ok(img.clone())
        }
    };
    let src: Vec<Raster> = source_guides
        .iter()
        .enumerate()
        .map(|(i, g)| blur(g, i))
        .collect::<Result<_, _>>()?;
    let style_names: Vec<String> = (0..style.len()).map(|i| format!("style[{i}]")).collect();
    let style_cat = if params.temporal_weight > 0.0 {
        let names: Vec<&str> = style_names.iter().map(String::as_str).collect();
        Some(Raster::concat_channels(
            &style.iter().collect::<Vec<_>>(),
            &names,
        )?)
    } else {
        None
    };
    let mut out: Vec<StylitOutput> = Vec::with_capacity(frames.len());
    for (fi, frame) in frames.iter().enumerate() {
        let wrap = |e: SynthError| SynthError::Frame {
            frame: fi,
            source: Box::new(e),
        };
        if frame.len() != src.len() {
            return Err(wrap(SynthError::param(
                "frames",
                frame.len(),
                &format!("expected {} target guides", src.len()),
            )));
        }
        let mut pairs = Vec::with_capacity(src.len() + 1);
        for (i, (s, t)) in src.iter().zip(frame).enumerate() {
            pairs.push(GuidePair {
                source: s.clone(),
                target: blur(t, i).map_err(wrap)?,
                weight: weights[i],
            });
        }
        if let (Some(sc), Some(prev)) = (&style_cat, out.last()) {
            pairs.push(GuidePair {
                source: sc.clone(),
                target: prev.image.clone(),
                weight: params.temporal_weight,
            });
        }
        out.push(stylit(style, &pairs, &params.stylit).map_err(wrap)?);
    }
    Ok(out)
}
