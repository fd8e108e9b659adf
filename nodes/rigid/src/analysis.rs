//! Analysis of the style pairs (thesis ch. 5 §5.1, §6): every drawn exemplar frame is
//! registered onto its proxy frame with one quadratic deformation D (Sýkora et al. 2009
//! push loop, Müller et al. 2005 quadratic model), and its residual f^r = D⁻¹(f^e) is
//! the exemplar rectified by D. Each frame is its own work item.

use inkgraph_raster::{Filter, Raster};
use inkgraph_register::quadratic::{self, Quadratic, QuadraticParams};

use crate::error::RigidError;
use crate::render;
use crate::trajectory::Trajectory;

/// One drawn exemplar: the drawing of `body` at `frame` of source simulation `source`
/// (one channel, dark ink on white, at the resolution of the output).
#[derive(Debug, Clone, PartialEq)]
pub struct Drawn {
    pub source: usize,
    pub frame: usize,
    pub body: usize,
    pub image: Raster,
    /// The textured version synthesis copies from (§6 Texturing), if any.
    pub textured: Option<Raster>,
}

/// A registered exemplar: D in pixels (proxy → drawing) and in the body's normalized
/// frame `u = (p − c)/s` (what synthesis blends).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Analysed {
    pub source: usize,
    pub frame: usize,
    pub body: usize,
    pub d_pix: Quadratic,
    pub d: Quadratic,
}

/// The proxy frame of one body (its outline alone) and its mask (the filled outline
/// dilated by 4 px of the output and by `pad` of the body's size).
pub fn body_proxy(t: &Trajectory, frame: usize, body: usize, size: [usize; 2]) -> (Raster, Raster) {
    let outline = render::body_outline(t, frame, body, size);
    let k = render::scale(t, size);
    let img = render::ink(
        size[0],
        size[1],
        &[render::closed(&outline)],
        2.0 * k.max(0.5),
    );
    let pad = 4.0 + 0.35 * t.scene.bodies[body].scale() * k;
    (img, render::fill(size[0], size[1], &outline, pad))
}

/// Checks that an exemplar names a frame and body the simulation has and has the output
/// size; `entry` names it in errors.
pub fn check(t: &Trajectory, d: &Drawn, size: [usize; 2], entry: &str) -> Result<(), RigidError> {
    let bad = |m: String| RigidError::Exemplar {
        entry: entry.into(),
        message: m,
    };
    if d.frame >= t.frames() {
        return Err(bad(format!(
            "frame {} is past the simulation's {} frames",
            d.frame,
            t.frames()
        )));
    }
    if d.body >= t.bodies() {
        return Err(bad(format!(
            "body {} is not among the simulation's {} bodies",
            d.body,
            t.bodies()
        )));
    }
    if (d.image.width, d.image.height) != (size[0], size[1]) {
        return Err(bad(format!(
            "the drawing is {}×{}, the proxy frames are {}×{}",
            d.image.width, d.image.height, size[0], size[1]
        )));
    }
    Ok(())
}

/// How an exemplar is registered onto its proxy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Silhouette moments (affine start), then iterated closest points between the proxy
    /// outline and the drawing's ink, refitting D with a ridge to the identity
    /// ([`fit_outline`]). The default.
    Outline,
    /// The kernel's push loop (`inkgraph_register::quadratic::register`, block matching
    /// plus the quadratic fit), its proxy centroid pinned to the drawing's silhouette
    /// centroid. On a circle's clean proxy it drifts along the modes the outline cannot
    /// see (measured 4–7 px of normal error on the ball database, against ≤ 0.4 px for
    /// `Outline`).
    Push,
}

/// Parameters of [`analyse`].
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisParams {
    /// Default value: [`Method::Outline`].
    pub method: Method,
    /// The push loop's parameters (for [`Method::Push`]); default: the kernel's with the
    /// centroid pin weighing 2 pushed points.
    pub push: QuadraticParams,
}

impl Default for AnalysisParams {
    fn default() -> Self {
        AnalysisParams {
            method: Method::Outline,
            push: QuadraticParams {
                pin_weight: 2.0,
                ..QuadraticParams::default()
            },
        }
    }
}

/// Centroid of the drawing's silhouette (None if it has none).
fn silhouette_centroid(img: &Raster) -> Option<[f64; 2]> {
    let s = crate::metrics::silhouette(img);
    let (mut n, mut c) = (0.0, [0.0; 2]);
    for (i, _) in s.iter().enumerate().filter(|x| *x.1) {
        c[0] += (i % img.width) as f64;
        c[1] += (i / img.width) as f64;
        n += 1.0;
    }
    (n > 0.0).then(|| [c[0] / n, c[1] / n])
}

/// Registers one exemplar onto its proxy (§5.1): D in pixels and in the normalized
/// frame.
pub fn analyse(t: &Trajectory, d: &Drawn, params: &AnalysisParams) -> Result<Analysed, RigidError> {
    let size = [d.image.width, d.image.height];
    let (proxy, mask) = body_proxy(t, d.frame, d.body, size);
    let grey = grey(&d.image);
    let k = render::scale(t, size);
    let st = t.state(d.frame, d.body);
    let c = [st.pos[0] * k, st.pos[1] * k];
    let s = t.scene.bodies[d.body].scale() * k;
    let dn = match params.method {
        Method::Outline => {
            let outline =
                crate::style::resample_closed(&render::body_outline(t, d.frame, d.body, size), 1.5);
            let start = moments_start(&proxy, &grey, c, s);
            // The drawing may reach well beyond the rigid outline (a strong squash).
            let reach = render::fill(
                size[0],
                size[1],
                &render::body_outline(t, d.frame, d.body, size),
                4.0 + 1.5 * s,
            );
            fit_outline(&outline, &ink_centres(&grey, &reach), c, s, start)
        }
        Method::Push => {
            let pins: Vec<([f64; 2], [f64; 2])> = silhouette_centroid(&grey)
                .map(|q| (c, q))
                .into_iter()
                .collect();
            let reg =
                quadratic::register(&proxy, &mask, &grey, &params.push, &pins).map_err(|e| {
                    RigidError::Register {
                        what: format!("source {} frame {} body {}", d.source, d.frame, d.body),
                        source: e,
                    }
                })?;
            reg.d.in_frame(c, s)
        }
    };
    let d_pix = Quadratic::from_frame(&dn, c, s);
    Ok(Analysed {
        source: d.source,
        frame: d.frame,
        body: d.body,
        d_pix,
        d: dn,
    })
}

/// The residual frame f^r(p) = f^e(D p̃) (§6 "Extraction of the residual").
pub fn residual(d: &Drawn, a: &Analysed) -> Result<Raster, RigidError> {
    quadratic::rectify(&grey(&d.image), &a.d_pix, Filter::Bilinear).map_err(|e| {
        RigidError::Register {
            what: format!(
                "residual of source {} frame {} body {}",
                d.source, d.frame, d.body
            ),
            source: e,
        }
    })
}

/// One grey channel (luminance of RGB, alpha dropped).
pub fn grey(r: &Raster) -> Raster {
    match r.channels {
        1 => r.clone(),
        2 => r.select_channels(&[0]),
        _ => r.select_channels(&[0, 1, 2]).luminance(),
    }
}

/// Ridge towards the identity per coefficient of `D` (translation free), in the
/// normalized frame, relative to the samples' total weight.
const RIDGE: f64 = 1e-3;
/// Iterations of the outline fit.
const ICP_ITERATIONS: usize = 60;

/// Least squares for `D` (normalized frame) with a ridge pulling every coefficient but
/// the translation towards the identity: `Σ wᵢ |D ũᵢ − vᵢ|² + ridge Σ (D − I)²`.
pub fn fit_ridge(src: &[[f64; 2]], dst: &[[f64; 2]], w: &[f64], ridge: f64) -> Quadratic {
    use nalgebra::{SMatrix, SVector};
    let mut m = SMatrix::<f64, 6, 6>::zeros();
    let mut b = [SVector::<f64, 6>::zeros(); 2];
    for ((u, v), wi) in src.iter().zip(dst).zip(w) {
        let e = SVector::<f64, 6>::from(inkgraph_register::quadratic::extended(*u));
        m += *wi * e * e.transpose();
        b[0] += *wi * v[0] * e;
        b[1] += *wi * v[1] * e;
    }
    let id = Quadratic::identity();
    let total: f64 = w.iter().sum::<f64>().max(1e-12);
    let mut out = id;
    for (r, b_r) in b.iter().enumerate() {
        let mut mr = m;
        let mut br = *b_r;
        for c in 0..5 {
            mr[(c, c)] += ridge * total;
            br[c] += ridge * total * id.d[r][c];
        }
        if let Some(ch) = mr.cholesky() {
            let x = ch.solve(&br);
            for c in 0..6 {
                out.d[r][c] = x[c];
            }
        }
    }
    out
}

/// Ink pixels of a drawing (darker than ½) inside `mask`, as band centres: each ink
/// pixel replaced by the mean of the ink within 2 px of it (a pencil line is ≈ 3 px wide).
fn ink_centres(img: &Raster, mask: &Raster) -> Vec<[f64; 2]> {
    let (w, h) = (img.width, img.height);
    let is_ink = |x: usize, y: usize| img.data[y * w + x] < 0.5 && mask.data[y * w + x] > 0.5;
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if !is_ink(x, y) {
                continue;
            }
            let (mut c, mut n) = ([0.0; 2], 0.0);
            for yy in y.saturating_sub(2)..(y + 3).min(h) {
                for xx in x.saturating_sub(2)..(x + 3).min(w) {
                    if is_ink(xx, yy) {
                        c[0] += xx as f64;
                        c[1] += yy as f64;
                        n += 1.0;
                    }
                }
            }
            out.push([c[0] / n, c[1] / n]);
        }
    }
    out
}

/// Fits D (normalized frame `u = (p − c)/s`) moving the proxy outline `outline` (pixels)
/// onto the drawing's ink by iterated closest points (both ways), starting from `start`: each
/// iteration pairs every outline sample with its nearest ink centre, and every ink
/// centre with its nearest sample (weighted to balance the two sets), and refits by
/// [`fit_ridge`]. The ridge keeps what an outline cannot see (a circle's rotation and
/// its conic modes) at the identity.
pub fn fit_outline(
    outline: &[[f64; 2]],
    ink: &[[f64; 2]],
    c: [f64; 2],
    s: f64,
    start: Quadratic,
) -> Quadratic {
    let src: Vec<[f64; 2]> = outline
        .iter()
        .map(|p| [(p[0] - c[0]) / s, (p[1] - c[1]) / s])
        .collect();
    let inku: Vec<[f64; 2]> = ink
        .iter()
        .map(|p| [(p[0] - c[0]) / s, (p[1] - c[1]) / s])
        .collect();
    let mut d = start;
    if inku.is_empty() {
        return d;
    }
    let back_w = src.len() as f64 / inku.len() as f64;
    for _ in 0..ICP_ITERATIONS {
        let cur: Vec<[f64; 2]> = src.iter().map(|u| d.apply(*u)).collect();
        let nearest = |q: &[f64; 2], set: &[[f64; 2]]| {
            (0..set.len())
                .min_by(|&a, &b| dist2(&set[a], q).total_cmp(&dist2(&set[b], q)))
                .unwrap_or(0)
        };
        // Both ways: every sample to its nearest ink, every ink to its nearest sample, so
        // a thin squashed outline cannot fold onto one of its sides.
        let mut from = Vec::with_capacity(src.len() + inku.len());
        let mut to = Vec::with_capacity(src.len() + inku.len());
        let mut w = Vec::with_capacity(src.len() + inku.len());
        for (u, q) in src.iter().zip(&cur) {
            from.push(*u);
            to.push(inku[nearest(q, &inku)]);
            w.push(1.0);
        }
        for e in &inku {
            from.push(src[nearest(e, &cur)]);
            to.push(*e);
            w.push(back_w);
        }
        let next = fit_ridge(&from, &to, &w, RIDGE);
        let change = src
            .iter()
            .map(|u| dist2(&next.apply(*u), &d.apply(*u)).sqrt())
            .fold(0.0, f64::max)
            * s;
        d = next;
        if change < 0.01 {
            break;
        }
    }
    d
}

/// Centroid and covariance of a drawing's silhouette in the normalized frame.
fn moments(img: &Raster, c: [f64; 2], s: f64) -> Option<([f64; 2], [[f64; 2]; 2])> {
    let sil = crate::metrics::silhouette(img);
    let pts: Vec<[f64; 2]> = (0..sil.len())
        .filter(|&i| sil[i])
        .map(|i| {
            [
                ((i % img.width) as f64 - c[0]) / s,
                ((i / img.width) as f64 - c[1]) / s,
            ]
        })
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let m = pts
        .iter()
        .fold([0.0; 2], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
    let mut cov = [[0.0; 2]; 2];
    for p in &pts {
        let d = [p[0] - m[0], p[1] - m[1]];
        for r in 0..2 {
            for k in 0..2 {
                cov[r][k] += d[r] * d[k] / n;
            }
        }
    }
    Some((m, cov))
}

/// Symmetric square root of a 2×2 symmetric positive definite matrix (and its inverse).
fn sqrt_spd(m: [[f64; 2]; 2]) -> ([[f64; 2]; 2], [[f64; 2]; 2]) {
    let det = (m[0][0] * m[1][1] - m[0][1] * m[1][0]).max(1e-18);
    let sd = det.sqrt();
    let t = (m[0][0] + m[1][1] + 2.0 * sd).max(1e-18).sqrt();
    let r = [
        [(m[0][0] + sd) / t, m[0][1] / t],
        [m[1][0] / t, (m[1][1] + sd) / t],
    ];
    let rd = r[0][0] * r[1][1] - r[0][1] * r[1][0];
    (
        r,
        [[r[1][1] / rd, -r[0][1] / rd], [-r[1][0] / rd, r[0][0] / rd]],
    )
}

/// An affine start for the outline fit from the silhouettes' moments: the proxy's
/// covariance carried onto the drawing's (`A = Σₑ^½ Σₚ^−½`, no rotation), centroid onto
/// centroid. The identity when either has no silhouette.
pub fn moments_start(proxy: &Raster, drawing: &Raster, c: [f64; 2], s: f64) -> Quadratic {
    let (Some((mp, cp)), Some((me, ce))) = (moments(proxy, c, s), moments(drawing, c, s)) else {
        return Quadratic::identity();
    };
    let (_, ip) = sqrt_spd(cp);
    let (re, _) = sqrt_spd(ce);
    let a = [
        [
            re[0][0] * ip[0][0] + re[0][1] * ip[1][0],
            re[0][0] * ip[0][1] + re[0][1] * ip[1][1],
        ],
        [
            re[1][0] * ip[0][0] + re[1][1] * ip[1][0],
            re[1][0] * ip[0][1] + re[1][1] * ip[1][1],
        ],
    ];
    let t = [
        me[0] - a[0][0] * mp[0] - a[0][1] * mp[1],
        me[1] - a[1][0] * mp[0] - a[1][1] * mp[1],
    ];
    Quadratic::from_affine(a, t)
}

fn dist2(a: &[f64; 2], b: &[f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}
