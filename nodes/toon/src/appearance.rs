//! Appearance synthesis (ToonSynth §3.2, Fig. 9): StyLit (Fišer et al. 2016) from the
//! stylized source frames onto the target frame, guided by
//! - G_seg, one colour per layer (§3.2; the semantic details the paper also paints, eyes
//!   and mouth, are not separate layers here), weight 2;
//! - G_app, the source frames' own colours P_t and the target's blended colours P̂_t, each
//!   smoothed by the joint bilateral filter over the joint domain G_seg (σ_space 5,
//!   σ_intensity 1: §4), weight 1. More smoothing frees the synthesis and gives more
//!   temporal flicker.
//!
//! The exemplar is the voted source frame with the largest weight (or several, side by
//! side).

use inkgraph_raster::Raster;
use inkgraph_synth::{
    joint_bilateral, label_color_guide, stylit, BilateralParams, GuidePair, StylitParams,
};

use crate::render::Rendered;
use crate::ToonError;

/// Appearance parameters; the defaults are the paper's.
#[derive(Debug, Clone, PartialEq)]
pub struct AppearanceParams {
    pub seg_weight: f32,
    pub app_weight: f32,
    /// The joint bilateral smoothing of G_app (its strength controls temporal coherence).
    pub smoothing: BilateralParams,
    /// How many voted source frames (the heaviest first) form the exemplar, side by side.
    /// Default value: 1.
    pub exemplars: usize,
    pub stylit: StylitParams,
}

impl Default for AppearanceParams {
    fn default() -> Self {
        AppearanceParams {
            seg_weight: 2.0,
            app_weight: 1.0,
            smoothing: BilateralParams::default(),
            exemplars: 1,
            stylit: StylitParams::default(),
        }
    }
}

fn synth_err(e: inkgraph_synth::SynthError) -> ToonError {
    ToonError::Param {
        param: "appearance".into(),
        detail: e.to_string(),
    }
}

/// RGB over white of an RGBA picture.
pub fn over_white(img: &Raster) -> Raster {
    let mut out = Raster::new(img.width, img.height, 3);
    for (o, px) in out
        .data
        .chunks_exact_mut(3)
        .zip(img.data.chunks_exact(img.channels))
    {
        let a = if img.channels == 4 { px[3] } else { 1.0 };
        for c in 0..3 {
            o[c] = a * px[c] + 1.0 - a;
        }
    }
    out
}

/// G_seg and G_app of a rendered frame.
pub fn guides(r: &Rendered, smoothing: &BilateralParams) -> Result<(Raster, Raster), ToonError> {
    let labels: Vec<u32> = r.labels.iter().map(|&l| l as u32).collect();
    let seg = label_color_guide(&labels, r.rgba.width, r.rgba.height).map_err(synth_err)?;
    let app = joint_bilateral(&over_white(&r.rgba), &seg, smoothing).map_err(synth_err)?;
    Ok((seg, app))
}

/// Images side by side (same height).
fn side_by_side(parts: &[&Raster]) -> Raster {
    let (h, c) = (parts[0].height, parts[0].channels);
    let w: usize = parts.iter().map(|p| p.width).sum();
    let mut out = Raster::new(w, h, c);
    let mut x0 = 0;
    for p in parts {
        for y in 0..h {
            let dst = (y * w + x0) * c;
            out.data[dst..dst + p.width * c]
                .copy_from_slice(&p.data[y * p.width * c..(y + 1) * p.width * c]);
        }
        x0 += p.width;
    }
    out
}

/// The target frame's appearance: StyLit from `sources` (the voted exemplar frames and
/// their weights) onto `target` (the synthesized frame with its blended colours), keeping
/// the target's coverage as alpha.
pub fn synthesize(
    sources: &[(&Rendered, f64)],
    target: &Rendered,
    p: &AppearanceParams,
) -> Result<Raster, ToonError> {
    if sources.is_empty() {
        return Err(ToonError::Frames {
            input: "sources".into(),
            detail: "no exemplar frame to copy from".into(),
        });
    }
    let mut order: Vec<usize> = (0..sources.len()).collect();
    order.sort_by(|&a, &b| sources[b].1.total_cmp(&sources[a].1).then(a.cmp(&b)));
    order.truncate(p.exemplars.max(1));
    let (mut styles, mut segs, mut apps) = (vec![], vec![], vec![]);
    for &i in &order {
        let (seg, app) = guides(sources[i].0, &p.smoothing)?;
        styles.push(over_white(&sources[i].0.rgba));
        segs.push(seg);
        apps.push(app);
    }
    let refs = |v: &Vec<Raster>| side_by_side(&v.iter().collect::<Vec<_>>());
    let (tseg, tapp) = guides(target, &p.smoothing)?;
    let pairs = [
        GuidePair {
            source: refs(&segs),
            target: tseg,
            weight: p.seg_weight,
        },
        GuidePair {
            source: refs(&apps),
            target: tapp,
            weight: p.app_weight,
        },
    ];
    let out = stylit(&[refs(&styles)], &pairs, &p.stylit).map_err(synth_err)?;
    let mut rgba = Raster::new(target.rgba.width, target.rgba.height, 4);
    for (i, (o, s)) in rgba
        .data
        .chunks_exact_mut(4)
        .zip(out.image.data.chunks_exact(3))
        .enumerate()
    {
        o[..3].copy_from_slice(s);
        o[3] = target.rgba.data[i * 4 + 3];
    }
    Ok(rgba)
}
