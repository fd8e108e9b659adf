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
    let img = render::ink(size[0], size[1], &[render::closed(&outline)], 2.0 * k.max(0.5));
    let pad = 4.0 + 0.35 * t.scene.bodies[body].scale() * k;
    (img, render::fill(size[0], size[1], &outline, pad))
}

/// Checks that an exemplar names a frame and body the simulation has and has the output
/// size; `entry` names it in errors.
pub fn check(t: &Trajectory, d: &Drawn, size: [usize; 2], entry: &str) -> Result<(), RigidError> {
    let bad = |m: String| RigidError::Exemplar { entry: entry.into(), message: m };
    if d.frame >= t.frames() {
        return Err(bad(format!("frame {} is past the simulation's {} frames", d.frame, t.frames())));
    }
    if d.body >= t.bodies() {
        return Err(bad(format!("body {} is not among the simulation's {} bodies", d.body, t.bodies())));
    }
    if (d.image.width, d.image.height) != (size[0], size[1]) {
        return Err(bad(format!(
            "the drawing is {}×{}, the proxy frames are {}×{}",
            d.image.width, d.image.height, size[0], size[1]
        )));
    }
    Ok(())
}

/// Registers one exemplar onto its proxy: D (pixels and normalized).
pub fn analyse(t: &Trajectory, d: &Drawn, params: &QuadraticParams) -> Result<Analysed, RigidError> {
    let size = [d.image.width, d.image.height];
    let (proxy, mask) = body_proxy(t, d.frame, d.body, size);
    let grey = grey(&d.image);
    let reg = quadratic::register(&proxy, &mask, &grey, params, &[]).map_err(|e| RigidError::Register {
        what: format!("source {} frame {} body {}", d.source, d.frame, d.body),
        source: e,
    })?;
    let k = render::scale(t, size);
    let st = t.state(d.frame, d.body);
    let c = [st.pos[0] * k, st.pos[1] * k];
    let s = t.scene.bodies[d.body].scale() * k;
    Ok(Analysed { source: d.source, frame: d.frame, body: d.body, d_pix: reg.d, d: reg.d.in_frame(c, s) })
}

/// The residual frame f^r(p) = f^e(D p̃) (§6 "Extraction of the residual").
pub fn residual(d: &Drawn, a: &Analysed) -> Result<Raster, RigidError> {
    quadratic::rectify(&grey(&d.image), &a.d_pix, Filter::Bilinear).map_err(|e| RigidError::Register {
        what: format!("residual of source {} frame {} body {}", d.source, d.frame, d.body),
        source: e,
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
