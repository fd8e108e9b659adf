//! Pictures of the ARAP and quadratic registrations on generated pencil drawings:
//! the source drawing (red) over the target (grey) before and after registration, and the
//! deformed lattice over the target.
//!
//! `cargo run --release -p inkgraph-register --example registration_pictures -- OUT_DIR`

use inkgraph_raster::Filter;
use inkgraph_raster::Raster;
use inkgraph_register::arap::{self, ArapParams, Layer, RegisteredLattice};
use inkgraph_register::picture::{self, draw_edges, mesh_edges};
use inkgraph_register::quadratic::{self, QuadraticParams};
use inkgraph_register::synthetic::*;
use std::path::Path;

/// The deformed lattice of `reg` (its squares) over `canvas` (already ×2).
fn draw_lattice(canvas: &mut Raster, reg: &RegisteredLattice, colour: [f32; 3]) {
    let (rest, deformed, tris) = reg.mesh();
    let tris: Vec<[u32; 3]> = tris.iter().map(|t| t.map(|i| i as u32)).collect();
    draw_edges(canvas, deformed, &mesh_edges(rest, &tris, true), 2, colour);
}

fn overlay(target: &Raster, ink: &Raster) -> Raster {
    picture::overlay(target, ink, 2)
}

fn splat(source: &Raster, map: impl Fn(P) -> Option<P>) -> Raster {
    picture::splat(source, source.width, source.height, map)
}

fn save(img: &Raster, dir: &Path, name: &str) {
    let p = dir.join(name);
    img.to_dynamic().save(&p).expect("write PNG");
    println!("wrote {}", p.display());
}

fn main() {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/registration".into());
    let dir = Path::new(&dir);
    std::fs::create_dir_all(dir).expect("create the output folder");

    // Quadratic: a pencil square under squash/stretch, bend and twist.
    let q = quadratic_case(12);
    let reg = quadratic::register(
        &q.source,
        &q.mask,
        &q.target,
        &QuadraticParams::default(),
        &[],
    )
    .unwrap();
    save(&overlay(&q.target, &q.source), dir, "quadratic_before.png");
    let (mut warped, inv) = quadratic::warp(&q.source, &reg.d, Filter::Bilinear).unwrap();
    // Where D has no inverse (beyond its fold, far from the shape) there is no source ink.
    for &(x, y) in &inv.failed {
        warped.pixel_mut(x, y)[0] = 1.0;
    }
    save(&overlay(&q.target, &warped), dir, "quadratic_after.png");

    // ARAP: a doodle under a smooth bend.
    let a = arap_case(22, 256);
    let reg = arap::register(&a.source, &a.mask, &a.target, &ArapParams::default(), &[]).unwrap();
    save(&overlay(&a.target, &a.source), dir, "arap_before.png");
    save(
        &overlay(&a.target, &splat(&a.source, |p| reg.map(p))),
        dir,
        "arap_after.png",
    );
    let mut lat = overlay(&a.target, &Raster::filled(256, 256, &[1.0]));
    draw_lattice(&mut lat, &reg, [0.1, 0.3, 0.9]);
    save(&lat, dir, "arap_lattice.png");

    // Layered: the back layer (blue lattice) and the occluding front layer (green).
    let l = layered_case(41);
    let layers = [
        Layer {
            source: &l.back,
            mask: &l.back_mask,
            target: &l.target,
        },
        Layer {
            source: &l.front,
            mask: &l.front_mask,
            target: &l.target,
        },
    ];
    let regs = arap::register_layered(&layers, &[], &ArapParams::default(), &[]).unwrap();
    save(&overlay(&l.target, &l.source), dir, "layered_before.png");
    let back = splat(&l.back, |p| regs[0].map(p));
    let front = splat(&l.front, |p| regs[1].map(p));
    let ink = Raster::from_fn(256, 256, 1, |x, y, p| {
        p[0] = back.get(x, y, 0).min(front.get(x, y, 0))
    });
    save(&overlay(&l.target, &ink), dir, "layered_after.png");
    let mut lat = overlay(&l.target, &Raster::filled(256, 256, &[1.0]));
    draw_lattice(&mut lat, &regs[0], [0.1, 0.3, 0.9]);
    draw_lattice(&mut lat, &regs[1], [0.1, 0.7, 0.2]);
    save(&lat, dir, "layered_lattice.png");
}
