//! Kernels of Tan, Dvorožňák, Sýkora & Gingold, "Decomposing Time-Lapse Paintings into
//! Layers" (SIGGRAPH 2015): the video *cleaning* of §6.1 (and its supplement) as pure,
//! streaming-friendly kernels, plus a synthetic time-lapse generator with known ground
//! truth.
//!
//! Layouts: a frame is a 3-channel [`Raster`] (the kernel crates' one image type),
//! frame-major interleaved RGB `f32` in `[0,1]`; [`TimeTile`] is
//! pixel-major (`[pixel][frame][channel]`). Frame-major passes are streaming state
//! machines fed one frame at a time; temporal passes work on tiles. All Lab thresholds
//! are in OpenCV 8-bit Lab units (see [`lab8_from_rgb`]).
//!
//! Stages: 1 [`AdjacentColorCorrector`], 2 [`KeyframeDetector`], 3
//! [`KeyframeColorCorrector`], 4 [`keyframe_difference_mask`] + [`interpolate_tile`], 5
//! [`repair_occlusions_tile`], 6 [`bilateral_tile`], 7 [`l0_smooth_tile`], 8
//! [`illumination_from_first_frame`] + [`AlbedoScale`] + [`albedo_from_frame`];
//! [`clean_video`] chains them over an in-memory video, [`clean_streaming`] streams them
//! over a video of any length through a scratch file.

#![allow(clippy::needless_range_loop)] // index loops over colour channels and time read best in numeric kernels

pub mod bilateral;
pub mod color_correct;
pub mod error;
pub mod evaluate;
pub mod frame;
pub mod generator;
pub mod illumination;
pub mod keyframes;
pub mod l0;
pub mod lab;
pub mod mask;
pub mod metrics;
pub mod noise;
pub mod occlusion;
pub mod pipeline;
pub mod presets;
pub mod stream;
pub mod temporal;

pub use bilateral::{adaptive_bilateral, BilateralParams};
pub use color_correct::{
    apply_channel_gains, chain_keyframes, fit_channel_gains, fit_channel_gains_ridge,
    keyframe_gains, AdjacentColorCorrector, ChannelGains, KeyframeColorCorrector, GAIN_RIDGE_TAU,
};
pub use error::{Result, TimelapseError};
pub use evaluate::{evaluate, Evaluation};
pub use frame::{check_frame_size, new_frame, validate_frame, validate_video, TimeTile};
pub use generator::{
    CompositeMode, Generator, GeneratorParams, GroundTruth, Paint, Quantization, Stroke,
};
pub use illumination::{
    albedo_from_frame, illumination_from_first_frame, AlbedoScale, IlluminationMap,
    IlluminationParams,
};
pub use inkgraph_raster::Raster;
pub use keyframes::{
    detect_keyframes, Keyframe, KeyframeDetector, KeyframeParams, KeyframeSchedule,
};
pub use l0::{l0_smooth_1d, l0_smooth_tile, L0Factors, L0Params};
pub use lab::{lab8_distance, lab8_from_rgb, lab8_from_rgb_exact};
pub use mask::{close3x3, keyframe_difference_mask, Mask};
pub use metrics::psnr;
pub use noise::{estimate_noise, mask_threshold, AutoThresholds, NoiseEstimate};
pub use occlusion::{
    moving_lab_std, repair_unstable, repair_unstable_both_ways, unstable_samples, RepairFill,
    RollingMedian, StdWindow,
};
pub use pipeline::{clean_video, temporal_median_baseline, CleanOutput, CleanParams};
pub use presets::{preset, preset_names, Preset, PRESETS};
pub use stream::{clean_streaming, Pass, Progress, StreamOptions, StreamSummary};
pub use temporal::{
    bilateral_tile, interpolate_tile, repair_occlusions_tile, OcclusionParams, TemporalContext,
};
