//! Preview pictures of values: box-filtered thumbnails, alpha over a
//! checkerboard, and a shaded render of a mesh. Used by the report, the
//! exporter (a mesh's `_preview.png`) and contact sheets.

use crate::value::{Image, Mesh};

/// A small RGBA8-capable thumbnail of an image (longest side `max`).
pub fn thumbnail(img: &Image, max: u32) -> Image {
    let s = (max as f32 / img.width.max(img.height) as f32).min(1.0);
    let (w, h) = (
        ((img.width as f32 * s).round() as u32).max(1),
        ((img.height as f32 * s).round() as u32).max(1),
    );
    let c = img.channels as usize;
    let src = img.f32_cow();
    let mut out = vec![0.0f32; (w * h) as usize * c];
    for y in 0..h {
        for x in 0..w {
            // Box filter over the source footprint.
            let x0 = (x as f32 / s) as u32;
            let y0 = (y as f32 / s) as u32;
            let x1 = (((x + 1) as f32 / s) as u32).clamp(x0 + 1, img.width);
            let y1 = (((y + 1) as f32 / s) as u32).clamp(y0 + 1, img.height);
            let n = ((x1 - x0) * (y1 - y0)) as f32;
            for k in 0..c {
                let mut acc = 0.0;
                for yy in y0..y1 {
                    for xx in x0..x1 {
                        acc += src[((yy * img.width + xx) as usize) * c + k];
                    }
                }
                out[((y * w + x) as usize) * c + k] = acc / n;
            }
        }
    }
    Image::from_f32(w, h, img.channels, out)
}

/// Side of one checkerboard square in pixels.
pub const CHECKER: u32 = 8;

/// An image with alpha (2 or 4 channels) composited over a grey checkerboard
/// of [`CHECKER`]-pixel squares, as RGB, so that transparency shows; images
/// without alpha come back as RGB unchanged.
pub fn over_checker(img: &Image) -> Image {
    let rgba = img.to_rgba8();
    let (w, h) = (img.width as usize, img.height as usize);
    let mut out = vec![0.0f32; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            let s = (y * w + x) * 4;
            let a = rgba[s + 3] as f32 / 255.0;
            let light = ((x as u32 / CHECKER) + (y as u32 / CHECKER)).is_multiple_of(2);
            let bg = if light { 0.8 } else { 0.6 };
            for k in 0..3 {
                out[(y * w + x) * 3 + k] = rgba[s + k] as f32 / 255.0 * a + bg * (1.0 - a);
            }
        }
    }
    Image::from_f32(img.width, img.height, 3, out)
}

/// Shaded preview of a mesh: front view (looking down −z) and side view
/// (looking down −x), side by side, Lambert-shaded with a z-buffer.
pub fn render_mesh_preview(m: &Mesh, size: u32) -> Image {
    let mut out = vec![1.0f32; (2 * size * size * 3) as usize];
    if m.positions.is_empty() {
        return Image::from_f32(2 * size, size, 3, out);
    }
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in &m.positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let ext = (0..3).map(|k| hi[k] - lo[k]).fold(1e-9f32, f32::max);
    let light = {
        let l = [-0.4f32, 0.5, 0.8];
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        [l[0] / n, l[1] / n, l[2] / n]
    };
    for view in 0..2u32 {
        let mut zbuf = vec![f32::NEG_INFINITY; (size * size) as usize];
        // Project: view 0 uses (x, y, depth z); view 1 uses (z, y, depth -x)... rotated about y.
        let proj = |p: &[f32; 3]| -> [f32; 3] {
            let (u, d) = if view == 0 {
                (p[0] - lo[0], p[2])
            } else {
                (p[2] - lo[2] + (ext - (hi[2] - lo[2])) / 2.0, -p[0])
            };
            let s = (size as f32 - 8.0) / ext;
            [4.0 + u * s, 4.0 + (hi[1] - p[1]) * s, d]
        };
        for t in &m.triangles {
            let [a, b, c] = [
                m.positions[t[0] as usize],
                m.positions[t[1] as usize],
                m.positions[t[2] as usize],
            ];
            let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let mut nrm = [
                e1[1] * e2[2] - e1[2] * e2[1],
                e1[2] * e2[0] - e1[0] * e2[2],
                e1[0] * e2[1] - e1[1] * e2[0],
            ];
            let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2])
                .sqrt()
                .max(1e-20);
            nrm = [nrm[0] / len, nrm[1] / len, nrm[2] / len];
            if view == 1 {
                nrm = [nrm[2], nrm[1], -nrm[0]];
            }
            let shade =
                (nrm[0] * light[0] + nrm[1] * light[1] + nrm[2] * light[2]).abs() * 0.85 + 0.1;
            let (pa, pb, pc) = (proj(&a), proj(&b), proj(&c));
            let minx = pa[0].min(pb[0]).min(pc[0]).floor().max(0.0) as i32;
            let maxx = pa[0].max(pb[0]).max(pc[0]).ceil().min(size as f32 - 1.0) as i32;
            let miny = pa[1].min(pb[1]).min(pc[1]).floor().max(0.0) as i32;
            let maxy = pa[1].max(pb[1]).max(pc[1]).ceil().min(size as f32 - 1.0) as i32;
            let area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pc[0] - pa[0]) * (pb[1] - pa[1]);
            if area.abs() < 1e-12 {
                continue;
            }
            for y in miny..=maxy {
                for x in minx..=maxx {
                    let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                    let w0 = ((pb[0] - px) * (pc[1] - py) - (pc[0] - px) * (pb[1] - py)) / area;
                    let w1 = ((pc[0] - px) * (pa[1] - py) - (pa[0] - px) * (pc[1] - py)) / area;
                    let w2 = 1.0 - w0 - w1;
                    if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                        continue;
                    }
                    let z = w0 * pa[2] + w1 * pb[2] + w2 * pc[2];
                    let zi = (y as u32 * size + x as u32) as usize;
                    if z > zbuf[zi] {
                        zbuf[zi] = z;
                        let o = ((y as u32 * 2 * size + view * size + x as u32) * 3) as usize;
                        out[o] = shade * 0.95;
                        out[o + 1] = shade * 0.92;
                        out[o + 2] = shade * 0.85;
                    }
                }
            }
        }
    }
    Image::from_f32(2 * size, size, 3, out)
}
