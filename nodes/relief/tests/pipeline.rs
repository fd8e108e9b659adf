//! End-to-end checks on the generated drawings.
use inkgraph_relief::*;

#[test]
fn generated_drawings_reconstruct() {
    for d in synth::all(1.0) {
        let (w, h) = (d.parts[0].width, d.parts[0].height);
        let r = reconstruct(&d.parts, &d.annotation, &ReliefOptions::default()).unwrap();
        let hp = shift::unweld(&r.h, &r.constraints);
        let viol = metrics::max_constraint_violation(&hp, &r.constraints);
        assert!(viol <= 1e-8, "{}: violation {viol}", d.name);
        assert!(!r.relief.seam_edges.is_empty(), "{}: no seam", d.name);
        // regression (flux across merge lines in the QP's linear term, kept in the
        // `diffused` option with the former margin and α ramps it was measured with):
        // before the fix the unified seams were sharper than 56° (snowman), 112° (bunny),
        // 61° (fish), every seam edge counted
        let od = ReliefOptions {
            margin: 0.5,
            linear_term: shift::LinearForm::Diffused(shift::SEAM_DIFFUSION),
            alpha: constraints::AlphaRule::Smoothstep(12.0),
            ..ReliefOptions::default()
        };
        let rd = reconstruct(&d.parts, &d.annotation, &od).unwrap();
        let su = metrics::seam_sharpness_all(&rd.relief).0;
        println!(
            "{}: seam sharpness (every seam edge, diffused) {su:.1} deg",
            d.name
        );
        let before = match d.name.as_str() {
            "snowman" => 56.8,
            "bunny" => 112.5,
            _ => 61.2,
        };
        assert!(su < 0.8 * before, "{}: seam {su:.1} deg", d.name);
        let _ = (w, h);
        // exports parse
        let g: serde_json::Value = serde_json::from_str(&export::to_gltf(&r.relief, None)).unwrap();
        assert_eq!(g["asset"]["version"], "2.0");
        let obj = export::to_obj(&r.relief);
        assert_eq!(
            obj.lines().filter(|l| l.starts_with("f ")).count(),
            r.relief.triangles.len()
        );
        let img = render::render(&r.relief, render::View::Front, [0.3, 0.4, 1.0], 64, None);
        assert!(
            img.data.chunks(3).any(|p| p[0] > 100.0 / 255.0),
            "{}: empty render",
            d.name
        );
        // bunny ears inflate in reverse: their inflation is non-positive
        if d.name == "bunny" {
            assert!(r.inflation[2].iter().all(|&v| v <= 0.0));
        }
    }
}

#[test]
fn deterministic_across_thread_counts() {
    let d = synth::fish(1.0);
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap()
            .install(|| {
                let r = reconstruct(&d.parts, &d.annotation, &ReliefOptions::default()).unwrap();
                export::to_obj(&r.relief)
            })
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn base64_known_vectors() {
    assert_eq!(export::base64(b""), "");
    assert_eq!(export::base64(b"f"), "Zg==");
    assert_eq!(export::base64(b"fo"), "Zm8=");
    assert_eq!(export::base64(b"foobar"), "Zm9vYmFy");
}

#[test]
fn authored_character_reconstructs() {
    // data/char2: parts authored by examples/author_characters.rs from an Animated Drawings
    // character (committed with its LICENSE file)
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/char2");
    let (parts, ann) = annotation::load_parts_dir(&dir).unwrap();
    let r = reconstruct(&parts, &ann, &ReliefOptions::default()).unwrap();
    let hp = shift::unweld(&r.h, &r.constraints);
    assert!(metrics::max_constraint_violation(&hp, &r.constraints) <= 1e-8);
    assert!(r.relief.seam_edges.len() > 10);
    // every part keeps some triangles and the relief rises above its outline
    for k in 0..parts.len() {
        assert!(r.relief.tri_part.contains(&k), "part {k} vanished");
    }
    let zmax = r.relief.positions.iter().fold(f64::MIN, |a, p| a.max(p[2]));
    let zmin = r.relief.positions.iter().fold(f64::MAX, |a, p| a.min(p[2]));
    assert!(zmax - zmin > 10.0, "flat relief: {zmin}..{zmax}");
}
