//! The `Keyframes` value: keyframe runs, keyframe images and the difference
//! masks between consecutive keyframes.

use std::any::Any;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use inkgraph_graph::export::write_png;
use inkgraph_graph::value::{CustomValue, DecodeError, Reader, Writer};
use inkgraph_graph::{Image, Registry, Value, ValueType};
use inkgraph_timelapse::{new_frame, KeyframeSchedule, Mask, Raster};

/// Port type of [`Keyframes`].
pub const KEYFRAMES: ValueType = ValueType("Keyframes");

inkgraph_graph::custom_port!(Keyframes = KEYFRAMES);

/// Keyframes of a video (Tan et al. 2015 §6.1).
#[derive(Debug, Clone, PartialEq)]
pub struct Keyframes {
    pub frames: usize,
    pub width: usize,
    pub height: usize,
    /// Inclusive frame runs `[start, end]` of each keyframe.
    pub runs: Vec<(usize, usize)>,
    /// Per-pixel average of each run (stored at 16-bit precision).
    pub images: Vec<Raster>,
    /// Difference mask between keyframe k and k+1 (empty until `timelapse.masks`).
    pub masks: Vec<Mask>,
}

impl Keyframes {
    pub fn schedule(&self) -> Result<KeyframeSchedule, inkgraph_timelapse::TimelapseError> {
        KeyframeSchedule::new(self.runs.clone(), self.frames)
    }
}

fn q16(v: f32) -> u16 {
    (v.clamp(0.0, 1.0) * 65535.0 + 0.5) as u16
}

impl CustomValue for Keyframes {
    fn type_name(&self) -> &'static str {
        KEYFRAMES.0
    }
    fn encode(&self, w: &mut Writer) {
        w.u64(self.frames as u64);
        w.u64(self.width as u64);
        w.u64(self.height as u64);
        w.u64(self.runs.len() as u64);
        for (a, b) in &self.runs {
            w.u64(*a as u64);
            w.u64(*b as u64);
        }
        for img in &self.images {
            for &v in &img.data {
                w.buf.extend_from_slice(&q16(v).to_le_bytes());
            }
        }
        w.u64(self.masks.len() as u64);
        for m in &self.masks {
            w.bytes(&m.data.iter().map(|&b| b as u8).collect::<Vec<_>>());
        }
    }
    fn byte_size(&self) -> usize {
        self.images.len() * self.width * self.height * 12
            + self.masks.len() * self.width * self.height
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// Decoder registered for [`KEYFRAMES`].
pub fn decode(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    let bad = |m: &str| DecodeError::Invalid(format!("keyframes: {m}"));
    let frames = r.u64()? as usize;
    let width = r.u64()? as usize;
    let height = r.u64()? as usize;
    let nruns = r.len(16)?;
    let mut runs = Vec::with_capacity(nruns);
    for _ in 0..nruns {
        runs.push((r.u64()? as usize, r.u64()? as usize));
    }
    let px = width
        .checked_mul(height)
        .and_then(|p| p.checked_mul(3))
        .ok_or_else(|| bad("size overflow"))?;
    let mut images = Vec::with_capacity(nruns);
    for _ in 0..nruns {
        let raw = r.take(px.checked_mul(2).ok_or_else(|| bad("size overflow"))?)?;
        let data = raw
            .chunks_exact(2)
            .map(|c| u16::from_le_bytes([c[0], c[1]]) as f32 / 65535.0)
            .collect();
        images.push(new_frame(width, height, data).map_err(|e| bad(&e.to_string()))?);
    }
    let nm = r.len(8)?;
    let mut masks = Vec::with_capacity(nm);
    for _ in 0..nm {
        let b = r.bytes()?;
        if b.len() != width * height {
            return Err(bad("mask size"));
        }
        masks.push(Mask {
            width,
            height,
            data: b.iter().map(|&x| x != 0).collect(),
        });
    }
    Ok(Arc::new(Keyframes {
        frames,
        width,
        height,
        runs,
        images,
        masks,
    }))
}

/// Write keyframe images, masks and the run list.
fn export(v: &Value, dir: &Path, name: &str) -> std::io::Result<Vec<PathBuf>> {
    let k = v.custom::<Keyframes>().expect("keyframes value");
    let mut files = Vec::new();
    let err = |e: String| std::io::Error::other(e);
    for (i, img) in k.images.iter().enumerate() {
        let p = dir.join(format!("{name}_key{i:04}.png"));
        write_png(&super::image_from_frame(img), &p).map_err(err)?;
        files.push(p);
    }
    for (i, m) in k.masks.iter().enumerate() {
        let p = dir.join(format!("{name}_mask{i:04}.png"));
        let img = Image::from_u8(
            m.width as u32,
            m.height as u32,
            1,
            m.data.iter().map(|&b| if b { 255 } else { 0 }).collect(),
        );
        write_png(&img, &p).map_err(err)?;
        files.push(p);
    }
    let p = dir.join(format!("{name}.json"));
    std::fs::write(&p, serde_json::to_string_pretty(&serde_json::json!({"frames": k.frames, "runs": k.runs, "masked_pixels": k.masks.iter().map(|m| m.count()).collect::<Vec<_>>()})).unwrap())?;
    files.push(p);
    Ok(files)
}

pub fn register_types(reg: &mut Registry) {
    reg.register_type(KEYFRAMES.0, "Keyframe runs, keyframe images and inter-keyframe difference masks of a video (Tan et al. 2015 §6.1).", decode, Some(export));
}
