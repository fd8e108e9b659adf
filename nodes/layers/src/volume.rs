//! Spatio-temporal volume visualisation (Tan et al. 2015: x–t slices of the
//! video volume show when each part of a row was painted).

use crate::composite::RowBand;
use crate::error::{LayersError, Result};
use crate::image::{
    at_frame, check_channels, check_finite, check_size, raster_from_vec, Raster, RGB,
};
use crate::real::Real;
use crate::store::LayerStack;

/// The x–t slice of a frame sequence at image row `row`: output row `t` is row `row` of
/// frame `t` (time runs down the vertical axis). Size `width × frames.len()`.
pub fn xt_slice_from_frames<T: Real>(frames: &[Raster<T>], row: usize) -> Result<Raster<T>> {
    let first = frames.first().ok_or_else(|| LayersError::Empty {
        input: "frames".into(),
        width: 0,
        height: 0,
    })?;
    let (w, h) = (first.width, first.height);
    if row >= h {
        return Err(LayersError::OutOfBounds {
            what: "row",
            index: row,
            len: h,
        });
    }
    let mut data = Vec::with_capacity(w * 3 * frames.len());
    for (i, f) in frames.iter().enumerate() {
        check_channels(f, "frame", RGB)
            .and_then(|_| check_size("frame", f.width, f.height, "frame 0", w, h))
            .map_err(|e| at_frame(e, i))?;
        data.extend_from_slice(&f.data[row * w * 3..(row + 1) * w * 3]);
    }
    raster_from_vec("x-t slice", w, frames.len(), RGB, data)
}

/// The x–t slice reconstructed from a layer stack at image row `row`: output row 0 is the
/// base, output row `k + 1` is the base with layers `0..=k` composited (Tan et al. 2015,
/// §5 replay). Size `width × (len + 1)`. Only that row is composited, so this is cheap.
pub fn xt_slice_from_layers<T: Real>(
    stack: &LayerStack,
    base: &Raster<T>,
    row: usize,
) -> Result<Raster<T>> {
    check_size(
        "base",
        base.width,
        base.height,
        "layer stack",
        stack.width(),
        stack.height(),
    )?;
    check_channels(base, "base", RGB)?;
    check_finite(base, "base")?;
    let w = stack.width();
    if row >= stack.height() {
        return Err(LayersError::OutOfBounds {
            what: "row",
            index: row,
            len: stack.height(),
        });
    }
    let mut cur = base.data[row * w * 3..(row + 1) * w * 3].to_vec();
    let mut data = Vec::with_capacity(w * 3 * (stack.len() + 1));
    data.extend_from_slice(&cur);
    let mut band = RowBand::new(stack.model(), w, row, &mut cur);
    for l in stack.layers() {
        band.apply_row(l, row);
        band.snapshot(&mut data);
    }
    raster_from_vec("x-t slice", w, stack.len() + 1, RGB, data)
}
