//! Reconstructs the authored hand-drawn characters (`data/<char>/`, see
//! `author_characters.rs`) and writes textured and shaded previews, OBJ and timings.
//! `cargo run --release -p inkgraph-relief --example bench_characters -- [OUT_DIR] [char ...]`
use inkgraph_relief::*;
use std::time::Instant;

fn save(img: &inkgraph_raster::Raster, path: &std::path::Path) {
    img.to_dynamic().save(path).expect("write png");
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let out = std::path::PathBuf::from(args.get(1).cloned().unwrap_or("relief_chars".into()));
    let chars: Vec<String> = if args.len() > 2 {
        args[2..].to_vec()
    } else {
        vec!["char1".into(), "char2".into()]
    };
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    std::fs::create_dir_all(&out).expect("out dir");
    for c in &chars {
        let dir = data.join(c);
        let (parts, ann) = annotation::load_parts_dir(&dir).expect("character");
        let tex = image::open(dir.join("texture.png"))
            .expect("texture")
            .to_rgb8();
        let texture = inkgraph_raster::Raster::from_dynamic(&image::DynamicImage::ImageRgb8(tex));
        let (w, h) = (parts[0].width, parts[0].height);
        let opts = ReliefOptions::default();
        let mut times = Vec::new();
        let mut r = None;
        for _ in 0..3 {
            let t = Instant::now();
            r = Some(reconstruct(&parts, &ann, &opts).expect("reconstruct"));
            times.push(t.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let r = r.expect("result");
        let base = reconstruct_baseline(&r, w, h, 10.0).expect("baseline");
        let hp = shift::unweld(&r.h, &r.constraints);
        println!(
            "{c}: {} vertices, median {:.3} s, violation {:.1e}, active {}, seam max/mean deg unified {:.1}/{:.1} baseline {:.1}/{:.1} (every seam edge: {:.1}/{:.1} vs {:.1}/{:.1})",
            r.relief.positions.len(),
            times[1],
            metrics::max_constraint_violation(&hp, &r.constraints),
            r.qp.active,
            metrics::seam_sharpness(&r.relief).0,
            metrics::seam_sharpness(&r.relief).1,
            metrics::seam_sharpness(&base).0,
            metrics::seam_sharpness(&base).1,
            metrics::seam_sharpness_all(&r.relief).0,
            metrics::seam_sharpness_all(&r.relief).1,
            metrics::seam_sharpness_all(&base).0,
            metrics::seam_sharpness_all(&base).1,
        );
        let l = [0.4, 0.5, 1.0];
        save(
            &render::render(&r.relief, render::View::Front, l, 384, Some(&texture)),
            &out.join(format!("{c}_textured.png")),
        );
        save(
            &render::render(&r.relief, render::View::Front, l, 384, None),
            &out.join(format!("{c}_front.png")),
        );
        save(
            &render::render(&r.relief, render::View::Side, l, 384, None),
            &out.join(format!("{c}_side.png")),
        );
        save(
            &render::render(&base, render::View::Front, l, 384, None),
            &out.join(format!("{c}_baseline_front.png")),
        );
        std::fs::write(out.join(format!("{c}.obj")), export::to_obj(&r.relief)).expect("obj");
    }
}
