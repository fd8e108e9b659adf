//! The one image type of the kernel crates (utility; no paper).
//!
//! [`Raster`] is an interleaved multi-channel image (`data[(y * width + x) * channels + c]`)
//! of `f32` values by default (`Raster<f64>` where a kernel is checked to 1e-9). Values are conventionally in `[0, 1]`
//! (8-bit images map `v / 255`). Every kernel crate (timelapse, layers, relief, synth,
//! register) takes and returns it; the conversions to and from the engine's image value
//! live once, in `inkgraph-nodes`.
//!
//! Besides the type: border-clamped sampling ([`sample`]), PSNR ([`metrics`]) and the
//! spatial median ([`median`]). The crate knows no engine and no method.

#![forbid(unsafe_code)]

mod element;
mod error;
pub mod median;
pub mod metrics;
mod raster;
pub mod sample;

pub use element::Element;
pub use error::RasterError;
pub use median::{median_filter, median_filter_u8};
pub use metrics::{max_abs_diff, psnr, psnr_slices};
pub use raster::{to_u8, Raster};
pub use sample::{sample, sample_bicubic, sample_bilinear, Filter};
