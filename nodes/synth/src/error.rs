//! The crate's error type: every variant names the input, parameter or frame at fault.

use inkgraph_raster::RasterError;
use thiserror::Error;

/// Errors of the synthesis kernels. Messages name the offending input or parameter.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SynthError {
    /// An input raster is empty, malformed, non-finite or of the wrong size (the raster
    /// crate's error, naming the input).
    #[error(transparent)]
    Raster(#[from] RasterError),
    /// A label buffer whose length does not match the image size.
    #[error("input `{input}` is empty or malformed: {detail}")]
    EmptyImage { input: String, detail: String },
    /// Two images that must share a channel count do not.
    #[error("channel mismatch: `{a}` has {ac} channels but `{b}` has {bc}")]
    ChannelMismatch {
        a: String,
        ac: usize,
        b: String,
        bc: usize,
    },
    /// A parameter outside its valid range (or NaN).
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParam {
        name: String,
        value: String,
        reason: String,
    },
    /// A required input list is empty.
    #[error("missing input: {0}")]
    MissingInput(String),
    /// An error inside one frame of a sequence.
    #[error("frame {frame}: {source}")]
    Frame {
        frame: usize,
        #[source]
        source: Box<SynthError>,
    },
}

impl SynthError {
    pub(crate) fn param(name: &str, value: impl std::fmt::Display, reason: &str) -> Self {
        SynthError::InvalidParam {
            name: name.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
}

/// Checks that a float parameter is finite and within `[lo, hi]`.
pub(crate) fn check_range(name: &str, v: f32, lo: f32, hi: f32) -> Result<(), SynthError> {
    if !v.is_finite() || v < lo || v > hi {
        return Err(SynthError::param(
            name,
            v,
            &format!("must be finite and in [{lo}, {hi}]"),
        ));
    }
    Ok(())
}
