//! The run report's pictures of custom values: a few layers of a
//! `LayerStack` (RGBA, shown over a checkerboard by the report) and a
//! shaded front view of a `Relief` mesh.

use inkgraph_graph::{Image, Registry, Value};
use inkgraph_relief as rl;

use crate::relief::{Relief, RELIEF};
use crate::timelapse::layers::{layer_images, Layers, LAYERS};

/// Layers shown per stack.
pub const LAYERS_SHOWN: usize = 4;

/// Indices of the (up to) `k` layers covering the most pixels, in painting
/// order; ties go to the earlier layer.
pub fn largest_layers(pixel_counts: &[usize], k: usize) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..pixel_counts.len())
        .filter(|&i| pixel_counts[i] > 0)
        .collect();
    idx.sort_by(|&a, &b| pixel_counts[b].cmp(&pixel_counts[a]).then(a.cmp(&b)));
    idx.truncate(k);
    idx.sort_unstable();
    idx
}

/// The largest layers of a stack: `_layer{i}` (PD RGBA) or `_layer{i}_R`
/// (Kubelka-Munk reflectance).
fn layers_preview(v: &Value) -> Vec<(String, Image)> {
    let Some(l) = v.custom::<Layers>() else {
        return vec![];
    };
    let counts: Vec<usize> = (0..l.stack.len())
        .map(|i| l.stack.layer(i).map_or(0, |s| s.pixel_count()))
        .collect();
    let mut out = Vec::new();
    for i in largest_layers(&counts, LAYERS_SHOWN) {
        if let Ok(imgs) = layer_images(&l.stack, i) {
            if let Some((suffix, img)) = imgs.into_iter().next() {
                out.push((format!("_layer{i:05}{suffix}"), img));
            }
        }
    }
    out
}

/// Front view of a relief, shaded, light from the upper left.
fn relief_preview(v: &Value) -> Vec<(String, Image)> {
    let Some(r) = v.custom::<Relief>() else {
        return vec![];
    };
    let img = rl::render::render(
        &r.mesh,
        rl::render::View::Front,
        [-0.4, 0.5, 0.8],
        256,
        None,
    );
    vec![(
        "_render".to_string(),
        crate::convert::image_u8_from_raster(&img),
    )]
}

pub fn register(reg: &mut Registry) {
    reg.register_preview(LAYERS.0, layers_preview)
        .register_preview(RELIEF.0, relief_preview);
}

#[cfg(test)]
mod tests {
    use super::largest_layers;

    #[test]
    fn largest_layers_are_the_biggest_in_painting_order() {
        assert_eq!(largest_layers(&[5, 0, 9, 9, 1, 7], 3), vec![2, 3, 5]);
        assert_eq!(largest_layers(&[0, 0, 3], 4), vec![2]);
        assert_eq!(largest_layers(&[2, 2, 2], 2), vec![0, 1]);
    }
}
