//! The graph drawn for the report, nodes coloured by status: by Graphviz
//! `dot` where it is installed ([`dot_svg`]), else by a built-in layered
//! layout ([`svg`]): ranks by longest path from the sources, the order within
//! each rank by barycentre sweeps (Sugiyama, Tagawa, Toda 1981, §3), left to
//! right like `rankdir=LR`.

use std::fmt::Write as _;
use std::io::Write as _;
use std::process::{Command, Stdio};

use super::html::esc;
use super::{GraphEdge, GraphNode};
use crate::events::Status;

/// `(css class, fill colour, legend label)` of each drawn status.
pub const STATUS_STYLES: [(&str, &str, &str); 5] = [
    ("ran", "#f6c177", "ran"),
    ("cached", "#9fd89f", "cached"),
    ("failed", "#f08080", "failed"),
    ("not_run", "#d0d0d0", "not run"),
    ("unneeded", "#ffffff", "not needed"),
];

/// The style of a node with this status (`None`: not needed by the run).
pub fn style_of(s: Option<Status>) -> (&'static str, &'static str) {
    let k = match s {
        Some(Status::Ran) => 0,
        Some(Status::Cached | Status::Cutoff) => 1,
        Some(Status::Failed) => 2,
        Some(Status::NotRun) => 3,
        None => 4,
    };
    (STATUS_STYLES[k].0, STATUS_STYLES[k].1)
}

/// Rank and position within the rank of every node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    pub rank: Vec<usize>,
    pub slot: Vec<usize>,
    /// Nodes of each rank, in slot order.
    pub ranks: Vec<Vec<usize>>,
}

/// Lay out `n` nodes in topological order (every edge goes from a lower index
/// to a higher one): rank = longest path from a source, then four down and up
/// sweeps ordering each rank by the mean slot of its neighbours in the ranks
/// before (down) or after (up), ties kept in their current order.
pub fn layered(n: usize, edges: &[(usize, usize)]) -> Layout {
    let mut rank = vec![0usize; n];
    let mut preds = vec![Vec::new(); n];
    let mut succs = vec![Vec::new(); n];
    for &(a, b) in edges {
        preds[b].push(a);
        succs[a].push(b);
    }
    for i in 0..n {
        rank[i] = preds[i].iter().map(|&p| rank[p] + 1).max().unwrap_or(0);
    }
    let depth = rank.iter().max().map_or(0, |r| r + 1);
    let mut ranks: Vec<Vec<usize>> = vec![Vec::new(); depth];
    for i in 0..n {
        ranks[rank[i]].push(i);
    }
    let mut slot = vec![0usize; n];
    let set_slots = |ranks: &Vec<Vec<usize>>, slot: &mut Vec<usize>| {
        for r in ranks {
            for (k, &i) in r.iter().enumerate() {
                slot[i] = k;
            }
        }
    };
    set_slots(&ranks, &mut slot);
    for _ in 0..4 {
        for down in [true, false] {
            let order: Vec<usize> = if down {
                (1..depth).collect()
            } else {
                (0..depth.saturating_sub(1)).rev().collect()
            };
            for r in order {
                let nb = if down { &preds } else { &succs };
                let mut keyed: Vec<(f64, usize, usize)> = ranks[r]
                    .iter()
                    .map(|&i| {
                        let ns = &nb[i];
                        let b = if ns.is_empty() {
                            slot[i] as f64
                        } else {
                            ns.iter().map(|&j| slot[j] as f64).sum::<f64>() / ns.len() as f64
                        };
                        (b, slot[i], i)
                    })
                    .collect();
                keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                ranks[r] = keyed.into_iter().map(|k| k.2).collect();
                set_slots(&ranks, &mut slot);
            }
        }
    }
    Layout { rank, slot, ranks }
}

const BOX_W: f64 = 180.0;
const BOX_H: f64 = 40.0;
const GAP_X: f64 = 60.0;
const GAP_Y: f64 = 16.0;
const PAD: f64 = 10.0;

/// Text cut to `n` characters, with an ellipsis when cut.
fn cut(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(n - 1).collect();
        t.push('…');
        t
    }
}

/// The built-in drawing: one rounded box per node (`<g class="node st-STATUS"
/// data-node=ID>`, filled with the status colour), one curve per connection
/// (`<path class=edge data-from=ID data-to=ID>`).
pub fn svg(nodes: &[GraphNode], edges: &[GraphEdge], status: &[Option<Status>]) -> String {
    let pairs: Vec<(usize, usize)> = edges.iter().map(|e| (e.from, e.to)).collect();
    let l = layered(nodes.len(), &pairs);
    let tallest = l.ranks.iter().map(Vec::len).max().unwrap_or(0) as f64;
    let pos = |i: usize| -> (f64, f64) {
        let shift = (tallest - l.ranks[l.rank[i]].len() as f64) * (BOX_H + GAP_Y) / 2.0;
        (
            PAD + l.rank[i] as f64 * (BOX_W + GAP_X),
            PAD + shift + l.slot[i] as f64 * (BOX_H + GAP_Y),
        )
    };
    let width = 2.0 * PAD + l.ranks.len() as f64 * (BOX_W + GAP_X) - GAP_X;
    let height = 2.0 * PAD + tallest * (BOX_H + GAP_Y) - GAP_Y;
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"graph-drawing builtin\" width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {width:.0} {height:.0}\" font-family=\"system-ui,sans-serif\">\
<defs><marker id=\"arrow\" viewBox=\"0 0 10 10\" refX=\"10\" refY=\"5\" markerWidth=\"7\" markerHeight=\"7\" orient=\"auto\"><path d=\"M0,0L10,5L0,10z\" fill=\"#666\"/></marker></defs>"
    );
    for e in edges {
        let (ax, ay) = pos(e.from);
        let (bx, by) = pos(e.to);
        let (x1, y1, x2, y2) = (ax + BOX_W, ay + BOX_H / 2.0, bx, by + BOX_H / 2.0);
        let c = (x2 - x1).abs() / 2.0;
        let _ = write!(
            s,
            "<path class=\"edge\" data-from=\"{}\" data-to=\"{}\" d=\"M{x1:.1},{y1:.1} C{:.1},{y1:.1} {:.1},{y2:.1} {x2:.1},{y2:.1}\" fill=\"none\" stroke=\"#666\" marker-end=\"url(#arrow)\"><title>{}.{} → {}.{}</title></path>",
            esc(&nodes[e.from].id),
            esc(&nodes[e.to].id),
            x1 + c,
            x2 - c,
            esc(&nodes[e.from].id),
            esc(&e.port),
            esc(&nodes[e.to].id),
            esc(&e.input)
        );
    }
    for (i, n) in nodes.iter().enumerate() {
        let (x, y) = pos(i);
        let (class, fill) = style_of(status.get(i).copied().flatten());
        let dash = if class == "unneeded" {
            " stroke-dasharray=\"4 3\""
        } else {
            ""
        };
        let _ = write!(
            s,
            "<g class=\"node st-{class}\" data-node=\"{}\"><title>{} ({}): {class}</title>\
<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{BOX_W}\" height=\"{BOX_H}\" rx=\"6\" fill=\"{fill}\" stroke=\"#555\"{dash}/>\
<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"13\" font-weight=\"bold\">{}</text>\
<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" fill=\"#333\">{}</text></g>",
            esc(&n.id),
            esc(&n.id),
            esc(&n.op),
            x + 8.0,
            y + 17.0,
            esc(&cut(&n.id, 24)),
            x + 8.0,
            y + 32.0,
            esc(&cut(&n.op, 28)),
        );
    }
    s.push_str("</svg>");
    s
}

/// The graph in Graphviz's language, nodes filled with their status colour.
pub fn dot_source(nodes: &[GraphNode], edges: &[GraphEdge], status: &[Option<Status>]) -> String {
    let q = |s: &str| {
        s.replace('\\', "\\\\")
            .replace('"', "\\\"")
            .replace('\n', "\\n")
    };
    let mut s = String::from(
        "digraph inkgraph {\n  rankdir=LR;\n  node [shape=box, style=\"rounded,filled\", fontname=\"Helvetica\", fontsize=11];\n",
    );
    for (i, n) in nodes.iter().enumerate() {
        let (class, fill) = style_of(status.get(i).copied().flatten());
        let style = if class == "unneeded" {
            ", style=\"rounded,filled,dashed\""
        } else {
            ""
        };
        let _ = writeln!(
            s,
            "  n{i} [label=\"{}\\n{}\", fillcolor=\"{fill}\", class=\"node st-{class}\"{style}];",
            q(&n.id),
            q(&n.op)
        );
    }
    for e in edges {
        let _ = writeln!(s, "  n{} -> n{} [class=\"edge\"];", e.from, e.to);
    }
    s.push_str("}\n");
    s
}

/// The drawing by Graphviz `dot -Tsvg`; `None` where `dot` is not installed
/// or fails.
pub fn dot_svg(
    nodes: &[GraphNode],
    edges: &[GraphEdge],
    status: &[Option<Status>],
) -> Option<String> {
    let mut child = Command::new("dot")
        .arg("-Tsvg")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .ok()?;
    let src = dot_source(nodes, edges, status);
    child.stdin.take()?.write_all(src.as_bytes()).ok()?;
    let out = child.wait_with_output().ok()?;
    if !out.status.success() {
        return None;
    }
    let text = String::from_utf8(out.stdout).ok()?;
    // Inline SVG: drop the XML prolog and doctype.
    text.find("<svg").map(|k| text[k..].to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(id: &str, op: &str) -> GraphNode {
        GraphNode {
            id: id.into(),
            op: op.into(),
        }
    }

    fn edge(from: usize, to: usize) -> GraphEdge {
        GraphEdge {
            from,
            to,
            port: "image".into(),
            input: "items".into(),
        }
    }

    /// Pairs of edges between the same two ranks that cross.
    fn crossings(l: &Layout, edges: &[(usize, usize)]) -> usize {
        let mut n = 0;
        for (k, &(a, b)) in edges.iter().enumerate() {
            for &(c, d) in &edges[k + 1..] {
                let same = l.rank[a] == l.rank[c] && l.rank[b] == l.rank[d];
                let (sa, sb, sc, sd) = (l.slot[a], l.slot[b], l.slot[c], l.slot[d]);
                if same && ((sa < sc && sb > sd) || (sa > sc && sb < sd)) {
                    n += 1;
                }
            }
        }
        n
    }

    #[test]
    fn ranks_follow_the_longest_path_and_slots_are_distinct() {
        // 0 → 1 → 3, 0 → 3, 2 → 3, 3 → 4
        let edges = [(0, 1), (1, 3), (0, 3), (2, 3), (3, 4)];
        let l = layered(5, &edges);
        assert_eq!(l.rank, vec![0, 1, 0, 2, 3]);
        for &(a, b) in &edges {
            assert!(l.rank[a] < l.rank[b]);
        }
        for (r, nodes) in l.ranks.iter().enumerate() {
            for (s, &i) in nodes.iter().enumerate() {
                assert_eq!((l.rank[i], l.slot[i]), (r, s));
            }
        }
        assert_eq!(l.ranks.iter().map(Vec::len).sum::<usize>(), 5);
    }

    #[test]
    fn barycentre_sweeps_undo_a_crossing() {
        // Sources 0, 1; 0 feeds 3 and 1 feeds 2: in index order the edges cross.
        let edges = [(0, 3), (1, 2)];
        let l = layered(4, &edges);
        assert_eq!(l.ranks[1], vec![3, 2]);
        assert_eq!(crossings(&l, &edges), 0);
        // A two-rank K(2,2) minus nothing crosses once whatever the order.
        let k22 = [(0, 2), (0, 3), (1, 2), (1, 3)];
        assert_eq!(crossings(&layered(4, &k22), &k22), 1);
    }

    #[test]
    fn the_svg_draws_every_node_in_its_status_colour_and_every_edge() {
        let nodes = vec![
            node("video", "timelapse.generate"),
            node("cc", "timelapse.color_correct"),
            node("l0", "timelapse.l0"),
            node("sheet", "viz.contact_sheet"),
            node("quality", "timelapse.evaluate"),
            node("unused", "gen.pattern"),
        ];
        let edges = vec![edge(0, 1), edge(1, 2), edge(0, 3), edge(2, 3), edge(2, 4)];
        let status = vec![
            Some(Status::Cached),
            Some(Status::Ran),
            Some(Status::Failed),
            Some(Status::NotRun),
            Some(Status::Cutoff),
            None,
        ];
        let s = svg(&nodes, &edges, &status);
        assert!(s.starts_with("<svg") && s.ends_with("</svg>"));
        let want = [
            ("video", "cached", "#9fd89f"),
            ("cc", "ran", "#f6c177"),
            ("l0", "failed", "#f08080"),
            ("sheet", "not_run", "#d0d0d0"),
            ("quality", "cached", "#9fd89f"),
            ("unused", "unneeded", "#ffffff"),
        ];
        assert_eq!(s.matches("<g class=\"node ").count(), nodes.len());
        for (id, class, fill) in want {
            let at = s
                .find(&format!("<g class=\"node st-{class}\" data-node=\"{id}\">"))
                .unwrap_or_else(|| panic!("{id} not drawn as {class}:\n{s}"));
            let rect = &s[at..at + s[at..].find("/>").unwrap()];
            assert!(rect.contains(&format!("fill=\"{fill}\"")), "{id}: {rect}");
        }
        assert_eq!(s.matches("<path class=\"edge\"").count(), edges.len());
        for e in &edges {
            let tag = format!(
                "data-from=\"{}\" data-to=\"{}\"",
                nodes[e.from].id, nodes[e.to].id
            );
            assert!(s.contains(&tag), "edge {tag} missing");
        }
    }

    #[test]
    fn node_text_is_escaped_and_cut() {
        let nodes = vec![node("a<b>&\"c\"", "an.op.with.a.very.long.name.indeed.yes")];
        let s = svg(&nodes, &[], &[Some(Status::Ran)]);
        assert!(
            s.contains("data-node=\"a&lt;b&gt;&amp;&quot;c&quot;\""),
            "{s}"
        );
        assert!(!s.contains("a<b>"));
        assert!(s.contains("an.op.with.a.very.long.name…<"), "{s}");
    }

    #[test]
    fn dot_source_fills_nodes_by_status() {
        let nodes = vec![node("a", "x"), node("b\"q", "y")];
        let d = dot_source(&nodes, &[edge(0, 1)], &[Some(Status::Ran), None]);
        assert!(
            d.contains("n0 [label=\"a\\nx\", fillcolor=\"#f6c177\""),
            "{d}"
        );
        assert!(d.contains("label=\"b\\\"q\\ny\""), "{d}");
        assert!(d.contains("dashed"));
        assert!(d.contains("n0 -> n1"));
    }
}
