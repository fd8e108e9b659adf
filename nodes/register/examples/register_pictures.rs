//! Pictures of the dense registration and the n-way morph, as PNGs:
//!
//! ```text
//! cargo run --release -p inkgraph-register --example register_pictures [-- OUT_DIR]
//! ```
//!
//! - `dense_images.png`: fixed | moving | moving warped by the MRF field | |difference| ×4;
//! - `dense_fields.png`: the true field | the MRF field (Glocker) | the demons field, as a
//!   colour wheel (hue = direction, saturation = length / 8 px);
//! - `morph_strip.png`: the n-way morph of two images across w = 0, ¼, ½, ¾, 1, with the
//!   correspondences from the dense registration both ways.

use inkgraph_raster::Raster;
use inkgraph_register::dense::demons::{register_demons, DemonsParams};
use inkgraph_register::dense::synthetic::{smooth_field, textured_pair};
use inkgraph_register::dense::{register_dense, DenseParams};
use inkgraph_register::morph::{nway_morph, MorphParams};
use inkgraph_register::picture::{strip, to_rgb as grey_to_rgb, wheel};
use inkgraph_register::warp::{warp_by_field, WarpOptions};
use std::path::{Path, PathBuf};

fn save(dir: &Path, name: &str, r: &Raster) {
    let path = dir.join(name);
    r.to_dynamic().save(&path).expect("write PNG");
    println!("wrote {}", path.display());
}

fn main() {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "out/register".into()),
    );
    std::fs::create_dir_all(&dir).expect("create the output directory");
    let n = 256;
    let truth = smooth_field(n, n, 8.0, 5);
    let (fixed, moving, _) = textured_pair(n, n, &truth, 5);
    let mrf = register_dense(&fixed, &moving, None, &DenseParams::default()).unwrap();
    let demons = register_demons(&fixed, &moving, None, &DemonsParams::default()).unwrap();
    let warped = warp_by_field(&moving, None, &mrf, &WarpOptions::default())
        .unwrap()
        .image;
    let diff = Raster::from_fn(n, n, 1, |x, y, p| {
        p[0] = (4.0 * (fixed.get(x, y, 0) - warped.get(x, y, 0))).abs();
    });
    let images: Vec<Raster> = [&fixed, &moving, &warped, &diff].map(grey_to_rgb).to_vec();
    save(&dir, "dense_images.png", &strip(&images));
    let fields = [&truth, &mrf, &demons].map(|f| wheel(f, 8.0)).to_vec();
    save(&dir, "dense_fields.png", &strip(&fields));

    // Morph between the scene and a strongly warped copy of it.
    let big = smooth_field(n, n, 14.0, 9);
    let (b, a, _) = textured_pair(n, n, &big, 9);
    let ab = register_dense(&a, &b, None, &DenseParams::default()).unwrap();
    let ba = register_dense(&b, &a, None, &DenseParams::default()).unwrap();
    let table = vec![vec![None, Some(ab)], vec![Some(ba), None]];
    let frames: Vec<Raster> = [0.0, 0.25, 0.5, 0.75, 1.0]
        .iter()
        .map(|&t| {
            let m = nway_morph(
                &[a.clone(), b.clone()],
                &table,
                &[1.0 - t, t],
                &MorphParams::default(),
            );
            grey_to_rgb(&m.unwrap())
        })
        .collect();
    save(&dir, "morph_strip.png", &strip(&frames));
}
