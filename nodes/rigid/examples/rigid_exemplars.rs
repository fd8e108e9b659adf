//! Writes the interactive scenario's shipped drawings: the artist model's drawings of a
//! few frames of the held-out ball (24 frames, 128²) and their manifest:
//! `cargo run --release -p inkgraph-rigid --example rigid_exemplars -- graphs/examples/ex`.

use inkgraph_rigid::style::{draw_all, Style};
use inkgraph_rigid::{presets, simulate, EventOptions};

fn main() {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "ex".into()));
    std::fs::create_dir_all(&dir).unwrap();
    let t = simulate(&presets::held_out_ball(24), &EventOptions::default()).unwrap();
    let drawn = draw_all(&t, 0, &Style::default(), [128, 128]);
    let mut entries = Vec::new();
    for f in [15usize, 16, 19] {
        let name = format!("ball_{f:03}.png");
        drawn[f]
            .image
            .to_dynamic()
            .to_luma8()
            .save(dir.join(&name))
            .unwrap();
        entries.push(format!(
            "    (image: \"{name}\", source: 0, frame: {f}, body: 0),"
        ));
    }
    let text = format!(
        "// Drawn frames of the interactive target (rigid_exemplars example).\n[\n{}\n]\n",
        entries.join("\n")
    );
    std::fs::write(dir.join("drawings.manifest"), text).unwrap();
}
