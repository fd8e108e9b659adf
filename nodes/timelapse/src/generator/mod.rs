//! Synthetic time-lapse painting generator with known ground truth (the test generator
//! of the design; it mimics the videos of Tan et al. 2015 §6.1: strokes, an occluding
//! hand with its shadow, still stretches that become keyframes, colour drift, noise and
//! 8-bit or JPEG quantisation).
//!
//! Timeline: `hold_frames` still frames, then for each stroke `P` painting frames (the
//! brush tip moves along the stroke, the hand follows it, the stroke grows), and after
//! every `hold_every`-th stroke (and the last) `hold_frames` still frames without the
//! hand. `P = (frames − holds·hold_frames) / strokes`; the remainder lengthens the final
//! hold. Any frame can be generated on its own ([`Generator::frame`]), so long videos stream.

mod hand;
pub mod shapes;

use rand::Rng;
use rand_pcg::Pcg64;

use crate::error::{check_range, Result, TimelapseError};
use hand::HandPose;
use inkgraph_raster::Raster;
use shapes::{bezier, footprint, Footprint, P2};

/// How paint is laid down.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CompositeMode {
    /// Porter-Duff "over" with a paint colour and alpha.
    Over,
    /// Kubelka-Munk layering with per-channel reflectance R and transmittance T.
    KubelkaMunk,
}

/// Quantisation of the observed frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantization {
    /// Keep floats.
    None,
    /// Round to 8 bits per channel.
    Eight,
    /// 8 bits, then a JPEG round trip at this quality (1..=100).
    Jpeg(u8),
}

/// Paint of one stroke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Paint {
    /// Porter-Duff over: `out = a·c·color + (1 − a·c)·B` (c = coverage).
    Over {
        /// Paint colour.
        color: [f32; 3],
        /// Opacity.
        alpha: f32,
    },
    /// Kubelka-Munk: `KM(B) = R + T²B/(1 − R·B)`, `out = (1 − c)·B + c·KM(B)`.
    KubelkaMunk {
        /// Reflectance per channel.
        r: [f32; 3],
        /// Transmittance per channel.
        t: [f32; 3],
    },
}

impl Paint {
    /// Composites this paint with coverage `c` over background `b`.
    pub fn over(&self, b: [f32; 3], c: f32) -> [f32; 3] {
        let mut o = b;
        for k in 0..3 {
            o[k] = match *self {
                Paint::Over { color, alpha } => alpha * c * color[k] + (1.0 - alpha * c) * b[k],
                Paint::KubelkaMunk { r, t } => {
                    let km = r[k] + t[k] * t[k] * b[k] / (1.0 - r[k] * b[k]);
                    (1.0 - c) * b[k] + c * km
                }
            };
        }
        o
    }
}

/// One generated stroke.
#[derive(Debug, Clone, PartialEq)]
pub struct Stroke {
    /// Quadratic Bézier control points of the centre line (pixels).
    pub ctrl: [P2; 3],
    /// Brush radius (pixels).
    pub radius: f32,
    /// Paint.
    pub paint: Paint,
    /// First frame in which the stroke is being painted.
    pub start_frame: usize,
    /// Frame at which the stroke is complete.
    pub end_frame: usize,
    footprint: Footprint,
}

impl Stroke {
    /// Full-coverage mask of the stroke, `width*height` values in `[0,1]`.
    pub fn mask(&self, width: usize, height: usize) -> Vec<f32> {
        let mut m = vec![0.0; width * height];
        let [x0, y0, x1, _] = self.footprint.bbox;
        let bw = x1 - x0;
        for (k, &c) in self.footprint.coverage.iter().enumerate() {
            m[(y0 + k / bw) * width + x0 + k % bw] = c;
        }
        m
    }
}

/// Parameters of the generator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeneratorParams {
    /// Canvas width. Default value: 64.
    pub width: usize,
    /// Canvas height. Default value: 64.
    pub height: usize,
    /// Number of frames. Default value: 120.
    pub frames: usize,
    /// Number of strokes. Default value: 12.
    pub strokes: usize,
    /// Seed of all randomness. Default value: 1.
    pub seed: u64,
    /// Sensor noise σ per channel, `[0,1]` units. Default value: 0.002.
    pub noise_sigma: f32,
    /// Colour drift amplitude (gain ±drift, offset ±drift/2). Default value: 0.03.
    pub drift: f32,
    /// Whether the hand occluder and its shadow are drawn. Default value: true.
    pub occluder: bool,
    /// Quantisation. Default value: `Eight`.
    pub quantization: Quantization,
    /// Compositing mode. Default value: `Over`.
    pub mode: CompositeMode,
    /// Paper colour. Default value: (0.96, 0.95, 0.92).
    pub paper: [f32; 3],
    /// Still frames per hold. Default value: 6.
    pub hold_frames: usize,
    /// A hold follows every this many strokes. Default value: 3.
    pub hold_every: usize,
    /// Brush radius in pixels (each stroke scales it by 0.8..1.3). Default value: width/24.
    pub stroke_radius: f32,
    /// Vignetting strength of the illumination (0 = uniform). Default value: 0.
    pub vignette: f32,
}

impl Default for GeneratorParams {
    fn default() -> Self {
        GeneratorParams {
            width: 64,
            height: 64,
            frames: 120,
            strokes: 12,
            seed: 1,
            noise_sigma: 0.002,
            drift: 0.03,
            occluder: true,
            quantization: Quantization::Eight,
            mode: CompositeMode::Over,
            paper: [0.96, 0.95, 0.92],
            hold_frames: 6,
            hold_every: 3,
            stroke_radius: 64.0 / 24.0,
            vignette: 0.0,
        }
    }
}

/// Ground truth of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruth {
    /// The painting without hand, shadow, drift, noise or quantisation (albedo × illumination).
    pub clean: Raster,
    /// Occluder (hand, arm, brush) mask, row-major.
    pub occluder: Vec<bool>,
    /// Shadow darkening strength per pixel (`0` = none).
    pub shadow: Vec<f32>,
}

#[derive(Debug, Clone, Copy)]
enum Phase {
    Hold,
    Paint { stroke: usize, progress: f32 },
}

/// The generator: strokes and schedule are fixed at construction; frames are rendered on demand.
#[derive(Debug, Clone)]
pub struct Generator {
    params: GeneratorParams,
    strokes: Vec<Stroke>,
    phases: Vec<(usize, Phase)>, // (completed strokes, phase) per frame
    drift_phase: [[f32; 2]; 3],
}

fn normal_pair<R: Rng>(rng: &mut R) -> (f32, f32) {
    let u1: f64 = rng.gen::<f64>().max(1e-300);
    let u2: f64 = rng.gen();
    let r = (-2.0 * u1.ln()).sqrt();
    let a = std::f64::consts::TAU * u2;
    ((r * a.cos()) as f32, (r * a.sin()) as f32)
}

impl Generator {
    /// Validates the parameters, draws the strokes and builds the schedule.
    pub fn new(params: GeneratorParams) -> Result<Self> {
        let p = params;
        check_range("width", p.width as f64, 8.0, 16384.0, "8..=16384")?;
        check_range("height", p.height as f64, 8.0, 16384.0, "8..=16384")?;
        check_range("strokes", p.strokes as f64, 1.0, 1e6, ">= 1")?;
        check_range("hold_every", p.hold_every as f64, 1.0, 1e6, ">= 1")?;
        check_range("hold_frames", p.hold_frames as f64, 2.0, 1e6, ">= 2")?;
        check_range("noise_sigma", p.noise_sigma as f64, 0.0, 0.5, "[0, 0.5]")?;
        check_range("drift", p.drift as f64, 0.0, 0.5, "[0, 0.5]")?;
        check_range(
            "stroke_radius",
            p.stroke_radius as f64,
            0.5,
            1e4,
            "[0.5, 1e4] pixels",
        )?;
        check_range("vignette", p.vignette as f64, 0.0, 0.9, "[0, 0.9]")?;
        for c in p.paper {
            check_range("paper", c as f64, 0.0, 1.0, "[0, 1] per channel")?;
        }
        if let Quantization::Jpeg(q) = p.quantization {
            check_range("jpeg_quality", q as f64, 1.0, 100.0, "1..=100")?;
        }
        let holds = 1 + p.strokes.div_ceil(p.hold_every);
        let paint_frames = p.frames.saturating_sub(holds * p.hold_frames);
        let per = paint_frames / p.strokes;
        if per < 2 {
            return Err(TimelapseError::ParamOutOfRange {
                param: "frames",
                value: p.frames as f64,
                range:
                    "too few frames: need >= (1 + ceil(strokes/hold_every))*hold_frames + 2*strokes",
            });
        }
        let mut rng = Pcg64::new(
            0xcafe_f00d_d15e_a5e5 ^ p.seed as u128,
            0xa02b_dbf7_bb3c_0a7a,
        );
        let (w, h) = (p.width as f32, p.height as f32);
        let mut phases = Vec::with_capacity(p.frames);
        let mut strokes = Vec::with_capacity(p.strokes);
        for _ in 0..p.hold_frames {
            phases.push((0, Phase::Hold));
        }
        for s in 0..p.strokes {
            let start = phases.len();
            for j in 0..per {
                phases.push((
                    s,
                    Phase::Paint {
                        stroke: s,
                        progress: (j + 1) as f32 / per as f32,
                    },
                ));
            }
            let end = phases.len() - 1;
            if (s + 1) % p.hold_every == 0 || s + 1 == p.strokes {
                for _ in 0..p.hold_frames {
                    phases.push((s + 1, Phase::Hold));
                }
            }
            // geometry
            let len = rng.gen_range(0.3..0.6) * w.min(h);
            let ang: f32 = rng.gen_range(0.0..std::f32::consts::TAU);
            let (dx, dy) = (ang.cos() * len, ang.sin() * len);
            let m = 0.12 * w.min(h);
            let x0 =
                rng.gen_range(m.max(-dx + m)..(w - m).min(w - m - dx).max(m.max(-dx + m) + 1.0));
            let y0 =
                rng.gen_range(m.max(-dy + m)..(h - m).min(h - m - dy).max(m.max(-dy + m) + 1.0));
            let bend = rng.gen_range(-0.25..0.25) * len;
            let ctrl = [
                [x0, y0],
                [
                    x0 + 0.5 * dx - bend * ang.sin(),
                    y0 + 0.5 * dy + bend * ang.cos(),
                ],
                [x0 + dx, y0 + dy],
            ];
            let radius = p.stroke_radius * rng.gen_range(0.8..1.3);
            let paint = match p.mode {
                CompositeMode::Over => {
                    let mut color = [
                        rng.gen_range(0.05..0.95),
                        rng.gen_range(0.05..0.95),
                        rng.gen_range(0.05..0.95),
                    ];
                    let k = rng.gen_range(0..3);
                    color[k] *= 0.3; // keep some contrast with the paper
                    Paint::Over {
                        color,
                        alpha: rng.gen_range(0.6..1.0),
                    }
                }
                CompositeMode::KubelkaMunk => {
                    let mut r = [0.0; 3];
                    let mut t = [0.0; 3];
                    for k in 0..3 {
                        r[k] = rng.gen_range(0.03..0.5);
                        t[k] = rng.gen_range(0.05..(0.95 - r[k]));
                    }
                    Paint::KubelkaMunk { r, t }
                }
            };
            let footprint = footprint(&ctrl, radius, p.width, p.height);
            strokes.push(Stroke {
                ctrl,
                radius,
                paint,
                start_frame: start,
                end_frame: end,
                footprint,
            });
        }
        while phases.len() < p.frames {
            phases.push((p.strokes, Phase::Hold));
        }
        let mut drift_phase = [[0.0; 2]; 3];
        for d in &mut drift_phase {
            *d = [
                rng.gen_range(0.0..std::f32::consts::TAU),
                rng.gen_range(0.0..std::f32::consts::TAU),
            ];
        }
        Ok(Generator {
            params,
            strokes,
            phases,
            drift_phase,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &GeneratorParams {
        &self.params
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.phases.len()
    }

    /// The strokes, in painting order.
    pub fn strokes(&self) -> &[Stroke] {
        &self.strokes
    }

    /// The still runs `(start, end)` (inclusive): the holds, where nothing but noise and drift changes.
    pub fn still_runs(&self) -> Vec<(usize, usize)> {
        let mut runs = Vec::new();
        let mut start = None;
        for (t, (_, ph)) in self.phases.iter().enumerate() {
            match (ph, start) {
                (Phase::Hold, None) => start = Some(t),
                (Phase::Paint { .. }, Some(s)) => {
                    runs.push((s, t - 1));
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(s) = start {
            runs.push((s, self.phases.len() - 1));
        }
        runs
    }

    /// Global colour gain/offset at frame `t` (identity at frame 0).
    pub fn drift(&self, t: usize) -> ([f32; 3], [f32; 3]) {
        let n = self.frames().max(1) as f32;
        let a = self.params.drift;
        let mut g = [1.0; 3];
        let mut o = [0.0; 3];
        for c in 0..3 {
            let [pg, po] = self.drift_phase[c];
            let wg = std::f32::consts::TAU * (0.6 + 0.2 * c as f32) / n;
            let wo = std::f32::consts::TAU * (0.45 + 0.25 * c as f32) / n;
            g[c] = 1.0 + a * ((wg * t as f32 + pg).sin() - pg.sin());
            o[c] = 0.5 * a * ((wo * t as f32 + po).sin() - po.sin());
        }
        (g, o)
    }

    fn illumination(&self, x: usize, y: usize) -> f32 {
        if self.params.vignette == 0.0 {
            return 1.0;
        }
        let (w, h) = (self.params.width as f32, self.params.height as f32);
        let dx = (x as f32 + 0.5 - 0.5 * w) / (0.5 * w);
        let dy = (y as f32 + 0.5 - 0.5 * h) / (0.5 * h);
        1.0 - self.params.vignette * 0.5 * (dx * dx + dy * dy)
    }

    /// Clean albedo of frame `t` (paint on paper, no illumination).
    pub fn albedo_frame(&self, t: usize) -> Result<Raster> {
        let (done, phase) = *self.phases.get(t).ok_or(TimelapseError::FrameOutOfRange {
            frame: t,
            frames: self.frames(),
        })?;
        let (w, h) = (self.params.width, self.params.height);
        let mut f = Raster::filled(w, h, &self.params.paper);
        let mut paint = |s: &Stroke, upto: f32| {
            let [x0, y0, x1, _] = s.footprint.bbox;
            let bw = x1 - x0;
            for (k, (&c, &u)) in s
                .footprint
                .coverage
                .iter()
                .zip(&s.footprint.reach)
                .enumerate()
            {
                if c > 0.0 && u <= upto {
                    let p = (y0 + k / bw) * w + x0 + k % bw;
                    let o = s.paint.over(f.px::<3>(p), c);
                    f.data[3 * p..3 * p + 3].copy_from_slice(&o);
                }
            }
        };
        for s in &self.strokes[..done] {
            paint(s, 1.0);
        }
        if let Phase::Paint { stroke, progress } = phase {
            paint(&self.strokes[stroke], progress);
        }
        Ok(f)
    }

    /// Clean ground truth of frame `t` (albedo × illumination; no hand, drift, noise).
    pub fn clean_frame(&self, t: usize) -> Result<Raster> {
        let mut f = self.albedo_frame(t)?;
        if self.params.vignette > 0.0 {
            let w = self.params.width;
            for p in 0..f.pixels() {
                let l = self.illumination(p % w, p / w);
                for c in 0..3 {
                    f.data[3 * p + c] *= l;
                }
            }
        }
        Ok(f)
    }

    /// Brush tip at frame `t`, when the hand is in view.
    pub fn hand_tip(&self, t: usize) -> Option<P2> {
        match self.phases.get(t)?.1 {
            Phase::Paint { stroke, progress } if self.params.occluder => {
                Some(bezier(&self.strokes[stroke].ctrl, progress))
            }
            _ => None,
        }
    }

    /// Observed frame `t` and its ground truth.
    pub fn frame(&self, t: usize) -> Result<(Raster, GroundTruth)> {
        let clean = self.clean_frame(t)?;
        let (w, h) = (self.params.width, self.params.height);
        let mut obs = clean.clone();
        let mut occluder = vec![false; w * h];
        let mut shadow = vec![0.0f32; w * h];
        if let Some(tip) = self.hand_tip(t) {
            let pose = HandPose {
                tip,
                scale: w as f32 / 64.0,
                size: [w, h],
            };
            for y in 0..h {
                for x in 0..w {
                    let p = y * w + x;
                    let q = [x as f32 + 0.5, y as f32 + 0.5];
                    if let Some(skin) = pose.occluder(q) {
                        let l = self.illumination(x, y);
                        occluder[p] = true;
                        for c in 0..3 {
                            obs.data[3 * p + c] = skin[c] * l;
                        }
                    } else {
                        let s = pose.shadow(q);
                        shadow[p] = s;
                        for c in 0..3 {
                            obs.data[3 * p + c] *= 1.0 - s;
                        }
                    }
                }
            }
        }
        let (g, o) = self.drift(t);
        let mut rng = Pcg64::new(
            0x5eed_0000_0000_0001 ^ ((self.params.seed as u128) << 64),
            2 * t as u128 + 1,
        );
        let sigma = self.params.noise_sigma;
        let mut i = 0;
        while i < obs.data.len() {
            let (n0, n1) = normal_pair(&mut rng);
            for (k, n) in [n0, n1].into_iter().enumerate() {
                if let Some(v) = obs.data.get_mut(i + k) {
                    let c = (i + k) % 3;
                    *v = (g[c] * *v + o[c] + sigma * n).clamp(0.0, 1.0);
                }
            }
            i += 2;
        }
        match self.params.quantization {
            Quantization::None => {}
            Quantization::Eight => {
                for v in &mut obs.data {
                    *v = (*v * 255.0).round() / 255.0;
                }
            }
            Quantization::Jpeg(q) => obs = jpeg_round_trip(&obs, q, t)?,
        }
        Ok((
            obs,
            GroundTruth {
                clean,
                occluder,
                shadow,
            },
        ))
    }
}

fn jpeg_round_trip(f: &Raster, quality: u8, t: usize) -> Result<Raster> {
    use image::codecs::jpeg::JpegEncoder;
    let bytes: Vec<u8> = f
        .data
        .iter()
        .map(|&v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect();
    let mut buf = Vec::new();
    JpegEncoder::new_with_quality(&mut buf, quality)
        .encode(
            &bytes,
            f.width as u32,
            f.height as u32,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| TimelapseError::Jpeg {
            frame: t,
            message: e.to_string(),
        })?;
    let img = image::load_from_memory_with_format(&buf, image::ImageFormat::Jpeg)
        .map_err(|e| TimelapseError::Jpeg {
            frame: t,
            message: e.to_string(),
        })?
        .to_rgb8();
    Ok(Raster {
        channels: 3,
        width: f.width,
        height: f.height,
        data: img.as_raw().iter().map(|&b| b as f32 / 255.0).collect(),
    })
}
