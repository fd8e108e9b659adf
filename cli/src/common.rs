//! Loading graphs and opening the store, shared by the commands.

use std::path::Path;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use inkgraph_graph::doc::DocLimits;
use inkgraph_graph::plan::{Plan, PlanCtx};
use inkgraph_graph::session::{self, Loaded, Variant};
use inkgraph_graph::store::Store;
use inkgraph_graph::{Engine, FrameRange, Registry};

use crate::GraphArgs;

/// Exit code for a graph that does not validate.
pub const EXIT_INVALID: i32 = 2;

pub fn open_store(dir: Option<&Path>) -> Result<Arc<Store>> {
    let dir = dir
        .map(Path::to_path_buf)
        .unwrap_or_else(Store::default_dir);
    let s = Store::open(&dir, 512 << 20).with_context(|| {
        format!(
            "cannot open the cache at {} (choose another with --cache-dir)",
            dir.display()
        )
    })?;
    Ok(Arc::new(s))
}

pub fn engine(reg: &Registry, g: &GraphArgs) -> Result<Engine> {
    Ok(Engine::new(
        Arc::new(reg.clone()),
        open_store(g.cache_dir.as_deref())?,
    ))
}

/// `A..B` → (A, B).
pub fn parse_frames(s: &str) -> Result<FrameRange> {
    let Some((a, b)) = s.split_once("..") else {
        bail!("--frames `{s}`: expected A..B, e.g. 0..100")
    };
    let a: usize = a
        .trim()
        .parse()
        .with_context(|| format!("--frames `{s}`: bad start"))?;
    let b: usize = b
        .trim()
        .parse()
        .with_context(|| format!("--frames `{s}`: bad end"))?;
    FrameRange::new(a, b)
        .with_context(|| format!("--frames `{s}`: the end must be after the start"))
}

/// Load and validate; on failure print every problem and return the exit code.
pub fn load(
    reg: &Registry,
    path: &Path,
    g: &GraphArgs,
) -> std::result::Result<(Loaded, Vec<Variant>), i32> {
    let limits = DocLimits {
        max_sweep_variants: g.max_sweep,
        ..DocLimits::default()
    };
    let loaded = match session::load(path, &g.sets, limits) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("{}", e.render(true));
            eprintln!("{} problem(s) in {}", e.diags.0.len(), path.display());
            return Err(EXIT_INVALID);
        }
    };
    match session::variants(&loaded, reg, &limits) {
        Ok(v) => Ok((loaded, v)),
        Err(d) => {
            eprintln!("{}", d.render(&loaded.sources, true));
            eprintln!("{} problem(s) in {}", d.0.len(), path.display());
            Err(EXIT_INVALID)
        }
    }
}

pub fn plan(v: &Variant, g: &GraphArgs, engine: &Engine) -> Result<Plan> {
    let frames = g.frames.as_deref().map(parse_frames).transpose()?;
    if let Some(r) = frames {
        if !v.graph.nodes.iter().any(|n| n.op.spec().uses_frame_range) {
            eprintln!(
                "warning: --frames {r} has no effect: no node of this graph reads frames from files (io.load_frames does); set a generator's `frames` param instead"
            );
        }
    }
    let nonce = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    Plan::new(
        v.graph.clone(),
        PlanCtx {
            frames,
            run_nonce: nonce,
        },
        &engine.store,
    )
    .map_err(anyhow::Error::new)
}
