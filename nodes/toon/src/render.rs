//! Drawing a posed puppet: each layer's part of the texture warped from its rest mesh to
//! its posed mesh (backward mapping, bilinear), composited back to front; and the
//! segmentation labels G_seg needs (ToonSynth §3.2: "one colour per layer").

use inkgraph_raster::Raster;
use inkgraph_register::warp::{warp_by_mesh, Outside, TriMesh, WarpOptions, Warped};

use crate::puppet::Puppet;
use crate::ToonError;

/// A posed puppet's picture: straight RGBA and, per pixel, the index of the front-most
/// layer covering it more than half (`0` = background, layer `k` is `k + 1`).
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    pub rgba: Raster,
    pub labels: Vec<u8>,
}

fn register_err(layer: &str, e: inkgraph_register::RegisterError) -> ToonError {
    ToonError::Param {
        param: format!("layers.{layer}"),
        detail: e.to_string(),
    }
}

/// Layer `k` of `puppet` alone, its vertices at `pos`: colour and coverage. `mask`
/// restricts the texture to the layer (an RGBA texture without one carries its coverage
/// in alpha).
pub fn warp_layer(
    puppet: &Puppet,
    k: usize,
    texture: &Raster,
    mask: Option<&Raster>,
    pos: &[[f64; 2]],
    width: usize,
    height: usize,
) -> Result<Warped, ToonError> {
    let layer = &puppet.layers[k];
    let opts = WarpOptions {
        alpha: (texture.channels == 4).then_some(3),
        outside: Outside::Transparent,
        ..Default::default()
    };
    let mesh = TriMesh {
        positions: layer.rest.clone(),
        triangles: layer.triangles.clone(),
    };
    warp_by_mesh(texture, mask, &mesh, pos, width, height, &opts)
        .map_err(|e| register_err(&layer.name, e))
}

/// Renders `puppet` with its layers' vertices at `posed` (as [`Puppet::skin`] gives),
/// reading colours from `texture` (RGBA) and each layer's `masks` entry (1 channel, in the
/// puppet's back-to-front layer order), into a `width × height` picture.
pub fn render(
    puppet: &Puppet,
    texture: &Raster,
    masks: &[Raster],
    posed: &[Vec<[f64; 2]>],
    width: usize,
    height: usize,
) -> Result<Rendered, ToonError> {
    let sources: Vec<(&Raster, Option<&Raster>)> =
        masks.iter().map(|m| (texture, Some(m))).collect();
    render_sources(puppet, &sources, posed, width, height)
}

/// [`render`] with each layer's own colour source: a texture and an optional mask.
pub fn render_sources(
    puppet: &Puppet,
    sources: &[(&Raster, Option<&Raster>)],
    posed: &[Vec<[f64; 2]>],
    width: usize,
    height: usize,
) -> Result<Rendered, ToonError> {
    if sources.len() != puppet.layers.len() || posed.len() != puppet.layers.len() {
        return Err(ToonError::Param {
            param: "layers".into(),
            detail: format!(
                "{} layers, {} colour sources, {} posed meshes",
                puppet.layers.len(),
                sources.len(),
                posed.len()
            ),
        });
    }
    let n = width * height;
    let (mut pre, mut alpha, mut labels) = (vec![0.0f32; n * 3], vec![0.0f32; n], vec![0u8; n]);
    for (k, pos) in posed.iter().enumerate() {
        let w = warp_layer(puppet, k, sources[k].0, sources[k].1, pos, width, height)?;
        for i in 0..n {
            let c = w.coverage.data[i];
            if c <= 0.0 {
                continue;
            }
            for ch in 0..3 {
                pre[i * 3 + ch] =
                    c * w.image.data[i * w.image.channels + ch] + (1.0 - c) * pre[i * 3 + ch];
            }
            alpha[i] = c + (1.0 - c) * alpha[i];
            if c > 0.5 {
                labels[i] = (k + 1).min(255) as u8;
            }
        }
    }
    let mut rgba = Raster::new(width, height, 4);
    for i in 0..n {
        let a = alpha[i];
        let px = &mut rgba.data[i * 4..i * 4 + 4];
        if a > 0.0 {
            for ch in 0..3 {
                px[ch] = (pre[i * 3 + ch] / a).clamp(0.0, 1.0);
            }
        }
        px[3] = a;
    }
    Ok(Rendered { rgba, labels })
}
