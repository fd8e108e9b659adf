//! Output stages of the relief pipeline (Dvorožňák et al. 2018): shaded renders,
//! OBJ and glTF export with UVs onto the drawing, and the metrics of the paper's
//! §4 (constraint violation, profile error on circular parts, seam sharpness).

use std::sync::Arc;

use inkgraph_graph::value::FileBlob;
use inkgraph_graph::{node, params, Image, NodeError};
use inkgraph_relief as rl;
use serde_json::json;

use super::stages::check_same_mesh;
use super::values::{Boundary, Cons, Inflation, Meshes, Solution};
use super::{preview, rgb_image, Relief, CITE};

node! {
    /// Shaded previews of a relief: front and side views, and a light-sweep contact
    /// sheet (one image per light direction). Seams show as creases in these pictures.
    pub mod render = "relief.render", cites CITE;
    params {
        /// Width of each view in pixels.
        size: u32 = 384, min = 32, max = 4096;
        /// Number of light directions in the light-sweep sheet.
        lights: u32 = 8, min = 1, max = 64;
    }
    inputs {
        /// A relief mesh.
        relief: Relief,
        /// Optional texture mapped by the UVs (the drawing).
        texture: Option<Image>,
    }
    outputs {
        /// Front and side views.
        views: Image,
        /// Light-sweep contact sheet.
        light_sweep: Image,
    }
    run(_ctx, p, inp) {
        let (views, light_sweep) = render_run(p, inp.relief, inp.texture);
        Ok(Outputs { views, light_sweep })
    }
}

fn render_run(p: &render::Params, r: &Relief, texture: Option<&Arc<Image>>) -> (Image, Image) {
    let tex = texture.map(|t| crate::convert::rgb8_raster_from_image(t));
    let views = preview(&r.mesh, p.size as usize, tex.as_ref());
    let cols = (p.lights as usize).min(4);
    let sweep = rgb_image(&rl::render::light_sweep(
        &r.mesh,
        p.lights as usize,
        cols,
        (p.size / 2).max(32) as usize,
        None,
    ));
    (views, sweep)
}

node! {
    /// Export a relief as a glTF 2.0 file (positions, normals, UVs onto the drawing;
    /// embedded buffer).
    pub mod gltf = "relief.gltf", cites CITE;
    params {}
    inputs { /// A relief mesh.
        relief: Relief, }
    outputs { /// The .gltf file.
        file: FileBlob, }
    run(_ctx, _p, inp) {
        let bytes = rl::export::to_gltf(&inp.relief.mesh, None).into_bytes();
        Ok(Outputs { file: FileBlob { ext: "gltf".into(), bytes } })
    }
}

node! {
    /// Export a relief as a Wavefront OBJ file (positions, UVs onto the drawing, so
    /// the drawing maps as a texture).
    pub mod export_obj = "relief.export_obj", cites CITE;
    params {}
    inputs { /// A relief mesh.
        relief: Relief, }
    outputs { /// The .obj file.
        file: FileBlob, }
    run(_ctx, _p, inp) {
        let bytes = rl::export::to_obj(&inp.relief.mesh).into_bytes();
        Ok(Outputs { file: FileBlob { ext: "obj".into(), bytes } })
    }
}

params! {
    /// Params of `relief.metrics`.
    pub struct MetricsParams {
        /// A part counts as circular (and gets a profile error) when its outline stays within this fraction of the radius from the least-squares circle.
        circle_tolerance: f64 = 0.05, min = 0.0, max = 1.0;
        /// Pits near B: width (px) of the band inside each top part's outline along the subset B where depressions are counted.
        pit_band: f64 = 10.0, min = 0.0, max = 1e4;
        /// Pits near B: least depth (px) of a depression (priority flood) that counts as a pit.
        pit_depth: f64 = 0.5, min = 0.0, max = 1e4;
    }
}

node! {
    /// Metrics of a relief: largest constraint violation (C= and C≤/C≥ on the
    /// solution's heights), profile error of the inflation on circular parts with a
    /// uniform α against the analytic disk solution, seam sharpness (largest and
    /// mean normal discontinuity across merge lines, also without the merge lines'
    /// ends on the silhouette), pits near the subset B (depressions deeper than
    /// pit_depth by priority flood, Fig. 4/5/9), the largest |z| of the base plane
    /// (the back-most parts' Dirichlet outlines), the solver's figures, and with
    /// `reference` the mean |h − h_ref| as a fraction of max |h|.
    pub mod metrics = "relief.metrics", cites CITE, version(2);
    params (MetricsParams)
    inputs {
        /// The relief mesh.
        relief: Relief,
        /// The solution it was built from.
        solution: Solution,
        /// Part meshes.
        mesh: Meshes,
        /// Constraints of the same meshes.
        constraints: Cons,
        /// Inflation of the same meshes (for the profile error).
        inflation: Inflation,
        /// Another solution of the same meshes to compare heights with (e.g. the non-linear one against the QP).
        reference: Option<Solution>,
    }
    outputs { /// The figures (keys sorted).
        metrics: serde_json::Value, }
    run(_ctx, p, inp) {
        Ok(Outputs { metrics: metrics_run(p, inp)? })
    }
}

fn metrics_run(p: &MetricsParams, inp: metrics::Inputs) -> Result<serde_json::Value, NodeError> {
    let (r, sol, m, c, inf) = (
        inp.relief,
        inp.solution,
        inp.mesh,
        inp.constraints,
        inp.inflation,
    );
    check_same_mesh(m, None, Some(c))?;
    if sol.h.len() != c.cons.n_welded {
        return Err(NodeError::input(
            "solution",
            "solution of another mesh than `mesh`",
        ));
    }
    let ok = inf.f.len() == m.mesh.parts.len()
        && inf
            .f
            .iter()
            .zip(&m.mesh.parts)
            .all(|(f, q)| f.len() == q.vertices.len());
    if !ok {
        return Err(NodeError::input(
            "inflation",
            "computed from another mesh than `mesh`",
        ));
    }
    let mut t = serde_json::Map::new();
    if let serde_json::Value::Object(s) = &sol.stats {
        t.extend(s.clone());
    }
    let per_part = rl::shift::unweld(&sol.h, &c.cons);
    let (seam_max, seam_mean) = rl::metrics::seam_sharpness(&r.mesh);
    let (int_max, int_mean) = rl::metrics::seam_sharpness_interior(&r.mesh);
    let (all_max, all_mean) = rl::metrics::seam_sharpness_all(&r.mesh);
    t.insert("method".into(), json!(sol.method));
    t.insert("vertices".into(), json!(r.mesh.positions.len()));
    t.insert("triangles".into(), json!(r.mesh.triangles.len()));
    t.insert(
        "max_constraint_violation".into(),
        json!(rl::metrics::max_constraint_violation(&per_part, &c.cons)),
    );
    t.insert("seam_sharpness_max_deg".into(), json!(seam_max));
    t.insert("seam_sharpness_mean_deg".into(), json!(seam_mean));
    t.insert("seam_sharpness_interior_max_deg".into(), json!(int_max));
    t.insert("seam_sharpness_interior_mean_deg".into(), json!(int_mean));
    t.insert("seam_sharpness_all_max_deg".into(), json!(all_max));
    t.insert("seam_sharpness_all_mean_deg".into(), json!(all_mean));
    let pits = rl::pits::pits_near_b(&r.mesh, &m.mesh, &c.cons, p.pit_band, p.pit_depth);
    t.insert("pits_near_b_count".into(), json!(pits.count));
    t.insert("pits_near_b_vertices".into(), json!(pits.vertices));
    t.insert("pits_near_b_deepest_px".into(), json!(pits.deepest));
    t.insert(
        "pits_near_b_band_vertices".into(),
        json!(pits.band_vertices),
    );
    let base = rl::seamless::base_plane_vertices(&m.mesh, &c.cons);
    let base_dev = base
        .iter()
        .filter(|&&i| i < r.mesh.positions.len())
        .map(|&i| r.mesh.positions[i][2].abs())
        .fold(0.0, f64::max);
    t.insert("base_plane_max_abs_z".into(), json!(base_dev));
    let profiles = profile_errors(m, c, inf, p.circle_tolerance);
    let worst = profiles
        .values()
        .filter_map(|v| v["relative"].as_f64())
        .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.max(b))));
    t.insert("profile_error".into(), serde_json::Value::Object(profiles));
    if let Some(w) = worst {
        t.insert("profile_error_max_relative".into(), json!(w));
    }
    if let Some(re) = inp.reference {
        if re.h.len() != sol.h.len() {
            return Err(NodeError::input(
                "reference",
                "solution of another mesh than `solution`",
            ));
        }
        let hmax = sol.h.iter().fold(0.0f64, |a, &b| a.max(b.abs())).max(1e-12);
        let diff = sol
            .h
            .iter()
            .zip(&re.h)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>()
            / sol.h.len().max(1) as f64
            / hmax;
        t.insert("reference_method".into(), json!(re.method));
        t.insert("mean_abs_diff_to_reference_over_max_h".into(), json!(diff));
    }
    Ok(serde_json::Value::Object(t))
}

/// Profile error (paper §4) of every circular part whose outline has one α,
/// against the analytic Robin–Poisson disk (`rl::inflate::disk_robin_analytic`,
/// f = d·sqrt(f̃)) of the circle fitted to the outline (least squares, Kåsa):
/// the largest and RMS |f − f_exact| over the vertices the inflation solves for
/// (for α = 1 the outline is prescribed, f = 0, and its distance to the circle is
/// the traced contour's, reported as `outline_deviation_px`), and the apex
/// height's error, in px and relative to the radius.
fn profile_errors(
    m: &Meshes,
    c: &Cons,
    inf: &Inflation,
    tol: f64,
) -> serde_json::Map<String, serde_json::Value> {
    let mut out = serde_json::Map::new();
    let (cs, ds) = m.c_d();
    for (k, part) in m.mesh.parts.iter().enumerate() {
        let poly: Vec<[f64; 2]> = part.boundary.iter().map(|&i| part.vertices[i]).collect();
        let Some((centre, radius)) = fit_circle(&poly) else {
            continue;
        };
        let dist = |q: &[f64; 2]| (q[0] - centre[0]).hypot(q[1] - centre[1]);
        let dev = poly
            .iter()
            .map(|q| (dist(q) - radius).abs())
            .fold(0.0, f64::max);
        if dev > tol * radius {
            continue;
        }
        let alpha: Vec<f64> = match inf.boundary {
            Boundary::Dirichlet => vec![1.0],
            Boundary::Robin => part.boundary.iter().map(|&i| c.cons.alpha[k][i]).collect(),
        };
        let (lo, hi) = alpha
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        if hi - lo > 1e-12 || lo <= 0.0 {
            continue;
        }
        let (ck, dk) = (cs[k], ds[k]);
        let exact = |r: f64| {
            dk * rl::inflate::disk_robin_analytic(r, radius, lo, ck)
                .max(0.0)
                .sqrt()
        };
        let mut solved = vec![lo < 1.0; part.vertices.len()];
        for (i, s) in solved.iter_mut().enumerate() {
            if !part.boundary.contains(&i) {
                *s = true;
            }
        }
        let (v, f): (Vec<[f64; 2]>, Vec<f64>) = part
            .vertices
            .iter()
            .zip(&inf.f[k])
            .zip(&solved)
            .filter(|(_, &s)| s)
            .map(|((p, f), _)| (*p, *f))
            .unzip();
        if v.is_empty() {
            continue;
        }
        let e = rl::metrics::profile_error(&v, &f, centre, exact);
        let rms = (v
            .iter()
            .zip(&f)
            .map(|(p, f)| (f - exact(dist(p))).powi(2))
            .sum::<f64>()
            / v.len() as f64)
            .sqrt();
        let apex = f
            .iter()
            .fold(0.0f64, |a, &b| if b.abs() > a.abs() { b } else { a });
        let apex_err = (apex - exact(0.0)).abs();
        out.insert(
            part.name.clone(),
            json!({
                "alpha": lo,
                "radius_px": radius,
                "outline_deviation_px": dev,
                "error_px": e,
                "rms_px": rms,
                "apex_error_px": apex_err,
                "relative": e / radius,
                "rms_relative": rms / radius,
                "apex_relative": apex_err / radius,
            }),
        );
    }
    out
}

/// Least-squares circle through points (Kåsa's algebraic fit: x² + y² + Dx + Ey
/// + F = 0 in the least-squares sense), as (centre, radius).
fn fit_circle(p: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if p.len() < 3 {
        return None;
    }
    // Centre the points for conditioning.
    let n = p.len() as f64;
    let (mx, my) = (
        p.iter().map(|q| q[0]).sum::<f64>() / n,
        p.iter().map(|q| q[1]).sum::<f64>() / n,
    );
    let mut a = [[0.0f64; 3]; 3];
    let mut b = [0.0f64; 3];
    for q in p {
        let (x, y) = (q[0] - mx, q[1] - my);
        let row = [x, y, 1.0];
        let z = -(x * x + y * y);
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += row[i] * row[j];
            }
            b[i] += row[i] * z;
        }
    }
    let s = solve3(a, b)?;
    let (cx, cy) = (-s[0] / 2.0, -s[1] / 2.0);
    let r2 = cx * cx + cy * cy - s[2];
    (r2 > 0.0).then(|| ([cx + mx, cy + my], r2.sqrt()))
}

/// Cramer's rule for a 3×3 system; `None` when singular.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    if d.abs() < 1e-300 {
        return None;
    }
    let mut x = [0.0; 3];
    for (c, xc) in x.iter_mut().enumerate() {
        let mut m = a;
        for r in 0..3 {
            m[r][c] = b[r];
        }
        *xc = det(m) / d;
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::fit_circle;

    #[test]
    fn circle_fit_recovers_a_circle() {
        let p: Vec<[f64; 2]> = (0..40)
            .map(|i| {
                let t = i as f64 * std::f64::consts::TAU / 40.0;
                [12.0 + 30.0 * t.cos(), -7.0 + 30.0 * t.sin()]
            })
            .collect();
        let (c, r) = fit_circle(&p).unwrap();
        assert!(
            (c[0] - 12.0).abs() < 1e-9 && (c[1] + 7.0).abs() < 1e-9,
            "{c:?}"
        );
        assert!((r - 30.0).abs() < 1e-9, "{r}");
        assert!(fit_circle(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).is_none());
    }
}
