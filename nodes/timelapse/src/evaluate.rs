//! Evaluation of a cleaned video against the generator's ground truth (used by the
//! tests and the `clean_report` example).

use crate::error::{Result, TimelapseError};
use crate::lab::{lab8_distance, lab8_from_rgb};
use crate::metrics::psnr;
use inkgraph_raster::Raster;

/// Figures of one cleaned video against the clean ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// PSNR over all frames (dB).
    pub psnr_all: f64,
    /// PSNR over the frames of the still runs (keyframes) (dB).
    pub psnr_keyframes: f64,
    /// Fraction of occluder pixels (over all frames, counting only those where the
    /// observed occluder colour is farther than `survive_lab` Lab8 units from the ground
    /// truth) whose cleaned colour is within `survive_lab` of the observed occluder colour
    /// and farther than `survive_lab` from the truth: the hand is still visible there.
    pub occluder_survival: f64,
    /// Fraction of the same occluder pixels whose cleaned colour is farther than
    /// `survive_lab` from the truth for any reason. Besides surviving hand pixels this
    /// counts paint laid down under the hand that is not visible yet (the cleaning shows
    /// the colour from before the occlusion): a lag, not an occluder.
    pub occluded_wrong: f64,
    /// Number of occluder pixel-frames counted.
    pub occluder_pixels: usize,
}

/// Compares `cleaned` with `truth` frame by frame; `occluders[t]` is the occluder mask of
/// frame `t`, `observed[t]` the input, `still_runs` the keyframe runs.
pub fn evaluate(
    cleaned: &[Raster],
    truth: &[Raster],
    observed: &[Raster],
    occluders: &[Vec<bool>],
    still_runs: &[(usize, usize)],
    survive_lab: f32,
) -> Result<Evaluation> {
    let n = cleaned.len();
    if truth.len() != n || observed.len() != n || occluders.len() != n || n == 0 {
        return Err(TimelapseError::Inconsistent {
            what: format!(
                "evaluate: {} cleaned, {} truth, {} observed, {} masks",
                n,
                truth.len(),
                observed.len(),
                occluders.len()
            ),
        });
    }
    let cat = |fs: &mut dyn Iterator<Item = &Raster>| {
        fs.flat_map(|f| f.data.iter().copied())
            .collect::<Vec<f32>>()
    };
    let psnr_all = psnr(&cat(&mut cleaned.iter()), &cat(&mut truth.iter()));
    let is_key = |t: usize| still_runs.iter().any(|&(s, e)| s <= t && t <= e);
    let psnr_keyframes = psnr(
        &cat(&mut cleaned
            .iter()
            .enumerate()
            .filter(|(t, _)| is_key(*t))
            .map(|x| x.1)),
        &cat(&mut truth
            .iter()
            .enumerate()
            .filter(|(t, _)| is_key(*t))
            .map(|x| x.1)),
    );
    let (mut total, mut survived, mut wrong) = (0usize, 0usize, 0usize);
    for t in 0..n {
        for (p, &occ) in occluders[t].iter().enumerate() {
            if !occ {
                continue;
            }
            let gt = lab8_from_rgb(truth[t].px::<3>(p));
            let ob = lab8_from_rgb(observed[t].px::<3>(p));
            if lab8_distance(ob, gt) <= survive_lab {
                continue; // occluder indistinguishable from the canvas here
            }
            total += 1;
            let cl = lab8_from_rgb(cleaned[t].px::<3>(p));
            if lab8_distance(cl, gt) > survive_lab {
                wrong += 1;
                if lab8_distance(cl, ob) <= survive_lab {
                    survived += 1;
                }
            }
        }
    }
    Ok(Evaluation {
        psnr_all,
        psnr_keyframes,
        occluder_survival: survived as f64 / total.max(1) as f64,
        occluded_wrong: wrong as f64 / total.max(1) as f64,
        occluder_pixels: total,
    })
}
