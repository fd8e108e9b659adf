//! The paper's own formulations (Dvorožňák et al. 2018): the base plane, the α rule of §4,
//! the QP of Eq. 12 and the non-linear energy of Eq. 3–6 (§3.3), on drawings with known
//! answers.
use inkgraph_relief::annotation::{Annotation, PartMask};
use inkgraph_relief::constraints::AlphaRule;
use inkgraph_relief::nonlinear_paper::{solve_paper, PaperOptions};
use inkgraph_relief::*;

fn ellipse_mask(name: &str, w: usize, h: usize, c: [f64; 2], ab: [f64; 2]) -> PartMask {
    let data = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
            ((x - c[0]) / ab[0]).powi(2) + ((y - c[1]) / ab[1]).powi(2) <= 1.0
        })
        .collect();
    PartMask::new(name, w, h, data).unwrap()
}

/// Outline vertices of a relief mesh (on an edge with one triangle).
fn outline_vertices(m: &ReliefMesh) -> Vec<usize> {
    let ef = seamless::edge_faces(m);
    let mut out: Vec<usize> = ef
        .iter()
        .filter(|(_, f)| f.len() == 1)
        .flat_map(|(e, _)| [e[0], e[1]])
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// The exact semi-ellipse of Eq. 7–8 on an ellipse with semi-axes (a, b), c = 4:
/// f̃ = A (1 − x²/a² − y²/b²) solves L f̃ = c M (−Δf̃ = 2A(1/a² + 1/b²) = c), f = √f̃.
fn semi_ellipse(p: [f64; 2], c: [f64; 2], ab: [f64; 2]) -> (f64, f64) {
    let a = 4.0 / (2.0 * (1.0 / (ab[0] * ab[0]) + 1.0 / (ab[1] * ab[1])));
    let rho2 = ((p[0] - c[0]) / ab[0]).powi(2) + ((p[1] - c[1]) / ab[1]).powi(2);
    ((a * (1.0 - rho2)).max(0.0).sqrt(), rho2.sqrt())
}

/// Base plane: one ellipse part alone has its outline at z = 0 in the exported mesh and
/// its interior on the analytic semi-ellipse. Tolerances from the input's geometry, not
/// from a run: the traced outline is within δ ≈ 1 px of the ellipse (pixel raster 0.5 px +
/// Douglas–Peucker 0.75 px), which moves z by at most about δ·b/z ≤ 2.3 δ at ρ ≤ 0.9.
#[test]
fn one_ellipse_sits_on_the_base_plane() {
    let (c, ab) = ([80.0, 60.0], [60.0, 35.0]);
    let parts = vec![ellipse_mask("body", 160, 120, c, ab)];
    let ann = Annotation::from_ron(r#"(order: ["body"])"#).unwrap();
    let r = reconstruct(&parts, &ann, &ReliefOptions::default()).unwrap();
    let m = &r.relief;
    let out = outline_vertices(m);
    assert!(out.len() > 50);
    for &i in &out {
        assert!(
            m.positions[i][2].abs() <= 1e-9,
            "outline z {}",
            m.positions[i][2]
        );
    }
    let peak = semi_ellipse(c, c, ab).0;
    let (mut worst, mut centre) = (0.0f64, f64::NAN);
    for p in &m.positions {
        let q = [p[0], -p[1]];
        let (z, rho) = semi_ellipse(q, c, ab);
        if rho <= 0.9 {
            worst = worst.max((p[2] - z).abs());
        }
        if rho <= 0.05 {
            centre = (p[2] - z).abs() / peak;
        }
    }
    assert!(
        worst <= 2.3 * 1.25,
        "largest |z − semi-ellipse| at ρ ≤ 0.9: {worst} px"
    );
    assert!(centre <= 0.01, "centre off by {centre} of the peak");
}

/// Base plane with several parts: the back-most part's outline (α = 1) averages z = 0 and
/// the mesh is h shifted by one constant (parts keep their relative placement).
#[test]
fn snowman_base_plane_is_the_bottom_outline() {
    let d = synth::snowman(1.0);
    let r = reconstruct(&d.parts, &d.annotation, &ReliefOptions::default()).unwrap();
    assert_eq!(seamless::back_most_parts(&r.constraints), vec![0]);
    let base = seamless::base_plane_vertices(&r.mesh, &r.constraints);
    assert!(!base.is_empty());
    let z: Vec<f64> = base.iter().map(|&i| r.relief.positions[i][2]).collect();
    let mean = z.iter().sum::<f64>() / z.len() as f64;
    assert!(mean.abs() <= 1e-9, "{mean}");
    let z0 = seamless::base_plane(&r.mesh, &r.constraints, &r.h);
    for (p, h) in r.relief.positions.iter().zip(&r.h) {
        assert!((p[2] - (h - z0)).abs() <= 1e-12);
    }
}

/// Two disks, the top one merging into the bottom along part of its outline (a merge
/// polyline with a radius): the paper's α rule (§4).
fn partial_merge() -> (Vec<PartMask>, Annotation) {
    let (w, h) = (200, 200);
    let parts = vec![
        ellipse_mask("bottom", w, h, [100.0, 120.0], [60.0, 60.0]),
        ellipse_mask("top", w, h, [100.0, 60.0], [30.0, 30.0]),
    ];
    let ann = Annotation::from_ron(
        r#"(order: ["bottom", "top"], merges: [(top: "top", bottom: "bottom", polyline: Some([(100.0, 90.0)]), radius: 14.0)])"#,
    )
    .unwrap();
    (parts, ann)
}

#[test]
fn alpha_follows_the_papers_linear_rule() {
    let (parts, ann) = partial_merge();
    let opts = ReliefOptions::default();
    assert_eq!(opts.alpha, AlphaRule::Linear);
    let (dm, _, cons, _) = build_geometry(&parts, &ann, &opts).unwrap();
    let (k, p) = (1, &dm.parts[1]);
    let (lo, hi) = (0.0, 0.2);
    let lp = &p.boundary;
    let m = lp.len();
    let a = |s: usize| cons.alpha[k][lp[s % m]];
    let merged = |s: usize| cons.merged[k][lp[s % m]];
    let inside = |s: usize| cons.over_bottom[k][lp[s % m]];
    let seg = |s: usize| {
        let (u, v) = (p.vertices[lp[s % m]], p.vertices[lp[(s + 1) % m]]);
        (u[0] - v[0]).hypot(u[1] - v[1])
    };
    let n_merged = (0..m).filter(|&s| merged(s)).count();
    let n_between = (0..m).filter(|&s| inside(s) && !merged(s)).count();
    assert!(
        n_merged >= 3 && n_between >= 4,
        "{n_merged} merged, {n_between} between"
    );
    let mut min_merged = f64::INFINITY;
    for s in 0..m {
        if !inside(s) {
            assert_eq!(a(s), 1.0, "outside the bottom part α = 1");
        } else if merged(s) {
            assert!((lo..=hi).contains(&a(s)));
            min_merged = min_merged.min(a(s));
            // run ends are at α = 0.2
            if !merged(s + m - 1) || !merged(s + 1) {
                assert!((a(s) - hi).abs() <= 1e-12, "end α {}", a(s));
            }
        }
    }
    assert!(min_merged <= lo + (hi - lo) * 0.35, "middle α {min_merged}");
    // walking off a run end to the border, α rises with one slope per unit arclength up to
    // α = 1 at the first vertex outside the bottom part
    for dir in [1usize, m - 1] {
        let end = (0..m)
            .find(|&s| merged(s) && !merged(s + dir))
            .expect("a run end");
        let mut s = end;
        let mut slopes = Vec::new();
        while inside(s + dir) {
            let (t, u) = (s % m, (s + dir) % m);
            let len = if dir == 1 { seg(t) } else { seg(u) };
            slopes.push((a(u) - a(t)) / len);
            s = u;
        }
        let (t, u) = (s % m, (s + dir) % m);
        let len = if dir == 1 { seg(t) } else { seg(u) };
        slopes.push((a(u) - a(t)) / len);
        assert_eq!(a(u), 1.0);
        assert!(slopes.len() >= 2);
        for w in slopes.windows(2) {
            assert!(
                (w[0] - w[1]).abs() <= 1e-9 * w[0].abs(),
                "slopes {slopes:?}"
            );
            assert!(w[0] > 0.0);
        }
    }
    // the option: smoothstep ramps give α no step at the run ends
    let o2 = ReliefOptions {
        alpha: AlphaRule::Smoothstep(12.0),
        ..ReliefOptions::default()
    };
    let (_, _, c2, _) = build_geometry(&parts, &ann, &o2).unwrap();
    assert_ne!(c2.alpha[1], cons.alpha[1]);
}

/// The paper's non-linear energy on one disk with f = 0 on the whole outline (B empty):
/// its minimum is E = 0 at f² = the Dirichlet Poisson solution (the hemisphere) and
/// g = const, so h is the hemisphere (Eq. 1–2).
#[test]
fn paper_energy_inflates_a_disk_to_a_hemisphere() {
    let (c, rr) = ([70.0, 70.0], 50.0);
    let parts = vec![ellipse_mask("disk", 140, 140, c, [rr, rr])];
    let ann = Annotation::from_ron(r#"(order: ["disk"])"#).unwrap();
    let r = reconstruct(&parts, &ann, &ReliefOptions::default()).unwrap();
    // start off the minimum: h = 0
    let h0 = vec![0.0; r.h.len()];
    let nl = solve_paper(
        &r.mesh,
        &r.constraints,
        &r.merges,
        &r.c,
        &r.d,
        &h0,
        operators::MassKind::Voronoi,
        &PaperOptions::default(),
        &|_, _| {},
    )
    .unwrap();
    assert!(nl.converged, "{nl:?}");
    assert!(
        nl.energy <= 1e-8 * nl.energy_start,
        "{} from {}",
        nl.energy,
        nl.energy_start
    );
    // the same hemisphere as the Dirichlet inflation (Eq. 7–8, discretely exact)
    let f = &r.inflation[0];
    let fmax = f.iter().fold(0.0f64, |a, &b| a.max(b));
    let dev = nl.f[0]
        .iter()
        .zip(f)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(dev <= 1e-4 * fmax, "f off the Poisson inflation by {dev}");
    // on the hemisphere up to the traced outline's offset (see the base-plane test)
    let worst = r.mesh.parts[0]
        .vertices
        .iter()
        .zip(&nl.f[0])
        .filter(|(v, _)| (v[0] - c[0]).hypot(v[1] - c[1]) <= 0.9 * rr)
        .map(|(v, f)| (f - (rr * rr - (v[0] - c[0]).powi(2) - (v[1] - c[1]).powi(2)).sqrt()).abs())
        .fold(0.0, f64::max);
    assert!(
        worst <= 2.3 * 1.25,
        "hemisphere error {worst} px at ρ ≤ 0.9 R"
    );
    // h = f + const
    let g: Vec<f64> = (0..f.len())
        .map(|i| nl.h[r.constraints.weld[i]] - nl.f[0][i])
        .collect();
    let spread = g.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b))
        - g.iter().fold(f64::INFINITY, |a, &b| a.min(b));
    assert!(spread <= 1e-4 * fmax, "g not flat: {spread}");
}

/// Hard depth conditions: on the generated drawings the converged solution meets C≤/C≥
/// to 1e-6 px, reports its convergence, and the progress callback counts iterations
/// against a fixed cap.
#[test]
fn paper_energy_meets_depth_conditions() {
    for d in [synth::snowman(0.8), synth::bunny(0.8)] {
        let r = reconstruct(&d.parts, &d.annotation, &ReliefOptions::default()).unwrap();
        let seen = std::sync::Mutex::new(Vec::new());
        let nl = solve_paper(
            &r.mesh,
            &r.constraints,
            &r.merges,
            &r.c,
            &r.d,
            &r.h,
            operators::MassKind::Voronoi,
            &PaperOptions::default(),
            &|a, b| seen.lock().unwrap().push((a, b)),
        )
        .unwrap();
        assert!(nl.converged, "{}: {nl:?}", d.name);
        assert!(nl.max_violation <= 1e-6, "{}: {}", d.name, nl.max_violation);
        let hp = shift::unweld(&nl.h, &r.constraints);
        assert!(metrics::max_constraint_violation(&hp, &r.constraints) <= 1e-6);
        assert!(nl.energy < nl.energy_start, "{}", d.name);
        let seen = seen.into_inner().unwrap();
        assert!(seen.len() as u64 > nl.iterations.min(2));
        let total = seen[0].1;
        assert!(seen.iter().all(|&(_, t)| t == total));
        assert!(seen.windows(2).all(|w| w[1].0 >= w[0].0));
        assert_eq!(seen.last().copied(), Some((total, total)));
    }
}

/// The paper's non-linear solve gives the same bits at 1 and 2 threads.
#[test]
fn paper_energy_is_deterministic_across_thread_counts() {
    let d = synth::fish(0.8);
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap()
            .install(|| {
                let r = reconstruct(&d.parts, &d.annotation, &ReliefOptions::default()).unwrap();
                let nl = solve_paper(
                    &r.mesh,
                    &r.constraints,
                    &r.merges,
                    &r.c,
                    &r.d,
                    &r.h,
                    operators::MassKind::Voronoi,
                    &PaperOptions::default(),
                    &|_, _| {},
                )
                .unwrap();
                nl.h.iter().map(|v| v.to_bits()).collect::<Vec<u64>>()
            })
    };
    assert_eq!(run(1), run(2));
}
