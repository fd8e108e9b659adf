//! History-based edits on a layer stack (Tan et al. 2015, §5, "Applications"): recolouring
//! a time range, hue shifting, colour gradients driven by time, the temporal eraser, and
//! moving or cloning a layer in time.
//!
//! Edits change the stored layers in place; compositing the stack afterwards
//! ([`crate::composite::composite_range`]) makes each edited layer interact with the layers
//! painted before it (its canvas) and after it (which cover it), as in the paper.
//! Layers are chosen by painting time ([`TimeRange`], half-open), edits may be restricted to
//! a spatial [`Mask`].

use crate::error::{check_param, LayersError, Result};
use crate::image::{check_size, Mask};
use crate::store::{LayerModel, LayerStack};

/// Half-open interval `[start, end)` of painting times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeRange {
    /// First time included.
    pub start: f64,
    /// First time excluded.
    pub end: f64,
}

impl TimeRange {
    /// `[start, end)`.
    pub fn new(start: f64, end: f64) -> Self {
        Self { start, end }
    }
    /// True when `t ∈ [start, end)`.
    pub fn contains(&self, t: f64) -> bool {
        t >= self.start && t < self.end
    }
    pub(crate) fn check(&self) -> Result<()> {
        if !self.start.is_finite() || !self.end.is_finite() || self.end < self.start {
            return Err(LayersError::InvalidParam {
                name: "time range",
                value: format!("[{}, {})", self.start, self.end),
                reason: "needs finite start <= end".into(),
            });
        }
        Ok(())
    }
}

fn check_mask(stack: &LayerStack, mask: Option<&Mask>) -> Result<()> {
    if let Some(m) = mask {
        check_size(
            "mask",
            m.width(),
            m.height(),
            "layer stack",
            stack.width(),
            stack.height(),
        )?;
    }
    Ok(())
}

fn paint_model(stack: &LayerStack, edit: &'static str) -> Result<()> {
    match stack.model() {
        LayerModel::PorterDuff => Ok(()),
        LayerModel::KubelkaMunk => Err(LayersError::Unsupported {
            edit,
            model: "Kubelka-Munk layering",
            reason: "its layers have per-channel R and T but no paint colour to replace",
        }),
        LayerModel::KubelkaMunkMix => Err(LayersError::Unsupported {
            edit,
            model: "Kubelka-Munk mixing",
            reason: "its layers add per-channel absorption and scattering, no paint colour",
        }),
    }
}

fn check_colour(name: &'static str, c: [f32; 3]) -> Result<()> {
    for v in c {
        check_param(name, v as f64, 0.0, 1.0)?;
    }
    Ok(())
}

/// Applies `f(time, paint)` to the paint colour of every stored pixel of the layers whose
/// time lies in `range` (and inside `mask`). Returns the number of layers touched.
fn map_paint(
    stack: &mut LayerStack,
    range: TimeRange,
    mask: Option<&Mask>,
    f: impl Fn(f64, [f32; 3]) -> [f32; 3],
) -> Result<usize> {
    range.check()?;
    check_mask(stack, mask)?;
    let ch = stack.model().channels();
    let mut n = 0;
    for l in stack.layers_mut().iter_mut() {
        let t = l.time();
        if !range.contains(t) {
            continue;
        }
        n += 1;
        l.for_each_pixel_mut(ch, |x, y, px| {
            if !matches!(mask, Some(m) if !m.at(x, y)) {
                let p = f(t, [px[0], px[1], px[2]]);
                px[..3].copy_from_slice(&p);
            }
        });
    }
    Ok(n)
}

/// Recolour (Tan et al. 2015, §5): replaces the paint colour of every layer painted in
/// `range` (optionally only inside `mask`) by `colour`, keeping its alpha/concentration.
/// Porter-Duff and mixing stacks only.
pub fn recolor(
    stack: &mut LayerStack,
    range: TimeRange,
    colour: [f32; 3],
    mask: Option<&Mask>,
) -> Result<usize> {
    paint_model(stack, "recolor")?;
    check_colour("colour", colour)?;
    map_paint(stack, range, mask, |_, _| colour)
}

/// Hue shift (Tan et al. 2015, §5, recolouring): rotates the HSV hue of the paint colour of
/// every layer painted in `range` by `degrees`, keeping saturation and value.
pub fn hue_shift(
    stack: &mut LayerStack,
    range: TimeRange,
    degrees: f64,
    mask: Option<&Mask>,
) -> Result<usize> {
    paint_model(stack, "hue_shift")?;
    check_param("degrees", degrees, -1e6, 1e6)?;
    map_paint(stack, range, mask, |_, p| rotate_hue(p, degrees))
}

/// One colour stop of a gradient: position in `[0, 1]` and colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradientStop {
    /// Position along the time range, `0` = `range.start`, `1` = `range.end`.
    pub at: f64,
    /// Colour at that position.
    pub colour: [f32; 3],
}

/// Piecewise-linear colour of a gradient at `u` (stops sorted by `at`, clamped at the ends).
pub fn gradient_colour(stops: &[GradientStop], u: f64) -> [f32; 3] {
    let first = stops[0];
    if u <= first.at {
        return first.colour;
    }
    for w in stops.windows(2) {
        let (a, b) = (w[0], w[1]);
        if u <= b.at {
            let s = if b.at > a.at {
                ((u - a.at) / (b.at - a.at)) as f32
            } else {
                1.0
            };
            return [
                a.colour[0] + s * (b.colour[0] - a.colour[0]),
                a.colour[1] + s * (b.colour[1] - a.colour[1]),
                a.colour[2] + s * (b.colour[2] - a.colour[2]),
            ];
        }
    }
    stops[stops.len() - 1].colour
}

/// Colour gradient driven by time (Tan et al. 2015, §5): each layer painted in
/// `range` gets the paint colour `gradient((t − start)/(end − start))`, so the painting's
/// history becomes a gradient. `stops` must be non-empty, sorted by `at`.
pub fn gradient_by_time(
    stack: &mut LayerStack,
    range: TimeRange,
    stops: &[GradientStop],
    mask: Option<&Mask>,
) -> Result<usize> {
    paint_model(stack, "gradient_by_time")?;
    if stops.is_empty() {
        return Err(LayersError::InvalidParam {
            name: "stops",
            value: "[]".into(),
            reason: "needs at least one stop".into(),
        });
    }
    for (i, s) in stops.iter().enumerate() {
        check_param("stops.at", s.at, 0.0, 1.0)?;
        check_colour("stops.colour", s.colour)?;
        if i > 0 && s.at < stops[i - 1].at {
            return Err(LayersError::InvalidParam {
                name: "stops",
                value: format!("stop {i} at {}", s.at),
                reason: "stops must be sorted by `at`".into(),
            });
        }
    }
    let span = range.end - range.start;
    map_paint(stack, range, mask, |t, _| {
        let u = if span > 0.0 {
            (t - range.start) / span
        } else {
            0.0
        };
        gradient_colour(stops, u)
    })
}

/// Temporal eraser (Tan et al. 2015, §5): removes, inside `mask`, every layer
/// painted in `range`; later layers then composite over what was beneath. Returns the number
/// of layers touched. Works for every layer model.
pub fn erase(stack: &mut LayerStack, range: TimeRange, mask: &Mask) -> Result<usize> {
    range.check()?;
    check_mask(stack, Some(mask))?;
    let ch = stack.model().channels();
    let mut n = 0;
    for l in stack.layers_mut().iter_mut() {
        if range.contains(l.time()) {
            *l = l.filtered(ch, |x, y, _| !mask.at(x, y));
            n += 1;
        }
    }
    Ok(n)
}

/// Moves the layer at position `from` to position `to` (in the stack after removal), i.e.
/// paints it earlier or later (Tan et al. 2015, §5). Its time stays unless `time` is given.
pub fn move_layer(stack: &mut LayerStack, from: usize, to: usize, time: Option<f64>) -> Result<()> {
    let len = stack.len();
    if from >= len {
        return Err(LayersError::OutOfBounds {
            what: "layer",
            index: from,
            len,
        });
    }
    if to >= len {
        return Err(LayersError::OutOfBounds {
            what: "target position",
            index: to,
            len,
        });
    }
    let mut l = stack.layers_mut().remove(from);
    if let Some(t) = time {
        set_time(&mut l, t)?;
    }
    stack.layers_mut().insert(to, l);
    Ok(())
}

/// Clones the layer at position `from` and inserts the copy at position `to` (`0..=len`),
/// painting the same stroke again at another time (Tan et al. 2015, §5).
pub fn clone_layer(
    stack: &mut LayerStack,
    from: usize,
    to: usize,
    time: Option<f64>,
) -> Result<()> {
    let len = stack.len();
    if from >= len {
        return Err(LayersError::OutOfBounds {
            what: "layer",
            index: from,
            len,
        });
    }
    if to > len {
        return Err(LayersError::OutOfBounds {
            what: "target position",
            index: to,
            len: len + 1,
        });
    }
    let mut l = stack.layers()[from].clone();
    if let Some(t) = time {
        set_time(&mut l, t)?;
    }
    stack.layers_mut().insert(to, l);
    Ok(())
}

fn set_time(l: &mut crate::store::StoredLayer, t: f64) -> Result<()> {
    if !t.is_finite() {
        return Err(LayersError::InvalidParam {
            name: "time",
            value: format!("{t}"),
            reason: "must be finite".into(),
        });
    }
    l.set_time(t);
    Ok(())
}

/// Rotates the HSV hue of an RGB colour by `degrees`.
pub fn rotate_hue(rgb: [f32; 3], degrees: f64) -> [f32; 3] {
    let (r, g, b) = (rgb[0] as f64, rgb[1] as f64, rgb[2] as f64);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    if d <= 0.0 {
        return rgb;
    }
    let h = if max == r {
        ((g - b) / d).rem_euclid(6.0)
    } else if max == g {
        (b - r) / d + 2.0
    } else {
        (r - g) / d + 4.0
    };
    let h = (h * 60.0 + degrees).rem_euclid(360.0) / 60.0;
    let (v, s) = (max, d / max);
    let c = v * s;
    let x = c * (1.0 - ((h % 2.0) - 1.0).abs());
    let (r1, g1, b1) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [
        (r1 + m).clamp(0.0, 1.0) as f32,
        (g1 + m).clamp(0.0, 1.0) as f32,
        (b1 + m).clamp(0.0, 1.0) as f32,
    ]
}
