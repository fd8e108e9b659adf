//! # inkgraph-layers
//!
//! Pure kernels for the decomposition half of Tan, Dvorožňák, Sýkora and Gingold,
//! *Decomposing Time-Lapse Paintings into Layers* (SIGGRAPH 2015, §4–5 and supplement):
//!
//! - [`pd`]: Porter-Duff "over" compositing and SMALL-ALPHA (§4);
//! - [`mod@closest_paint`]: Porter-Duff CLOSEST-PAINT with the 3×3 weighted least squares and the
//!   quantization-correcting projection (§4);
//! - [`km`]: Kubelka-Munk layering and its maximum-transmittance closed form (§4);
//! - [`km_mix`]: Kubelka-Munk mixing, minimal change of absorption and scattering (thesis App. C);
//! - [`decompose`]: whole-video decomposition into a layer stack;
//! - [`store`]: sparse RLE + bounding-box layer store with a byte encoding;
//! - [`composite`]: compositing any range of stored layers over a canvas;
//! - [`edits`]: recolour, hue shift, gradient by time, temporal eraser, move/clone in time (§5);
//! - [`select`]: temporal value picking, interval selection, scribble clustering (§5);
//! - [`volume`]: x–t slices of the spatio-temporal volume.
//!
//! Frames are interleaved RGB in `[0, 1]` (3-channel [`Raster`]s, the kernel crates' one image
//! type); every kernel is generic over
//! `f32`/`f64` ([`Real`]). Per-pixel work runs on rayon in fixed row chunks, and every
//! reduction is order-fixed, so results are identical at any thread count.

// NaN-aware tests such as `!(x > 0.0)` are deliberate (they reject NaN too), and per-channel
// index loops read more clearly than zipped iterators in the colour kernels.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod closest_paint;
pub mod composite;
pub mod decompose;
pub mod edits;
pub mod error;
pub mod image;
pub mod km;
pub mod km_mix;
pub mod pd;
pub mod real;
pub mod select;
pub mod store;
pub mod volume;

pub use closest_paint::{
    closest_paint, closest_paint_into, estimate_paint, ClosestPaintParams, ClosestPaintReport,
};
pub use composite::{composite_range, composite_range_in_place, Replayer};
pub use decompose::{decompose_video, Decomposer, Decomposition, Method};
pub use edits::{
    clone_layer, erase, gradient_by_time, hue_shift, move_layer, recolor, GradientStop, TimeRange,
};
pub use error::{LayersError, Result};
pub use image::{
    check_channels, check_finite, check_unit, filled_raster, max_abs_diff, quantized,
    raster_from_vec, Mask, Raster, KM, RGB, RGBA,
};
pub use km::{composite_km, km_decompose, km_decompose_into};
pub use km_mix::{km_mix_decompose, KmMixParams, KmMixState, MixStep};
pub use pd::{composite_over, small_alpha, small_alpha_into, SmallAlphaParams};
pub use real::Real;
pub use select::{
    pick, scribble_select, select_interval, time_map, ScribbleParams, ScribbleSelection,
    TemporalValue, TimeMap,
};
pub use store::{BBox, LayerModel, LayerStack, StoredLayer};
pub use volume::{xt_slice_from_frames, xt_slice_from_layers};
