//! Dense deformable registration (Glocker, Komodakis, Tziritas, Navab, Paragios, "Dense
//! image registration through MRFs and efficient linear programming", Medical Image
//! Analysis 12(6), 2008), and a demons registration as its ablation ([`demons`]).
//!
//! The displacement is a cubic B-spline free-form deformation on the "registration grid"
//! of control points ([`ffd`]). Each control point takes one of `(2R + 1)²` discrete displacement labels; the
//! unary cost of a label is the local dissimilarity (SSD) of the fixed image and the
//! moving image shifted by it, weighted by the point's B-spline support (the paper's image
//! costs "projected on the control points"); the pairwise cost is the smoothness term
//! `λ‖d_p − d_q‖₁` between grid neighbours. The MRF is minimised by TRW-S ([`trws`]; the paper uses
//! FastPD, another LP-duality method, which needs max-flow). Coarse to fine (the paper's
//! "multi-scale incremental approach"): a
//! pyramid of images, at each level several rounds of labelling, each round adding the
//! chosen displacements and shrinking the label range; each level starts from the
//! previous level's field (the "successive morphings of the source towards the target").
//!
//! The result is the dense field `moving_from_fixed` on the fixed grid:
//! `fixed(x) ≈ moving(x + d(x))` ([`crate::warp::warp_by_field`] applies it).

pub mod demons;
pub(crate) mod ffd;
pub(crate) mod pyramid;
pub mod synthetic;
pub(crate) mod trws;

use crate::warp::{sample_clamped, sample_clamped1, Field};
use crate::RegisterError;
use ffd::Grid;
use inkgraph_raster::Raster;
use rayon::prelude::*;
use trws::GridMrf;

/// Parameters of [`register_dense`].
#[derive(Debug, Clone, PartialEq)]
pub struct DenseParams {
    /// Control-point spacing in pixels of each pyramid level (so the finest grid has this
    /// spacing in image pixels, each coarser one twice the last). Default value: `8`.
    pub spacing: usize,
    /// Pyramid levels (halving the images each time). Default value: `4`.
    pub levels: usize,
    /// Labelling rounds per level. Default value: `4`.
    pub rounds: usize,
    /// Labels per axis and side, `R`: `(2R + 1)²` labels. Default value: `2`.
    pub label_radius: usize,
    /// Largest label displacement of a level's first round, as a fraction of the control
    /// spacing (0.4 keeps one round's B-spline map free of folds). Default value: `0.4`.
    pub range: f32,
    /// Factor of the label range from one round to the next. Default value: `0.6`.
    pub shrink: f32,
    /// Smoothness weight `λ` per pixel of displacement difference between neighbouring
    /// control points, in units of the mean squared intensity difference over the fixed
    /// image's variance. Default value: `0.01`.
    pub lambda: f32,
    /// TRW-S forward–backward sweeps per round. Default value: `2`.
    pub sweeps: usize,
}

impl Default for DenseParams {
    fn default() -> Self {
        DenseParams {
            spacing: 8,
            levels: 4,
            rounds: 4,
            label_radius: 2,
            range: 0.4,
            shrink: 0.6,
            lambda: 0.01,
            sweeps: 2,
        }
    }
}

impl DenseParams {
    fn validate(&self) -> Result<(), RegisterError> {
        let bad = |param: &str, detail: &str| {
            Err(RegisterError::Param {
                param: param.into(),
                detail: detail.into(),
            })
        };
        if self.spacing < 2 {
            return bad("spacing", "the control spacing must be at least 2 pixels");
        }
        if self.levels == 0 || self.rounds == 0 || self.sweeps == 0 {
            return bad("levels", "levels, rounds and sweeps must be at least 1");
        }
        if self.label_radius == 0 || self.label_radius > 7 {
            return bad("label_radius", "must be in 1..=7");
        }
        if !(self.range > 0.0 && self.range <= 1.0) {
            return bad("range", "must be in (0, 1]");
        }
        if !(self.shrink > 0.0 && self.shrink <= 1.0) {
            return bad("shrink", "must be in (0, 1]");
        }
        if !(self.lambda >= 0.0 && self.lambda.is_finite()) {
            return bad("lambda", "must be finite and non-negative");
        }
        Ok(())
    }
}

/// Checks the common inputs of the dense registrations.
pub(crate) fn check_pair(
    fixed: &Raster,
    moving: &Raster,
    mask: Option<&Raster>,
) -> Result<(), RegisterError> {
    fixed.validate("fixed")?;
    moving.validate("moving")?;
    fixed.check_same_shape("fixed", moving, "moving")?;
    if let Some(m) = mask {
        m.validate("mask")?;
        fixed.check_same_size("fixed", m, "mask")?;
        if m.channels != 1 {
            return Err(RegisterError::Param {
                param: "mask".into(),
                detail: format!("a mask has 1 channel, this one has {}", m.channels),
            });
        }
        if !m.data.iter().any(|&v| v > 0.0) {
            return Err(RegisterError::EmptyMask {
                input: "mask".into(),
            });
        }
    }
    Ok(())
}

/// Registers `moving` onto `fixed` (same size and channels): the field
/// `moving_from_fixed` with `fixed(x) ≈ moving(x + d(x))`. `mask` (1 channel, on the
/// fixed grid) weights the dissimilarity; `None` counts every pixel.
pub fn register_dense(
    fixed: &Raster,
    moving: &Raster,
    mask: Option<&Raster>,
    params: &DenseParams,
) -> Result<Field, RegisterError> {
    register_dense_with_progress(fixed, moving, mask, params, &|_, _| {})
}

/// [`register_dense`] reporting `progress(done, total)` after every pyramid level
/// (`total` is the number of levels).
pub fn register_dense_with_progress(
    fixed: &Raster,
    moving: &Raster,
    mask: Option<&Raster>,
    params: &DenseParams,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Field, RegisterError> {
    check_pair(fixed, moving, mask)?;
    params.validate()?;
    let levels = pyramid::levels_for(fixed.width, fixed.height, params.levels, params.spacing);
    let fixed_p = pyramid::build(fixed, levels);
    let moving_p = pyramid::build(moving, levels);
    let weight = mask.map_or_else(
        || Raster::filled(fixed.width, fixed.height, &[1.0]),
        |m| m.clone(),
    );
    let weight_p = pyramid::build(&weight, levels);
    let mut field: Option<Field> = None;
    for l in (0..levels).rev() {
        let (f, m, w) = (&fixed_p[l], &moving_p[l], &weight_p[l]);
        let base = match field {
            None => Field::zeros(f.width, f.height),
            Some(c) => pyramid::upsample_field(&c, f.width, f.height),
        };
        field = Some(register_level(f, m, &w.data, base, params));
        progress((levels - l) as u64, levels as u64);
    }
    Ok(field.expect("at least one level"))
}

/// The rounds of one pyramid level: labels on a control grid added to `base`.
fn register_level(
    fixed: &Raster,
    moving: &Raster,
    weight: &[f32],
    base: Field,
    p: &DenseParams,
) -> Field {
    let grid = Grid::new(fixed.width, fixed.height, p.spacing);
    let mut c = vec![[0.0f32; 2]; grid.nodes()];
    let n = 2 * p.label_radius + 1;
    let mut range = p.range * p.spacing as f32;
    // Unary costs in units of the fixed image's variance per pixel of support, so one λ
    // fits every level (the coarser levels have less contrast).
    let norm = 1.0 / ((p.spacing * p.spacing) as f32 * variance(fixed, weight).max(1e-8));
    let mut current = base.clone();
    for _ in 0..p.rounds {
        let step = range / p.label_radius as f32;
        let unary = unary_costs(fixed, moving, weight, &current, &grid, n, step, norm);
        let mrf = GridMrf {
            nx: grid.x.nodes,
            ny: grid.y.nodes,
            n,
            step,
            lambda: p.lambda,
            unary: &unary,
            offset: &c,
        };
        let labels = mrf.solve(p.sweeps);
        let r = p.label_radius as f32;
        for (ci, &l) in c.iter_mut().zip(&labels) {
            ci[0] += ((l as usize % n) as f32 - r) * step;
            ci[1] += ((l as usize / n) as f32 - r) * step;
        }
        current.data.copy_from_slice(&base.data);
        grid.add_field(&c, &mut current.data);
        range *= p.shrink;
    }
    current
}

/// One row `y` of `cost(x) = weight(x) · ‖fixed(x) − moving(pos(x) + d)‖²`.
fn cost_row(
    fixed: &Raster,
    moving: &Raster,
    weight: &[f32],
    pos: &[[f32; 2]],
    d: [f32; 2],
    y: usize,
    cost: &mut [f32],
) {
    let (ch, w) = (fixed.channels, fixed.width);
    let row = y * w..(y + 1) * w;
    let (weight, pos) = (&weight[row.clone()], &pos[row]);
    if ch == 1 {
        let f = &fixed.data[y * w..(y + 1) * w];
        for (((c, &wt), p), &f) in cost.iter_mut().zip(weight).zip(pos).zip(f) {
            let v = sample_clamped1(moving, p[0] + d[0], p[1] + d[1]);
            *c = wt * (f - v) * (f - v);
        }
        return;
    }
    let mut px = vec![0.0f32; ch];
    for (i, ((c, &wt), p)) in cost.iter_mut().zip(weight).zip(pos).enumerate() {
        sample_clamped(moving, p[0] + d[0], p[1] + d[1], &mut px);
        let f = &fixed.data[(y * w + i) * ch..(y * w + i + 1) * ch];
        *c = wt
            * f.iter()
                .zip(&px)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f32>();
    }
}

/// The weighted variance of `img` summed over its channels.
fn variance(img: &Raster, weight: &[f32]) -> f32 {
    let ch = img.channels;
    let (mut sw, mut s1, mut s2) = (0.0f64, vec![0.0f64; ch], vec![0.0f64; ch]);
    for (px, &w) in img.data.chunks_exact(ch).zip(weight) {
        let w = f64::from(w);
        sw += w;
        for (k, &v) in px.iter().enumerate() {
            s1[k] += w * f64::from(v);
            s2[k] += w * f64::from(v) * f64::from(v);
        }
    }
    if sw <= 0.0 {
        return 0.0;
    }
    (0..ch)
        .map(|k| s2[k] / sw - (s1[k] / sw).powi(2))
        .sum::<f64>() as f32
}

/// The unary costs (node-major, `n²` labels per node): for label `δ`, the SSD of
/// `fixed(x)` and `moving(x + u(x) + δ)` weighted by `weight(x)` and projected onto the
/// control points by their B-spline weights, times `norm`. Labels run in parallel.
#[allow(clippy::too_many_arguments)]
fn unary_costs(
    fixed: &Raster,
    moving: &Raster,
    weight: &[f32],
    current: &Field,
    grid: &Grid,
    n: usize,
    step: f32,
    norm: f32,
) -> Vec<f32> {
    let nl = n * n;
    let r = (n / 2) as f32;
    let (w, h) = (fixed.width, fixed.height);
    let pos: Vec<[f32; 2]> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .zip(&current.data)
        .map(|((x, y), u)| [x as f32 + u[0], y as f32 + u[1]])
        .collect();
    let per_label: Vec<Vec<f32>> = (0..nl)
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(row, tmp), l| {
                let d = [((l % n) as f32 - r) * step, ((l / n) as f32 - r) * step];
                let mut out = vec![0.0f32; grid.nodes()];
                grid.project_rows(
                    |y, c| cost_row(fixed, moving, weight, &pos, d, y, c),
                    row,
                    tmp,
                    &mut out,
                );
                out
            },
        )
        .collect();
    let mut unary = vec![0.0f32; grid.nodes() * nl];
    for (l, costs) in per_label.iter().enumerate() {
        for (node, v) in costs.iter().enumerate() {
            unary[node * nl + l] = v * norm;
        }
    }
    unary
}

#[cfg(test)]
mod tests {
    use super::synthetic::{smooth_field, textured_pair};
    use super::*;

    #[test]
    fn recovers_a_known_smooth_field_inside_the_shape() {
        // Seeds and field differ from the ones the defaults were chosen on (the example).
        for seed in [11u64, 12] {
            let truth = smooth_field(128, 128, 8.0, seed);
            let (fixed, moving, shape) = textured_pair(128, 128, &truth, seed);
            let got = register_dense(&fixed, &moving, None, &DenseParams::default()).unwrap();
            let epe = got.mean_endpoint_error(&truth, Some(&shape)).unwrap();
            let before = Field::zeros(128, 128)
                .mean_endpoint_error(&truth, Some(&shape))
                .unwrap();
            assert!(
                epe <= 0.5,
                "seed {seed}: mean endpoint error {epe:.3} px (before {before:.2})"
            );
        }
    }

    proptest::proptest! {
        /// The one-channel sampler is the general one, bit for bit.
        #[test]
        fn the_one_channel_sampler_is_the_general_one(x in -3.0f32..12.0, y in -3.0f32..9.0, w in 1usize..9, h in 1usize..7) {
            let img = Raster::from_fn(w, h, 1, |i, j, p| p[0] = ((i * 5 + j * 3) % 7) as f32 / 7.0);
            let mut a = [0.0f32];
            sample_clamped(&img, x, y, &mut a);
            proptest::prop_assert_eq!(sample_clamped1(&img, x, y).to_bits(), a[0].to_bits());
        }

        #[test]
        fn sample_clamped_matches_the_raster_sampler(x in -3.0f32..12.0, y in -3.0f32..9.0, w in 1usize..9, h in 1usize..7) {
            let img = Raster::from_fn(w, h, 2, |i, j, p| {
                p[0] = ((i * 5 + j * 3) % 7) as f32;
                p[1] = (i as f32 - j as f32).sin();
            });
            let (mut a, mut b) = ([0.0f32; 2], [0.0f32; 2]);
            sample_clamped(&img, x, y, &mut a);
            inkgraph_raster::sample_bilinear(&img, x, y, &mut b);
            for k in 0..2 {
                proptest::prop_assert!((a[k] - b[k]).abs() < 1e-4, "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn the_mask_keeps_an_occluder_out_of_the_match() {
        // A flat square covers part of the blob in the fixed image only.
        let truth = smooth_field(128, 128, 8.0, 13);
        let (mut fixed, moving, shape) = textured_pair(128, 128, &truth, 13);
        let occluded = |x: usize, y: usize| (40..76).contains(&x) && (44..80).contains(&y);
        let mut mask = Raster::filled(128, 128, &[1.0]);
        for y in 0..128 {
            for x in 0..128 {
                if occluded(x, y) {
                    fixed.pixel_mut(x, y)[0] = 0.8;
                    mask.pixel_mut(x, y)[0] = 0.0;
                }
            }
        }
        // Scored on the visible part of the blob within 12 px of the occluder.
        let near = Raster::from_fn(128, 128, 1, |x, y, p| {
            let close = (28..88).contains(&x) && (32..92).contains(&y);
            p[0] = f32::from(close && !occluded(x, y) && shape.get(x, y, 0) > 0.5);
        });
        let p = DenseParams::default();
        let with = register_dense(&fixed, &moving, Some(&mask), &p).unwrap();
        let without = register_dense(&fixed, &moving, None, &p).unwrap();
        let (e_with, e_without) = (
            with.mean_endpoint_error(&truth, Some(&near)).unwrap(),
            without.mean_endpoint_error(&truth, Some(&near)).unwrap(),
        );
        assert!(
            e_with <= 0.5,
            "with the mask: {e_with:.3} px, without {e_without:.3}"
        );
        assert!(
            e_with < e_without,
            "with {e_with:.3} px, without {e_without:.3} px"
        );
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let truth = smooth_field(64, 64, 5.0, 4);
        let (fixed, moving, _) = textured_pair(64, 64, &truth, 4);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mrf = register_dense(&fixed, &moving, None, &DenseParams::default()).unwrap();
                let demons = demons::register_demons(&fixed, &moving, None, &Default::default());
                (mrf, demons.unwrap())
            })
        };
        assert_eq!(run(1), run(3));
    }

    #[test]
    fn identical_images_give_a_near_zero_field() {
        let truth = Field::zeros(64, 64);
        let (fixed, moving, _) = textured_pair(64, 64, &truth, 3);
        let got = register_dense(&fixed, &moving, None, &DenseParams::default()).unwrap();
        assert!(got.max_norm() < 0.3, "max |d| = {}", got.max_norm());
    }

    #[test]
    fn bad_input_is_named() {
        let a = Raster::filled(32, 32, &[0.5]);
        let b = Raster::filled(31, 32, &[0.5]);
        let e = register_dense(&a, &b, None, &DenseParams::default()).unwrap_err();
        assert!(
            e.to_string().contains("fixed") && e.to_string().contains("moving"),
            "{e}"
        );
        let empty = Raster::filled(32, 32, &[0.0]);
        let e = register_dense(&a, &a, Some(&empty), &DenseParams::default()).unwrap_err();
        assert_eq!(
            e,
            RegisterError::EmptyMask {
                input: "mask".into()
            }
        );
        let p = DenseParams {
            shrink: 0.0,
            ..Default::default()
        };
        let e = register_dense(&a, &a, None, &p).unwrap_err();
        assert!(e.to_string().starts_with("shrink:"), "{e}");
    }
}
