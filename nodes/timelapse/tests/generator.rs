//! The synthetic time-lapse generator: streaming, seeded, known ground truth.
#![allow(clippy::needless_range_loop)]

use inkgraph_timelapse::*;

#[test]
fn frames_are_independent_of_generation_order() {
    let g = Generator::new(GeneratorParams::default()).unwrap();
    let late = g.frame(70).unwrap();
    let _ = g.frame(3).unwrap();
    let g2 = Generator::new(GeneratorParams::default()).unwrap();
    assert_eq!(g2.frame(70).unwrap(), late);
    let other = Generator::new(GeneratorParams {
        seed: 2,
        ..Default::default()
    })
    .unwrap();
    assert_ne!(other.frame(70).unwrap().0, late.0);
}

#[test]
fn clean_frames_follow_the_stroke_list() {
    let g = Generator::new(GeneratorParams {
        mode: CompositeMode::KubelkaMunk,
        ..Default::default()
    })
    .unwrap();
    let last = g.clean_frame(g.frames() - 1).unwrap();
    // replay the stroke list with its masks and the KM formula
    let p = g.params();
    let mut canvas = Raster::filled(p.width, p.height, &p.paper);
    for s in g.strokes() {
        let Paint::KubelkaMunk { r, t } = s.paint else {
            panic!("KM mode gives KM paint")
        };
        for (px, &c) in s.mask(p.width, p.height).iter().enumerate() {
            if c > 0.0 {
                for k in 0..3 {
                    let b = canvas.data[3 * px + k];
                    let km = r[k] + t[k] * t[k] * b / (1.0 - r[k] * b);
                    canvas.data[3 * px + k] = (1.0 - c) * b + c * km;
                }
            }
        }
    }
    assert!(psnr(&canvas.data, &last.data) > 80.0);
}

#[test]
fn occluder_present_in_most_frames_with_shadow() {
    let g = Generator::new(GeneratorParams::default()).unwrap();
    let mut with_hand = 0;
    for t in 0..g.frames() {
        let (obs, gt) = g.frame(t).unwrap();
        let n = gt.occluder.iter().filter(|&&b| b).count();
        if n > 0 {
            with_hand += 1;
            assert!(gt.shadow.iter().any(|&s| s > 0.1), "frame {t} has a shadow");
            assert!(n < obs.pixels() / 2, "hand covers part of the canvas");
        }
        // observed values are 8-bit quantised
        assert!(obs
            .data
            .iter()
            .all(|&v| ((v * 255.0).round() - v * 255.0).abs() < 1e-3));
    }
    assert!(
        with_hand * 2 > g.frames(),
        "{with_hand} of {} frames",
        g.frames()
    );
    for (s, e) in g.still_runs() {
        assert!(e - s + 1 >= 6);
        assert!(g.hand_tip(s).is_none());
    }
}

#[test]
fn jpeg_mode_round_trips() {
    let g = Generator::new(GeneratorParams {
        quantization: Quantization::Jpeg(90),
        ..Default::default()
    })
    .unwrap();
    let (obs, gt) = g.frame(2).unwrap();
    let q = psnr(&obs.data, &gt.clean.data);
    assert!(q > 30.0 && q.is_finite(), "{q}");
}
