//! Where the cleaning error of a generated time-lapse sits: occluded / shadowed / recently
//! changed / other pixel-frames, and by frames since the last true change, next to the
//! "latest visible truth" oracle (the best a method that shows the most recent unoccluded
//! canvas could do).
//!
//! `cargo run --release -p inkgraph-timelapse --example error_breakdown [-- W H FRAMES STROKES SEED]`
//! Stage params from the environment: `M` (median length), `TH` (std threshold), `BW`
//! (bilateral window), `SC` (max σ colour), `L0` (λ), `ML` (match Lab), `CENTRED=1`
//! (paper's centred std window), `PAST=1` (paper's past-only fill).
// Several per-pixel arrays (truth, occluder, shadow, oracle) are walked in step by index.
#![allow(clippy::needless_range_loop)]

use inkgraph_timelapse::*;

fn mse(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| ((x - y) as f64).powi(2))
        .sum::<f64>()
}

fn main() -> Result<()> {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let get = |i: usize, d: usize| a.get(i).copied().unwrap_or(d);
    let params = GeneratorParams {
        width: get(0, 64),
        height: get(1, 64),
        frames: get(2, 120),
        strokes: get(3, 12),
        seed: get(4, 1) as u64,
        ..Default::default()
    };
    let g = Generator::new(params)?;
    let (mut obs, mut truth, mut occ, mut sh) = (vec![], vec![], vec![], vec![]);
    for t in 0..g.frames() {
        let (o, gt) = g.frame(t)?;
        obs.push(o);
        truth.push(gt.clean);
        occ.push(gt.occluder);
        sh.push(gt.shadow);
    }
    let mut cp = CleanParams::default();
    let env = |k: &str| std::env::var(k).ok();
    if let Some(v) = env("M") {
        cp.occlusion.median_len = v.parse().unwrap();
    }
    if let Some(v) = env("TH") {
        cp.occlusion.std_threshold = v.parse().unwrap();
    }
    if let Some(v) = env("BW") {
        cp.bilateral.window = v.parse().unwrap();
    }
    if let Some(v) = env("SC") {
        cp.bilateral.max_sigma_color = v.parse().unwrap();
    }
    if env("PAST").is_some() {
        cp.occlusion.fill = RepairFill::Past;
    }
    if let Some(v) = env("ML") {
        cp.occlusion.match_lab = v.parse().unwrap();
    }
    if env("CENTRED").is_some() {
        cp.occlusion.window = StdWindow::Centred;
    }
    if let Some(v) = env("L0") {
        cp.l0.lambda = v.parse().unwrap();
    }
    let out = clean_video(&obs, &cp)?;
    let n = obs.len();
    let np = obs[0].pixels();
    // oracle: latest visible truth (unoccluded and unshadowed)
    let mut last: Vec<[f32; 3]> = (0..np).map(|p| truth[0].px::<3>(p)).collect();
    let mut oracle = vec![];
    for t in 0..n {
        for p in 0..np {
            if !occ[t][p] && sh[t][p] == 0.0 {
                last[p] = truth[t].px::<3>(p);
            }
        }
        let mut f = truth[t].clone();
        for p in 0..np {
            f.data[3 * p..3 * p + 3].copy_from_slice(&last[p]);
        }
        oracle.push(f);
    }
    let tot = (n * np * 3) as f64;
    let cats = ["occluded", "shadow", "changed<=3", "other"];
    let mut e = [0f64; 4];
    let mut eo = [0f64; 4];
    let mut cnt = [0usize; 4];
    for t in 0..n {
        for p in 0..np {
            let changed =
                (t.saturating_sub(3)..t).any(|u| truth[u].px::<3>(p) != truth[t].px::<3>(p));
            let c = if occ[t][p] {
                0
            } else if sh[t][p] > 0.0 {
                1
            } else if changed {
                2
            } else {
                3
            };
            let s = 3 * p..3 * p + 3;
            e[c] += mse(&out.cleaned[t].data[s.clone()], &truth[t].data[s.clone()]);
            eo[c] += mse(&oracle[t].data[s.clone()], &truth[t].data[s]);
            cnt[c] += 1;
        }
    }
    let ps = |m: f64| 10.0 * (1.0 / (m / tot)).log10();
    println!(
        "total PSNR {:.2}  oracle(latest visible) {:.2}",
        ps(e.iter().sum()),
        ps(eo.iter().sum())
    );
    for c in 0..4 {
        println!("{:>11}: px-frames {:>8} ({:.1}%)  MSE share {:.1}%  PSNR-if-only-this {:.2}   oracle share {:.1}%", cats[c], cnt[c], 100.0*cnt[c] as f64/(n*np) as f64, 100.0*e[c]/e.iter().sum::<f64>(), ps(e[c]), 100.0*eo[c]/eo.iter().sum::<f64>());
    }
    let runs = g.still_runs();
    let mut since = vec![usize::MAX; np];
    let mut b = [0f64; 8];
    let mut bc = [0usize; 8];
    let mut moved = 0usize;
    for t in 0..n {
        for p in 0..np {
            if t > 0 && truth[t - 1].px::<3>(p) != truth[t].px::<3>(p) {
                since[p] = 0;
            } else if since[p] != usize::MAX {
                since[p] += 1;
            }
            if occ[t][p] || sh[t][p] > 0.0 {
                continue;
            }
            let k = match since[p] {
                0 => 0,
                1 => 1,
                2 => 2,
                3 => 3,
                4..=6 => 4,
                7..=12 => 5,
                usize::MAX => 7,
                _ => 6,
            };
            let s = 3 * p..3 * p + 3;
            let d = mse(&out.cleaned[t].data[s.clone()], &truth[t].data[s]);
            b[k] += d;
            bc[k] += 1;
            if d > 3.0 * (4.0 / 255.0f64).powi(2) {
                moved += 1;
            }
        }
    }
    let all: f64 = e.iter().sum();
    for (k, name) in ["since0", "1", "2", "3", "4-6", "7-12", ">12", "never"]
        .iter()
        .enumerate()
    {
        println!(
            "{name:>7}: n {:>7}  MSE share {:.1}%  rmse {:.4}",
            bc[k],
            100.0 * b[k] / all,
            (b[k] / bc[k].max(1) as f64 / 3.0).sqrt()
        );
    }
    println!("visible px-frames off by >4/255: {moved}");
    let _ = runs;
    Ok(())
}
