//! The layer store: each layer kept as run-length-encoded rows inside its bounding box,
//! holding only non-empty pixels (Tan et al. 2015, §5: layers are sparse, one per frame pair).
//!
//! **What is stored.** Values are `f32`, bit-exact: [`LayerStack::dense_layer`] returns
//! exactly the pushed values at non-empty pixels and the model's identity elsewhere, and
//! [`LayerStack::to_bytes`]/[`LayerStack::from_bytes`] round-trip bit-exactly. A pixel is
//! *empty*, and dropped, when it is exactly the identity: Porter-Duff and mixing layers with
//! `alpha ≤ 0` (resp. concentration `≤ 0`), Kubelka-Munk layers with `R = 0, T = 1` on all
//! three channels. Empty pixels composite to no change, so dropping them is lossless for
//! compositing. `f64` layers are rounded to `f32` on push.
//!
//! **Byte format** (little endian, version 1): `b"IGLS"`, `u32` version, `u8` model, `u32`
//! width, `u32` height, `u32` layer count; per layer: `f64` time, `u32` bbox x0, y0, width,
//! height, then per bbox row a `u32` run count, then all runs as `u32` x (absolute), `u32`
//! length, then the non-empty pixels' values as `f32`.

use crate::error::{LayersError, Result};
use crate::image::{check_channels, check_finite, check_size, raster_from_vec, Raster, KM, RGBA};
use crate::real::Real;

/// How a layer's pixels combine with the canvas below.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LayerModel {
    /// Porter-Duff "over": `[p_rgb, α]` (§4).
    PorterDuff,
    /// Kubelka-Munk layering: `[R_rgb, T_rgb]` (§4).
    KubelkaMunk,
    /// Kubelka-Munk mixing: `[ΔK_rgb, ΔS_rgb]` (thesis App. C; [`crate::km_mix`]).
    KubelkaMunkMix,
}

impl LayerModel {
    /// Values per pixel (4, 6, 4).
    pub const fn channels(self) -> usize {
        match self {
            LayerModel::PorterDuff => 4,
            LayerModel::KubelkaMunk | LayerModel::KubelkaMunkMix => 6,
        }
    }
    /// Human-readable name.
    pub const fn name(self) -> &'static str {
        match self {
            LayerModel::PorterDuff => "Porter-Duff",
            LayerModel::KubelkaMunk => "Kubelka-Munk",
            LayerModel::KubelkaMunkMix => "Kubelka-Munk mixing",
        }
    }
    /// The identity (empty) pixel.
    pub const fn identity(self) -> &'static [f32] {
        match self {
            LayerModel::PorterDuff => &[0.0; 4],
            LayerModel::KubelkaMunk => &[0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            LayerModel::KubelkaMunkMix => &[0.0; 6],
        }
    }
    /// True when the pixel values are the identity (module docs).
    #[inline]
    pub fn is_empty_pixel(self, px: &[f32]) -> bool {
        match self {
            LayerModel::PorterDuff => !(px[3] > 0.0),
            LayerModel::KubelkaMunkMix => px[..6].iter().all(|&v| !(v > 0.0)),
            LayerModel::KubelkaMunk => {
                px[0] == 0.0
                    && px[1] == 0.0
                    && px[2] == 0.0
                    && px[3] == 1.0
                    && px[4] == 1.0
                    && px[5] == 1.0
            }
        }
    }
    /// How strongly a pixel covers what is below, in `[0, 1]`: alpha (Porter-Duff),
    /// `1 − mean(T²)` (Kubelka-Munk: the light passing the layer twice), the share of the
    /// added paint (mixing, [`crate::km_mix::amount_share`]).
    #[inline]
    pub fn opacity(self, px: &[f32]) -> f32 {
        match self {
            LayerModel::PorterDuff => px[3],
            LayerModel::KubelkaMunkMix => crate::km_mix::amount_share(px),
            LayerModel::KubelkaMunk => 1.0 - (px[3] * px[3] + px[4] * px[4] + px[5] * px[5]) / 3.0,
        }
    }
    /// The colour a pixel paints: the paint RGB (Porter-Duff), `R` (Kubelka-Munk layering),
    /// the new paint's own reflectance (mixing, [`crate::km_mix::paint_colour`]).
    #[inline]
    pub fn paint(self, px: &[f32]) -> [f32; 3] {
        match self {
            LayerModel::PorterDuff | LayerModel::KubelkaMunk => [px[0], px[1], px[2]],
            LayerModel::KubelkaMunkMix => crate::km_mix::paint_colour(px),
        }
    }
    fn code(self) -> u8 {
        match self {
            LayerModel::PorterDuff => 0,
            LayerModel::KubelkaMunk => 1,
            // 2 was the equal-scattering mixing variant of earlier versions (4 values).
            LayerModel::KubelkaMunkMix => 3,
        }
    }
    fn from_code(c: u8) -> Option<Self> {
        Some(match c {
            0 => LayerModel::PorterDuff,
            1 => LayerModel::KubelkaMunk,
            3 => LayerModel::KubelkaMunkMix,
            _ => return None,
        })
    }
}

/// Axis-aligned bounding box in pixels (`width == 0` for an empty layer).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BBox {
    /// Left column.
    pub x0: usize,
    /// Top row.
    pub y0: usize,
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
}

/// One run of consecutive non-empty pixels in a row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Run {
    /// Absolute column of the first pixel.
    pub x: u32,
    /// Number of pixels.
    pub len: u32,
    /// Index (in pixels) of the run's first value in `values`.
    pub at: u32,
}

/// One sparse layer: RLE rows inside a bounding box.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredLayer {
    time: f64,
    bbox: BBox,
    /// `row_runs[r]..row_runs[r + 1]` are the runs of bbox row `r`.
    row_runs: Vec<u32>,
    runs: Vec<Run>,
    values: Vec<f32>,
}

impl StoredLayer {
    /// Painting time of this layer (frame-pair index for decomposed videos).
    pub fn time(&self) -> f64 {
        self.time
    }
    pub(crate) fn set_time(&mut self, t: f64) {
        self.time = t;
    }
    /// Bounding box of the non-empty pixels.
    pub fn bbox(&self) -> BBox {
        self.bbox
    }
    /// Number of non-empty pixels.
    pub fn pixel_count(&self) -> usize {
        self.runs.iter().map(|r| r.len as usize).sum()
    }
    /// Number of stored pixels of opacity above `min` ([`LayerModel::opacity`]): the
    /// layer's visible area.
    pub fn area_above(&self, model: LayerModel, min: f32) -> usize {
        self.values
            .chunks_exact(model.channels())
            .filter(|px| model.opacity(px) > min)
            .count()
    }
    /// Number of runs.
    pub fn run_count(&self) -> usize {
        self.runs.len()
    }
    /// Runs of image row `y`: `(x, len, values)`; `values` holds `len * channels` floats.
    pub(crate) fn row(&self, y: usize, ch: usize) -> impl Iterator<Item = (usize, &[f32])> + '_ {
        let range = if y >= self.bbox.y0 && y < self.bbox.y0 + self.bbox.height {
            let r = y - self.bbox.y0;
            self.row_runs[r] as usize..self.row_runs[r + 1] as usize
        } else {
            0..0
        };
        self.runs[range].iter().map(move |run| {
            let s = run.at as usize * ch;
            (run.x as usize, &self.values[s..s + run.len as usize * ch])
        })
    }
    /// Values of pixel `(x, y)` if stored.
    pub(crate) fn pixel(&self, x: usize, y: usize, ch: usize) -> Option<&[f32]> {
        for (rx, vals) in self.row(y, ch) {
            let n = vals.len() / ch;
            if x >= rx && x < rx + n {
                let i = (x - rx) * ch;
                return Some(&vals[i..i + ch]);
            }
        }
        None
    }
    /// Calls `f(x, y, values)` for every stored pixel, values mutable.
    pub(crate) fn for_each_pixel_mut(
        &mut self,
        ch: usize,
        mut f: impl FnMut(usize, usize, &mut [f32]),
    ) {
        for r in 0..self.bbox.height {
            let y = self.bbox.y0 + r;
            for run in &self.runs[self.row_runs[r] as usize..self.row_runs[r + 1] as usize] {
                for i in 0..run.len as usize {
                    let s = (run.at as usize + i) * ch;
                    f(run.x as usize + i, y, &mut self.values[s..s + ch]);
                }
            }
        }
    }
    /// Builds a layer from stored pixels in row-major order; `keep(x, y, px)` filters them.
    pub(crate) fn filtered(
        &self,
        ch: usize,
        keep: impl Fn(usize, usize, &[f32]) -> bool,
    ) -> StoredLayer {
        let mut b = Builder::new(ch);
        for r in 0..self.bbox.height {
            let y = self.bbox.y0 + r;
            for run in &self.runs[self.row_runs[r] as usize..self.row_runs[r + 1] as usize] {
                for i in 0..run.len as usize {
                    let s = (run.at as usize + i) * ch;
                    let px = &self.values[s..s + ch];
                    let x = run.x as usize + i;
                    if keep(x, y, px) {
                        b.push(x, y, px);
                    }
                }
            }
        }
        b.finish(self.time)
    }
    fn encoded_len(&self) -> usize {
        8 + 16 + 4 * self.bbox.height + 8 * self.runs.len() + 4 * self.values.len()
    }
}

/// Accumulates non-empty pixels in row-major order into a [`StoredLayer`].
struct Builder {
    ch: usize,
    rows: Vec<(usize, usize)>, // (y, first run index)
    runs: Vec<Run>,
    values: Vec<f32>,
    last: Option<(usize, usize)>,
}

impl Builder {
    fn new(ch: usize) -> Self {
        Self {
            ch,
            rows: Vec::new(),
            runs: Vec::new(),
            values: Vec::new(),
            last: None,
        }
    }
    fn push(&mut self, x: usize, y: usize, px: &[f32]) {
        let at = (self.values.len() / self.ch) as u32;
        let extends = matches!(self.last, Some((lx, ly)) if ly == y && lx + 1 == x);
        if extends {
            if let Some(r) = self.runs.last_mut() {
                r.len += 1;
            }
        } else {
            if self.rows.last().map(|r| r.0) != Some(y) {
                self.rows.push((y, self.runs.len()));
            }
            self.runs.push(Run {
                x: x as u32,
                len: 1,
                at,
            });
        }
        self.values.extend_from_slice(px);
        self.last = Some((x, y));
    }
    /// Appends a builder holding later rows only.
    fn append(&mut self, o: Builder) {
        let (run0, at0) = (self.runs.len(), (self.values.len() / self.ch) as u32);
        self.rows
            .extend(o.rows.into_iter().map(|(y, r)| (y, r + run0)));
        self.runs.extend(o.runs.into_iter().map(|r| Run {
            at: r.at + at0,
            ..r
        }));
        self.values.extend_from_slice(&o.values);
        self.last = None;
    }
    fn finish(self, time: f64) -> StoredLayer {
        if self.runs.is_empty() {
            return StoredLayer {
                time,
                bbox: BBox::default(),
                row_runs: vec![0],
                runs: Vec::new(),
                values: Vec::new(),
            };
        }
        let y0 = self.rows[0].0;
        let y1 = self.rows[self.rows.len() - 1].0 + 1;
        let x0 = self.runs.iter().map(|r| r.x as usize).min().unwrap_or(0);
        let x1 = self
            .runs
            .iter()
            .map(|r| (r.x + r.len) as usize)
            .max()
            .unwrap_or(0);
        let mut row_runs = Vec::with_capacity(y1 - y0 + 1);
        let mut k = 0;
        for y in y0..y1 {
            while k < self.rows.len() && self.rows[k].0 < y {
                k += 1;
            }
            let start = if k < self.rows.len() {
                self.rows[k].1
            } else {
                self.runs.len()
            };
            row_runs.push(start as u32);
        }
        row_runs.push(self.runs.len() as u32);
        StoredLayer {
            time,
            bbox: BBox {
                x0,
                y0,
                width: x1 - x0,
                height: y1 - y0,
            },
            row_runs,
            runs: self.runs,
            values: self.values,
        }
    }
}

/// An ordered stack of sparse layers of one model over a `width × height` canvas. Position
/// in the stack is compositing order; each layer also keeps its painting `time`.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerStack {
    model: LayerModel,
    width: usize,
    height: usize,
    layers: Vec<StoredLayer>,
}

const MAGIC: &[u8; 4] = b"IGLS";
const VERSION: u32 = 1;

impl LayerStack {
    /// An empty stack.
    pub fn new(model: LayerModel, width: usize, height: usize) -> Result<Self> {
        if width == 0 || height == 0 || width > u32::MAX as usize || height > u32::MAX as usize {
            return Err(LayersError::Empty {
                input: "layer stack canvas".into(),
                width,
                height,
            });
        }
        Ok(Self {
            model,
            width,
            height,
            layers: Vec::new(),
        })
    }
    /// The layer model.
    pub fn model(&self) -> LayerModel {
        self.model
    }
    /// Canvas width.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Canvas height.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Number of layers.
    pub fn len(&self) -> usize {
        self.layers.len()
    }
    /// True when there are no layers.
    pub fn is_empty(&self) -> bool {
        self.layers.is_empty()
    }
    /// The layers in compositing order.
    pub fn layers(&self) -> &[StoredLayer] {
        &self.layers
    }
    pub(crate) fn layers_mut(&mut self) -> &mut Vec<StoredLayer> {
        &mut self.layers
    }
    /// Layer `index`, checked.
    pub fn layer(&self, index: usize) -> Result<&StoredLayer> {
        self.layers.get(index).ok_or(LayersError::OutOfBounds {
            what: "layer",
            index,
            len: self.layers.len(),
        })
    }

    /// Encodes a dense layer (its channel count must be the model's) and appends it.
    /// Values are stored as `f32`; identity pixels are dropped (module docs).
    pub fn push<T: Real>(&mut self, layer: &Raster<T>, time: f64) -> Result<()> {
        let s = self.encode(layer, time)?;
        self.layers.push(s);
        Ok(())
    }

    /// Appends a layer made by [`LayerStack::encode`] (e.g. encoded in parallel elsewhere).
    /// Fails when its bounding box does not fit this canvas.
    pub fn push_encoded(&mut self, layer: StoredLayer) -> Result<()> {
        let b = layer.bbox;
        if b.x0 + b.width > self.width || b.y0 + b.height > self.height {
            return Err(LayersError::SizeMismatch {
                input: format!("layer {} bounding box", self.layers.len()),
                reference: "canvas".into(),
                expected_w: self.width,
                expected_h: self.height,
                found_w: b.x0 + b.width,
                found_h: b.y0 + b.height,
            });
        }
        self.layers.push(layer);
        Ok(())
    }

    /// Encodes a dense layer into a [`StoredLayer`] without appending it.
    pub fn encode<T: Real>(&self, layer: &Raster<T>, time: f64) -> Result<StoredLayer> {
        let input = format!("layer {}", self.layers.len());
        if layer.channels != self.model.channels() {
            return Err(LayersError::ModelMismatch {
                input,
                expected: self.model.name(),
                found: match layer.channels {
                    6 => "Kubelka-Munk",
                    4 => "4-channel",
                    _ => "other channel count",
                },
            });
        }
        check_channels(layer, &input, layer.channels)?;
        check_size(
            &input,
            layer.width,
            layer.height,
            "canvas",
            self.width,
            self.height,
        )?;
        if !time.is_finite() {
            return Err(LayersError::InvalidParam {
                name: "time",
                value: format!("{time}"),
                reason: "must be finite".into(),
            });
        }
        match layer.channels {
            RGBA => self.encode_rows::<T, RGBA>(layer, time, &input),
            _ => self.encode_rows::<T, KM>(layer, time, &input),
        }
    }

    /// [`LayerStack::encode`] after its checks, over `C`-channel pixels (`C` is the
    /// model's channel count, so the per-pixel loop runs over fixed-size arrays).
    fn encode_rows<T: Real, const C: usize>(
        &self,
        layer: &Raster<T>,
        time: f64,
        input: &str,
    ) -> Result<StoredLayer> {
        use rayon::prelude::*;
        let w = self.width;
        let model = self.model;
        // One pass: finiteness check and RLE building per row chunk, merged in order.
        let parts: Vec<(Builder, bool)> = layer
            .data
            .par_chunks(crate::image::ROWS_PER_CHUNK * w * C)
            .enumerate()
            .map(|(ci, chunk)| {
                let mut b = Builder::new(C);
                let mut finite = true;
                let p0 = ci * crate::image::ROWS_PER_CHUNK * w;
                let mut px = [0f32; C];
                for (i, v) in chunk.chunks_exact(C).enumerate() {
                    for c in 0..C {
                        px[c] = v[c].to_f32();
                        finite &= v[c].is_finite();
                    }
                    if !model.is_empty_pixel(&px) {
                        let p = p0 + i;
                        b.push(p % w, p / w, &px);
                    }
                }
                (b, finite)
            })
            .collect();
        if parts.iter().any(|p| !p.1) {
            check_finite(layer, input)?;
        }
        let parts = parts.into_iter().map(|p| p.0);
        let mut b = Builder::new(C);
        for p in parts {
            b.append(p);
        }
        Ok(b.finish(time))
    }

    /// Decodes layer `index` to a dense raster (identity at empty pixels).
    pub fn dense_layer<T: Real>(&self, index: usize) -> Result<Raster<T>> {
        let l = self.layer(index)?;
        let c = self.model.channels();
        let id = self.model.identity();
        let mut data = Vec::with_capacity(self.width * self.height * c);
        for _ in 0..self.width * self.height {
            data.extend(id.iter().map(|&v| T::from_f32(v)));
        }
        for y in l.bbox.y0..l.bbox.y0 + l.bbox.height {
            for (x, vals) in l.row(y, c) {
                let s = (y * self.width + x) * c;
                for (d, &v) in data[s..s + vals.len()].iter_mut().zip(vals) {
                    *d = T::from_f32(v);
                }
            }
        }
        raster_from_vec("decoded layer", self.width, self.height, c, data)
    }

    /// Size of [`LayerStack::to_bytes`] in bytes.
    pub fn stored_bytes(&self) -> usize {
        4 + 4 + 1 + 12 + self.layers.iter().map(|l| l.encoded_len()).sum::<usize>()
    }
    /// Bytes the same layers take as dense `f32` rasters.
    pub fn dense_bytes(&self) -> usize {
        self.layers.len() * self.width * self.height * self.model.channels() * 4
    }

    /// Canonical byte encoding (module docs).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.stored_bytes());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&VERSION.to_le_bytes());
        out.push(self.model.code());
        for v in [self.width, self.height, self.layers.len()] {
            out.extend_from_slice(&(v as u32).to_le_bytes());
        }
        for l in &self.layers {
            out.extend_from_slice(&l.time.to_le_bytes());
            for v in [l.bbox.x0, l.bbox.y0, l.bbox.width, l.bbox.height] {
                out.extend_from_slice(&(v as u32).to_le_bytes());
            }
            for r in 0..l.bbox.height {
                out.extend_from_slice(&(l.row_runs[r + 1] - l.row_runs[r]).to_le_bytes());
            }
            for run in &l.runs {
                out.extend_from_slice(&run.x.to_le_bytes());
                out.extend_from_slice(&run.len.to_le_bytes());
            }
            for v in &l.values {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out
    }

    /// Decodes [`LayerStack::to_bytes`] output, validating every field.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let mut r = Reader { b: bytes, at: 0 };
        if r.take(4)? != MAGIC {
            return Err(LayersError::Decode("bad magic".into()));
        }
        let version = r.u32()?;
        if version != VERSION {
            return Err(LayersError::Decode(format!(
                "unsupported version {version}"
            )));
        }
        let code = r.take(1)?[0];
        let model = LayerModel::from_code(code)
            .ok_or_else(|| LayersError::Decode(format!("unknown model code {code}")))?;
        let (width, height, n) = (r.u32()? as usize, r.u32()? as usize, r.u32()? as usize);
        let mut stack = LayerStack::new(model, width, height)
            .map_err(|e| LayersError::Decode(e.to_string()))?;
        let ch = model.channels();
        for li in 0..n {
            let bad = |m: &str| LayersError::Decode(format!("layer {li}: {m}"));
            let time = f64::from_le_bytes(r.take(8)?.try_into().map_err(|_| bad("time"))?);
            if !time.is_finite() {
                return Err(bad("non-finite time"));
            }
            let bbox = BBox {
                x0: r.u32()? as usize,
                y0: r.u32()? as usize,
                width: r.u32()? as usize,
                height: r.u32()? as usize,
            };
            if bbox.x0 + bbox.width > width || bbox.y0 + bbox.height > height {
                return Err(bad("bounding box outside the canvas"));
            }
            let mut row_runs = vec![0u32];
            for _ in 0..bbox.height {
                let c = r.u32()?;
                let last = row_runs[row_runs.len() - 1];
                row_runs.push(
                    last.checked_add(c)
                        .ok_or_else(|| bad("run count overflow"))?,
                );
            }
            let nruns = row_runs[row_runs.len() - 1] as usize;
            if nruns > bytes.len() / 8 {
                return Err(bad("run count exceeds data"));
            }
            let mut runs = Vec::with_capacity(nruns);
            let mut at = 0u64;
            for row in 0..bbox.height {
                let mut min_x = bbox.x0;
                for _ in row_runs[row]..row_runs[row + 1] {
                    let (x, len) = (r.u32()?, r.u32()?);
                    let (xs, ls) = (x as usize, len as usize);
                    if len == 0 || xs < min_x || xs + ls > bbox.x0 + bbox.width {
                        return Err(bad("run outside its bounding box or overlapping"));
                    }
                    min_x = xs + ls;
                    runs.push(Run {
                        x,
                        len,
                        at: at as u32,
                    });
                    at += len as u64;
                }
            }
            if at > u32::MAX as u64 || (at as usize) * ch * 4 > bytes.len() {
                return Err(bad("value count exceeds data"));
            }
            let mut values = Vec::with_capacity(at as usize * ch);
            for _ in 0..at as usize * ch {
                let v = f32::from_le_bytes(r.take(4)?.try_into().map_err(|_| bad("value"))?);
                if !v.is_finite() {
                    return Err(bad("non-finite value"));
                }
                values.push(v);
            }
            stack.layers.push(StoredLayer {
                time,
                bbox,
                row_runs,
                runs,
                values,
            });
        }
        if r.at != bytes.len() {
            return Err(LayersError::Decode(format!(
                "{} trailing bytes",
                bytes.len() - r.at
            )));
        }
        Ok(stack)
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        if self.at + n > self.b.len() {
            return Err(LayersError::Decode(format!(
                "truncated at byte {} (needed {n} more)",
                self.at
            )));
        }
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32> {
        let s = self.take(4)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
}
