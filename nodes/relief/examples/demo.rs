//! Runs the pipeline on the generated drawings and writes previews, OBJ and glTF.
//! `cargo run --release -p inkgraph-relief --example demo -- [out_dir]`
use inkgraph_relief::*;
use std::time::Instant;

fn save(img: &inkgraph_raster::Raster, path: &std::path::Path) {
    img.to_dynamic().save(path).expect("write png");
}

fn main() {
    let out = std::path::PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "relief_out".into()),
    );
    std::fs::create_dir_all(&out).expect("out dir");
    for d in synth::all(1.0) {
        let t = Instant::now();
        let (w, h) = (d.parts[0].width, d.parts[0].height);
        let r =
            reconstruct(&d.parts, &d.annotation, &ReliefOptions::default()).expect("reconstruct");
        let dt = t.elapsed().as_secs_f64();
        let base = reconstruct_baseline(&r, w, h, 10.0).expect("baseline");
        let (nl, nlm) =
            reconstruct_nonlinear(&r, w, h, &nonlinear::NonlinearOptions::default()).expect("nl");
        let (s_u, m_u) = metrics::seam_sharpness(&r.relief);
        let (s_b, m_b) = metrics::seam_sharpness(&base);
        let (s_n, m_n) = metrics::seam_sharpness(&nlm);
        let hp = shift::unweld(&r.h, &r.constraints);
        println!(
            "{}: {} verts, {:.3}s, qp {:?}, viol {:.2e}; seam max/mean deg: unified {:.1}/{:.1} nonlinear {:.1}/{:.1} baseline {:.1}/{:.1}; nl-vs-approx {:.4} ({} it, {} restarts)",
            d.name,
            r.relief.positions.len(),
            dt,
            r.qp.used_clarabel,
            metrics::max_constraint_violation(&hp, &r.constraints),
            s_u, m_u, s_n, m_n, s_b, m_b,
            metrics::mean_rel_difference(&nl.h, &r.h),
            nl.iterations, nl.restarts
        );
        save(
            &render::render(&r.relief, render::View::Front, [0.4, 0.5, 1.0], 256, None),
            &out.join(format!("{}_front.png", d.name)),
        );
        save(
            &render::render(&r.relief, render::View::Side, [0.4, 0.5, 1.0], 256, None),
            &out.join(format!("{}_side.png", d.name)),
        );
        save(
            &render::render(&base, render::View::Front, [0.4, 0.5, 1.0], 256, None),
            &out.join(format!("{}_baseline_front.png", d.name)),
        );
        save(
            &render::light_sweep(&r.relief, 8, 4, 128, None),
            &out.join(format!("{}_sweep.png", d.name)),
        );
        std::fs::write(
            out.join(format!("{}.obj", d.name)),
            export::to_obj(&r.relief),
        )
        .expect("obj");
        std::fs::write(
            out.join(format!("{}.gltf", d.name)),
            export::to_gltf(&r.relief, None),
        )
        .expect("gltf");
    }
}
