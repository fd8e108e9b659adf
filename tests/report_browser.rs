//! The run report in a real browser (issue 19): headless Chromium loads the
//! demo's `report.html` (and the report of a small graph with an MP4 preview
//! and a layer stack), and every `<img>` and `<video>` must have loaded with a
//! non-zero natural size, and every link must lead to a file that exists.
//! Skips, saying so, where Chromium is absent; fails instead under CI (`CI`
//! set: `.ci/run` installs Debian's `chromium`).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use common::{wait_deadline, Out, Ws};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// The Chromium program, or `None` (skipping) outside CI.
fn chromium() -> Option<&'static str> {
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        if Command::new(name)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
        {
            return Some(name);
        }
    }
    if std::env::var_os("CI").is_some() {
        panic!("Chromium is missing on CI: .ci/run installs it (apt-get install chromium)");
    }
    eprintln!("skipping: Chromium is not on PATH (apt-get install chromium)");
    None
}

/// Appended to a copy of the report: once the page and every video's metadata
/// have loaded (or failed), write what the browser saw into `#inkgraph-check`.
const CHECK_SCRIPT: &str = r#"<script>
(function () {
  const vids = [...document.querySelectorAll('video')];
  const ready = v => new Promise(res => {
    if (v.readyState >= 1 || v.error) return res();
    v.addEventListener('loadedmetadata', res);
    v.addEventListener('error', res);
  });
  window.addEventListener('load', () => Promise.all(vids.map(ready)).then(() => {
    const r = { imgs: [], videos: [], links: [] };
    for (const i of document.images)
      r.imgs.push({ src: i.getAttribute('src'), complete: i.complete, w: i.naturalWidth, h: i.naturalHeight });
    for (const v of vids)
      r.videos.push({ src: v.getAttribute('src'), w: v.videoWidth, h: v.videoHeight, error: v.error ? v.error.code : null });
    for (const a of document.links) r.links.push({ href: a.getAttribute('href'), url: a.href });
    const p = document.createElement('pre');
    p.id = 'inkgraph-check';
    p.textContent = JSON.stringify(r);
    document.body.appendChild(p);
  }));
})();
</script>"#;

/// What the browser saw of `report.html`: the JSON the check script wrote.
fn browse(chromium: &str, report: &Path) -> serde_json::Value {
    let html = std::fs::read_to_string(report).expect("report.html");
    let check = report.with_file_name("browser-check.html");
    std::fs::write(&check, format!("{html}{CHECK_SCRIPT}")).unwrap();
    let profile = tempfile::tempdir().unwrap();
    let child = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--mute-audio",
            "--virtual-time-budget=10000",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("file://{}", check.display()))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn chromium");
    let out = Out::of(wait_deadline(child, Duration::from_secs(120), "chromium"));
    let dom = &out.stdout;
    let start = dom.find("<pre id=\"inkgraph-check\">").unwrap_or_else(|| {
        panic!(
            "the check script wrote nothing; chromium said:\n{}",
            out.all()
        )
    }) + "<pre id=\"inkgraph-check\">".len();
    let end = start + dom[start..].find("</pre>").unwrap();
    let text = dom[start..end]
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&nbsp;", "\u{a0}")
        .replace("&amp;", "&");
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

/// A `file://` URL back to a path (percent-escapes decoded).
fn url_path(url: &str) -> PathBuf {
    let rest = url
        .strip_prefix("file://")
        .unwrap_or_else(|| panic!("not a file URL: {url}"));
    let rest = rest.split(['#', '?']).next().unwrap();
    let b = rest.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            let hex = std::str::from_utf8(&b[i + 1..i + 3]).unwrap();
            out.push(u8::from_str_radix(hex, 16).unwrap());
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    PathBuf::from(String::from_utf8(out).unwrap())
}

/// Every picture and video loaded with a size, every link leads to a file;
/// returns the image sources.
fn assert_report_loads(chromium: &str, report: &Path) -> Vec<String> {
    let html = std::fs::read_to_string(report).unwrap();
    let seen = browse(chromium, report);
    let imgs = seen["imgs"].as_array().unwrap();
    let videos = seen["videos"].as_array().unwrap();
    let links = seen["links"].as_array().unwrap();
    // The script saw the whole page.
    assert_eq!(imgs.len(), html.matches("<img ").count(), "{seen:#}");
    assert_eq!(videos.len(), html.matches("<video ").count(), "{seen:#}");
    assert_eq!(links.len(), html.matches("<a href=").count(), "{seen:#}");
    for i in imgs {
        assert!(
            i["complete"] == true && i["w"].as_u64() > Some(0) && i["h"].as_u64() > Some(0),
            "{}: image did not load: {i}",
            report.display()
        );
    }
    for v in videos {
        assert!(
            v["error"].is_null() && v["w"].as_u64() > Some(0) && v["h"].as_u64() > Some(0),
            "{}: video did not load: {v}",
            report.display()
        );
    }
    for l in links {
        let p = url_path(l["url"].as_str().unwrap());
        assert!(
            p.is_file(),
            "{}: link {l} leads to no file",
            report.display()
        );
    }
    imgs.iter()
        .map(|i| i["src"].as_str().unwrap().to_string())
        .collect()
}

fn run_graph(ws: &Ws, graph: &Path, out: &str) -> PathBuf {
    let child = ws
        .cmd(&[
            "run",
            graph.to_str().unwrap(),
            "--threads",
            "2",
            "--cache-dir",
            "cache",
            "--out",
            out,
        ])
        .spawn()
        .unwrap();
    let o = Out::of(wait_deadline(
        child,
        Duration::from_secs(600),
        "inkgraph run",
    ));
    o.expect_code(0);
    ws.path(out).join("report/report.html")
}

#[test]
fn the_demo_report_loads_in_chromium() {
    let Some(chromium) = chromium() else {
        return;
    };
    let ws = Ws::new();
    let report = run_graph(&ws, &repo().join("graphs/demo.ron"), "demo");
    let srcs = assert_report_loads(chromium, &report);
    // The GIF preview is shown inline, and the layer stack by a few layers.
    assert!(
        srcs.iter().any(|s| s.ends_with("preview/preview.gif")),
        "{srcs:?}"
    );
    assert!(
        srcs.iter().any(|s| s.starts_with("thumbs/layers_layer")),
        "{srcs:?}"
    );
    let html = std::fs::read_to_string(&report).unwrap();
    assert!(html.contains("<svg"), "the graph is drawn");
    assert!(html.contains("2 thread(s)"), "the real thread count");
}

#[test]
fn an_mp4_preview_and_a_mesh_load_in_chromium() {
    let Some(chromium) = chromium() else {
        return;
    };
    if Command::new("ffmpeg").arg("-version").output().is_err() {
        assert!(std::env::var_os("CI").is_none(), "ffmpeg is missing on CI");
        eprintln!("skipping: ffmpeg is not on PATH");
        return;
    }
    let ws = Ws::new();
    let g = ws.write(
        "g.ron",
        r#"Graph(version: 1, nodes: {
    "video": Node(op: "timelapse.generate", params: (width: 48, height: 40, frames: 40, strokes: 3)),
    "mp4": Node(op: "io.preview", params: (format: "mp4", fps: 10.0), inputs: (frames: "video.frames")),
    "drawing": Node(op: "relief.drawing", params: (drawing: "snowman")),
    "relief": Node(op: "relief.reconstruct", inputs: (parts: "drawing.parts")),
}, outputs: { "preview": "mp4.file", "frames": "video.frames", "relief": "relief.relief", "mesh": "relief.mesh" })"#,
    );
    let report = run_graph(&ws, &g, "out");
    let srcs = assert_report_loads(chromium, &report);
    let html = std::fs::read_to_string(&report).unwrap();
    assert!(
        html.contains("<video src=\"../preview/preview.mp4\""),
        "{html}"
    );
    assert!(
        srcs.iter().any(|s| s == "thumbs/relief_render.png"),
        "{srcs:?}"
    );
    assert!(srcs.iter().any(|s| s == "thumbs/mesh.png"), "{srcs:?}");
}
