//! Software-rasterised shaded previews (z-buffer, Lambert shading of interpolated vertex
//! normals): front and side views and a light-sweep contact sheet (paper Fig. results).
//!
//! Images are 3-channel [`Raster`]s holding 8-bit levels as `v / 255` (every value is a
//! multiple of 1/255, so [`Raster::to_dynamic`] and the engine's 8-bit conversion give
//! the shaded bytes back exactly); a texture is read back to 8 bits the same way.

use crate::seamless::{vertex_normals, ReliefMesh};
use inkgraph_raster::{to_u8, Raster};

/// A background pixel, 8-bit RGB.
const BACKGROUND: [u8; 3] = [40, 40, 48];

/// View direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// Looking down −z (the drawing's view).
    Front,
    /// Looking from +x towards −x (screen x = −z... the relief's depth profile).
    Side,
}

/// Renders `m` into a `size`-pixel-wide image with a directional light `light`
/// (towards the light, in mesh coordinates). `texture` (optional) is sampled at the UVs.
pub fn render(
    m: &ReliefMesh,
    view: View,
    light: [f64; 3],
    size: usize,
    texture: Option<&Raster>,
) -> Raster {
    let nrm = vertex_normals(m);
    let ll = (light[0] * light[0] + light[1] * light[1] + light[2] * light[2])
        .sqrt()
        .max(1e-12);
    let l = [light[0] / ll, light[1] / ll, light[2] / ll];
    // screen coords (sx, sy up) and depth (larger = closer)
    let proj = |p: [f64; 3]| -> [f64; 3] {
        match view {
            View::Front => [p[0], p[1], p[2]],
            View::Side => [-p[2], p[1], p[0]],
        }
    };
    let sp: Vec<[f64; 3]> = m.positions.iter().map(|&p| proj(p)).collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &sp {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let ext = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
    let w = size.max(1);
    let h = w;
    let s = (w as f64 - 4.0) / ext;
    let ox = 2.0 + (w as f64 - 4.0 - (hi[0] - lo[0]) * s) * 0.5;
    let oy = 2.0 + (h as f64 - 4.0 - (hi[1] - lo[1]) * s) * 0.5;
    let px: Vec<[f64; 3]> = sp
        .iter()
        .map(|p| {
            [
                ox + (p[0] - lo[0]) * s,
                h as f64 - (oy + (p[1] - lo[1]) * s),
                p[2],
            ]
        })
        .collect();
    let mut img = Raster::filled(w, h, &BACKGROUND.map(|v| v as f32 / 255.0));
    let mut zb = vec![f64::NEG_INFINITY; w * h];
    let shade = |n: [f64; 3]| 0.15 + 0.85 * (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]).max(0.0);
    for t in &m.triangles {
        let (a, b, c) = (px[t[0]], px[t[1]], px[t[2]]);
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if area.abs() < 1e-12 {
            continue;
        }
        let x0 = a[0].min(b[0]).min(c[0]).floor().max(0.0) as usize;
        let x1 = (a[0].max(b[0]).max(c[0]).ceil() as usize).min(w - 1);
        let y0 = a[1].min(b[1]).min(c[1]).floor().max(0.0) as usize;
        let y1 = (a[1].max(b[1]).max(c[1]).ceil() as usize).min(h - 1);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
                let w0 = ((b[0] - fx) * (c[1] - fy) - (b[1] - fy) * (c[0] - fx)) / area;
                let w1 = ((c[0] - fx) * (a[1] - fy) - (c[1] - fy) * (a[0] - fx)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * a[2] + w1 * b[2] + w2 * c[2];
                let k = y * w + x;
                if z <= zb[k] {
                    continue;
                }
                zb[k] = z;
                let mut n = [0.0; 3];
                for d in 0..3 {
                    n[d] = w0 * nrm[t[0]][d] + w1 * nrm[t[1]][d] + w2 * nrm[t[2]][d];
                }
                let nl = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-12);
                let i = shade([n[0] / nl, n[1] / nl, n[2] / nl]);
                let base = match texture {
                    Some(tex) if tex.width > 0 && tex.height > 0 && tex.channels > 0 => {
                        let u = w0 * m.uvs[t[0]][0] + w1 * m.uvs[t[1]][0] + w2 * m.uvs[t[2]][0];
                        let v = w0 * m.uvs[t[0]][1] + w1 * m.uvs[t[1]][1] + w2 * m.uvs[t[2]][1];
                        let tx = ((u * tex.width as f64) as usize).min(tex.width - 1);
                        let ty = (((1.0 - v) * tex.height as f64) as usize).min(tex.height - 1);
                        let q = tex.pixel(tx, ty);
                        let rgb = if q.len() >= 3 {
                            [q[0], q[1], q[2]]
                        } else {
                            [q[0]; 3]
                        };
                        rgb.map(|v| to_u8(v) as f64)
                    }
                    _ => [230.0, 225.0, 215.0],
                };
                for d in 0..3 {
                    let v = (base[d] * i).round().clamp(0.0, 255.0) as u8;
                    img.data[k * 3 + d] = v as f32 / 255.0;
                }
            }
        }
    }
    img
}

/// Light-sweep contact sheet: `count` front renders with the light circling the view axis
/// at 45° elevation, tiled `cols` per row.
pub fn light_sweep(
    m: &ReliefMesh,
    count: usize,
    cols: usize,
    tile: usize,
    texture: Option<&Raster>,
) -> Raster {
    let count = count.max(1);
    let cols = cols.clamp(1, count);
    let rows = count.div_ceil(cols);
    let mut sheet = Raster::new(cols * tile, rows * tile, 3);
    for k in 0..count {
        let a = std::f64::consts::TAU * k as f64 / count as f64;
        let light = [a.cos(), a.sin(), 1.0];
        let im = render(m, View::Front, light, tile, texture);
        let (cx, cy) = ((k % cols) * tile, (k / cols) * tile);
        for y in 0..tile {
            let dst = ((cy + y) * sheet.width + cx) * 3;
            sheet.data[dst..dst + tile * 3]
                .copy_from_slice(&im.data[y * tile * 3..(y + 1) * tile * 3]);
        }
    }
    sheet
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat unit square facing +z (two triangles), UVs over the whole texture.
    fn square() -> ReliefMesh {
        ReliefMesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            uvs: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            tri_part: vec![0, 0],
            seam_edges: vec![],
        }
    }

    /// Known answer: a head-on light on a facing square shades it at full intensity
    /// (0.15 + 0.85 = 1, the base colour exactly), the border stays background, and every
    /// value is an exact 8-bit level (the render's bytes survive the f32 raster).
    #[test]
    fn render_holds_exact_8_bit_levels() {
        let img = render(&square(), View::Front, [0.0, 0.0, 1.0], 32, None);
        assert_eq!((img.width, img.height, img.channels), (32, 32, 3));
        let level = |v: f32| to_u8(v) as f32 / 255.0;
        assert!(img.data.iter().all(|&v| level(v) == v));
        assert_eq!(
            img.pixel(0, 0)
                .iter()
                .map(|&v| to_u8(v))
                .collect::<Vec<_>>(),
            BACKGROUND
        );
        let mid: Vec<u8> = img.pixel(16, 16).iter().map(|&v| to_u8(v)).collect();
        assert_eq!(mid, [230, 225, 215]);
    }

    /// A texture is read back to its 8-bit levels: a grey texture of level 77 under a
    /// head-on light gives exactly 77.
    #[test]
    fn texture_levels_come_back_exactly() {
        let tex = Raster::filled(4, 4, &[77.0 / 255.0]);
        let img = render(&square(), View::Front, [0.0, 0.0, 1.0], 32, Some(&tex));
        let mid: Vec<u8> = img.pixel(16, 16).iter().map(|&v| to_u8(v)).collect();
        assert_eq!(mid, [77, 77, 77]);
    }
}
