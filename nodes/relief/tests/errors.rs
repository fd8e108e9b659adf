//! Bad input gives clear errors naming the part or constraint.
use inkgraph_relief::annotation::{Annotation, PartMask};
use inkgraph_relief::*;

fn disk(name: &str, c: [f64; 2], r: f64) -> PartMask {
    let (w, h) = (80, 60);
    let data = (0..w * h)
        .map(|i| ((i % w) as f64 + 0.5 - c[0]).hypot((i / w) as f64 + 0.5 - c[1]) <= r)
        .collect();
    PartMask::new(name, w, h, data).unwrap()
}

fn opts() -> ReliefOptions {
    let mut o = ReliefOptions::default();
    o.mesh.max_area = 60.0;
    o
}

#[test]
fn empty_mask_is_named() {
    let parts = vec![
        disk("a", [30.0, 30.0], 15.0),
        PartMask::new("ghost", 80, 60, vec![false; 4800]).unwrap(),
    ];
    let e = reconstruct(&parts, &Annotation::default(), &opts()).unwrap_err();
    assert_eq!(
        e,
        ReliefError::EmptyMask {
            part: "ghost".into()
        }
    );
}

#[test]
fn several_components_are_named() {
    let a = disk("two", [20.0, 30.0], 8.0);
    let b = disk("x", [60.0, 30.0], 8.0);
    let data = a.data.iter().zip(&b.data).map(|(p, q)| *p || *q).collect();
    let parts = vec![PartMask::new("two", 80, 60, data).unwrap()];
    let e = reconstruct(&parts, &Annotation::default(), &opts()).unwrap_err();
    assert_eq!(
        e,
        ReliefError::SeveralComponents {
            part: "two".into(),
            components: 2
        }
    );
    assert!(e.to_string().contains("`two`"));
}

#[test]
fn missing_part_is_named() {
    let parts = vec![disk("a", [30.0, 30.0], 15.0)];
    let ann = Annotation::from_ron(r#"(order: ["a", "nose"])"#).unwrap();
    let e = reconstruct(&parts, &ann, &opts()).unwrap_err();
    assert!(
        matches!(e, ReliefError::MissingPart { ref part, .. } if part == "nose"),
        "{e}"
    );
}

#[test]
fn merge_without_overlap() {
    let parts = vec![disk("a", [18.0, 30.0], 12.0), disk("b", [60.0, 30.0], 12.0)];
    let ann =
        Annotation::from_ron(r#"(order: ["a", "b"], merges: [(top: "b", bottom: "a")])"#).unwrap();
    let e = reconstruct(&parts, &ann, &opts()).unwrap_err();
    assert_eq!(
        e,
        ReliefError::MergeWithoutOverlap {
            top: "b".into(),
            bottom: "a".into()
        }
    );
}

#[test]
fn contradictory_relations() {
    let parts = vec![disk("a", [30.0, 30.0], 15.0), disk("b", [45.0, 30.0], 15.0)];
    let ann = Annotation::from_ron(
        r#"(relations: [(a: "a", b: "b", rel: Above), (a: "b", b: "a", rel: Above)])"#,
    )
    .unwrap();
    let e = reconstruct(&parts, &ann, &opts()).unwrap_err();
    assert!(matches!(e, ReliefError::Infeasible { .. }), "{e}");
}

#[test]
fn infeasible_depth_cycle_is_reported() {
    // three mutually overlapping disks with a cyclic order a > b > c > a
    let parts = vec![
        disk("a", [34.0, 26.0], 16.0),
        disk("b", [46.0, 26.0], 16.0),
        disk("c", [40.0, 36.0], 16.0),
    ];
    let ann = Annotation::from_ron(
        r#"(relations: [(a: "a", b: "b", rel: Above), (a: "b", b: "c", rel: Above), (a: "c", b: "a", rel: Above)])"#,
    )
    .unwrap();
    // with the paper's plain inequalities (margin 0) the cycle is met by equal depths;
    // a positive margin makes it infeasible
    let o = ReliefOptions {
        margin: 0.5,
        ..opts()
    };
    let e = reconstruct(&parts, &ann, &o).unwrap_err();
    match e {
        ReliefError::Infeasible { detail } => {
            assert!(detail.contains("`a` in front of `b`"), "{detail}")
        }
        other => panic!("expected infeasible, got {other}"),
    }
}

#[test]
fn no_depth_relation() {
    let parts = vec![disk("a", [30.0, 30.0], 15.0), disk("b", [45.0, 30.0], 15.0)];
    let e = reconstruct(&parts, &Annotation::default(), &opts()).unwrap_err();
    assert_eq!(
        e,
        ReliefError::NoDepthRelation {
            a: "a".into(),
            b: "b".into()
        }
    );
}

#[test]
fn bad_params() {
    let parts = vec![disk("a", [30.0, 30.0], 15.0)];
    let ann = Annotation::from_ron(r#"(parts: [(name: "a", d: 0.5)])"#).unwrap();
    assert!(matches!(
        reconstruct(&parts, &ann, &opts()),
        Err(ReliefError::BadParam { .. })
    ));
    let mut o = opts();
    o.mesh.max_area = f64::NAN;
    assert!(matches!(
        reconstruct(&parts, &Annotation::default(), &o),
        Err(ReliefError::BadParam { .. })
    ));
    assert!(matches!(
        Annotation::from_ron("(order: [1,"),
        Err(ReliefError::Parse(_))
    ));
}

/// A part directory whose annotation names a part without a mask file, or whose
/// annotation is malformed, is an error naming the file.
#[test]
fn part_directory_errors_name_the_file() {
    let dir = std::env::temp_dir().join(format!("inkgraph-relief-partsdir-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("annotation.ron"), r#"(order: ["body", "head"])"#).unwrap();
    let img = image::GrayImage::from_pixel(8, 8, image::Luma([255]));
    img.save(dir.join("body.png")).unwrap();
    let e = annotation::load_parts_dir(&dir).unwrap_err().to_string();
    assert!(e.contains("head.png"), "{e}");
    std::fs::write(dir.join("annotation.ron"), "(order: [1,").unwrap();
    let e = annotation::load_parts_dir(&dir).unwrap_err().to_string();
    assert!(e.contains("annotation.ron"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
    // the shipped characters load
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/char1");
    let (parts, ann) = annotation::load_parts_dir(&data).unwrap();
    assert_eq!(parts.len(), ann.order.len());
}
