//! The layered template puppet (ToonSynth §3.1) built from the shipped char1/char2 data:
//! skinning is exact at rest and under a rigid motion, and the rest render reproduces
//! the drawing.

mod common;

use common::puppet;
use inkgraph_toon::puppet::BoneMap;
use inkgraph_toon::render::render;

#[test]
fn skinning_is_the_identity_at_rest_and_exact_under_a_rigid_motion() {
    for name in ["char1", "char2"] {
        let (p, _, _) = puppet(name);
        assert_eq!(p.layers.len(), 6);
        assert_eq!(p.skeleton.len(), 15);
        let rest = p.skin(&p.rest_joints);
        for (l, r) in p.layers.iter().zip(&rest) {
            assert!(
                l.rest.len() > 30,
                "{name} {}: {} vertices",
                l.name,
                l.rest.len()
            );
            for (a, b) in l.rest.iter().zip(r) {
                assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
            }
        }
        let (c, s) = (0.6f64.cos(), 0.6f64.sin());
        let rigid = |v: [f64; 2]| [c * v[0] - s * v[1] + 40.0, s * v[0] + c * v[1] - 25.0];
        let moved: Vec<[f64; 2]> = p.rest_joints.iter().map(|&v| rigid(v)).collect();
        for (l, r) in p.layers.iter().zip(p.skin(&moved)) {
            for (a, b) in l.rest.iter().zip(&r) {
                let q = rigid(*a);
                assert!(
                    (q[0] - b[0]).abs() < 1e-9 && (q[1] - b[1]).abs() < 1e-9,
                    "{name} {}",
                    l.name
                );
            }
        }
    }
}

#[test]
fn a_bone_map_rotates_and_stretches_along_the_bone_only() {
    let m = BoneMap::new([[0.0, 0.0], [10.0, 0.0]], [[5.0, 5.0], [5.0, 25.0]]);
    let close =
        |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12;
    assert!(close(m.apply([10.0, 0.0]), [5.0, 25.0]));
    assert!(close(m.apply([5.0, 0.0]), [5.0, 15.0]));
    // One unit off the bone stays one unit off it (no stretch across the bone).
    assert!(close(m.apply([0.0, 1.0]), [4.0, 5.0]));
}

#[test]
fn the_rest_render_reproduces_the_drawing() {
    let (p, texture, masks) = puppet("char1");
    let posed = p.skin(&p.rest_joints);
    let r = render(&p, &texture, &masks, &posed, texture.width, texture.height).unwrap();
    // Inside every layer (away from outlines, where bilinear coverage blends) the colour is
    // the drawing's.
    let (mut n, mut err) = (0usize, 0.0f64);
    for y in 0..texture.height {
        for x in 0..texture.width {
            let i = y * texture.width + x;
            if r.rgba.data[i * 4 + 3] > 0.999 && texture.data[i * 4 + 3] > 0.999 {
                for c in 0..3 {
                    err += (r.rgba.data[i * 4 + c] - texture.data[i * 4 + c]).abs() as f64;
                }
                n += 1;
            }
        }
    }
    assert!(n > 50_000, "{n} covered pixels");
    let mean = err / (3 * n) as f64;
    assert!(mean < 2e-3, "mean abs error {mean}");
    // Labels: the head's layer (front-most) is where its mask is.
    let head = p.layers.iter().position(|l| l.name == "head").unwrap();
    let inside = masks[head]
        .data
        .iter()
        .zip(&r.labels)
        .filter(|(m, _)| **m > 0.5);
    let (total, hit) = inside.fold((0, 0), |(t, h), (_, &l)| {
        (t + 1, h + (l as usize == head + 1) as usize)
    });
    assert!(hit as f64 > 0.97 * total as f64, "{hit} of {total}");
}

#[test]
fn exemplar_frames_boil_unless_the_style_is_static() {
    use inkgraph_toon::exemplar::{draw_frame, Style};
    use inkgraph_toon::pose2::Pose2;
    let (p, texture, masks) = puppet("char2");
    let rest = Pose2::from_positions(&p.skeleton, &p.rest_joints);
    let boiling = Style {
        wobble: 0.0,
        ..Style::default()
    };
    let a = draw_frame(&p, &texture, &masks, &rest, 0, &boiling).unwrap();
    let b = draw_frame(&p, &texture, &masks, &rest, 1, &boiling).unwrap();
    let again = draw_frame(&p, &texture, &masks, &rest, 1, &boiling).unwrap();
    assert_eq!(b, again, "deterministic");
    let diff = |x: &inkgraph_toon::exemplar::ExemplarFrame,
                y: &inkgraph_toon::exemplar::ExemplarFrame| {
        x.rendered
            .rgba
            .data
            .iter()
            .zip(&y.rendered.rgba.data)
            .map(|(u, v)| (u - v).abs() as f64)
            .sum::<f64>()
            / x.rendered.labels.iter().filter(|&&l| l > 0).count() as f64
    };
    assert!(diff(&a, &b) > 0.02, "boil {}", diff(&a, &b));
    let calm = Style {
        wobble: 0.0,
        boil: 0.0,
        ..Style::default()
    };
    let c0 = draw_frame(&p, &texture, &masks, &rest, 0, &calm).unwrap();
    let c1 = draw_frame(&p, &texture, &masks, &rest, 1, &calm).unwrap();
    assert_eq!(c0, c1);
    // The wobble moves outlines by at most its amplitude (plus a pixel of coverage).
    let wob = Style {
        boil: 0.0,
        ..Style::default()
    };
    let w = draw_frame(&p, &texture, &masks, &rest, 0, &wob).unwrap();
    let changed = w
        .rendered
        .labels
        .iter()
        .zip(&c0.rendered.labels)
        .filter(|(x, y)| x != y)
        .count();
    let inside = c0.rendered.labels.iter().filter(|&&l| l > 0).count();
    assert!(
        changed > 0 && (changed as f64) < 0.08 * inside as f64,
        "{changed} of {inside}"
    );
}
