//! Compositing a range of stored layers over a base canvas (Tan et al. 2015, §5: replaying
//! the painting's history, possibly with edited layers).
//!
//! Porter-Duff and Kubelka-Munk layering composite over the canvas colour. Kubelka-Munk
//! mixing (thesis App. C) adds to the running absorption and scattering instead: the base
//! is turned into its first-frame state ([`crate::km_mix::state_from_reflectance`]), the
//! layers are added, and the pixels they touch are turned back into reflectance. Replaying
//! from frame 0 gives the decomposer's state exactly; over any other base it is the mix
//! into a canvas of that colour and unit amount.

use std::ops::Range;

use rayon::prelude::*;

use crate::error::{LayersError, Result};
use crate::image::{
    check_channels, check_finite, check_size, check_unit, Raster, RGB, ROWS_PER_CHUNK,
};
use crate::km::km_over_pixel;
use crate::km_mix::{add_pixel, reflectance_from_ks, state_from_reflectance, MIX_CHANNELS};
use crate::pd::over_pixel;
use crate::real::Real;
use crate::store::{LayerModel, LayerStack, StoredLayer};

/// Applies one stored pixel to one canvas pixel (Porter-Duff or Kubelka-Munk layering).
#[inline]
pub(crate) fn apply_pixel<T: Real>(model: LayerModel, canvas: [T; 3], vals: &[f32]) -> [T; 3] {
    let mut l = [T::ZERO; 6];
    for (d, &v) in l.iter_mut().zip(vals) {
        *d = T::from_f32(v);
    }
    match model {
        LayerModel::PorterDuff => over_pixel(canvas, &l),
        LayerModel::KubelkaMunk => km_over_pixel(canvas, &l),
        LayerModel::KubelkaMunkMix => unreachable!("mixing composites through its state"),
    }
}

/// The layers of a range applied to a band of canvas rows, for every layer model: the
/// canvas colours directly, or (mixing) through a `(K̄, S̄)` state of the band.
pub(crate) struct RowBand<'a, T> {
    model: LayerModel,
    width: usize,
    y0: usize,
    rows: &'a mut [T],
    /// Mixing only: the state of every pixel of the band, and which pixels a layer touched.
    mix: Option<(Vec<f64>, Vec<bool>)>,
}

impl<'a, T: Real> RowBand<'a, T> {
    /// Band of the image rows `y0..` held in `rows` (RGB interleaved, `width` pixels a row).
    pub(crate) fn new(model: LayerModel, width: usize, y0: usize, rows: &'a mut [T]) -> Self {
        let mix = (model == LayerModel::KubelkaMunkMix).then(|| {
            let n = rows.len() / 3;
            let mut ks = vec![0.0; n * MIX_CHANNELS];
            for (px, st) in rows.chunks_exact(3).zip(ks.chunks_exact_mut(MIX_CHANNELS)) {
                for c in 0..3 {
                    (st[c], st[3 + c]) = state_from_reflectance(px[c].to_f64());
                }
            }
            (ks, vec![false; n])
        });
        RowBand {
            model,
            width,
            y0,
            rows,
            mix,
        }
    }

    /// Image rows `y0..y1` of the band.
    pub(crate) fn rows(&self) -> std::ops::Range<usize> {
        self.y0..self.y0 + self.rows.len() / (self.width * 3)
    }

    /// Applies the runs of `layer` in image row `y` (inside the band).
    #[inline]
    pub(crate) fn apply_row(&mut self, layer: &StoredLayer, y: usize) {
        let ch = self.model.channels();
        let at = (y - self.y0) * self.width;
        for (x, vals) in layer.row(y, ch) {
            for (i, px) in vals.chunks_exact(ch).enumerate() {
                let p = at + x + i;
                match &mut self.mix {
                    Some((ks, touched)) => {
                        add_pixel(&mut ks[p * MIX_CHANNELS..(p + 1) * MIX_CHANNELS], px);
                        touched[p] = true;
                    }
                    None => {
                        let s = p * 3;
                        let c = [self.rows[s], self.rows[s + 1], self.rows[s + 2]];
                        let r = apply_pixel(self.model, c, px);
                        self.rows[s..s + 3].copy_from_slice(&r);
                    }
                }
            }
        }
    }

    /// Appends the visible band (as [`RowBand::finish`] would leave it) to `out`.
    pub(crate) fn snapshot(&self, out: &mut Vec<T>) {
        let at = out.len();
        out.extend_from_slice(self.rows);
        if let Some((ks, touched)) = &self.mix {
            write_mix_visible(ks, touched, &mut out[at..]);
        }
    }

    /// Writes the result into the canvas rows (mixing: the reflectance of the touched
    /// pixels; untouched pixels keep their bits).
    pub(crate) fn finish(self) {
        let RowBand { rows, mix, .. } = self;
        if let Some((ks, touched)) = mix {
            write_mix_visible(&ks, &touched, rows);
        }
    }
}

/// The reflectance of the touched pixels of a mixing state, into `rgb`.
fn write_mix_visible<T: Real>(ks: &[f64], touched: &[bool], rgb: &mut [T]) {
    for (p, _) in touched.iter().enumerate().filter(|(_, &t)| t) {
        let st = &ks[p * MIX_CHANNELS..(p + 1) * MIX_CHANNELS];
        for c in 0..3 {
            rgb[p * 3 + c] = T::from_f64(reflectance_from_ks(st[c], st[3 + c]));
        }
    }
}

fn check_range(stack: &LayerStack, range: &Range<usize>) -> Result<()> {
    if range.start > range.end || range.end > stack.len() {
        return Err(LayersError::OutOfBounds {
            what: "layer range end",
            index: range.end.max(range.start),
            len: stack.len(),
        });
    }
    Ok(())
}

/// Composites the layers at stack positions `range` (`[t0, t1)`), in order, over `base`
/// (Tan et al. 2015, §5). With `0..len` over the first frame this replays the whole video's
/// last frame. Works for any scalar type (values stored as `f32`).
pub fn composite_range<T: Real>(
    stack: &LayerStack,
    base: &Raster<T>,
    range: Range<usize>,
) -> Result<Raster<T>> {
    let mut out = base.clone();
    composite_range_in_place(stack, &mut out, range)?;
    Ok(out)
}

/// In-place [`composite_range`].
pub fn composite_range_in_place<T: Real>(
    stack: &LayerStack,
    canvas: &mut Raster<T>,
    range: Range<usize>,
) -> Result<()> {
    check_channels(canvas, "base", RGB)?;
    check_size(
        "base",
        canvas.width,
        canvas.height,
        "layer stack",
        stack.width(),
        stack.height(),
    )?;
    check_finite(canvas, "base")?;
    check_range(stack, &range)?;
    let w = stack.width();
    let model = stack.model();
    let layers = &stack.layers()[range];
    canvas
        .data
        .par_chunks_mut(ROWS_PER_CHUNK * w * 3)
        .enumerate()
        .for_each(|(ci, chunk)| {
            let mut band = RowBand::new(model, w, ci * ROWS_PER_CHUNK, chunk);
            let rows = band.rows();
            for l in layers {
                let b = l.bbox();
                for y in b.y0.max(rows.start)..(b.y0 + b.height).min(rows.end) {
                    band.apply_row(l, y);
                }
            }
            band.finish();
        });
    Ok(())
}

/// Replays a stack one layer at a time over its base (Tan et al. 2015, §5), keeping the
/// mixing state between layers, to measure how well the layers give back each frame.
#[derive(Debug, Clone)]
pub struct Replayer {
    model: LayerModel,
    canvas: Raster,
    /// Mixing only: `(K̄, S̄)` of every pixel ([`crate::km_mix`]).
    ks: Option<Vec<f64>>,
}

impl Replayer {
    /// Starts from `base` (frame 0).
    pub fn new(model: LayerModel, base: &Raster) -> Result<Self> {
        check_channels(base, "base", RGB)?;
        check_unit(base, "base")?;
        let ks = (model == LayerModel::KubelkaMunkMix).then(|| {
            let mut ks = vec![0.0; base.pixels() * MIX_CHANNELS];
            crate::km_mix::state_rows(&base.data, &mut ks);
            ks
        });
        Ok(Replayer {
            model,
            canvas: base.clone(),
            ks,
        })
    }

    /// Applies the next layer (it must be of this replayer's canvas size).
    pub fn push(&mut self, layer: &StoredLayer) {
        let (w, ch) = (self.canvas.width, self.model.channels());
        let b = layer.bbox();
        for y in b.y0..b.y0 + b.height {
            for (x, vals) in layer.row(y, ch) {
                for (i, px) in vals.chunks_exact(ch).enumerate() {
                    let p = y * w + x + i;
                    let rgb = &mut self.canvas.data[p * 3..p * 3 + 3];
                    match self.ks.as_mut() {
                        Some(ks) => {
                            let st = &mut ks[p * MIX_CHANNELS..(p + 1) * MIX_CHANNELS];
                            add_pixel(st, px);
                            for c in 0..3 {
                                rgb[c] = reflectance_from_ks(st[c], st[3 + c]) as f32;
                            }
                        }
                        None => {
                            let r = apply_pixel(self.model, [rgb[0], rgb[1], rgb[2]], px);
                            rgb.copy_from_slice(&r);
                        }
                    }
                }
            }
        }
    }

    /// The replayed painting so far.
    pub fn canvas(&self) -> &Raster {
        &self.canvas
    }

    /// Mixing: the replayed `[K̄_rgb, S̄_rgb]` of every pixel (`None` for other models).
    pub fn mix_state(&self) -> Option<&[f64]> {
        self.ks.as_deref()
    }
}
