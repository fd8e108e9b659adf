//! The streamed pipeline (`clean_streaming`) gives the bits of the in-memory
//! `clean_video`, at 1 and 2 threads, with chunks and tiles that do not divide the video.

use inkgraph_timelapse::stream::BlockFile;
use inkgraph_timelapse::*;

fn scratch(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!(
        "inkgraph-stream-test-{}-{name}",
        std::process::id()
    ))
}

fn generated(width: usize, height: usize, frames: usize, strokes: usize) -> Vec<Raster> {
    let g = Generator::new(GeneratorParams {
        width,
        height,
        frames,
        strokes,
        stroke_radius: width as f32 / 12.0,
        ..Default::default()
    })
    .unwrap();
    (0..frames).map(|t| g.frame(t).unwrap().0).collect()
}

struct Streamed {
    cleaned: Vec<Raster>,
    albedo: Vec<Raster>,
    summary: StreamSummary,
    passes: Vec<Pass>,
}

fn stream(frames: &[Raster], params: &CleanParams, chunk_frames: usize, name: &str) -> Streamed {
    let opts = StreamOptions {
        scratch: scratch(name),
        chunk_frames,
    };
    let (mut cleaned, mut albedo, mut passes) = (Vec::new(), Vec::new(), Vec::new());
    let mut pulled = 0;
    let summary = clean_streaming(
        frames.len(),
        |t| {
            assert_eq!(t, pulled, "source frames are pulled in order, once each");
            pulled += 1;
            Ok(frames[t].clone())
        },
        params,
        &opts,
        |t, c, a| {
            assert_eq!(t, cleaned.len());
            cleaned.push(c.clone());
            albedo.push(a.clone());
            Ok(())
        },
        |p| {
            if passes.last() != Some(&p.pass) {
                assert_eq!(p.done, 0, "{:?} starts with done = 0", p.pass);
                passes.push(p.pass);
            }
        },
    )
    .unwrap();
    assert!(!opts.scratch.exists(), "scratch file is removed");
    Streamed {
        cleaned,
        albedo,
        summary,
        passes,
    }
}

fn bits(frames: &[Raster]) -> Vec<u32> {
    frames
        .iter()
        .flat_map(|f| f.data.iter().map(|v| v.to_bits()))
        .collect()
}

#[test]
fn streaming_matches_clean_video_bitwise() {
    let frames = generated(37, 29, 97, 9);
    let params = CleanParams {
        tile_pixels: pipeline::TilePixels(250),
        ..Default::default()
    };
    let want = clean_video(&frames, &params).unwrap();
    assert!(want.keyframes.len() >= 3, "the video has several keyframes");
    assert!(want.repaired_samples > 0, "the occluder is repaired");
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let got = pool.install(|| stream(&frames, &params, 10, &format!("t{threads}")));
        assert_eq!(
            got.passes,
            [
                Pass::ColourKeyframes,
                Pass::KeyframeCorrection,
                Pass::Temporal,
                Pass::Albedo
            ]
        );
        assert_eq!(got.cleaned.len(), frames.len());
        assert!(
            bits(&got.cleaned) == bits(&want.cleaned),
            "cleaned frames differ at {threads} threads"
        );
        assert!(
            bits(&got.albedo) == bits(&want.albedo),
            "albedo differs at {threads} threads"
        );
        assert_eq!(got.summary.keyframes, want.keyframes);
        assert_eq!(got.summary.masks, want.masks);
        assert_eq!(got.summary.repaired_samples, want.repaired_samples);
        assert_eq!(
            got.summary.reflectance.to_bits(),
            want.reflectance.to_bits()
        );
    }
}

#[test]
fn streaming_names_the_bad_frame() {
    let mut frames = generated(16, 16, 40, 3);
    frames[17].data[5] = f32::NAN;
    let opts = StreamOptions {
        scratch: scratch("nan"),
        chunk_frames: 8,
    };
    let err = clean_streaming(
        frames.len(),
        |t| Ok(frames[t].clone()),
        &CleanParams::default(),
        &opts,
        |_, _, _| Ok(()),
        |_| {},
    )
    .unwrap_err();
    assert_eq!(
        err,
        TimelapseError::NonFinite {
            frame: 17,
            pixel: 1
        }
    );
    assert!(!opts.scratch.exists());
    frames[17] = Raster::filled(16, 15, &[0.5; 3]);
    let err = clean_streaming(
        frames.len(),
        |t| Ok(frames[t].clone()),
        &CleanParams::default(),
        &opts,
        |_, _, _| Ok(()),
        |_| {},
    )
    .unwrap_err();
    assert!(
        matches!(err, TimelapseError::SizeMismatch { frame: 17, .. }),
        "{err}"
    );
}

/// Chunk and series access of the block file round-trip exactly, for a last chunk
/// shorter than the others and pixel ranges that straddle nothing in particular.
#[test]
fn block_file_round_trips() {
    let (w, h, n) = (5, 3, 11);
    let path = scratch("blocks");
    let file = BlockFile::create(&path, w, h, n, 4).unwrap();
    let value = |t: usize, p: usize, c: usize| (t * 1000 + p * 10 + c) as f32 + 0.25;
    assert_eq!(file.chunks(), 3);
    for c in 0..file.chunks() {
        let frames: Vec<Raster> = file
            .chunk_range(c)
            .map(|t| {
                let data = (0..w * h * 3).map(|i| value(t, i / 3, i % 3)).collect();
                new_frame(w, h, data).unwrap()
            })
            .collect();
        file.write_chunk(c, &frames).unwrap();
    }
    let s = file.read_series(4..9).unwrap();
    for k in 0..5 {
        for t in 0..n {
            for c in 0..3 {
                assert_eq!(s[(k * n + t) * 3 + c], value(t, 4 + k, c));
            }
        }
    }
    let doubled: Vec<f32> = s.iter().map(|v| v * 2.0).collect();
    file.write_series(4..9, &doubled).unwrap();
    let back = file.read_chunk(2).unwrap();
    assert_eq!(back.len(), 3);
    for (i, f) in back.iter().enumerate() {
        let t = 8 + i;
        for p in 0..w * h {
            let k = if (4..9).contains(&p) { 2.0 } else { 1.0 };
            assert_eq!(f.px::<3>(p), [0, 1, 2].map(|c| k * value(t, p, c)));
        }
    }
    assert!(file.read_series(9..16).is_err());
    assert!(file.write_series(0..2, &doubled).is_err());
    file.remove().unwrap();
    assert!(!path.exists());
}
