//! Timings of the ToonSynth kernels on the shipped char1 puppet (508×602) with generated
//! exemplars: analysis per exemplar frame (layered ARAP, tuple with rectified textures and
//! the dense residual) and synthesis per target frame (without StyLit). Medians over the
//! frames. `cargo run --release -p inkgraph-toon --example toon_bench -- [FRAMES [EXEMPLARS]]`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use inkgraph_register::arap::ArapParams;
use inkgraph_toon::analysis::analyse_frame;
use inkgraph_toon::appearance::{synthesize, AppearanceParams};
use inkgraph_toon::exemplar::{draw_frame, stylize, Style};
use inkgraph_toon::pose2::Pose2;
use inkgraph_toon::search::{search, vote};
use inkgraph_toon::synthesis::{tuple, Ladder, Synthesizer};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

#[allow(clippy::needless_range_loop)]
fn main() {
    let n: usize = std::env::args().nth(1).map_or(12, |s| s.parse().unwrap());
    let exemplars: usize = std::env::args()
        .nth(2)
        .map_or(AppearanceParams::default().exemplars, |s| {
            s.parse().unwrap()
        });
    let app = AppearanceParams {
        exemplars,
        ..AppearanceParams::default()
    };
    let (p, texture, masks) = common::puppet("char1");
    let style = Style {
        squash: 0.0,
        ..Style::default()
    };
    let so = common::swing(&p, n, 1.0, 0.0);
    let sp = stylize(&so, &style, None).unwrap();
    let (mut ta, mut tt, mut tuples, mut shown) = (vec![], vec![], vec![], vec![]);
    for f in 0..n {
        let ex = draw_frame(&p, &texture, &masks, &sp[f], f, &style)
            .unwrap()
            .rendered;
        let so_pose = Pose2::from_positions(&p.skeleton, &so.frames[f]);
        let t0 = Instant::now();
        let a = analyse_frame(
            &p,
            &texture,
            &masks,
            &so_pose,
            &ex.rgba,
            &ex.labels,
            &ArapParams::default(),
        )
        .unwrap();
        let t1 = Instant::now();
        tuples.push(tuple(&p, &ex.rgba, &ex.labels, &a, &texture, &masks).unwrap());
        ta.push((t1 - t0).as_secs_f64());
        tt.push(t1.elapsed().as_secs_f64());
        shown.push(ex);
    }
    let t0 = Instant::now();
    let synth = Synthesizer::new(&p, &tuples).unwrap();
    let setup = t0.elapsed().as_secs_f64();
    let to = common::swing(&p, n, 0.8, 1.1);
    let votes = vote(
        &search(&so, &to, 4)
            .unwrap()
            .into_iter()
            .map(|m| m.0)
            .collect::<Vec<_>>(),
        4,
        n,
    );
    let (mut ts, mut tapp) = (vec![], vec![]);
    for k in 0..n {
        let target = Pose2::from_positions(&p.skeleton, &to.frames[k]);
        let t0 = Instant::now();
        let out = synth
            .frame(&target, &votes[k], Ladder::Texture, &texture, &masks)
            .unwrap();
        ts.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        let sources: Vec<_> = votes[k].iter().map(|&(i, w)| (&shown[i], w)).collect();
        synthesize(&sources, &out.rendered, &app).unwrap();
        tapp.push(t0.elapsed().as_secs_f64());
    }
    println!(
        "char1 508x602, {n} exemplar frames, {exemplars} side by side in StyLit, threads {}",
        rayon::current_num_threads()
    );
    println!("  analysis per exemplar frame: layered ARAP {:.0} ms + tuple (rectify, residual) {:.0} ms = {:.0} ms (target <= 1500 ms)", median(ta.clone()) * 1e3, median(tt.clone()) * 1e3, (median(ta) + median(tt)) * 1e3);
    let (s, a) = (median(ts), median(tapp));
    println!("  synthesis setup (N-way ARAP factorizations) {:.0} ms; per target frame {:.0} ms motion + textures, {:.0} ms StyLit = {:.0} ms (target <= 1000 ms)", setup * 1e3, s * 1e3, a * 1e3, (s + a) * 1e3);
}
