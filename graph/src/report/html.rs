//! `report.html`: the run's summary, the graph drawn by status, the outputs
//! with thumbnails and inline GIF/MP4 previews, and the node table.

use super::layout::STATUS_STYLES;
use super::{OutputReport, RunReport};
use crate::events::Summary;

const STYLE: &str = "body{font:14px system-ui,sans-serif;margin:2em;background:#fafafa}\
table{border-collapse:collapse}td,th{padding:3px 10px;border-bottom:1px solid #ddd;text-align:left}\
td.n{text-align:right;font-variant-numeric:tabular-nums}.ran{color:#b35900}.cached,.cutoff{color:#2a7a2a}\
.failed{color:#c00;font-weight:bold}.not_run{color:#888}\
.out{display:inline-block;margin:8px;vertical-align:top;background:#fff;padding:8px;border:1px solid #ddd}\
.out img,.out video{image-rendering:pixelated;max-width:384px;vertical-align:top}\
.graph{overflow-x:auto;background:#fff;border:1px solid #ddd;padding:8px}\
.legend span{display:inline-block;padding:1px 8px;margin-right:6px;border:1px solid #888;border-radius:4px}";

pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The whole page; `drawing` is the graph as inline SVG.
pub(super) fn page(r: &RunReport, drawing: &str) -> String {
    let mut h = format!(
        "<!doctype html><meta charset=utf-8><title>inkgraph run</title><style>{STYLE}</style>"
    );
    let variant = if r.variant.is_empty() {
        String::new()
    } else {
        format!("variant <b>{}</b> — ", esc(&r.variant))
    };
    let ok = if r.ok {
        "ok"
    } else {
        "<b class=failed>failed</b>"
    };
    h.push_str(&format!(
        "<h1>{}</h1><p>{variant}{ok} — {} node(s): {} — {} thread(s), {:.1} ms</p>",
        esc(&r.graph),
        r.nodes.len(),
        Summary::of(&r.nodes),
        r.threads,
        r.wall_ms
    ));
    h.push_str("<h2>Graph</h2><p class=legend>");
    for (class, fill, label) in STATUS_STYLES {
        h.push_str(&format!(
            "<span class=\"st-{class}\" style=\"background:{fill}\">{label}</span>"
        ));
    }
    h.push_str("</p><div class=graph>");
    h.push_str(drawing);
    h.push_str("</div><h2>Outputs</h2>");
    for o in &r.outputs {
        output(&mut h, o);
    }
    nodes_table(&mut h, r);
    h
}

/// One output's box: thumbnails, GIF/MP4 previews shown inline, data, links.
fn output(h: &mut String, o: &OutputReport) {
    h.push_str(&format!(
        "<div class=out><b>{}</b> <small>{} ({}.{})</small><br>",
        esc(&o.name),
        esc(&o.value_type),
        esc(&o.node),
        esc(&o.port)
    ));
    for t in &o.thumbs {
        h.push_str(&format!(
            "<img src=\"thumbs/{}\" title=\"{}\"> ",
            esc(t),
            esc(t)
        ));
    }
    for f in &o.files {
        let lower = f.to_ascii_lowercase();
        if lower.ends_with(".gif") {
            h.push_str(&format!(
                "<img src=\"../{0}\" title=\"{0}\" alt=\"{0}\"> ",
                esc(f)
            ));
        } else if lower.ends_with(".mp4") || lower.ends_with(".webm") {
            h.push_str(&format!(
                "<video src=\"../{0}\" title=\"{0}\" controls muted loop autoplay playsinline preload=auto></video> ",
                esc(f)
            ));
        }
    }
    if let Some(d) = &o.data {
        h.push_str(&format!(
            "<pre>{}</pre>",
            esc(&serde_json::to_string_pretty(d).unwrap_or_default())
        ));
    }
    for f in o.files.iter().take(5) {
        h.push_str(&format!("<br><a href=\"../{0}\">{0}</a>", esc(f)));
    }
    if o.files.len() > 5 {
        h.push_str(&format!("<br>… {} files", o.files.len()));
    }
    h.push_str("</div>");
}

fn nodes_table(h: &mut String, r: &RunReport) {
    h.push_str("<h2>Nodes</h2><table><tr><th>node</th><th>op</th><th>status</th><th>ms</th><th>bytes</th><th>plan key</th></tr>");
    for n in &r.nodes {
        let st = n.status.name();
        h.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td class={st}>{st}{}</td><td class=n>{:.1}</td><td class=n>{}</td><td><code>{}</code></td></tr>",
            esc(&n.node),
            esc(&n.op),
            n.error.as_ref().map(|e| format!(": {}", esc(e))).unwrap_or_default(),
            n.ms,
            n.bytes,
            n.plan_key.short()
        ));
    }
    h.push_str("</table>");
}
