//! StyLit guided patch synthesis: Fišer, Jamriška, Lukáč, Shechtman, Asente, Lu, Sýkora,
//! "StyLit: Illumination-Guided Example-Based Stylization of 3D Renderings", SIGGRAPH 2016.
//!
//! The synthesis (Sec. 4) minimises `Σ_t min_s ‖A'(t)−A(s)‖² + Σ_g w_g ‖G_g(t) − G_g(s)‖²`
//! over patches, coarse to fine, with search (PatchMatch) – vote (average) EM iterations, and
//! enforces uniform source-patch usage either by StyLit's reverse retrieval with an error budget
//! (Sec. 5, [`UniformityMode::Retrieval`]) or by ebsynth's occupancy penalty
//! ([`UniformityMode::Occupancy`]).
//!
//! **Distance units.** Images are in `[0, 1]`; the patch SSD is measured in 8-bit levels:
//! `Σ_patch Σ_c w_c (255 (a_c − b_c))²`, with each guide's weight split evenly over its channels
//! and `style_weight` split evenly over the style channels, exactly as ebsynth does, so
//! ebsynth's weights and uniformity values (3500, 1000) carry over.

mod feat;
mod knee;
mod level;
mod params;
mod patchmatch;
mod retrieval;
mod sequence;
mod tiles;
mod vote;

pub use knee::{fit_hyperbola, knee_index};
pub use params::{GuidePair, Nnf, StylitOutput, StylitParams, StylitStats, UniformityMode};
pub use sequence::{stylit_sequence, SequenceParams};

use crate::error::SynthError;
use feat::{feat_pyramid, Feat, Quant};
use inkgraph_raster::Raster;
use level::Level;
use patchmatch::{forward_patchmatch, Field, Occupancy, RngKey};
use rand::Rng;
use std::time::Instant;

/// Level sizes, finest first, of `n` halvings (ceil).
fn level_dims(w: usize, h: usize, n: usize) -> Vec<(usize, usize)> {
    let mut v = vec![(w, h)];
    while v.len() < n {
        let (a, b) = *v.last().unwrap();
        v.push((a.div_ceil(2), b.div_ceil(2)));
    }
    v
}

/// ebsynth's automatic level count: the most levels keeping the short side of both source and
/// target at the coarsest level ≥ `2p + 1`.
fn auto_levels(s: (usize, usize), t: (usize, usize), p: usize) -> usize {
    let mut n = 1;
    loop {
        let ds = level_dims(s.0, s.1, n + 1)[n];
        let dt = level_dims(t.0, t.1, n + 1)[n];
        if ds.0.min(ds.1).min(dt.0).min(dt.1) < 2 * p + 1 || n >= 32 {
            return n;
        }
        n += 1;
    }
}

/// Validated inputs and derived sizes.
struct Prepared {
    /// Finest source features (guides then style), quantised, padded by `p/2`.
    src: Feat,
    /// Finest target features (guides; style slots filled per EM iteration).
    tgt: Feat,
    quant: Quant,
    /// `255·sqrt(w_c)` per feature channel.
    scale: Vec<f32>,
    nstyle: usize,
    levels: usize,
}

fn validate_inputs(
    style: &[Raster],
    guides: &[GuidePair],
    params: &StylitParams,
) -> Result<usize, SynthError> {
    params.validate()?;
    if style.is_empty() {
        return Err(SynthError::MissingInput(
            "style: at least one style image is required".into(),
        ));
    }
    if guides.is_empty() {
        return Err(SynthError::MissingInput(
            "guides: at least one (source, target) guide pair is required".into(),
        ));
    }
    for (i, s) in style.iter().enumerate() {
        let n = format!("style[{i}]");
        s.validate(&n)?;
        style[0].check_same_size("style[0]", s, &n)?;
    }
    let out_guide = &guides[0].target;
    for (i, g) in guides.iter().enumerate() {
        let sn = format!("guides[{i}].source");
        let tn = format!("guides[{i}].target");
        g.source.validate(&sn)?;
        g.target.validate(&tn)?;
        style[0].check_same_size("style[0]", &g.source, &sn)?;
        if g.source.channels != g.target.channels {
            return Err(SynthError::ChannelMismatch {
                a: sn,
                ac: g.source.channels,
                b: tn,
                bc: g.target.channels,
            });
        }
        out_guide.check_same_size("output size (guides[0].target)", &g.target, &tn)?;
        crate::error::check_range(&format!("guides[{i}].weight"), g.weight, 0.0, 1e9)?;
    }
    let p = params.patch_size;
    let (sw, sh) = (style[0].width, style[0].height);
    let (tw, th) = (out_guide.width, out_guide.height);
    if p > sw.min(sh) {
        return Err(SynthError::param(
            "patch_size",
            p,
            &format!("larger than the source ({sw}x{sh})"),
        ));
    }
    if p > tw.min(th) {
        return Err(SynthError::param(
            "patch_size",
            p,
            &format!("larger than the target ({tw}x{th})"),
        ));
    }
    match params.pyramid_levels {
        None => Ok(auto_levels((sw, sh), (tw, th), p)),
        Some(l) => {
            let ds = level_dims(sw, sh, l)[l - 1];
            let dt = level_dims(tw, th, l)[l - 1];
            if ds.0.min(ds.1).min(dt.0).min(dt.1) < p {
                return Err(SynthError::param(
                    "pyramid_levels",
                    l,
                    "too many: the coarsest level would be smaller than a patch",
                ));
            }
            Ok(l)
        }
    }
}

/// Quantises the inputs straight into the finest padded feature buffers (no `f32` copies).
fn prepare(
    style: &[Raster],
    guides: &[GuidePair],
    params: &StylitParams,
) -> Result<Prepared, SynthError> {
    let levels = validate_inputs(style, guides, params)?;
    let ns: usize = style.iter().map(|s| s.channels).sum();
    let ng: usize = guides.iter().map(|g| g.source.channels).sum();
    let mut ranges = Vec::with_capacity(ng + ns);
    let mut scale = Vec::with_capacity(ng + ns);
    for g in guides {
        let k = g.source.channels;
        ranges.extend(feat::union_ranges(
            &feat::channel_ranges(&g.source),
            &feat::channel_ranges(&g.target),
        ));
        let w = g.weight / k as f32;
        scale.extend(std::iter::repeat_n(255.0 * w.sqrt(), k));
    }
    for s in style {
        ranges.extend(feat::channel_ranges(s));
    }
    scale.extend(std::iter::repeat_n(
        255.0 * (params.style_weight / ns as f32).sqrt(),
        ns,
    ));
    let quant = Quant::from_ranges(&ranges);
    let pad = params.patch_size / 2;
    let (sw, sh) = (style[0].width, style[0].height);
    let (tw, th) = (guides[0].target.width, guides[0].target.height);
    let mut src = Feat::new(sw, sh, ng + ns, pad);
    let mut tgt = Feat::new(tw, th, ng + ns, pad);
    let mut o = 0;
    for g in guides {
        src.fill_from(&g.source, o, &quant);
        tgt.fill_from(&g.target, o, &quant);
        o += g.source.channels;
    }
    for s in style {
        src.fill_from(s, o, &quant);
        o += s.channels;
    }
    src.fill_border();
    tgt.fill_border();
    Ok(Prepared {
        src,
        tgt,
        quant,
        scale,
        nstyle: ns,
        levels,
    })
}

/// Progress over a run: `total` is fixed up front (every level's pixels times its EM
/// iterations); a level that stops early at a plateau jumps to its end.
struct Progress<'a> {
    cb: &'a (dyn Fn(u64, u64) + Sync),
    done: u64,
    total: u64,
}

impl Progress<'_> {
    fn advance(&mut self, by: u64) {
        self.done = (self.done + by).min(self.total);
        (self.cb)(self.done, self.total);
    }
}

/// Per-level counts reported in [`StylitStats`].
#[derive(Default)]
struct LevelCounts {
    em: usize,
    retrieval_rounds: usize,
}

/// Runs the search–vote iterations of one level on `f`, updating the style estimate; stops
/// once the patch energy changes by less than `params.plateau` (relative) between two EM
/// iterations.
fn run_level(
    lv: &mut Level,
    f: &mut Field,
    style: &mut Vec<f32>,
    params: &StylitParams,
    key: RngKey,
    progress: &mut Progress,
) -> LevelCounts {
    let mut active: Option<Vec<bool>> = None;
    let mut counts = LevelCounts::default();
    let px = (lv.tw * lv.th) as u64;
    let mut last_energy = f64::INFINITY;
    for em in 0..params.search_vote_iters {
        f.recompute_errors(lv);
        let k = RngKey {
            step: key.step * 1000 + em as u64,
            ..key
        };
        match params.uniformity {
            UniformityMode::Occupancy => {
                let mut occ = Occupancy::from_field(lv, f);
                forward_patchmatch(
                    lv,
                    f,
                    &mut occ,
                    active.as_deref(),
                    params.patchmatch_iters,
                    params.uniformity_weight,
                    k,
                );
            }
            UniformityMode::Retrieval => {
                let rep = retrieval::retrieve(lv, f, active.as_deref(), params.patchmatch_iters, k);
                counts.retrieval_rounds += rep.rounds;
            }
        }
        let mut new_style = vec![0.0f32; style.len()];
        vote::vote(lv, &f.nnf, &mut new_style);
        if params.stop_threshold > 0.0 {
            active = Some(vote::active_mask(
                style,
                &new_style,
                lv.tw,
                lv.th,
                lv.nstyle,
                lv.r,
                params.stop_threshold,
            ));
        }
        *style = new_style;
        lv.set_target_style(style);
        counts.em = em + 1;
        progress.advance(px);
        let energy: f64 = f.err.iter().map(|&e| e as f64).sum();
        let plateau =
            params.plateau > 0.0 && (last_energy - energy).abs() <= params.plateau as f64 * energy;
        last_energy = energy;
        if plateau && em + 1 < params.search_vote_iters {
            progress.advance(px * (params.search_vote_iters - em - 1) as u64);
            break;
        }
    }
    counts
}

/// StyLit guided patch synthesis (Fišer et al. 2016, Sec. 4–5).
///
/// `style`: one or more style images (any channel counts, all the source's size; their channels
/// are concatenated in the output). `guides`: (source, target) guide pairs with weights; the
/// first pair's target sets the output size. See [`StylitParams`] for the defaults.
/// The result is bit-identical for a given seed at any rayon thread count.
pub fn stylit(
    style: &[Raster],
    guides: &[GuidePair],
    params: &StylitParams,
) -> Result<StylitOutput, SynthError> {
    stylit_with_progress(style, guides, params, &|_, _| {})
}

/// [`stylit`] reporting progress `(done, total)` after every EM iteration of every level,
/// weighted by the level's target pixels (`total` is fixed for the run, `done` increases).
pub fn stylit_with_progress(
    style: &[Raster],
    guides: &[GuidePair],
    params: &StylitParams,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<StylitOutput, SynthError> {
    let prep = prepare(style, guides, params)?;
    let nl = prep.levels;
    let p = params.patch_size;
    let (sw, sh) = (prep.src.w, prep.src.h);
    let (tw, th) = (prep.tgt.w, prep.tgt.h);
    let ns = prep.nstyle;
    let (quant, scale) = (&prep.quant, &prep.scale);
    let src_pyr = feat_pyramid(prep.src, nl);
    let mut tgt_pyr = feat_pyramid(prep.tgt, nl);
    let level_px: u64 = tgt_pyr.iter().map(|t| (t.w * t.h) as u64).sum();
    let extra = if params.extra_pass_3x3 {
        (tw * th) as u64
    } else {
        0
    };
    let mut progress = Progress {
        cb: progress,
        done: 0,
        total: (level_px + extra) * params.search_vote_iters as u64,
    };
    let mut field: Option<Field> = None;
    let mut style_est: Vec<f32> = Vec::new();
    let mut level_seconds = Vec::with_capacity(nl);
    let mut em_iterations = Vec::with_capacity(nl);
    let mut retrieval_rounds = Vec::with_capacity(nl);
    for l in (0..nl).rev() {
        let t0 = Instant::now();
        let mut lv = Level::new(p, &src_pyr[l], &mut tgt_pyr[l], quant, scale, ns);
        let mut f = initial_field(&lv, field.take(), params.seed, l);
        style_est = vec![0.0; lv.tw * lv.th * ns];
        vote::vote(&lv, &f.nnf, &mut style_est);
        lv.set_target_style(&style_est);
        let key = RngKey {
            seed: params.seed,
            level: l as u64,
            step: 1,
        };
        let c = run_level(&mut lv, &mut f, &mut style_est, params, key, &mut progress);
        em_iterations.push(c.em);
        retrieval_rounds.push(c.retrieval_rounds);
        if l == 0 {
            if params.extra_pass_3x3 {
                drop(lv);
                let mut lv3 = Level::new(3, &src_pyr[0], &mut tgt_pyr[0], quant, scale, ns);
                lv3.set_target_style(&style_est);
                let key3 = RngKey { step: 2, ..key };
                let c = run_level(
                    &mut lv3,
                    &mut f,
                    &mut style_est,
                    params,
                    key3,
                    &mut progress,
                );
                em_iterations.push(c.em);
                retrieval_rounds.push(c.retrieval_rounds);
                f.recompute_errors(&lv3);
            } else {
                f.recompute_errors(&lv);
            }
        }
        level_seconds.push(t0.elapsed().as_secs_f64());
        field = Some(f);
    }
    let f = field.expect("at least one level");
    let mut counts = vec![0u32; sw * sh];
    for s in &f.nnf {
        counts[s[1] as usize * sw + s[0] as usize] += 1;
    }
    let used = counts.iter().filter(|&&c| c > 0).count();
    let energy: f64 = f.err.iter().map(|&e| e as f64).sum();
    let stats = StylitStats {
        levels: nl,
        mean_patch_error: energy / (tw * th) as f64,
        patch_energy: energy,
        max_reuse: counts.iter().copied().max().unwrap_or(0),
        source_coverage: used as f64 / (sw * sh) as f64,
        level_seconds,
        em_iterations,
        retrieval_rounds,
        usage: params.output_usage.then_some(counts),
    };
    let error = params
        .output_error
        .then(|| Raster::from_data("error", tw, th, 1, f.err.clone()))
        .transpose()?;
    let nnf = params.output_nnf.then(|| Nnf {
        width: tw,
        height: th,
        data: f.nnf.clone(),
    });
    Ok(StylitOutput {
        image: Raster::from_data("image", tw, th, ns, style_est)?,
        nnf,
        error,
        stats,
    })
}

/// The starting field of level `l`: random at the coarsest, else the coarser field upsampled
/// (each coarse match `s` seeds its 2×2 block with `2s + offset`).
fn initial_field(lv: &Level, prev: Option<Field>, seed: u64, l: usize) -> Field {
    let (ltw, lth) = (lv.tw, lv.th);
    let nnf: Vec<[i32; 2]> = match prev {
        None => {
            let mut rng = tiles::tile_rng(&[seed, l as u64, 0x1417]);
            (0..ltw * lth)
                .map(|_| {
                    [
                        rng.gen_range(0..lv.sw as i32),
                        rng.gen_range(0..lv.sh as i32),
                    ]
                })
                .collect()
        }
        Some(prev) => (0..ltw * lth)
            .map(|i| {
                let (x, y) = (i % ltw, i / ltw);
                let px = (x / 2).min(prev.w - 1);
                let py = (y / 2).min(prev.h - 1);
                let s = prev.nnf[py * prev.w + px];
                lv.clamp_src(2 * s[0] + (x % 2) as i32, 2 * s[1] + (y % 2) as i32)
            })
            .collect(),
    };
    Field {
        w: ltw,
        h: lth,
        nnf,
        err: vec![0.0; ltw * lth],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Retrieval of one search step onto a target 2.7× the source: all of it is covered by
    /// accepted reverse claims (no fallback), a source patch covers at most one target per
    /// round, and every stored error is the patch distance of the stored match.
    #[test]
    fn retrieval_covers_every_target_by_rounds_alone() {
        let (sw, sh, tw, th) = (30, 30, 40, 60);
        let ramp = |w: usize, h: usize| {
            Raster::from_fn(w, h, 2, |x, y, p| {
                p[0] = x as f32 / w as f32;
                p[1] = y as f32 / h as f32;
            })
        };
        let style = Raster::from_fn(sw, sh, 3, |x, y, p| {
            let v = ((x * 7 + y * 13) % 17) as f32 / 17.0;
            p.copy_from_slice(&[v, 1.0 - v, (x % 5) as f32 / 5.0]);
        });
        let guides = [GuidePair {
            source: ramp(sw, sh),
            target: ramp(tw, th),
            weight: 2.0,
        }];
        let params = StylitParams::default();
        let prep = prepare(std::slice::from_ref(&style), &guides, &params).unwrap();
        let src = prep.src;
        let mut tgt = prep.tgt;
        let mut lv = Level::new(5, &src, &mut tgt, &prep.quant, &prep.scale, 3);
        let mut f = initial_field(&lv, None, 3, 0);
        let mut st = vec![0.0; tw * th * 3];
        vote::vote(&lv, &f.nnf, &mut st);
        lv.set_target_style(&st);
        f.recompute_errors(&lv);
        let key = RngKey {
            seed: 3,
            level: 0,
            step: 1,
        };
        let rep = retrieval::retrieve(&lv, &mut f, None, 4, key);
        assert_eq!(rep.accepted.len(), rep.rounds);
        assert_eq!(
            rep.accepted.iter().sum::<usize>(),
            tw * th,
            "{:?}",
            rep.accepted
        );
        assert!(
            rep.rounds >= (tw * th).div_ceil(sw * sh),
            "{} rounds",
            rep.rounds
        );
        assert!(rep.accepted.iter().all(|&a| a >= 1 && a <= sw * sh));
        let mut usage = vec![0usize; sw * sh];
        for (t, s) in f.nnf.iter().enumerate() {
            usage[s[1] as usize * sw + s[0] as usize] += 1;
            let tp = [(t % tw) as i32, (t / tw) as i32];
            assert_eq!(f.err[t], lv.ssd(tp, *s, f32::INFINITY), "target {t}");
        }
        assert!(usage.iter().all(|&u| u <= rep.rounds));
    }
}
