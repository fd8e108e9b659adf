//! Inputs, parameters and outputs of [`stylit`](super::stylit).

use crate::error::{check_range, SynthError};
use inkgraph_raster::Raster;

/// One guide channel group: a source guide, the matching target guide, and its weight.
#[derive(Debug, Clone, PartialEq)]
pub struct GuidePair {
    /// Guide over the source (same size as the style images).
    pub source: Raster,
    /// Guide over the target (sets the output size; same channel count as `source`).
    pub target: Raster,
    /// Weight of this guide in the patch distance (split evenly over its channels, as in ebsynth).
    pub weight: f32,
}

/// How uniform patch usage is enforced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UniformityMode {
    /// ebsynth-style occupancy penalty: `cost += uniformity_weight · occupancy[s] / expected`,
    /// `expected = target pixels / source patch centres` (so 1 at perfectly uniform usage).
    Occupancy,
    /// StyLit's reverse nearest-neighbour retrieval with an error budget (Fišer et al. 2016,
    /// Sec. 5): rounds of source→target matching, each accepting the matches below the knee point
    /// of the sorted error curve, until every target patch is covered.
    Retrieval,
}

/// Parameters of [`stylit`](super::stylit). Defaults are ebsynth's.
#[derive(Debug, Clone, PartialEq)]
pub struct StylitParams {
    /// Patch side in pixels; odd and ≥ 3. Default value: 5.
    pub patch_size: usize,
    /// Pyramid levels; `None` = automatic (as many as keep the coarsest level of both source
    /// and target at least `2·patch_size + 1` pixels on its short side). Default value: `None`.
    pub pyramid_levels: Option<usize>,
    /// Search–vote (EM) iterations per level. Default value: 6.
    pub search_vote_iters: usize,
    /// PatchMatch iterations per search step. Default value: 4.
    pub patchmatch_iters: usize,
    /// Uniformity weight λ of [`UniformityMode::Occupancy`] (unused by `Retrieval`); `0`
    /// disables it. In units of the patch SSD (8-bit levels², see `stylit`). Default value: 3500.
    pub uniformity_weight: f32,
    /// Uniformity mode. Default value: [`UniformityMode::Occupancy`].
    pub uniformity: UniformityMode,
    /// Error-plateau stop of the EM loop of a level: stop once the total patch energy after a
    /// search step changed by at most this fraction from the previous step's; `0` always runs
    /// `search_vote_iters`. Default value: 0.0.
    pub plateau: f32,
    /// Weight of the style channels (all style images together) in the patch distance, split
    /// evenly over the style channels. Default value: 1.0.
    pub style_weight: f32,
    /// ebsynth's stop threshold, in 8-bit levels: after a vote, only target patches overlapping a
    /// pixel whose style changed by more than this are searched (or, in `Retrieval` mode,
    /// retrieved) again; `0` searches all. Default value: 5.0.
    pub stop_threshold: f32,
    /// Run a final pass with 3×3 patches at the finest level. Default value: false.
    pub extra_pass_3x3: bool,
    /// Random seed. Default value: 0.
    pub seed: u64,
    /// Also return the nearest-neighbour field. Default value: false.
    pub output_nnf: bool,
    /// Also return the per-pixel patch error. Default value: false.
    pub output_error: bool,
    /// Also return the source-patch usage counts in [`StylitStats::usage`]. Default value: false.
    pub output_usage: bool,
}

impl Default for StylitParams {
    fn default() -> Self {
        StylitParams {
            patch_size: 5,
            pyramid_levels: None,
            search_vote_iters: 6,
            patchmatch_iters: 4,
            uniformity_weight: 3500.0,
            uniformity: UniformityMode::Occupancy,
            plateau: 0.0,
            style_weight: 1.0,
            stop_threshold: 5.0,
            extra_pass_3x3: false,
            seed: 0,
            output_nnf: false,
            output_error: false,
            output_usage: false,
        }
    }
}

/// A nearest-neighbour field: for each target pixel, the centre of its source patch.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Nnf {
    pub width: usize,
    pub height: usize,
    /// `(x, y)` source patch centres, row-major over the target.
    pub data: Vec<[i32; 2]>,
}

/// Figures about a run.
#[derive(Debug, Clone, PartialEq)]
pub struct StylitStats {
    /// Pyramid levels used.
    pub levels: usize,
    /// Mean final patch error (guide + style SSD, 8-bit levels²) per target pixel.
    pub mean_patch_error: f64,
    /// Total patch energy: the sum of the final patch errors over the target.
    pub patch_energy: f64,
    /// The largest number of target pixels mapped to one source patch.
    pub max_reuse: u32,
    /// Fraction of valid source patches used at least once.
    pub source_coverage: f64,
    /// Seconds spent per level, coarsest first (then the 3×3 pass, if any).
    pub level_seconds: Vec<f64>,
    /// EM (search–vote) iterations run per level, coarsest first (then the 3×3 pass).
    pub em_iterations: Vec<usize>,
    /// Retrieval rounds per level, summed over its EM iterations (0 in `Occupancy` mode).
    pub retrieval_rounds: Vec<usize>,
    /// How many target pixels map to each source patch centre, row-major over the source (if
    /// `output_usage`).
    pub usage: Option<Vec<u32>>,
}

/// Result of [`stylit`](super::stylit).
#[derive(Debug, Clone, PartialEq)]
pub struct StylitOutput {
    /// The synthesized target style (channels of all style images, concatenated).
    pub image: Raster,
    /// The final nearest-neighbour field (if `output_nnf`).
    pub nnf: Option<Nnf>,
    /// Per-pixel final patch error, 1 channel (if `output_error`).
    pub error: Option<Raster>,
    pub stats: StylitStats,
}

impl StylitParams {
    /// Validates every parameter, naming the first bad one.
    pub fn validate(&self) -> Result<(), SynthError> {
        if self.patch_size < 3 || self.patch_size & 1 == 0 {
            return Err(SynthError::param(
                "patch_size",
                self.patch_size,
                "must be odd and at least 3",
            ));
        }
        if self.patch_size > 31 {
            return Err(SynthError::param(
                "patch_size",
                self.patch_size,
                "must be at most 31",
            ));
        }
        if let Some(l) = self.pyramid_levels {
            if l == 0 || l > 32 {
                return Err(SynthError::param("pyramid_levels", l, "must be in 1..=32"));
            }
        }
        if self.search_vote_iters == 0 {
            return Err(SynthError::param(
                "search_vote_iters",
                0,
                "must be at least 1",
            ));
        }
        if self.patchmatch_iters == 0 {
            return Err(SynthError::param(
                "patchmatch_iters",
                0,
                "must be at least 1",
            ));
        }
        check_range("uniformity_weight", self.uniformity_weight, 0.0, 1e12)?;
        check_range("style_weight", self.style_weight, 0.0, 1e6)?;
        check_range("stop_threshold", self.stop_threshold, 0.0, 255.0)?;
        check_range("plateau", self.plateau, 0.0, 1.0)?;
        Ok(())
    }
}
