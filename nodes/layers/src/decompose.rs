//! Whole-video decomposition: one layer per consecutive frame pair (Tan et al. 2015, §4),
//! stored sparsely in a [`LayerStack`]. Layer `k` turns frame `k` into frame `k + 1` and has
//! painting time `k`.

use crate::closest_paint::{closest_paint_into, ClosestPaintParams, ClosestPaintReport};
use crate::error::{LayersError, Result};
use crate::image::{at_frame, check_size, filled_raster, Raster, KM, RGBA};
use crate::km::km_decompose_into;
use crate::km_mix::{KmMixParams, KmMixState};
use crate::pd::{small_alpha_into, SmallAlphaParams};
use crate::store::{LayerModel, LayerStack};

/// Which decomposition to run per frame pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Porter-Duff SMALL-ALPHA (§4).
    SmallAlpha(SmallAlphaParams),
    /// Porter-Duff CLOSEST-PAINT (§4).
    ClosestPaint(ClosestPaintParams),
    /// Kubelka-Munk layering, maximum transmittance (§4).
    KubelkaMunk,
    /// Kubelka-Munk mixing, minimal change of absorption and scattering (thesis App. C).
    KubelkaMunkMix(KmMixParams),
}

impl Method {
    /// The layer model the method produces.
    pub fn model(&self) -> LayerModel {
        match self {
            Method::SmallAlpha(_) | Method::ClosestPaint(_) => LayerModel::PorterDuff,
            Method::KubelkaMunk => LayerModel::KubelkaMunk,
            Method::KubelkaMunkMix(_) => LayerModel::KubelkaMunkMix,
        }
    }
}

/// A decomposed video: the layer stack and, for CLOSEST-PAINT, one report per frame pair.
#[derive(Debug, Clone, PartialEq)]
pub struct Decomposition {
    /// One layer per frame pair.
    pub stack: LayerStack,
    /// CLOSEST-PAINT reports (empty for other methods).
    pub reports: Vec<ClosestPaintReport>,
    /// Kubelka-Munk mixing: channel samples without an exact solution, moved to the
    /// reflectance floor ([`crate::km_mix::MixStep::Clamped`]); 0 for other methods.
    pub mix_clamped: usize,
}

/// Streaming decomposition: feed consecutive frame pairs one at a time, so a
/// long video never has to be in memory. [`decompose_video`] is this over a slice.
pub struct Decomposer {
    method: Method,
    width: usize,
    height: usize,
    stack: LayerStack,
    reports: Vec<ClosestPaintReport>,
    pd: Raster,
    km: Option<Raster>,
    /// Mixing: the running state (from the first `before`) and the layer buffer.
    mix: Option<(Option<KmMixState>, Raster)>,
    mix_clamped: usize,
}

impl Decomposer {
    /// A decomposer for `width`×`height` frames.
    pub fn new(method: Method, width: usize, height: usize) -> Result<Self> {
        let km = if method.model() == LayerModel::KubelkaMunk {
            Some(filled_raster(width, height, &[0.0; KM])?)
        } else {
            None
        };
        let mix = if method.model() == LayerModel::KubelkaMunkMix {
            Some((None, filled_raster(width, height, &[0.0; KM])?))
        } else {
            None
        };
        Ok(Decomposer {
            method,
            width,
            height,
            stack: LayerStack::new(method.model(), width, height)?,
            reports: Vec::new(),
            pd: filled_raster(width, height, &[0.0; RGBA])?,
            km,
            mix,
            mix_clamped: 0,
        })
    }

    /// Decompose the pair (frame `k` = `before`, frame `k + 1` = `after`) into the
    /// layer of painting time `k`. Errors name the frame. Mixing keeps a running state:
    /// only the first pushed `before` is read (it starts the state), and pairs must come
    /// in video order.
    pub fn push(&mut self, before: &Raster, after: &Raster, k: usize) -> Result<()> {
        for (f, i) in [(before, k), (after, k + 1)] {
            check_size(
                "frame",
                f.width,
                f.height,
                "frame 0",
                self.width,
                self.height,
            )
            .map_err(|e| at_frame(e, i))?;
        }
        let tag = |e: LayersError| match e {
            LayersError::NonFinite { ref input, .. }
            | LayersError::OutOfRange { ref input, .. }
            | LayersError::Channels { ref input, .. }
                if input == "after" =>
            {
                at_frame(e, k + 1)
            }
            other => at_frame(other, k),
        };
        let (b, a) = (before, after);
        match &self.method {
            Method::SmallAlpha(p) => small_alpha_into(b, a, p, &mut self.pd).map_err(tag)?,
            Method::ClosestPaint(p) => self
                .reports
                .push(closest_paint_into(b, a, p, &mut self.pd).map_err(tag)?),
            Method::KubelkaMunkMix(p) => {
                if let Some((state, layer)) = self.mix.as_mut() {
                    if state.is_none() {
                        *state = Some(KmMixState::from_first_frame(b).map_err(tag)?);
                    }
                    let st = state.as_mut().expect("state set above");
                    self.mix_clamped += st.push(a, p, layer).map_err(tag)?;
                }
            }
            Method::KubelkaMunk => {
                if let Some(km) = self.km.as_mut() {
                    km_decompose_into(b, a, km).map_err(tag)?;
                }
            }
        }
        match (self.km.as_ref(), self.mix.as_ref()) {
            (Some(l), _) => self.stack.push(l, k as f64),
            (_, Some((_, l))) => self.stack.push(l, k as f64),
            _ => self.stack.push(&self.pd, k as f64),
        }
    }

    /// The layers decomposed so far.
    pub fn stack(&self) -> &LayerStack {
        &self.stack
    }

    /// The stack and the CLOSEST-PAINT reports.
    pub fn finish(self) -> Decomposition {
        Decomposition {
            stack: self.stack,
            reports: self.reports,
            mix_clamped: self.mix_clamped,
        }
    }
}

/// Decomposes `frames` (at least two, all the same size, values in `[0,1]`) into one layer
/// per consecutive pair with `method`. Errors name the frame index.
pub fn decompose_video(frames: &[Raster], method: &Method) -> Result<Decomposition> {
    if frames.len() < 2 {
        return Err(LayersError::Empty {
            input: format!("frames (need at least 2, got {})", frames.len()),
            width: 0,
            height: 0,
        });
    }
    let mut d = Decomposer::new(*method, frames[0].width, frames[0].height)?;
    for k in 0..frames.len() - 1 {
        d.push(&frames[k], &frames[k + 1], k)?;
    }
    Ok(d.finish())
}
