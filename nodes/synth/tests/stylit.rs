mod common;
use common::*;
use inkgraph_synth::*;

fn small_params() -> StylitParams {
    StylitParams {
        output_nnf: true,
        output_error: true,
        ..Default::default()
    }
}

#[test]
fn identity_reproduces_style() {
    let (w, h) = (64, 64);
    let style = smooth_texture(w, h, 1);
    let g = position_guide(w, h);
    // A positional guide with FaceStyle's Gpos weight (10).
    let guides = vec![GuidePair {
        source: g.clone(),
        target: g,
        weight: 10.0,
    }];
    for mode in [UniformityMode::Occupancy, UniformityMode::Retrieval] {
        let p = StylitParams {
            uniformity: mode,
            ..small_params()
        };
        let out = stylit(std::slice::from_ref(&style), &guides, &p).unwrap();
        let q = psnr(&out.image, &style).unwrap();
        assert!(q >= 35.0, "{mode:?}: PSNR {q:.2} dB < 35");
    }
}

/// Source: label 1 on the left half, label 6 on the right; target: a disk of label 6 (half the
/// area, so uniform usage never forces patches across regions) in label 1. Guide weight 2 as
/// ToonSynth's G_seg.
fn two_region() -> (Vec<Raster>, Vec<GuidePair>, Vec<u32>, Vec<u32>, usize) {
    let (w, h) = (64, 64);
    // Labels 1 and 6: palette colours (128,0,0) and (0,128,128).
    let src_lab: Vec<u32> = (0..w * h)
        .map(|i| if i % w >= w / 2 { 6 } else { 1 })
        .collect();
    let tgt_lab: Vec<u32> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32 - 32.0, (i / w) as f32 - 32.0);
            if x * x + y * y < 25.5 * 25.5 {
                6
            } else {
                1
            }
        })
        .collect();
    let n = noise(w, h, 3, 7);
    let style = Raster::from_fn(w, h, 3, |x, y, px| {
        let q = n.pixel(x, y);
        if x >= w / 2 {
            px.copy_from_slice(&[0.1 * q[0], 0.2 * q[1], 0.6 + 0.4 * q[2]]);
        } else {
            px.copy_from_slice(&[0.6 + 0.4 * q[0], 0.3 * q[1], 0.1 * q[2]]);
        }
    });
    let guides = vec![GuidePair {
        source: label_color_guide(&src_lab, w, h).unwrap(),
        target: label_color_guide(&tgt_lab, w, h).unwrap(),
        weight: 2.0,
    }];
    (vec![style], guides, src_lab, tgt_lab, w)
}

#[test]
fn guide_dominance_on_segmentation() {
    let (style, guides, src_lab, tgt_lab, w) = two_region();
    for mode in [UniformityMode::Occupancy, UniformityMode::Retrieval] {
        let p = StylitParams {
            uniformity: mode,
            ..small_params()
        };
        let out = stylit(&style, &guides, &p).unwrap();
        let nnf = out.nnf.unwrap();
        let ok = nnf
            .data
            .iter()
            .zip(&tgt_lab)
            .filter(|(s, &l)| src_lab[s[1] as usize * w + s[0] as usize] == l)
            .count();
        let frac = ok as f64 / tgt_lab.len() as f64;
        assert!(
            frac >= 0.99,
            "{mode:?}: only {:.4} of pixels match their region",
            frac
        );
    }
}

#[test]
fn uniformity_spreads_patch_usage() {
    let (w, h) = (64, 64);
    let src = Raster::from_fn(w, h, 1, |x, _, px| px[0] = x as f32 / w as f32);
    let tgt = Raster::from_fn(w, h, 1, |_, _, px| px[0] = 0.5);
    let style = vec![noise(w, h, 3, 3)];
    let guides = vec![GuidePair {
        source: src,
        target: tgt,
        weight: 1.0,
    }];
    // Matching by the guide alone: without uniformity every target patch wants the middle column.
    let run = |mode: UniformityMode, lambda: f32| {
        let p = StylitParams {
            uniformity: mode,
            uniformity_weight: lambda,
            style_weight: 0.0,
            ..small_params()
        };
        stylit(&style, &guides, &p).unwrap().stats.max_reuse
    };
    let off = run(UniformityMode::Occupancy, 0.0);
    let occ = run(UniformityMode::Occupancy, 3500.0);
    let ret = run(UniformityMode::Retrieval, 0.0);
    assert!(
        off >= 5 * occ,
        "occupancy: max reuse {occ} vs {off} without uniformity"
    );
    assert!(
        off >= 5 * ret,
        "retrieval: max reuse {ret} vs {off} without uniformity"
    );
}

#[test]
fn deterministic_across_thread_counts() {
    let (style, mut guides, _, _, w) = two_region();
    guides.push(GuidePair {
        source: position_guide(w, w),
        target: position_guide(w, w),
        weight: 1.0,
    });
    for mode in [UniformityMode::Occupancy, UniformityMode::Retrieval] {
        let p = StylitParams {
            uniformity: mode,
            seed: 42,
            extra_pass_3x3: true,
            ..small_params()
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| stylit(&style, &guides, &p).unwrap())
        };
        let a = run(1);
        let b = run(2);
        let bits = |o: &StylitOutput| o.image.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(&a),
            bits(&b),
            "{mode:?}: image differs between 1 and 2 threads"
        );
        assert_eq!(a.nnf, b.nnf, "{mode:?}: nnf differs");
        assert_eq!(a.error, b.error, "{mode:?}: error map differs");
        // A different seed gives a different field (the seed is actually used).
        let c = stylit(
            &style,
            &guides,
            &StylitParams {
                seed: 43,
                ..p.clone()
            },
        )
        .unwrap();
        assert_ne!(a.nnf, c.nnf, "{mode:?}: seed has no effect");
    }
}

#[test]
fn target_may_differ_in_size_from_source() {
    let style = smooth_texture(40, 30, 5);
    let guides = vec![GuidePair {
        source: position_guide(40, 30),
        target: position_guide(70, 50),
        weight: 1.0,
    }];
    let out = stylit(&[style], &guides, &small_params()).unwrap();
    assert_eq!(
        (out.image.width, out.image.height, out.image.channels),
        (70, 50, 3)
    );
    let e = out.error.unwrap();
    assert_eq!(e.data.len(), 70 * 50);
}

#[test]
fn multiple_style_images_and_channels_are_concatenated() {
    let style = smooth_texture(32, 32, 9);
    let alpha = Raster::from_fn(32, 32, 1, |x, _, p| p[0] = if x < 16 { 1.0 } else { 0.0 });
    let g = position_guide(32, 32);
    let guides = vec![GuidePair {
        source: g.clone(),
        target: g,
        weight: 10.0,
    }];
    let out = stylit(&[style.clone(), alpha.clone()], &guides, &small_params()).unwrap();
    assert_eq!(out.image.channels, 4);
    let a_out = out.image.select_channels(&[3]);
    assert!(psnr(&a_out, &alpha).unwrap() > 25.0);
}

fn err_of(style: &[Raster], guides: &[GuidePair], p: &StylitParams) -> String {
    stylit(style, guides, p).unwrap_err().to_string()
}

#[test]
fn bad_inputs_give_clear_errors() {
    let style = vec![smooth_texture(32, 32, 1)];
    let g = position_guide(32, 32);
    let pair = |s: Raster, t: Raster| GuidePair {
        source: s,
        target: t,
        weight: 1.0,
    };
    let p = StylitParams::default();
    // A second guide pair whose source/target sizes disagree with the first.
    let e = err_of(
        &style,
        &[
            pair(g.clone(), g.clone()),
            pair(position_guide(30, 32), g.clone()),
        ],
        &p,
    );
    assert!(e.contains("guides[1].source"), "{e}");
    let e = err_of(
        &style,
        &[
            pair(g.clone(), g.clone()),
            pair(g.clone(), position_guide(32, 20)),
        ],
        &p,
    );
    assert!(
        e.contains("guides[1].target") && e.contains("output size"),
        "{e}"
    );
    // Source and target guide of one pair with different channel counts.
    let e = err_of(&style, &[pair(g.clone(), Raster::new(32, 32, 3))], &p);
    assert!(
        e.contains("guides[0].source") && e.contains("guides[0].target"),
        "{e}"
    );
    // Style and source guide of different sizes.
    let e = err_of(&style, &[pair(position_guide(31, 32), g.clone())], &p);
    assert!(
        e.contains("style[0]") && e.contains("guides[0].source"),
        "{e}"
    );
    // Patch sizes: even, too small, too large.
    for ps in [4usize, 1, 33, 35] {
        let e = err_of(
            &style,
            &[pair(g.clone(), g.clone())],
            &StylitParams {
                patch_size: ps,
                ..p.clone()
            },
        );
        assert!(e.contains("patch_size"), "{ps}: {e}");
    }
    let tiny = position_guide(4, 4);
    let e = err_of(
        &style,
        &[pair(g.clone(), tiny)],
        &StylitParams {
            patch_size: 5,
            ..p.clone()
        },
    );
    assert!(e.contains("patch_size") && e.contains("target"), "{e}");
    // Empty images.
    let e = err_of(&[Raster::new(0, 0, 3)], &[pair(g.clone(), g.clone())], &p);
    assert!(e.contains("style[0]"), "{e}");
    let e = err_of(&style, &[pair(g.clone(), Raster::new(0, 5, 2))], &p);
    assert!(e.contains("guides[0].target"), "{e}");
    // Missing lists, NaN weight and params.
    assert!(err_of(&[], &[pair(g.clone(), g.clone())], &p).contains("style"));
    assert!(err_of(&style, &[], &p).contains("guides"));
    let mut bad = pair(g.clone(), g.clone());
    bad.weight = f32::NAN;
    assert!(err_of(&style, &[bad], &p).contains("guides[0].weight"));
    let e = err_of(
        &style,
        &[pair(g.clone(), g.clone())],
        &StylitParams {
            uniformity_weight: f32::NAN,
            ..p.clone()
        },
    );
    assert!(e.contains("uniformity_weight"), "{e}");
    let e = err_of(
        &style,
        &[pair(g.clone(), g.clone())],
        &StylitParams {
            pyramid_levels: Some(9),
            ..p.clone()
        },
    );
    assert!(e.contains("pyramid_levels"), "{e}");
    let mut nan_img = g.clone();
    nan_img.data[3] = f32::NAN;
    let e = err_of(&style, &[pair(g.clone(), nan_img)], &p);
    assert!(e.contains("guides[0].target"), "{e}");
}

#[test]
fn sequence_blur_controls_flicker() {
    let (w, h) = (48, 48);
    let style = vec![smooth_texture(w, h, 2)];
    let base = position_guide(w, h);
    // Appearance guide: smooth shading; each target frame adds fresh high-frequency noise
    // (the frame-to-frame change that causes flicker).
    let shade = |x: usize, y: usize| 0.5 + 0.4 * ((x as f32 * 0.15).sin() * (y as f32 * 0.1).cos());
    let src_app = Raster::from_fn(w, h, 1, |x, y, p| p[0] = shade(x, y));
    let frames: Vec<Vec<Raster>> = (0..3)
        .map(|f| {
            let n = noise(w, h, 1, 100 + f);
            let app = Raster::from_fn(w, h, 1, |x, y, p| {
                p[0] = shade(x, y) + 0.3 * (n.pixel(x, y)[0] - 0.5)
            });
            vec![base.clone(), app]
        })
        .collect();
    let flicker = |blur: f32| {
        let sp = SequenceParams {
            appearance_guide: Some(1),
            appearance_blur: blur,
            ..Default::default()
        };
        let outs = stylit_sequence(
            &style,
            &[base.clone(), src_app.clone()],
            &[1.0, 2.0],
            &frames,
            &sp,
        )
        .unwrap();
        assert_eq!(outs.len(), 3);
        outs.windows(2)
            .map(|o| {
                o[0].image
                    .data
                    .iter()
                    .zip(&o[1].image.data)
                    .map(|(a, b)| (a - b).abs() as f64)
                    .sum::<f64>()
            })
            .sum::<f64>()
    };
    let sharp = flicker(0.0);
    let blurred = flicker(3.0);
    assert!(
        blurred < sharp,
        "blur 3 flicker {blurred} not below blur 0 flicker {sharp}"
    );
    // Errors name the frame.
    let mut bad = frames.clone();
    bad[1].pop();
    let e = stylit_sequence(
        &style,
        &[base.clone(), src_app.clone()],
        &[1.0, 2.0],
        &bad,
        &SequenceParams::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("frame 1"), "{e}");
}

#[test]
fn texbynum_patch_energy_per_mode() {
    let Some(dir) = shared_data("texbynum_patch_energy_per_mode", "stylit/texbynum") else {
        return;
    };
    let load = |n: &str| {
        let i = Raster::from_dynamic(&::image::open(dir.join(n)).unwrap());
        i.select_channels(&[0, 1, 2])
    };
    let style = vec![load("source_photo.png")];
    let guides = vec![GuidePair {
        source: load("source_segment.png"),
        target: load("target_segment.png"),
        weight: 1.0,
    }];
    let (mut reuse, mut mean) = (Vec::new(), Vec::new());
    for (name, mode, lambda) in [
        ("off", UniformityMode::Occupancy, 0.0),
        ("occupancy", UniformityMode::Occupancy, 1000.0),
        ("retrieval", UniformityMode::Retrieval, 1000.0),
    ] {
        let p = StylitParams {
            patch_size: 3,
            uniformity_weight: lambda,
            uniformity: mode,
            ..Default::default()
        };
        let o = stylit(&style, &guides, &p).unwrap();
        eprintln!(
            "texbynum {name}: patch energy {:.4e}, mean {:.1}, max reuse {}, coverage {:.3}",
            o.stats.patch_energy,
            o.stats.mean_patch_error,
            o.stats.max_reuse,
            o.stats.source_coverage
        );
        reuse.push(o.stats.max_reuse);
        mean.push(o.stats.mean_patch_error);
    }
    assert!(reuse[1] < reuse[0] && reuse[2] < reuse[0], "{reuse:?}");
    // Regression bounds from the f32 implementation before the u16 buffers (commit 471c536):
    // mean patch error 885.0 (occupancy) and 1694.5 (retrieval), max reuse 12 in both.
    assert!(mean[1] <= 885.0 && mean[2] <= 1694.5, "{mean:?}");
    assert!(reuse[1] <= 12 && reuse[2] <= 12, "{reuse:?}");
}

#[test]
fn shared_data_skips_only_when_unset() {
    assert_eq!(resolve_shared(None, "stylit/texbynum"), Ok(None));
    let d = std::env::temp_dir().join(format!("inkgraph-shared-{}", std::process::id()));
    std::fs::create_dir_all(d.join("stylit/texbynum")).unwrap();
    assert_eq!(
        resolve_shared(Some(d.clone().into()), "stylit/texbynum"),
        Ok(Some(d.join("stylit/texbynum")))
    );
    let e = resolve_shared(Some(d.clone().into()), "stylit/facestyle").unwrap_err();
    assert!(
        e.contains("INKGRAPH_SHARED_DATA") && e.contains("facestyle"),
        "{e}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn progress_is_weighted_by_pixels_and_reaches_the_total() {
    let style = vec![smooth_texture(48, 40, 4)];
    let g = position_guide(48, 40);
    let guides = vec![GuidePair {
        source: g.clone(),
        target: position_guide(64, 48),
        weight: 1.0,
    }];
    for (mode, plateau) in [
        (UniformityMode::Occupancy, 0.0),
        (UniformityMode::Retrieval, 0.0),
        (UniformityMode::Occupancy, 0.5),
    ] {
        let p = StylitParams {
            uniformity: mode,
            plateau,
            ..Default::default()
        };
        let seen = std::sync::Mutex::new(Vec::new());
        let out = stylit_with_progress(&style, &guides, &p, &|d, t| {
            seen.lock().unwrap().push((d, t))
        })
        .unwrap();
        let seen = seen.into_inner().unwrap();
        let total = seen[0].1;
        // Every level's pixels times the EM iterations (64×48, 32×24, …).
        let nl = out.stats.levels;
        assert!(nl >= 2);
        let px: u64 = (0..nl).map(|l| (64u64 >> l) * (48u64 >> l)).sum();
        assert_eq!(total, px * 6, "{mode:?}");
        assert!(seen.iter().all(|&(_, t)| t == total));
        assert!(seen.windows(2).all(|w| w[1].0 > w[0].0), "{seen:?}");
        assert_eq!(seen.last().unwrap().0, total);
        let iters: usize = out.stats.em_iterations.iter().sum();
        if plateau == 0.0 {
            assert_eq!(seen.len(), 6 * nl);
            assert_eq!(out.stats.em_iterations, vec![6; nl]);
        } else {
            // A plateau of 50 % stops every level after its second iteration.
            assert!(iters < 6 * nl, "{:?}", out.stats.em_iterations);
        }
        if mode == UniformityMode::Retrieval {
            assert!(out.stats.retrieval_rounds.iter().all(|&r| r >= 6));
        }
    }
}
