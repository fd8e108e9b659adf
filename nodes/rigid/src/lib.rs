//! Example-based expressive animation of 2D rigid bodies (Dvorožňák, Bénard, Barla, Wang,
//! Sýkora, SIGGRAPH 2017; thesis ch. 5) as engine-free kernels:
//!
//! - [`scene`]: the RON scene (circle, box and convex polygon bodies, polyline obstacles);
//! - [`sim`]: the rapier2d simulation, per-frame states and contact events (§4);
//! - [`render`]: proxy frames, masks, onion skins;
//! - [`geom`]: polygons, separating axes, the angle difference ⊖ (Eq. 5–6).

#![forbid(unsafe_code)]

pub mod analysis;
pub mod augment;
pub mod error;
pub mod geom;
pub mod matching;
pub mod metrics;
pub mod presets;
pub mod render;
pub mod scene;
pub mod sim;
pub mod style;
pub mod subseq;
pub mod synth;
pub mod trajectory;

pub use error::RigidError;
pub use scene::{Body, Obstacle, Scene, Shape};
pub use sim::{simulate, EventOptions};
pub use trajectory::{Event, Other, State, Trajectory};
