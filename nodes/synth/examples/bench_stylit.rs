//! StyLit benchmark on real data (ebsynth's FaceStyle and TexByNum, StrokeTransfer's sphere),
//! a 512² ToonSynth-like crop of FaceStyle and a generated 1200×912 case with 12 guide + 3 style
//! channels.
//!
//! `cargo run --release -p inkgraph-synth --example bench_stylit -- DATA_DIR OUT_DIR [RUNS]`
//! where DATA_DIR holds `facestyle/`, `texbynum/`, `stroketransfer_sphere/`. Outputs are PNGs in
//! OUT_DIR (results, and `usage_<case>.png`: the synthesized target of both uniformity modes
//! side by side over their patch-usage histograms); timings are medians over RUNS (default 3).
//! `BENCH_ONLY=<comma-separated case names>` (e.g. `tex_occ,big_ret`) selects cases; a case is
//! `<exemplar>_<mode>` with exemplar `tex`, `face`, `toon`, `sphere`, `big` and mode `occ`,
//! `ret` (and `tex_off`, no uniformity). Thread count: RAYON_NUM_THREADS.

use inkgraph_synth::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn load(p: &Path) -> Raster {
    let img = ::image::open(p).unwrap_or_else(|e| panic!("cannot open {}: {e}", p.display()));
    rgb(Raster::from_dynamic(&img))
}

fn save(img: &Raster, p: &Path) {
    img.to_dynamic()
        .save(p)
        .unwrap_or_else(|e| panic!("cannot save {}: {e}", p.display()));
}

fn rgb(img: Raster) -> Raster {
    if img.channels >= 3 {
        img.select_channels(&[0, 1, 2])
    } else {
        img
    }
}

fn crop(img: &Raster, x0: usize, y0: usize, w: usize, h: usize) -> Raster {
    Raster::from_fn(w, h, img.channels, |x, y, px| {
        px.copy_from_slice(img.pixel(x0 + x, y0 + y))
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn vm_hwm_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

/// Process CPU time (user + system) in seconds, from /proc/self/stat (clock ticks of 1/100 s).
fn cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            let rest = s.rsplit_once(')')?.1;
            let f: Vec<&str> = rest.split_whitespace().collect();
            let u: f64 = f.get(11)?.parse().ok()?;
            let k: f64 = f.get(12)?.parse().ok()?;
            Some((u + k) / 100.0)
        })
        .unwrap_or(f64::NAN)
}

struct Case {
    style: Vec<Raster>,
    guides: Vec<GuidePair>,
    params: StylitParams,
}

fn timed(name: &str, runs: usize, c: &Case) -> StylitOutput {
    let mut times = Vec::new();
    let mut cpus = Vec::new();
    let mut out = None;
    let env = |n: &str, d: f32| {
        std::env::var(n)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let params = StylitParams {
        output_usage: true,
        plateau: env("BENCH_PLATEAU", c.params.plateau),
        stop_threshold: env("BENCH_STOP", c.params.stop_threshold),
        ..c.params.clone()
    };
    for _ in 0..runs {
        let (t, cpu0) = (Instant::now(), cpu_seconds());
        let o = stylit(&c.style, &c.guides, &params).expect("stylit failed");
        times.push(t.elapsed().as_secs_f64());
        cpus.push(cpu_seconds() - cpu0);
        out = Some(o);
    }
    let o = out.unwrap();
    let s = &o.stats;
    println!(
        "{name:<10} wall median {:7.3} s, CPU median {:6.2} s over {runs} runs | levels {} | mean patch err {:9.1} | max reuse {:4} | coverage {:.3} | EM iters {:?} | retrieval rounds {:?}",
        median(times),
        median(cpus),
        s.levels,
        s.mean_patch_error,
        s.max_reuse,
        s.source_coverage,
        s.em_iterations,
        s.retrieval_rounds,
    );
    o
}

fn generated(w: usize, h: usize, gc: usize, seed: u32) -> (Vec<Raster>, Vec<GuidePair>) {
    // Smooth multi-channel guides (sines of varying frequency) and a style that depends on them,
    // as 4 guide pairs of 3 channels.
    let guide = |shift: f32, c0: usize| {
        Raster::from_fn(w, h, 3, |x, y, px| {
            for (k, v) in px.iter_mut().enumerate() {
                let c = c0 + k;
                let f = 0.004 * (c as f32 + 1.0);
                *v = 0.5
                    + 0.5
                        * ((x as f32 + shift) * f + (y as f32) * f * 0.7 + c as f32 + seed as f32)
                            .sin();
            }
        })
    };
    let pairs: Vec<GuidePair> = (0..gc / 3)
        .map(|g| GuidePair {
            source: guide(0.0, 3 * g),
            target: guide(37.0, 3 * g),
            weight: 0.5,
        })
        .collect();
    let src0 = &pairs[0].source;
    let style = Raster::from_fn(w, h, 3, |x, y, px| {
        let g = src0.pixel(x, y);
        let n = ((x * 7919 + y * 104729) % 251) as f32 / 251.0;
        px[0] = 0.6 * g[0] + 0.4 * n;
        px[1] = 0.6 * g[1] + 0.4 * (1.0 - n);
        px[2] = 0.5 * g[2] + 0.5 * ((x / 8 + y / 8) % 2) as f32;
    });
    (vec![style], pairs)
}

/// The exemplar's inputs and its occupancy-mode parameters.
fn exemplar(data: &Path, name: &str) -> Option<Case> {
    let pair = |d: &Path, s: &str, t: &str, w: f32| GuidePair {
        source: load(&d.join(s)),
        target: load(&d.join(t)),
        weight: w,
    };
    let case = |style, guides, params| {
        Some(Case {
            style,
            guides,
            params,
        })
    };
    match name {
        "tex" => {
            let d = data.join("texbynum");
            d.exists().then_some(())?;
            let params = StylitParams {
                patch_size: 3,
                uniformity_weight: 1000.0,
                ..Default::default()
            };
            let g = pair(&d, "source_segment.png", "target_segment.png", 1.0);
            case(vec![load(&d.join("source_photo.png"))], vec![g], params)
        }
        "face" | "toon" => {
            let d = data.join("facestyle");
            d.exists().then_some(())?;
            let p = |n: &str, w| {
                pair(
                    &d,
                    &format!("source_{n}.png"),
                    &format!("target_{n}.png"),
                    w,
                )
            };
            let style = vec![load(&d.join("source_painting.png"))];
            if name == "face" {
                let guides = vec![p("Gapp", 0.5), p("Gseg", 1.5), p("Gpos", 10.0)];
                return case(style, guides, StylitParams::default());
            }
            // ToonSynth's setting on a 512² crop: G_seg (weight 2) + G_app (weight 1), RGB.
            let c = |i: &Raster| crop(i, 149, 300, 512, 512);
            let guides = [p("Gseg", 2.0), p("Gapp", 1.0)]
                .into_iter()
                .map(|g| GuidePair {
                    source: c(&g.source),
                    target: c(&g.target),
                    weight: g.weight,
                })
                .collect();
            case(vec![c(&style[0])], guides, StylitParams::default())
        }
        "sphere" => {
            let d = data.join("stroketransfer_sphere");
            d.exists().then_some(())?;
            let g = pair(
                &d,
                "src/rendering_001.png",
                "target_rendering/rendering_003.png",
                1.0,
            );
            case(
                vec![load(&d.join("src/exemplar.png"))],
                vec![g],
                StylitParams::default(),
            )
        }
        "big" => {
            let (style, guides) = generated(1200, 912, 12, 1);
            case(style, guides, StylitParams::default())
        }
        _ => None,
    }
}

/// Bar chart of how many source patches are used 0, 1, 2, … times (log scale), `w×h` RGB.
fn histogram(usage: &[u32], w: usize, h: usize, colour: [f32; 3]) -> Raster {
    let bins = 33usize;
    let mut hist = vec![0u64; bins];
    for &u in usage {
        hist[(u as usize).min(bins - 1)] += 1;
    }
    let top = hist
        .iter()
        .map(|&c| ((1 + c) as f64).log10())
        .fold(0.0, f64::max);
    let bw = w / bins;
    Raster::from_fn(w, h, 3, |x, y, px| {
        let b = (x / bw).min(bins - 1);
        let bar = ((1 + hist[b]) as f64).log10() / top * (h - 2) as f64;
        let on = (h - 1 - y) as f64 <= bar && x % bw != bw - 1 && hist[b] > 0;
        let tick = b.is_multiple_of(8) && y >= h - 3;
        px.copy_from_slice(if on {
            &colour
        } else if tick {
            &[0.0, 0.0, 0.0]
        } else {
            &[1.0, 1.0, 1.0]
        });
    })
}

/// Nearest-neighbour resize to width `w`.
fn resize(img: &Raster, w: usize) -> Raster {
    let h = (img.height * w).div_ceil(img.width);
    Raster::from_fn(w, h, 3, |x, y, px| {
        let (sx, sy) = (x * img.width / w, (y * img.height / h).min(img.height - 1));
        px.copy_from_slice(&img.pixel(sx, sy)[..3]);
    })
}

/// Columns of images stacked vertically, the columns side by side (white gaps).
fn sheet(cols: &[Vec<Raster>]) -> Raster {
    let gap = 6;
    let w: usize = cols.iter().map(|c| c[0].width + gap).sum::<usize>() - gap;
    let h = cols
        .iter()
        .map(|c| c.iter().map(|i| i.height + gap).sum::<usize>() - gap)
        .max()
        .unwrap();
    let mut out = Raster::from_fn(w, h, 3, |_, _, p| p.fill(1.0));
    let mut x0 = 0;
    for col in cols {
        let mut y0 = 0;
        for img in col {
            for y in 0..img.height {
                for x in 0..img.width {
                    out.pixel_mut(x0 + x, y0 + y)
                        .copy_from_slice(&img.pixel(x, y)[..3]);
                }
            }
            y0 += img.height + gap;
        }
        x0 += col[0].width + gap;
    }
    out
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: bench_stylit DATA_DIR OUT_DIR [RUNS]");
        std::process::exit(2);
    }
    let data = PathBuf::from(&args[1]);
    let out = PathBuf::from(&args[2]);
    let runs: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3);
    let only = std::env::var("BENCH_ONLY").unwrap_or_default();
    let wanted = |c: &str| only.is_empty() || only.split(',').any(|o| o == c);
    std::fs::create_dir_all(&out).expect("cannot create OUT_DIR");
    println!("threads: {}", rayon::current_num_threads());
    for ex in ["tex", "toon", "face", "sphere", "big"] {
        let modes = [
            ("occ", UniformityMode::Occupancy),
            ("ret", UniformityMode::Retrieval),
        ];
        if !modes.iter().any(|m| wanted(&format!("{ex}_{}", m.0))) {
            continue;
        }
        let Some(mut case) = exemplar(&data, ex) else {
            println!("{ex}: data missing, skipped");
            continue;
        };
        let before = vm_hwm_mb();
        let mut cols = Vec::new();
        for (m, mode) in modes {
            let name = format!("{ex}_{m}");
            if !wanted(&name) {
                continue;
            }
            case.params.uniformity = mode;
            let o = timed(&name, if ex == "big" { runs.min(2) } else { runs }, &case);
            save(&o.image, &out.join(format!("{name}.png")));
            let colour = if m == "occ" {
                [0.2, 0.4, 0.8]
            } else {
                [0.85, 0.45, 0.1]
            };
            let img = resize(&o.image, 240);
            let usage = o.stats.usage.as_deref().unwrap_or(&[]);
            cols.push(vec![img, histogram(usage, 231, 80, colour)]);
        }
        if cols.len() == 2 {
            save(&sheet(&cols), &out.join(format!("usage_{ex}.png")));
        }
        println!(
            "  {ex}: peak RSS (VmHWM) {:.0} MB (before synthesis {:.0} MB)",
            vm_hwm_mb(),
            before
        );
        if ex == "tex" && wanted("tex_off") {
            case.params.uniformity = UniformityMode::Occupancy;
            case.params.uniformity_weight = 0.0;
            timed("tex_off", runs, &case);
        }
    }
    println!("final peak RSS (VmHWM) {:.0} MB", vm_hwm_mb());
}
