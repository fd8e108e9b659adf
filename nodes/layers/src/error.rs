//! The crate's error type. Every variant names the offending input, parameter or frame.

use thiserror::Error;

/// Errors of the layer kernels. `input` strings name the offending input, e.g.
/// `"frame 12"`, `"before"`, `"mask"`, `"layer 3"`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LayersError {
    /// An image with zero width or height, or an empty frame list.
    #[error("{input}: empty (width {width}, height {height})")]
    Empty {
        /// Which input.
        input: String,
        /// Its width.
        width: usize,
        /// Its height.
        height: usize,
    },
    /// The pixel buffer length does not match `width * height * channels`.
    #[error("{input}: data length {found}, expected {expected} ({width}x{height}x{channels})")]
    BadLength {
        /// Which input.
        input: String,
        /// Expected length.
        expected: usize,
        /// Found length.
        found: usize,
        /// Width.
        width: usize,
        /// Height.
        height: usize,
        /// Channels per pixel.
        channels: usize,
    },
    /// A raster with the wrong number of channels (frames are RGB, Porter-Duff layers
    /// RGBA, Kubelka-Munk layers 6-channel).
    #[error("{input}: {found} channel(s), expected {expected}")]
    Channels {
        /// Which input.
        input: String,
        /// Channels required.
        expected: usize,
        /// Channels found.
        found: usize,
    },
    /// Two inputs that must have the same size do not.
    #[error(
        "{input}: size {found_w}x{found_h}, expected {expected_w}x{expected_h} (as {reference})"
    )]
    SizeMismatch {
        /// Which input.
        input: String,
        /// The input it must match.
        reference: String,
        /// Expected width.
        expected_w: usize,
        /// Expected height.
        expected_h: usize,
        /// Found width.
        found_w: usize,
        /// Found height.
        found_h: usize,
    },
    /// A NaN or infinite value.
    #[error("{input}: non-finite value {value} at pixel ({x}, {y}) channel {channel}")]
    NonFinite {
        /// Which input.
        input: String,
        /// Pixel column.
        x: usize,
        /// Pixel row.
        y: usize,
        /// Channel.
        channel: usize,
        /// The value (as f64).
        value: f64,
    },
    /// A value outside `[0, 1]` where a colour, alpha, R or T is required.
    #[error("{input}: value {value} outside [0, 1] at pixel ({x}, {y}) channel {channel}")]
    OutOfRange {
        /// Which input.
        input: String,
        /// Pixel column.
        x: usize,
        /// Pixel row.
        y: usize,
        /// Channel.
        channel: usize,
        /// The value.
        value: f64,
    },
    /// A parameter is NaN or outside its documented range.
    #[error("parameter `{name}` = {value}: {reason}")]
    InvalidParam {
        /// Parameter name.
        name: &'static str,
        /// Its value (as text).
        value: String,
        /// What is required.
        reason: String,
    },
    /// A layer index or pixel coordinate is out of bounds.
    #[error("{what} {index} out of bounds (len {len})")]
    OutOfBounds {
        /// What was indexed (e.g. "layer", "row", "pixel x").
        what: &'static str,
        /// The index.
        index: usize,
        /// The bound.
        len: usize,
    },
    /// A layer of the wrong model was given to a stack or a kernel.
    #[error("{input}: layer model {found}, expected {expected}")]
    ModelMismatch {
        /// Which input.
        input: String,
        /// Expected model.
        expected: &'static str,
        /// Found model.
        found: &'static str,
    },
    /// An edit that the layer model cannot express.
    #[error("edit `{edit}` is not defined for {model} layers: {reason}")]
    Unsupported {
        /// The edit.
        edit: &'static str,
        /// The model.
        model: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// Malformed bytes given to the layer-stack decoder.
    #[error("layer stack decode: {0}")]
    Decode(String),
}

/// Crate result alias.
pub type Result<T> = std::result::Result<T, LayersError>;

/// Checks a scalar parameter is finite and inside `[lo, hi]`.
pub(crate) fn check_param(name: &'static str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if !value.is_finite() || value < lo || value > hi {
        return Err(LayersError::InvalidParam {
            name,
            value: format!("{value}"),
            reason: format!("must be finite and in [{lo}, {hi}]"),
        });
    }
    Ok(())
}
