//! Decomposition, layer store, edits and selection nodes (Tan et al. 2015 §4–5).

use std::any::Any;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use inkgraph_graph::export::write_png;
use inkgraph_graph::value::{CustomValue, DecodeError, Reader, Writer};
use inkgraph_graph::{
    choice, node, params, FrameSeq, Image, NodeError, Registry, RunCtx, Value, ValueType,
};
use inkgraph_layers as ly;
use ly::{LayerModel, LayersError, Method, Raster, TimeRange};

use super::{frame_from_image, image_from_frame};

const CITE: &str = "Tan, Dvorožňák, Sýkora, Gingold: Decomposing Time-Lapse Paintings into Layers, SIGGRAPH 2015, §4–5";

/// Port type of [`Layers`].
pub const LAYERS: ValueType = ValueType("LayerStack");

inkgraph_graph::custom_port!(Layers = LAYERS);

/// A decomposed painting: the canvas it starts from and one layer per frame pair.
#[derive(Debug, Clone, PartialEq)]
pub struct Layers {
    pub base: Raster,
    pub stack: ly::LayerStack,
}

impl CustomValue for Layers {
    fn type_name(&self) -> &'static str {
        LAYERS.0
    }
    fn encode(&self, w: &mut Writer) {
        w.u64(self.base.width as u64);
        w.u64(self.base.height as u64);
        w.f32s(&self.base.data);
        w.bytes(&self.stack.to_bytes());
    }
    fn byte_size(&self) -> usize {
        self.base.data.len() * 4 + self.stack.stored_bytes()
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

fn decode(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    let w = r.u64()? as usize;
    let h = r.u64()? as usize;
    let data = r.f32s()?;
    let base = ly::raster_from_vec("base", w, h, ly::RGB, data)
        .map_err(|e| DecodeError::Invalid(e.to_string()))?;
    let stack =
        ly::LayerStack::from_bytes(r.bytes()?).map_err(|e| DecodeError::Invalid(e.to_string()))?;
    if stack.width() != w || stack.height() != h {
        return Err(DecodeError::Invalid(
            "layer stack and base differ in size".into(),
        ));
    }
    Ok(Arc::new(Layers { base, stack }))
}

/// Most layer PNGs written per export (evenly spaced beyond that).
const MAX_LAYER_PNGS: usize = 400;

fn export(v: &Value, dir: &Path, name: &str) -> std::io::Result<Vec<PathBuf>> {
    let l = v.custom::<Layers>().expect("layers value");
    let err = |e: String| std::io::Error::other(e);
    let mut files = Vec::new();
    let n = l.stack.len();
    let step = n.div_ceil(MAX_LAYER_PNGS).max(1);
    for i in (0..n).step_by(step) {
        for (suffix, img) in layer_images(&l.stack, i).map_err(|e| err(e.to_string()))? {
            let p = dir.join(format!("{name}_{i:05}{suffix}.png"));
            write_png(&img, &p).map_err(err)?;
            files.push(p);
        }
    }
    let p = dir.join(format!("{name}.json"));
    std::fs::write(&p, serde_json::to_string_pretty(&stats(l)).unwrap())?;
    files.push(p);
    Ok(files)
}

/// The PNG images of layer `i`: PD RGBA (`""`), or KM reflectance `_R` and transmittance `_T`, or (mixing) the new paint's own colour with its share of the mixture as alpha.
pub fn layer_images(
    stack: &ly::LayerStack,
    i: usize,
) -> Result<Vec<(&'static str, Image)>, LayersError> {
    let (w, h) = (stack.width() as u32, stack.height() as u32);
    Ok(match stack.model() {
        LayerModel::KubelkaMunk => {
            let d = stack.dense_layer::<f32>(i)?;
            let r: Vec<f32> = d
                .data
                .chunks_exact(6)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect();
            let t: Vec<f32> = d
                .data
                .chunks_exact(6)
                .flat_map(|p| [p[3], p[4], p[5]])
                .collect();
            vec![
                ("_R", Image::from_f32(w, h, 3, r)),
                ("_T", Image::from_f32(w, h, 3, t)),
            ]
        }
        LayerModel::KubelkaMunkMix => {
            let d = stack.dense_layer::<f32>(i)?;
            let rgba: Vec<f32> = d
                .data
                .chunks_exact(6)
                .flat_map(|p| {
                    let c = ly::km_mix::paint_colour(p);
                    [c[0], c[1], c[2], ly::km_mix::amount_share(p)]
                })
                .collect();
            vec![("", Image::from_f32(w, h, 4, rgba))]
        }
        LayerModel::PorterDuff => vec![(
            "",
            Image::from_f32(w, h, 4, stack.dense_layer::<f32>(i)?.data),
        )],
    })
}

fn stats(l: &Layers) -> serde_json::Value {
    serde_json::json!({
        "model": l.stack.model().name(),
        "layers": l.stack.len(),
        "width": l.stack.width(),
        "height": l.stack.height(),
        "stored_bytes": l.stack.stored_bytes(),
        "dense_bytes": l.stack.dense_bytes(),
        "compression": l.stack.dense_bytes() as f64 / l.stack.stored_bytes().max(1) as f64,
    })
}

fn ly_err(e: LayersError) -> NodeError {
    match e {
        LayersError::InvalidParam { .. } => NodeError::other(e.to_string()),
        e => NodeError::other(e.to_string()),
    }
}

fn rgb(img: &Image, port: &str) -> Result<Raster, NodeError> {
    frame_from_image(img, 0).map_err(|e| NodeError::input(port, e.to_string()))
}

choice! {
    /// The layer models of the decomposition.
    pub enum DecomposeMethod {
        /// Porter-Duff SMALL-ALPHA.
        SmallAlpha = "small_alpha",
        /// Porter-Duff CLOSEST-PAINT.
        ClosestPaint = "closest_paint",
        /// Kubelka-Munk layering (maximum transmittance).
        Km = "km",
        /// Kubelka-Munk mixing, minimal change of absorption and scattering (thesis App. C).
        KmMix = "km_mix",
    }
}

params! {
    /// Params of the decomposition nodes.
    pub struct DecomposeParams {
        /// "small_alpha" or "closest_paint" (Porter-Duff), "km" (Kubelka-Munk layering, maximum transmittance) or "km_mix" (Kubelka-Munk mixing by thesis App. C: each layer adds the smallest absorption and scattering that give the next frame).
        method: DecomposeMethod = DecomposeMethod::ClosestPaint;
        /// Pixels whose colour changes by at most this much (RGB distance, [0, 1] units) are left untouched. 0 keeps every change.
        change_threshold: f64 = 0.0, min = 0.0, max = 2.0;
        /// CLOSEST-PAINT: quantization step of the input, for the quantization-correcting projection (1/255 for 8-bit video).
        quantization_step: f64 = 0.00392156862745098, min = 0.0, max = 0.5;
    }
}

fn method(p: &DecomposeParams) -> Method {
    match p.method {
        DecomposeMethod::SmallAlpha => Method::SmallAlpha(ly::SmallAlphaParams {
            change_threshold: p.change_threshold,
        }),
        DecomposeMethod::Km => Method::KubelkaMunk,
        DecomposeMethod::KmMix => Method::KubelkaMunkMix(ly::KmMixParams::default()),
        DecomposeMethod::ClosestPaint => Method::ClosestPaint(ly::ClosestPaintParams {
            change_threshold: p.change_threshold,
            quantization_step: p.quantization_step,
            ..Default::default()
        }),
    }
}

node! {
    /// Decompose a (cleaned) video into one translucent layer per consecutive frame
    /// pair: Porter-Duff SMALL-ALPHA or CLOSEST-PAINT (weighted 3×3 least squares
    /// with the quantization-correcting projection, SMALL-ALPHA fallback for pixels
    /// the single paint cannot explain), Kubelka-Munk layering
    /// (maximum-transmittance closed form) or Kubelka-Munk mixing (thesis App. C:
    /// the smallest added absorption and scattering). Layers are stored as RLE plus
    /// bounding boxes.
    pub mod decompose = "timelapse.decompose", cites CITE, version(2);
    params (DecomposeParams)
    inputs { /// Frames, values in [0, 1].
        frames: FrameSeq, }
    outputs {
        /// The layer stack with its base canvas (frame 0).
        layers: Layers,
        /// Sizes (stored vs dense bytes) and CLOSEST-PAINT fallback fraction.
        report: serde_json::Value,
    }
    run(ctx, p, inp) {
        decompose_run(ctx, p, inp.frames)
    }
}

fn decompose_run(
    ctx: &RunCtx,
    p: &DecomposeParams,
    seq: &FrameSeq,
) -> Result<decompose::Outputs, NodeError> {
    if seq.len < 2 {
        return Err(NodeError::input("frames", "need at least 2 frames"));
    }
    let m = method(p);
    let mut r = seq.reader();
    let base = rgb(&r.frame(0)?, "frames")?;
    let mut dec = ly::Decomposer::new(m, base.width, base.height).map_err(ly_err)?;
    let mut replay = ly::Replayer::new(m.model(), &base).map_err(ly_err)?;
    let mut check = ReplayCheck::default();
    let mut before = base.clone();
    for k in 1..seq.len {
        ctx.check_cancel()?;
        let after = rgb(&r.frame(k)?, "frames").map_err(|e| NodeError::Frame {
            frame: k,
            message: e.to_string(),
        })?;
        dec.push(&before, &after, k - 1)
            .map_err(|e| NodeError::Frame {
                frame: k - 1,
                message: e.to_string(),
            })?;
        let layer = &dec.stack().layers()[k - 1];
        replay.push(layer);
        check.add(replay.canvas(), &after, layer.area_above(m.model(), 0.1));
        before = after;
        ctx.progress(k as u64, seq.len as u64 - 1);
    }
    let d = dec.finish();
    let l = Layers {
        base,
        stack: d.stack,
    };
    let mut report = stats(&l);
    check.write(&mut report, l.base.pixels());
    if !d.reports.is_empty() {
        let f: f64 =
            d.reports.iter().map(|r| r.fallback_fraction).sum::<f64>() / d.reports.len() as f64;
        report["closest_paint_fallback_fraction_mean"] = serde_json::json!(f);
    }
    if l.stack.model() == LayerModel::KubelkaMunkMix {
        report["km_mix_clamped_samples"] = serde_json::json!(d.mix_clamped);
    }
    Ok(decompose::Outputs { layers: l, report })
}

/// How well the layers give back the frames, replayed one after another from frame 0,
/// and how much of the canvas each layer covers.
#[derive(Debug, Default)]
struct ReplayCheck {
    /// Largest |replay − frame| over all frames and channels.
    max_err: f64,
    /// Sum of squared errors and their count.
    se: f64,
    n: usize,
    /// Per layer, the pixels of opacity > 0.1.
    areas: Vec<usize>,
}

impl ReplayCheck {
    fn add(&mut self, replay: &Raster, frame: &Raster, area: usize) {
        for (a, b) in replay.data.iter().zip(&frame.data) {
            let e = (*a - *b) as f64;
            self.max_err = self.max_err.max(e.abs());
            self.se += e * e;
        }
        self.n += frame.data.len();
        self.areas.push(area);
    }

    fn write(&self, report: &mut serde_json::Value, pixels: usize) {
        let psnr = if self.se > 0.0 {
            serde_json::json!(-10.0 * (self.se / self.n.max(1) as f64).log10())
        } else {
            serde_json::Value::Null
        };
        let share = |a: usize| a as f64 / pixels.max(1) as f64;
        let mean =
            self.areas.iter().map(|&a| share(a)).sum::<f64>() / self.areas.len().max(1) as f64;
        let max = self.areas.iter().map(|&a| share(a)).fold(0.0, f64::max);
        report["replay_max_error_255"] = serde_json::json!(self.max_err * 255.0);
        report["replay_psnr"] = psnr;
        report["area_opacity_above_0_1_mean"] = serde_json::json!(mean);
        report["area_opacity_above_0_1_max"] = serde_json::json!(max);
        report["area_opacity_above_0_1_pixels"] =
            serde_json::json!(self.areas.iter().sum::<usize>());
    }
}

node! {
    /// Decompose one before/after image pair: the Porter-Duff RGBA layer (by
    /// `method` if it is a PD method, else CLOSEST-PAINT) and the Kubelka-Munk R and
    /// T images.
    pub mod decompose_pair = "timelapse.decompose_pair", cites CITE;
    params (DecomposeParams)
    inputs {
        /// The painting before the stroke.
        before: Image,
        /// The painting after the stroke.
        after: Image,
    }
    outputs {
        /// Porter-Duff layer: straight paint colour and alpha.
        pd_rgba: Image,
        /// Kubelka-Munk reflectance R.
        km_r: Image,
        /// Kubelka-Munk transmittance T.
        km_t: Image,
    }
    run(_ctx, p, inp) {
        decompose_pair_run(p, inp.before, inp.after)
    }
}

fn decompose_pair_run(
    p: &DecomposeParams,
    before: &Image,
    after: &Image,
) -> Result<decompose_pair::Outputs, NodeError> {
    let (b, a) = (rgb(before, "before")?, rgb(after, "after")?);
    if b.width != a.width || b.height != a.height {
        return Err(NodeError::input(
            "after",
            format!(
                "is {}x{}, `before` is {}x{}",
                a.width, a.height, b.width, b.height
            ),
        ));
    }
    let pd_method = match method(p) {
        m @ (Method::SmallAlpha(_) | Method::ClosestPaint(_)) => m,
        Method::KubelkaMunk | Method::KubelkaMunkMix(_) => method(&DecomposeParams {
            method: DecomposeMethod::ClosestPaint,
            ..p.clone()
        }),
    };
    let run = |m: Method| -> Result<ly::LayerStack, NodeError> {
        let mut d = ly::Decomposer::new(m, b.width, b.height).map_err(ly_err)?;
        d.push(&b, &a, 0).map_err(ly_err)?;
        Ok(d.finish().stack)
    };
    let pd = layer_images(&run(pd_method)?, 0).map_err(ly_err)?;
    let km = layer_images(&run(Method::KubelkaMunk)?, 0).map_err(ly_err)?;
    let mut km = km.into_iter().map(|(_, i)| i);
    Ok(decompose_pair::Outputs {
        pd_rgba: pd.into_iter().next().unwrap().1,
        km_r: km.next().unwrap(),
        km_t: km.next().unwrap(),
    })
}

params! {
    /// Params of `timelapse.composite`.
    pub struct CompositeParams {
        /// First layer (stack position) to composite.
        from: usize = 0, min = 0;
        /// End of the range (exclusive); -1 for all layers.
        to: i64 = -1, min = -1;
    }
}

fn range_of(
    stack: &ly::LayerStack,
    from: usize,
    to: i64,
) -> Result<std::ops::Range<usize>, NodeError> {
    let end = if to < 0 { stack.len() } else { to as usize };
    if from > end || end > stack.len() {
        return Err(NodeError::param(
            "to",
            format!(
                "layer range {from}..{end} is outside the stack of {} layers",
                stack.len()
            ),
        ));
    }
    Ok(from..end)
}

/// The time range `[t0, t1)` of an edit or selection, checked against the stack's
/// painting time `0..len` (`t1 = -1`: the end); errors name the param and the video length.
fn time_range(stack: &ly::LayerStack, t0: f64, t1: f64) -> Result<TimeRange, NodeError> {
    let len = stack.len() as f64;
    let end = if t1 < 0.0 { len } else { t1 };
    if t0 >= len {
        return Err(NodeError::param(
            "t0",
            format!(
                "time {t0} is outside the video: its {} layers span painting time 0..{len}",
                stack.len()
            ),
        ));
    }
    if end > len {
        return Err(NodeError::param(
            "t1",
            format!(
                "time {end} is outside the video: its {} layers span painting time 0..{len} (use -1 for the end)",
                stack.len()
            ),
        ));
    }
    if end <= t0 {
        return Err(NodeError::param(
            "t1",
            format!("the time range {t0}..{end} is empty: t1 must be after t0"),
        ));
    }
    Ok(TimeRange::new(t0, end))
}

node! {
    /// Composite the layers `from..to` (stack positions) over the base canvas,
    /// replaying that part of the painting.
    pub mod composite = "timelapse.composite", cites CITE;
    params (CompositeParams)
    inputs { /// A layer stack.
        layers: Layers, }
    outputs { /// The composite.
        image: Image, }
    run(_ctx, p, inp) {
        let l = inp.layers;
        let r = range_of(&l.stack, p.from, p.to)?;
        let out = ly::composite_range(&l.stack, &l.base, r).map_err(ly_err)?;
        Ok(Outputs { image: image_from_frame(&out) })
    }
}

choice! {
    /// The history-based edits.
    pub enum EditKind {
        /// Recolour a time range.
        Recolor = "recolor",
        /// Hue shift of a time range.
        HueShift = "hue_shift",
        /// Colour gradient driven by painting time.
        Gradient = "gradient",
        /// Temporal eraser inside `rect`.
        Erase = "erase",
        /// Move a layer in time.
        Move = "move",
        /// Clone a layer in time.
        Clone = "clone",
    }
}

params! {
    /// Params of `timelapse.edit`.
    pub struct EditParams {
        /// "recolor", "hue_shift", "gradient", "erase", "move" or "clone".
        edit: EditKind = EditKind::Recolor;
        /// Start of the time range (painting time = layer index), inclusive.
        t0: f64 = 0.0, min = 0.0;
        /// End of the time range, exclusive; -1 for the end of the video. A range outside the video is an error.
        t1: f64 = -1.0, min = -1.0;
        /// recolor: the new paint colour [r, g, b]; gradient: colours of evenly spaced stops [r0, g0, b0, r1, g1, b1, ...].
        colors: Vec<f64> = vec![0.8, 0.1, 0.1], min = 0.0, max = 1.0;
        /// hue_shift: degrees.
        degrees: f64 = 120.0, min = -360.0, max = 360.0;
        /// Spatial restriction [x, y, width, height] in pixels (required for erase; [] = whole canvas for the others).
        rect: Vec<i64> = vec![];
        /// move/clone: source layer index.
        from: usize = 0, min = 0;
        /// move/clone: destination layer index.
        to: usize = 0, min = 0;
    }
}

fn rect_mask(w: usize, h: usize, rect: &[i64]) -> Result<Option<ly::Mask>, NodeError> {
    if rect.is_empty() {
        return Ok(None);
    }
    let [x, y, rw, rh] = <[i64; 4]>::try_from(rect)
        .map_err(|_| NodeError::param("rect", "expected [x, y, width, height]"))?;
    if x < 0 || y < 0 || rw <= 0 || rh <= 0 || (x + rw) as usize > w || (y + rh) as usize > h {
        return Err(NodeError::param(
            "rect",
            format!("[{x}, {y}, {rw}, {rh}] is outside the {w}x{h} canvas"),
        ));
    }
    let data = (0..h)
        .flat_map(|py| {
            (0..w).map(move |px| {
                (px as i64) >= x && (px as i64) < x + rw && (py as i64) >= y && (py as i64) < y + rh
            })
        })
        .collect();
    Ok(Some(
        ly::Mask::from_vec("rect", w, h, data).map_err(ly_err)?,
    ))
}

node! {
    /// History-based edit of a layer stack: recolour a time range, hue shift, colour
    /// gradient driven by painting time, temporal eraser (layers of a time range
    /// inside `rect`), or move/clone a layer in time. Each edit composites with the
    /// layers before and after it; outputs the edited stack and the full composite
    /// before and after.
    pub mod edit = "timelapse.edit", cites CITE;
    params (EditParams)
    inputs { /// A layer stack.
        layers: Layers, }
    outputs {
        /// The edited stack.
        layers: Layers,
        /// Composite of all layers before the edit.
        before: Image,
        /// Composite of all layers after the edit.
        after: Image,
    }
    run(_ctx, p, inp) {
        edit_run(p, inp.layers)
    }
}

fn edit_run(p: &EditParams, l: &Layers) -> Result<edit::Outputs, NodeError> {
    let mut s = l.stack.clone();
    let (w, h) = (s.width(), s.height());
    let mask = rect_mask(w, h, &p.rect)?;
    // move/clone address layers by index and ignore the time range.
    let range = match p.edit {
        EditKind::Move | EditKind::Clone => TimeRange::new(0.0, 0.0),
        EditKind::Recolor | EditKind::HueShift | EditKind::Gradient | EditKind::Erase => {
            time_range(&s, p.t0, p.t1)?
        }
    };
    let colour = |i: usize| -> Result<[f32; 3], NodeError> {
        p.colors
            .get(3 * i..3 * i + 3)
            .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32])
            .ok_or_else(|| NodeError::param("colors", "expected [r, g, b] triples"))
    };
    match p.edit {
        EditKind::Recolor => ly::recolor(&mut s, range, colour(0)?, mask.as_ref()).map(|_| ()),
        EditKind::HueShift => ly::hue_shift(&mut s, range, p.degrees, mask.as_ref()).map(|_| ()),
        EditKind::Gradient => {
            let k = p.colors.len() / 3;
            if k < 2 || !p.colors.len().is_multiple_of(3) {
                return Err(NodeError::param(
                    "colors",
                    "a gradient needs at least two [r, g, b] stops",
                ));
            }
            let stops: Vec<ly::GradientStop> = (0..k)
                .map(|i| {
                    colour(i).map(|c| ly::GradientStop {
                        at: i as f64 / (k - 1) as f64,
                        colour: c,
                    })
                })
                .collect::<Result<_, _>>()?;
            ly::gradient_by_time(&mut s, range, &stops, mask.as_ref()).map(|_| ())
        }
        EditKind::Erase => {
            let m = mask.ok_or_else(|| {
                NodeError::param("rect", "the eraser needs a rect [x, y, width, height]")
            })?;
            ly::erase(&mut s, range, &m).map(|_| ())
        }
        EditKind::Move => ly::move_layer(&mut s, p.from, p.to, None),
        EditKind::Clone => ly::clone_layer(&mut s, p.from, p.to, None),
    }
    .map_err(ly_err)?;
    let before = ly::composite_range(&l.stack, &l.base, 0..l.stack.len()).map_err(ly_err)?;
    let after = ly::composite_range(&s, &l.base, 0..s.len()).map_err(ly_err)?;
    Ok(edit::Outputs {
        layers: Layers {
            base: l.base.clone(),
            stack: s,
        },
        before: image_from_frame(&before),
        after: image_from_frame(&after),
    })
}

choice! {
    /// The selections of `timelapse.select`.
    pub enum SelectMode {
        /// The temporal value at a pixel.
        Pick = "pick",
        /// The pixels painted in a time interval.
        Interval = "interval",
        /// Cluster the temporal values under a scribble.
        Scribble = "scribble",
    }
}

params! {
    /// Params of `timelapse.select`.
    pub struct SelectParams {
        /// "pick" (temporal value at pixel `points[0..2]`), "interval" (pixels painted in [t0, t1)) or "scribble" (cluster the temporal values under the scribble `points`).
        mode: SelectMode = SelectMode::Interval;
        /// Start of the time interval.
        t0: f64 = 0.0, min = 0.0;
        /// End of the time interval (exclusive); -1 for the end of the video. A range outside the video is an error.
        t1: f64 = -1.0, min = -1.0;
        /// Pixel coordinates [x0, y0, x1, y1, ...] of the pick or the scribble.
        points: Vec<i64> = vec![0, 0];
        /// Interval: minimum layer opacity counted as painted.
        min_opacity: f64 = 0.02, min = 0.0, max = 1.0;
        /// Scribble: mean-shift bandwidth over painting time, in frames.
        bandwidth: f64 = 5.0, min = 0.000001;
    }
}

node! {
    /// Spatio-temporal selection on a layer stack: pick the temporal value at a
    /// pixel, select the pixels painted in a time interval, or cluster the temporal
    /// values under a scribble and select what was painted in those clusters.
    pub mod select = "timelapse.select", cites CITE;
    params (SelectParams)
    inputs { /// A layer stack.
        layers: Layers, }
    outputs {
        /// Selected pixels (1 channel, 255 = selected).
        mask: Image,
        /// Picked layers and times, or the clusters found.
        info: serde_json::Value,
    }
    run(_ctx, p, inp) {
        let (mask, info) = select_run(p, inp.layers)?;
        Ok(Outputs { mask, info })
    }
}

fn select_run(p: &SelectParams, l: &Layers) -> Result<(Image, serde_json::Value), NodeError> {
    let (w, h) = (l.stack.width(), l.stack.height());
    let pts: Vec<(usize, usize)> = p
        .points
        .chunks(2)
        .map(|c| {
            (
                c[0].max(0) as usize,
                c.get(1).copied().unwrap_or(0).max(0) as usize,
            )
        })
        .collect();
    if let Some(&(x, y)) = pts.iter().find(|&&(x, y)| x >= w || y >= h) {
        return Err(NodeError::param(
            "points",
            format!("pixel ({x}, {y}) is outside the {w}x{h} canvas"),
        ));
    }
    let to_img = |m: &ly::Mask| {
        Image::from_u8(
            w as u32,
            h as u32,
            1,
            m.data().iter().map(|&b| if b { 255 } else { 0 }).collect(),
        )
    };
    let (mask, info) = match p.mode {
        SelectMode::Pick => {
            let (x, y) = *pts
                .first()
                .ok_or_else(|| NodeError::param("points", "needs [x, y]"))?;
            let v = ly::pick(&l.stack, x, y).map_err(ly_err)?;
            let layers: Vec<_> = v
                .layers
                .iter()
                .map(
                    |k| serde_json::json!({"index": k.index, "time": k.time, "opacity": k.opacity}),
                )
                .collect();
            let idx: Vec<usize> = v.layers.iter().map(|k| k.index).collect();
            let m = ly::Mask::from_vec("pick", w, h, (0..w * h).map(|i| i == y * w + x).collect())
                .map_err(ly_err)?;
            (
                to_img(&m),
                serde_json::json!({"x": x, "y": y, "time": if v.time.is_finite() { serde_json::json!(v.time) } else { serde_json::Value::Null }, "coverage": v.coverage, "paint": v.paint, "layers": layers, "indices": idx}),
            )
        }
        SelectMode::Interval => {
            let range = time_range(&l.stack, p.t0, p.t1)?;
            let m = ly::select_interval(&l.stack, range, p.min_opacity).map_err(ly_err)?;
            (
                to_img(&m),
                serde_json::json!({"t0": p.t0, "t1": p.t1, "selected_pixels": m.count()}),
            )
        }
        SelectMode::Scribble => {
            let sp = ly::ScribbleParams {
                bandwidth: p.bandwidth,
                ..Default::default()
            };
            let s = ly::scribble_select(&l.stack, &pts, &sp).map_err(ly_err)?;
            let cl: Vec<_> = s.clusters.iter().map(|c| serde_json::json!({"mode": c.mode, "t_min": c.t_min, "t_max": c.t_max, "paint": c.paint, "members": c.members})).collect();
            (
                to_img(&s.mask),
                serde_json::json!({"clusters": cl, "selected_pixels": s.mask.count()}),
            )
        }
    };
    Ok((mask, info))
}

params! {
    /// Params of `timelapse.xt_slice`.
    pub struct XtParams {
        /// Image row of the slice; -1 for the middle row.
        row: i64 = -1, min = -1;
    }
}

node! {
    /// An x–t slice of the spatio-temporal volume: image row `row` of every frame,
    /// stacked top to bottom in time. Shows the hand as streaks and strokes as steps.
    pub mod xt_slice = "timelapse.xt_slice", cites CITE;
    params (XtParams)
    inputs { /// Frames.
        frames: FrameSeq, }
    outputs { /// width × frames image.
        image: Image, }
    run(ctx, p, inp) {
        Ok(Outputs { image: xt_slice_run(ctx, p, inp.frames)? })
    }
}

fn xt_slice_run(ctx: &RunCtx, p: &XtParams, seq: &FrameSeq) -> Result<Image, NodeError> {
    let (w, h) = (seq.shape.width as usize, seq.shape.height as usize);
    let row = if p.row < 0 { h / 2 } else { p.row as usize };
    if row >= h {
        return Err(NodeError::param(
            "row",
            format!("row {row} is outside the {h}-row frames"),
        ));
    }
    let mut rows = Vec::with_capacity(seq.len);
    let mut r = seq.reader();
    for i in 0..seq.len {
        ctx.check_cancel()?;
        let f = frame_from_image(&r.frame(i)?, i)?;
        rows.push(
            ly::raster_from_vec(
                "row",
                w,
                1,
                ly::RGB,
                f.data[row * w * 3..(row + 1) * w * 3].to_vec(),
            )
            .map_err(ly_err)?,
        );
    }
    let s = ly::xt_slice_from_frames(&rows, 0).map_err(ly_err)?;
    Ok(image_from_frame(&s))
}

pub fn register(reg: &mut Registry) {
    reg.register_type(LAYERS.0, "Translucent paint layers (Porter-Duff or Kubelka-Munk), RLE + bounding boxes, with their base canvas (Tan et al. 2015).", decode, Some(export));
    reg.register(decompose::Node)
        .register(decompose_pair::Node)
        .register(composite::Node)
        .register(edit::Node)
        .register(select::Node)
        .register(xt_slice::Node);
}
