//! Errors of the rigid-body kernels; each names the scene item, frame or file at fault.

use thiserror::Error;

/// What went wrong, and where.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RigidError {
    /// The scene text is not a valid scene (RON position included).
    #[error("scene: {0}")]
    Parse(String),
    /// A scene value out of range (`bodies[1].radius`, `fps`, ...).
    #[error("{field}: {message}")]
    Invalid { field: String, message: String },
    /// A polygon that rapier needs convex is not.
    #[error("bodies[{body}].points: the polygon is not convex (turn changes sign at vertex {vertex}); rapier needs a convex polygon")]
    NonConvex { body: usize, vertex: usize },
    /// Two bodies, or a body and an obstacle, overlap at frame 0.
    #[error("bodies[{a}] and {b} overlap at frame 0 (by {depth:.2} px)")]
    Overlap { a: usize, b: String, depth: f64 },
    /// A manifest or exemplar entry names something the simulation lacks.
    #[error("{entry}: {message}")]
    Exemplar { entry: String, message: String },
    /// A registration kernel failed on a frame.
    #[error("{what}: {source}")]
    Register {
        what: String,
        source: inkgraph_register::RegisterError,
    },
}

impl RigidError {
    /// An out-of-range value of `field`.
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        RigidError::Invalid {
            field: field.into(),
            message: message.into(),
        }
    }
}
