//! `rigid.compare`: quality against ground truth, the contact sheet, the onion skin.

use inkgraph_graph::{node, FrameSeq, Image, NodeError};
use inkgraph_raster::Raster;
use inkgraph_rigid::metrics::{chamfer, iou};
use inkgraph_rigid::render::onion_skin;

use super::{read_frames, CITE};

/// Every `step`-th frame's row: the columns side by side.
fn sheet(columns: &[Vec<Raster>], step: usize) -> Raster {
    let rows: Vec<Raster> = (0..columns[0].len())
        .step_by(step.max(1))
        .map(|f| {
            inkgraph_register::picture::strip(
                &columns.iter().map(|c| c[f].clone()).collect::<Vec<_>>(),
            )
        })
        .collect();
    let w = rows.iter().map(|r| r.width).max().unwrap_or(1);
    let h: usize = rows.iter().map(|r| r.height + 4).sum::<usize>().max(1);
    let mut out = Raster::filled(w, h, &[1.0, 1.0, 1.0]);
    let mut y0 = 0;
    for r in &rows {
        for y in 0..r.height {
            for x in 0..r.width {
                out.pixel_mut(x, y0 + y).copy_from_slice(r.pixel(x, y));
            }
        }
        y0 += r.height + 4;
    }
    out
}

node! {
    /// Compares stylized sequences with the ground truth: per frame the silhouette IoU
    /// and the outline chamfer distance (px) of each result, and their means; a contact
    /// sheet (one column per input: the target proxy, the results, the truth) and an
    /// onion skin of the last result coloured from green to blue by frame (thesis Fig. 2).
    pub mod compare = "rigid.compare", cites CITE;
    params {
        /// Names of the results, in `results` order.
        labels: Vec<String> = Vec::new();
        /// Every how many frames the contact sheet shows a row.
        sheet_step: usize = 4, min = 1;
    }
    inputs {
        /// The target's proxy frames.
        proxy: FrameSeq,
        /// The results to score.
        results: Vec<FrameSeq>,
        /// The ground truth.
        truth: FrameSeq,
    }
    outputs {
        /// Per result: per-frame IoU and chamfer, and their means.
        metrics: serde_json::Value,
        /// Target | results… | truth, every `sheet_step` frames.
        sheet: Image,
        /// The last result as an onion skin (green → blue).
        onion: Image,
    }
    run(_ctx, p, inp) {
        let truth = read_frames(inp.truth, "truth")?;
        let proxy = read_frames(inp.proxy, "proxy")?;
        let mut columns = vec![proxy.clone()];
        let mut metrics = serde_json::Map::new();
        let mut score = |name: String, frames: &[Raster]| {
            let per: Vec<(f64, f64)> = frames.iter().zip(&truth).map(|(a, t)| (iou(a, t), chamfer(a, t))).collect();
            let n = per.len().max(1) as f64;
            metrics.insert(name, serde_json::json!({
                "iou": per.iter().map(|x| x.0).collect::<Vec<_>>(),
                "chamfer": per.iter().map(|x| x.1).collect::<Vec<_>>(),
                "mean_iou": per.iter().map(|x| x.0).sum::<f64>() / n,
                "mean_chamfer": per.iter().map(|x| x.1).sum::<f64>() / n,
            }));
        };
        score("proxy".into(), &proxy);
        for (i, r) in inp.results.iter().enumerate() {
            let frames = read_frames(r, "results")?;
            if frames.len() != truth.len() || frames.first().map(|f| (f.width, f.height)) != truth.first().map(|f| (f.width, f.height)) {
                return Err(NodeError::input("results", format!("result {i} has {} frames of another size than the truth's {}", frames.len(), truth.len())));
            }
            score(p.labels.get(i).cloned().unwrap_or_else(|| format!("result{i}")), &frames);
            columns.push(frames);
        }
        let onion = onion_skin(columns.last().map_or(&[][..], |c| &c[..]));
        columns.push(truth);
        Ok(Outputs {
            metrics: serde_json::Value::Object(metrics),
            sheet: crate::convert::image_from_raster(sheet(&columns, p.sheet_step)),
            onion: crate::convert::image_from_raster(onion),
        })
    }
}
