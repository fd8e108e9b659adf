//! Calibration of the noise-adaptive keyframe thresholds (`src/noise.rs`) on generated
//! videos: for each size, sensor noise and JPEG quality, the measured noise σ̂, quantiles
//! of the consecutive-pair Lab distances, and the oracle threshold (the smallest Lab
//! threshold leaving every truly still pair under the pixel limit) with the smallest count
//! of a pair with the hand or paint moving at that threshold.
//!
//! `cargo run --release -p inkgraph-timelapse --example keyframe_noise -- SEED [SIZE ...]`
//! (the constants were chosen on seeds 101–103; the tests use other seeds).

use inkgraph_timelapse::lab::lab8_image_from_rgb;
use inkgraph_timelapse::noise::estimate_noise;
use inkgraph_timelapse::*;

fn main() -> Result<()> {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().expect("integer"))
        .collect();
    let seed = args.first().copied().unwrap_or(101);
    let sizes: Vec<usize> = if args.len() > 1 {
        args[1..].iter().map(|&s| s as usize).collect()
    } else {
        vec![128, 256, 512]
    };
    for &size in &sizes {
        for sigma in [0.0f32, 1.0, 2.0, 3.0] {
            for q in [None, Some(95u8), Some(90), Some(85)] {
                let g = Generator::new(GeneratorParams {
                    width: size,
                    height: size,
                    frames: 120,
                    seed,
                    noise_sigma: sigma / 255.0,
                    quantization: q.map_or(Quantization::Eight, Quantization::Jpeg),
                    stroke_radius: size as f32 / 24.0,
                    ..Default::default()
                })?;
                let frames: Vec<Raster> = (0..g.frames())
                    .map(|t| g.frame(t).map(|f| f.0))
                    .collect::<Result<_>>()?;
                let mut cc = AdjacentColorCorrector::new();
                let corrected: Vec<Raster> =
                    frames.iter().map(|f| cc.push(f)).collect::<Result<_>>()?;
                let noise = estimate_noise(frames.len(), |t| Ok(frames[t].clone()))?;
                let labs: Vec<Vec<f32>> = corrected
                    .iter()
                    .map(|f| lab8_image_from_rgb(&f.data))
                    .collect();
                let truth = g.still_runs();
                let still = |t: usize| truth.iter().any(|r| t > r.0 && t <= r.1);
                // sorted distances of every consecutive pair
                let dists: Vec<Vec<f32>> = (1..labs.len())
                    .map(|t| {
                        let mut d: Vec<f32> = labs[t - 1]
                            .chunks_exact(3)
                            .zip(labs[t].chunks_exact(3))
                            .map(|(a, b)| {
                                lab::lab8_distance([a[0], a[1], a[2]], [b[0], b[1], b[2]])
                            })
                            .collect();
                        d.sort_by(f32::total_cmp);
                        d
                    })
                    .collect();
                let above = |d: &[f32], thr: f32| d.len() - d.partition_point(|&v| v <= thr);
                let quant = |q: f64| {
                    let mut v: Vec<f32> = dists[..dists.len().min(32)]
                        .iter()
                        .map(|d| d[((d.len() - 1) as f64 * q) as usize])
                        .collect();
                    v.sort_by(f32::total_cmp);
                    v[(v.len() - 1) / 2]
                };
                let limit = 50usize.max((2e-4 * (size * size) as f64).ceil() as usize);
                // oracle: the smallest threshold (0.1 steps) leaving every still pair under the limit
                let mut oracle = 0.0f32;
                while dists
                    .iter()
                    .enumerate()
                    .any(|(i, d)| still(i + 1) && above(d, oracle) >= limit)
                {
                    oracle += 0.1;
                }
                let moving_min = dists
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| !still(i + 1))
                    .map(|(_, d)| above(d, oracle))
                    .min()
                    .unwrap_or(0);
                let line = format!(
                    "{size:>4}² σ {sigma}/255 {:>6}: σ̂ {:5.2} P50 {:5.2} P90 {:5.2} P95 {:5.2} P99 {:5.2} oracle {oracle:5.1} (moving≥{moving_min}) |",
                    q.map_or("8-bit".into(), |q| format!("jpeg{q}")),
                    noise.sigma_lab8,
                    quant(0.5),
                    quant(0.9),
                    quant(0.95),
                    quant(0.99)
                );
                println!("{line}");
            }
        }
    }
    Ok(())
}
