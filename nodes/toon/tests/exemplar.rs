//! The artist model: each stylization term does what it says on a generated clip, and a
//! generated exemplar frame boils while a static style does not.

use inkgraph_toon::exemplar::{landings, stylize, Style};
use inkgraph_toon::motion::Skeleton;
use inkgraph_toon::pose2::Pose2;
use inkgraph_toon::rig::Motion2;

fn skel() -> Skeleton {
    Skeleton {
        names: ["root", "torso", "elbow", "hand"]
            .map(String::from)
            .to_vec(),
        parents: vec![None, Some(0), Some(1), Some(2)],
    }
}

/// An arm swinging ±0.5 rad about straight down while the root bounces.
fn clip(n: usize) -> Motion2 {
    let s = skel();
    let frames = (0..n)
        .map(|f| {
            let t = f as f64 * 0.3;
            let pose = Pose2 {
                root: [100.0, 100.0 + 5.0 * (2.0 * t).sin().abs()],
                length: vec![0.0, 30.0, 20.0, 15.0],
                angle: vec![
                    0.0,
                    -std::f64::consts::FRAC_PI_2,
                    std::f64::consts::PI + 0.5 * t.sin(),
                    0.2,
                ],
            };
            pose.positions(&s)
        })
        .collect();
    Motion2 {
        skeleton: s,
        fps: 24.0,
        frames,
    }
}

fn none() -> Style {
    Style {
        exaggerate: vec![],
        stretch: vec![],
        squash: 0.0,
        squash_frames: 0,
        lag: vec![],
        bend: 0.0,
        wobble: 0.0,
        boil: 0.0,
        seed: 3,
    }
}

#[test]
fn an_empty_style_keeps_the_poses() {
    let m = clip(40);
    for (p, f) in stylize(&m, &none(), None).unwrap().iter().zip(&m.frames) {
        for (a, b) in p.positions(&m.skeleton).iter().zip(f) {
            assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
        }
    }
}

#[test]
fn exaggeration_scales_the_swing_about_its_mean_and_lag_delays_it() {
    let m = clip(63);
    let base = stylize(&m, &none(), None).unwrap();
    let ex = stylize(
        &m,
        &Style {
            exaggerate: vec![("elbow".into(), 1.5)],
            ..none()
        },
        None,
    )
    .unwrap();
    // Angles about straight down (π), unwrapped there.
    let about = |p: &Pose2| inkgraph_toon::pose2::wrap(p.angle[2] - std::f64::consts::PI);
    let swing = |ps: &[Pose2]| {
        ps.iter().map(about).fold(f64::NEG_INFINITY, f64::max)
            - ps.iter().map(about).fold(f64::INFINITY, f64::min)
    };
    let r = swing(&ex) / swing(&base);
    assert!((r - 1.5).abs() < 0.02, "swing ratio {r}");
    let lag = stylize(
        &m,
        &Style {
            lag: vec![("elbow".into(), 3)],
            ..none()
        },
        None,
    )
    .unwrap();
    for f in 3..63 {
        assert_eq!(lag[f].angle[2], base[f - 3].angle[2]);
    }
    let st = stylize(
        &m,
        &Style {
            stretch: vec![("hand".into(), 1.2)],
            ..none()
        },
        None,
    )
    .unwrap();
    assert!((st[5].length[3] - 18.0).abs() < 1e-9);
}

#[test]
fn squash_shortens_bones_at_landings_only() {
    let m = clip(60);
    let hits = landings(&m);
    assert!(!hits.is_empty());
    let sq = stylize(
        &m,
        &Style {
            squash: 0.2,
            squash_frames: 3,
            ..none()
        },
        None,
    )
    .unwrap();
    for &h in &hits {
        assert!(
            (sq[h].length[1] - 24.0).abs() < 1e-9,
            "frame {h}: {}",
            sq[h].length[1]
        );
    }
    let far = (0..60)
        .find(|f| hits.iter().all(|h| (*f as i64 - *h as i64).abs() >= 3))
        .unwrap();
    assert_eq!(sq[far].length[1], 30.0);
    assert!(stylize(
        &m,
        &Style {
            lag: vec![("root".into(), 1)],
            ..none()
        },
        None
    )
    .is_err());
    assert!(stylize(
        &m,
        &Style {
            lag: vec![("tail".into(), 1)],
            ..none()
        },
        None
    )
    .is_err());
}
