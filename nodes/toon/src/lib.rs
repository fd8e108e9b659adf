//! ToonSynth kernels (Dvorožňák et al. 2018, thesis ch. 6): skeletal motion from BVH,
//! retargeting onto one canonical topology, orthographic projection, the 2D bone-space
//! pose with its difference `⊖`, and search and vote over pose sub-sequences.
//!
//! Engine-free. Each module cites what it implements:
//!
//! | module | what | source |
//! |---|---|---|
//! | [`analysis`] | per exemplar frame: P_d by layered ARAP, S_p from attachment points, P_p | ToonSynth §3.1 |
//! | [`appearance`] | StyLit with G_seg (2) and G_app (1, joint-bilateral smoothed) | ToonSynth §3.2, §4; Fišer et al. 2016 |
//! | [`bvh`] | BVH parser with `line:col` errors | Biovision hierarchy format |
//! | [`exemplar`] | the artist model with ground truth: stylized poses, wobble, boiling texture | ToonSynth §3 inputs |
//! | [`metrics`] | silhouette IoU, joint RMS error | issue 16 metrics |
//! | [`motion`] | 3D skeleton, forward kinematics, resampling (slerp) | ToonSynth §3, §4 (slow motion) |
//! | [`residual`] | P_r: per-layer dense registration of the template onto the rectified frame | ToonSynth §3.1; Glocker et al. 2008 |
//! | [`rig`] | joint maps, topology checks, orthographic cameras, 2D motions | ToonSynth §3.2 |
//! | [`pose2`] | root, bone lengths and rotations; `P_p = S_p ⊖ S_o` | ToonSynth §3.1, Fig. 7 |
//! | [`charcfg`] | drawn rest skeletons (`char_cfg.yaml`) | AnimatedDrawings data |
//! | [`puppet`] | layered template puppet, 2D linear blend skinning | ToonSynth §3.1, Fig. 4; §4 ladder step 1 |
//! | [`render`] | posed puppet pictures and G_seg labels | ToonSynth §3.2 |
//! | [`synthesis`] | blending the tuples (N-way ARAP P_d, linear P_p, rectified P_t), the ladder | ToonSynth §3.2, §4 |
//! | [`search`] | Kovar et al. 2002 distance, search and vote | ToonSynth §3.2, Fig. 5 |

pub mod analysis;
pub mod appearance;
pub mod bvh;
pub mod charcfg;
mod error;
pub mod exemplar;
pub mod metrics;
pub mod motion;
pub mod pose2;
pub mod puppet;
pub mod render;
pub mod residual;
pub mod rig;
pub mod search;
pub mod synthesis;

pub use error::ToonError;
