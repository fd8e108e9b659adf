//! `inkgraph run --dispatch slurm` against a fake Slurm: `sbatch`, `squeue`,
//! `scancel` and `sacct` scripts on PATH that run each generated array task
//! inline (with `SLURM_ARRAY_TASK_ID`), honour `aftercorr`/`afterok` like
//! Slurm (a task whose dependency failed stays pending with
//! `DependencyNeverSatisfied`), and log every submission.

mod slurm_util;

use std::path::{Path, PathBuf};
use std::time::Instant;

use slurm_util::*;

struct Farm {
    _tmp: tempfile::TempDir,
    dir: PathBuf,
    env: Vec<(&'static str, String)>,
}

impl Farm {
    fn new(frames: usize) -> Farm {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().to_path_buf();
        let fake = fake_slurm(&dir);
        if frames > 0 {
            write_frames(&dir, frames);
        }
        std::fs::write(dir.join("g.ron"), GRAPH).unwrap();
        let env = vec![
            ("PATH", path_with(&fake)),
            ("FAKE_SLURM_DIR", dir.join("slurm").display().to_string()),
        ];
        Farm {
            _tmp: tmp,
            dir,
            env,
        }
    }

    fn run(&self, args: &[&str], extra: &[(&'static str, String)]) -> std::process::Output {
        let mut env = self.env.clone();
        env.extend(extra.iter().cloned());
        ink(&self.dir, args, &env)
    }

    fn slurm(
        &self,
        out: &str,
        extra: &[&str],
        env: &[(&'static str, String)],
    ) -> std::process::Output {
        let mut a = vec![
            "run",
            "g.ron",
            "--cache-dir",
            "shared",
            "--out",
            out,
            "--dispatch",
            "slurm",
            "--poll-ms",
            "20",
        ];
        a.extend_from_slice(extra);
        self.run(&a, env)
    }

    fn local(&self) -> std::process::Output {
        self.run(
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
        )
    }

    /// Submissions so far: (job id, array spec, dependency, script path).
    fn submissions(&self) -> Vec<(String, String, String, PathBuf)> {
        let Ok(t) = std::fs::read_to_string(self.dir.join("slurm").join("submissions.log")) else {
            return vec![];
        };
        t.lines()
            .map(|l| {
                let mut f = l.split(' ');
                let id = f.next().unwrap().to_string();
                let get = |f: &str, k: &str| f.strip_prefix(k).unwrap().to_string();
                let array = get(f.next().unwrap(), "array=");
                let dep = get(f.next().unwrap(), "dependency=");
                let script = PathBuf::from(get(f.next().unwrap(), "script="));
                (id, array, dep, script)
            })
            .collect()
    }

    /// Stage name of a submission, from its script's worker line.
    fn stage_of(script: &Path) -> String {
        stage_of_script(&std::fs::read_to_string(script).unwrap())
    }

    fn path(&self, p: &str) -> PathBuf {
        self.dir.join(p)
    }
}

fn ok(o: &std::process::Output) {
    assert!(o.status.success(), "{}", text(o));
}

#[test]
fn slurm_run_matches_local_bytes_with_per_item_dependencies() {
    let f = Farm::new(40);
    ok(&f.local());
    let dry = f.slurm("out-slurm", &["--dry-run"], &[]);
    ok(&dry);
    let plan = String::from_utf8_lossy(&dry.stdout);
    assert!(
        plan.contains("5 stage(s), 5 array job(s), 11 of 11 work item(s) to run"),
        "{plan}"
    );
    assert!(
        plan.contains("3 item(s) of 16 frame(s), 40 frames"),
        "{plan}"
    );
    assert!(f.submissions().is_empty(), "--dry-run submitted jobs");

    let o = f.slurm("out-slurm", &[], &[]);
    ok(&o);
    // Same named outputs, byte for byte, and the same content ids (same block layout).
    assert_eq!(outputs(&f.path("out-slurm")), outputs(&f.path("out-local")));
    assert!(!outputs(&f.path("out-local")).is_empty());
    assert_eq!(
        output_ids(&f.path("out-slurm")),
        output_ids(&f.path("out-local"))
    );

    // One array job per stage; per-frame stages chain with aftercorr, reductions with afterok.
    let subs = f.submissions();
    let by: Vec<(String, String, String)> = subs
        .iter()
        .map(|(_, a, d, s)| (Farm::stage_of(s), a.clone(), d.clone()))
        .collect();
    let id = |stage: &str| {
        subs.iter()
            .find(|(_, _, _, s)| Farm::stage_of(s) == stage)
            .unwrap()
            .0
            .clone()
    };
    assert_eq!(
        by,
        vec![
            ("load".into(), "0-2".into(), "".into()),
            (
                "m1".into(),
                "0-2".into(),
                format!("aftercorr:{}", id("load"))
            ),
            ("m2".into(), "0-2".into(), format!("aftercorr:{}", id("m1"))),
            ("last".into(), "0".into(), format!("afterok:{}", id("m2"))),
            ("gif".into(), "0".into(), format!("afterok:{}", id("m2"))),
        ]
    );
    // The scripts call the worker with the manifest; each item has its log in the shared store.
    let script = std::fs::read_to_string(&subs[1].3).unwrap();
    assert!(
        script.contains(" worker --manifest ") && script.contains("--stage 'm1'"),
        "{script}"
    );
    let logs = f.path("shared").join("logs");
    let n_logs = tree(&logs)
        .iter()
        .filter(|(p, _)| p.ends_with(".log"))
        .count();
    assert_eq!(n_logs, 11);

    // The shared store serves `inkgraph cache`.
    let st = f.run(&["cache", "stats", "--json", "--cache-dir", "shared"], &[]);
    ok(&st);
    let st: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(st["item_records"], 11);
    ok(&f.run(&["cache", "verify", "--cache-dir", "shared"], &[]));
}

#[test]
fn cached_items_and_nodes_are_not_resubmitted() {
    let f = Farm::new(40);
    ok(&f.slurm("out", &[], &[]));
    let n = f.submissions().len();
    // Everything is cached now: nothing is submitted.
    let o = f.slurm("out", &[], &[]);
    ok(&o);
    assert_eq!(f.submissions().len(), n, "{}", text(&o));
    // An edit of the last median re-runs it and its consumers only.
    let o = f.slurm("out2", &["--set", "m2.radius=1"], &[]);
    ok(&o);
    let new: Vec<String> = f.submissions()[n..]
        .iter()
        .map(|s| Farm::stage_of(&s.3))
        .collect();
    assert_eq!(new, vec!["m2", "last", "gif"]);
    let dry = f.slurm("out2", &["--set", "m2.radius=3", "--dry-run"], &[]);
    let plan = String::from_utf8_lossy(&dry.stdout);
    assert!(plan.contains("cached  m1"), "{plan}");
    assert!(
        plan.contains("stage   m2") && !plan.contains("stage   m1"),
        "{plan}"
    );
}

#[test]
fn a_corrupt_frame_fails_its_item_alone_and_names_node_frame_and_log() {
    let f = Farm::new(40);
    // Frame 20 lies in item 1 (frames 16..32).
    std::fs::write(f.path("frames/frame_00020.png"), b"not a png at all").unwrap();
    let o = f.slurm("out", &[], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("node `load`")
            && err.contains("item 1 (frames 16..32)")
            && err.contains("frame 20")
            && err.contains("frame_00020.png"),
        "{err}"
    );
    let log = f.path("shared").canonicalize().unwrap().join("logs");
    let log_line = err.lines().find(|l| l.contains("node `load`")).unwrap();
    let log_path = log_line.rsplit("log: ").next().unwrap().trim();
    assert!(
        log_path.starts_with(&log.display().to_string()) && log_path.ends_with("item-1.log"),
        "{log_line}"
    );
    assert!(std::fs::read_to_string(log_path)
        .unwrap()
        .contains("frame 20"));
    // The other items of every per-frame stage ran and are kept; the
    // reductions could not run.
    let dry = f.slurm("out", &["--dry-run"], &[]);
    let plan = String::from_utf8_lossy(&dry.stdout);
    for st in ["load", "m1", "m2"] {
        let line = plan
            .lines()
            .find(|l| l.starts_with(&format!("stage   {st} ")))
            .unwrap();
        assert!(line.ends_with("1 to run, 2 cached"), "{plan}");
    }
    // The jobs that could never run were cancelled.
    let sc = std::fs::read_to_string(f.path("slurm/scancel.log")).unwrap();
    assert!(!sc.trim().is_empty());
}

#[test]
fn a_rerun_resubmits_only_the_failed_item_and_then_matches_local() {
    let f = Farm::new(40);
    ok(&f.local());
    let w = dying_worker(&f.dir, "dying-worker.sh", "m1", 2);
    std::fs::write(f.path("dying.ron"), format!("(worker: {:?})", w)).unwrap();
    let o = f.slurm("out", &["--slurm-config", "dying.ron"], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    let line = err
        .lines()
        .find(|l| l.contains("node `m1`") && l.contains("item 2 (frames 32..40)"))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(line.contains("without recording a result"), "{line}");
    let log = line.rsplit("log: ").next().unwrap().trim();
    assert!(log.ends_with("item-2.log"), "{line}");
    assert!(std::fs::read_to_string(log)
        .unwrap()
        .contains("killed on purpose"));
    let n = f.submissions().len();
    let o = f.slurm("out", &[], &[]);
    ok(&o);
    let again: Vec<(String, String)> = f.submissions()[n..]
        .iter()
        .map(|s| (Farm::stage_of(&s.3), s.1.clone()))
        .collect();
    assert_eq!(
        again,
        vec![
            ("m1".into(), "2".into()),
            ("m2".into(), "2".into()),
            ("last".into(), "0".into()),
            ("gif".into(), "0".into())
        ]
    );
    // The resubmitted m1 item has no producer job left: it must not wait on one.
    assert_eq!(f.submissions()[n].2, "");
    assert_eq!(outputs(&f.path("out")), outputs(&f.path("out-local")));
}

#[test]
fn large_stages_split_into_offset_arrays_and_settings_reach_sbatch() {
    let f = Farm::new(40);
    ok(&f.local());
    std::fs::write(f.path("slurm.ron"), r#"(partition: "debug", time: "00:05:00", mem: "1G", max_array: 2, sbatch_args: ["--qos=low"])"#).unwrap();
    let o = f.slurm(
        "out",
        &[
            "--array-size",
            "2",
            "--slurm-config",
            "slurm.ron",
            "--cpus-per-task",
            "1",
            "--sbatch-arg=--account=ink",
        ],
        &[],
    );
    ok(&o);
    let subs = f.submissions();
    let load: Vec<&String> = subs
        .iter()
        .filter(|s| Farm::stage_of(&s.3) == "load")
        .map(|s| &s.1)
        .collect();
    assert_eq!(load, vec!["0-1", "0"]);
    let m1: Vec<&String> = subs
        .iter()
        .filter(|s| Farm::stage_of(&s.3) == "m1")
        .map(|s| &s.2)
        .collect();
    assert_eq!(
        m1,
        vec![
            &format!("aftercorr:{}", subs[0].0),
            &format!("aftercorr:{}", subs[1].0)
        ]
    );
    let script = std::fs::read_to_string(&subs[1].3).unwrap();
    for line in ["#SBATCH --array=0%2", "ITEM=$(( 2 + SLURM_ARRAY_TASK_ID ))"] {
        assert!(script.contains(line), "{line} missing from\n{script}");
    }
    // The settings are sbatch arguments, not script lines.
    let argv = sbatch_argv(&f.path("slurm"), &subs[1].0);
    for arg in [
        "--job-name=inkgraph-load",
        "--partition=debug",
        "--time=00:05:00",
        "--mem=1G",
        "--cpus-per-task=1",
        "--qos=low",
        "--account=ink",
    ] {
        assert!(argv.iter().any(|a| a == arg), "{arg} missing from {argv:?}");
        let opt = arg.split('=').next().unwrap();
        assert!(!script.contains(opt), "{opt} is in the script\n{script}");
    }
    assert!(
        argv.iter()
            .any(|a| a.starts_with("--output=") && a.ends_with("/slurm-%A_%a.out")),
        "{argv:?}"
    );
    assert_eq!(outputs(&f.path("out")), outputs(&f.path("out-local")));
    // A bad config is refused before anything is submitted.
    std::fs::write(f.path("bad.ron"), "(partiton: \"x\")").unwrap();
    let o = f.slurm("out", &["--slurm-config", "bad.ron", "--force", "m1"], &[]);
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("partiton"),
        "{}",
        text(&o)
    );
}

/// Plan and submit (fake Slurm that only records) two aligned per-frame
/// stages of `items` work items in all (1x1-pixel frames, 16 per chunk), and
/// check what was submitted: the job count the dry run announced, one array
/// per `array_size` block per stage, each consumer block `aftercorr` on its
/// producer block, and every script the template. Returns (dry-run s,
/// plan+submit s, the dispatcher's own timing note).
fn plan_and_submit(f: &Farm, items: usize) -> (f64, f64, String) {
    let frames = items / 2 * 16;
    std::fs::write(
        f.path("p.ron"),
        format!(r#"Graph(version: 1, nodes: {{ "g": Node(op: "gen.frames", params: (width: 1, height: 1, frames: {frames})), "m": Node(op: "frames.median", inputs: (frames: "g.frames")) }}, outputs: {{ "m": "m.frames" }})"#),
    )
    .unwrap();
    let cache = format!("plan-cache-{items}");
    let args = |extra: &[&str]| {
        let mut a = vec![
            "run",
            "p.ron",
            "--cache-dir",
            cache.as_str(),
            "--dispatch",
            "slurm",
            "--max-frames",
            "10000000",
            "--poll-ms",
            "10",
            "--no-report",
        ];
        a.extend_from_slice(extra);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let time = |a: Vec<String>, env: &[(&'static str, String)]| {
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let t = Instant::now();
        let o = f.run(&a, env);
        (t.elapsed().as_secs_f64(), o)
    };
    let (dry, o) = time(args(&["--dry-run"]), &[]);
    ok(&o);
    let plan = String::from_utf8_lossy(&o.stdout).into_owned();
    let per_stage = items / 2;
    let blocks = per_stage.div_ceil(1000);
    assert!(
        plan.contains(&format!(
            "2 stage(s), {} array job(s), {items} of {items} work item(s) to run",
            2 * blocks
        )),
        "{plan}"
    );
    let before = f.submissions().len();
    // Submission without running (the fake sbatch only records): planning,
    // item-record checks, manifest, scripts, sbatch calls and one poll.
    let (submit, so) = time(
        args(&["--out", "plan-out"]),
        &[("FAKE_SLURM_NO_RUN", "1".into())],
    );
    let subs: Vec<_> = f.submissions().into_iter().skip(before).collect();
    assert_eq!(subs.len(), 2 * blocks, "{}", text(&so));
    let (g, m): (Vec<_>, Vec<_>) = subs.iter().partition(|s| Farm::stage_of(&s.3) == "g");
    assert_eq!((g.len(), m.len()), (blocks, blocks));
    for (b, (gj, mj)) in g.iter().zip(&m).enumerate() {
        let n = (per_stage - 1000 * b).min(1000);
        assert_eq!(
            gj.1,
            if n == 1 {
                "0".into()
            } else {
                format!("0-{}", n - 1)
            }
        );
        assert_eq!(mj.2, format!("aftercorr:{}", gj.0));
        let script = std::fs::read_to_string(&mj.3).unwrap();
        let w = check_script(&script).unwrap();
        assert_eq!(w.stage, "m");
        assert!(script.contains(&format!("ITEM=$(( {} + SLURM_ARRAY_TASK_ID ))", 1000 * b)));
    }
    let note = String::from_utf8_lossy(&so.stderr)
        .lines()
        .find(|l| l.contains("slurm: submitted"))
        .unwrap_or_else(|| panic!("no submission note: {}", text(&so)))
        .to_string();
    assert!(
        note.contains(&format!("submitted {} array job(s)", 2 * blocks))
            && note.contains(&format!("{items} work item(s) (0 cached)")),
        "{note}"
    );
    let inner = note
        .split(" in ")
        .nth(1)
        .and_then(|x| x.split(';').next())
        .unwrap_or("?")
        .to_string();
    (dry, submit, inner)
}

#[test]
fn plans_and_submits_10_and_2400_items_in_blocks() {
    let f = Farm::new(0);
    for items in [10usize, 2400] {
        plan_and_submit(&f, items);
    }
}

/// Planning time at 10, 1000 and 100 000 work items (a benchmark: it checks
/// what was submitted, as the test above, and prints the times). Run with
/// `cargo test --release -p inkgraph --test slurm_fake -- --ignored --nocapture planning_time`.
#[test]
#[ignore]
fn planning_time_at_10_1000_100000_items() {
    let f = Farm::new(0);
    for items in [10usize, 1000, 100_000] {
        let (dry, submit, inner) = plan_and_submit(&f, items);
        println!(
            "planning {items:>7} items ({} array jobs): dry-run {dry:.3} s, plan+submit {submit:.3} s (inside: {inner})",
            2 * (items / 2).div_ceil(1000)
        );
    }
}

#[test]
fn chunked_loading_honours_frame_range_step_crop_and_max_frames() {
    let f = Farm::new(40);
    std::fs::write(
        f.path("g.ron"),
        r#"Graph(version: 1, nodes: {
            "load": Node(op: "io.load_frames", params: (path: "frames/*.png", step: 2, crop: [2, 3, 30, 20], max_frames: 17, depth: "u16")),
            "m": Node(op: "frames.median", inputs: (frames: "load.frames")),
        }, outputs: { "m": "m.frames", "raw": "load.frames" })"#,
    )
    .unwrap();
    let local = f.run(
        &[
            "run",
            "g.ron",
            "--frames",
            "1..39",
            "--cache-dir",
            "local-cache",
            "--out",
            "out-local",
            "-q",
        ],
        &[],
    );
    ok(&local);
    let dry = f.slurm("out", &["--frames", "1..39", "--dry-run"], &[]);
    assert!(
        String::from_utf8_lossy(&dry.stdout).contains("2 item(s) of 16 frame(s), 17 frames"),
        "{}",
        text(&dry)
    );
    ok(&f.slurm("out", &["--frames", "1..39"], &[]));
    assert_eq!(outputs(&f.path("out")), outputs(&f.path("out-local")));
    assert_eq!(output_ids(&f.path("out")), output_ids(&f.path("out-local")));
    assert_eq!(
        outputs(&f.path("out"))
            .iter()
            .filter(|(p, _)| p.starts_with("raw"))
            .count(),
        17
    );
}
