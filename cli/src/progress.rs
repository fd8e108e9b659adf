//! Drawing the event stream: one bar per node with ETA, or JSON lines.

use std::collections::HashMap;
use std::io::{IsTerminal, Write};
use std::time::Duration;

use crossbeam_channel::Receiver;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use inkgraph_graph::Event;

/// Consume events until the run is done.
pub fn render(rx: Receiver<Event>, json: bool, quiet: bool) {
    if json {
        let stdout = std::io::stdout();
        for e in rx {
            let line = serde_json::to_string(&e).expect("events serialize");
            let mut l = stdout.lock();
            let _ = writeln!(l, "{line}");
            let _ = l.flush();
        }
        return;
    }
    let tty = std::io::stderr().is_terminal() && !quiet;
    let mp = MultiProgress::with_draw_target(if tty {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let style = ProgressStyle::with_template(
        "{prefix:>24.bold} [{bar:30.cyan/blue}] {percent:>3}% {msg} {elapsed} eta {eta}",
    )
    .unwrap()
    .progress_chars("=> ");
    let spin = ProgressStyle::with_template("{prefix:>24.bold} {spinner} {msg} {elapsed}").unwrap();
    let mut bars: HashMap<String, ProgressBar> = HashMap::new();
    for e in rx {
        match e {
            Event::RunStart { nodes, to_run } => {
                if !quiet {
                    let _ = mp.println(format!("{nodes} node(s), {to_run} to run"));
                    if !tty {
                        eprintln!("{nodes} node(s), {to_run} to run");
                    }
                }
            }
            Event::NodeStart { node, op } => {
                let b = mp.add(
                    ProgressBar::new_spinner()
                        .with_style(spin.clone())
                        .with_prefix(node.clone())
                        .with_message(op),
                );
                b.enable_steady_tick(Duration::from_millis(120));
                bars.insert(node, b);
            }
            Event::Progress { node, done, total } => {
                if let Some(b) = bars.get(&node) {
                    if b.length() != Some(total) {
                        b.set_style(style.clone());
                        b.set_length(total);
                    }
                    b.set_position(done);
                }
            }
            Event::NodeDone {
                node,
                op,
                status,
                ms,
                ..
            } => {
                let line = format!(
                    "{node:>24} {op:<28} {:<7} {ms:>9.1} ms",
                    status.name().replace('_', " ")
                );
                match bars.remove(&node) {
                    Some(b) => b.finish_with_message(format!("{op} done in {ms:.1} ms")),
                    None => {
                        if tty {
                            let _ = mp.println(line.clone());
                        }
                    }
                }
                if !tty && !quiet {
                    eprintln!("{line}");
                }
            }
            Event::Error { node, message } => {
                if let Some(b) = bars.remove(&node) {
                    b.abandon_with_message("failed");
                }
                eprintln!("error: node `{node}`: {message}");
            }
            Event::RunDone { .. } | Event::Memo { .. } => {}
        }
    }
}
