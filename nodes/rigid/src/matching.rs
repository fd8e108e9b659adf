//! Source–target sub-sequence matching (thesis ch. 5 §5.2): every analysed source
//! sub-sequence under every augmentation is compared with a target sub-sequence by Diff
//! (Eq. 3); the K nearest are kept with weights ∝ 1/Diff, and the damping ξ (Eq. 10).

use serde::Serialize;

use crate::analysis::Analysed;
use crate::augment::Augment;
use crate::subseq::{common_steps, descriptor, diff, half_lengths, subsequences, Lambdas, SubSeq};
use crate::trajectory::Trajectory;

/// Matching parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct MatchParams {
    /// Neighbours K. Default value: 3.
    pub k: usize,
    /// Samples N after arc-length resampling. Default value: 20.
    pub n: usize,
    pub lambdas: Lambdas,
    /// Largest ξ (the paper's ξ = Σv_s/Σv_t is unbounded; 1 makes it a damping only).
    /// Default value: 1.
    pub xi_max: f64,
    /// Whether to damp at all. Default value: true.
    pub damping: bool,
}

impl Default for MatchParams {
    fn default() -> Self {
        MatchParams {
            k: 3,
            n: 20,
            lambdas: Lambdas::default(),
            xi_max: 1.0,
            damping: true,
        }
    }
}

/// One matched neighbour of a target sub-sequence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Neighbour {
    pub source: usize,
    pub body: usize,
    /// The source sub-sequence's key frame and range.
    pub key: usize,
    pub start: usize,
    pub end: usize,
    pub gamma: f64,
    pub rho: f64,
    pub flip: bool,
    pub diff: f64,
    pub weight: f64,
    /// ξ of this neighbour (1 without damping).
    pub xi: f64,
}

impl Neighbour {
    /// The augmentation it was seen through.
    pub fn augment(&self) -> Augment {
        Augment {
            gamma: self.gamma,
            rho: self.rho,
            flip: self.flip,
        }
    }

    /// Its sub-sequence.
    pub fn sub(&self) -> SubSeq {
        SubSeq {
            body: self.body,
            key: self.key,
            start: self.start,
            end: self.end,
            event: true,
        }
    }
}

/// The source sub-sequences that hold at least one analysed exemplar.
pub fn source_subsequences(sources: &[Trajectory], analysed: &[Analysed]) -> Vec<(usize, SubSeq)> {
    let mut out = Vec::new();
    for (si, s) in sources.iter().enumerate() {
        for b in 0..s.bodies() {
            for sub in subsequences(s, b) {
                if analysed
                    .iter()
                    .any(|a| a.source == si && a.body == b && sub.contains(a.frame))
                {
                    out.push((si, sub));
                }
            }
        }
    }
    out
}

/// ξ = Σv_s / Σv_t (Eq. 10), at most `xi_max`; a target at rest (Σv_t = 0) is not damped
/// (ξ = `xi_max`, there is no speed to compare with).
pub fn xi(source_speed: f64, target_speed: f64, p: &MatchParams) -> f64 {
    if !p.damping {
        return 1.0;
    }
    if target_speed <= 1e-9 {
        return p.xi_max;
    }
    (source_speed / target_speed).min(p.xi_max)
}

/// The K nearest (source sub-sequence, augmentation) pairs of target sub-sequence `tsub`
/// (ties by enumeration order), weights ∝ 1/Diff (a zero Diff takes all the weight).
pub fn neighbours(
    target: &Trajectory,
    tsub: &SubSeq,
    sources: &[Trajectory],
    subs: &[(usize, SubSeq)],
    augs: &[Augment],
    p: &MatchParams,
) -> Vec<Neighbour> {
    let symmetry = target.scene.bodies[tsub.body].symmetry();
    let th = half_lengths(target, tsub);
    let mut all = Vec::new();
    for (si, ssub) in subs {
        let src = &sources[*si];
        let sh = half_lengths(src, ssub);
        for a in augs {
            let steps = common_steps([sh[0] * a.rho, sh[1] * a.rho], th, p.n);
            let dt = descriptor(target, tsub, p.n, steps);
            let ds = a.descriptor(&descriptor(
                src,
                ssub,
                p.n,
                [steps[0] / a.rho, steps[1] / a.rho],
            ));
            let d = diff(&ds, &dt, &p.lambdas, symmetry);
            let x = xi(ds.mean_speed, dt.mean_speed, p);
            all.push(Neighbour {
                source: *si,
                body: ssub.body,
                key: ssub.key,
                start: ssub.start,
                end: ssub.end,
                gamma: a.gamma,
                rho: a.rho,
                flip: a.flip,
                diff: d,
                weight: 0.0,
                xi: x,
            });
        }
    }
    all.sort_by(|x, y| x.diff.total_cmp(&y.diff));
    all.truncate(p.k.max(1));
    let zero = all.iter().any(|n| n.diff <= 1e-12);
    let inv: Vec<f64> = all
        .iter()
        .map(|n| {
            if zero {
                (n.diff <= 1e-12) as u8 as f64
            } else {
                1.0 / n.diff
            }
        })
        .collect();
    let sum: f64 = inv.iter().sum();
    for (n, w) in all.iter_mut().zip(inv) {
        n.weight = w / sum;
    }
    all
}

/// The source frame corresponding to target frame `f`: the signed offset from the key
/// scaled by the ratio of the halves' frame counts, clamped to the source sub-sequence.
pub fn source_frame(tsub: &SubSeq, ssub: &SubSeq, f: usize) -> usize {
    let tau = f as f64 - tsub.key as f64;
    let (t_half, s_half) = if tau < 0.0 {
        (tsub.key - tsub.start, ssub.key - ssub.start)
    } else {
        (tsub.end - tsub.key, ssub.end - ssub.key)
    };
    let ts = if t_half == 0 {
        0.0
    } else {
        tau * s_half as f64 / t_half as f64
    };
    (ssub.key as f64 + ts)
        .round()
        .clamp(ssub.start as f64, ssub.end as f64) as usize
}

/// The analysed exemplar of (`source`, `body`) nearest to `frame`, preferring those in
/// `sub` (sparse exemplars: the nearest drawn frame stands in).
pub fn nearest_exemplar(
    analysed: &[Analysed],
    source: usize,
    sub: &SubSeq,
    frame: usize,
) -> Option<usize> {
    let dist = |a: &Analysed| (a.frame as i64 - frame as i64).unsigned_abs();
    let mine = |a: &Analysed| a.source == source && a.body == sub.body;
    (0..analysed.len())
        .filter(|&i| mine(&analysed[i]))
        .min_by_key(|&i| (!sub.contains(analysed[i].frame), dist(&analysed[i]), i))
}
