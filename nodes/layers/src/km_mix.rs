//! Kubelka-Munk *mixing* layers: the new paint mixes into the paint already on the canvas
//! instead of lying over it (Tan et al. 2015, supplement "Kubelka-Munk Mixing Parameters",
//! thesis Appendix C).
//!
//! **Model** (App. C). In a homogeneous opaque mixture the absorption and scattering are the
//! concentration-weighted sums `K̄ = Σ cᵢKᵢ`, `S̄ = Σ cᵢSᵢ` (Duncan 1940), and the
//! reflectance obeys `K̄/S̄ = (1 − R)²/(2R)`, so `R = R∞(K̄, S̄) = S̄/(S̄ + K̄ + √(K̄² + 2K̄S̄))`
//! ([`reflectance_from_ks`]: `1 + q − √(q² + 2q)` without cancellation). Per pixel and
//! channel the state of the painting is `(K̄, S̄)`; a mixing layer pixel is the new paint's
//! `[ΔK_r, ΔK_g, ΔK_b, ΔS_r, ΔS_g, ΔS_b]` (all `≥ 0`), added to the state.
//!
//! **First frame** (App. C: "either `c K = 1` or `c S = 1`"). [`state_from_reflectance`]:
//! `S̄ = 1, K̄ = q(R)` where `q(R) ≤ 1` (`R ≥ 2 − √3`), else `K̄ = 1, S̄ = 1/q(R)`; so `R = 0`
//! gives `(1, 0)` and `R = 1` gives `(0, 1)` (one of the two must be zero there), and both
//! values stay in `[0, 1]`.
//!
//! **Smallest change** (App. C). For a new reflectance `R` the solutions lie on the line
//! `ΔK + K̄ = (ΔS + S̄)(1 − R)²/(2R)` of non-negative slope, so the minimiser of `ΔK + ΔS`
//! (and of each) is the non-negative intercept. With `d = S̄(1 − R)² − 2R K̄`:
//! `d > 0` (darker): `ΔS = 0, ΔK = d/(2R) = S̄(1 − R)²/(2R) − K̄`;
//! `d < 0` (brighter): `ΔK = 0, ΔS = −d/(1 − R)² = K̄·2R/(1 − R)² − S̄`; `d = 0`: no change.
//! Computing the sign from `d` handles `R = 0` and `R = 1` exactly: `R = 0` is reached
//! (with no change) only when `S̄ = 0`, `R = 1` only when `K̄ = 0`; otherwise there is no
//! solution ("a 100 % reflective pixel can never become 0 % reflective"). There
//! ([`MixStep::Clamped`]) the target is moved to the nearest reachable reflectance in
//! `[ε, 1 − ε]`, `ε = KmMixParams::reflectance_floor`, and the pixel is counted. Very small
//! or large `R` need very large `ΔK`/`ΔS`: "this additive mixing model can only approximate
//! completely opaque paint ... via a very large c".
//!
//! **Precision.** Layers are stored as `f32`; [`KmMixState::push`] adds the *stored* (`f32`)
//! deltas to its `f64` state, so replaying the layers from the first frame's state
//! ([`crate::composite::composite_range`]) reproduces the decomposer's state bit for bit.

use rayon::prelude::*;

use crate::error::{check_param, Result};
use crate::image::{
    check_channels, check_unit, filled_raster, raster_from_vec, Raster, KM, RGB, ROWS_PER_CHUNK,
};
use crate::real::Real;

/// Values per mixing-layer pixel: `ΔK` (RGB) then `ΔS` (RGB).
pub const MIX_CHANNELS: usize = 6;

/// `(1 − R)²/(2R)`, the `K/S` of an opaque medium of reflectance `R` (`∞` at `R = 0`).
#[inline]
pub fn ks_ratio(r: f64) -> f64 {
    if r <= 0.0 {
        f64::INFINITY
    } else {
        (1.0 - r) * (1.0 - r) / (2.0 * r)
    }
}

/// Reflectance of an opaque mixture with absorption `k` and scattering `s` (not both 0):
/// `s/(s + k + √(k² + 2ks))`, i.e. `1 + q − √(q² + 2q)` at `q = k/s` without cancellation;
/// `0` when `s = 0`, `1` when `k = 0`.
#[inline]
pub fn reflectance_from_ks(k: f64, s: f64) -> f64 {
    if k <= 0.0 {
        return 1.0;
    }
    s / (s + k + (k * k + 2.0 * k * s).sqrt())
}

/// The first frame's `(K̄, S̄)` for reflectance `r` (module docs: `S̄ = 1` or `K̄ = 1`).
#[inline]
pub fn state_from_reflectance(r: f64) -> (f64, f64) {
    let r = r.clamp(0.0, 1.0);
    let q = ks_ratio(r);
    if q <= 1.0 {
        (q, 1.0)
    } else {
        (1.0, 1.0 / q)
    }
}

/// The outcome of one mixing step of one channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MixStep {
    /// The minimal non-negative `(ΔK, ΔS)` giving the target exactly.
    Exact(f64, f64),
    /// No solution (`R = 0` with `S̄ > 0`, `R = 1` with `K̄ > 0`, or a target outside
    /// `[ε, 1 − ε]`): the minimal change to the nearest reachable reflectance in `[ε, 1 − ε]`.
    Clamped(f64, f64),
}

impl MixStep {
    /// `(ΔK, ΔS)`.
    pub fn deltas(self) -> (f64, f64) {
        match self {
            MixStep::Exact(k, s) | MixStep::Clamped(k, s) => (k, s),
        }
    }
}

/// The intercept of App. C for state `(k, s)` and target `r` (module docs), without the
/// floor: `None` when there is no solution.
#[inline]
pub fn min_change(k: f64, s: f64, r: f64) -> Option<(f64, f64)> {
    let d = s * (1.0 - r) * (1.0 - r) - 2.0 * r * k;
    if d > 0.0 {
        // darker: more absorption (r = 0 leaves d = s > 0: no solution)
        (r > 0.0).then(|| (d / (2.0 * r), 0.0))
    } else if d < 0.0 {
        // brighter: more scattering (r = 1 leaves d = −2k < 0: no solution)
        (r < 1.0).then(|| (0.0, -d / ((1.0 - r) * (1.0 - r))))
    } else {
        Some((0.0, 0.0))
    }
}

/// One channel's mixing step with the reflectance floor `eps` (module docs).
#[inline]
pub fn mix_step(k: f64, s: f64, r: f64, eps: f64) -> MixStep {
    if (eps..=1.0 - eps).contains(&r) || (r < eps && s == 0.0) || (r > 1.0 - eps && k == 0.0) {
        if let Some((dk, ds)) = min_change(k, s, r) {
            return MixStep::Exact(dk, ds);
        }
    }
    let (dk, ds) = min_change(k, s, r.clamp(eps, 1.0 - eps)).unwrap_or((0.0, 0.0));
    MixStep::Clamped(dk, ds)
}

/// Parameters of the mixing decomposition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KmMixParams {
    /// `ε`: where a target reflectance has no exact solution (module docs) it is moved into
    /// `[ε, 1 − ε]`. Default `1e-6` (below any 16-bit level).
    pub reflectance_floor: f64,
}

impl Default for KmMixParams {
    fn default() -> Self {
        Self {
            reflectance_floor: 1e-6,
        }
    }
}

/// The running `(K̄, S̄)` of every pixel and channel of a mixing decomposition: created
/// from the first frame, then fed one frame after another.
#[derive(Debug, Clone, PartialEq)]
pub struct KmMixState {
    width: usize,
    height: usize,
    /// `[K̄_r, K̄_g, K̄_b, S̄_r, S̄_g, S̄_b]` per pixel.
    ks: Vec<f64>,
}

impl KmMixState {
    /// The state of the first frame (module docs); values must be finite, in `[0, 1]`.
    pub fn from_first_frame<T: Real>(first: &Raster<T>) -> Result<Self> {
        check_channels(first, "frame 0", RGB)?;
        check_unit(first, "frame 0")?;
        let mut ks = vec![0.0; first.pixels() * MIX_CHANNELS];
        state_rows(&first.data, &mut ks);
        Ok(KmMixState {
            width: first.width,
            height: first.height,
            ks,
        })
    }

    /// `[K̄_rgb, S̄_rgb]` per pixel.
    pub fn ks(&self) -> &[f64] {
        &self.ks
    }

    /// The reflectance image of the current state.
    pub fn reflectance<T: Real>(&self) -> Raster<T> {
        let mut d = vec![T::ZERO; self.width * self.height * 3];
        reflectance_rows(&self.ks, &mut d);
        raster_from_vec("mixing state", self.width, self.height, RGB, d)
            .expect("state has a valid size")
    }

    /// Decomposes the next frame: writes the minimal-change layer into `out` (rounded to
    /// `f32`), adds it to the state, and returns the number of channel samples that had
    /// no exact solution ([`MixStep::Clamped`]).
    pub fn push<T: Real>(
        &mut self,
        after: &Raster<T>,
        params: &KmMixParams,
        out: &mut Raster,
    ) -> Result<usize> {
        check_param("reflectance_floor", params.reflectance_floor, 0.0, 0.25)?;
        check_channels(after, "after", RGB)?;
        check_channels(out, "out", KM)?;
        check_unit(after, "after")?;
        let w = self.width;
        crate::image::check_size(
            "after",
            after.width,
            after.height,
            "frame 0",
            w,
            self.height,
        )?;
        crate::image::check_size("out", out.width, out.height, "frame 0", w, self.height)?;
        let eps = params.reflectance_floor;
        let chunk = ROWS_PER_CHUNK * w;
        let clamped: usize = self
            .ks
            .par_chunks_mut(chunk * MIX_CHANNELS)
            .zip(out.data.par_chunks_mut(chunk * MIX_CHANNELS))
            .zip(after.data.par_chunks(chunk * 3))
            .map(|((ks, o), a)| {
                let mut n = 0;
                for ((st, lo), px) in ks
                    .chunks_exact_mut(MIX_CHANNELS)
                    .zip(o.chunks_exact_mut(MIX_CHANNELS))
                    .zip(a.chunks_exact(3))
                {
                    for c in 0..3 {
                        let step = mix_step(st[c], st[3 + c], px[c].to_f64(), eps);
                        n += matches!(step, MixStep::Clamped(..)) as usize;
                        let (dk, ds) = step.deltas();
                        let (dk, ds) = (dk as f32, ds as f32);
                        lo[c] = dk;
                        lo[3 + c] = ds;
                        st[c] += dk as f64;
                        st[3 + c] += ds as f64;
                    }
                }
                n
            })
            .sum();
        Ok(clamped)
    }
}

/// `(K̄, S̄)` of a row of reflectances (`rgb.len() / 3` pixels) into `ks`.
pub(crate) fn state_rows<T: Real>(rgb: &[T], ks: &mut [f64]) {
    for (px, st) in rgb.chunks_exact(3).zip(ks.chunks_exact_mut(MIX_CHANNELS)) {
        for c in 0..3 {
            let (k, s) = state_from_reflectance(px[c].to_f64());
            st[c] = k;
            st[3 + c] = s;
        }
    }
}

/// Reflectances of a row of states into `rgb`.
pub(crate) fn reflectance_rows<T: Real>(ks: &[f64], rgb: &mut [T]) {
    for (px, st) in rgb.chunks_exact_mut(3).zip(ks.chunks_exact(MIX_CHANNELS)) {
        for c in 0..3 {
            px[c] = T::from_f64(reflectance_from_ks(st[c], st[3 + c]));
        }
    }
}

/// Adds one stored mixing pixel `[ΔK_rgb, ΔS_rgb]` to a state pixel.
#[inline]
pub(crate) fn add_pixel(state: &mut [f64], vals: &[f32]) {
    for (s, &v) in state.iter_mut().zip(vals) {
        *s += v as f64;
    }
}

/// Mixing decomposition of a whole video held in memory: the state of frame 0, then one
/// layer per frame. Returns the layers and the clamped-sample count (module docs).
pub fn km_mix_decompose<T: Real>(
    frames: &[Raster<T>],
    params: &KmMixParams,
) -> Result<(Vec<Raster>, usize)> {
    let Some(first) = frames.first() else {
        return Ok((Vec::new(), 0));
    };
    let mut st = KmMixState::from_first_frame(first)?;
    let mut layers = Vec::with_capacity(frames.len().saturating_sub(1));
    let mut clamped = 0;
    for (k, f) in frames.iter().enumerate().skip(1) {
        let mut l = filled_raster(f.width, f.height, &[0.0f32; KM])?;
        clamped += st
            .push(f, params, &mut l)
            .map_err(|e| crate::image::at_frame(e, k))?;
        layers.push(l);
    }
    Ok((layers, clamped))
}

/// The paint colour of a mixing pixel, per channel the reflectance of the new paint alone,
/// `R∞(ΔK, ΔS)` (`0` where the pixel is empty).
#[inline]
pub fn paint_colour(vals: &[f32]) -> [f32; 3] {
    let mut p = [0.0f32; 3];
    for c in 0..3 {
        let (k, s) = (vals[c] as f64, vals[3 + c] as f64);
        if k > 0.0 || s > 0.0 {
            p[c] = reflectance_from_ks(k, s) as f32;
        }
    }
    p
}

/// How much paint a mixing pixel adds, as a share in `[0, 1)`: `m/(1 + m)` with `m` the
/// largest per-channel `ΔK + ΔS`, relative to the first frame's unit amount (module docs).
#[inline]
pub fn amount_share(vals: &[f32]) -> f32 {
    let m = (0..3).map(|c| vals[c] + vals[3 + c]).fold(0.0f32, f32::max);
    if m > 0.0 {
        m / (1.0 + m)
    } else {
        0.0
    }
}
