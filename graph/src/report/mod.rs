//! Run reports: `report.json` plus `report.html` with the graph drawn by node
//! status, thumbnails of outputs (images, frames, meshes by their render,
//! custom values through their registered preview), GIF and MP4 previews
//! inline.

mod html;
pub mod layout;

use std::fs;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::events::{NodeReport, Status};
use crate::export::write_png;
use crate::hash::ContentId;
use crate::plan::Plan;
use crate::preview::{over_checker, render_mesh_preview, thumbnail};
use crate::registry::Registry;
use crate::value::{Image, Value};

/// Longest side of a report thumbnail in pixels.
pub const THUMB: u32 = 256;

/// One named output in the report.
#[derive(Debug, Clone, Serialize)]
pub struct OutputReport {
    pub name: String,
    pub node: String,
    pub port: String,
    pub value_type: String,
    pub content_id: Option<ContentId>,
    /// Files written under `--out`, relative to it.
    pub files: Vec<String>,
    /// Thumbnails, relative to the report folder.
    pub thumbs: Vec<String>,
    /// Table/scalar outputs inline.
    pub data: Option<serde_json::Value>,
}

/// One node of the graph as drawn in the report.
#[derive(Debug, Clone, Serialize)]
pub struct GraphNode {
    pub id: String,
    pub op: String,
}

/// One connection: output `port` of node `from` feeds input `input` of node `to`
/// (indices into [`RunReport::graph_nodes`]).
#[derive(Debug, Clone, Serialize)]
pub struct GraphEdge {
    pub from: usize,
    pub to: usize,
    pub port: String,
    pub input: String,
}

/// The whole run.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    pub graph: String,
    pub variant: String,
    pub ok: bool,
    /// Worker threads the run used (the resolved count, never 0).
    pub threads: usize,
    pub wall_ms: f64,
    /// Nodes the run touched, in topological order.
    pub nodes: Vec<NodeReport>,
    pub outputs: Vec<OutputReport>,
    /// Every node of the graph, in topological order, and its connections.
    pub graph_nodes: Vec<GraphNode>,
    pub graph_edges: Vec<GraphEdge>,
}

impl RunReport {
    /// The graph part of a report of `plan`: every node in topological order
    /// and every connection.
    pub fn graph_of(plan: &Plan) -> (Vec<GraphNode>, Vec<GraphEdge>) {
        let g = &plan.graph;
        let mut at = vec![0usize; g.nodes.len()];
        for (k, &i) in plan.order.iter().enumerate() {
            at[i] = k;
        }
        let nodes = plan
            .order
            .iter()
            .map(|&i| GraphNode {
                id: g.nodes[i].id.clone(),
                op: g.nodes[i].op.spec().name.to_string(),
            })
            .collect();
        let mut edges = Vec::new();
        for &i in &plan.order {
            let spec = g.nodes[i].op.spec();
            for (pi, port) in g.nodes[i].inputs.iter().enumerate() {
                for src in port {
                    edges.push(GraphEdge {
                        from: at[src.node],
                        to: at[i],
                        port: g.nodes[src.node].op.spec().outputs[src.port.index()]
                            .name
                            .to_string(),
                        input: spec.inputs[pi].name.to_string(),
                    });
                }
            }
        }
        (nodes, edges)
    }

    /// Status of each of [`RunReport::graph_nodes`]: `None` for nodes the run
    /// did not need (not upstream of a goal, or behind a cache hit).
    pub fn statuses(&self) -> Vec<Option<Status>> {
        self.graph_nodes
            .iter()
            .map(|g| self.nodes.iter().find(|n| n.node == g.id).map(|n| n.status))
            .collect()
    }
}

/// Preview pictures of a value: `(file name, picture)`, at most [`THUMB`]
/// pixels per side, alpha shown over a checkerboard.
pub fn previews(reg: &Registry, value: &Value, name: &str) -> Vec<(String, Image)> {
    raw_previews(reg, value, name)
        .into_iter()
        .map(|(f, img)| (f, over_checker(&img)))
        .collect()
}

fn raw_previews(reg: &Registry, value: &Value, name: &str) -> Vec<(String, Image)> {
    let mut imgs = Vec::new();
    match value {
        Value::Image(i) => imgs.push((format!("{name}.png"), thumbnail(i, THUMB))),
        Value::Frames(seq) => {
            let picks: Vec<usize> = if seq.len <= 3 {
                (0..seq.len).collect()
            } else {
                vec![0, seq.len / 2, seq.len - 1]
            };
            for k in picks {
                if let Ok(f) = seq.frame(k) {
                    imgs.push((format!("{name}_f{k:05}.png"), thumbnail(&f, THUMB)));
                }
            }
        }
        Value::Mesh(m) => imgs.push((format!("{name}.png"), render_mesh_preview(m, THUMB / 2))),
        Value::Custom(c) => {
            if let Some(p) = reg.preview(c.type_name()) {
                for (suffix, img) in p(value) {
                    imgs.push((format!("{name}{suffix}.png"), thumbnail(&img, THUMB)));
                }
            }
        }
        _ => {}
    }
    imgs
}

/// Write thumbnails of an output value into `dir`; returns file names.
pub fn write_thumbs(reg: &Registry, value: &Value, dir: &Path, name: &str) -> Vec<String> {
    let imgs = previews(reg, value, name);
    let _ = fs::create_dir_all(dir);
    imgs.into_iter()
        .filter(|(f, img)| write_png(img, &dir.join(f)).is_ok())
        .map(|(f, _)| f)
        .collect()
}

/// Write `report.json` and `report.html` into `dir`. The graph is drawn by
/// Graphviz `dot` where it is installed, else by [`layout::svg`].
pub fn write_report(r: &RunReport, dir: &Path) -> std::io::Result<(PathBuf, PathBuf)> {
    fs::create_dir_all(dir)?;
    let json = dir.join("report.json");
    let tmp = dir.join(".report.json.tmp");
    fs::write(&tmp, serde_json::to_string_pretty(r).unwrap())?;
    fs::rename(&tmp, &json)?;
    let statuses = r.statuses();
    let drawing = layout::dot_svg(&r.graph_nodes, &r.graph_edges, &statuses)
        .unwrap_or_else(|| layout::svg(&r.graph_nodes, &r.graph_edges, &statuses));
    let html = dir.join("report.html");
    let tmp = dir.join(".report.html.tmp");
    fs::write(&tmp, html::page(r, &drawing))?;
    fs::rename(&tmp, &html)?;
    Ok((json, html))
}
