//! As-rigid-as-possible image registration (Sýkora, Dingliana, Collins, "As-rigid-as-
//! possible image registration for hand-drawn cartoon animations", NPAR 2009), its layered
//! variant (ToonSynth, thesis ch. 6 §3.1) and manual pins.
//!
//! The source shape is embedded in a lattice of control points ([`Lattice`], §3.1). Two
//! phases alternate:
//! - *pushing* (§3.2, [`block`]): every control point moves to the least-SSD shift of its
//!   source neighbourhood in the target, within a search radius that shrinks over the
//!   iterations; line drawings are matched on a distance transform or a blur
//!   ([`Prefilter`]);
//! - *regularization* (§3.3, [`regularize`]): shape matching of every lattice square to a
//!   rigid transform, the overlapping squares averaged at shared corners.
//!
//! The loop runs coarse to fine over an image pyramid (§3.4). The layered variant
//! registers one lattice per layer, each pushed only by its own layer's pixels inside its
//! mask, and joins the lattices at junctions (soft point constraints between two layers).
//! Pins are user-given targets for points; the squares holding a pin are not pushed and
//! fit the pin with a large weight (ToonSynth: "dragging a control point").
//!
//! Departures, all options or documented: the target is sampled in each point's current
//! rotated frame (the paper compares axis-aligned blocks); the least-SSD shift is refined
//! to sub-pixel by a parabola (`subpixel`); a block whose source content is flat (no ink
//! within the distance clamp) does not push; in a layered registration a layer's blocks
//! ignore the target where the layers in front cover it (`occlusion`,
//! [`block::ssd_surface_visible`]).

pub mod block;
pub mod lattice;
pub mod prefilter;
pub mod pyramid;
pub mod regularize;
mod solve;

pub use lattice::{Lattice, Located};
pub use prefilter::{prefilter, Prefilter};
pub use solve::{register, register_layered, register_layered_with_progress};

/// The pushing phase's schedule, shared with the quadratic registration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PushParams {
    /// What block matching compares on the coarser levels.
    pub prefilter: Prefilter,
    /// What it compares on the finest level, if different (e.g. a light blur that keeps
    /// the pencil texture, which locates a point along a line too, after a distance
    /// transform has brought the lines together).
    pub fine_prefilter: Option<Prefilter>,
    /// How many of the finest levels use `fine_prefilter`.
    pub fine_levels: usize,
    /// Block half-size (a block is `2·block + 1` px square), in pixels of each level.
    pub block: usize,
    /// Search radius at the coarsest level (level px); it shrinks linearly to 1.
    pub radius: usize,
    /// Search radius at the finer levels (level px); it shrinks linearly to 1.
    pub fine_radius: usize,
    /// Pyramid levels (fewer if the image is small: the coarsest side stays ≥ 32 px).
    pub levels: usize,
    /// Push/regularize iterations per level.
    pub iterations: usize,
    /// Refine the least-SSD shift to sub-pixel.
    pub subpixel: bool,
}

impl Default for PushParams {
    fn default() -> Self {
        PushParams {
            prefilter: Prefilter::default(),
            fine_prefilter: Some(Prefilter::Intensity),
            fine_levels: 1,
            block: 5,
            radius: 6,
            fine_radius: 2,
            levels: 3,
            iterations: 20,
            subpixel: true,
        }
    }
}

impl PushParams {
    /// Errors naming the parameter that is out of range.
    pub fn validate(&self) -> Result<(), crate::RegisterError> {
        let bad = |input: &str, detail: &str| {
            Err(crate::RegisterError::Invalid {
                input: input.into(),
                detail: detail.into(),
            })
        };
        if self.block == 0 || self.block > 64 {
            return bad("block", "the block half-size must be in 1..=64 px");
        }
        if self.radius == 0 || self.radius > 64 || self.fine_radius == 0 || self.fine_radius > 64 {
            return bad("radius", "search radii must be in 1..=64 px");
        }
        if self.levels == 0 || self.levels > 8 {
            return bad("levels", "pyramid levels must be in 1..=8");
        }
        if self.iterations == 0 {
            return bad("iterations", "at least one iteration per level");
        }
        for p in [Some(self.prefilter), self.fine_prefilter]
            .into_iter()
            .flatten()
        {
            check_prefilter(p)?;
        }
        Ok(())
    }

    /// The prefilter of pyramid level `level`.
    pub fn prefilter_at(&self, level: usize) -> Prefilter {
        match self.fine_prefilter {
            Some(f) if level < self.fine_levels => f,
            _ => self.prefilter,
        }
    }

    /// The search radius of iteration `k` on a level that starts at `r0`.
    pub fn radius_at(&self, r0: usize, k: usize) -> usize {
        if self.iterations <= 1 {
            return r0;
        }
        let t = k as f64 / (self.iterations - 1) as f64;
        ((r0 as f64 - (r0 as f64 - 1.0) * t).round() as usize).max(1)
    }
}

fn check_prefilter(p: Prefilter) -> Result<(), crate::RegisterError> {
    let ok = match p {
        Prefilter::Intensity => true,
        Prefilter::Blur { sigma } => sigma.is_finite() && sigma >= 0.0,
        Prefilter::Distance { threshold, max } => {
            threshold.is_finite() && max.is_finite() && max > 0.0
        }
    };
    if ok {
        Ok(())
    } else {
        Err(crate::RegisterError::Invalid {
            input: "prefilter".into(),
            detail: format!("{p:?}: blur sigma must be finite and >= 0, distance max > 0"),
        })
    }
}

/// Parameters of the ARAP registration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArapParams {
    /// Lattice square side (px at full resolution).
    pub spacing: usize,
    pub push: PushParams,
    /// Regularization rounds after each push (more is stiffer).
    pub rigidity: usize,
    /// Weight of a pin in its square's rigid fit (each corner weighs 1).
    pub pin_weight: f64,
    /// Weight of a junction in the rigid fits of both layers' squares.
    pub junction_weight: f64,
    /// Layered registration (layers back to front): a layer's blocks do not count the
    /// target samples that the layers in front of it cover at their current meshes, and
    /// their SSD is the mean over the samples counted (a departure from ToonSynth §3.1,
    /// whose layers are matched against the whole target; `false` gives that form).
    pub occlusion: bool,
}

impl Default for ArapParams {
    fn default() -> Self {
        ArapParams {
            spacing: 16,
            push: PushParams::default(),
            rigidity: 10,
            pin_weight: 20.0,
            junction_weight: 4.0,
            occlusion: true,
        }
    }
}

/// One layer of a layered registration: its source content, the mask of its pixels (one
/// channel, inside where > 0.5) and the image it is registered to (the whole target frame,
/// or the layer's own segment of it).
#[derive(Debug, Clone, Copy)]
pub struct Layer<'a> {
    pub source: &'a inkgraph_raster::Raster,
    pub mask: &'a inkgraph_raster::Raster,
    pub target: &'a inkgraph_raster::Raster,
}

/// A manual pin: source point `at` of layer `layer` must land on target point `to`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pin {
    pub layer: usize,
    pub at: [f64; 2],
    pub to: [f64; 2],
}

/// Where layers `a` and `b` are stitched together: source point `at` lies in both
/// lattices and both must move it to the same place.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Junction {
    pub a: usize,
    pub b: usize,
    pub at: [f64; 2],
}

/// A lattice as a triangle mesh: rest vertices, deformed vertices, triangles.
pub type MeshView<'a> = (&'a [[f64; 2]], &'a [[f64; 2]], Vec<[usize; 3]>);

/// One layer's registered lattice: the warp from source to target.
#[derive(Debug, Clone, PartialEq)]
pub struct RegisteredLattice {
    pub lattice: Lattice,
    /// Deformed position of each control point, in target pixels.
    pub deformed: Vec<[f64; 2]>,
}

impl RegisteredLattice {
    /// Where the warp sends source point `p` (bilinear in its square); `None` outside the
    /// lattice.
    pub fn map(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        let at = self.lattice.locate(p)?;
        Some(self.lattice.interpolate(&self.deformed, at))
    }

    /// The warp as a triangle mesh: rest vertices, deformed vertices, triangles.
    pub fn mesh(&self) -> MeshView<'_> {
        (&self.lattice.rest, &self.deformed, self.lattice.triangles())
    }
}

/// Checks one (unnamed-layer) input and builds its lattice and the matching pyramids
/// (source, mask, target), level 0 first.
pub(crate) fn solve_prepare(
    layer: &Layer,
    spacing: usize,
    push: &PushParams,
) -> Result<SolveInputs, crate::RegisterError> {
    solve::prepare_layer(layer, 0, spacing, push, false)
}

/// Lattice, source, mask and target pyramids.
pub(crate) type SolveInputs = (
    Lattice,
    Vec<inkgraph_raster::Raster>,
    Vec<inkgraph_raster::Raster>,
    Vec<inkgraph_raster::Raster>,
);

pub(crate) use solve::dilate as dilate_mask;
pub(crate) use solve::informative as informative_block;
