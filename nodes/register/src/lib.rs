//! Registration and morphing kernels shared by the expressive rigid bodies
//! (Dvorožňák et al. 2017, thesis ch. 5) and ToonSynth (Dvorožňák et al. 2018, thesis ch. 6).
//!
//! Engine-free: plain functions over [`inkgraph_raster::Raster`] and small structs. Each
//! module cites the paper it implements:
//!
//! | module | kernel | paper |
//! |---|---|---|
//! | [`arap`] | ARAP image registration, layered variant, manual pins | Sýkora, Dingliana, Collins, NPAR 2009; ToonSynth §3.1 |
//! | [`quadratic`] | quadratic registration (12-parameter deformation) and its inverse | Müller et al. 2005; rigid bodies §5.1, §6 |
//! | [`polar`] | polar-decomposition blend of quadratic deformations | rigid bodies §5.2 |
//! | [`dense`] | dense deformable registration (B-spline FFD, discrete MRF), demons ablation | Glocker et al. 2008 |
//! | [`morph`] | n-way morph | Lee, Wolberg, Shin 1998 |
//! | [`nway_arap`] | N-way ARAP interpolation | Baxter, Barla, Anjyo 2009 |
//! | [`warp`] | backward warps by mesh, quadratic or dense field; triangle rasterization | utility |
//! | [`picture`] | readable pictures: ink over the target, lattices, colour wheels, strips | utility |
//! | [`synthetic`] | generated pencil drawings under known warps (tests, examples, nodes) | utility |

pub mod arap;
pub mod dense;
mod error;
pub mod morph;
pub mod nway_arap;
pub mod picture;
pub mod polar;
pub mod quadratic;
pub mod synthetic;
pub mod warp;

pub use error::RegisterError;
