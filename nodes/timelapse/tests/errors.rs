//! Bad input gives errors that name the frame or parameter.
#![allow(clippy::needless_range_loop)]

use inkgraph_timelapse::*;

#[test]
fn mismatched_frame_sizes_name_the_frame() {
    let a = Raster::filled(8, 8, &[0.5; 3]);
    let b = Raster::filled(8, 9, &[0.5; 3]);
    let err = clean_video(&[a.clone(), a.clone(), b], &CleanParams::default()).unwrap_err();
    assert!(
        matches!(
            err,
            TimelapseError::SizeMismatch {
                frame: 2,
                height: 9,
                ..
            }
        ),
        "{err}"
    );
    let mut det = KeyframeDetector::new(KeyframeParams::default()).unwrap();
    det.push(&a).unwrap();
    let err = det.push(&Raster::filled(9, 8, &[0.5; 3])).unwrap_err();
    assert!(
        matches!(err, TimelapseError::SizeMismatch { frame: 1, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("frame 1"));
}

#[test]
fn a_frame_that_is_not_rgb_names_the_frame() {
    let rgb = Raster::filled(6, 4, &[0.5; 3]);
    let grey = Raster::filled(6, 4, &[0.5]);
    let err = clean_video(&[rgb.clone(), rgb, grey], &CleanParams::default()).unwrap_err();
    assert_eq!(
        err,
        TimelapseError::Channels {
            frame: 2,
            channels: 1
        }
    );
    assert!(err.to_string().starts_with("frame 2:"), "{err}");
}

#[test]
fn empty_inputs_are_errors() {
    assert!(matches!(
        clean_video(&[], &CleanParams::default()),
        Err(TimelapseError::Empty { .. })
    ));
    assert!(matches!(
        new_frame(0, 4, vec![]),
        Err(TimelapseError::Empty { .. })
    ));
    assert!(matches!(
        new_frame(2, 2, vec![0.0; 11]),
        Err(TimelapseError::BadBuffer {
            len: 11,
            expected: 12,
            ..
        })
    ));
    assert!(matches!(
        L0Factors::new(0, &L0Params::default()),
        Err(TimelapseError::Empty { .. })
    ));
}

#[test]
fn out_of_range_params_name_the_param() {
    let bad = KeyframeParams {
        lab_threshold: f32::NAN,
        ..Default::default()
    };
    let err = KeyframeDetector::new(bad).unwrap_err();
    assert!(
        matches!(
            err,
            TimelapseError::ParamOutOfRange {
                param: "lab_threshold",
                ..
            }
        ),
        "{err}"
    );
    let err = OcclusionParams {
        std_threshold: -1.0,
        ..Default::default()
    }
    .validate()
    .unwrap_err();
    assert!(err.to_string().contains("std_threshold"));
    let err = OcclusionParams {
        std_window: 6,
        ..Default::default()
    }
    .validate()
    .unwrap_err();
    assert!(err.to_string().contains("std_window"));
    let err = L0Params {
        kappa: 1.0,
        ..Default::default()
    }
    .validate()
    .unwrap_err();
    assert!(err.to_string().contains("kappa"));
    let a = Raster::filled(4, 4, &[0.5; 3]);
    let err = keyframe_difference_mask(&a, &a, 1e9).unwrap_err();
    assert!(err.to_string().contains("mask_lab_threshold"));
    let err = Generator::new(GeneratorParams {
        frames: 10,
        ..Default::default()
    })
    .unwrap_err();
    assert!(err.to_string().contains("frames"));
}

#[test]
fn nan_pixel_is_reported_with_frame_and_pixel() {
    let a = Raster::filled(4, 4, &[0.5; 3]);
    let mut b = a.clone();
    b.data[3 * 5 + 1] = f32::NAN;
    let mut cc = AdjacentColorCorrector::new();
    cc.push(&a).unwrap();
    assert_eq!(
        cc.push(&b).unwrap_err(),
        TimelapseError::NonFinite { frame: 1, pixel: 5 }
    );
}

#[test]
fn video_without_still_frames_has_no_keyframes() {
    // a dark square moves 4 px per frame over a fixed texture: no frame is still
    let frames: Vec<Raster> = (0..8)
        .map(|i| {
            let mut f = new_frame(
                48,
                24,
                (0..48 * 24 * 3)
                    .map(|k| 0.3 + ((((k / 3) * 2654435761usize) >> 9) % 997) as f32 / 997.0 * 0.6)
                    .collect(),
            )
            .unwrap();
            for y in 4..16 {
                for x in 4 * i..4 * i + 12 {
                    f.data[3 * (y * 48 + x)..3 * (y * 48 + x) + 3]
                        .copy_from_slice(&[0.02, 0.05, 0.1]);
                }
            }
            f
        })
        .collect();
    let Err(err) = clean_video(&frames, &CleanParams::default()) else {
        panic!("expected NoKeyframes")
    };
    assert!(
        matches!(
            err,
            TimelapseError::NoKeyframes {
                frames: 8,
                repeats: 4,
                ..
            }
        ),
        "{err}"
    );
    // The error states the measured noise and the thresholds, and what to change.
    let msg = err.to_string();
    assert!(msg.contains("measured noise σ = "), "{msg}");
    assert!(
        msg.contains("fewer than 50 pixels differ by more than 10.0 Lab8"),
        "{msg}"
    );
    assert!(msg.contains("raise `differing_pixels`"), "{msg}");
}

#[test]
fn tile_gather_reports_nan_of_a_gathered_pixel_only() {
    let mut frames: Vec<Raster> = (0..5).map(|_| Raster::filled(6, 4, &[0.5; 3])).collect();
    frames[3].data[3 * 7 + 2] = f32::NAN;
    // a tile without pixel 7 is fine (only gathered samples are checked)
    assert!(TimeTile::gather(&frames, &[0, 1, 2, 20]).is_ok());
    assert_eq!(
        TimeTile::gather(&frames, &[0, 7]).unwrap_err(),
        TimelapseError::NonFinite { frame: 3, pixel: 7 }
    );
    let mut short = frames.clone();
    short[2].data.pop();
    assert!(matches!(
        TimeTile::gather(&short, &[0]).unwrap_err(),
        TimelapseError::BadBuffer { frame: 2, .. }
    ));
}

#[test]
fn tile_gather_scatter_round_trip() {
    let frames: Vec<Raster> = (0..7)
        .map(|t| {
            new_frame(
                13,
                11,
                (0..13 * 11 * 3)
                    .map(|i| ((i * 31 + t * 17) % 101) as f32 / 101.0)
                    .collect(),
            )
            .unwrap()
        })
        .collect();
    let ids: Vec<usize> = (0..143).rev().step_by(2).collect();
    let tile = TimeTile::gather(&frames, &ids).unwrap();
    for (k, &p) in ids.iter().enumerate() {
        for t in 0..7 {
            assert_eq!(
                &tile.data[(k * 7 + t) * 3..(k * 7 + t) * 3 + 3],
                &frames[t].data[3 * p..3 * p + 3]
            );
        }
    }
    let mut out: Vec<Raster> = (0..7).map(|_| Raster::filled(13, 11, &[0.0; 3])).collect();
    tile.scatter(&mut out).unwrap();
    for t in 0..7 {
        for &p in &ids {
            assert_eq!(out[t].px::<3>(p), frames[t].px::<3>(p));
        }
    }
}
