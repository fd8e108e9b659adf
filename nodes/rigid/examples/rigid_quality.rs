//! Quality against ground truth and timings (release):
//! `cargo run --release -p inkgraph-rigid --example rigid_quality -- [default|stiff|rubbery] [OUT_DIR]`.
//! The style database (four bouncing balls, every frame drawn by the artist model) is
//! analysed, a held-out ball is synthesized, and per frame the silhouette IoU and outline
//! chamfer distance (px at 256²) of the rigid proxy, D only and D + R against the ground
//! truth are printed with their means; then the precompute and synthesis times.

use std::time::Instant;

use inkgraph_raster::Raster;
use inkgraph_rigid::analysis::{analyse, Analysed, AnalysisParams};
use inkgraph_rigid::metrics::{chamfer, iou};
use inkgraph_rigid::style::{draw_all, truth_frames, Style};
use inkgraph_rigid::synth::{synthesize, Database, SynthParams};
use inkgraph_rigid::{presets, render, simulate, EventOptions, Trajectory};
use rayon::prelude::*;

fn save(img: &Raster, path: &std::path::Path) {
    let _ = img.to_dynamic().to_luma8().save(path);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let style = match args.get(1).map(String::as_str) {
        Some("stiff") => Style::stiff(),
        Some("rubbery") => Style::rubbery(),
        _ => Style::default(),
    };
    let out = args.get(2).map(std::path::PathBuf::from);
    let size = [256, 256];
    let opts = EventOptions::default();
    let sources: Vec<Trajectory> = presets::ball_database()
        .iter()
        .map(|s| simulate(s, &opts).unwrap())
        .collect();
    let drawn: Vec<_> = sources
        .iter()
        .enumerate()
        .flat_map(|(i, t)| draw_all(t, i, &style, size))
        .collect();
    let t0 = Instant::now();
    let analysed: Vec<Analysed> = drawn
        .par_iter()
        .map(|d| analyse(&sources[d.source], d, &AnalysisParams::default()).unwrap())
        .collect();
    let pre = t0.elapsed().as_secs_f64();
    let target = simulate(&presets::held_out_ball(48), &opts).unwrap();
    let (truth, _) = truth_frames(&target, &style, size);
    let db = Database {
        sources: &sources,
        drawn: &drawn,
        analysed: &analysed,
    };
    let t1 = Instant::now();
    let syn = synthesize(&target, &db, size, &SynthParams::default()).unwrap();
    let synth_s = t1.elapsed().as_secs_f64();
    let mut sums = [0.0f64; 6];
    println!("frame  proxy(iou,cd)  D(iou,cd)  D+R(iou,cd)");
    for (f, tr) in truth.iter().enumerate() {
        let proxy = render::proxy_frame(&target, f, size, false);
        let m = [
            iou(&proxy, tr),
            chamfer(&proxy, tr),
            iou(&syn.d_only[f], tr),
            chamfer(&syn.d_only[f], tr),
            iou(&syn.d_r[f], tr),
            chamfer(&syn.d_r[f], tr),
        ];
        sums.iter_mut().zip(&m).for_each(|(s, v)| *s += v);
        println!(
            "{f:5}  {:.3} {:.2}  {:.3} {:.2}  {:.3} {:.2}",
            m[0], m[1], m[2], m[3], m[4], m[5]
        );
        if let Some(dir) = &out {
            std::fs::create_dir_all(dir).unwrap();
            let strip = inkgraph_register::picture::strip(&[
                proxy,
                syn.d_only[f].clone(),
                syn.d_r[f].clone(),
                tr.clone(),
            ]);
            save(&strip, &dir.join(format!("frame_{f:03}.png")));
        }
    }
    let n = target.frames() as f64;
    println!(
        "mean   {:.3} {:.2}  {:.3} {:.2}  {:.3} {:.2}",
        sums[0] / n,
        sums[1] / n,
        sums[2] / n,
        sums[3] / n,
        sums[4] / n,
        sums[5] / n
    );
    println!(
        "events: {:?}",
        target.events.iter().map(|e| e.frame).collect::<Vec<_>>()
    );
    println!("precompute {} exemplar frames: {pre:.2} s ({:.3} s per 10); synthesize {} frames: {synth_s:.2} s", drawn.len(), pre / drawn.len() as f64 * 10.0, target.frames());
}
