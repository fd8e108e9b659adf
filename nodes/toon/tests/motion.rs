//! BVH, forward kinematics, retargeting and resampling: ground truth on generated files,
//! located errors on malformed ones, and every BVH file of the shared mocap folder.

use glam::DVec3;
use inkgraph_toon::bvh::{parse, BvhLimits};
use inkgraph_toon::motion::Motion3;
use inkgraph_toon::rig::{bind, project, same_topology, Camera, JointMap, View};
use inkgraph_toon::ToonError;

/// A two-bone arm: the root moves along x, the shoulder turns about z by 90° at frame 1.
const ARM: &str = "HIERARCHY
ROOT base
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT shoulder
  {
    OFFSET 0 1 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 2 0 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
0 0 0 0 0 0 0 0 0
5 0 0 0 0 0 90 0 0
";

fn close(a: DVec3, b: DVec3) -> bool {
    (a - b).length() < 1e-9
}

#[test]
fn forward_kinematics_of_a_generated_arm() {
    let b = parse("arm.bvh", ARM, BvhLimits::default()).unwrap();
    assert_eq!(b.joints.len(), 3);
    assert_eq!(b.joints[2].name, "shoulder_end");
    assert_eq!(b.channel_count(), 9);
    assert!((b.fps() - 25.0).abs() < 1e-12);
    let m = Motion3::from_bvh(&b);
    let w0 = m.world(0);
    assert!(close(w0[2], DVec3::new(2.0, 1.0, 0.0)), "{w0:?}");
    let w1 = m.world(1);
    // Root at x = 5; the shoulder's 90° about z turns the end site's +x offset to +y.
    assert!(close(w1[1], DVec3::new(5.0, 1.0, 0.0)), "{w1:?}");
    assert!(close(w1[2], DVec3::new(5.0, 3.0, 0.0)), "{w1:?}");
}

#[test]
fn rotation_channels_compose_in_the_listed_order() {
    // Z then X (as listed): R = Rz(90) · Rx(90). Applied to +x: Rx leaves it, Rz turns it
    // to +y. The other order would give +y as well for +x, so use the +y offset: Rx(90)
    // turns +y to +z, Rz leaves +z.
    let text = ARM
        .replace("OFFSET 2 0 0", "OFFSET 0 2 0")
        .replace("5 0 0 0 0 0 90 0 0", "0 0 0 0 0 0 90 90 0");
    let m = Motion3::from_bvh(&parse("arm.bvh", &text, BvhLimits::default()).unwrap());
    assert!(
        close(m.world(1)[2], DVec3::new(0.0, 1.0, 2.0)),
        "{:?}",
        m.world(1)
    );
}

fn bvh_err(text: &str) -> (usize, usize, String) {
    match parse("bad.bvh", text, BvhLimits::default()) {
        Err(ToonError::Bvh {
            line, col, detail, ..
        }) => (line, col, detail),
        other => panic!("expected a BVH error, got {other:?}"),
    }
}

#[test]
fn malformed_files_give_located_errors() {
    let (l, c, d) = bvh_err(&ARM.replace("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation"));
    assert_eq!((l, c), (9, 16), "{d}");
    assert!(d.contains("unknown channel `Wrotation`"), "{d}");
    let (l, _, d) = bvh_err(&ARM.replace("5 0 0 0 0 0 90 0 0", "5 0 0 0 0 0 90 0"));
    assert_eq!(l, 20, "{d}");
    assert!(
        d.contains("frame 1 has 8 values") && d.contains("9 channels"),
        "{d}"
    );
    let (l, c, d) = bvh_err(&ARM.replace("5 0 0 0 0 0 90 0 0", "5 0 0 0 0 0 9x 0 0"));
    assert_eq!((l, c), (20, 13), "{d}");
    let (_, _, d) = bvh_err(&ARM.replace("Frames: 2", "Frames: 3"));
    assert!(d.contains("`Frames: 3` declared, the file holds 2"), "{d}");
    let (l, _, d) = bvh_err(&ARM.replace("    }\n  }\n}\nMOTION", "    }\n  }\nMOTION"));
    assert!(d.contains("unexpected end of file"), "{l}: {d}");
    let (l, _, d) = bvh_err(&ARM.replace("JOINT shoulder", "JOINT base"));
    assert_eq!(l, 6);
    assert!(d.contains("declared twice"), "{d}");
    let (_, _, d) = bvh_err(&ARM.replace("MOTION\n", ""));
    assert!(
        d.contains("expected `MOTION`") || d.contains("no MOTION"),
        "{d}"
    );
}

#[test]
fn hostile_frame_counts_are_refused_before_allocating() {
    let limits = BvhLimits {
        max_joints: 16,
        max_values: 1000,
    };
    let e = parse(
        "big.bvh",
        &ARM.replace("Frames: 2", "Frames: 99999999999"),
        limits,
    )
    .unwrap_err();
    assert!(e.to_string().contains("exceed the limit"), "{e}");
}

fn shared(sub: &str) -> Option<std::path::PathBuf> {
    let root = std::env::var_os("INKGRAPH_SHARED_DATA")?;
    let dir = std::path::PathBuf::from(root).join(sub);
    assert!(
        dir.is_dir(),
        "INKGRAPH_SHARED_DATA is set but {} is missing",
        dir.display()
    );
    Some(dir)
}

fn load_map(name: &str) -> (JointMap, String) {
    let path = format!("{}/data/joint_maps/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    (JointMap::parse(name, &text).unwrap(), text)
}

/// Every BVH file of the shared mocap folder parses, keeps its bone lengths rigid in 3D,
/// and maps onto the one canonical topology through its joint map.
#[test]
fn every_shared_mocap_file_parses_and_retargets() {
    let Some(dir) = shared("mocap") else {
        eprintln!("INKGRAPH_SHARED_DATA unset: skipping the shared mocap files");
        return;
    };
    let mut seen = 0;
    let mut canon = None;
    for (sub, map) in [
        ("xia_cmu_skeleton", "cmu.ron"),
        ("cmu_131_3dsmax", "cmu_3dsmax.ron"),
    ] {
        let (jm, jt) = load_map(map);
        let mut files: Vec<_> = std::fs::read_dir(dir.join(sub))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
            .collect();
        files.sort();
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            let b = parse(&f.display().to_string(), &text, BvhLimits::default()).unwrap();
            assert_eq!(
                b.joints.iter().filter(|j| !j.end_site).count(),
                31,
                "{}",
                f.display()
            );
            let m = Motion3::from_bvh(&b);
            assert!(m.poses.len() >= 100);
            for fr in [0, m.poses.len() / 2, m.poses.len() - 1] {
                let w = m.world(fr);
                for (j, joint) in b.joints.iter().enumerate() {
                    if let (Some(p), true) = (
                        joint.parent,
                        joint.channels.iter().all(|c| {
                            !matches!(
                                c,
                                inkgraph_toon::bvh::Channel::Xposition
                                    | inkgraph_toon::bvh::Channel::Yposition
                                    | inkgraph_toon::bvh::Channel::Zposition
                            )
                        }),
                    ) {
                        let l = (w[j] - w[p]).length();
                        assert!(
                            (l - joint.offset.length()).abs() < 1e-9,
                            "{} {}",
                            f.display(),
                            joint.name
                        );
                    }
                }
            }
            let rig = bind(&jm, map, &jt, &m.skeleton).unwrap();
            assert_eq!(rig.skeleton.len(), 15);
            match &canon {
                None => canon = Some(rig.skeleton.clone()),
                Some(c) => same_topology(c, &rig.skeleton).unwrap(),
            }
            let cam = Camera::fit(View::Right, &[&m], 512.0, 512.0, 0.1).unwrap();
            let m2 = project(&m, &rig, &cam);
            for p in m2.frames.iter().flatten() {
                assert!(
                    (51.0..=461.5).contains(&p[0]) && (51.0..=461.5).contains(&p[1]),
                    "{p:?}"
                );
            }
            seen += 1;
        }
    }
    assert_eq!(seen, 7);
}

#[test]
fn joint_map_errors_name_the_joint_and_its_place() {
    let b = parse("arm.bvh", ARM, BvhLimits::default()).unwrap();
    let m = Motion3::from_bvh(&b);
    let text = "JointMap(joints: [\n  (\"root\", \"base\"),\n  (\"hand\", \"wrist\"),\n])";
    let jm = JointMap::parse("map.ron", text).unwrap();
    let e = bind(&jm, "map.ron", text, &m.skeleton).unwrap_err();
    assert_eq!(
        e.to_string(),
        "map.ron:3:12: joint `wrist` (for `hand`) is not in the skeleton"
    );
    let e = JointMap::parse("map.ron", "JointMap(joints: [(\"a\", \"b\"),, ])").unwrap_err();
    assert!(e.to_string().starts_with("map.ron:1:"), "{e}");
    let two_roots = "JointMap(joints: [(\"a\", \"shoulder\"), (\"b\", \"shoulder_end\")])";
    let jm = JointMap::parse("m.ron", two_roots).unwrap();
    assert!(
        bind(&jm, "m.ron", two_roots, &m.skeleton).is_ok(),
        "shoulder is an ancestor of its end site"
    );
    let other = "JointMap(joints: [(\"a\", \"base\"), (\"b\", \"shoulder\")])";
    let a = bind(
        &JointMap::parse("m", other).unwrap(),
        "m",
        other,
        &m.skeleton,
    )
    .unwrap();
    let swapped = "JointMap(joints: [(\"b\", \"base\"), (\"c\", \"shoulder\")])";
    let b2 = bind(
        &JointMap::parse("m", swapped).unwrap(),
        "m",
        swapped,
        &m.skeleton,
    )
    .unwrap();
    assert!(matches!(
        same_topology(&a.skeleton, &b2.skeleton),
        Err(ToonError::Topology { .. })
    ));
}

#[test]
fn resampling_keeps_frames_at_speed_one_and_inbetweens_at_half_speed() {
    let b = parse("arm.bvh", ARM, BvhLimits::default()).unwrap();
    let m = Motion3::from_bvh(&b);
    assert_eq!(m.resample(25.0, 1.0).unwrap(), m);
    let slow = m.resample(25.0, 0.5).unwrap();
    assert_eq!(slow.poses.len(), 3);
    assert_eq!(slow.poses[0], m.poses[0]);
    assert_eq!(slow.poses[2], m.poses[1]);
    // Halfway: root at x = 2.5, shoulder turned 45° (slerp), end site at 45°.
    let w = slow.world(1);
    let s = std::f64::consts::FRAC_1_SQRT_2 * 2.0;
    assert!(close(w[2], DVec3::new(2.5 + s, 1.0 + s, 0.0)), "{w:?}");
    assert!(matches!(m.resample(0.0, 1.0), Err(ToonError::Param { .. })));
}

#[test]
fn a_joint_map_lists_parents_first_so_every_bound_skeleton_shares_one_order() {
    let b = parse("arm.bvh", ARM, BvhLimits::default()).unwrap();
    let m = Motion3::from_bvh(&b);
    let text = "JointMap(joints: [\n  (\"hand\", \"shoulder_end\"),\n  (\"root\", \"base\"),\n])";
    let e = bind(
        &JointMap::parse("m.ron", text).unwrap(),
        "m.ron",
        text,
        &m.skeleton,
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "m.ron:2:12: `hand` is listed before its parent `root`: list parents first"
    );
}
