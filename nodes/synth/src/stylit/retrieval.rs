//! StyLit's uniform-usage NNF retrieval (Fišer et al. 2016, Sec. 5).
//!
//! Instead of letting every target patch pick its best source patch (which reuses a few source
//! patches and washes out the style), source patches are matched *in reverse* to the target.
//! Each round:
//! 1. every source patch finds its nearest still-uncovered target patch (a reverse PatchMatch
//!    over the source, restricted to uncovered targets);
//! 2. each uncovered target that some source patch found keeps its lowest-error claimant;
//! 3. these errors are sorted, a hyperbola is fitted and its knee point ([`super::knee`]) sets
//!    the error budget; the claims within the budget are accepted and cover their targets;
//! 4. all source patches are available again in the next round, which works on the targets
//!    left uncovered.
//!
//! The rounds repeat until every target patch is covered; there is no fallback. From the second
//! EM iteration of a level on, only the target patches near a pixel whose style changed by more
//! than ebsynth's stop threshold are retrieved again (the others keep their source patch), as
//! in the occupancy mode. At least one
//! claim is accepted per round (the knee index is ≥ 0, and after re-seating every source patch
//! points at an uncovered target), so the loop ends after at most `target pixels` rounds.
//!
//! Choices where the paper is silent:
//! - the reverse field starts, in round 1, from the inverse of the forward field of the
//!   previous EM iteration (each source patch takes its best forward claimant), others from a
//!   random uncovered target;
//! - ties between claimants of one target go to the lower source index, ties in the sorted
//!   errors to the lower target index (determinism);
//! - from round 2 on only the source patches whose target got covered (re-seated onto a random
//!   uncovered target) search again, with ⌈iters/2⌉ PatchMatch iterations: the others still hold
//!   their best uncovered target of the previous round, the uncovered set only shrank;
//! - each PatchMatch step of a source patch also tries one random uncovered target, so small
//!   leftover sets are found without scanning the whole target.

use super::knee::knee_index;
use super::level::Level;
use super::patchmatch::{Field, RngKey};
use super::tiles::{mix, phases, tile_rng, Tile};
use rand::Rng;
use rayon::prelude::*;

/// Per-step figures of the retrieval.
#[derive(Debug, Clone, Default)]
pub(crate) struct RetrievalReport {
    /// Rounds until every target patch was covered.
    pub rounds: usize,
    /// Target patches covered in each round (they sum to the retrieved target patches; read by
    /// the tests).
    #[cfg_attr(not(test), allow(dead_code))]
    pub accepted: Vec<usize>,
}

struct Reverse<'a, 'b> {
    lv: &'a Level<'b>,
    covered: &'a [bool],
    search: &'a [bool],
    uncovered: &'a [u32],
}

/// Replaces the forward NNF `f` by the StyLit retrieval, on the target patches where `active`
/// is true (all if `None`); the others keep their match (ebsynth's stop criterion, see
/// [`super::vote::active_mask`]).
pub(crate) fn retrieve(
    lv: &Level,
    f: &mut Field,
    active: Option<&[bool]>,
    pm_iters: usize,
    key: RngKey,
) -> RetrievalReport {
    let (tw, sw) = (lv.tw, lv.sw);
    let nt = tw * lv.th;
    let ns = sw * lv.sh;
    let mut rnnf = vec![[-1i32, -1]; ns];
    let mut best_err = vec![f32::INFINITY; ns];
    let is_active = |t: usize| active.is_none_or(|a| a[t]);
    for t in (0..nt).filter(|&t| is_active(t)) {
        let s = f.nnf[t];
        let si = s[1] as usize * sw + s[0] as usize;
        if f.err[t] < best_err[si] {
            best_err[si] = f.err[t];
            rnnf[si] = [(t % tw) as i32, (t / tw) as i32];
        }
    }
    let mut rerr = vec![f32::INFINITY; ns];
    let mut covered: Vec<bool> = (0..nt).map(|t| !is_active(t)).collect();
    let mut search = vec![true; ns];
    let mut uncovered: Vec<u32> = (0..nt as u32).filter(|&t| is_active(t as usize)).collect();
    let to_cover = uncovered.len();
    let mut claim: Vec<(f32, u32)> = vec![(f32::INFINITY, u32::MAX); nt];
    let mut round = 0usize;
    let mut accepted = Vec::new();
    while !uncovered.is_empty() {
        let mode = if round == 0 {
            Reseat::SearchAll
        } else {
            Reseat::SearchStale
        };
        reseat(
            lv,
            &mut rnnf,
            &mut rerr,
            &mut search,
            &covered,
            &uncovered,
            key,
            round,
            mode,
        );
        let ctx = Reverse {
            lv,
            covered: &covered,
            search: &search,
            uncovered: &uncovered,
        };
        let iters = if round == 0 {
            pm_iters
        } else {
            pm_iters.div_ceil(2)
        };
        reverse_patchmatch(&ctx, &mut rnnf, &mut rerr, iters, key, round);
        // Each uncovered target keeps its lowest-error claimant (lower source index on ties).
        for (si, (t, &e)) in rnnf.iter().zip(&rerr).enumerate() {
            let ti = t[1] as usize * tw + t[0] as usize;
            if !covered[ti] && e < claim[ti].0 {
                claim[ti] = (e, si as u32);
            }
        }
        let mut claims: Vec<(f32, u32)> = uncovered
            .iter()
            .filter(|&&ti| claim[ti as usize].1 != u32::MAX)
            .map(|&ti| (claim[ti as usize].0, ti))
            .collect();
        claims.par_sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let errs: Vec<f32> = claims.iter().map(|c| c.0).collect();
        let k = knee_index(&errs);
        accepted.push(k + 1);
        for &(e, ti) in &claims[..=k] {
            let ti = ti as usize;
            let si = claim[ti].1 as usize;
            covered[ti] = true;
            f.nnf[ti] = [(si % sw) as i32, (si / sw) as i32];
            f.err[ti] = e;
        }
        for &ti in &uncovered {
            claim[ti as usize] = (f32::INFINITY, u32::MAX);
        }
        uncovered.retain(|&t| !covered[t as usize]);
        round += 1;
    }
    debug_assert_eq!(accepted.iter().sum::<usize>(), to_cover);
    RetrievalReport {
        rounds: round,
        accepted,
    }
}

/// Which source patches search in a round.
#[derive(Clone, Copy, PartialEq)]
enum Reseat {
    /// Round 0: all.
    SearchAll,
    /// Later rounds: those whose target got covered (re-seated onto a random uncovered one).
    SearchStale,
}

/// Points every source patch whose target is covered (or unset) at a random uncovered target
/// and marks the patches that search this round (see [`Reseat`]); in round 0 every error is
/// recomputed (the target style changed since the forward field was measured).
#[allow(clippy::too_many_arguments)]
fn reseat(
    lv: &Level,
    rnnf: &mut [[i32; 2]],
    rerr: &mut [f32],
    search: &mut [bool],
    covered: &[bool],
    uncovered: &[u32],
    key: RngKey,
    round: usize,
    mode: Reseat,
) {
    let (tw, sw) = (lv.tw, lv.sw);
    let nu = uncovered.len() as u64;
    rnnf.par_iter_mut()
        .zip(rerr.par_iter_mut())
        .zip(search.par_iter_mut())
        .enumerate()
        .for_each(|(si, ((t, e), s))| {
            let stale = t[0] < 0 || covered[t[1] as usize * tw + t[0] as usize];
            if stale {
                let h =
                    mix(key.seed
                        ^ mix(key.level ^ mix(key.step ^ mix(round as u64 ^ mix(si as u64)))));
                let ti = uncovered[(h % nu) as usize] as usize;
                *t = [(ti % tw) as i32, (ti / tw) as i32];
            }
            *s = match mode {
                Reseat::SearchAll => true,
                Reseat::SearchStale => stale,
            };
            if *s || round == 0 {
                *e = lv.ssd(*t, [(si % sw) as i32, (si / sw) as i32], f32::INFINITY);
            }
        });
}

fn reverse_patchmatch(
    ctx: &Reverse,
    rnnf: &mut [[i32; 2]],
    rerr: &mut [f32],
    iters: usize,
    key: RngKey,
    round: usize,
) {
    let lv = ctx.lv;
    let ph = phases(lv.sw, lv.sh);
    for it in 0..iters {
        for (pi, tiles) in ph.iter().enumerate() {
            let g_nnf: &[[i32; 2]] = rnnf;
            let g_err: &[f32] = rerr;
            let outs: Vec<(Tile, Vec<[i32; 2]>, Vec<f32>)> = tiles
                .par_iter()
                .map(|t| {
                    let mut rng = tile_rng(&[
                        key.seed,
                        key.level,
                        key.step,
                        0xBEEF ^ round as u64,
                        it as u64,
                        pi as u64,
                        t.id as u64,
                    ]);
                    reverse_tile(ctx, g_nnf, g_err, *t, it, &mut rng)
                })
                .collect();
            for (t, n, e) in outs {
                let w = t.x1 - t.x0;
                for y in t.y0..t.y1 {
                    let l = (y - t.y0) * w;
                    rnnf[y * lv.sw + t.x0..y * lv.sw + t.x1].copy_from_slice(&n[l..l + w]);
                    rerr[y * lv.sw + t.x0..y * lv.sw + t.x1].copy_from_slice(&e[l..l + w]);
                }
            }
        }
    }
}

fn reverse_tile(
    ctx: &Reverse,
    g_nnf: &[[i32; 2]],
    g_err: &[f32],
    t: Tile,
    it: usize,
    rng: &mut impl Rng,
) -> (Tile, Vec<[i32; 2]>, Vec<f32>) {
    let lv = ctx.lv;
    let (sw, tw, th) = (lv.sw, lv.tw as i32, lv.th as i32);
    let w = t.x1 - t.x0;
    let mut nnf = Vec::with_capacity(t.area());
    let mut err = Vec::with_capacity(t.area());
    for y in t.y0..t.y1 {
        nnf.extend_from_slice(&g_nnf[y * sw + t.x0..y * sw + t.x1]);
        err.extend_from_slice(&g_err[y * sw + t.x0..y * sw + t.x1]);
    }
    let free = |c: [i32; 2]| -> bool {
        c[0] >= 0
            && c[1] >= 0
            && c[0] < tw
            && c[1] < th
            && !ctx.covered[(c[1] * tw + c[0]) as usize]
    };
    let forward = it & 1 == 0;
    let dir: i32 = if forward { 1 } else { -1 };
    let max_r = tw.max(th);
    let nu = ctx.uncovered.len();
    for k in 0..t.area() {
        let k = if forward { k } else { t.area() - 1 - k };
        let x = (t.x0 + k % w) as i32;
        let y = (t.y0 + k / w) as i32;
        let si = y as usize * sw + x as usize;
        if !ctx.search[si] {
            continue;
        }
        let sp = [x, y];
        let mut best = nnf[k];
        let mut best_err = err[k];
        let try_cand = |c: [i32; 2], best: &mut [i32; 2], best_err: &mut f32| {
            if c == *best || !free(c) {
                return;
            }
            let e = lv.ssd(c, sp, *best_err);
            if e < *best_err {
                *best = c;
                *best_err = e;
            }
        };
        for (dx, dy) in [(-dir, 0), (0, -dir)] {
            let (qx, qy) = (x + dx, y + dy);
            if !lv.valid_src(qx, qy) {
                continue;
            }
            let q = if t.contains(qx, qy) {
                nnf[t.local(qx, qy)]
            } else {
                g_nnf[qy as usize * sw + qx as usize]
            };
            if q[0] >= 0 {
                try_cand([q[0] - dx, q[1] - dy], &mut best, &mut best_err);
            }
        }
        let ti = ctx.uncovered[rng.gen_range(0..nu)] as i32;
        try_cand([ti % tw, ti / tw], &mut best, &mut best_err);
        let mut rad = max_r;
        while rad >= 1 {
            let cx = (best[0] + rng.gen_range(-rad..=rad)).clamp(0, tw - 1);
            let cy = (best[1] + rng.gen_range(-rad..=rad)).clamp(0, th - 1);
            try_cand([cx, cy], &mut best, &mut best_err);
            rad /= 2;
        }
        nnf[k] = best;
        err[k] = best_err;
    }
    (t, nnf, err)
}
