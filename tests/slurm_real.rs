//! `inkgraph run --dispatch slurm` on a real one-node Slurm (`.ci/slurm-up.sh`).
//!
//! Skips (saying why) unless `INKGRAPH_REAL_SLURM=1`; with it set, a Slurm
//! that does not answer `sinfo` is a failure, not a skip. Kept to a few small
//! arrays: each costs seconds of scheduling latency.

mod slurm_util;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use slurm_util::*;

fn enabled() -> bool {
    if std::env::var("INKGRAPH_REAL_SLURM").as_deref() != Ok("1") {
        eprintln!("skipping the real-Slurm test: set INKGRAPH_REAL_SLURM=1 with a running Slurm (.ci/slurm-up.sh; .ci/run does both)");
        return false;
    }
    let o = Command::new("sinfo").args(["-h", "-o", "%t"]).output();
    match o {
        Ok(o) if o.status.success() && !String::from_utf8_lossy(&o.stdout).trim().is_empty() => {
            true
        }
        Ok(o) => panic!("INKGRAPH_REAL_SLURM=1 but sinfo fails: {}", text(&o)),
        Err(e) => panic!("INKGRAPH_REAL_SLURM=1 but sinfo cannot run: {e}"),
    }
}

/// Run inkgraph, killing it (and failing) after `limit`.
fn ink_timed(dir: &Path, args: &[&str], env: &[(&str, &str)], limit: Duration) -> (Output, f64) {
    let mut c = Command::new(bin());
    c.current_dir(dir)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for (k, v) in env {
        c.env(k, v);
    }
    let t = Instant::now();
    let mut child = c.spawn().expect("run inkgraph");
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!(
                "inkgraph did not finish within {limit:?} on Slurm (is the node up? `squeue`):\n{}",
                text(&o)
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let secs = t.elapsed().as_secs_f64();
    (child.wait_with_output().unwrap(), secs)
}

fn newest_scripts(shared: &Path) -> Vec<String> {
    let mut runs: Vec<_> = std::fs::read_dir(shared.join("farm"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    runs.sort();
    let last = runs.last().unwrap();
    let mut s: Vec<_> = std::fs::read_dir(last)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "sbatch"))
        .collect();
    s.sort();
    s.iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect()
}

fn array_of(script: &str) -> (String, String) {
    let name = stage_of_script(script);
    let arr = script
        .lines()
        .find_map(|l| l.strip_prefix("#SBATCH --array="))
        .unwrap()
        .to_string();
    (name, arr)
}

#[test]
fn real_slurm_matches_local_isolates_a_failed_item_and_resumes_it() {
    if !enabled() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_frames(dir, 40);
    std::fs::write(dir.join("g.ron"), GRAPH).unwrap();
    let o = ink(
        dir,
        &[
            "run",
            "g.ron",
            "--cache-dir",
            "local-cache",
            "--out",
            "out-local",
            "-q",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    let limit = Duration::from_secs(240);
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec![
            "run",
            "g.ron",
            "--cache-dir",
            "shared",
            "--out",
            out,
            "--dispatch",
            "slurm",
            "--poll-ms",
            "300",
        ];
        args.extend_from_slice(extra);
        ink_timed(dir, &args, &[], limit)
    };

    // 1. Item 1 of `m1` dies without a result (its worker exits 137, as an
    //    out-of-memory kill does; the other items run the real worker).
    let w = dying_worker(dir, "dying-worker.sh", "m1", 1);
    std::fs::write(dir.join("dying.ron"), format!("(worker: {:?})", w)).unwrap();
    let (o, secs) = run("out", &["--slurm-config", "dying.ron"]);
    eprintln!("real Slurm, 11 items with one failure: {secs:.1} s");
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    let line = err
        .lines()
        .find(|l| l.contains("node `m1`") && l.contains("item 1 (frames 16..32)"))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(line.contains("without recording a result"), "{line}");
    let log = line.rsplit("log: ").next().unwrap().trim();
    assert!(
        std::fs::read_to_string(log)
            .unwrap()
            .contains("killed on purpose"),
        "{log}"
    );
    let dry = ink(
        dir,
        &[
            "run",
            "g.ron",
            "--cache-dir",
            "shared",
            "--dispatch",
            "slurm",
            "--dry-run",
        ],
        &[],
    );
    let plan = String::from_utf8_lossy(&dry.stdout);
    assert!(plan.contains("cached  load"), "{plan}");
    for st in ["m1", "m2"] {
        let l = plan
            .lines()
            .find(|l| l.starts_with(&format!("stage   {st} ")))
            .unwrap();
        assert!(l.ends_with("1 to run, 2 cached"), "{plan}");
    }

    // 2. The re-run resubmits that item only (and the reductions), and the bytes match a local run.
    let (o, secs) = run("out", &[]);
    eprintln!("real Slurm, resume of 1 item per stage + 2 reductions: {secs:.1} s");
    assert!(o.status.success(), "{}", text(&o));
    let arrays: Vec<(String, String)> = newest_scripts(&dir.join("shared"))
        .iter()
        .map(|s| array_of(s))
        .collect();
    assert_eq!(
        arrays,
        vec![
            ("m1".into(), "1".into()),
            ("m2".into(), "1".into()),
            ("last".into(), "0".into()),
            ("gif".into(), "0".into())
        ]
    );
    assert_eq!(outputs(&dir.join("out")), outputs(&dir.join("out-local")));
    assert_eq!(
        output_ids(&dir.join("out")),
        output_ids(&dir.join("out-local"))
    );

    // 3. Overhead per work item: 2 chained stages of 12 trivial items (1x1 frames).
    std::fs::write(
        dir.join("tiny.ron"),
        r#"Graph(version: 1, nodes: { "g": Node(op: "gen.frames", params: (width: 1, height: 1, frames: 192)), "m": Node(op: "frames.median", inputs: (frames: "g.frames")) }, outputs: { "m": "m.frames" })"#,
    )
    .unwrap();
    let (o, secs) = ink_timed(
        dir,
        &[
            "run",
            "tiny.ron",
            "--cache-dir",
            "shared",
            "--out",
            "out-tiny",
            "--dispatch",
            "slurm",
            "--poll-ms",
            "200",
            "--no-report",
        ],
        &[],
        limit,
    );
    assert!(o.status.success(), "{}", text(&o));
    let t0 = Instant::now();
    let o = ink(
        dir,
        &[
            "run",
            "tiny.ron",
            "--cache-dir",
            "tiny-local",
            "--out",
            "out-tiny-local",
            "--no-report",
            "-q",
        ],
        &[],
    );
    let local = t0.elapsed().as_secs_f64();
    assert!(o.status.success(), "{}", text(&o));
    let cpus = Command::new("sinfo")
        .args(["-h", "-o", "%c"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    eprintln!(
        "real Slurm overhead: 24 trivial items (2 stages x 12, aftercorr) in {secs:.1} s on {cpus} CPU(s) vs {local:.2} s locally: {:.2} s wall per item, {:.2} s of slot time per item",
        (secs - local) / 24.0,
        (secs - local) * cpus.parse::<f64>().unwrap_or(1.0) / 24.0
    );
}
