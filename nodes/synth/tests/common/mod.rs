#![allow(dead_code)]
use inkgraph_synth::*;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// Uniform random noise image.
pub fn noise(w: usize, h: usize, c: usize, seed: u64) -> Raster {
    let mut rng = Pcg64::seed_from_u64(seed);
    Raster::from_fn(w, h, c, |_, _, px| {
        for v in px.iter_mut() {
            *v = rng.gen::<f32>();
        }
    })
}

/// Smooth colour texture: blurred noise plus gradients.
pub fn smooth_texture(w: usize, h: usize, seed: u64) -> Raster {
    let n = gaussian_blur(&noise(w, h, 3, seed), 1.5).unwrap();
    Raster::from_fn(w, h, 3, |x, y, px| {
        let q = n.pixel(x, y);
        px[0] = 0.3 + 0.4 * (q[0] - 0.5) * 4.0 + 0.3 * x as f32 / w as f32;
        px[1] = 0.5 + 0.4 * (q[1] - 0.5) * 4.0;
        px[2] = 0.3 + 0.4 * (q[2] - 0.5) * 4.0 + 0.3 * y as f32 / h as f32;
        for v in px.iter_mut() {
            *v = v.clamp(0.0, 1.0);
        }
    })
}

/// Two-channel positional guide (x/w, y/h).
pub fn position_guide(w: usize, h: usize) -> Raster {
    Raster::from_fn(w, h, 2, |x, y, px| {
        px[0] = x as f32 / w as f32;
        px[1] = y as f32 / h as f32;
    })
}

/// Where a real-data test finds `sub` (e.g. `stylit/texbynum`) under the shared data folder
/// named by `var` (the value of `INKGRAPH_SHARED_DATA`): `Ok(None)` when the variable is unset
/// (a fresh clone: the test skips), `Err` when it is set but `sub` is not there (CI: the test
/// fails).
pub fn resolve_shared(
    var: Option<std::ffi::OsString>,
    sub: &str,
) -> Result<Option<std::path::PathBuf>, String> {
    let Some(root) = var else {
        return Ok(None);
    };
    let dir = std::path::PathBuf::from(root).join(sub);
    if dir.is_dir() {
        Ok(Some(dir))
    } else {
        Err(format!(
            "INKGRAPH_SHARED_DATA is set but {} is not a directory",
            dir.display()
        ))
    }
}

/// The shared data folder `sub` for a real-data test: `None` (printing that the test skips)
/// when `INKGRAPH_SHARED_DATA` is unset; panics when it is set but `sub` is missing.
pub fn shared_data(test: &str, sub: &str) -> Option<std::path::PathBuf> {
    match resolve_shared(std::env::var_os("INKGRAPH_SHARED_DATA"), sub) {
        Ok(Some(d)) => Some(d),
        Ok(None) => {
            eprintln!("{test}: SKIPPED, INKGRAPH_SHARED_DATA is unset (needs {sub})");
            None
        }
        Err(e) => panic!("{test}: {e}"),
    }
}
