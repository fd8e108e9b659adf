//! Generated registration inputs with a known answer: pencil drawings redrawn under a
//! known quadratic or bend, a textured blob under a smooth field, two occluding layers.

use inkgraph_graph::{choice, node, Image, NodeError, Purity};
use inkgraph_raster::Raster;
use inkgraph_register::dense::synthetic::{smooth_field, textured_pair};
use inkgraph_register::synthetic as pencil;
use inkgraph_register::warp::Field;

use super::{image, Warp, WarpKind};

choice! {
    /// The generated case.
    pub enum Case {
        /// A pencil square outline at 256² under a known quadratic (squash and stretch
        /// 25–40 %, rotation, bend, twist).
        Quadratic = "quadratic",
        /// A pencil doodle under a smooth bend and translation (≤ 20 px over the shape).
        Arap = "arap",
        /// A textured blob under a smooth field of `max` px.
        Textured = "textured",
    }
}

node! {
    /// A generated source drawing, its shape mask, the target it was redrawn as under a
    /// known warp, and that warp ("quadratic": a pencil square under a quadratic, 256²
    /// only; "arap": a pencil doodle under a smooth bend; "textured": a textured blob under
    /// a smooth field).
    pub mod example = "register.example", cites "utility", purity(Purity::Seeded);
    params {
        /// "quadratic" (a pencil square under a known quadratic, 256² only), "arap" (a pencil doodle under a smooth bend, ≤ 20 px) or "textured" (a textured blob under a smooth field of `max` px).
        case: Case = Case::Arap;
        /// Seed of the drawing and the warp.
        seed: u64 = 20;
        /// Width and height in pixels.
        size: usize = 256, min = 64, max = 2048;
        /// Largest displacement of the "textured" field, px.
        max: f64 = 8.0, min = 0.0, max = 64.0;
    }
    inputs {}
    outputs {
        /// The source drawing (grey, ink dark on white).
        source: Image,
        /// The shape in the source frame (1 inside).
        mask: Image,
        /// The target: the source redrawn under the warp.
        target: Image,
        /// The shape in the target frame.
        target_mask: Image,
        /// The known warp of the target into the source (a quadratic, or a field on the target grid).
        truth: Warp,
    }
    run(_ctx, p, _inp) {
        let n = p.size;
        let (source, mask, target, target_mask, truth) = match p.case {
            Case::Quadratic => {
                if n != 256 {
                    return Err(NodeError::param("size", format!("{n}: the quadratic case is 256² only")));
                }
                let k = pencil::quadratic_case(p.seed);
                let tm = pencil::warp_by(&k.mask, |q| k.truth.apply(q), 0.0);
                (k.source, k.mask, k.target, tm, WarpKind::Quadratic(k.truth))
            }
            Case::Arap => {
                let k = pencil::arap_case(p.seed, n);
                let tm = pencil::warp_by(&k.mask, |q| k.field.apply(q), 0.0);
                let field = inverse_field(n, |q| k.field.apply(q));
                (k.source, k.mask, k.target, tm, WarpKind::Field(field))
            }
            Case::Textured => {
                let d = smooth_field(n, n, p.max as f32, p.seed);
                let (fixed, moving, shape) = textured_pair(n, n, &d, p.seed);
                // The shape carried back into the source frame: source(y) = shape(x) for y = x + d(x).
                let src_mask = pencil::warp_by(&shape, |q| {
                    let u = d.sample(q[0] as f32, q[1] as f32);
                    [q[0] + u[0] as f64, q[1] + u[1] as f64]
                }, 0.0);
                (moving, threshold(&src_mask), fixed, shape, WarpKind::Field(d))
            }
        };
        Ok(Outputs {
            source: image(source),
            mask: image(mask),
            target: image(target),
            target_mask: image(threshold(&target_mask)),
            truth: Warp { width: n, height: n, kind: truth },
        })
    }
}

/// 1 where above one half, else 0.
fn threshold(m: &Raster) -> Raster {
    Raster::from_fn(m.width, m.height, 1, |x, y, p| {
        p[0] = (m.get(x, y, 0) > 0.5) as u8 as f32
    })
}

/// The field on the target grid of an invertible forward map `target_from_source`:
/// `d(x) = f⁻¹(x) − x` (zero where the Newton inverse fails).
fn inverse_field(n: usize, f: impl Fn([f64; 2]) -> [f64; 2]) -> Field {
    Field::from_fn(n, n, |x, y| {
        let q = [x as f64, y as f64];
        pencil::invert(&f, q).map_or([0.0; 2], |p| [(p[0] - q[0]) as f32, (p[1] - q[1]) as f32])
    })
}

node! {
    /// Two generated pencil layers at 256²: a back doodle and a smaller front doodle on
    /// opaque paper overlapping it, each moved by its own bend in opposite directions;
    /// the target is the composite.
    pub mod example_layered = "register.example_layered", cites "utility", purity(Purity::Seeded);
    params {
        /// Seed of the drawings and their motions.
        seed: u64 = 40;
    }
    inputs {}
    outputs {
        /// The back layer's drawing.
        back: Image,
        /// The back layer's shape.
        back_mask: Image,
        /// The front layer's drawing.
        front: Image,
        /// The front layer's shape.
        front_mask: Image,
        /// The source composite (front over back).
        source: Image,
        /// The target composite, each layer moved by its own warp.
        target: Image,
    }
    run(_ctx, p, _inp) {
        let l = pencil::layered_case(p.seed);
        Ok(Outputs {
            back: image(l.back),
            back_mask: image(l.back_mask),
            front: image(l.front),
            front_mask: image(l.front_mask),
            source: image(l.source),
            target: image(l.target),
        })
    }
}
