//! `rigid.analyse`: one quadratic D per drawn exemplar, each a memoized work item.

use inkgraph_graph::{choice, node, FrameSeq, NodeError, RunCtx};
use inkgraph_register::quadratic::Quadratic;
use inkgraph_rigid::analysis::{self, Analysed, AnalysisParams, Drawn, Method};
use inkgraph_rigid::Trajectory;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{write_frames, RigidAnalysis, StylePairs, CITE_ANALYSIS};

choice! {
    /// How an exemplar is registered onto its proxy.
    pub enum MethodKind {
        /// Silhouette moments, then closest points between the proxy outline and the ink,
        /// D refitted with a ridge to the identity.
        Outline = "outline",
        /// The kernel's push loop (block matching + quadratic fit), the centroid pinned.
        Push = "push",
    }
}

/// What one exemplar's registration stores (the memo's value).
#[derive(Serialize, Deserialize)]
struct Record {
    d_pix: [[f64; 6]; 2],
    d: [[f64; 6]; 2],
}

/// The bytes one exemplar's registration depends on: the method, the body's shape and
/// state at that frame, the drawing.
fn item_key(t: &Trajectory, d: &Drawn, method: MethodKind) -> Vec<u8> {
    let mut k = Vec::new();
    k.extend_from_slice(
        format!(
            "{method:?}|{:?}|{:?}|{:?}|",
            t.scene.bodies[d.body],
            t.scene.size,
            t.state(d.frame, d.body)
        )
        .as_bytes(),
    );
    k.extend_from_slice(&(d.image.width as u64).to_le_bytes());
    k.extend_from_slice(&(d.image.height as u64).to_le_bytes());
    d.image
        .data
        .iter()
        .for_each(|v| k.extend_from_slice(&v.to_bits().to_le_bytes()));
    k
}

/// Registers every exemplar (in parallel; each one memoized on its own bytes, so adding
/// one drawing re-registers that drawing alone).
fn analyse_all(
    ctx: &RunCtx,
    pairs: &StylePairs,
    p: &AnalysisParams,
    kind: MethodKind,
) -> Result<Vec<Analysed>, NodeError> {
    pairs
        .drawn
        .par_iter()
        .enumerate()
        .map(|(i, d)| {
            let t = &pairs.sources[d.source];
            let size = [d.image.width, d.image.height];
            let expect = [
                size[0],
                (size[0] as f64 * t.scene.size[1] as f64 / t.scene.size[0] as f64).round() as usize,
            ];
            analysis::check(
                t,
                d,
                expect,
                &format!(
                    "exemplar {i} (source {}, frame {}, body {})",
                    d.source, d.frame, d.body
                ),
            )
            .map_err(|e| NodeError::input("pairs", e))?;
            let r = ctx.memo("rigid.exemplar", &item_key(t, d, kind), || {
                let a = analysis::analyse(t, d, p).map_err(|e| NodeError::input("pairs", e))?;
                Ok(Record {
                    d_pix: a.d_pix.d,
                    d: a.d.d,
                })
            })?;
            Ok(Analysed {
                source: d.source,
                frame: d.frame,
                body: d.body,
                d_pix: Quadratic { d: r.d_pix },
                d: Quadratic { d: r.d },
            })
        })
        .collect()
}

node! {
    /// Registers every drawn exemplar onto its proxy frame with one quadratic deformation
    /// D (thesis ch. 5 §5.1; D also in the body's normalized frame `u = (p − c)/s`), and
    /// extracts its residual f^r = D⁻¹(f^e) (§6). Each exemplar is its own cached work
    /// item: adding one drawing re-registers that drawing alone.
    pub mod analyse = "rigid.analyse", cites CITE_ANALYSIS;
    params {
        /// "outline" (moments + closest points, ridge to the identity) or "push" (the kernel's block-matching push loop).
        method: MethodKind = MethodKind::Outline;
    }
    inputs {
        /// Source simulations and drawn exemplars.
        pairs: StylePairs,
    }
    outputs {
        /// The pairs with one D per exemplar.
        analysis: RigidAnalysis,
        /// The residual frames f^r, in exemplar order.
        residuals: FrameSeq,
        /// Per exemplar: source, frame, body, D (pixels) and D (normalized).
        table: serde_json::Value,
    }
    run(ctx, p, inp) {
        let params = AnalysisParams { method: match p.method { MethodKind::Outline => Method::Outline, MethodKind::Push => Method::Push }, ..AnalysisParams::default() };
        if inp.pairs.drawn.is_empty() {
            return Err(NodeError::input("pairs", "no exemplar to analyse"));
        }
        let analysed = analyse_all(ctx, inp.pairs, &params, p.method)?;
        let residuals: Vec<_> = inp.pairs.drawn.iter().zip(&analysed)
            .map(|(d, a)| analysis::residual(d, a).map_err(|e| NodeError::other(e.to_string())))
            .collect::<Result<_, _>>()?;
        let table = serde_json::json!(analysed.iter().map(|a| serde_json::json!({
            "source": a.source, "frame": a.frame, "body": a.body, "d_pix": a.d_pix.d, "d": a.d.d,
        })).collect::<Vec<_>>());
        Ok(Outputs {
            residuals: write_frames(ctx, &residuals)?,
            analysis: RigidAnalysis { pairs: inp.pairs.clone(), analysed },
            table,
        })
    }
}
