//! The whole time-lapse pipeline at video scale (issue workload: 500×500, 5000 frames):
//! the generator's occluded video through `clean_streaming` (stages 1–8, L0 over the whole
//! video per pixel) and, in the sink, the CLOSEST-PAINT decomposition of every cleaned
//! frame pair into an RLE layer store (as `graphs/timelapse.ron`, change threshold 0.01).
//!
//! ```text
//! bench_video [--size 500] [--frames 5000] [--input FILE] [--scratch FILE]
//!             [--chunk 32] [--tile 4096] [--no-decompose] [--generate-only]
//! ```
//! `--input FILE` keeps the generated 8-bit video in FILE (written once, frame-major raw
//! RGB bytes; the generator's 8-bit values round-trip exactly), so later runs time the
//! pipeline without the generator. Without it frames are generated on the fly (in parallel
//! batches of 8). Prints a
//! progress line every few seconds, then wall and CPU time per pass, peak RSS and a
//! checksum of the albedo frames.

use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::PathBuf;
use std::time::Instant;

use inkgraph_layers as ly;
use inkgraph_timelapse::*;
use rayon::prelude::*;

/// Frames generated at once, in parallel, when the input is generated on the fly.
const GEN_BATCH: usize = 8;

/// CPU seconds (user + system) of this process so far, from /proc/self/stat.
fn cpu_s() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = s.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = after
        .split_whitespace()
        .map(|v| v.parse().unwrap_or(0.0))
        .collect();
    // fields after the command: state(0) ... utime(11) stime(12), in clock ticks (100 Hz)
    (f.get(11).copied().unwrap_or(0.0) + f.get(12).copied().unwrap_or(0.0)) / 100.0
}

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .unwrap_or_default()
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        .map_or(0.0, |kb| kb / 1024.0)
}

struct Args {
    size: usize,
    frames: usize,
    input: Option<PathBuf>,
    scratch: Option<PathBuf>,
    chunk: usize,
    tile: usize,
    decompose: bool,
    generate_only: bool,
}

fn args() -> Args {
    let mut a = Args {
        size: 500,
        frames: 5000,
        input: None,
        scratch: None,
        chunk: 32,
        tile: 4096,
        decompose: true,
        generate_only: false,
    };
    let v: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < v.len() {
        let val = || v.get(i + 1).cloned().expect("flag value");
        match v[i].as_str() {
            "--size" => a.size = val().parse().expect("--size N"),
            "--frames" => a.frames = val().parse().expect("--frames N"),
            "--input" => a.input = Some(val().into()),
            "--scratch" => a.scratch = Some(val().into()),
            "--chunk" => a.chunk = val().parse().expect("--chunk N"),
            "--tile" => a.tile = val().parse().expect("--tile N"),
            "--no-decompose" => {
                a.decompose = false;
                i += 1;
                continue;
            }
            "--generate-only" => {
                a.generate_only = true;
                i += 1;
                continue;
            }
            f => panic!("unknown flag {f}"),
        }
        i += 2;
    }
    a
}

/// Prints a progress line at most every 5 s per pass (and at the end of each pass).
struct Meter {
    pass: Option<Pass>,
    start: Instant,
    last: Instant,
    t0: Instant,
    cpu0: f64,
    done: Vec<(Pass, f64, f64)>,
}

impl Meter {
    fn new() -> Self {
        let now = Instant::now();
        Meter {
            pass: None,
            start: now,
            last: now,
            t0: now,
            cpu0: cpu_s(),
            done: Vec::new(),
        }
    }
    fn close(&mut self) {
        if let Some(p) = self.pass {
            let cpu = cpu_s();
            self.done
                .push((p, self.start.elapsed().as_secs_f64(), cpu - self.cpu0));
            self.cpu0 = cpu;
        }
    }
    fn tick(&mut self, p: Progress) {
        if self.pass != Some(p.pass) {
            self.close();
            self.pass = Some(p.pass);
            self.start = Instant::now();
        }
        let now = Instant::now();
        if p.done > 0 && (now.duration_since(self.last).as_secs_f64() >= 5.0 || p.done == p.total) {
            self.last = now;
            let el = self.start.elapsed().as_secs_f64();
            let unit = if p.pass == Pass::Temporal {
                "pixels"
            } else {
                "frames"
            };
            let eta = el / p.done as f64 * (p.total - p.done) as f64;
            println!(
                "[{:7.1} s] {:?}: {}/{} {unit} ({:.1}/s), pass ETA {:.0} s, RSS peak {:.0} MB",
                self.t0.elapsed().as_secs_f64(),
                p.pass,
                p.done,
                p.total,
                p.done as f64 / el,
                eta,
                peak_rss_mb()
            );
        }
    }
}

fn main() -> Result<()> {
    let a = args();
    let (size, n) = (a.size, a.frames);
    let gp = GeneratorParams {
        width: size,
        height: size,
        frames: n,
        strokes: (n / 12).max(1),
        stroke_radius: size as f32 / 24.0,
        ..Default::default()
    };
    let g = Generator::new(gp)?;
    let frame_bytes = size * size * 3;
    let t_start = Instant::now();
    let mut input = match &a.input {
        Some(path) => {
            let ok = std::fs::metadata(path).is_ok_and(|m| m.len() == (frame_bytes * n) as u64);
            if !ok {
                let t0 = Instant::now();
                let mut w = BufWriter::new(File::create(path).expect("create input"));
                for t in 0..n {
                    let f = g.frame(t)?.0;
                    let bytes: Vec<u8> =
                        f.data.iter().map(|&v| (v * 255.0).round() as u8).collect();
                    for (b, v) in bytes.iter().zip(&f.data) {
                        assert_eq!(*b as f32 / 255.0, *v, "8-bit round trip");
                    }
                    w.write_all(&bytes).expect("write input");
                    if t % 500 == 499 {
                        println!(
                            "generated {}/{n} frames ({:.1} s)",
                            t + 1,
                            t0.elapsed().as_secs_f64()
                        );
                    }
                }
                w.flush().expect("flush input");
                println!("generated input in {:.1} s", t0.elapsed().as_secs_f64());
            }
            Some(File::open(path).expect("open input"))
        }
        None => None,
    };
    if a.generate_only {
        return Ok(());
    }
    let mut opts = StreamOptions {
        chunk_frames: a.chunk,
        ..Default::default()
    };
    if let Some(s) = &a.scratch {
        opts.scratch = s.clone();
    }
    let params = CleanParams {
        tile_pixels: pipeline::TilePixels(a.tile),
        ..Default::default()
    };
    println!(
        "bench_video: {size}x{size}, {n} frames, {} strokes, rayon threads {}, chunk {} frames, tile {} px, input {}",
        gp.strokes,
        rayon::current_num_threads(),
        a.chunk,
        a.tile,
        a.input.as_ref().map_or("generated on the fly".into(), |p| p.display().to_string())
    );
    let method = ly::Method::ClosestPaint(ly::ClosestPaintParams {
        change_threshold: 0.01,
        ..Default::default()
    });
    let mut dec = ly::Decomposer::new(method, size, size).expect("decomposer");
    let mut before: Option<ly::Raster> = None;
    let (mut decompose_s, mut checksum) = (0.0f64, 0xcbf2_9ce4_8422_2325u64);
    let mut meter = Meter::new();
    let mut buf = vec![0u8; frame_bytes];
    let mut pending = std::collections::VecDeque::new();
    let cpu_start = cpu_s();
    let summary = clean_streaming(
        n,
        |t| match input.as_mut() {
            Some(f) => {
                f.seek(SeekFrom::Start((t * frame_bytes) as u64))
                    .and_then(|_| f.read_exact(&mut buf))
                    .map_err(|e| TimelapseError::Io {
                        path: "input".into(),
                        message: e.to_string(),
                    })?;
                new_frame(size, size, buf.iter().map(|&b| b as f32 / 255.0).collect())
            }
            None => {
                // generate a batch of frames in parallel (frames are independent)
                if pending.is_empty() {
                    let end = (t + GEN_BATCH).min(n);
                    let batch: Vec<Raster> = (t..end)
                        .into_par_iter()
                        .map(|i| g.frame(i).map(|x| x.0))
                        .collect::<Result<_>>()?;
                    pending.extend(batch);
                }
                Ok(pending.pop_front().expect("generated frame"))
            }
        },
        &params,
        &opts,
        |t, cleaned, albedo| {
            for v in &albedo.data {
                checksum = (checksum ^ v.to_bits() as u64).wrapping_mul(0x100_0000_01b3);
            }
            if a.decompose {
                let t0 = Instant::now();
                // L0 may undershoot [0, 1] by a little; the decomposition needs [0, 1] (the
                // graph's 16-bit stage storage clamps the same way)
                let data = cleaned.data.iter().map(|v| v.clamp(0.0, 1.0)).collect();
                let after = ly::raster_from_vec("cleaned", size, size, 3, data).expect("frame");
                if let Some(b) = &before {
                    dec.push(b, &after, t - 1).expect("decompose");
                }
                before = Some(after);
                decompose_s += t0.elapsed().as_secs_f64();
            }
            Ok(())
        },
        |p| meter.tick(p),
    )?;
    meter.close();
    let total = t_start.elapsed().as_secs_f64();
    let cpu_total = cpu_s() - cpu_start;
    println!("--- per pass: wall s, CPU (user+sys) s");
    for (p, wall, cpu) in &meter.done {
        println!("{:<20} {wall:8.1} {cpu:8.1}", format!("{p:?}"));
    }
    let masked: usize = summary.masks.iter().map(|m| m.count()).sum();
    println!(
        "keyframes {}, masked pixels per gap {:.1} %, repaired samples {}, rho {:.4}",
        summary.keyframes.len(),
        100.0 * masked as f64 / (summary.masks.len().max(1) * size * size) as f64,
        summary.repaired_samples,
        summary.reflectance
    );
    if a.decompose {
        let d = dec.finish();
        println!(
            "decomposition: {} layers, {:.1} s in the sink ({:.1} pairs/s), store {:.1} MB (dense {:.1} MB)",
            d.stack.len(),
            decompose_s,
            (n - 1) as f64 / decompose_s,
            d.stack.stored_bytes() as f64 / 1e6,
            d.stack.dense_bytes() as f64 / 1e6
        );
    }
    println!(
        "total wall {total:.1} s, CPU {cpu_total:.1} s, peak RSS {:.0} MB, albedo checksum {checksum:016x}",
        peak_rss_mb()
    );
    Ok(())
}
