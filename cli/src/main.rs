//! `inkgraph`: run, check and inspect node graphs.

mod bench;
mod cache_cmd;
mod common;
mod compare;
mod farm;
mod inspect;
mod progress;
mod run;
#[cfg(test)]
mod tests;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "inkgraph",
    version,
    about = "A dataflow node-graph engine for computer-assisted hand-drawn animation"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

/// Options shared by commands that load a graph.
#[derive(Args, Clone, Debug)]
pub struct GraphArgs {
    /// Override a param: `node.param=value` (RON value; bare text is a string).
    #[arg(long = "set", value_name = "NODE.PARAM=VALUE")]
    pub sets: Vec<String>,
    /// Cache directory (default: $INKGRAPH_CACHE, else ~/.cache/inkgraph).
    #[arg(long, value_name = "DIR")]
    pub cache_dir: Option<PathBuf>,
    /// Restrict frame sources to frames A..B (end exclusive).
    #[arg(long, value_name = "A..B")]
    pub frames: Option<String>,
    /// Most variants a sweep may expand to.
    #[arg(long, default_value_t = 256)]
    pub max_sweep: usize,
}

/// Limits on what a graph may generate or decode.
#[derive(Args, Clone, Debug)]
pub struct LimitArgs {
    /// Largest image width or height that decoders and generators accept.
    #[arg(long, default_value_t = 16384)]
    pub max_dimension: u32,
    /// Largest decoded image in bytes.
    #[arg(long, default_value_t = 1 << 30)]
    pub max_image_bytes: u64,
    /// Most frames a loader or generator may produce.
    #[arg(long, default_value_t = 100_000)]
    pub max_frames: usize,
}

#[derive(Subcommand)]
#[allow(clippy::large_enum_variant)] // parsed once per process
enum Cmd {
    /// Run a graph and write its named outputs under --out.
    Run(run::RunArgs),
    /// Compute one work item of a farm run (what the generated sbatch scripts call).
    Worker(farm::WorkerArgs),
    /// Validate a graph without running it; lists every problem and the files it reads.
    Check {
        graph: PathBuf,
        #[command(flatten)]
        g: GraphArgs,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// List or describe node ops.
    Nodes {
        #[command(subcommand)]
        cmd: NodesCmd,
    },
    /// Graph utilities.
    Graph {
        #[command(subcommand)]
        cmd: GraphCmd,
    },
    /// Changed nodes and params between two graphs, and what would re-run.
    Diff {
        a: PathBuf,
        b: PathBuf,
        #[command(flatten)]
        g: GraphArgs,
    },
    /// Why a node will run or hit the cache.
    Explain {
        graph: PathBuf,
        node: String,
        #[command(flatten)]
        g: GraphArgs,
    },
    /// Run two graphs and compare matching outputs: metrics and side-by-side sheets.
    Compare(compare::CompareArgs),
    /// Inspect and maintain the cache.
    Cache {
        #[command(subcommand)]
        cmd: cache_cmd::CacheCmd,
        #[arg(long, value_name = "DIR", global = true)]
        cache_dir: Option<PathBuf>,
    },
    /// Engine benchmarks (overhead, cached re-run, parallel speedup).
    Bench(bench::BenchArgs),
}

#[derive(Subcommand)]
enum NodesCmd {
    /// Every op with its one-line summary.
    List {
        #[arg(long)]
        json: bool,
    },
    /// Ports, params (defaults, ranges) and docs of one op.
    Describe {
        op: String,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum GraphCmd {
    /// Print the graph in Graphviz dot.
    Dot {
        graph: PathBuf,
        #[command(flatten)]
        g: GraphArgs,
    },
}

/// An error with its causes, each once (many errors display their source already).
fn error_text(e: &anyhow::Error) -> String {
    inkgraph_graph::chain(e.as_ref())
}

fn main() {
    // Die quietly on a closed pipe (`inkgraph nodes list | head`), like other Unix tools.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let reg = inkgraph_nodes::registry();
    let code = match cli.cmd {
        Cmd::Run(a) => run::run(&reg, a),
        Cmd::Check { graph, g, json } => inspect::check(&reg, &graph, &g, json),
        Cmd::Nodes {
            cmd: NodesCmd::List { json },
        } => inspect::nodes_list(&reg, json),
        Cmd::Nodes {
            cmd: NodesCmd::Describe { op, json },
        } => inspect::nodes_describe(&reg, &op, json),
        Cmd::Graph {
            cmd: GraphCmd::Dot { graph, g },
        } => inspect::dot(&reg, &graph, &g),
        Cmd::Diff { a, b, g } => inspect::diff(&reg, &a, &b, &g),
        Cmd::Explain { graph, node, g } => inspect::explain(&reg, &graph, &node, &g),
        Cmd::Compare(a) => compare::compare(&reg, a),
        Cmd::Cache { cmd, cache_dir } => cache_cmd::cache(cmd, cache_dir),
        Cmd::Bench(a) => bench::bench(&reg, a),
        Cmd::Worker(a) => farm::worker(&reg, a),
    };
    std::process::exit(match code {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {}", error_text(&e));
            1
        }
    });
}
