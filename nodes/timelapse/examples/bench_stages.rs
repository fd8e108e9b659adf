//! Throughput of each cleaning stage in frames/s at 500×500 (default) on a generated
//! occluded time-lapse, to estimate the 5000-frame pipeline.
//!
//! `cargo run --release -p inkgraph-timelapse --example bench_stages [-- SIZE FRAMES [STROKES HOLD_EVERY]]`

use inkgraph_timelapse::*;
use std::time::Instant;

fn main() -> Result<()> {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse().expect("integer argument"))
        .collect();
    let (size, frames) = (
        a.first().copied().unwrap_or(500),
        a.get(1).copied().unwrap_or(60),
    );
    let g = Generator::new(GeneratorParams {
        width: size,
        height: size,
        frames,
        // default: the density of bench_video's 5000-frame workload (a stroke per 12
        // frames, a hold every 3 strokes); `4 2` gives the earlier benchmark's video
        strokes: a.get(2).copied().unwrap_or((frames / 12).max(1)),
        hold_every: a.get(3).copied().unwrap_or(3),
        stroke_radius: size as f32 / 24.0,
        ..Default::default()
    })?;
    let t0 = Instant::now();
    let obs: Vec<Raster> = (0..frames)
        .map(|t| g.frame(t).map(|x| x.0))
        .collect::<Result<_>>()?;
    let rate = |name: &str, secs: f64, n: usize| {
        println!(
            "{name:<34} {:>9.2} frames/s  ({:.3} s for {n} frames)",
            n as f64 / secs,
            secs
        )
    };
    rate("generator", t0.elapsed().as_secs_f64(), frames);
    let p = CleanParams::default();
    // stage 1
    let t0 = Instant::now();
    let mut cc = AdjacentColorCorrector::new();
    let corrected: Vec<Raster> = obs.iter().map(|f| cc.push(f)).collect::<Result<_>>()?;
    rate(
        "1 adjacent colour correction",
        t0.elapsed().as_secs_f64(),
        frames,
    );
    // stage 2
    let t0 = Instant::now();
    let keys = detect_keyframes(&corrected, p.keyframe)?;
    rate("2 keyframe detection", t0.elapsed().as_secs_f64(), frames);
    let sched = KeyframeSchedule::from_keyframes(&keys, frames)?;
    // stage 3
    let t0 = Instant::now();
    let mut cc2 = KeyframeColorCorrector::new();
    let mut cur = usize::MAX;
    let mut frames2 = Vec::with_capacity(frames);
    for (t, f) in corrected.iter().enumerate() {
        let k = sched.latest_keyframe(t);
        if k != cur {
            cc2.set_keyframe(keys[k].image.clone());
            cur = k;
        }
        frames2.push(cc2.push(f)?);
    }
    rate(
        "3 keyframe colour correction",
        t0.elapsed().as_secs_f64(),
        frames,
    );
    // stage 4 masks
    let t0 = Instant::now();
    let masks = keys
        .windows(2)
        .map(|w| keyframe_difference_mask(&w[0].image, &w[1].image, p.mask_lab_threshold.0))
        .collect::<Result<Vec<_>>>()?;
    println!(
        "4 masks: {} keyframe pairs in {:.3} s",
        masks.len(),
        t0.elapsed().as_secs_f64()
    );
    let images: Vec<Raster> = keys.iter().map(|k| k.image.clone()).collect();
    let ctx = TemporalContext {
        schedule: &sched,
        keyframes: &images,
        masks: &masks,
    };
    let masked: usize = masks.iter().map(|m| m.count()).sum();
    println!(
        "   masked pixels per gap: {:.1} % of the frame",
        100.0 * masked as f64 / (masks.len().max(1) * size * size) as f64
    );
    let factors = L0Factors::new(frames, &p.l0)?;
    let (mut tg, mut t4, mut t5, mut t6, mut t7) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let npix = size * size;
    for start in (0..npix).step_by(4096) {
        let ids: Vec<usize> = (start..(start + 4096).min(npix)).collect();
        let t0 = Instant::now();
        let tile = TimeTile::gather(&frames2, &ids)?;
        tg += t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let mut tile = interpolate_tile(&tile, &ctx)?;
        t4 += t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        repair_occlusions_tile(&mut tile, &ctx, &p.occlusion)?;
        t5 += t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let mut tile = bilateral_tile(&tile, &ctx, &p.bilateral)?;
        t6 += t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        l0_smooth_tile(&mut tile, &factors)?;
        t7 += t0.elapsed().as_secs_f64();
    }
    rate("   tile gather (transpose)", tg, frames);
    rate("4 keyframe interpolation", t4, frames);
    rate("5 occlusion repair", t5, frames);
    rate("6 adaptive bilateral", t6, frames);
    rate("7 L0 smoothing (whole video)", t7, frames);
    // stage 8
    let t0 = Instant::now();
    let map = illumination_from_first_frame(&frames2[0], &p.illumination)?;
    println!(
        "8 illumination map (median 55): {:.3} s once",
        t0.elapsed().as_secs_f64()
    );
    let t0 = Instant::now();
    let mut sc = AlbedoScale::new();
    for f in &frames2 {
        sc.push(f, &map)?;
    }
    let rho = sc.reflectance(p.illumination.cap);
    for f in &frames2 {
        std::hint::black_box(albedo_from_frame(f, &map, rho)?);
    }
    rate(
        "8 albedo scale + division",
        t0.elapsed().as_secs_f64(),
        frames,
    );
    println!("rayon threads: {}", rayon::current_num_threads());
    Ok(())
}
