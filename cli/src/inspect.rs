//! `check`, `nodes`, `graph dot`, `diff`, `explain`.

use std::collections::HashSet;
use std::path::Path;

use anyhow::Result;
use inkgraph_graph::doc::DocLimits;
use inkgraph_graph::plan::expand_files;
use inkgraph_graph::session;
use inkgraph_graph::store::RecordKind;
use inkgraph_graph::{NodeIx, Registry, RunOptions};

use crate::common::{self, EXIT_INVALID};
use crate::GraphArgs;

pub fn check(reg: &Registry, path: &Path, g: &GraphArgs, json: bool) -> Result<i32> {
    let limits = DocLimits {
        max_sweep_variants: g.max_sweep,
        ..DocLimits::default()
    };
    let res = session::load(path, &g.sets, limits)
        .map_err(|e| (e.sources, e.diags))
        .and_then(|l| match session::variants(&l, reg, &limits) {
            Ok(v) => Ok((l, v)),
            Err(d) => Err((l.sources, d)),
        });
    match res {
        Err((sources, diags)) => {
            if json {
                let errs: Vec<_> = diags
                    .0
                    .iter()
                    .map(|d| {
                        let loc = sources.locate(d.span);
                        serde_json::json!({"file": loc.file, "line": loc.line, "col": loc.col, "node": d.node, "field": d.field, "message": d.message, "help": d.help})
                    })
                    .collect();
                println!("{}", serde_json::json!({"ok": false, "errors": errs}));
            } else {
                eprintln!("{}", diags.render(&sources, true));
                eprintln!("{} problem(s) in {}", diags.0.len(), path.display());
            }
            Ok(EXIT_INVALID)
        }
        Ok((loaded, variants)) => {
            // Graph files read besides this one: the bases it `extends`.
            let bases: Vec<String> = loaded
                .sources
                .files()
                .iter()
                .skip(1)
                .filter(|f| f.path != Path::new("<--set>"))
                .map(|f| f.path.display().to_string())
                .collect();
            // Every path param names existing files: `session::variants` checked.
            let mut files = Vec::new();
            for v in &variants {
                for fp in &v.graph.files {
                    for f in expand_files(&fp.path).unwrap_or_default() {
                        let e = (fp.node.clone(), fp.param.clone(), f.display().to_string());
                        if !files.contains(&e) {
                            files.push(e);
                        }
                    }
                }
            }
            let g0 = &variants[0].graph;
            if json {
                let fl: Vec<_> = files
                    .iter()
                    .map(|(n, p, f)| serde_json::json!({"node": n, "param": p, "path": f}))
                    .collect();
                println!(
                    "{}",
                    serde_json::json!({"ok": true, "nodes": g0.nodes.len(), "outputs": g0.outputs.len(), "variants": variants.len(), "files": fl, "graphs": bases, "errors": []})
                );
            } else {
                println!(
                    "{}: {} node(s), {} output(s), {} variant(s), ok",
                    path.display(),
                    g0.nodes.len(),
                    g0.outputs.len(),
                    variants.len(),
                );
                if files.is_empty() {
                    println!("reads no external files");
                } else {
                    println!("external files read:");
                    for (n, p, f) in &files {
                        println!("  {f}  ({n}.{p})");
                    }
                }
                if !bases.is_empty() {
                    println!("base graph files read:");
                    for b in &bases {
                        println!("  {b}");
                    }
                }
            }
            Ok(0)
        }
    }
}

pub fn nodes_list(reg: &Registry, json: bool) -> Result<i32> {
    if json {
        let all: Vec<_> = reg
            .names()
            .map(|n| serde_json::to_value(reg.schema(n).unwrap()).unwrap())
            .collect();
        println!("{}", serde_json::to_string_pretty(&all)?);
    } else {
        for op in reg.ops() {
            let s = op.spec();
            let first = s.doc.split(". ").next().unwrap_or(s.doc);
            println!("{:<32} {}", s.name, first.trim_end_matches('.'));
        }
    }
    Ok(0)
}

pub fn nodes_describe(reg: &Registry, op: &str, json: bool) -> Result<i32> {
    let Some(schema) = reg.schema(op) else {
        eprintln!(
            "error: unknown op `{op}`{}",
            reg.suggest(op)
                .map(|s| format!("; did you mean `{s}`?"))
                .unwrap_or_default()
        );
        return Ok(EXIT_INVALID);
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&schema)?);
        return Ok(0);
    }
    let s = schema.spec;
    println!("{} (version {}, {:?})", s.name, s.version, s.purity);
    println!("  {}", s.doc);
    if !s.cites.is_empty() {
        println!("  cites: {}", s.cites);
    }
    println!("inputs:");
    if s.inputs.is_empty() {
        println!("  (none)");
    }
    for p in &s.inputs {
        println!(
            "  {:<16} {:<12}{}{} {}",
            p.name,
            p.ty.0,
            if p.optional { " optional" } else { "" },
            if p.variadic { " list" } else { "" },
            p.doc
        );
    }
    println!("outputs:");
    for p in &s.outputs {
        println!("  {:<16} {:<12} {}", p.name, p.ty.0, p.doc);
    }
    println!("params:");
    if schema.params.is_empty() {
        println!("  (none)");
    }
    for p in schema.params {
        let range = match (p.min, p.max) {
            (Some(a), Some(b)) => format!(" in [{a}, {b}]"),
            (Some(a), None) => format!(" >= {a}"),
            (None, Some(b)) => format!(" <= {b}"),
            _ => String::new(),
        };
        let choices = if p.choices.is_empty() {
            String::new()
        } else {
            format!(" one of {:?}", p.choices)
        };
        let rule = p
            .rule
            .map(|r| format!(" ({r:?})").to_lowercase())
            .unwrap_or_default();
        let default = p
            .default
            .as_ref()
            .map(|d| format!("default {d}"))
            .unwrap_or_else(|| "required".into());
        println!(
            "  {:<22} {:<10} {default}{range}{choices}{rule}",
            p.name,
            p.kind.name()
        );
        println!("  {:<22} {}", "", p.doc);
    }
    Ok(0)
}

pub fn dot(reg: &Registry, path: &Path, g: &GraphArgs) -> Result<i32> {
    let (_, variants) = match common::load(reg, path, g) {
        Ok(x) => x,
        Err(c) => return Ok(c),
    };
    let gr = &variants[0].graph;
    println!("digraph inkgraph {{\n  rankdir=LR;\n  node [shape=box, style=rounded, fontname=\"Helvetica\"];");
    for n in &gr.nodes {
        println!(
            "  \"{}\" [label=\"{}\\n{}\"];",
            n.id,
            n.id,
            n.op.spec().name
        );
    }
    for n in &gr.nodes {
        for (pi, port) in n.inputs.iter().enumerate() {
            for s in port {
                let src = gr.node(s.node);
                println!(
                    "  \"{}\" -> \"{}\" [label=\"{}→{}\"];",
                    src.id,
                    n.id,
                    src.op.spec().outputs[s.port.index()].name,
                    n.op.spec().inputs[pi].name
                );
            }
        }
    }
    for o in &gr.outputs {
        println!(
            "  \"out:{name}\" [shape=note, label=\"{name}\"];\n  \"{}\" -> \"out:{name}\";",
            gr.node(o.src.node).id,
            name = o.name
        );
    }
    println!("}}");
    Ok(0)
}

pub fn diff(reg: &Registry, a: &Path, b: &Path, g: &GraphArgs) -> Result<i32> {
    let ((_, va), (_, vb)) = match (common::load(reg, a, g), common::load(reg, b, g)) {
        (Ok(x), Ok(y)) => (x, y),
        (Err(c), _) | (_, Err(c)) => return Ok(c),
    };
    let engine = common::engine(reg, g)?;
    let (pa, pb) = (
        common::plan(&va[0], g, &engine)?,
        common::plan(&vb[0], g, &engine)?,
    );
    let (ga, gb) = (pa.graph(), pb.graph());
    println!("--- {}\n+++ {}", a.display(), b.display());
    for n in &ga.nodes {
        if gb.index_of(&n.id).is_none() {
            println!("- node {} ({})", n.id, n.op.spec().name);
        }
    }
    for n in &gb.nodes {
        match ga.index_of(&n.id).map(|i| ga.node(i)) {
            None => println!("+ node {} ({})", n.id, n.op.spec().name),
            Some(o) => {
                if o.op.spec().name != n.op.spec().name {
                    println!(
                        "~ node {}: op {} -> {}",
                        n.id,
                        o.op.spec().name,
                        n.op.spec().name
                    );
                }
                let keys: std::collections::BTreeSet<&String> =
                    o.params.keys().chain(n.params.keys()).collect();
                for k in keys {
                    match (o.params.get(k), n.params.get(k)) {
                        (Some(x), Some(y)) if x == y => {}
                        (x, y) => println!(
                            "~ {}.{}: {} -> {}",
                            n.id,
                            k,
                            x.map_or("-".into(), |v| v.to_string()),
                            y.map_or("-".into(), |v| v.to_string())
                        ),
                    }
                }
            }
        }
    }
    let ka: HashSet<_> = pa.plan_keys().iter().collect();
    let goals = pb.output_nodes();
    let need = pb.upstream_of(&goals);
    let rerun: Vec<_> = need
        .iter()
        .filter(|&&i| !ka.contains(&pb.plan_key(i)))
        .collect();
    // What a run of B would execute: a node below a cached one is not even
    // looked at, so "not a hit in the dry run" is not "will run".
    let will_run: Vec<_> = engine
        .dry_run(&pb, &RunOptions::default())
        .into_iter()
        .filter(|(_, c)| !*c)
        .map(|(i, _)| i)
        .collect();
    println!(
        "\nrunning {} after {}: {} of {} node(s) differ from {}",
        b.display(),
        a.display(),
        rerun.len(),
        need.len(),
        a.display()
    );
    for &&i in &rerun {
        let st = if will_run.contains(&i) {
            "will run"
        } else {
            "cached already"
        };
        println!(
            "  {:<24} {:<28} {st}",
            gb.nodes[i].id,
            gb.nodes[i].op.spec().name
        );
    }
    Ok(0)
}

pub fn explain(reg: &Registry, path: &Path, node: &str, g: &GraphArgs) -> Result<i32> {
    let (_, variants) = match common::load(reg, path, g) {
        Ok(x) => x,
        Err(c) => return Ok(c),
    };
    let engine = common::engine(reg, g)?;
    let plan = common::plan(&variants[0], g, &engine)?;
    let Some(i) = plan.index_of(node) else {
        eprintln!("error: no node `{node}` in {}", path.display());
        return Ok(EXIT_INVALID);
    };
    let n = plan.node(i);
    let spec = n.op.spec();
    println!(
        "node `{}`: op {} version {} ({:?})",
        n.id, spec.name, spec.version, spec.purity
    );
    println!("plan key {}", plan.plan_key(i));
    println!("params (after defaults; these enter the key):");
    for (k, v) in &n.params {
        let file = plan
            .file_hashes(i)
            .iter()
            .find(|(p, _)| p == k)
            .map(|(_, h)| format!("  [file content {}]", h.short()))
            .unwrap_or_default();
        println!("  {k} = {v}{file}");
    }
    let rec = |j: NodeIx| {
        engine
            .store
            .get_record(RecordKind::Plan, &plan.plan_key(j))
            .filter(|r| engine.store.record_complete(r))
    };
    if !n.inputs.is_empty() {
        println!("inputs:");
    }
    let mut stale = Vec::new();
    for (pi, port) in n.inputs.iter().enumerate() {
        for s in port {
            let src = plan.node(s.node);
            let hit = rec(s.node).is_some();
            if !hit {
                stale.push(src.id.clone());
            }
            println!(
                "  {} <- {}.{} (plan key {}, {})",
                spec.inputs[pi].name,
                src.id,
                src.op.spec().outputs[s.port.index()].name,
                plan.plan_key(s.node).short(),
                if hit { "cached" } else { "not cached" }
            );
        }
    }
    match rec(i) {
        Some(r) if spec.purity != inkgraph_graph::Purity::Impure => {
            println!("=> cache HIT: this plan key was computed before ({:.1} ms); nothing upstream needs to run", r.ms);
        }
        _ if spec.purity == inkgraph_graph::Purity::Impure => println!("=> will RUN: the op is impure and never cached"),
        _ if !stale.is_empty() => println!("=> will RUN: upstream node(s) {} are not cached, so this node's inputs are not known yet (if they produce the same bytes as before, this node is skipped by early cutoff)", stale.join(", ")),
        _ => println!("=> will RUN: its inputs are cached, but no result exists for this op, version and params (a param, the op version or an input file changed)"),
    }
    Ok(0)
}
