//! Shared by the Slurm tests: the fake Slurm commands, a frame-parallel test graph, helpers.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Fake `sbatch`.
pub const FAKE_SBATCH: &str = r#"#!/bin/bash
# Fake sbatch: runs each array task of the script inline, honouring
# aftercorr/afterok dependencies like Slurm; records submissions.
set -u
D="${FAKE_SLURM_DIR:?}"
dep=""; script=""; cliarray=""
for a in "$@"; do
  case "$a" in
    --parsable) ;;
    --dependency=*) dep="${a#--dependency=}" ;;
    --array=*) cliarray="${a#--array=}" ;;
    -*) ;;
    *) script="$a" ;;
  esac
done
[ -f "$script" ] || { echo "sbatch: error: Unable to open file $script" >&2; exit 1; }
array="$(sed -n 's/^#SBATCH --array=//p' "$script" | head -1)"
[ -n "$cliarray" ] && array="$cliarray"
array="${array%%\%*}"
mkdir -p "$D"
id=$(( $(cat "$D/next_id" 2>/dev/null || echo 100) + 1 ))
echo "$id" > "$D/next_id"
mkdir -p "$D/jobs/$id/tasks" "$D/jobs/$id/pending"
printf '%s\0' "$@" > "$D/jobs/$id/argv"
echo "$id array=$array dependency=$dep script=$script" >> "$D/submissions.log"
[ -n "${FAKE_SLURM_NO_RUN:-}" ] && { echo "$id"; exit 0; }
indices=()
IFS=',' read -ra parts <<< "$array"
for p in "${parts[@]}"; do
  if [[ "$p" == *-* ]]; then for ((k=${p%-*}; k<=${p#*-}; k++)); do indices+=("$k"); done
  else indices+=("$p"); fi
done
# ok, Dependency (waits on a task that has not run) or DependencyNeverSatisfied
# (a dependency failed, or aftercorr names an index the job lacks), like Slurm.
dep_state() {
  local d type rest j f worst=ok
  IFS=',' read -ra ds <<< "$dep"
  for d in "${ds[@]}"; do
    [ -z "$d" ] && continue
    type="${d%%:*}"; rest="${d#*:}"
    IFS=':' read -ra jids <<< "$rest"
    for j in "${jids[@]}"; do
      case "$type" in
        aftercorr)
          if [ -f "$D/jobs/$j/tasks/$1" ]; then
            [ "$(cat "$D/jobs/$j/tasks/$1")" = "0" ] || { echo DependencyNeverSatisfied; return; }
          elif [ -f "$D/jobs/$j/pending/$1" ]; then worst=Dependency
          else echo DependencyNeverSatisfied; return; fi ;;
        afterok)
          for f in "$D/jobs/$j/tasks"/*; do [ -e "$f" ] && [ "$(cat "$f")" != "0" ] && { echo DependencyNeverSatisfied; return; }; done
          for f in "$D/jobs/$j/pending"/*; do [ -e "$f" ] && worst=Dependency; done ;;
        *) echo "sbatch: error: fake sbatch does not know dependency $type" >&2; exit 1 ;;
      esac
    done
  done
  echo "$worst"
}
for k in "${indices[@]}"; do
  st="$(dep_state "$k")"
  if [ "$st" = ok ]; then
    SLURM_ARRAY_TASK_ID=$k SLURM_ARRAY_JOB_ID=$id SLURM_JOB_ID=$id bash "$script" >/dev/null 2>&1
    echo $? > "$D/jobs/$id/tasks/$k"
  else
    echo "$st" > "$D/jobs/$id/pending/$k"
  fi
done
echo "$id"
"#;

/// Fake `squeue`.
pub const FAKE_SQUEUE: &str = r#"#!/bin/bash
# Fake squeue -h -o '%i|%t|%r' -j IDS: only tasks that never ran remain queued.
D="${FAKE_SLURM_DIR:?}"; jobs=""
while [ $# -gt 0 ]; do case "$1" in -j) jobs="$2"; shift ;; --jobs=*) jobs="${1#--jobs=}" ;; esac; shift; done
echo "squeue $jobs" >> "$D/squeue.log"
IFS=',' read -ra js <<< "$jobs"
for j in "${js[@]}"; do
  for f in "$D/jobs/$j/pending"/*; do [ -e "$f" ] && echo "${j}_$(basename "$f")|PD|$(cat "$f")"; done
done
exit 0
"#;

/// Fake `scancel`.
pub const FAKE_SCANCEL: &str = r#"#!/bin/bash
D="${FAKE_SLURM_DIR:?}"; echo "scancel $*" >> "$D/scancel.log"
for j in "$@"; do rm -f "$D/jobs/$j/pending"/*; done
"#;

/// Fake `sacct`.
pub const FAKE_SACCT: &str = r#"#!/bin/bash
# Fake sacct -n -P -o JobID,State,ExitCode -j IDS
D="${FAKE_SLURM_DIR:?}"; jobs=""
while [ $# -gt 0 ]; do case "$1" in -j) jobs="$2"; shift ;; --jobs=*) jobs="${1#--jobs=}" ;; esac; shift; done
IFS=',' read -ra js <<< "$jobs"
for j in "${js[@]}"; do
  for f in "$D/jobs/$j/tasks"/*; do [ -e "$f" ] || continue; c=$(cat "$f"); s=COMPLETED; [ "$c" = 0 ] || s=FAILED; echo "${j}_$(basename "$f")|$s|$c:0"; done
  for f in "$D/jobs/$j/pending"/*; do [ -e "$f" ] && echo "${j}_$(basename "$f")|PENDING|0:0"; done
done
exit 0
"#;
/// The node id a job script runs (its worker's `--stage 'ID'` word).
pub fn stage_of_script(script: &str) -> String {
    let l = script
        .lines()
        .find(|l| l.starts_with("exec ") && l.contains(" worker "))
        .unwrap_or_else(|| panic!("no worker line in\n{script}"));
    let rest = &l[l.find(" --stage '").expect("--stage") + " --stage '".len()..];
    rest[..rest.find('\'').expect("closing quote")].to_string()
}

/// The sbatch command-line arguments of job `id`, as the fake sbatch saved
/// them (NUL-separated: an argument may hold a line break).
pub fn sbatch_argv(slurm_dir: &Path, id: &str) -> Vec<String> {
    let t = std::fs::read_to_string(slurm_dir.join("jobs").join(id).join("argv")).unwrap();
    t.split_terminator('\0').map(String::from).collect()
}

/// The inkgraph binary under test.
pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_inkgraph"))
}

/// Write the fake Slurm commands into `dir` (returned, to put first on PATH).
pub fn fake_slurm(dir: &Path) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let bin = dir.join("fakebin");
    std::fs::create_dir_all(&bin).unwrap();
    for (name, body) in [
        ("sbatch", FAKE_SBATCH),
        ("squeue", FAKE_SQUEUE),
        ("scancel", FAKE_SCANCEL),
        ("sacct", FAKE_SACCT),
    ] {
        let p = bin.join(name);
        std::fs::write(&p, body).unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    bin
}

/// PATH with `first` in front.
pub fn path_with(first: &Path) -> String {
    format!(
        "{}:{}",
        first.display(),
        std::env::var("PATH").unwrap_or_default()
    )
}

/// Run inkgraph in `dir` with extra env vars.
pub fn ink(dir: &Path, args: &[&str], env: &[(&str, String)]) -> Output {
    let mut c = Command::new(bin());
    c.current_dir(dir).args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run inkgraph")
}

pub fn text(o: &Output) -> String {
    format!(
        "status {:?}\n--- stdout\n{}\n--- stderr\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `frames` PNG frames (`frames/frame_*.png`, 48x32) made by a local run.
pub fn write_frames(dir: &Path, frames: usize) {
    std::fs::write(
        dir.join("make.ron"),
        format!(r#"Graph(version: 1, nodes: {{ "g": Node(op: "gen.frames", params: (width: 48, height: 32, frames: {frames}, noise: 0.08, seed: 9)) }}, outputs: {{ "frames": "g.frames" }})"#),
    )
    .unwrap();
    let o = ink(
        dir,
        &[
            "run",
            "make.ron",
            "--cache-dir",
            "cache-make",
            "--out",
            "made",
            "--no-report",
            "-q",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    std::fs::rename(dir.join("made").join("frames"), dir.join("frames")).unwrap();
}

/// A multi-stage, frame-parallel graph: load (per chunk) → median → median
/// (per chunk, chained per item) → last frame and a GIF (reductions).
pub const GRAPH: &str = r#"Graph(
    version: 1,
    nodes: {
        "load": Node(op: "io.load_frames", params: (path: "frames/*.png")),
        "m1": Node(op: "frames.median", params: (radius: 1), inputs: (frames: "load.frames")),
        "m2": Node(op: "frames.median", params: (radius: 2), inputs: (frames: "m1.frames")),
        "last": Node(op: "frames.pick", params: (index: -1), inputs: (frames: "m2.frames")),
        "gif": Node(op: "io.preview", params: (fps: 10.0, max_size: 48), inputs: (frames: "m2.frames")),
    },
    outputs: { "clean": "m2.frames", "last": "last.image", "preview": "gif.file" },
)
"#;

/// Every file under `dir`, relative path → bytes, sorted.
pub fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).unwrap().display().to_string(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

/// The named outputs of a run (everything under --out except the report).
pub fn outputs(out: &Path) -> Vec<(String, Vec<u8>)> {
    tree(out)
        .into_iter()
        .filter(|(p, _)| !p.starts_with("report"))
        .collect()
}

/// Content ids of the outputs, from report.json.
pub fn output_ids(out: &Path) -> Vec<(String, String)> {
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report").join("report.json")).unwrap())
            .unwrap();
    let mut v: Vec<(String, String)> = r["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| {
            (
                o["name"].as_str().unwrap().to_string(),
                o["content_id"].as_str().unwrap_or("").to_string(),
            )
        })
        .collect();
    v.sort();
    v
}

/// A job script's quoted words replaced by `⟨Q⟩`, and the words, unquoted.
/// Panics on a quote that is not of the one quoting function's form
/// (`'…'`, with `'\''` for a quote inside).
pub fn split_quoted(script: &str) -> (String, Vec<String>) {
    let mut skeleton = String::new();
    let mut words = Vec::new();
    let mut it = script.chars().peekable();
    while let Some(c) = it.next() {
        if c != '\'' {
            skeleton.push(c);
            continue;
        }
        let mut w = String::new();
        loop {
            match it.next() {
                None => panic!("unterminated quote in\n{script}"),
                Some('\'') if it.peek() == Some(&'\\') => {
                    it.next();
                    assert_eq!(it.next(), Some('\''), "`\\` outside quotes in\n{script}");
                    assert_eq!(it.next(), Some('\''), "quote not reopened in\n{script}");
                    w.push('\'');
                }
                Some('\'') => break,
                Some(ch) => w.push(ch),
            }
        }
        skeleton.push_str("⟨Q⟩");
        words.push(w);
    }
    (skeleton, words)
}

/// Whether `line` matches `pat`, where `{n}` is one or more digits, `{hex}`
/// one or more lower-case hex digits, `{spec}` an array spec (`0-3,7`) with
/// an optional `%N` throttle, and `[…]?` an optional part (not nested).
pub fn line_matches(pat: &str, line: &str) -> bool {
    if let Some(i) = pat.find('[') {
        let j = i + pat[i..].find("]?").expect("`]?` closes `[`");
        let (head, opt, tail) = (&pat[..i], &pat[i + 1..j], &pat[j + 2..]);
        return line_matches(&format!("{head}{opt}{tail}"), line)
            || line_matches(&format!("{head}{tail}"), line);
    }
    fn go(p: &str, l: &str) -> bool {
        for (tok, class) in [
            ("{n}", "0123456789"),
            ("{hex}", "0123456789abcdef"),
            ("{spec}", "0123456789,-%"),
        ] {
            if let Some(rest) = p.strip_prefix(tok) {
                let k = l.chars().take_while(|c| class.contains(*c)).count();
                return (1..=k).any(|m| go(rest, &l[m..]));
            }
        }
        match (p.chars().next(), l.chars().next()) {
            (None, None) => true,
            (Some(a), Some(b)) if a == b => go(&p[a.len_utf8()..], &l[b.len_utf8()..]),
            _ => false,
        }
    }
    go(pat, line)
}

/// The fixed template of a job script, line by line (`⟨Q⟩`: a quoted word).
pub const SCRIPT_TEMPLATE: [&str; 8] = [
    "#!/bin/bash",
    "#SBATCH --array={spec}",
    "# inkgraph work items, plan key {hex}: {n} of {n} item(s); the other options are on the sbatch command line.",
    "set -u",
    "ITEM=$(( {n} + SLURM_ARRAY_TASK_ID ))",
    "LOG=⟨Q⟩/item-$ITEM.log",
    "exec >\"$LOG\" 2>&1",
    "exec ⟨Q⟩ worker --manifest ⟨Q⟩ --stage ⟨Q⟩ --item \"$ITEM\" --log \"$LOG\"[ --threads {n}]?",
];

/// The quoted words of a job script: log folder, worker binary, manifest, node id.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptWords {
    pub log_dir: String,
    pub exe: String,
    pub manifest: String,
    pub stage: String,
}

/// Check that `script` is the template line for line, with user text only
/// inside quoted words; returns those words.
pub fn check_script(script: &str) -> Result<ScriptWords, String> {
    let (skeleton, words) = split_quoted(script);
    let lines: Vec<&str> = skeleton.lines().collect();
    if lines.len() != SCRIPT_TEMPLATE.len() || !skeleton.ends_with('\n') {
        return Err(format!(
            "not the template's {} lines:\n{script}",
            SCRIPT_TEMPLATE.len()
        ));
    }
    for (l, p) in lines.iter().zip(SCRIPT_TEMPLATE) {
        if !line_matches(p, l) {
            return Err(format!(
                "line {l:?} is not the template's {p:?} in\n{script}"
            ));
        }
    }
    let [log_dir, exe, manifest, stage]: [String; 4] = words
        .try_into()
        .map_err(|w| format!("4 quoted words expected, found {w:?}"))?;
    Ok(ScriptWords {
        log_dir,
        exe,
        manifest,
        stage,
    })
}

/// `bash -n`: whether bash parses the script.
pub fn bash_parses(script: &Path) -> Result<(), String> {
    let o = Command::new("bash")
        .arg("-n")
        .arg(script)
        .output()
        .expect("run bash -n");
    if o.status.success() {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&o.stderr).into_owned())
    }
}

/// A worker that dies, the way an out-of-memory kill does, on item `item` of
/// node `node` before computing anything (so no result is recorded), and runs
/// the real worker for every other item. Written as `dir/NAME` for a Slurm
/// config's `worker`; its message lands in the item's log.
pub fn dying_worker(dir: &Path, name: &str, node: &str, item: usize) -> PathBuf {
    let p = dir.join(name);
    // argv: worker --manifest M --stage NODE --item K --log L [--threads N]
    let script = format!(
        "#!/bin/sh\nif [ \"$5\" = '{node}' ] && [ \"$7\" = '{item}' ]; then\n  echo 'test worker: item {item} of {node} killed on purpose'\n  exit 137\nfi\nexec '{}' \"$@\"\n",
        bin().display()
    );
    std::fs::write(&p, script).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}
