//! An artist model with ground truth (the issue's `rigid.generate_style`): it stylizes a
//! simulated body frame by frame as an animator would (thesis ch. 5 §4–6 observations:
//! the key poses and their neighbours are the most stylized, the deformation grows with
//! the motion). The large-scale part is one known quadratic deformation per frame, in
//! the body's normalized frame `u = (p − c) / s`, so a registration can be checked
//! against it; the rest (an outline wobble that turns with the body, pencil strokes that
//! boil from frame to frame) is the residual.

use inkgraph_raster::Raster;
use inkgraph_register::quadratic::Quadratic;

use crate::geom::P;
use crate::trajectory::{Event, Trajectory};

/// The artist's style. Amplitudes are fractions of the body's size; speeds scale by
/// `v_ref`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Style {
    /// Squash along the contact normal at an impact of speed `v_ref`. Default value: 0.3.
    pub squash: f64,
    /// Stretch along the velocity in flight at speed `v_ref`. Default value: 0.12.
    pub stretch: f64,
    /// Stretch along the normal in the frames before a contact (anticipation). Default
    /// value: 0.08.
    pub anticipation: f64,
    /// Bend (quadratic along the normal, across the tangent) at an impact. Default value: 0.12.
    pub bend: f64,
    /// Twist (shear growing along the normal) per rad/s of angular velocity, at most
    /// 0.15 in all. Default value: 0.02.
    pub twist: f64,
    /// Reference speed (px/s of the scene). Default value: 400.
    pub v_ref: f64,
    /// Frames over which an impact relaxes (Gaussian σ). Default value: 2.
    pub decay: f64,
    /// Outline wobble (radial, fraction of the size), the residual. Default value: 0.025.
    pub wobble: f64,
    /// Lobes of the wobble around the outline. Default value: 5.
    pub lobes: u32,
    /// Pencil width (px of the output). Default value: 2.5.
    pub pencil: f64,
    /// Seed of the pencil grain and the wobble's phase. Default value: 1.
    pub seed: u64,
}

impl Default for Style {
    fn default() -> Self {
        Style {
            squash: 0.3,
            stretch: 0.12,
            anticipation: 0.08,
            bend: 0.12,
            twist: 0.02,
            v_ref: 400.0,
            decay: 2.0,
            wobble: 0.025,
            lobes: 5,
            pencil: 2.5,
            seed: 1,
        }
    }
}

impl Style {
    /// A stiff artist: little squash and stretch.
    pub fn stiff() -> Style {
        Style {
            squash: 0.12,
            stretch: 0.05,
            anticipation: 0.03,
            bend: 0.05,
            ..Style::default()
        }
    }

    /// A rubbery artist: strong squash, stretch and bend.
    pub fn rubbery() -> Style {
        Style {
            squash: 0.45,
            stretch: 0.22,
            anticipation: 0.12,
            bend: 0.2,
            ..Style::default()
        }
    }
}

/// Stretch by `k` along unit `d`, by `1/k` across (area kept): a 2×2 matrix.
fn stretch_along(d: P, k: f64) -> [[f64; 2]; 2] {
    let (a, b) = (k, 1.0 / k);
    [
        [a * d[0] * d[0] + b * d[1] * d[1], (a - b) * d[0] * d[1]],
        [(a - b) * d[0] * d[1], a * d[1] * d[1] + b * d[0] * d[0]],
    ]
}

fn mul(m: [[f64; 2]; 2], p: P) -> P {
    [
        m[0][0] * p[0] + m[0][1] * p[1],
        m[1][0] * p[0] + m[1][1] * p[1],
    ]
}

/// The event of `body` nearest in time to `frame` (ties: the later one).
pub fn nearest_event(events: &[Event], frame: usize) -> Option<&Event> {
    events.iter().min_by_key(|e| {
        let d = e.frame as i64 - frame as i64;
        (d.abs(), -d.signum())
    })
}

/// The true quadratic deformation of `body` at `frame`, in the body's normalized frame
/// (`u = (p − c)/s`, image axes): bend and twist in the contact frame, then squash (or
/// anticipation) along the normal, stretch along the velocity, and a translation that
/// keeps the contact side on the obstacle.
pub fn true_deformation(t: &Trajectory, body: usize, frame: usize, style: &Style) -> Quadratic {
    let st = t.state(frame, body);
    let events = t.body_events(body);
    let s_body = t.scene.bodies[body].scale();
    let speed = (st.speed() / style.v_ref).min(2.0);
    let dir = [st.vel[0], st.vel[1]];
    let dl = dir[0].hypot(dir[1]);
    let d = if dl > 1e-6 {
        [dir[0] / dl, dir[1] / dl]
    } else {
        [1.0, 0.0]
    };
    let mut lin = stretch_along(d, 1.0 + style.stretch * speed);
    let (mut n, mut g, mut amp, mut k_n) = ([0.0, -1.0], 0.0, 0.0, 1.0);
    if let Some(e) = nearest_event(&events, frame) {
        n = e.normal;
        let tau = frame as f64 - e.frame as f64;
        amp = (e.approach / style.v_ref).min(2.0);
        if tau >= 0.0 {
            g = (-0.5 * (tau / style.decay).powi(2)).exp();
            k_n = 1.0 - style.squash * amp * g;
        } else {
            g = 0.0;
            k_n = 1.0 + style.anticipation * amp * (-0.5 * (tau + 1.0).powi(2)).exp();
        }
        // Near an impact the squash replaces the flight stretch.
        let keep = 1.0 - (-0.5 * (tau / (2.0 * style.decay)).powi(2)).exp();
        lin = stretch_along(d, 1.0 + style.stretch * speed * keep);
    }
    let sq = stretch_along(n, k_n.max(0.3));
    let tan = [-n[1], n[0]];
    let bend = style.bend * amp * g;
    let twist = (style.twist * st.angvel).clamp(-0.15, 0.15);
    // Extent of the outline towards the obstacle (normalized), kept in contact.
    let outline = t.scene.bodies[body].outline_at([0.0, 0.0], st.angle, 64);
    let reach = outline
        .iter()
        .map(|p| -(p[0] * n[0] + p[1] * n[1]))
        .fold(0.0, f64::max)
        / s_body;
    let map0 = |u: P| {
        let (ut, un) = (u[0] * tan[0] + u[1] * tan[1], u[0] * n[0] + u[1] * n[1]);
        let un2 = un - bend * (ut * ut - 0.5);
        let ut2 = ut + twist * un * un;
        let q = [ut2 * tan[0] + un2 * n[0], ut2 * tan[1] + un2 * n[1]];
        mul(lin, mul(sq, q))
    };
    // Keep the contact side on the obstacle: at the event frame on its surface, after
    // it on the rigid body's lowest point along the normal.
    let lowest = outline
        .iter()
        .map(|p| {
            let q = map0([p[0] / s_body, p[1] / s_body]);
            q[0] * n[0] + q[1] * n[1]
        })
        .fold(f64::INFINITY, f64::min);
    let shift = match nearest_event(&events, frame) {
        Some(e) if e.frame == frame => {
            let at = t.contact_surface(e);
            lowest - ((at[0] - st.pos[0]) * n[0] + (at[1] - st.pos[1]) * n[1]) / s_body
        }
        Some(e) if frame > e.frame && g > 1e-3 => lowest + reach,
        _ => 0.0,
    };
    fit_map(|u| {
        let q = map0(u);
        [q[0] - shift * n[0], q[1] - shift * n[1]]
    })
}

/// The quadratic that `map` is (exact for a quadratic map), fitted on a 5×5 grid.
pub fn fit_map(map: impl Fn(P) -> P) -> Quadratic {
    let src: Vec<P> = (0..25)
        .map(|i| [(i % 5) as f64 * 0.5 - 1.0, (i / 5) as f64 * 0.5 - 1.0])
        .collect();
    let dst: Vec<P> = src.iter().map(|&u| map(u)).collect();
    Quadratic::fit(&src, &dst, None).expect("25 grid points fit a quadratic")
}

/// The body's outline in its own frame, resampled every ≈ 2 px, with the residual
/// wobble of `frame` (radial, `lobes` lobes, its phase drifting smoothly in time).
pub fn wobbly_outline(t: &Trajectory, body: usize, frame: usize, style: &Style) -> Vec<P> {
    let b = &t.scene.bodies[body];
    let local = resample_closed(&b.local_outline(crate::render::CIRCLE_VERTICES), 2.0);
    let s = b.scale();
    let phase = 0.35 * frame as f64 + (style.seed % 97) as f64 * 0.7 + body as f64 * 1.3;
    local
        .iter()
        .map(|p| {
            let phi = p[1].atan2(p[0]);
            let k =
                1.0 + style.wobble * (style.lobes as f64 * phi + phase).sin() * (s / s.max(1.0));
            [p[0] * k, p[1] * k]
        })
        .collect()
}

/// A closed polygon resampled at about every `step` along its perimeter (vertices kept).
pub fn resample_closed(poly: &[P], step: f64) -> Vec<P> {
    let n = poly.len();
    let mut out = Vec::new();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let l = (b[0] - a[0]).hypot(b[1] - a[1]);
        let k = (l / step).ceil().max(1.0) as usize;
        out.extend((0..k).map(|j| {
            let t = j as f64 / k as f64;
            [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
        }));
    }
    out
}

/// The stylized outline of `body` at `frame` in output pixels (`size`), and its true D
/// in the normalized frame.
pub fn stylized_outline(
    t: &Trajectory,
    body: usize,
    frame: usize,
    style: &Style,
    size: [usize; 2],
) -> (Vec<P>, Quadratic) {
    let st = t.state(frame, body);
    let du = true_deformation(t, body, frame, style);
    let s = t.scene.bodies[body].scale();
    let k = crate::render::scale(t, size);
    let placed = crate::geom::place(&wobbly_outline(t, body, frame, style), [0.0, 0.0], st.angle);
    let pts = placed
        .iter()
        .map(|p| {
            let u = du.apply([p[0] / s, p[1] / s]);
            [(st.pos[0] + s * u[0]) * k, (st.pos[1] + s * u[1]) * k]
        })
        .collect();
    (pts, du)
}

/// The drawn frame: the stylized outline in pencil (grain re-seeded every frame, so it
/// boils), one channel, white paper.
pub fn draw(outline: &[P], size: [usize; 2], style: &Style, frame: usize, body: usize) -> Raster {
    let seed = style.seed.wrapping_mul(1_000_003) ^ ((frame as u64) << 8) ^ body as u64;
    let line = crate::render::closed(outline);
    inkgraph_register::synthetic::stroke(size[0], size[1], &[line], style.pencil, seed)
}

/// Every body of every frame of `t` drawn in `style` at `size`, as exemplars of source
/// `source` (the style pairs' drawings).
pub fn draw_all(
    t: &Trajectory,
    source: usize,
    style: &Style,
    size: [usize; 2],
) -> Vec<crate::analysis::Drawn> {
    use rayon::prelude::*;
    let jobs: Vec<(usize, usize)> = (0..t.frames())
        .flat_map(|f| (0..t.bodies()).map(move |b| (f, b)))
        .collect();
    jobs.par_iter()
        .map(|&(frame, body)| {
            let (outline, _) = stylized_outline(t, body, frame, style, size);
            let image = draw(&outline, size, style, frame, body);
            crate::analysis::Drawn {
                source,
                frame,
                body,
                image,
                textured: None,
            }
        })
        .collect()
}

/// The ground truth of a whole sequence: per frame, every body's drawing composited
/// (darkest wins), and each body's true D (normalized frame) per frame.
pub fn truth_frames(
    t: &Trajectory,
    style: &Style,
    size: [usize; 2],
) -> (Vec<Raster>, Vec<Vec<Quadratic>>) {
    let drawn = draw_all(t, 0, style, size);
    let mut frames = vec![Raster::filled(size[0], size[1], &[1.0]); t.frames()];
    for d in &drawn {
        let f = &mut frames[d.frame];
        f.data
            .iter_mut()
            .zip(&d.image.data)
            .for_each(|(a, b)| *a = a.min(*b));
    }
    let ds = (0..t.frames())
        .map(|f| {
            (0..t.bodies())
                .map(|b| true_deformation(t, b, f, style))
                .collect()
        })
        .collect();
    (frames, ds)
}
