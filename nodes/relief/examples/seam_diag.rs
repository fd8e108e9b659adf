//! Diagnostics of seam sharpness: where the largest normal discontinuity sits.
use inkgraph_relief::seamless::{edge_faces, face_normal, ReliefMesh};
use inkgraph_relief::*;

fn angle(m: &ReliefMesh, f0: usize, f1: usize) -> f64 {
    let (a, b) = (
        face_normal(&m.positions, m.triangles[f0]),
        face_normal(&m.positions, m.triangles[f1]),
    );
    (a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

fn report(tag: &str, m: &ReliefMesh) {
    let ef = edge_faces(m);
    let mut outline = vec![false; m.positions.len()];
    for (e, fs) in &ef {
        if fs.len() == 1 {
            outline[e[0]] = true;
            outline[e[1]] = true;
        }
    }
    let mut seam: Vec<(f64, [usize; 2])> = m
        .seam_edges
        .iter()
        .filter_map(|e| {
            let fs = ef.get(e)?;
            (fs.len() == 2).then(|| (angle(m, fs[0], fs[1]), *e))
        })
        .collect();
    seam.sort_by(|a, b| b.0.total_cmp(&a.0));
    // largest dihedral on non-seam edges touching the outline, and in the interior
    let (mut mo, mut mi) = (0.0f64, 0.0f64);
    for (e, fs) in &ef {
        if fs.len() != 2 || m.seam_edges.binary_search(e).is_ok() {
            continue;
        }
        let a = angle(m, fs[0], fs[1]);
        if outline[e[0]] || outline[e[1]] {
            mo = mo.max(a);
        } else {
            mi = mi.max(a);
        }
    }
    print!("  {tag}: non-seam max outline {mo:.1} interior {mi:.1}; top seam:");
    for (a, e) in seam.iter().take(4) {
        let p = m.positions[e[0]];
        print!(
            " {a:.1}@({:.0},{:.0},z{:.1}{})",
            p[0],
            -p[1],
            p[2],
            if outline[e[0]] || outline[e[1]] {
                ",out"
            } else {
                ""
            }
        );
    }
    println!();
    if let Some((a, e)) = seam.first() {
        let fs = &ef[e];
        for &f in fs {
            let t = m.triangles[f];
            let p: Vec<String> = t
                .iter()
                .map(|&i| {
                    let q = m.positions[i];
                    format!(
                        "({:.1},{:.1},{:.1}{})",
                        q[0],
                        -q[1],
                        q[2],
                        if outline[i] { "o" } else { "" }
                    )
                })
                .collect();
            println!("    max {a:.1}: tri part {} {}", m.tri_part[f], p.join(" "));
        }
    }
}

fn main() {
    for mut d in synth::all(1.0) {
        if let Some(hi) = std::env::var("RELIEF_HI")
            .ok()
            .and_then(|v| v.parse::<f64>().ok())
        {
            for p in &d.parts {
                if !d.annotation.parts.iter().any(|q| q.name == p.name) {
                    d.annotation
                        .parts
                        .push(annotation::PartParams::defaults(&p.name));
                }
            }
            for q in &mut d.annotation.parts {
                q.alpha_merge.1 = hi;
            }
        }
        let (w, h) = (d.parts[0].width, d.parts[0].height);
        let mut opts = ReliefOptions::default();
        if let Some(a) = std::env::var("RELIEF_AREA")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            opts.mesh.max_area = a;
        }
        if let Some(a) = std::env::var("RELIEF_RAMP")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            opts.alpha = inkgraph_relief::constraints::AlphaRule::Smoothstep(a);
        }
        let r = reconstruct(&d.parts, &d.annotation, &opts).unwrap();
        let base = reconstruct_baseline(&r, w, h, 10.0).unwrap();
        println!(
            "{}: unified {:?} every edge {:?} interior {:?} | baseline {:?} every edge {:?} interior {:?}",
            d.name,
            metrics::seam_sharpness(&r.relief),
            metrics::seam_sharpness_all(&r.relief),
            metrics::seam_sharpness_interior(&r.relief),
            metrics::seam_sharpness(&base),
            metrics::seam_sharpness_all(&base),
            metrics::seam_sharpness_interior(&base)
        );
        report("unified", &r.relief);
        report("baseline", &base);
        tilt(&r);
        // mean height per part
        let mut s = vec![(0.0, 0usize, f64::MIN, f64::MAX); r.mesh.parts.len()];
        for (t, &k) in r.relief.triangles.iter().zip(&r.relief.tri_part) {
            for &i in t {
                let z = r.relief.positions[i][2];
                s[k].0 += z;
                s[k].1 += 1;
                s[k].2 = s[k].2.max(z);
                s[k].3 = s[k].3.min(z);
            }
        }
        for (k, p) in r.mesh.parts.iter().enumerate() {
            println!(
                "    {}: mean z {:.1} max {:.1} min {:.1}",
                p.name,
                s[k].0 / s[k].1.max(1) as f64,
                s[k].2,
                s[k].3
            );
        }
    }
}

/// Per part: mean and least-squares tilt of ψ = h − f over its kept vertices.
#[allow(dead_code)]
pub fn tilt(r: &ReliefResult) {
    let hp = shift::unweld(&r.h, &r.constraints);
    let km = seamless::kept_masses(&r.mesh, &r.merges, operators::MassKind::Voronoi);
    for (k, p) in r.mesh.parts.iter().enumerate() {
        // fit psi = a + bx + cy (weighted by kept mass)
        let mut ata = nalgebra::Matrix3::<f64>::zeros();
        let mut atb = nalgebra::Vector3::<f64>::zeros();
        for (i, v) in p.vertices.iter().enumerate() {
            let w = km[k][i];
            if w <= 0.0 {
                continue;
            }
            let row = nalgebra::Vector3::new(1.0, v[0], v[1]);
            ata += w * row * row.transpose();
            atb += w * row * (hp[k][i] - r.inflation[k][i]);
        }
        let s = ata.lu().solve(&atb).unwrap_or_default();
        println!(
            "    {}: psi mean-fit {:.2} + {:.3} x + {:.3} y(image, down)",
            p.name, s[0], s[1], s[2]
        );
    }
    let covered_rows = r
        .constraints
        .inequalities
        .iter()
        .filter(|q| {
            let (pb, ib) = r.constraints.locate(q.back);
            let (pf, jf) = r.constraints.locate(q.front);
            km[pb][ib] == 0.0 || km[pf][jf] == 0.0
        })
        .count();
    let active = r
        .constraints
        .inequalities
        .iter()
        .filter(|q| {
            let d = r.h[r.constraints.weld[q.front]] - r.h[r.constraints.weld[q.back]];
            d < r.constraints.margin + 1e-6
        })
        .count();
    println!(
        "    rows {} (touching covered vertices {covered_rows}), active {active}",
        r.constraints.inequalities.len()
    );
}
