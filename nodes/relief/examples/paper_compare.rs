//! The seam comparison of issue 17 and the pits of Fig. 4/5/9: on the held-out generated
//! drawings (`synth::held_out_all`, which chose no width or threshold), the tuned ones
//! (snowman, bunny, fish) and the characters char1, char2, for QP (paper), QP (diffused),
//! non-linear (paper), non-linear (ritz) and Ink-and-Ray: seam sharpness over every seam
//! edge and away from the silhouette (max / mean degrees), pits near B, timings; light
//! sweeps side by side in OUT_DIR.
//! `cargo run --release -p inkgraph-relief --example paper_compare -- OUT_DIR [--pits] [names...]`
use inkgraph_relief::nonlinear_paper::{solve_paper, PaperOptions};
use inkgraph_relief::*;
use std::time::Instant;

fn save(img: &inkgraph_raster::Raster, path: &std::path::Path) {
    img.to_dynamic().save(path).expect("write png");
}

fn drawings(names: &[String]) -> Vec<(String, Vec<PartMask>, Annotation)> {
    let mut out = Vec::new();
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    for d in synth::held_out_all(1.0).into_iter().chain(synth::all(1.0)) {
        out.push((d.name, d.parts, d.annotation));
    }
    for c in ["char1", "char2"] {
        let (p, a) = annotation::load_parts_dir(&data.join(c)).expect("character");
        out.push((c.to_string(), p, a));
    }
    out.retain(|d| names.is_empty() || names.contains(&d.0));
    out
}

fn row(name: &str, method: &str, m: &ReliefMesh, extra: &str) {
    let (fm, fa) = metrics::seam_sharpness(m);
    let (am, aa) = metrics::seam_sharpness_all(m);
    println!("| {name} | {method} | {am:.1} / {aa:.1} | {fm:.1} / {fa:.1} | {extra} |");
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = std::path::PathBuf::from(args.first().cloned().unwrap_or("paper_compare".into()));
    let pits_only = args.iter().any(|a| a == "--pits");
    let names: Vec<String> = args
        .iter()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .cloned()
        .collect();
    std::fs::create_dir_all(&out).expect("out dir");
    println!("| drawing | method | every seam edge max / mean (°) | away from silhouette max / mean (°) | notes |");
    println!("|---|---|---|---|---|");
    for (name, parts, ann) in drawings(&names) {
        let (w, h) = (parts[0].width, parts[0].height);
        let opts = ReliefOptions::default();
        let r = reconstruct(&parts, &ann, &opts).expect("reconstruct");
        let mut sweeps = Vec::new();
        let pit = |m: &ReliefMesh| {
            let p = pits::pits_near_b(m, &r.mesh, &r.constraints, 10.0, 0.5);
            format!(
                "pits {} ({} vertices, deepest {:.2} px)",
                p.count, p.vertices, p.deepest
            )
        };
        let nl_paper = |lb: f64| {
            let t = Instant::now();
            let po = PaperOptions {
                lambda_bnd: lb,
                ..Default::default()
            };
            let nl = solve_paper(
                &r.mesh,
                &r.constraints,
                &r.merges,
                &r.c,
                &r.d,
                &r.h,
                opts.mass,
                &po,
                &|_, _| {},
            )
            .expect("paper");
            let dt = t.elapsed().as_secs_f64();
            let m = seamless::seamless_mesh(&r.mesh, &r.constraints, &nl.h, &r.merges, w, h);
            let note = format!(
                "λ_bnd {lb}: {:.2} s, {} it, {} rounds, conv {}, |∇| {:.1e}, E {:.4e} → {:.4e}, viol {:.1e}, {}",
                dt,
                nl.iterations,
                nl.rounds,
                nl.converged,
                nl.gradient_norm,
                nl.energy_start,
                nl.energy,
                nl.max_violation,
                pit(&m)
            );
            (m, note)
        };
        let (m100, n100) = nl_paper(100.0);
        let (m001, n001) = nl_paper(0.01);
        if pits_only {
            row(&name, "non-linear (paper), λ_bnd 100", &m100, &n100);
            row(&name, "non-linear (paper), λ_bnd 0.01", &m001, &n001);
            save(
                &render::light_sweep(&m100, 4, 4, 192, None),
                &out.join(format!("{name}_pits_100.png")),
            );
            save(
                &render::light_sweep(&m001, 4, 4, 192, None),
                &out.join(format!("{name}_pits_001.png")),
            );
            continue;
        }
        row(&name, "QP (paper)", &r.relief, &pit(&r.relief));
        sweeps.push(("qp_paper", r.relief.clone()));
        let od = ReliefOptions {
            linear_term: shift::LinearForm::Diffused(shift::SEAM_DIFFUSION),
            ..ReliefOptions::default()
        };
        let rd = reconstruct(&parts, &ann, &od).expect("diffused");
        row(&name, "QP (diffused 7 px)", &rd.relief, &pit(&rd.relief));
        sweeps.push(("qp_diffused", rd.relief.clone()));
        row(&name, "non-linear (paper)", &m001, &n001);
        sweeps.push(("nl_paper", m001));
        let t = Instant::now();
        let (nl, mr) = reconstruct_nonlinear(&rd, w, h, &nonlinear::NonlinearOptions::default())
            .expect("ritz");
        let note = format!(
            "{:.2} s, {} it, conv {}, {}",
            t.elapsed().as_secs_f64(),
            nl.iterations,
            nl.converged,
            pit(&mr)
        );
        row(&name, "non-linear (ritz)", &mr, &note);
        sweeps.push(("nl_ritz", mr));
        let base = reconstruct_baseline(&r, w, h, 10.0).expect("baseline");
        row(&name, "Ink-and-Ray", &base, &pit(&base));
        sweeps.push(("inkandray", base));
        // one row per method, 4 light directions each
        let tiles: Vec<inkgraph_raster::Raster> = sweeps
            .iter()
            .map(|(_, m)| render::light_sweep(m, 4, 4, 160, None))
            .collect();
        let (tw, th) = (tiles[0].width, tiles[0].height);
        let mut sheet = inkgraph_raster::Raster {
            width: tw,
            height: th * tiles.len(),
            channels: 3,
            data: Vec::with_capacity(tw * th * tiles.len() * 3),
        };
        for t in &tiles {
            sheet.data.extend_from_slice(&t.data);
        }
        save(&sheet, &out.join(format!("{name}_sweep.png")));
        let _ = n100;
    }
}
