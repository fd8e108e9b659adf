//! n-way morph (Lee, Wolberg, Shin, "Polymorph: morphing among multiple images", IEEE
//! CG&A 18(1), 1998: the in-between warp as the weighted average of the warp functions,
//! then the colour blend with the same weights).
//!
//! `K` images `I_κ` with pairwise correspondence fields `φ_κκ'` (the point `p` of `I_κ`
//! corresponds to `p + φ_κκ'(p)` in `I_κ'`; [`crate::dense::register_dense`] of moving
//! `I_κ'` onto fixed `I_κ` returns exactly that) and weights `w`. Image `κ` moves to the
//! in-between shape by `W_κ(p) = p + Σ_κ' w_κ' φ_κκ'(p)` (with `φ_κκ = 0`), and the
//! result is `Σ_κ w_κ I_κ ∘ W_κ⁻¹`. The warps are applied backwards: `W_κ⁻¹(x)` is the
//! fixed point of `p ← x − D_κ(p)`, `D_κ = Σ w φ_κ·`, started at `x − D_κ(x)` (it
//! converges where `D_κ` is contracting, `|∇D_κ| < 1`, which a fold-free morph has).

use crate::warp::{sample_clamped, sample_clamped1, Field};
use crate::RegisterError;
use inkgraph_raster::{sample, Filter, Raster};
use rayon::prelude::*;

/// Parameters of [`nway_morph`].
#[derive(Debug, Clone, PartialEq)]
pub struct MorphParams {
    /// Reconstruction filter of the images. Default value: [`Filter::Bilinear`].
    pub filter: Filter,
    /// Most fixed-point steps of the inverse warp. Default value: `6`.
    pub inverse_steps: usize,
    /// The inverse stops once a step moves the point less than this (pixels).
    /// Default value: `1e-2`.
    pub tolerance: f32,
}

impl Default for MorphParams {
    fn default() -> Self {
        MorphParams {
            filter: Filter::Bilinear,
            inverse_steps: 6,
            tolerance: 1e-2,
        }
    }
}

/// Weights normalised to sum 1; errors (naming `input`) when their count is not `k`, one
/// is negative or not finite, or they sum to zero.
pub fn normalise_weights(input: &str, w: &[f64], k: usize) -> Result<Vec<f64>, RegisterError> {
    let err = |detail: String| RegisterError::Weights {
        input: input.into(),
        detail,
    };
    if w.len() != k {
        return Err(err(format!("{} weights for {k} inputs", w.len())));
    }
    if let Some(i) = w.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(err(format!(
            "weight {i} is {} (must be finite and >= 0)",
            w[i]
        )));
    }
    let sum: f64 = w.iter().sum();
    if sum <= 0.0 {
        return Err(err("the weights sum to zero".into()));
    }
    Ok(w.iter().map(|v| v / sum).collect())
}

/// Morphs `images` (same size and channels) with weights `weights` (normalised here).
/// `fields[κ][κ']` is `φ_κκ'` on image κ's grid; the diagonal is not read and may be
/// `None`.
pub fn nway_morph(
    images: &[Raster],
    fields: &[Vec<Option<Field>>],
    weights: &[f64],
    params: &MorphParams,
) -> Result<Raster, RegisterError> {
    let k = images.len();
    let first = images.first().ok_or_else(|| RegisterError::Weights {
        input: "images".into(),
        detail: "no image to morph".into(),
    })?;
    let w = normalise_weights("weights", weights, k)?;
    check_inputs(images, fields)?;
    let (width, height, ch) = (first.width, first.height, first.channels);
    // D_κ of every image with a weight, then one pass over the output rows; each pixel
    // adds the images in order κ = 0, 1, …, so the sum is the same as image by image.
    let moving: Vec<(usize, Field)> = (0..k)
        .filter(|&kk| w[kk] != 0.0)
        .map(|kk| (kk, combined_field(&fields[kk], &w, kk, width, height)))
        .collect();
    let mut out = vec![0.0f32; width * height * ch];
    out.par_chunks_mut(width * ch)
        .enumerate()
        .for_each(|(y, row)| {
            let mut px = vec![0.0f32; ch];
            for (kk, d) in &moving {
                let (img, wk) = (&images[*kk], w[*kk] as f32);
                for x in 0..width {
                    let [sx, sy] = inverse(d, x, y, params);
                    match params.filter {
                        Filter::Bilinear if ch == 1 => px[0] = sample_clamped1(img, sx, sy),
                        Filter::Bilinear => sample_clamped(img, sx, sy, &mut px),
                        Filter::Bicubic => sample(img, params.filter, sx, sy, &mut px),
                    }
                    for (o, v) in row[x * ch..(x + 1) * ch].iter_mut().zip(&px) {
                        *o += wk * v;
                    }
                }
            }
        });
    Ok(Raster::from_data("morph", width, height, ch, out)?)
}

fn check_inputs(images: &[Raster], fields: &[Vec<Option<Field>>]) -> Result<(), RegisterError> {
    let k = images.len();
    let first = &images[0];
    for (i, img) in images.iter().enumerate() {
        let name = format!("images[{i}]");
        img.validate(&name)?;
        first.check_same_shape("images[0]", img, &name)?;
    }
    if fields.len() != k || fields.iter().any(|row| row.len() != k) {
        return Err(RegisterError::Field {
            input: "fields".into(),
            detail: format!("expected a {k}x{k} table of fields"),
        });
    }
    for (a, row) in fields.iter().enumerate() {
        for (b, f) in row.iter().enumerate() {
            if a == b {
                continue;
            }
            let name = format!("fields[{a}][{b}]");
            let f = f.as_ref().ok_or_else(|| RegisterError::Field {
                input: name.clone(),
                detail: "missing (only the diagonal may be left out)".into(),
            })?;
            f.validate(&name)?;
            f.check_size(&name, first.width, first.height)?;
        }
    }
    Ok(())
}

/// `D_κ = Σ_{κ'≠κ} w_κ' φ_κκ'` as one field (rows in parallel; each value sums the
/// fields in order κ' = 0, 1, …).
fn combined_field(
    row: &[Option<Field>],
    w: &[f64],
    k: usize,
    width: usize,
    height: usize,
) -> Field {
    let mut d = Field::zeros(width, height);
    let used: Vec<(&Field, f32)> = row
        .iter()
        .enumerate()
        .filter(|&(j, _)| j != k && w[j] > 0.0)
        .filter_map(|(j, f)| f.as_ref().map(|f| (f, w[j] as f32)))
        .collect();
    d.data
        .par_chunks_mut(width.max(1))
        .enumerate()
        .for_each(|(y, out)| {
            for (f, wj) in &used {
                let src = &f.data[y * width..(y + 1) * width];
                for (o, v) in out.iter_mut().zip(src) {
                    o[0] += wj * v[0];
                    o[1] += wj * v[1];
                }
            }
        });
    d
}

/// `W⁻¹(x)` by fixed-point steps `p ← x − D(p)`.
#[inline]
fn inverse(d: &Field, x: usize, y: usize, params: &MorphParams) -> [f32; 2] {
    let (xf, yf) = (x as f32, y as f32);
    let d0 = d.at(x, y);
    let mut p = [xf - d0[0], yf - d0[1]];
    for _ in 0..params.inverse_steps {
        let dp = d.sample(p[0], p[1]);
        let q = [xf - dp[0], yf - dp[1]];
        let moved = (q[0] - p[0]).abs().max((q[1] - p[1]).abs());
        p = q;
        if moved < params.tolerance {
            break;
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disk(w: usize, h: usize, c: [f32; 2], r: f32) -> Raster {
        Raster::from_fn(w, h, 1, |x, y, p| {
            let d = (x as f32 - c[0]).hypot(y as f32 - c[1]);
            p[0] = (r + 0.5 - d).clamp(0.0, 1.0);
        })
    }

    fn table(k: usize, f: impl Fn(usize, usize) -> Field) -> Vec<Vec<Option<Field>>> {
        (0..k)
            .map(|a| (0..k).map(|b| (a != b).then(|| f(a, b))).collect())
            .collect()
    }

    #[test]
    fn identity_warps_give_exactly_the_cross_dissolve() {
        let imgs: Vec<Raster> = (0..3)
            .map(|s| {
                Raster::from_fn(17, 11, 2, |x, y, p| {
                    p[0] = ((x * 7 + y * 3 + s * 5) % 13) as f32 / 12.0;
                    p[1] = ((x + y * s) % 4) as f32 / 3.0;
                })
            })
            .collect();
        let fields = table(3, |_, _| Field::zeros(17, 11));
        let w = [0.2, 0.5, 0.9];
        for filter in [Filter::Bilinear, Filter::Bicubic] {
            let p = MorphParams {
                filter,
                ..Default::default()
            };
            let got = nway_morph(&imgs, &fields, &w, &p).unwrap();
            let sum: f64 = w.iter().sum();
            let mut want = vec![0.0f32; 17 * 11 * 2];
            for (img, wk) in imgs.iter().zip(&w) {
                let wk = (wk / sum) as f32;
                want.iter_mut()
                    .zip(&img.data)
                    .for_each(|(o, v)| *o += wk * v);
            }
            assert_eq!(got.data, want, "{filter:?}");
        }
    }

    #[test]
    fn two_disks_meet_midway() {
        let (w, h, r) = (96, 64, 14.0);
        let t = [30.0f32, 10.0];
        let a = disk(w, h, [30.0, 26.0], r);
        let b = disk(w, h, [30.0 + t[0], 26.0 + t[1]], r);
        // φ_ab = +t on a's grid, φ_ba = −t on b's grid.
        let fields = table(2, |i, _| {
            let s = if i == 0 { 1.0 } else { -1.0 };
            Field::from_fn(w, h, |_, _| [s * t[0], s * t[1]])
        });
        let got = nway_morph(&[a, b], &fields, &[0.5, 0.5], &MorphParams::default()).unwrap();
        let want = disk(w, h, [45.0, 31.0], r);
        let (mut inter, mut union) = (0, 0);
        for (g, e) in got.data.iter().zip(&want.data) {
            let (g, e) = (*g > 0.5, *e > 0.5);
            inter += (g && e) as usize;
            union += (g || e) as usize;
        }
        let iou = inter as f64 / union as f64;
        assert!(iou >= 0.97, "IoU {iou:.4}");
        // A plain cross-dissolve leaves two half-grey disks instead.
        let none = table(2, |_, _| Field::zeros(w, h));
        let a = disk(w, h, [30.0, 26.0], r);
        let b = disk(w, h, [60.0, 36.0], r);
        let cross = nway_morph(&[a, b], &none, &[0.5, 0.5], &MorphParams::default()).unwrap();
        assert!(cross.data.iter().all(|v| *v <= 0.5 + 1e-6));
    }

    #[test]
    fn the_inverse_undoes_a_smooth_forward_warp() {
        let d = Field::from_fn(40, 30, |x, y| {
            [2.0 * (0.1 * y as f32).sin(), 1.5 * (0.08 * x as f32).cos()]
        });
        let p = MorphParams::default();
        for (x, y) in [(5, 5), (20, 14), (33, 25)] {
            let q = inverse(&d, x, y, &p);
            let dq = d.sample(q[0], q[1]);
            assert!(
                (q[0] + dq[0] - x as f32).abs() < 1e-2 && (q[1] + dq[1] - y as f32).abs() < 1e-2
            );
        }
    }

    #[test]
    fn bad_weights_and_fields_are_named() {
        let imgs = vec![Raster::filled(4, 4, &[0.5]), Raster::filled(4, 4, &[0.1])];
        let f = table(2, |_, _| Field::zeros(4, 4));
        let p = MorphParams::default();
        for (w, msg) in [
            (vec![-1.0, 2.0], "weight 0"),
            (vec![0.0, 0.0], "sum to zero"),
            (vec![1.0], "1 weights for 2"),
            (vec![f64::NAN, 1.0], "weight 0"),
        ] {
            let e = nway_morph(&imgs, &f, &w, &p).unwrap_err().to_string();
            assert!(e.starts_with("weights:") && e.contains(msg), "{e}");
        }
        let small = table(2, |_, _| Field::zeros(3, 4));
        let e = nway_morph(&imgs, &small, &[1.0, 1.0], &p)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("fields[0][1]:"), "{e}");
        let other = vec![Raster::filled(4, 4, &[0.5]), Raster::filled(5, 4, &[0.1])];
        let e = nway_morph(&other, &f, &[1.0, 1.0], &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("images[1]"), "{e}");
    }
}
