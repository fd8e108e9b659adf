//! Contact sheets: a grid of captioned thumbnails of any image-like values.

use inkgraph_graph::preview::{render_mesh_preview, thumbnail, CHECKER};
use inkgraph_graph::{node, Image, NodeError, RunCtx, Value};

use super::font::{self, ADVANCE, LINE};

/// Background grey of a sheet.
pub const BACKGROUND: f32 = 0.93;
/// Caption text grey.
pub const INK: [f32; 3] = [0.12, 0.12, 0.12];

node! {
    /// Lay out images, frames of sequences and mesh previews in a grid, in input
    /// order, on a light grey background, each cell captioned with its input
    /// (`node.port`, or `labels`) and, for sequences, the frame index. The frames
    /// of a sequence are spread over it and end at its last frame (or sit at the
    /// positions `at`).
    pub mod contact_sheet = "viz.contact_sheet", cites "utility", version(2), names_inputs;
    params {
        /// Longest side of each cell in pixels.
        cell: u32 = 256, min = 8, max = 4096;
        /// Cells per row (0: all in one row).
        columns: u32 = 0, min = 0, max = 256;
        /// Frames taken from each sequence input: evenly spaced, the last one the
        /// sequence's last frame (frame 0 only when it is the sequence's one frame).
        frames_per_seq: u32 = 4, min = 1, max = 64;
        /// Positions in [0, 1] along every sequence of the frames shown (0 the first
        /// frame, 1 the last); when given, they replace `frames_per_seq`.
        at: Vec<f64> = vec![], min = 0.0, max = 1.0;
        /// One caption per input, replacing its `node.port`.
        labels: Vec<String> = vec![];
        /// Caption the cells.
        captions: bool = true;
        /// Gap between cells in pixels.
        padding: u32 = 4, min = 0, max = 256;
    }
    inputs { /// Images, frame sequences or meshes.
        items: Vec<Value>, }
    outputs { /// The sheet (RGB).
        image: Image, }
    run(ctx, p, inp) {
        contact_sheet_run(ctx, p, &inp.items).map(|image| Outputs { image })
    }
}

/// One cell of a sheet: a picture and its caption lines.
#[derive(Debug, Clone)]
pub struct Cell {
    pub image: Image,
    pub caption: Vec<String>,
}

/// Frame indices shown of a sequence of `len` frames: at the positions `at`
/// (rounded to the nearest frame), or `k` evenly spaced frames ending at the
/// last one (every frame when `k >= len`).
pub fn pick_frames(len: usize, k: usize, at: &[f64]) -> Vec<usize> {
    if len == 0 {
        return vec![];
    }
    if !at.is_empty() {
        return at
            .iter()
            .map(|a| (a.clamp(0.0, 1.0) * (len - 1) as f64).round() as usize)
            .collect();
    }
    if k >= len {
        return (0..len).collect();
    }
    (1..=k).map(|j| (j * (len - 1) + k / 2) / k).collect()
}

/// Caption text scale for cells of this size: 1 below 256 px, 2 from there.
pub fn caption_scale(cell: u32) -> u32 {
    if cell >= 256 {
        2
    } else {
        1
    }
}

fn contact_sheet_run(
    ctx: &RunCtx,
    p: &contact_sheet::Params,
    items: &[&Value],
) -> Result<Image, NodeError> {
    if !p.labels.is_empty() && p.labels.len() != items.len() {
        return Err(NodeError::param(
            "labels",
            format!(
                "{} label(s) for {} input(s): give one per input or none",
                p.labels.len(),
                items.len()
            ),
        ));
    }
    let names = ctx.input_names.first().cloned().unwrap_or_default();
    let label = |i: usize| -> String {
        p.labels
            .get(i)
            .or_else(|| names.get(i))
            .cloned()
            .unwrap_or_else(|| format!("input {i}"))
    };
    let k = p.frames_per_seq as usize;
    // Check the sheet's size before making any thumbnail: a thumbnail is at
    // most `cell` per side and never larger than its source.
    let mut bounds: Vec<(u32, u32)> = Vec::new();
    let fit = |w: u32, h: u32| (w.min(p.cell).max(1), h.min(p.cell).max(1));
    for v in items {
        match *v {
            Value::Image(i) => bounds.push(fit(i.width, i.height)),
            Value::Frames(s) => bounds.extend(std::iter::repeat_n(
                fit(s.shape.width, s.shape.height),
                pick_frames(s.len, k, &p.at).len(),
            )),
            Value::Mesh(_) => bounds.push((p.cell / 2 * 2, p.cell / 2)),
            _ => {}
        }
    }
    let scale = caption_scale(p.cell);
    let lines = if p.captions { 2 } else { 0 };
    let caption_h = caption_height(lines, scale);
    if !bounds.is_empty() {
        let (w, h) = grid_size(&bounds, p.columns as usize, p.padding, caption_h);
        if let Err(NodeError::Param {
            source: message, ..
        }) = ctx.limits.check_size("cell", w, h, 3)
        {
            return Err(NodeError::param(
                "cell",
                format!(
                    "the sheet of {} cells would be {w}x{h} pixels: {message}",
                    bounds.len()
                ),
            ));
        }
    }
    let mut cells: Vec<Cell> = Vec::new();
    for (i, &v) in items.iter().enumerate() {
        let cap = |extra: Option<String>| -> Vec<String> {
            if p.captions {
                std::iter::once(label(i)).chain(extra).collect()
            } else {
                vec![]
            }
        };
        match v {
            Value::Image(img) => cells.push(Cell {
                image: thumbnail(img, p.cell),
                caption: cap(None),
            }),
            Value::Frames(s) => {
                for idx in pick_frames(s.len, k, &p.at) {
                    cells.push(Cell {
                        image: thumbnail(&s.frame(idx)?, p.cell),
                        caption: cap(Some(format!("frame {idx}"))),
                    });
                }
            }
            Value::Mesh(m) => cells.push(Cell {
                image: render_mesh_preview(m, p.cell / 2),
                caption: cap(None),
            }),
            other => {
                return Err(NodeError::input(
                    "items",
                    format!("cannot show a {} in a contact sheet", other.value_type()),
                ))
            }
        }
    }
    if cells.is_empty() {
        return Err(NodeError::input("items", "nothing to show"));
    }
    Ok(captioned_grid(&cells, p.columns as usize, p.padding, scale))
}

/// Height in pixels of `lines` caption lines at `scale` (0 for none).
pub fn caption_height(lines: usize, scale: u32) -> u32 {
    if lines == 0 {
        0
    } else {
        lines as u32 * LINE * scale + 2 * scale
    }
}

/// Width and height (pixels) of the grid [`captioned_grid`] makes of cells of
/// these sizes with `caption_h` pixels of caption under each.
pub fn grid_size(cells: &[(u32, u32)], columns: usize, pad: u32, caption_h: u32) -> (u64, u64) {
    let n = cells.len().max(1) as u64;
    let cols = if columns == 0 {
        n
    } else {
        (columns as u64).min(n)
    };
    let rows = n.div_ceil(cols);
    let cw = cells.iter().map(|c| c.0).max().unwrap_or(1) as u64;
    let ch = cells.iter().map(|c| c.1).max().unwrap_or(1) as u64 + caption_h as u64;
    (
        cols * (cw + pad as u64) + pad as u64,
        rows * (ch + pad as u64) + pad as u64,
    )
}

/// Place cells on a grid without captions (see [`captioned_grid`]).
pub fn grid(cells: &[Image], columns: usize, pad: u32) -> Image {
    let cells: Vec<Cell> = cells
        .iter()
        .map(|c| Cell {
            image: c.clone(),
            caption: vec![],
        })
        .collect();
    captioned_grid(&cells, columns, pad, 1)
}

/// Place cells on a grid, top-left aligned in equal-sized slots, alpha over a
/// checkerboard, each caption line under its picture in the built-in font at
/// `scale` (cut to the slot's width). The caller bounds the size (see
/// [`grid_size`]): the grid must fit in `u32` pixels per side.
pub fn captioned_grid(cells: &[Cell], columns: usize, pad: u32, scale: u32) -> Image {
    let cols = if columns == 0 {
        cells.len()
    } else {
        columns.min(cells.len())
    };
    let lines = cells.iter().map(|c| c.caption.len()).max().unwrap_or(0);
    let caption_h = caption_height(lines, scale);
    let cw = cells.iter().map(|c| c.image.width).max().unwrap_or(1);
    let ch = cells.iter().map(|c| c.image.height).max().unwrap_or(1);
    let sizes: Vec<(u32, u32)> = cells
        .iter()
        .map(|c| (c.image.width, c.image.height))
        .collect();
    let (w, h) = grid_size(&sizes, columns, pad, caption_h);
    let (w, h) = (w as u32, h as u32);
    let mut out = vec![BACKGROUND; w as usize * h as usize * 3];
    let max_chars = ((cw / scale.max(1) + 1) / ADVANCE).max(1) as usize;
    for (i, c) in cells.iter().enumerate() {
        let (ox, oy) = (
            pad as usize + (i % cols) * (cw + pad) as usize,
            pad as usize + (i / cols) * (ch + caption_h + pad) as usize,
        );
        paste_over_checker(&mut out, w, &c.image, ox, oy);
        for (l, text) in c.caption.iter().enumerate() {
            let y = oy as u32 + ch + scale + l as u32 * LINE * scale + scale;
            font::draw_text(
                &mut out,
                w,
                h,
                ox as i64,
                y as i64,
                &font::fit(text, max_chars),
                scale,
                INK,
            );
        }
    }
    Image::from_f32(w, h, 3, out)
}

/// Copy `img` into the RGB buffer `out` (`w` wide) at (`ox`, `oy`), alpha over
/// a checkerboard so transparency is visible.
fn paste_over_checker(out: &mut [f32], w: u32, img: &Image, ox: usize, oy: usize) {
    let rgba = img.to_rgba8();
    for y in 0..img.height {
        for x in 0..img.width {
            let s = (y as usize * img.width as usize + x as usize) * 4;
            let a = rgba[s + 3] as f32 / 255.0;
            let d = ((oy + y as usize) * w as usize + ox + x as usize) * 3;
            let bg = if ((x / CHECKER) + (y / CHECKER)).is_multiple_of(2) {
                0.8
            } else {
                0.6
            };
            for k in 0..3 {
                out[d + k] = rgba[s + k] as f32 / 255.0 * a + bg * (1.0 - a);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::pick_frames;

    #[test]
    fn sequences_show_frames_spread_to_the_last_not_frame_zero() {
        assert_eq!(pick_frames(120, 6, &[]), vec![20, 40, 60, 79, 99, 119]);
        assert_eq!(pick_frames(120, 1, &[]), vec![119]);
        assert_eq!(pick_frames(4, 4, &[]), vec![0, 1, 2, 3]);
        assert_eq!(pick_frames(4, 9, &[]), vec![0, 1, 2, 3]);
        assert_eq!(pick_frames(1, 3, &[]), vec![0]);
        assert_eq!(pick_frames(0, 3, &[]), Vec::<usize>::new());
        for len in 2..60 {
            for k in 1..len {
                let f = pick_frames(len, k, &[]);
                assert_eq!(f.len(), k);
                assert_eq!(*f.last().unwrap(), len - 1);
                assert!(f[0] > 0, "len {len} k {k}: {f:?}");
                assert!(f.windows(2).all(|w| w[0] < w[1]), "len {len} k {k}: {f:?}");
            }
        }
    }

    #[test]
    fn positions_round_to_the_nearest_frame() {
        assert_eq!(pick_frames(121, 3, &[0.0, 0.5, 1.0]), vec![0, 60, 120]);
        assert_eq!(pick_frames(10, 3, &[0.26]), vec![2]);
    }
}
