//! Error type of the crate: every variant names the input, frame or parameter at fault.

use thiserror::Error;

/// Errors of the time-lapse cleaning kernels and the generator.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TimelapseError {
    /// A frame or image has zero width or height, or no frames were given.
    #[error("empty input: {what}")]
    Empty { what: &'static str },
    /// A frame's buffer length does not match `width*height*3`.
    #[error("frame {frame}: buffer holds {len} floats, expected {expected} ({width}x{height}x3)")]
    BadBuffer {
        frame: usize,
        len: usize,
        expected: usize,
        width: usize,
        height: usize,
    },
    /// A frame is not RGB (a frame is a 3-channel raster).
    #[error("frame {frame}: {channels} channel(s), expected 3 (RGB)")]
    Channels { frame: usize, channels: usize },
    /// A frame's size differs from the first frame's.
    #[error("frame {frame}: size {width}x{height} differs from the expected {expected_width}x{expected_height}")]
    SizeMismatch {
        frame: usize,
        width: usize,
        height: usize,
        expected_width: usize,
        expected_height: usize,
    },
    /// A frame holds a NaN or infinite value.
    #[error("frame {frame}: non-finite value at pixel {pixel}")]
    NonFinite { frame: usize, pixel: usize },
    /// A parameter is outside its documented range (or NaN).
    #[error("parameter `{param}` = {value} is out of range: {range}")]
    ParamOutOfRange {
        param: &'static str,
        value: f64,
        range: &'static str,
    },
    /// A time tile's buffer or shape is inconsistent.
    #[error("time tile: {what}")]
    BadTile { what: String },
    /// Keyframe detection found no keyframe, so the inter-keyframe stages cannot run.
    #[error(
        "no keyframe found in {frames} frames (need a run of >= {repeats} still frames): {detail}"
    )]
    NoKeyframes {
        frames: usize,
        repeats: usize,
        /// The measured noise, the thresholds used and what to change.
        detail: String,
    },
    /// A frame index is outside the video.
    #[error("frame index {frame} is out of range (video has {frames} frames)")]
    FrameOutOfRange { frame: usize, frames: usize },
    /// Inputs of one call disagree (e.g. masks vs keyframes count).
    #[error("inconsistent input: {what}")]
    Inconsistent { what: String },
    /// JPEG encoding or decoding failed inside the generator.
    #[error("frame {frame}: JPEG round trip failed: {message}")]
    Jpeg { frame: usize, message: String },
    /// Reading or writing a scratch file of the streaming pipeline failed.
    #[error("{path}: {message}")]
    Io { path: String, message: String },
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, TimelapseError>;

/// Checks that a float parameter is finite and inside `[lo, hi]`.
pub(crate) fn check_range(
    param: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    range: &'static str,
) -> Result<()> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(TimelapseError::ParamOutOfRange {
            param,
            value,
            range,
        })
    }
}
