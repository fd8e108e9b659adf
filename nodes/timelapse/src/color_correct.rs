//! Per-channel linear colour correction (Tan et al. 2015, §6.1 "colour correction").
//!
//! For a reference frame `R` and a current frame `C`, the pixels are ranked by change
//! magnitude `‖C(p) − R(p)‖²` (RGB); the pixels of rank `N/8 .. N/4` (between the first
//! and second octile: unchanged enough to be canvas, changed enough not to be clipped
//! flat areas) give, per channel `c`, the least-squares gain and offset
//! `min Σ (g_c·C_c(p) + o_c − R_c(p))²`. The corrected frame is `clamp(g_c·C_c + o_c, 0, 1)`.

use rayon::prelude::*;

use crate::error::{check_range, Result, TimelapseError};
use crate::frame::{check_frame_size, validate_frame};
use inkgraph_raster::Raster;

/// Ridge scale τ (colour units) of the gain fit: spreads of selected values well above
/// τ = 0.02 give (nearly) the plain least-squares gain; spreads below it pull the gain
/// to 1, so the noise of a blank canvas cannot tilt the gain applied to dark paint.
pub const GAIN_RIDGE_TAU: f64 = 0.02;

/// Gain and offset per channel: corrected = `gain[c]*value + offset[c]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelGains {
    /// Multiplicative gain per channel (R, G, B).
    pub gain: [f64; 3],
    /// Additive offset per channel (R, G, B), in `[0,1]` colour units.
    pub offset: [f64; 3],
}

impl ChannelGains {
    /// The identity correction.
    pub const IDENTITY: ChannelGains = ChannelGains {
        gain: [1.0; 3],
        offset: [0.0; 3],
    };
}

/// Fits the per-channel gain/offset mapping `current` onto `reference` (least squares
/// over the 1st..2nd octile of change magnitudes; Tan et al. 2015 §6.1).
///
/// Ties in change magnitude are broken by pixel index, so the selected set (and the
/// result) is deterministic. The gain is regularised towards 1 with weight `N·τ²`
/// ([`GAIN_RIDGE_TAU`]; our addition: on a blank canvas the plain fit would regress on
/// noise only and crush the contrast).
pub fn fit_channel_gains(reference: &Raster, current: &Raster) -> Result<ChannelGains> {
    fit_channel_gains_ridge(reference, current, GAIN_RIDGE_TAU)
}

/// [`fit_channel_gains`] with an explicit ridge scale `tau` (`0` = the plain least
/// squares of the paper).
pub fn fit_channel_gains_ridge(
    reference: &Raster,
    current: &Raster,
    tau: f64,
) -> Result<ChannelGains> {
    check_range("gain_ridge_tau", tau, 0.0, 1.0, "[0, 1]")?;
    validate_frame(reference, 0)?;
    validate_frame(current, 1)?;
    check_frame_size(current, 1, reference.width, reference.height)?;
    let n = reference.pixels();
    let lo = n / 8;
    let hi = (n / 4).max(lo + 1).min(n);
    let keys: Vec<u32> = (0..n)
        .into_par_iter()
        .map(|p| {
            let mut d = 0.0f32;
            for c in 0..3 {
                let e = current.data[3 * p + c] - reference.data[3 * p + c];
                d += e * e;
            }
            order_key(d)
        })
        .collect();
    let sel = octile_band(&keys, lo, hi);
    let mut gains = ChannelGains::IDENTITY;
    for c in 0..3 {
        let (mut s1, mut sx, mut sy, mut sxx, mut sxy) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
        for &p in &sel {
            let x = current.data[3 * p as usize + c] as f64;
            let y = reference.data[3 * p as usize + c] as f64;
            s1 += 1.0;
            sx += x;
            sy += y;
            sxx += x * x;
            sxy += x * y;
        }
        // Centred sums; the gain is ridge-regularised towards 1 with weight N·τ², so a
        // (nearly) uniform canvas, whose spread is only noise, keeps gain ≈ 1 instead of
        // the attenuated noise-only slope.
        let sxx_c = sxx - sx * sx / s1;
        let sxy_c = sxy - sx * sy / s1;
        let ridge = s1 * tau * tau;
        gains.gain[c] = if sxx_c + ridge > 1e-15 * s1 {
            (sxy_c + ridge) / (sxx_c + ridge)
        } else {
            1.0
        };
        gains.offset[c] = (sy - gains.gain[c] * sx) / s1;
    }
    Ok(gains)
}

/// `u32` key whose unsigned order is `f32::total_cmp` order.
#[inline]
fn order_key(d: f32) -> u32 {
    let b = d.to_bits();
    if b >> 31 == 1 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// The pixels of ranks `lo..hi` (`lo < hi ≤ n`) in the order (key, pixel index), in
/// increasing pixel index: a two-level radix select (16 + 16 bits) of the two band
/// limits, then one scan. O(n), no sort; the same set as sorting `(key, index)` pairs.
pub(crate) fn octile_band(keys: &[u32], lo: usize, hi: usize) -> Vec<u32> {
    let n = keys.len();
    debug_assert!(lo < hi && hi <= n);
    let mut top = vec![0u32; 1 << 16];
    for &k in keys {
        top[(k >> 16) as usize] += 1;
    }
    let start = rank_element(keys, &top, lo);
    let end = (hi < n).then(|| rank_element(keys, &top, hi));
    let mut sel = Vec::with_capacity(hi - lo);
    for (p, &k) in keys.iter().enumerate() {
        let e = (k, p);
        if e >= start && end.is_none_or(|end| e < end) {
            sel.push(p as u32);
        }
    }
    debug_assert_eq!(sel.len(), hi - lo);
    sel
}

/// The element `(key, index)` of rank `r < n` in the order (key, index); `top` is the
/// histogram of the keys' upper 16 bits.
fn rank_element(keys: &[u32], top: &[u32], r: usize) -> (u32, usize) {
    let mut below = 0usize;
    let mut hi16 = 0usize;
    while below + top[hi16] as usize <= r {
        below += top[hi16] as usize;
        hi16 += 1;
    }
    let mut low = vec![0u32; 1 << 16];
    for &k in keys {
        if (k >> 16) as usize == hi16 {
            low[(k & 0xffff) as usize] += 1;
        }
    }
    let mut lo16 = 0usize;
    while below + low[lo16] as usize <= r {
        below += low[lo16] as usize;
        lo16 += 1;
    }
    let key = ((hi16 as u32) << 16) | lo16 as u32;
    // among the keys equal to `key`, the (r − below)-th by index
    let mut skip = r - below;
    for (p, &k) in keys.iter().enumerate() {
        if k == key {
            if skip == 0 {
                return (key, p);
            }
            skip -= 1;
        }
    }
    unreachable!("rank {r} is inside the histogram")
}

/// Applies a gain/offset correction: `clamp(g·v + o, 0, 1)` per channel.
pub fn apply_channel_gains(frame: &Raster, gains: &ChannelGains) -> Raster {
    let mut out = frame.clone();
    out.data.par_chunks_mut(3 * 4096).for_each(|chunk| {
        for px in chunk.chunks_exact_mut(3) {
            gains.apply(px);
        }
    });
    out
}

impl ChannelGains {
    /// Corrects one RGB pixel in place: `clamp(g·v + o, 0, 1)` per channel (the one
    /// operation every application of a correction uses, so they give the same bits).
    #[inline]
    pub fn apply(&self, px: &mut [f32]) {
        for c in 0..3 {
            px[c] = (self.gain[c] * px[c] as f64 + self.offset[c]).clamp(0.0, 1.0) as f32;
        }
    }
}

/// Streaming stage 1 (Tan et al. 2015 §6.1): corrects each frame against the previous
/// *corrected* frame, so the whole video is brought to the colours of frame 0.
/// Holds one frame.
#[derive(Debug)]
pub struct AdjacentColorCorrector {
    prev: Option<Raster>,
    index: usize,
    tau: f64,
}

impl Default for AdjacentColorCorrector {
    fn default() -> Self {
        AdjacentColorCorrector {
            prev: None,
            index: 0,
            tau: GAIN_RIDGE_TAU,
        }
    }
}

impl AdjacentColorCorrector {
    /// A corrector that has seen no frame yet (ridge [`GAIN_RIDGE_TAU`]).
    pub fn new() -> Self {
        Self::default()
    }

    /// A corrector with ridge scale `tau` (`0` = plain least squares).
    pub fn with_ridge(tau: f64) -> Result<Self> {
        check_range("gain_ridge_tau", tau, 0.0, 1.0, "[0, 1]")?;
        Ok(AdjacentColorCorrector {
            tau,
            ..Self::default()
        })
    }

    /// Feeds the next frame; returns it corrected (frame 0 passes unchanged).
    pub fn push(&mut self, frame: &Raster) -> Result<Raster> {
        validate_frame(frame, self.index)?;
        let out = match &self.prev {
            None => frame.clone(),
            Some(prev) => {
                check_frame_size(frame, self.index, prev.width, prev.height)?;
                let g = fit_channel_gains_ridge(prev, frame, self.tau)
                    .map_err(|e| reindex(e, self.index))?;
                apply_channel_gains(frame, &g)
            }
        };
        self.prev = Some(out.clone());
        self.index += 1;
        Ok(out)
    }
}

/// Streaming stage 3 (Tan et al. 2015 §6.1): corrects each frame against the most
/// recent keyframe (set with [`KeyframeColorCorrector::set_keyframe`]; see
/// [`crate::keyframes::KeyframeSchedule::latest_keyframe`]). Holds one keyframe.
///
/// The keyframes are chained, so the correction *accumulates*: the first keyframe is
/// taken as given (it is in the colours of frame 0 after stage 1), and every later
/// keyframe is itself first corrected against the previous (corrected) keyframe before
/// it becomes the reference. Slow drift, invisible between adjacent frames (where it is
/// far below the noise, so the octile pixels of an adjacent fit are exactly those whose
/// noise cancelled it), is large between keyframes and is removed there; every frame
/// is then brought to the colours of frame 0. Keyframes must be set in video order.
#[derive(Debug)]
pub struct KeyframeColorCorrector {
    keyframe: Option<Raster>,
    index: usize,
    tau: f64,
}

impl Default for KeyframeColorCorrector {
    fn default() -> Self {
        KeyframeColorCorrector {
            keyframe: None,
            index: 0,
            tau: GAIN_RIDGE_TAU,
        }
    }
}

impl KeyframeColorCorrector {
    /// A corrector without keyframe (ridge [`GAIN_RIDGE_TAU`]).
    pub fn new() -> Self {
        Self::default()
    }

    /// A corrector with ridge scale `tau` (`0` = plain least squares), used for the
    /// keyframe chain and for every frame.
    pub fn with_ridge(tau: f64) -> Result<Self> {
        check_range("gain_ridge_tau", tau, 0.0, 1.0, "[0, 1]")?;
        Ok(KeyframeColorCorrector {
            tau,
            ..Self::default()
        })
    }

    /// Sets the next reference keyframe (in video order) for the following frames. It is
    /// corrected against the previous keyframe first (the chain above); a keyframe that
    /// cannot be fitted (size mismatch, non-finite values) is kept as given, and the
    /// error is reported by the next [`KeyframeColorCorrector::push`].
    pub fn set_keyframe(&mut self, keyframe: Raster) {
        let chained = match &self.keyframe {
            Some(prev)
                if check_frame_size(&keyframe, self.index, prev.width, prev.height).is_ok() =>
            {
                match fit_channel_gains_ridge(prev, &keyframe, self.tau) {
                    Ok(g) => apply_channel_gains(&keyframe, &g),
                    Err(_) => keyframe,
                }
            }
            _ => keyframe,
        };
        self.keyframe = Some(chained);
    }

    /// The current reference keyframe, corrected to the colours of the first one.
    pub fn keyframe(&self) -> Option<&Raster> {
        self.keyframe.as_ref()
    }

    /// Feeds the next frame; returns it corrected against the current keyframe.
    pub fn push(&mut self, frame: &Raster) -> Result<Raster> {
        let key = self
            .keyframe
            .as_ref()
            .ok_or_else(|| TimelapseError::Inconsistent {
                what: format!(
                    "frame {}: keyframe colour correction has no keyframe set",
                    self.index
                ),
            })?;
        let g = keyframe_gains(key, frame, self.index, self.tau)?;
        self.index += 1;
        Ok(apply_channel_gains(frame, &g))
    }
}

/// The stage-3 correction of frame `index` against its (chained) reference keyframe
/// `key` with ridge scale `tau`: what [`KeyframeColorCorrector::push`] applies. Stateless,
/// so the frames of a video can be fitted in parallel once the keyframe chain is known.
pub fn keyframe_gains(
    key: &Raster,
    frame: &Raster,
    index: usize,
    tau: f64,
) -> Result<ChannelGains> {
    validate_frame(frame, index)?;
    check_frame_size(frame, index, key.width, key.height)?;
    fit_channel_gains_ridge(key, frame, tau).map_err(|e| reindex(e, index))
}

/// The keyframe chain of stage 3 over a whole list: keyframe 0 as given, keyframe `k`
/// corrected against corrected keyframe `k−1` with ridge scale `tau` (see
/// [`KeyframeColorCorrector`]). These are the keyframe images the later stages (masks,
/// interpolation) should use.
pub fn chain_keyframes(keyframes: &[Raster], tau: f64) -> Result<Vec<Raster>> {
    let mut out: Vec<Raster> = Vec::with_capacity(keyframes.len());
    for (k, f) in keyframes.iter().enumerate() {
        validate_frame(f, k)?;
        let c = match out.last() {
            None => f.clone(),
            Some(prev) => {
                check_frame_size(f, k, prev.width, prev.height)?;
                let g = fit_channel_gains_ridge(prev, f, tau).map_err(|e| reindex(e, k))?;
                apply_channel_gains(f, &g)
            }
        };
        out.push(c);
    }
    Ok(out)
}

fn reindex(e: TimelapseError, index: usize) -> TimelapseError {
    match e {
        TimelapseError::NonFinite { pixel, .. } => TimelapseError::NonFinite {
            frame: index,
            pixel,
        },
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Naive reference: sort every (change, index) pair, take ranks lo..hi, sort by index.
    fn band_by_sorting(d: &[f32], lo: usize, hi: usize) -> Vec<u32> {
        let mut keyed: Vec<(f32, u32)> =
            d.iter().enumerate().map(|(p, &v)| (v, p as u32)).collect();
        keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut sel: Vec<u32> = keyed[lo..hi].iter().map(|k| k.1).collect();
        sel.sort_unstable();
        sel
    }

    proptest! {
        /// The radix band equals the sorted band, with heavy ties (8-bit-like values),
        /// signed zeros, infinities and any band limits.
        #[test]
        fn radix_band_matches_sorting(
            raw in prop::collection::vec((0u16..700, 0u8..4), 1..600),
            a in 0.0f64..1.0,
            b in 0.0f64..1.0,
        ) {
            let d: Vec<f32> = raw
                .iter()
                .map(|&(v, kind)| match kind {
                    0 => (v % 7) as f32 / 255.0, // many ties
                    1 => v as f32 * 1e-3,
                    2 if v % 50 == 0 => f32::INFINITY,
                    2 if v % 50 == 1 => -0.0,
                    _ => (v as f32).powi(3),
                })
                .collect();
            let n = d.len();
            let lo = ((a * n as f64) as usize).min(n - 1);
            let hi = (lo + 1 + (b * (n - lo) as f64) as usize).min(n);
            let keys: Vec<u32> = d.iter().map(|&v| order_key(v)).collect();
            prop_assert_eq!(octile_band(&keys, lo, hi), band_by_sorting(&d, lo, hi));
        }
    }

    #[test]
    fn order_key_follows_total_cmp() {
        let v = [
            f32::NEG_INFINITY,
            -2.0,
            -0.0,
            0.0,
            1e-40,
            0.5,
            3.0,
            f32::INFINITY,
        ];
        for w in v.windows(2) {
            assert!(order_key(w[0]) < order_key(w[1]), "{} {}", w[0], w[1]);
        }
    }
}
