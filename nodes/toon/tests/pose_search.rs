//! The 2D bone-space pose and its difference (ToonSynth §3.1, Fig. 7) and search and vote
//! (§3.2, Fig. 5), on generated motions with known answers.

use inkgraph_toon::motion::Skeleton;
use inkgraph_toon::pose2::{wrap, Pose2, PoseDelta};
use inkgraph_toon::rig::Motion2;
use inkgraph_toon::search::{distance, search, vote};
use proptest::prelude::*;

/// A 6-joint figure: root, spine, head, arm (2), leg.
fn figure() -> Skeleton {
    Skeleton {
        names: ["root", "torso", "head", "elbow", "hand", "knee"]
            .map(String::from)
            .to_vec(),
        parents: vec![None, Some(0), Some(1), Some(1), Some(3), Some(0)],
    }
}

fn positions(s: &Skeleton, seed: &[f64]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = Vec::new();
    for j in 0..s.len() {
        let q = match s.parents[j] {
            None => [seed[0], seed[1]],
            Some(k) => [p[k][0] + seed[2 * j], p[k][1] + seed[2 * j + 1]],
        };
        p.push(q);
    }
    p
}

proptest! {
    #[test]
    fn bone_space_round_trips(seed in prop::collection::vec(-50.0f64..50.0, 12)) {
        let s = figure();
        let p = positions(&s, &seed);
        let back = Pose2::from_positions(&s, &p).positions(&s);
        for (a, b) in p.iter().zip(&back) {
            prop_assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9, "{:?} {:?}", a, b);
        }
    }

    #[test]
    fn a_pose_difference_reapplied_gives_the_pose(a in prop::collection::vec(-50.0f64..50.0, 12), b in prop::collection::vec(-50.0f64..50.0, 12)) {
        let s = figure();
        let (o, p) = (Pose2::from_positions(&s, &positions(&s, &a)), Pose2::from_positions(&s, &positions(&s, &b)));
        let again = o.plus(&p.minus(&o)).positions(&s);
        for (x, y) in positions(&s, &b).iter().zip(&again) {
            prop_assert!((x[0] - y[0]).abs() < 1e-9 && (x[1] - y[1]).abs() < 1e-9);
        }
    }

    #[test]
    fn wrap_lands_in_the_half_open_interval(a in -100.0f64..100.0) {
        let w = wrap(a);
        prop_assert!(w > -std::f64::consts::PI && w <= std::f64::consts::PI);
        prop_assert!(((a - w) / std::f64::consts::TAU - ((a - w) / std::f64::consts::TAU).round()).abs() < 1e-9);
    }
}

#[test]
fn rotations_are_relative_to_the_parent_bone() {
    let s = figure();
    // Torso straight up from the root; elbow 90° clockwise of the torso in image space.
    let p = vec![
        [0.0, 0.0],
        [0.0, -10.0],
        [0.0, -15.0],
        [5.0, -10.0],
        [10.0, -10.0],
        [0.0, 8.0],
    ];
    let pose = Pose2::from_positions(&s, &p);
    assert!(
        (pose.angle[1] + std::f64::consts::FRAC_PI_2).abs() < 1e-12,
        "absolute under the root"
    );
    assert!(
        (pose.angle[3] - std::f64::consts::FRAC_PI_2).abs() < 1e-12,
        "relative to the torso"
    );
    assert!(
        pose.angle[4].abs() < 1e-12,
        "forearm straight on the upper arm"
    );
    assert_eq!(pose.length[3], 5.0);
    // Turning the torso carries the arm with it: the elbow's relative angle stays.
    let mut turned = pose.clone();
    turned.angle[1] += 0.3;
    let again = Pose2::from_positions(&s, &turned.positions(&s));
    assert!((again.angle[3] - pose.angle[3]).abs() < 1e-12);
}

#[test]
fn a_blend_of_pose_differences_is_their_weighted_mean() {
    let z = PoseDelta {
        root: [2.0, 0.0],
        length: vec![0.0, 1.0],
        angle: vec![0.0, 0.4],
    };
    let o = PoseDelta {
        root: [0.0, 4.0],
        length: vec![0.0, 3.0],
        angle: vec![0.0, -0.2],
    };
    let b = PoseDelta::blend(&[&z, &o], &[3.0, 1.0]).unwrap();
    assert_eq!(b.root, [1.5, 1.0]);
    assert!((b.length[1] - 1.5).abs() < 1e-12 && (b.angle[1] - 0.25).abs() < 1e-12);
    assert!(PoseDelta::blend(&[&z, &o], &[0.0, 0.0]).is_err());
    assert!(PoseDelta::blend(&[&z, &o], &[-1.0, 2.0]).is_err());
}

/// A walk-like motion: every joint swings with its own phase, the root travels along x.
fn walk(frames: usize, start: usize) -> Motion2 {
    let s = figure();
    let frames = (start..start + frames)
        .map(|f| {
            let t = f as f64 * 0.21;
            let seed: Vec<f64> = (0..12)
                .map(|k| match k {
                    0 => 3.0 * f as f64,
                    1 => 100.0 + 2.0 * (2.0 * t).sin(),
                    _ => {
                        10.0 * ((k as f64 * 0.7) + t * (1.0 + 0.13 * k as f64)).sin()
                            + if k % 2 == 1 { -12.0 } else { 4.0 }
                    }
                })
                .collect();
            positions(&s, &seed)
        })
        .collect();
    Motion2 {
        skeleton: s,
        fps: 24.0,
        frames,
    }
}

#[test]
fn search_finds_the_shifted_clip_and_ignores_global_translation() {
    let src = walk(120, 0);
    let mut tgt = walk(60, 37);
    for f in tgt.frames.iter_mut().flatten() {
        f[0] += 400.0;
        f[1] -= 70.0;
    }
    let n = 4;
    let m = search(&src, &tgt, n).unwrap();
    for (k, &(i, d)) in m.iter().enumerate().skip(n).take(60 - 2 * n) {
        assert_eq!(i, k + 37, "target frame {k}");
        assert!(d < 1e-12, "distance {d}");
    }
    assert!(distance(&src, 10, &tgt, 0, n) > 1.0);
    let votes = vote(
        &m.iter().map(|x| x.0).collect::<Vec<_>>(),
        n,
        src.frames.len(),
    );
    for (k, v) in votes.iter().enumerate().skip(2 * n).take(60 - 4 * n) {
        assert_eq!(v, &vec![(k + 37, 1.0)], "target frame {k}");
    }
    for v in &votes {
        assert!((v.iter().map(|e| e.1).sum::<f64>() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn votes_spread_over_the_sources_of_neighbouring_windows() {
    // Window k' matched to source 10·k': frame k gets 10k' + (k − k') from each k'.
    let matches: Vec<usize> = (0..5).map(|k| 10 * k).collect();
    let v = vote(&matches, 1, 100);
    assert_eq!(
        v[2],
        vec![(11, 1.0 / 3.0), (20, 1.0 / 3.0), (29, 1.0 / 3.0)]
    );
    assert_eq!(v[0], vec![(0, 0.5), (9, 0.5)]);
}

#[test]
fn search_refuses_different_topologies() {
    let src = walk(20, 0);
    let mut tgt = walk(20, 0);
    tgt.skeleton.parents[5] = Some(1);
    assert!(search(&src, &tgt, 4).is_err());
}
