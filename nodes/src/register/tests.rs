//! The registration nodes on bad input: every case the issue lists is refused with an
//! error naming the port or param; the `Warp` codec round-trips and never panics.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use inkgraph_graph::node::Inputs;
use inkgraph_graph::params::{ParamMap, ParamValue};
use inkgraph_graph::store::{Blobs, MemBlobs};
use inkgraph_graph::value::{decode, encode};
use inkgraph_graph::{Image, Limits, Mesh, NodeError, RunCtx, Value};
use inkgraph_register::quadratic::Quadratic;
use inkgraph_register::warp::Field;
use proptest::prelude::*;

use super::{MeshLayer, Warp, WarpKind};

/// Runs op `name` with its default params but `set`, on `inputs` (per port, its values).
fn run_op(
    name: &str,
    set: &[(&str, ParamValue)],
    inputs: Vec<Vec<Value>>,
) -> Result<Vec<Value>, NodeError> {
    let reg = crate::registry();
    let op = reg.get(name).expect("registered");
    let mut map = ParamMap::new();
    for p in op.params() {
        if let Some(d) = &p.default {
            map.insert(p.name.to_string(), d.clone());
        }
    }
    for (k, v) in set {
        map.insert(k.to_string(), v.clone());
    }
    let params = op.typed_params(map).expect("params");
    let cancel = AtomicBool::new(false);
    let ctx = RunCtx {
        node: "n",
        op: op.spec().name,
        blobs: Arc::new(MemBlobs::default()),
        cancel: &cancel,
        progress: &|_, _| {},
        frames: None,
        limits: Limits::default(),
        base_dir: PathBuf::new(),
        input_names: vec![],
        memos: inkgraph_graph::Memo::off("n"),
    };
    op.run(
        &ctx,
        &params,
        &Inputs {
            ports: &op.spec().inputs,
            values: inputs,
        },
    )
}

fn img(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> Value {
    let data = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| f(x, y))
        .collect();
    Value::Image(Arc::new(Image::from_f32(w, h, 1, data)))
}

/// A grey drawing: a dark ring of radius 20 around the centre.
fn ring(w: u32) -> Value {
    let c = w as f32 / 2.0;
    img(w, w, move |x, y| {
        let r = (x as f32 - c).hypot(y as f32 - c);
        if (r - 20.0).abs() < 2.0 {
            0.1
        } else {
            1.0
        }
    })
}

/// The ring's disk (radius 24).
fn disk(w: u32) -> Value {
    let c = w as f32 / 2.0;
    img(w, w, move |x, y| {
        ((x as f32 - c).hypot(y as f32 - c) < 24.0) as u8 as f32
    })
}

#[track_caller]
fn expect_input(r: Result<Vec<Value>, NodeError>, port: &str, needle: &str) {
    match r {
        Err(NodeError::Input { port: p, message }) => {
            assert_eq!(p, port, "{message}");
            assert!(message.contains(needle), "{message:?} lacks {needle:?}");
        }
        Err(e) => panic!("expected an error on input `{port}`, got {e}"),
        Ok(_) => panic!("expected an error on input `{port}`"),
    }
}

#[track_caller]
fn expect_param(r: Result<Vec<Value>, NodeError>, param: &str, needle: &str) {
    match r {
        Err(NodeError::Param { param: p, message }) => {
            assert_eq!(p, param, "{message}");
            assert!(message.contains(needle), "{message:?} lacks {needle:?}");
        }
        Err(e) => panic!("expected an error on param `{param}`, got {e}"),
        Ok(_) => panic!("expected an error on param `{param}`"),
    }
}

#[test]
fn empty_masks_are_refused_naming_the_mask_port() {
    let empty = img(96, 96, |_, _| 0.0);
    for op in ["register.arap", "register.quadratic"] {
        let r = run_op(
            op,
            &[],
            vec![vec![ring(96)], vec![empty.clone()], vec![ring(96)]],
        );
        expect_input(r, "mask", "empty");
    }
    let r = run_op(
        "register.dense",
        &[],
        vec![vec![ring(96)], vec![ring(96)], vec![empty.clone()]],
    );
    expect_input(r, "mask", "empty");
    let r = run_op(
        "register.arap_layered",
        &[],
        vec![
            vec![ring(96), ring(96)],
            vec![disk(96), empty],
            vec![ring(96)],
        ],
    );
    expect_input(r, "masks[1]", "empty");
}

#[test]
fn images_of_different_sizes_are_refused_naming_the_port() {
    for op in ["register.arap", "register.quadratic"] {
        let r = run_op(
            op,
            &[],
            vec![vec![ring(96)], vec![disk(96)], vec![ring(80)]],
        );
        expect_input(r, "target", "96x96 but target is 80x80");
        let r = run_op(
            op,
            &[],
            vec![vec![ring(96)], vec![disk(80)], vec![ring(96)]],
        );
        expect_input(r, "mask", "80x80");
    }
    let r = run_op(
        "register.dense",
        &[],
        vec![vec![ring(80)], vec![ring(96)], vec![]],
    );
    expect_input(r, "source", "target is 96x96 but source is 80x80");
    let r = run_op(
        "register.arap_layered",
        &[],
        vec![
            vec![ring(96), ring(80)],
            vec![disk(96), disk(80)],
            vec![ring(96)],
        ],
    );
    expect_input(r, "target", "sources[1] is 80x80");
    let r = run_op(
        "morph.nway",
        &[],
        vec![
            vec![ring(96), ring(80)],
            vec![field_warp(96), field_warp(80)],
        ],
    );
    expect_input(r, "images[1]", "80x80");
    let r = run_op(
        "warp.apply",
        &[],
        vec![vec![ring(96)], vec![disk(80)], vec![field_warp(96)]],
    );
    expect_input(r, "mask", "80x80");
}

fn field_warp(n: usize) -> Value {
    Value::Custom(Arc::new(Warp {
        width: n,
        height: n,
        kind: WarpKind::Field(Field::zeros(n, n)),
    }))
}

#[test]
fn weights_negative_or_summing_to_zero_are_refused_naming_the_param() {
    let two = || {
        vec![
            vec![ring(64), ring(64)],
            vec![field_warp(64), field_warp(64)],
        ]
    };
    let f = |v: Vec<f64>| vec![("weights", ParamValue::FloatList(v))];
    expect_param(
        run_op("morph.nway", &f(vec![0.0, 0.0]), two()),
        "weights",
        "sum to zero",
    );
    expect_param(
        run_op("morph.nway", &f(vec![-1.0, 2.0]), two()),
        "weights",
        "-1",
    );
    expect_param(
        run_op("morph.nway", &f(vec![1.0]), two()),
        "weights",
        "1 weights for 2",
    );
    let (rest, moved) = (square_mesh(0.0), square_mesh(1.0));
    let meshes = || vec![vec![rest.clone()], vec![rest.clone(), moved.clone()]];
    expect_param(
        run_op("morph.nway_arap", &f(vec![0.0, 0.0]), meshes()),
        "weights",
        "sum to zero",
    );
    expect_param(
        run_op("morph.nway_arap", &f(vec![2.0, -0.5]), meshes()),
        "weights",
        "-0.5",
    );
}

/// Two triangles over the unit square, its right side moved by `dx`.
fn square_mesh(dx: f32) -> Value {
    Value::Mesh(Arc::new(Mesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0 + dx, 0.0, 0.0],
            [1.0 + dx, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    }))
}

#[test]
fn degenerate_triangles_are_refused_naming_the_port_and_triangle() {
    let flat = Value::Mesh(Arc::new(Mesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [2.0, 2.0, 0.0],
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    }));
    let r = run_op("morph.nway_arap", &[], vec![vec![flat.clone()], vec![flat]]);
    expect_input(r, "reference", "triangle 1 is degenerate");
    // A copy whose triangle is flipped relative to the reference.
    let flipped = Value::Mesh(Arc::new(Mesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [-1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    }));
    let r = run_op(
        "morph.nway_arap",
        &[],
        vec![vec![square_mesh(0.0)], vec![flipped]],
    );
    expect_input(r, "copies[0]", "inverted");
}

#[test]
fn a_lattice_spacing_larger_than_the_shape_is_refused_naming_the_param() {
    let set = [("spacing", ParamValue::Int(64))];
    for op in ["register.arap", "register.quadratic"] {
        let r = run_op(
            op,
            &set,
            vec![vec![ring(96)], vec![disk(96)], vec![ring(96)]],
        );
        expect_param(r, "spacing", "larger than the shape (47x47 px)");
    }
    let r = run_op(
        "register.arap_layered",
        &set,
        vec![vec![ring(96)], vec![disk(96)], vec![ring(96)]],
    );
    expect_param(r, "spacing", "larger than the shape");
}

#[test]
fn malformed_lists_are_refused_naming_the_port_or_param() {
    let r = run_op(
        "register.arap_layered",
        &[],
        vec![vec![ring(96), ring(96)], vec![disk(96)], vec![ring(96)]],
    );
    expect_input(r, "masks", "1 mask(s) for 2 source(s)");
    let three = [("pins", ParamValue::FloatList(vec![1.0, 2.0, 3.0]))];
    let r = run_op(
        "register.arap",
        &three,
        vec![vec![ring(96)], vec![disk(96)], vec![ring(96)]],
    );
    expect_param(r, "pins", "groups of 4");
    let outside = [("pins", ParamValue::FloatList(vec![2.0, 2.0, 3.0, 3.0]))];
    let r = run_op(
        "register.arap",
        &outside,
        vec![vec![ring(96)], vec![disk(96)], vec![ring(96)]],
    );
    expect_param(r, "pins", "outside the lattice");
    let r = run_op(
        "morph.nway",
        &[],
        vec![vec![ring(64), ring(64)], vec![field_warp(64)]],
    );
    expect_input(r, "warps", "1 warp(s) for 2 images");
    let quad = Value::Custom(Arc::new(Warp {
        width: 64,
        height: 64,
        kind: WarpKind::Quadratic(Quadratic::identity()),
    }));
    let r = run_op(
        "morph.nway",
        &[],
        vec![vec![ring(64), ring(64)], vec![field_warp(64), quad]],
    );
    expect_input(r, "warps[1]", "quadratic warp");
    let r = run_op(
        "warp.apply",
        &[("layer", ParamValue::Int(3))],
        vec![vec![ring(8)], vec![], vec![mesh_warp()]],
    );
    expect_param(r, "layer", "layer 3 of a warp with 1 layer");
}

fn mesh_warp() -> Value {
    Value::Custom(Arc::new(Warp {
        width: 8,
        height: 8,
        kind: WarpKind::Meshes(vec![MeshLayer {
            rest: vec![[-0.5, -0.5], [7.5, -0.5], [7.5, 7.5], [-0.5, 7.5]],
            deformed: vec![[0.5, -0.5], [8.5, -0.5], [8.5, 7.5], [0.5, 7.5]],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }]),
    }))
}

#[test]
fn warp_apply_moves_the_image_by_each_kind_of_warp() {
    // A one-pixel shift right, as a mesh, a quadratic and a field.
    let src = img(8, 8, |x, y| (x * 8 + y) as f32 / 64.0);
    let quad = Value::Custom(Arc::new(Warp {
        width: 8,
        height: 8,
        kind: WarpKind::Quadratic(Quadratic::from_affine([[1.0, 0.0], [0.0, 1.0]], [1.0, 0.0])),
    }));
    let field = Value::Custom(Arc::new(Warp {
        width: 8,
        height: 8,
        kind: WarpKind::Field(Field::from_fn(8, 8, |_, _| [-1.0, 0.0])),
    }));
    for w in [mesh_warp(), quad, field] {
        let out = run_op("warp.apply", &[], vec![vec![src.clone()], vec![], vec![w]]).unwrap();
        let Value::Image(o) = &out[0] else { panic!() };
        let o = o.to_f32();
        for y in 0..8 {
            for x in 1..8 {
                let want = ((x - 1) * 8 + y) as f32 / 64.0;
                assert!(
                    (o[y * 8 + x] - want).abs() < 1e-5,
                    "({x}, {y}): {} vs {want}",
                    o[y * 8 + x]
                );
            }
        }
    }
}

fn blobs() -> Arc<dyn Blobs> {
    Arc::new(MemBlobs::default())
}

fn sample_warps() -> Vec<Value> {
    vec![
        mesh_warp(),
        field_warp(3),
        Value::Custom(Arc::new(Warp {
            width: 5,
            height: 4,
            kind: WarpKind::Quadratic(Quadratic {
                d: [
                    [1.0, 0.1, 0.01, 0.0, 0.02, 3.0],
                    [0.0, 0.9, 0.0, 0.01, 0.0, -2.0],
                ],
            }),
        })),
    ]
}

#[test]
fn warps_round_trip_through_their_codec() {
    let reg = crate::registry();
    for v in sample_warps() {
        let bytes = encode(&v);
        let back = decode(&bytes, &reg.codecs, &blobs()).unwrap();
        assert_eq!(back.custom::<Warp>(), v.custom::<Warp>());
        assert_eq!(encode(&back), bytes);
    }
}

proptest! {
    #[test]
    fn truncated_or_corrupted_warps_never_panic(which in 0usize..3, cut in 0usize..400, flip in any::<u8>()) {
        let reg = crate::registry();
        let bytes = encode(&sample_warps()[which]);
        let short = cut % bytes.len();
        prop_assert!(decode(&bytes[..short], &reg.codecs, &blobs()).is_err());
        let mut bad = bytes.clone();
        let i = 4 + cut % (bad.len() - 4);
        bad[i] ^= flip.max(1);
        let _ = decode(&bad, &reg.codecs, &blobs());
    }
}
