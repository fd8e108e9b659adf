//! `rigid.load_exemplars`: drawn PNG frames and a RON manifest.

use std::path::Path;

use inkgraph_graph::{node, FilePath, NodeError};
use inkgraph_rigid::analysis::{grey, Drawn};
use serde::Deserialize;

use super::{RigidTrajectory, StylePairs, CITE};

/// One manifest entry.
#[derive(Debug, Deserialize)]
struct Entry {
    /// The drawing (PNG), relative to the manifest.
    image: String,
    /// Index of the source simulation (into `sources`). Default value: 0.
    #[serde(default)]
    source: usize,
    frame: usize,
    /// Default value: 0.
    #[serde(default)]
    body: usize,
    /// The time-varying textured version (§6 Texturing), if any.
    #[serde(default)]
    textured: Option<String>,
}

fn read_png(
    path: &Path,
    limits: &inkgraph_graph::node::Limits,
) -> Result<inkgraph_raster::Raster, NodeError> {
    let img = crate::io::image_file::read_image(path, limits)?;
    Ok(grey(&crate::convert::raster_from_image(&img)))
}

node! {
    /// Reads an artist's drawn frames (PNG) and a RON manifest mapping each drawing to a
    /// source simulation, frame and body: `[(image: "ball_014.png", source: 0, frame: 14,
    /// body: 0, textured: Some("ball_014_tex.png"))]`. Frames may be sparse (the
    /// interactive scenario); the optional textured version is what synthesis copies
    /// while registration uses the outline drawing.
    pub mod load_exemplars = "rigid.load_exemplars", cites CITE;
    params {
        /// The manifest (RON list of entries; paths relative to it).
        manifest: FilePath;
    }
    inputs {
        /// The source simulations the manifest's `source` indices name.
        sources: Vec<RigidTrajectory>,
    }
    outputs {
        /// The sources and their drawings.
        pairs: StylePairs,
    }
    run(ctx, p, inp) {
        let path = p.manifest.as_path();
        let text = std::fs::read_to_string(path).map_err(|e| NodeError::file(path, e))?;
        let entries: Vec<Entry> = ron::from_str(&text).map_err(|e| NodeError::file(path, e))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let sources: Vec<_> = inp.sources.iter().map(|s| s.0.clone()).collect();
        let mut drawn = Vec::new();
        for (i, e) in entries.iter().enumerate() {
            let at = |m: String| NodeError::file(path, format!("entry {i} ({}): {m}", e.image));
            let t = sources.get(e.source).ok_or_else(|| at(format!("source {} is not among the {} sources", e.source, sources.len())))?;
            let image = read_png(&dir.join(&e.image), &ctx.limits)?;
            let textured = e.textured.as_ref().map(|f| read_png(&dir.join(f), &ctx.limits)).transpose()?;
            let d = Drawn { source: e.source, frame: e.frame, body: e.body, image, textured };
            let w = d.image.width;
            let h = (w as f64 * t.scene.size[1] as f64 / t.scene.size[0] as f64).round() as usize;
            inkgraph_rigid::analysis::check(t, &d, [w, h], &format!("entry {i} ({})", e.image)).map_err(|err| NodeError::file(path, err))?;
            if let Some(tx) = &d.textured {
                if (tx.width, tx.height) != (d.image.width, d.image.height) {
                    return Err(at("the textured version's size differs from the drawing's".into()));
                }
            }
            if let Some(f) = drawn.first() {
                let f: &Drawn = f;
                if (f.image.width, f.image.height) != (d.image.width, d.image.height) {
                    return Err(at(format!("the drawing is {}×{}, entry 0's is {}×{} (all drawings share one size)", d.image.width, d.image.height, f.image.width, f.image.height)));
                }
            }
            drawn.push(d);
        }
        Ok(Outputs { pairs: StylePairs { sources, drawn } })
    }
}
