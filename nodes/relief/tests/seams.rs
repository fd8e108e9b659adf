//! Seams, part shapes and the non-linear reference on the generated drawings (issue #4
//! accuracy items): seam sharpness against the Ink-and-Ray baseline, parts not tilted by
//! the QP's linear term, the QP linear map and its adjoint, the non-linear solve against
//! the QP approximation and the λ_bnd ablation.
use inkgraph_relief::nonlinear::NonlinearOptions;
use inkgraph_relief::*;
use proptest::prelude::*;

/// The former defaults the Ritz non-linear form and these regressions were built on: the
/// diffused QP linear term (7 px), a 0.5 px margin and smoothstep α ramps over 12 px.
fn former() -> ReliefOptions {
    ReliefOptions {
        margin: 0.5,
        linear_term: shift::LinearForm::Diffused(shift::SEAM_DIFFUSION),
        alpha: constraints::AlphaRule::Smoothstep(12.0),
        ..ReliefOptions::default()
    }
}

// The former `every_drawing_seams_smoother_than_baseline` and
// `seams_smoother_than_baseline_at_other_mesh_sizes` asserted unified < baseline on the
// very drawings the diffusion width (7 px) was picked on; removed (issue 17). The
// held-out comparison is `examples/paper_compare.rs` (nodes/relief/README.md).

/// Why the seam metric leaves out the silhouette: one part, smoothly inflated (no seam at
/// all), shaped like two overlapping disks. The dihedral angles of the edges at its two
/// reflex corners exceed 40°, more than any seam of the baseline away from the silhouette.
#[test]
fn one_smooth_part_is_sharp_at_its_reflex_corners() {
    let (w, h) = (220usize, 200usize);
    let mut data = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            data[y * w + x] =
                (px - 80.0).hypot(py - 100.0) <= 35.0 || (px - 130.0).hypot(py - 100.0) <= 35.0;
        }
    }
    let parts = vec![PartMask {
        name: "peanut".into(),
        width: w,
        height: h,
        data,
    }];
    let ann = Annotation {
        order: vec!["peanut".into()],
        ..Default::default()
    };
    let r = reconstruct(&parts, &ann, &former()).unwrap();
    let mut m = r.relief.clone();
    // reflex corners at (105, 100 ± 24.5) in the image, y up in 3D
    let near =
        |p: [f64; 3]| (p[0] - 105.0).abs() < 3.0 && ((-p[1] - 100.0).abs() - 24.5).abs() < 3.0;
    let ef = seamless::edge_faces(&m);
    let mut at_corners: Vec<[usize; 2]> = ef
        .iter()
        .filter(|(e, fs)| fs.len() == 2 && e.iter().any(|&v| near(m.positions[v])))
        .map(|(e, _)| *e)
        .collect();
    at_corners.sort_unstable();
    assert!(at_corners.len() >= 4);
    m.seam_edges = at_corners;
    let (mx, _) = metrics::seam_sharpness_all(&m);
    println!("smooth part: largest dihedral at its reflex corners {mx:.1} deg");
    assert!(mx > 40.0, "{mx}");
}

fn tilts(r: &ReliefResult) -> Vec<(String, f64, f64)> {
    let hp = shift::unweld(&r.h, &r.constraints);
    let km = seamless::kept_masses(&r.mesh, &r.merges, operators::MassKind::Voronoi);
    r.mesh
        .parts
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let mut ata = nalgebra::Matrix3::<f64>::zeros();
            let mut atb = nalgebra::Vector3::<f64>::zeros();
            for (i, v) in p.vertices.iter().enumerate() {
                let row = nalgebra::Vector3::new(1.0, v[0], v[1]);
                ata += km[k][i] * row * row.transpose();
                atb += km[k][i] * row * (hp[k][i] - r.inflation[k][i]);
            }
            let s = ata.lu().solve(&atb).unwrap();
            (p.name.clone(), s[1], s[2])
        })
        .collect()
}

#[test]
fn snowman_parts_are_shifted_not_tilted() {
    // regression (side views showed parts bent backwards): dropping the merge-line flux
    // and spreading the compensating source over the whole mesh tilted the snowman's
    // parts by up to 0.42 px/px (the bottom ball's lower half 20 px back); a part that
    // continues its bottom part may follow its slope a little, no more
    let d = synth::snowman(1.0);
    let r = reconstruct(&d.parts, &d.annotation, &former()).unwrap();
    for (name, sx, sy) in tilts(&r) {
        println!("{name}: tilt of h - f: {sx:.3} x, {sy:.3} y");
        assert!(sx.hypot(sy) < 0.15, "{name}: tilted {sx:.3}, {sy:.3}");
    }
}

#[test]
fn no_inequality_against_covered_vertices() {
    // regression: the bottom part's outline under a merging top part gave inequalities
    // against vertices that are not in the seamless mesh (their height pinned to the
    // unshifted f by the tie-breaker), which pushed the top parts up in bumps
    for d in synth::all(1.0) {
        let r = reconstruct(&d.parts, &d.annotation, &former()).unwrap();
        let km = seamless::kept_masses(&r.mesh, &r.merges, operators::MassKind::Voronoi);
        for q in &r.constraints.inequalities {
            for g in [q.front, q.back] {
                let (p, i) = r.constraints.locate(g);
                assert!(km[p][i] > 0.0, "{}: row on a covered vertex", d.name);
            }
        }
    }
}

fn small_problem() -> (ReliefResult, Vec<sparse::Csc>, Vec<Vec<f64>>) {
    let d = synth::bunny(0.6);
    let mut opts = ReliefOptions::default();
    opts.mesh.max_area = 30.0;
    let r = reconstruct(&d.parts, &d.annotation, &opts).unwrap();
    let lap = seamless::seamless_laplacians(&r.mesh, &r.merges);
    let km = seamless::kept_masses(&r.mesh, &r.merges, opts.mass);
    (r, lap, km)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(8))]
    /// `Bᵀ` is the adjoint of `B` (the non-linear gradient relies on it), checked against
    /// the naive inner products for the diffused and the line-source (w = 0) variants.
    #[test]
    fn linear_term_adjoint(seed in 0u64..1000, width in prop_oneof![Just(0.0), 3.0..15.0f64]) {
        use rand::{Rng, SeedableRng};
        let (r, lap, km) = small_problem();
        let b = shift::LinearTerm::new(&r.ops, &lap, &km, &r.constraints, width);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let u: Vec<Vec<f64>> = r.ops.iter().map(|o| (0..o.m.len()).map(|_| rng.gen_range(-1.0..1.0)).collect()).collect();
        let y: Vec<f64> = (0..r.constraints.n_welded).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let bu = b.apply(&r.ops, &r.constraints, &u);
        let bty = b.apply_t(&r.ops, &r.constraints, &y);
        let lhs: f64 = bu.iter().zip(&y).map(|(a, b)| a * b).sum();
        let rhs: f64 = bty.iter().zip(&u).map(|(a, b)| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>()).sum();
        prop_assert!((lhs - rhs).abs() <= 1e-9 * (1.0 + lhs.abs()), "{lhs} vs {rhs}");
    }
}

#[test]
fn linear_term_matches_naive_assembly() {
    // w = 0: B f is the plain kept-triangle form Σ_k P_kᵀ (L_k f_k + ε M_k f_k), projected
    let (r, lap, km) = small_problem();
    let b = shift::LinearTerm::new(&r.ops, &lap, &km, &r.constraints, 0.0);
    let got = b.apply(&r.ops, &r.constraints, &r.inflation);
    let mut want = vec![0.0; r.constraints.n_welded];
    let mut mass = vec![0.0; r.constraints.n_welded];
    for k in 0..r.ops.len() {
        let lf = lap[k].mul_vec(&r.inflation[k]);
        for i in 0..lf.len() {
            let g = r.constraints.weld[r.constraints.offsets[k] + i];
            want[g] += lf[i] + shift::TIE_BREAK * r.ops[k].m[i] * r.inflation[k][i];
            mass[g] += km[k][i];
        }
    }
    // the kept form has no net source on the component but the tie-breaker's, which the
    // projection spreads by mass: compare after removing it from `want` the same way
    let net: f64 = want.iter().sum();
    let total: f64 = mass.iter().sum();
    let scale = want.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for g in 0..want.len() {
        let w = want[g] - net * mass[g] / total;
        assert!((got[g] - w).abs() <= 1e-9 * scale, "{g}: {} vs {w}", got[g]);
    }
}

fn nl_opts() -> NonlinearOptions {
    NonlinearOptions::default()
}

/// The non-linear reference is converged: every penalty round stops at its tolerance, a
/// 10⁶× tighter tolerance (run to the limit of floating point) moves h by < 1e-4 of max h
/// and lowers the energy by < 1e-9 of it, and the result's energy is below the QP start's.
/// Regression: the unpreconditioned L-BFGS stopped at its 4 × 300 cap with h still 1–2 %
/// of max h away, so the reported |h_nl − h_qp| was about half the converged one.
#[test]
fn nonlinear_reference_is_converged() {
    for d in synth::all(1.0) {
        let (w, h) = (d.parts[0].width, d.parts[0].height);
        let r = reconstruct(&d.parts, &d.annotation, &former()).unwrap();
        let (nl, _) = reconstruct_nonlinear(&r, w, h, &nl_opts()).unwrap();
        assert!(nl.converged, "{}: {} iterations", d.name, nl.iterations);
        let tight = NonlinearOptions {
            tolerance: nl_opts().tolerance * 1e-6,
            ..nl_opts()
        };
        let (nt, _) = reconstruct_nonlinear(&r, w, h, &tight).unwrap();
        let moved = metrics::mean_rel_difference(&nl.h, &nt.h);
        assert!(moved < 1e-4, "{}: h moves {moved} more", d.name);
        assert!(
            nl.energy - nt.energy < 1e-9 * nl.energy.abs(),
            "{}: {} vs {}",
            d.name,
            nl.energy,
            nt.energy
        );
        // zero iterations (the start's energy) is an upper bound
        let start = NonlinearOptions {
            max_iters: 0,
            ..nl_opts()
        };
        let (n0, _) = reconstruct_nonlinear(&r, w, h, &start).unwrap();
        assert!(
            nl.energy < n0.energy,
            "{}: {} vs start {}",
            d.name,
            nl.energy,
            n0.energy
        );
        assert!(!n0.converged, "{}: the start is not the minimum", d.name);
    }
}

#[test]
fn nonlinear_close_to_approximation() {
    for d in synth::all(1.0) {
        let (w, h) = (d.parts[0].width, d.parts[0].height);
        let r = reconstruct(&d.parts, &d.annotation, &former()).unwrap();
        let (nl, m) = reconstruct_nonlinear(&r, w, h, &nl_opts()).unwrap();
        let diff = metrics::mean_rel_difference(&nl.h, &r.h);
        println!(
            "{}: mean |h_nonlinear - h_approx| / max h = {diff:.4} ({} iterations); seam {:.1} deg",
            d.name,
            nl.iterations,
            metrics::seam_sharpness(&m).0
        );
        assert!(diff.is_finite() && diff < 0.05, "{}: {diff}", d.name);
        assert!(diff > 0.0, "{}: the non-linear solve did not move", d.name);
    }
}

#[test]
fn small_lambda_bnd_releases_outlines() {
    // ablation graphs/ablations/relief_pits.ron: with λ_bnd = 0.01 on every outline the
    // profile is no longer held at depth there (Robin α ≈ 0.01: a plateau), so the parts
    // hardly rise above their outlines; with λ_bnd = 100 they are semi-elliptic domes
    let d = synth::snowman(1.0);
    let (w, h) = (d.parts[0].width, d.parts[0].height);
    let r = reconstruct(&d.parts, &d.annotation, &former()).unwrap();
    let rise = |lb: f64| -> Vec<f64> {
        let o = NonlinearOptions {
            lambda_bnd: lb,
            ..nl_opts()
        };
        let (nl, _) = reconstruct_nonlinear(&r, w, h, &o).unwrap();
        let hp = shift::unweld(&nl.h, &r.constraints);
        r.mesh
            .parts
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let on_b: std::collections::HashSet<usize> = p.boundary.iter().copied().collect();
                let mean = |f: &dyn Fn(usize) -> bool| {
                    let v: Vec<f64> = (0..p.vertices.len())
                        .filter(|&i| f(i))
                        .map(|i| hp[k][i])
                        .collect();
                    v.iter().sum::<f64>() / v.len() as f64
                };
                mean(&|i| !on_b.contains(&i)) - mean(&|i| on_b.contains(&i))
            })
            .collect()
    };
    let (held, free) = (rise(100.0), rise(0.01));
    for k in 0..held.len() {
        println!(
            "{}: interior above outline {:.1} px (λ_bnd 100) vs {:.1} px (λ_bnd 0.01)",
            r.mesh.parts[k].name, held[k], free[k]
        );
        assert!(held[k] > 10.0, "part {k}: {}", held[k]);
        assert!(
            free[k] < 0.6 * held[k],
            "part {k}: {} vs {}",
            free[k],
            held[k]
        );
    }
}

fn character(c: &str) -> (ReliefResult, usize, usize) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(c);
    let (parts, ann) = annotation::load_parts_dir(&dir).unwrap();
    let r = reconstruct(&parts, &ann, &former()).unwrap();
    (r, parts[0].width, parts[0].height)
}

/// Depth range of h relative to the QP's: (lowest_nl − lowest_qp) / QP depth span.
fn sinks_below_qp(nl: &[f64], qp: &[f64]) -> f64 {
    let lo = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo(qp) - lo(nl)) / (hi(qp) - lo(qp))
}

/// The real characters (part masks authored from `../shared/data/characters/`) converge
/// too. Regression: with a plain Armijo test char1's first round stalled at a decrement
/// 5× above the tolerance, where f's decrease is below its rounding; the approximate
/// Wolfe points of the line search carry it to the tolerance.
#[test]
fn nonlinear_converges_on_the_real_characters() {
    for c in ["char1", "char2"] {
        let (r, w, h) = character(c);
        let (nl, _) = reconstruct_nonlinear(&r, w, h, &nl_opts()).unwrap();
        let diff = metrics::mean_rel_difference(&nl.h, &r.h);
        println!(
            "{c}: {} iterations, mean |h_nl - h_qp| / max h = {diff:.4}, sinks {:.3} of the QP's depth span below it",
            nl.iterations,
            sinks_below_qp(&nl.h, &r.h)
        );
        assert!(
            nl.converged,
            "{c}: {} iterations, {} restarts",
            nl.iterations, nl.restarts
        );
        assert!(diff > 0.0 && diff < 0.1, "{c}: {diff}");
        assert!(sinks_below_qp(&nl.h, &r.h) < 0.1, "{c}");
    }
}

/// With the paper's E_shift (`seam_diffusion` 0: Σ_k ½ (P_k h − f_k)ᵀ L_k (P_k h − f_k),
/// positive semi-definite) char2's relief stays within the QP's depth range.
#[test]
fn paper_shift_energy_keeps_char2_bounded() {
    let (r, w, h) = character("char2");
    let o = NonlinearOptions {
        seam_diffusion: 0.0,
        ..nl_opts()
    };
    let (nl, _) = reconstruct_nonlinear(&r, w, h, &o).unwrap();
    assert!(nl.converged);
    let (diff, sink) = (
        metrics::mean_rel_difference(&nl.h, &r.h),
        sinks_below_qp(&nl.h, &r.h),
    );
    assert!(diff < 0.1 && sink < 0.1, "{diff} {sink}");
}

/// Regression: with the QP's diffused merge-line flux the shift form
/// ½hᵀQh − hᵀBf + ½Σ f_kᵀL_k f_k is not positive semi-definite (B ≠ Σ P_kᵀ L_k), and once
/// the solve converged it drove h 1200 px down at char2's torso–head junction (QP: −38 px;
/// 17.6 QP depth spans below it). The completion ½fᵀ(BᵀQ⁻¹B − B₀ᵀQ⁻¹B₀)f makes it bounded.
#[test]
fn diffused_shift_energy_keeps_char2_bounded() {
    let (r, w, h) = character("char2");
    let (nl, _) = reconstruct_nonlinear(&r, w, h, &nl_opts()).unwrap();
    let sink = sinks_below_qp(&nl.h, &r.h);
    assert!(sink < 0.1, "h sinks {sink} of the QP's depth span below it");
}
