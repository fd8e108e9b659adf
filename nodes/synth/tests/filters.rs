mod common;
use common::*;
use inkgraph_synth::*;
use proptest::prelude::*;

/// Naive joint bilateral: direct double-precision evaluation of the documented formula.
fn naive_bilateral(input: &Raster, guide: &Raster, ss: f64, si: f64) -> Raster {
    let (w, h) = (input.width, input.height);
    let r = (3.0 * ss).ceil() as isize;
    let mut out = Raster::new(w, h, input.channels);
    for y in 0..h as isize {
        for x in 0..w as isize {
            let mut acc = vec![0.0f64; input.channels];
            let mut wsum = 0.0f64;
            for qy in y - r..=y + r {
                for qx in x - r..=x + r {
                    if qx < 0 || qy < 0 || qx >= w as isize || qy >= h as isize {
                        continue;
                    }
                    let gp = guide.pixel(x as usize, y as usize);
                    let gq = guide.pixel(qx as usize, qy as usize);
                    let d2: f64 = gp
                        .iter()
                        .zip(gq)
                        .map(|(a, b)| (255.0 * (*a as f64 - *b as f64)).powi(2))
                        .sum();
                    let s2 = ((qx - x).pow(2) + (qy - y).pow(2)) as f64;
                    let wt = (-s2 / (2.0 * ss * ss)).exp() * (-d2 / (2.0 * si * si)).exp();
                    wsum += wt;
                    for (a, v) in acc.iter_mut().zip(input.pixel(qx as usize, qy as usize)) {
                        *a += wt * *v as f64;
                    }
                }
            }
            for (c, a) in acc.iter().enumerate() {
                out.pixel_mut(x as usize, y as usize)[c] = (a / wsum) as f32;
            }
        }
    }
    out
}

fn max_diff(a: &Raster, b: &Raster) -> f32 {
    a.data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]
    #[test]
    fn bilateral_matches_naive(w in 3usize..14, h in 3usize..14, c in 1usize..4, gc in 1usize..4,
                               ss in 0.5f32..3.0, si in 0.5f32..80.0, seed in 0u64..1000) {
        let input = noise(w, h, c, seed);
        let guide = noise(w, h, gc, seed + 1);
        let p = BilateralParams { sigma_space: ss, sigma_intensity: si };
        let fast = joint_bilateral(&input, &guide, &p).unwrap();
        let slow = naive_bilateral(&input, &guide, ss as f64, si as f64);
        prop_assert!(max_diff(&fast, &slow) < 2e-4, "diff {}", max_diff(&fast, &slow));
    }

    #[test]
    fn gaussian_matches_naive_2d(w in 1usize..16, h in 1usize..16, sigma in 0.3f32..3.0, seed in 0u64..1000) {
        let img = noise(w, h, 2, seed);
        let fast = gaussian_blur(&img, sigma).unwrap();
        // Naive: full 2D sum with the product kernel and clamp-to-edge.
        let r = (3.0 * sigma).ceil() as isize;
        let g = |d: isize| (-(d * d) as f64 / (2.0 * (sigma as f64).powi(2))).exp();
        let norm: f64 = (-r..=r).map(g).sum();
        for y in 0..h as isize {
            for x in 0..w as isize {
                for c in 0..2 {
                    let mut s = 0.0f64;
                    for dy in -r..=r {
                        for dx in -r..=r {
                            let v = img.pixel_clamped(x + dx, y + dy)[c] as f64;
                            s += g(dx) * g(dy) * v;
                        }
                    }
                    let s = s / (norm * norm);
                    prop_assert!((s - fast.pixel(x as usize, y as usize)[c] as f64).abs() < 1e-4);
                }
            }
        }
    }
}

#[test]
fn bilateral_respects_guide_edges() {
    // Input: noise. Guide: two flat halves. ToonSynth parameters: no mixing across the halves.
    let (w, h) = (24, 12);
    let input = Raster::from_fn(w, h, 1, |x, _, p| p[0] = if x < w / 2 { 0.2 } else { 0.8 });
    let guide = Raster::from_fn(w, h, 1, |x, _, p| p[0] = if x < w / 2 { 0.0 } else { 1.0 });
    let out = joint_bilateral(&input, &guide, &BilateralParams::default()).unwrap();
    assert!(max_diff(&out, &input) < 1e-6);
    // With a flat guide it is a plain (normalised) Gaussian: the edge gets smoothed.
    let flat = Raster::new(w, h, 1);
    let out = joint_bilateral(&input, &flat, &BilateralParams::default()).unwrap();
    assert!(out.pixel(w / 2 - 1, 5)[0] > 0.3 && out.pixel(w / 2, 5)[0] < 0.7);
}

#[test]
fn gaussian_kernel_is_normalised_and_constant_preserved() {
    for s in [0.5f32, 1.0, 2.5] {
        let k = gaussian_kernel(s);
        assert_eq!(k.len(), 2 * (3.0 * s).ceil() as usize + 1);
        assert!((k.iter().sum::<f32>() - 1.0).abs() < 1e-6);
    }
    let img = Raster::from_fn(9, 7, 3, |_, _, p| p.copy_from_slice(&[0.25, 0.5, 0.75]));
    let b = gaussian_blur(&img, 2.0).unwrap();
    assert!(max_diff(&img, &b) < 1e-6);
    assert!(gaussian_blur(&img, f32::NAN)
        .unwrap_err()
        .to_string()
        .contains("sigma"));
    assert!(gaussian_blur(&Raster::new(0, 3, 1), 1.0)
        .unwrap_err()
        .to_string()
        .contains("image"));
}

// ---------- FDoG ----------

/// Naive FDoG, written directly from Kang et al. 2007's equations in f64.
fn naive_fdog(img: &Raster, p: &FdogParams) -> (Vec<[f64; 2]>, Vec<f64>) {
    let (w, h) = (img.width as isize, img.height as isize);
    let lum = |x: isize, y: isize| img.pixel_clamped(x, y)[0] as f64;
    let mut grad = vec![[0.0f64; 2]; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let gx = lum(x + 1, y - 1) + 2.0 * lum(x + 1, y) + lum(x + 1, y + 1)
                - lum(x - 1, y - 1)
                - 2.0 * lum(x - 1, y)
                - lum(x - 1, y + 1);
            let gy = lum(x - 1, y + 1) + 2.0 * lum(x, y + 1) + lum(x + 1, y + 1)
                - lum(x - 1, y - 1)
                - 2.0 * lum(x, y - 1)
                - lum(x + 1, y - 1);
            grad[(y * w + x) as usize] = [gx, gy];
        }
    }
    let mags: Vec<f64> = grad
        .iter()
        .map(|g| (g[0] * g[0] + g[1] * g[1]).sqrt())
        .collect();
    let mmax = mags.iter().cloned().fold(0.0, f64::max);
    let ghat: Vec<f64> = mags
        .iter()
        .map(|m| if mmax > 0.0 { m / mmax } else { 0.0 })
        .collect();
    let mut t: Vec<[f64; 2]> = grad
        .iter()
        .zip(&mags)
        .map(|(g, &m)| {
            if m > 0.0 {
                [-g[1] / m, g[0] / m]
            } else {
                [0.0, 0.0]
            }
        })
        .collect();
    let mu = p.etf_radius as isize;
    for _ in 0..p.etf_iterations {
        let prev = t.clone();
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                let mut s = [0.0f64; 2];
                for qy in y - mu..=y + mu {
                    for qx in x - mu..=x + mu {
                        if qx < 0
                            || qy < 0
                            || qx >= w
                            || qy >= h
                            || (qx - x).pow(2) + (qy - y).pow(2) > mu * mu
                        {
                            continue;
                        }
                        let j = (qy * w + qx) as usize;
                        let dot = prev[i][0] * prev[j][0] + prev[i][1] * prev[j][1];
                        let phi = if dot > 0.0 {
                            1.0
                        } else if dot < 0.0 {
                            -1.0
                        } else {
                            0.0
                        };
                        let wm = 0.5 * (1.0 + (p.eta as f64 * (ghat[j] - ghat[i])).tanh());
                        let wd = dot.abs();
                        s[0] += phi * prev[j][0] * wm * wd;
                        s[1] += phi * prev[j][1] * wm * wd;
                    }
                }
                let n = (s[0] * s[0] + s[1] * s[1]).sqrt();
                t[i] = if n > 0.0 {
                    [s[0] / n, s[1] / n]
                } else {
                    prev[i]
                };
            }
        }
    }
    let gauss = |x: f64, s: f64| {
        (-(x * x) / (2.0 * s * s)).exp() / ((2.0 * std::f64::consts::PI).sqrt() * s)
    };
    let bil = |x: f64, y: f64| -> f64 {
        let x = x.clamp(0.0, (w - 1) as f64);
        let y = y.clamp(0.0, (h - 1) as f64);
        let (x0, y0) = (x.floor() as isize, y.floor() as isize);
        let (fx, fy) = (x - x0 as f64, y - y0 as f64);
        let v = |xx: isize, yy: isize| lum(xx.min(w - 1), yy.min(h - 1));
        (v(x0, y0) * (1.0 - fx) + v(x0 + 1, y0) * fx) * (1.0 - fy)
            + (v(x0, y0 + 1) * (1.0 - fx) + v(x0 + 1, y0 + 1) * fx) * fy
    };
    let sc = p.sigma_c as f64;
    let ss = 1.6 * sc;
    let sm = p.sigma_m as f64;
    let tt = (3.0 * ss).ceil() as isize;
    let f = |x: f64, y: f64, tv: [f64; 2]| -> f64 {
        (-tt..=tt)
            .map(|k| {
                let k = k as f64;
                (gauss(k, sc) - p.rho as f64 * gauss(k, ss)) * bil(x - k * tv[1], y + k * tv[0])
            })
            .sum()
    };
    let tan = |x: f64, y: f64| {
        t[((y.round() as isize).clamp(0, h - 1) * w + (x.round() as isize).clamp(0, w - 1))
            as usize]
    };
    let steps = (3.0 * sm).ceil() as usize;
    let mut hres = vec![0.0; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let t0 = t[(y * w + x) as usize];
            let mut acc = gauss(0.0, sm) * f(x as f64, y as f64, t0);
            let mut ws = gauss(0.0, sm);
            for dir in [1.0, -1.0] {
                let (mut px, mut py) = (x as f64, y as f64);
                let mut prev = [t0[0] * dir, t0[1] * dir];
                for k in 1..=steps {
                    let mut tv = tan(px, py);
                    if tv == [0.0, 0.0] {
                        break;
                    }
                    if tv[0] * prev[0] + tv[1] * prev[1] < 0.0 {
                        tv = [-tv[0], -tv[1]];
                    }
                    px += tv[0];
                    py += tv[1];
                    if px < 0.0 || py < 0.0 || px > (w - 1) as f64 || py > (h - 1) as f64 {
                        break;
                    }
                    let g = gauss(k as f64, sm);
                    acc += g * f(px, py, tan(px, py));
                    ws += g;
                    prev = tv;
                }
            }
            hres[(y * w + x) as usize] = acc / ws;
        }
    }
    (t, hres)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(8))]
    #[test]
    fn fdog_matches_naive(w in 6usize..18, h in 6usize..18, seed in 0u64..1000, iters in 0usize..3) {
        // Smooth-ish input so the flow is well defined.
        let img = gaussian_blur(&noise(w, h, 1, seed), 1.0).unwrap();
        let p = FdogParams { etf_iterations: iters, etf_radius: 3, ..Default::default() };
        let out = fdog(&img, &p).unwrap();
        let (t, hres) = naive_fdog(&img, &p);
        let mut tangent_ok = 0;
        for (i, tv) in t.iter().enumerate() {
            let a = out.tangent.data[2 * i] as f64;
            let b = out.tangent.data[2 * i + 1] as f64;
            if (a - tv[0]).abs() < 1e-3 && (b - tv[1]).abs() < 1e-3 {
                tangent_ok += 1;
            }
        }
        // f32 vs f64 may flip a nearest-pixel rounding on a traced curve in rare pixels.
        prop_assert!(tangent_ok == t.len(), "tangent mismatch in {} px", t.len() - tangent_ok);
        let close = hres.iter().zip(&out.response.data).filter(|(a, b)| (**a - **b as f64).abs() < 1e-3).count();
        prop_assert!(close * 100 >= hres.len() * 97, "H close in only {close}/{}", hres.len());
    }
}

#[test]
fn fdog_finds_a_dark_line_and_not_flat_areas() {
    let (w, h) = (48, 48);
    // A dark diagonal line on white.
    let img = Raster::from_fn(w, h, 3, |x, y, p| {
        let d = (x as f32 - y as f32).abs() / 2f32.sqrt();
        let v = if d < 1.0 { 0.0 } else { 1.0 };
        p.copy_from_slice(&[v, v, v]);
    });
    let out = fdog(&img, &FdogParams::default()).unwrap();
    let mut on = 0;
    let mut off_far = 0;
    for y in 4..h - 4 {
        for x in 4..w - 4 {
            let d = (x as f32 - y as f32).abs() / 2f32.sqrt();
            let l = out.lines.pixel(x, y)[0];
            if d < 0.8 && l == 0.0 {
                on += 1;
            }
            if d > 6.0 && l == 0.0 {
                off_far += 1;
            }
        }
    }
    assert!(on >= 36, "line pixels detected: {on}");
    assert_eq!(off_far, 0, "false lines far from the stroke");
    // Tangents follow the line direction (±(1,1)/√2) along its edges.
    let t = out.tangent.pixel(20, 22);
    assert!((t[0] * t[1]) > 0.4, "tangent {t:?}");
    // Flat image: no lines at all.
    let flat = Raster::from_fn(16, 16, 1, |_, _, p| p[0] = 0.5);
    let o = fdog(&flat, &FdogParams::default()).unwrap();
    assert!(o.lines.data.iter().all(|&v| v == 1.0));
    assert!(fdog(
        &flat,
        &FdogParams {
            rho: f32::NAN,
            ..Default::default()
        }
    )
    .unwrap_err()
    .to_string()
    .contains("rho"));
}

#[test]
fn guides_builders() {
    // Distinct colours for many labels, deterministic, 0 is black.
    let mut seen = std::collections::HashSet::new();
    for l in 0..20000u32 {
        let c = label_color(l).map(|v| (v * 255.0).round() as u32);
        assert!(seen.insert(c), "label {l} colour collides");
    }
    assert_eq!(label_color(0), [0.0, 0.0, 0.0]);
    let g = label_color_guide(&[0, 1, 2, 1], 2, 2).unwrap();
    assert_eq!(g.pixel(1, 0), g.pixel(1, 1));
    assert!(label_color_guide(&[0, 1], 2, 2)
        .unwrap_err()
        .to_string()
        .contains("labels"));
    // Stroke mask guide: threshold then blur.
    let mask = Raster::from_fn(15, 15, 2, |x, _, p| {
        p[0] = 0.0;
        p[1] = if x == 7 { 0.9 } else { 0.1 };
    });
    let g = stroke_mask_guide(&mask, 1, 2.0).unwrap();
    assert_eq!(g.channels, 1);
    assert!(g.pixel(7, 7)[0] > g.pixel(9, 7)[0] && g.pixel(9, 7)[0] > g.pixel(13, 7)[0]);
    let k = gaussian_kernel(2.0);
    assert!((g.pixel(7, 7)[0] - k[k.len() / 2]).abs() < 1e-6);
    assert!(stroke_mask_guide(&mask, 2, 1.0)
        .unwrap_err()
        .to_string()
        .contains("channel"));
}

#[test]
fn knee_point_of_a_hyperbola() {
    // Errors that follow f(x) = 1/(a − b x) exactly: the fit recovers b, and the knee sits at
    // x_k = (a − √b)/b.
    let b = 99.0f64;
    let a = 1.0 + b;
    let n = 1000;
    let errs: Vec<f32> = (0..n)
        .map(|i| (1.0 / (a - b * i as f64 / (n - 1) as f64)) as f32)
        .collect();
    let k = inkgraph_synth::stylit::knee_index(&errs);
    let xk = (a - b.sqrt()) / b;
    let expect = (xk * (n - 1) as f64).round() as i64;
    assert!((k as i64 - expect).abs() <= 3, "knee {k} vs {expect}");
    // A linear curve has f' < 1 in normalised units everywhere: no knee, all accepted.
    let lin: Vec<f32> = (0..100).map(|i| 0.5 + 0.5 * i as f32 / 99.0).collect();
    assert_eq!(inkgraph_synth::stylit::knee_index(&lin), 99);
    assert_eq!(inkgraph_synth::stylit::knee_index(&[1.0]), 0);
}
