//! Ground truth for ARAP image registration (Sýkora et al. 2009), its layered variant
//! (ToonSynth §3.1) and pins. The drawings are redrawn under known smooth ARAP-like maps.
//! Parameters were set on seeds 1–3; the assertions run on seeds 20 and up.

use inkgraph_raster::Raster;
use inkgraph_register::arap::{self, ArapParams, Junction, Layer, Pin, RegisteredLattice};
use inkgraph_register::synthetic::*;
use inkgraph_register::RegisterError;

pub fn mean_error(reg: &RegisteredLattice, truth: impl Fn(P) -> P) -> f64 {
    let n = reg.deformed.len() as f64;
    reg.lattice
        .rest
        .iter()
        .zip(&reg.deformed)
        .map(|(&p, q)| {
            let t = truth(p);
            (q[0] - t[0]).hypot(q[1] - t[1])
        })
        .sum::<f64>()
        / n
}

#[test]
fn recovers_smooth_arap_like_fields_up_to_20_px() {
    for seed in 20..24 {
        let k = arap_case(seed, 256);
        let reg =
            arap::register(&k.source, &k.mask, &k.target, &ArapParams::default(), &[]).unwrap();
        let err = mean_error(&reg, |p| k.field.apply(p));
        let none = mean_error(&reg, |p| p);
        eprintln!(
            "seed {seed}: mean control-point error {err:.3} px (identity: {none:.2} px, {} points)",
            reg.deformed.len()
        );
        assert!(err <= 1.0, "seed {seed}: mean control-point error {err}");
    }
}

#[test]
fn same_bytes_at_any_thread_count() {
    let k = arap_case(21, 192);
    let run = |n| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap();
        pool.install(|| {
            arap::register(&k.source, &k.mask, &k.target, &ArapParams::default(), &[]).unwrap()
        })
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn layered_registration_gives_the_same_bytes_at_any_thread_count() {
    let k = layered_case(43);
    let layers = [
        Layer {
            source: &k.back,
            mask: &k.back_mask,
            target: &k.target,
        },
        Layer {
            source: &k.front,
            mask: &k.front_mask,
            target: &k.target,
        },
    ];
    let run = |n| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap();
        pool.install(|| arap::register_layered(&layers, &[], &ArapParams::default(), &[]).unwrap())
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn pins_bring_in_a_displacement_beyond_the_search_range() {
    // A translation of 45 px is out of reach of the coarse-to-fine search (6 px at level 2,
    // 24 px at full resolution per push); two pins at known correspondences pull it in.
    let k = arap_case(30, 256);
    let t = [45.0, 0.0];
    let shifted = Raster::from_fn(256, 256, 1, |x, y, p| {
        let (sx, sy) = (x as f64 - t[0], y as f64 - t[1]);
        p[0] = if sx >= 0.0 && sy >= 0.0 && sx < 256.0 && sy < 256.0 {
            k.source.get(sx as usize, sy as usize, 0)
        } else {
            1.0
        };
    });
    let truth = |p: P| [p[0] + t[0], p[1] + t[1]];
    let params = ArapParams::default();
    let free = arap::register(&k.source, &k.mask, &shifted, &params, &[]).unwrap();
    let free_err = mean_error(&free, truth);
    let pins = [[100.0, 110.0], [150.0, 140.0]].map(|at| Pin {
        layer: 0,
        at,
        to: truth(at),
    });
    let pinned = arap::register(&k.source, &k.mask, &shifted, &params, &pins).unwrap();
    let pinned_err = mean_error(&pinned, truth);
    eprintln!("no pins {free_err:.2} px, two pins {pinned_err:.3} px");
    assert!(
        free_err > 5.0,
        "the case must be out of reach without pins ({free_err})"
    );
    assert!(pinned_err <= 1.0, "with pins: {pinned_err}");
    for pin in &pins {
        let q = pinned.map(pin.at).unwrap();
        assert!(
            (q[0] - pin.to[0]).hypot(q[1] - pin.to[1]) <= 1.0,
            "pin {pin:?} lands at {q:?}"
        );
    }
}

/// Layered errors for one seed: back layer, front layer, back layer's points under the
/// front (layered), the same points with one mesh over the composite drawing.
fn layered_errors(seed: u64) -> (f64, f64, f64, f64) {
    let k = layered_case(seed);
    let params = ArapParams::default();
    let layers = [
        Layer {
            source: &k.back,
            mask: &k.back_mask,
            target: &k.target,
        },
        Layer {
            source: &k.front,
            mask: &k.front_mask,
            target: &k.target,
        },
    ];
    let reg = arap::register_layered(&layers, &[], &params, &[]).unwrap();
    let eb = mean_error(&reg[0], |p| k.fb.apply(p));
    let ef = mean_error(&reg[1], |p| k.ff.apply(p));
    let kept = mean_error_where(&reg[0], &k.front_mask, |p| k.fb.apply(p));
    // One mesh over the composite drawing, for comparison: where the layers overlap it
    // follows the front.
    let single = arap::register(&k.source, &k.source_mask, &k.target, &params, &[]).unwrap();
    let dragged = mean_error_where(&single, &k.front_mask, |p| k.fb.apply(p));
    eprintln!(
        "seed {seed}: back {eb:.3} px, front {ef:.3} px; back under the front: layered {kept:.2} px, one mesh {dragged:.2} px"
    );
    (eb, ef, kept, dragged)
}

#[test]
fn layered_registration_registers_each_layer_within_1_px() {
    for seed in 40..43 {
        let (eb, ef, ..) = layered_errors(seed);
        assert!(eb <= 1.0, "seed {seed}: back layer {eb}");
        assert!(ef <= 1.0, "seed {seed}: front layer {ef}");
    }
}

/// The back layer's points under the occluder should stay within 1 px of their own
/// motion. Measured (release, occlusion masks): 0.20, 0.19 and 0.35 px on seeds 40–42.
/// Without the occlusion mask (`occlusion: false`, ToonSynth's form) seed 41 missed at
/// 1.05 px (one mesh over the composite: 1.16 px, the layers move alike there).
#[test]
fn layered_registration_keeps_an_occluded_layer_in_place() {
    for seed in 40..43 {
        let (.., kept, _) = layered_errors(seed);
        assert!(
            kept <= 1.0,
            "seed {seed}: the occluded part of the back layer moved ({kept})"
        );
    }
}

#[test]
fn the_occluder_does_not_drag_where_one_mesh_is_dragged() {
    // Seed 40: the layers move apart by ≈ 19 px under the occluder.
    let (.., kept, dragged) = layered_errors(40);
    assert!(dragged > 5.0, "the case must drag one mesh ({dragged})");
    assert!(kept <= 1.0, "layered: {kept}");
}

#[test]
fn a_junction_carries_a_layer_without_content_along() {
    // Layer 1 has no ink at all, so nothing pushes it; a junction joins it to layer 0,
    // whose drawing moves, and it must follow there.
    let k = arap_case(25, 192);
    let blank = Raster::filled(192, 192, &[1.0]);
    let arm = Raster::from_fn(192, 192, 1, |x, y, p| {
        p[0] = ((100..170).contains(&x) && (80..120).contains(&y)) as u8 as f32
    });
    let layers = [
        Layer {
            source: &k.source,
            mask: &k.mask,
            target: &k.target,
        },
        Layer {
            source: &blank,
            mask: &arm,
            target: &k.target,
        },
    ];
    let j = Junction {
        a: 0,
        b: 1,
        at: [110.0, 100.0],
    };
    let params = ArapParams::default();
    let free = arap::register_layered(&layers, &[], &params, &[]).unwrap();
    let joined = arap::register_layered(&layers, &[j], &params, &[]).unwrap();
    let truth = k.field.apply(j.at);
    let gap = |r: &[RegisteredLattice]| {
        let (a, b) = (r[0].map(j.at).unwrap(), r[1].map(j.at).unwrap());
        (a[0] - b[0]).hypot(a[1] - b[1])
    };
    let moved = (truth[0] - j.at[0]).hypot(truth[1] - j.at[1]);
    eprintln!(
        "junction moves {moved:.2} px; gap without junction {:.2} px, with {:.3} px",
        gap(&free),
        gap(&joined)
    );
    assert!(moved > 3.0, "the case must move the junction ({moved})");
    assert!(gap(&free) > 3.0);
    assert!(
        gap(&joined) <= 0.5,
        "layers torn apart at the junction: {}",
        gap(&joined)
    );
    let b = joined[1].map(j.at).unwrap();
    assert!((b[0] - truth[0]).hypot(b[1] - truth[1]) <= 1.0);
    assert!(mean_error(&joined[0], |p| k.field.apply(p)) <= 1.0);
}

/// Mean error of the control points whose rest position is inside `region`.
fn mean_error_where(reg: &RegisteredLattice, region: &Raster, truth: impl Fn(P) -> P) -> f64 {
    let (mut s, mut n) = (0.0, 0);
    for (&p, q) in reg.lattice.rest.iter().zip(&reg.deformed) {
        let (x, y) = (p[0].round() as isize, p[1].round() as isize);
        if x >= 0
            && y >= 0
            && (x as usize) < region.width
            && (y as usize) < region.height
            && region.get(x as usize, y as usize, 0) > 0.5
        {
            let t = truth(p);
            s += (q[0] - t[0]).hypot(q[1] - t[1]);
            n += 1;
        }
    }
    s / n.max(1) as f64
}

#[test]
fn bad_input_is_refused_naming_the_argument() {
    let k = arap_case(1, 128);
    let p = ArapParams::default();
    let small = Raster::filled(100, 100, &[1.0]);
    let e = arap::register(&k.source, &k.mask, &small, &p, &[]).unwrap_err();
    assert!(
        matches!(e, RegisterError::Raster(_)) && e.to_string().contains("target"),
        "{e}"
    );
    let e = arap::register(&k.source, &Raster::new(128, 128, 1), &k.target, &p, &[]).unwrap_err();
    assert_eq!(
        e,
        RegisterError::EmptyMask {
            input: "mask".into()
        }
    );
    let e = arap::register(
        &k.source,
        &k.mask,
        &k.target,
        &ArapParams { spacing: 120, ..p },
        &[],
    )
    .unwrap_err();
    assert!(
        matches!(e, RegisterError::LatticeSpacing { .. }) && e.to_string().starts_with("spacing:"),
        "{e}"
    );
    let pin = Pin {
        layer: 0,
        at: [1.0, 1.0],
        to: [0.0, 0.0],
    };
    let e = arap::register(&k.source, &k.mask, &k.target, &p, &[pin]).unwrap_err();
    assert!(
        matches!(e, RegisterError::PointOutsideLattice { .. })
            && e.to_string().starts_with("pins[0]"),
        "{e}"
    );
    let layers = [
        Layer {
            source: &k.source,
            mask: &k.mask,
            target: &k.target,
        },
        Layer {
            source: &k.source,
            mask: &Raster::new(128, 128, 1),
            target: &k.target,
        },
    ];
    let e = arap::register_layered(&layers, &[], &p, &[]).unwrap_err();
    assert_eq!(
        e,
        RegisterError::EmptyMask {
            input: "layers[1].mask".into()
        }
    );
}
