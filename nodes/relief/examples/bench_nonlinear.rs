//! Non-linear unified energy (paper §3.4) against the QP approximation.
//!
//! `bench_nonlinear [--drawings] [--pits OUT_DIR] [--bench SCALE AREA]`
//! - `--drawings`: per generated drawing, mean |h_nl − h_qp| / max h, seam sharpness of
//!   the QP, non-linear and Ink-and-Ray results, iterations, time;
//! - `--pits OUT`: λ_bnd 100 vs 0.01 on the snowman: pit count/depth and renders;
//! - `--bench SCALE AREA`: median of 3 non-linear solves of the snowman at that size;
//! - `--converge [SCALE AREA]`: per generated drawing (default size and mesh), the default tolerance vs 10⁴× looser and
//!   10⁴× / 10¹⁰× tighter (the last runs to the limit of floating point): energy,
//!   iterations and how far h moves (is the reference converged?).
use inkgraph_relief::nonlinear::NonlinearOptions;
use inkgraph_relief::*;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn save(img: &inkgraph_raster::Raster, path: &std::path::Path) {
    img.to_dynamic().save(path).expect("write png");
}

fn drawings() {
    for d in synth::all(1.0) {
        let (w, h) = (d.parts[0].width, d.parts[0].height);
        let r = reconstruct(&d.parts, &d.annotation, &ReliefOptions::default()).expect("qp");
        let base = reconstruct_baseline(&r, w, h, 10.0).expect("baseline");
        let t = Instant::now();
        let (nl, m) = reconstruct_nonlinear(&r, w, h, &NonlinearOptions::default()).expect("nl");
        let dt = t.elapsed().as_secs_f64();
        println!(
            "{}: {} vertices, mean |h_nl - h_qp| / max h = {:.4}; seam max/mean deg: qp {:.1}/{:.1}, nonlinear {:.1}/{:.1}, ink-and-ray {:.1}/{:.1} (every seam edge: {:.1}, {:.1}, {:.1}); {} iterations, {} restarts, {:.2} s",
            d.name,
            r.relief.positions.len(),
            metrics::mean_rel_difference(&nl.h, &r.h),
            metrics::seam_sharpness(&r.relief).0,
            metrics::seam_sharpness(&r.relief).1,
            metrics::seam_sharpness(&m).0,
            metrics::seam_sharpness(&m).1,
            metrics::seam_sharpness(&base).0,
            metrics::seam_sharpness(&base).1,
            metrics::seam_sharpness_all(&r.relief).0,
            metrics::seam_sharpness_all(&m).0,
            metrics::seam_sharpness_all(&base).0,
            nl.iterations,
            nl.restarts,
            dt
        );
    }
}

fn pits(out: &std::path::Path) {
    std::fs::create_dir_all(out).expect("out dir");
    let d = synth::snowman(1.0);
    let (w, h) = (d.parts[0].width, d.parts[0].height);
    let r = reconstruct(&d.parts, &d.annotation, &ReliefOptions::default()).expect("qp");
    for lb in [100.0, 0.01] {
        let o = NonlinearOptions {
            lambda_bnd: lb,
            ..Default::default()
        };
        let (nl, m) = reconstruct_nonlinear(&r, w, h, &o).expect("nl");
        let p = metrics::pits(&m);
        // profile statistics per part: interior local minima of f̃ = g², smallest g
        for (k, part) in r.mesh.parts.iter().enumerate() {
            let g: Vec<f64> = nl.f[k].iter().map(|v| v * r.d[k]).collect();
            let mut nb: Vec<Vec<usize>> = vec![Vec::new(); g.len()];
            for t in &part.triangles {
                for s in 0..3 {
                    nb[t[s]].push(t[(s + 1) % 3]);
                    nb[t[(s + 1) % 3]].push(t[s]);
                }
            }
            let on_b: std::collections::HashSet<usize> = part.boundary.iter().copied().collect();
            let minima = (0..g.len())
                .filter(|&i| !on_b.contains(&i) && !nb[i].is_empty())
                .filter(|&i| nb[i].iter().all(|&j| g[j] * g[j] > g[i] * g[i]))
                .count();
            let gmin = g.iter().fold(f64::INFINITY, |a, &b| a.min(b));
            let gb = part.boundary.iter().map(|&i| g[i]).sum::<f64>() / part.boundary.len() as f64;
            let hp = shift::unweld(&nl.h, &r.constraints);
            let ho: Vec<f64> = part.boundary.iter().map(|&i| hp[k][i]).collect();
            let hi: Vec<f64> = (0..g.len())
                .filter(|i| !on_b.contains(i))
                .map(|i| hp[k][i])
                .collect();
            let mo = ho.iter().sum::<f64>() / ho.len() as f64;
            let mi = hi.iter().sum::<f64>() / hi.len().max(1) as f64;
            let imin = hi.iter().fold(f64::INFINITY, |a, &b| a.min(b));
            let omin = ho.iter().fold(f64::INFINITY, |a, &b| a.min(b));
            println!("    {}: profile minima {minima}, min g {gmin:.2}, mean outline g {gb:.2}; h outline mean {mo:.2} min {omin:.2}, interior mean {mi:.2} min {imin:.2}", part.name);
        }
        println!(
            "lambda_bnd {lb}: pits {} deepest {:.2} px, {} iterations, energy {:.6e}, h range {:.1}..{:.1}, mean |h - h_qp|/max h {:.4}",
            p.count,
            p.deepest,
            nl.iterations,
            nl.energy,
            nl.h.iter().fold(f64::INFINITY, |a, &b| a.min(b)),
            nl.h.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b)),
            metrics::mean_rel_difference(&nl.h, &r.h)
        );
        for (v, tag) in [(render::View::Front, "front"), (render::View::Side, "side")] {
            save(
                &render::render(&m, v, [0.4, 0.5, 1.0], 256, None),
                &out.join(format!("pits_lambda{lb}_{tag}.png")),
            );
        }
    }
}

fn converge(scale: f64, area: Option<f64>) {
    for d in synth::all(scale) {
        let (w, h) = (d.parts[0].width, d.parts[0].height);
        let mut ro = ReliefOptions::default();
        if let Some(a) = area {
            ro.mesh.max_area = a;
        }
        let r = reconstruct(&d.parts, &d.annotation, &ro).expect("qp");
        let mut runs = Vec::new();
        for factor in [1e4, 1.0, 1e-4, 1e-10] {
            let o = NonlinearOptions {
                tolerance: NonlinearOptions::default().tolerance * factor,
                ..NonlinearOptions::default()
            };
            let t = Instant::now();
            let (nl, _) = reconstruct_nonlinear(&r, w, h, &o).expect("nl");
            runs.push((factor, nl, t.elapsed().as_secs_f64()));
        }
        let longest = &runs.last().expect("ran").1;
        for (factor, nl, dt) in &runs {
            println!(
                "{} ({} vertices): tolerance x{:e}: energy {:.9e}, {} iterations, {} restarts, converged {}, {:.2} s; mean |h - h_qp| / max h = {:.5}, mean |h - h_longest| / max h = {:.5}",
                d.name,
                r.relief.positions.len(),
                factor,
                nl.energy,
                nl.iterations,
                nl.restarts,
                nl.converged,
                dt,
                metrics::mean_rel_difference(&nl.h, &r.h),
                metrics::mean_rel_difference(&nl.h, &longest.h),
            );
        }
    }
}

fn bench(scale: f64, area: f64) {
    let d = synth::snowman(scale);
    let mut opts = ReliefOptions::default();
    opts.mesh.max_area = area;
    let r = reconstruct(&d.parts, &d.annotation, &opts).expect("qp");
    let (w, h) = (d.parts[0].width, d.parts[0].height);
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..3 {
        let t = Instant::now();
        let (nl, _) = reconstruct_nonlinear(&r, w, h, &NonlinearOptions::default()).expect("nl");
        times.push(t.elapsed().as_secs_f64());
        last = Some(nl);
    }
    let nl = last.expect("ran");
    println!(
        "non-linear snowman x{scale} area {area}: {} vertices ({} unknowns), median {:.2} s of {:?}, {} iterations, {} restarts, mean |h_nl - h_qp| / max h = {:.4}",
        r.relief.positions.len(),
        r.constraints.offsets.last().copied().unwrap_or(0) + r.constraints.n_welded,
        median(times.clone()),
        times.iter().map(|t| format!("{t:.2}")).collect::<Vec<_>>(),
        nl.iterations,
        nl.restarts,
        metrics::mean_rel_difference(&nl.h, &r.h)
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--drawings") {
        drawings();
    }
    if let Some(i) = args.iter().position(|a| a == "--pits") {
        pits(std::path::Path::new(
            args.get(i + 1).map(String::as_str).unwrap_or("pits_out"),
        ));
    }
    if let Some(i) = args.iter().position(|a| a == "--converge") {
        let s = args.get(i + 1).and_then(|v| v.parse().ok()).unwrap_or(1.0);
        converge(s, args.get(i + 2).and_then(|v| v.parse().ok()));
    }
    if let Some(i) = args.iter().position(|a| a == "--bench") {
        let s = args.get(i + 1).and_then(|v| v.parse().ok()).unwrap_or(2.6);
        let a = args.get(i + 2).and_then(|v| v.parse().ok()).unwrap_or(4.0);
        bench(s, a);
    }
}
