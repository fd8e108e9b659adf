//! Spatio-temporal selection (Tan et al. 2015, §5, "Selection"): the temporal value of a
//! pixel, selection by a time interval, and scribble-based temporal clustering.
//!
//! **Temporal value.** Each pixel's temporal value is the time at which its visible paint was
//! laid down: the visibility-weighted mean of the painting times of the layers covering it,
//! `τ = Σ_k w_k t_k / Σ_k w_k` with `w_k = o_k Π_{j>k} (1 − o_j)` (`o` = the layer pixel's
//! [`LayerModel::opacity`]); `Σ_k w_k` is the pixel's *coverage*. The visible paint colour is
//! weighted the same way ([`LayerModel::paint`]).

use rayon::prelude::*;

use crate::edits::TimeRange;
use crate::error::{check_param, LayersError, Result};
use crate::image::Mask;
use crate::store::{LayerModel, LayerStack};

/// One layer covering a picked pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pick {
    /// Stack position.
    pub index: usize,
    /// Painting time.
    pub time: f64,
    /// Layer opacity at the pixel ([`LayerModel::opacity`]).
    pub opacity: f32,
}

/// The temporal value of one pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct TemporalValue {
    /// Visibility-weighted painting time `τ` (NaN when nothing covers the pixel).
    pub time: f64,
    /// Coverage `Σ w_k` in `[0, 1]`.
    pub coverage: f64,
    /// Visibility-weighted paint colour.
    pub paint: [f64; 3],
    /// Every layer storing a value at the pixel, in stack order.
    pub layers: Vec<Pick>,
}

/// Picks the temporal value at pixel `(x, y)` (Tan et al. 2015, §5): which layers painted it,
/// when, and its visible painting time.
pub fn pick(stack: &LayerStack, x: usize, y: usize) -> Result<TemporalValue> {
    if x >= stack.width() {
        return Err(LayersError::OutOfBounds {
            what: "pixel x",
            index: x,
            len: stack.width(),
        });
    }
    if y >= stack.height() {
        return Err(LayersError::OutOfBounds {
            what: "pixel y",
            index: y,
            len: stack.height(),
        });
    }
    let model = stack.model();
    let ch = model.channels();
    let mut acc = Acc::default();
    let mut layers = Vec::new();
    for (index, l) in stack.layers().iter().enumerate() {
        if let Some(px) = l.pixel(x, y, ch) {
            let o = model.opacity(px);
            layers.push(Pick {
                index,
                time: l.time(),
                opacity: o,
            });
            acc.add(model, l.time(), px);
        }
    }
    Ok(acc.value(layers))
}

#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    t: f64,
    w: f64,
    p: [f64; 3],
}

impl Acc {
    #[inline]
    fn add(&mut self, model: LayerModel, time: f64, px: &[f32]) {
        let o = (model.opacity(px) as f64).clamp(0.0, 1.0);
        let k = 1.0 - o;
        self.t = k * self.t + o * time;
        self.w = k * self.w + o;
        let paint = model.paint(px);
        for c in 0..3 {
            self.p[c] = k * self.p[c] + o * paint[c] as f64;
        }
    }
    fn value(&self, layers: Vec<Pick>) -> TemporalValue {
        let (time, paint) = if self.w > 0.0 {
            (
                self.t / self.w,
                [self.p[0] / self.w, self.p[1] / self.w, self.p[2] / self.w],
            )
        } else {
            (f64::NAN, [0.0; 3])
        };
        TemporalValue {
            time,
            coverage: self.w,
            paint,
            layers,
        }
    }
}

/// Per-pixel temporal values of a whole stack.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeMap {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// `τ` per pixel (NaN where uncovered).
    pub time: Vec<f64>,
    /// Coverage per pixel.
    pub coverage: Vec<f64>,
    /// Visible paint colour per pixel (RGB interleaved).
    pub paint: Vec<f64>,
}

/// Computes the temporal value of every pixel (module docs; Tan et al. 2015, §5).
pub fn time_map(stack: &LayerStack) -> TimeMap {
    let (w, h) = (stack.width(), stack.height());
    let model = stack.model();
    let ch = model.channels();
    let rows: Vec<Vec<Acc>> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut row = vec![Acc::default(); w];
            for l in stack.layers() {
                for (x, vals) in l.row(y, ch) {
                    for (i, px) in vals.chunks_exact(ch).enumerate() {
                        row[x + i].add(model, l.time(), px);
                    }
                }
            }
            row
        })
        .collect();
    let mut tm = TimeMap {
        width: w,
        height: h,
        time: Vec::with_capacity(w * h),
        coverage: Vec::with_capacity(w * h),
        paint: Vec::with_capacity(w * h * 3),
    };
    for a in rows.iter().flatten() {
        let v = a.value(Vec::new());
        tm.time.push(v.time);
        tm.coverage.push(v.coverage);
        tm.paint.extend_from_slice(&v.paint);
    }
    tm
}

/// Selection by time interval (Tan et al. 2015, §5): the pixels where some layer painted in
/// `range` has opacity `> min_opacity`.
pub fn select_interval(stack: &LayerStack, range: TimeRange, min_opacity: f64) -> Result<Mask> {
    range.check()?;
    check_param("min_opacity", min_opacity, 0.0, 1.0)?;
    let (w, h) = (stack.width(), stack.height());
    let model = stack.model();
    let ch = model.channels();
    let mut data = vec![false; w * h];
    for l in stack.layers().iter().filter(|l| range.contains(l.time())) {
        let b = l.bbox();
        for y in b.y0..b.y0 + b.height {
            for (x, vals) in l.row(y, ch) {
                for (i, px) in vals.chunks_exact(ch).enumerate() {
                    if model.opacity(px) as f64 > min_opacity {
                        data[y * w + x + i] = true;
                    }
                }
            }
        }
    }
    Mask::from_vec("selection", w, h, data)
}

/// Parameters of [`scribble_select`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScribbleParams {
    /// Mean-shift bandwidth over painting time (flat kernel radius, in time units = frames
    /// for decomposed videos). Default 5.
    pub bandwidth: f64,
    /// Clusters holding fewer than this fraction of the scribble samples are treated as
    /// accidental and dropped. Default 0.1.
    pub min_cluster_fraction: f64,
    /// Pixels (and scribble samples) with coverage at most this are ignored. Default 0.05.
    pub min_coverage: f64,
    /// A selected pixel's time must lie within `[t_min − margin, t_max + margin]` of one of
    /// the clusters. Default 0.5 (half a frame).
    pub margin: f64,
    /// When set, a selected pixel's visible paint must also lie within this Euclidean RGB
    /// distance of the cluster's mean paint. Default `None` (time only).
    pub colour_radius: Option<f64>,
}

impl Default for ScribbleParams {
    fn default() -> Self {
        Self {
            bandwidth: 5.0,
            min_cluster_fraction: 0.1,
            min_coverage: 0.05,
            margin: 0.5,
            colour_radius: None,
        }
    }
}

/// One temporal cluster of scribble samples.
#[derive(Debug, Clone, PartialEq)]
pub struct TemporalCluster {
    /// Mean-shift mode (time).
    pub mode: f64,
    /// Earliest member time.
    pub t_min: f64,
    /// Latest member time.
    pub t_max: f64,
    /// Mean visible paint of the members.
    pub paint: [f64; 3],
    /// Number of member samples.
    pub members: usize,
}

/// Result of [`scribble_select`].
#[derive(Debug, Clone, PartialEq)]
pub struct ScribbleSelection {
    /// Selected pixels.
    pub mask: Mask,
    /// The kept clusters, by mode time.
    pub clusters: Vec<TemporalCluster>,
}

/// Scribble-based temporal selection (Tan et al. 2015, §5): the temporal values under the
/// scribble are clustered by 1D mean shift over time (flat kernel of radius `bandwidth`,
/// modes closer than `bandwidth / 2` merged), small clusters are dropped, and every pixel
/// whose temporal value falls in a kept cluster's time span (± `margin`, and optionally
/// near its paint colour) is selected.
pub fn scribble_select(
    stack: &LayerStack,
    scribble: &[(usize, usize)],
    params: &ScribbleParams,
) -> Result<ScribbleSelection> {
    check_param("bandwidth", params.bandwidth, 1e-12, f64::MAX)?;
    check_param(
        "min_cluster_fraction",
        params.min_cluster_fraction,
        0.0,
        1.0,
    )?;
    check_param("min_coverage", params.min_coverage, 0.0, 1.0)?;
    check_param("margin", params.margin, 0.0, f64::MAX)?;
    if let Some(r) = params.colour_radius {
        check_param("colour_radius", r, 0.0, f64::MAX)?;
    }
    if scribble.is_empty() {
        return Err(LayersError::Empty {
            input: "scribble".into(),
            width: 0,
            height: 0,
        });
    }
    let tm = time_map(stack);
    let w = tm.width;
    let mut samples: Vec<(f64, [f64; 3])> = Vec::with_capacity(scribble.len());
    for &(x, y) in scribble {
        if x >= w {
            return Err(LayersError::OutOfBounds {
                what: "scribble x",
                index: x,
                len: w,
            });
        }
        if y >= tm.height {
            return Err(LayersError::OutOfBounds {
                what: "scribble y",
                index: y,
                len: tm.height,
            });
        }
        let i = y * w + x;
        if tm.coverage[i] > params.min_coverage {
            samples.push((
                tm.time[i],
                [tm.paint[3 * i], tm.paint[3 * i + 1], tm.paint[3 * i + 2]],
            ));
        }
    }
    let clusters = cluster_times(&samples, params);
    let mut data = vec![false; w * tm.height];
    for (i, d) in data.iter_mut().enumerate() {
        if !(tm.coverage[i] > params.min_coverage) {
            continue;
        }
        let t = tm.time[i];
        let p = [tm.paint[3 * i], tm.paint[3 * i + 1], tm.paint[3 * i + 2]];
        *d = clusters.iter().any(|c| {
            t >= c.t_min - params.margin
                && t <= c.t_max + params.margin
                && !matches!(params.colour_radius, Some(r) if dist(p, c.paint) > r)
        });
    }
    Ok(ScribbleSelection {
        mask: Mask::from_vec("selection", w, tm.height, data)?,
        clusters,
    })
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// 1D flat-kernel mean shift over sample times (deterministic: sorted samples, sequential).
fn cluster_times(samples: &[(f64, [f64; 3])], params: &ScribbleParams) -> Vec<TemporalCluster> {
    if samples.is_empty() {
        return Vec::new();
    }
    let h = params.bandwidth;
    let mut times: Vec<f64> = samples.iter().map(|s| s.0).collect();
    times.sort_by(f64::total_cmp);
    // Prefix sums for O(log n) window means.
    let mut prefix = vec![0.0; times.len() + 1];
    for (i, t) in times.iter().enumerate() {
        prefix[i + 1] = prefix[i] + t;
    }
    let window_mean = |x: f64| {
        let lo = times.partition_point(|&t| t < x - h);
        let hi = times.partition_point(|&t| t <= x + h);
        if hi > lo {
            (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        } else {
            x
        }
    };
    let mode_of = |t0: f64| {
        let mut x = t0;
        for _ in 0..200 {
            let nx = window_mean(x);
            if (nx - x).abs() <= 1e-9 * h {
                return nx;
            }
            x = nx;
        }
        x
    };
    let mut modes: Vec<f64> = Vec::new();
    let mut assign = Vec::with_capacity(samples.len());
    for s in samples {
        let m = mode_of(s.0);
        let k = match modes.iter().position(|&q| (q - m).abs() < h / 2.0) {
            Some(k) => k,
            None => {
                modes.push(m);
                modes.len() - 1
            }
        };
        assign.push(k);
    }
    let mut clusters: Vec<TemporalCluster> = modes
        .iter()
        .map(|&mode| TemporalCluster {
            mode,
            t_min: f64::INFINITY,
            t_max: f64::NEG_INFINITY,
            paint: [0.0; 3],
            members: 0,
        })
        .collect();
    for (s, &k) in samples.iter().zip(&assign) {
        let c = &mut clusters[k];
        c.t_min = c.t_min.min(s.0);
        c.t_max = c.t_max.max(s.0);
        for i in 0..3 {
            c.paint[i] += s.1[i];
        }
        c.members += 1;
    }
    let min_members = params.min_cluster_fraction * samples.len() as f64;
    let mut kept: Vec<TemporalCluster> = clusters
        .into_iter()
        .filter(|c| c.members as f64 >= min_members && c.members > 0)
        .map(|mut c| {
            for i in 0..3 {
                c.paint[i] /= c.members as f64;
            }
            c
        })
        .collect();
    kept.sort_by(|a, b| a.mode.total_cmp(&b.mode));
    kept
}
