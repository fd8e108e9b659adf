//! Kernels of the StyLit guided patch-synthesis family (Fišer et al., SIGGRAPH 2016) with its
//! filters: FDoG line extraction (Kang et al. 2007), the joint bilateral filter, a separable
//! Gaussian blur and guide builders. Pure functions over [`Raster`] (the kernel crates' one image type, from
//! `inkgraph-raster`), no engine dependency.

pub mod bilateral;
pub mod error;
pub mod fdog;
pub mod gaussian;
pub mod guides;
pub mod stylit;

pub use bilateral::{joint_bilateral, BilateralParams};
pub use error::SynthError;
pub use fdog::{edge_tangent_flow, fdog, FdogOutput, FdogParams};
pub use gaussian::{gaussian_blur, gaussian_kernel};
pub use guides::{label_color, label_color_guide, stroke_mask_guide};
pub use inkgraph_raster::{psnr, Raster};
pub use stylit::{
    stylit, stylit_sequence, stylit_with_progress, GuidePair, Nnf, SequenceParams, StylitOutput,
    StylitParams, StylitStats, UniformityMode,
};
