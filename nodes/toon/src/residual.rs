//! The residual elastic deformation P_r of ToonSynth §3.1: "rectify the frame by removing
//! P_d, then register it elastically to the template", here by the dense deformable
//! registration of Glocker et al. 2008 (`inkgraph_register::dense`), per layer, so the
//! residual field has one layer per puppet layer (Fig. 3).

use inkgraph_raster::Raster;
use inkgraph_register::dense::{register_dense, DenseParams};

use crate::puppet::PuppetLayer;
use crate::synthesis::reg_err;
use crate::ToonError;

/// Grey over white of `img` (RGB or RGBA) weighted by `cover(pixel)`, cropped to `b =
/// (x0, y0, x1, y1)`.
fn grey_crop(
    img: &Raster,
    cover: impl Fn(usize) -> f32,
    b: (usize, usize, usize, usize),
) -> Raster {
    let (x0, y0, x1, y1) = b;
    let mut out = Raster::new(x1 - x0, y1 - y0, 1);
    for y in y0..y1 {
        for x in x0..x1 {
            let i = y * img.width + x;
            let px = &img.data[i * img.channels..i * img.channels + 3];
            let a = cover(i);
            out.data[(y - y0) * (x1 - x0) + x - x0] =
                a * (0.299 * px[0] + 0.587 * px[1] + 0.114 * px[2]) + 1.0 - a;
        }
    }
    out
}

/// The bounding box of `mask` (> 0.5) grown by `margin`, clamped to the raster.
fn bbox(mask: &Raster, margin: usize) -> Option<(usize, usize, usize, usize)> {
    let w = mask.width;
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, &m) in mask.data.iter().enumerate() {
        if m > 0.5 {
            let (x, y) = (i % w, i / w);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
        }
    }
    (x1 > 0).then(|| {
        (
            x0.saturating_sub(margin),
            y0.saturating_sub(margin),
            (x1 + margin).min(w),
            (y1 + margin).min(mask.height),
        )
    })
}

/// P_r of one layer at its rest vertices: the template layer (`template` inside `mask`)
/// registered onto the frame's rectified layer (`rectified`, RGBA with the coverage in
/// alpha) on the layer's bounding box plus 8 px, counting the pixels either shows (so the
/// outlines of both are in) except where layers in front hide the frame's (`hidden`, the
/// front layers' coverage carried to rest space). Zero
/// where the frame shows too little of the layer to register (under 16 px a side).
pub fn residual(
    l: &PuppetLayer,
    rectified: &Raster,
    hidden: &Raster,
    template: &Raster,
    mask: &Raster,
) -> Result<Vec<[f64; 2]>, ToonError> {
    let zero = vec![[0.0; 2]; l.rest.len()];
    let Some(b) = bbox(mask, 8) else {
        return Ok(zero);
    };
    if b.2 < b.0 + 16 || b.3 < b.1 + 16 {
        return Ok(zero);
    }
    let alpha = |i: usize| {
        if template.channels == 4 {
            template.data[i * 4 + 3]
        } else {
            1.0
        }
    };
    let fixed = grey_crop(template, |i| mask.data[i] * alpha(i), b);
    let moving = grey_crop(rectified, |i| rectified.data[i * 4 + 3], b);
    let both = |i: usize| {
        f32::from((mask.data[i] > 0.5 || rectified.data[i * 4 + 3] > 0.5) && hidden.data[i] < 0.5)
    };
    let mut weight = Raster::new(fixed.width, fixed.height, 1);
    for y in b.1..b.3 {
        for x in b.0..b.2 {
            weight.data[(y - b.1) * fixed.width + x - b.0] = both(y * mask.width + x);
        }
    }
    if weight.data.iter().all(|&v| v == 0.0) {
        return Ok(zero);
    }
    let field = register_dense(&fixed, &moving, Some(&weight), &DenseParams::default())
        .map_err(|e| reg_err(&format!("layers.{}", l.name), e))?;
    Ok(l.rest
        .iter()
        .map(|v| {
            let d = field.sample((v[0] - b.0 as f64) as f32, (v[1] - b.1 as f64) as f32);
            [d[0] as f64, d[1] as f64]
        })
        .collect())
}
