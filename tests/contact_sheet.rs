//! Captioned contact sheets (issue 19): each cell is captioned with its input's
//! `node.port` (or a `labels` entry) and, for sequences, the frame index; the
//! frames of a sequence are spread over it; the whole sheet matches a golden
//! image within a tolerance; renaming an input node re-runs the sheet.

mod common;

use std::path::{Path, PathBuf};

use inkgraph_graph::doc::DocLimits;
use inkgraph_graph::plan::{Plan, PlanCtx};
use inkgraph_graph::store::Store;
use inkgraph_graph::{session, Image, Value};
use inkgraph_nodes::basic::font::{self, LINE};
use inkgraph_nodes::basic::sheet::{caption_height, BACKGROUND, INK};

const GRAPH: &str = r#"Graph(version: 1, nodes: {
    "checker":  Node(op: "gen.pattern", params: (kind: "checker", width: 90, height: 40)),
    "gradient": Node(op: "gen.pattern", params: (kind: "gradient", width: 90, height: 40)),
    "moving":   Node(op: "gen.frames", params: (width: 90, height: 40, frames: 24)),
    "sheet":    Node(op: "viz.contact_sheet", params: (cell: 96, frames_per_seq: 2, columns: 4),
                     inputs: (items: ["checker.image", "gradient.image", "moving.frames"])),
    "labelled": Node(op: "viz.contact_sheet", params: (cell: 96, at: [0.0, 0.5], labels: ["left", "the moving disks"]),
                     inputs: (items: ["checker", "moving.frames"])),
}, outputs: { "sheet": "sheet.image", "labelled": "labelled.image" })"#;

fn run_sheets() -> (Image, Image) {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("g.ron");
    std::fs::write(&g, GRAPH).unwrap();
    let outs = common::mem::run_in_memory(&g, &[], 2);
    let img = |name: &str| match common::mem::get(&outs, name) {
        Value::Image(i) => (**i).clone(),
        v => panic!("{name}: {}", v.value_type()),
    };
    (img("sheet"), img("labelled"))
}

/// The caption strip a cell `cw` wide should carry: `lines` drawn in the
/// built-in font at scale 1 on the sheet's background.
fn expected_strip(cw: u32, lines: &[&str], rows: usize) -> Vec<u8> {
    let h = caption_height(rows, 1);
    let mut buf = vec![BACKGROUND; (cw * h * 3) as usize];
    for (l, text) in lines.iter().enumerate() {
        font::draw_text(
            &mut buf,
            cw,
            h,
            0,
            2 + (l as u32 * LINE) as i64,
            text,
            1,
            INK,
        );
    }
    Image::from_f32(cw, h, 3, buf).to_u8()
}

/// The `w`×`h` region of `img` at (`x`, `y`) as RGB8.
fn region(img: &Image, x: u32, y: u32, w: u32, h: u32) -> Vec<u8> {
    let all = img.to_u8();
    let mut out = Vec::new();
    for yy in y..y + h {
        let row = ((yy * img.width + x) * 3) as usize;
        out.extend_from_slice(&all[row..row + (w * 3) as usize]);
    }
    out
}

#[test]
fn cells_are_captioned_with_their_input_and_frame() {
    let (sheet, labelled) = run_sheets();
    // 4 cells of 90x40 (never upscaled) in one row, 4 px padding, two caption lines.
    let cap = caption_height(2, 1);
    assert_eq!(cap, 2 * LINE + 2);
    assert_eq!((sheet.width, sheet.height), (4 * 94 + 4, 40 + cap + 8));
    // gen.frames made 24 frames; two of them, spread to the last: 12 and 23.
    let want: [&[&str]; 4] = [
        &["checker.image"],
        &["gradient.image"],
        &["moving.frames", "frame 12"],
        &["moving.frames", "frame 23"],
    ];
    for (i, lines) in want.iter().enumerate() {
        let ox = 4 + 94 * i as u32;
        let got = region(&sheet, ox, 4 + 40, 90, cap);
        assert_eq!(
            got,
            expected_strip(90, lines, 2),
            "caption of cell {i}: {lines:?}"
        );
    }
    // `labels` replace the names, cut to the cell (90 px: 15 characters);
    // `at` picks frames 0 and round(0.5 * 23) = 12.
    assert_eq!(
        (labelled.width, labelled.height),
        (3 * 94 + 4, 40 + cap + 8)
    );
    let want: [&[&str]; 3] = [
        &["left"],
        &["the moving di..", "frame 0"],
        &["the moving di..", "frame 12"],
    ];
    for (i, lines) in want.iter().enumerate() {
        let got = region(&labelled, 4 + 94 * i as u32, 44, 90, cap);
        assert_eq!(
            got,
            expected_strip(90, lines, 2),
            "labelled cell {i}: {lines:?}"
        );
    }
    // The third cell of each is frame 12 of the same sequence.
    assert_eq!(
        region(&sheet, 4 + 2 * 94, 4, 90, 40),
        region(&labelled, 4 + 2 * 94, 4, 90, 40)
    );
}

fn golden_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .join("tests/golden/contact_sheet_captions.png")
}

/// Per channel, at most 0.2 % of the values may differ, and none by more than
/// 3/255 (room for float rounding elsewhere, none for a moved caption).
#[test]
fn the_captioned_sheet_matches_its_golden_image() {
    let (sheet, _) = run_sheets();
    let got = sheet.to_u8();
    let path = golden_path();
    if std::env::var_os("INKGRAPH_BLESS").is_some() {
        image::save_buffer(
            &path,
            &got,
            sheet.width,
            sheet.height,
            image::ColorType::Rgb8,
        )
        .unwrap();
    }
    let want = image::open(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (INKGRAPH_BLESS=1 writes it)", path.display()))
        .to_rgb8();
    assert_eq!((want.width(), want.height()), (sheet.width, sheet.height));
    let mut off = 0usize;
    let mut worst = 0u8;
    for (a, b) in got.iter().zip(want.as_raw()) {
        let d = a.abs_diff(*b);
        worst = worst.max(d);
        off += usize::from(d > 0);
    }
    assert!(
        worst <= 3,
        "a value differs by {worst}/255 from the golden image"
    );
    assert!(
        off * 500 <= got.len(),
        "{off} of {} values differ from the golden image",
        got.len()
    );
}

/// Captions come from node ids, so the ids of a sheet's inputs enter its keys:
/// renaming an input node gives the sheet a new plan key (and only the sheet
/// and the renamed node).
#[test]
fn renaming_an_input_node_changes_only_the_sheets_key() {
    let dir = tempfile::tempdir().unwrap();
    let keys = |text: &str| {
        let g = dir.path().join("g.ron");
        std::fs::write(&g, text).unwrap();
        let l = session::load(&g, &[], DocLimits::default())
            .unwrap_or_else(|e| panic!("{}", e.render(false)));
        let reg = inkgraph_nodes::registry();
        let v = session::variants(&l, &reg, &DocLimits::default()).unwrap();
        let store = Store::in_memory(1 << 20);
        let p = Plan::new(
            v.into_iter().next().unwrap().graph,
            PlanCtx::default(),
            &store,
        )
        .unwrap();
        p.graph()
            .nodes
            .iter()
            .zip(p.plan_keys())
            .map(|(n, k)| (n.id.clone(), *k))
            .collect::<std::collections::BTreeMap<_, _>>()
    };
    let a = keys(GRAPH);
    let b = keys(
        &GRAPH
            .replace("\"gradient\":", "\"ramp\":")
            .replace("\"gradient.image\"", "\"ramp.image\""),
    );
    assert_eq!(a["checker"], b["checker"]);
    assert_eq!(
        a["gradient"], b["ramp"],
        "a node's own id never enters its key"
    );
    assert_eq!(a["moving"], b["moving"]);
    assert_eq!(
        a["labelled"], b["labelled"],
        "labelled does not read gradient"
    );
    assert_ne!(a["sheet"], b["sheet"], "its caption changed");
}

/// The demo's stages sheet shows, for every stage, the frame its `at` picks;
/// in the input that frame has the hand in view (over 1 % of the canvas) and
/// paint beside it (over 3 % of the canvas changed from the blank start
/// where there is no hand), so the sheet shows what the cleaning removes and
/// what it keeps.
#[test]
fn the_demo_stages_sheet_shows_hand_and_paint() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let demo = repo.join("graphs/demo.ron");
    let l = session::load(&demo, &[], DocLimits::default())
        .unwrap_or_else(|e| panic!("{}", e.render(false)));
    let reg = inkgraph_nodes::registry();
    let v = session::variants(&l, &reg, &DocLimits::default()).unwrap();
    let g = &v[0].graph;
    let param = |node: &str, name: &str| {
        let n = g.nodes.iter().find(|n| n.id == node).unwrap();
        n.params.map()[name].clone()
    };
    use inkgraph_graph::ParamValue::{FloatList, Int};
    let (Int(len), Int(k), FloatList(at)) = (
        param("video", "frames"),
        param("stages", "frames_per_seq"),
        param("stages", "at"),
    ) else {
        panic!("unexpected param kinds")
    };
    let frames = inkgraph_nodes::basic::sheet::pick_frames(len as usize, k as usize, &at);
    assert_eq!(frames.len(), 1, "one frame per stage: {frames:?}");
    let ws = common::Ws::new();
    let o = ws.inkgraph(&[
        "run",
        demo.to_str().unwrap(),
        "--target",
        "video",
        "--threads",
        "2",
        "--cache-dir",
        "cache",
        "--out",
        "out",
        "--no-report",
    ]);
    o.expect_code(0);
    let png = |port: &str, f: usize| {
        image::open(ws.path(&format!("out/video.{port}/frame_{f:05}.png")))
            .unwrap_or_else(|e| panic!("video.{port} frame {f}: {e}"))
            .to_rgb8()
    };
    let f = frames[0];
    let (hand, truth, blank) = (png("occluder", f), png("truth", f), png("truth", 0));
    let n = (hand.width() * hand.height()) as usize;
    let in_hand = |i: usize| hand.as_raw()[3 * i] > 127;
    let hand_px = (0..n).filter(|&i| in_hand(i)).count();
    let painted = (0..n)
        .filter(|&i| {
            !in_hand(i)
                && (0..3)
                    .any(|c| truth.as_raw()[3 * i + c].abs_diff(blank.as_raw()[3 * i + c]) > 12)
        })
        .count();
    assert!(
        hand_px * 100 > n,
        "frame {f}: the hand covers {hand_px} of {n} px"
    );
    assert!(
        painted * 100 > 3 * n,
        "frame {f}: {painted} of {n} px painted beside the hand"
    );
}
