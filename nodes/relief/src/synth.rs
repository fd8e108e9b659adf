//! Procedurally generated multi-part drawings with annotations (test and benchmark data):
//! a snowman (stacked disks), a bunny with reverse-inflated ears (d = −1) and a fish with
//! fins merging into its body. `scale` multiplies all sizes (1.0 ≈ 200 px canvas).

use crate::annotation::{Annotation, MergeLine, PartMask, PartParams};

fn raster(name: &str, w: usize, h: usize, inside: impl Fn(f64, f64) -> bool) -> PartMask {
    let mut data = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            data[y * w + x] = inside(x as f64 + 0.5, y as f64 + 0.5);
        }
    }
    PartMask {
        name: name.into(),
        width: w,
        height: h,
        data,
    }
}

fn ellipse(cx: f64, cy: f64, rx: f64, ry: f64, rot: f64) -> impl Fn(f64, f64) -> bool {
    let (c, s) = (rot.cos(), rot.sin());
    move |x, y| {
        let (dx, dy) = (x - cx, y - cy);
        let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
        (u / rx).powi(2) + (v / ry).powi(2) <= 1.0
    }
}

fn merge(top: &str, bottom: &str) -> MergeLine {
    MergeLine {
        top: top.into(),
        bottom: bottom.into(),
        polyline: None,
        radius: 4.0,
    }
}

/// A generated drawing.
pub struct Drawing {
    pub name: String,
    pub parts: Vec<PartMask>,
    pub annotation: Annotation,
}

/// Snowman: three stacked disks, each merging into the one below, upper ones in front.
pub fn snowman(scale: f64) -> Drawing {
    let (w, h) = ((200.0 * scale) as usize, (220.0 * scale) as usize);
    let s = scale;
    let parts = vec![
        raster(
            "bottom",
            w,
            h,
            ellipse(100.0 * s, 160.0 * s, 50.0 * s, 50.0 * s, 0.0),
        ),
        raster(
            "middle",
            w,
            h,
            ellipse(100.0 * s, 88.0 * s, 36.0 * s, 36.0 * s, 0.0),
        ),
        raster(
            "head",
            w,
            h,
            ellipse(100.0 * s, 38.0 * s, 24.0 * s, 24.0 * s, 0.0),
        ),
    ];
    let annotation = Annotation {
        order: vec!["bottom".into(), "middle".into(), "head".into()],
        merges: vec![merge("middle", "bottom"), merge("head", "middle")],
        ..Default::default()
    };
    Drawing {
        name: "snowman".into(),
        parts,
        annotation,
    }
}

/// Bunny: body, head, and two ears inflated in reverse (d = −1) merging into the head.
pub fn bunny(scale: f64) -> Drawing {
    let (w, h) = ((200.0 * scale) as usize, (220.0 * scale) as usize);
    let s = scale;
    let parts = vec![
        raster(
            "body",
            w,
            h,
            ellipse(100.0 * s, 150.0 * s, 55.0 * s, 45.0 * s, 0.0),
        ),
        raster(
            "head",
            w,
            h,
            ellipse(100.0 * s, 88.0 * s, 32.0 * s, 28.0 * s, 0.0),
        ),
        raster(
            "ear_l",
            w,
            h,
            ellipse(84.0 * s, 48.0 * s, 10.0 * s, 30.0 * s, -0.25),
        ),
        raster(
            "ear_r",
            w,
            h,
            ellipse(116.0 * s, 48.0 * s, 10.0 * s, 30.0 * s, 0.25),
        ),
    ];
    let ear = |n: &str| {
        let mut p = PartParams::defaults(n);
        p.d = -1.0;
        p
    };
    let annotation = Annotation {
        order: vec!["body".into(), "head".into(), "ear_l".into(), "ear_r".into()],
        merges: vec![
            merge("head", "body"),
            merge("ear_l", "head"),
            merge("ear_r", "head"),
        ],
        parts: vec![ear("ear_l"), ear("ear_r")],
        ..Default::default()
    };
    Drawing {
        name: "bunny".into(),
        parts,
        annotation,
    }
}

/// Fish: an elliptic body with a tail and two fins merging into it.
pub fn fish(scale: f64) -> Drawing {
    let (w, h) = ((240.0 * scale) as usize, (180.0 * scale) as usize);
    let s = scale;
    let tail = move |x: f64, y: f64| {
        // triangle-ish tail pointing left, rounded by an ellipse intersection
        let (u, v) = (x / s - 60.0, (y / s - 90.0).abs());
        (-55.0..=12.0).contains(&u)
            && v <= 10.0 + (-u) * 0.75
            && ellipse(35.0, 90.0, 45.0, 50.0, 0.0)(x / s, y / s)
    };
    let parts = vec![
        raster(
            "body",
            w,
            h,
            ellipse(130.0 * s, 90.0 * s, 70.0 * s, 40.0 * s, 0.0),
        ),
        raster("tail", w, h, tail),
        raster(
            "dorsal",
            w,
            h,
            ellipse(130.0 * s, 52.0 * s, 28.0 * s, 16.0 * s, 0.2),
        ),
        raster(
            "pectoral",
            w,
            h,
            ellipse(140.0 * s, 105.0 * s, 18.0 * s, 9.0 * s, 0.5),
        ),
    ];
    let annotation = Annotation {
        order: vec![
            "tail".into(),
            "dorsal".into(),
            "body".into(),
            "pectoral".into(),
        ],
        relations: vec![],
        merges: vec![
            merge("tail", "body"),
            merge("dorsal", "body"),
            merge("pectoral", "body"),
        ],
        parts: vec![],
    };
    // tail and dorsal lie behind the body but their outlines end inside it: they are the
    // "top" of their merges, so state the pairwise relation explicitly.
    let mut annotation = annotation;
    annotation.order = vec![
        "body".into(),
        "tail".into(),
        "dorsal".into(),
        "pectoral".into(),
    ];
    Drawing {
        name: "fish".into(),
        parts,
        annotation,
    }
}

/// All generated drawings at `scale`.
pub fn all(scale: f64) -> Vec<Drawing> {
    vec![snowman(scale), bunny(scale), fish(scale)]
}

/// A held-out drawing from `seed` (the seam comparison's drawings that chose no width or
/// threshold): a body ellipse with 2–4 limbs (ellipses reaching out of its border at
/// random angles, each merging into it and lying in front), one of them with a part of
/// its own merging into the limb (a hand). Sizes from the seed, canvas 240 × 240 px at
/// scale 1.
pub fn held_out(seed: u64, scale: f64) -> Drawing {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let s = scale;
    let (w, h) = ((240.0 * s) as usize, (240.0 * s) as usize);
    let (bx, by) = (120.0, 120.0);
    let (ba, bb) = (rng.gen_range(45.0..65.0), rng.gen_range(35.0..55.0));
    let brot: f64 = rng.gen_range(-0.5..0.5);
    let mut parts = vec![raster(
        "body",
        w,
        h,
        ellipse(bx * s, by * s, ba * s, bb * s, brot),
    )];
    let mut annotation = Annotation {
        order: vec!["body".into()],
        ..Default::default()
    };
    let limbs = rng.gen_range(2..=4usize);
    let phase: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    for l in 0..limbs {
        let ang =
            phase + std::f64::consts::TAU * (l as f64 + rng.gen_range(-0.15..0.15)) / limbs as f64;
        let (dx, dy) = (ang.cos(), ang.sin());
        // the body's border along that direction (rotated ellipse)
        let (c, sn) = (brot.cos(), brot.sin());
        let (u, v) = (c * dx + sn * dy, -sn * dx + c * dy);
        let rb = 1.0 / ((u / ba).powi(2) + (v / bb).powi(2)).sqrt();
        let (la, lb) = (rng.gen_range(18.0..28.0), rng.gen_range(8.0..14.0));
        let reach = rb + la * rng.gen_range(0.35..0.6);
        let (cx, cy) = (bx + dx * reach, by + dy * reach);
        let name = format!("limb{l}");
        parts.push(raster(
            &name,
            w,
            h,
            ellipse(cx * s, cy * s, la * s, lb * s, ang),
        ));
        annotation.order.push(name.clone());
        annotation.merges.push(merge(&name, "body"));
        if l == 0 {
            let r = rng.gen_range(7.0..10.0);
            let (hx, hy) = (cx + dx * (la - 0.3 * r), cy + dy * (la - 0.3 * r));
            parts.push(raster(
                "hand",
                w,
                h,
                ellipse(hx * s, hy * s, r * s, r * s, 0.0),
            ));
            annotation.order.push("hand".into());
            annotation.merges.push(merge("hand", &name));
        }
    }
    Drawing {
        name: format!("held_out_{seed}"),
        parts,
        annotation,
    }
}

/// The held-out drawings of the seam comparison (seeds 101, 202, 303).
pub fn held_out_all(scale: f64) -> Vec<Drawing> {
    [101, 202, 303].map(|s| held_out(s, scale)).into()
}
