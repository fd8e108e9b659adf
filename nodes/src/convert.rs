//! The one place where the engine's [`Image`] and the kernels' [`Raster`] convert.

use inkgraph_graph::{Image, NodeError};
use inkgraph_raster::Raster;

/// The image's values as `f32` (8- and 16-bit data scaled to [0, 1]).
pub fn raster_from_image(img: &Image) -> Raster {
    Raster {
        width: img.width as usize,
        height: img.height as usize,
        channels: img.channels as usize,
        data: img.to_f32(),
    }
}

/// An `f32` image holding the raster's values.
pub fn image_from_raster(r: Raster) -> Image {
    Image::from_f32(r.width as u32, r.height as u32, r.channels as u8, r.data)
}

/// An 8-bit image of the raster, values clamped to [0, 1] and rounded
/// (exact for rasters holding 8-bit levels `v / 255`, such as relief renders).
pub fn image_u8_from_raster(r: &Raster) -> Image {
    let bytes = r.data.iter().map(|&v| inkgraph_raster::to_u8(v)).collect();
    Image::from_u8(r.width as u32, r.height as u32, r.channels as u8, bytes)
}

/// The image's RGB as 8-bit levels `v / 255` in a 3-channel raster (grey replicated,
/// alpha dropped; the engine's 8-bit conversion of any depth).
pub fn rgb8_raster_from_image(img: &Image) -> Raster {
    let data = img
        .to_rgba8()
        .chunks_exact(4)
        .flat_map(|q| [q[0], q[1], q[2]])
        .map(|v| v as f32 / 255.0)
        .collect();
    Raster {
        width: img.width as usize,
        height: img.height as usize,
        channels: 3,
        data,
    }
}

/// An engine image (RGB or RGBA; alpha dropped) as a time-lapse kernel frame (a
/// 3-channel raster); errors name frame `frame`.
pub fn frame_from_image(img: &Image, frame: usize) -> Result<Raster, NodeError> {
    let c = img.channels as usize;
    if c < 3 {
        return Err(NodeError::Frame {
            frame,
            message: format!("expected RGB frames, found {c} channel(s)"),
        });
    }
    let src = img.f32_cow();
    let data = if c == 3 {
        src.into_owned()
    } else {
        src.chunks_exact(c)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect()
    };
    inkgraph_timelapse::new_frame(img.width as usize, img.height as usize, data).map_err(|e| {
        NodeError::Frame {
            frame,
            message: e.to_string(),
        }
    })
}

/// A kernel frame as an f32 RGB engine image.
pub fn image_from_frame(f: &Raster) -> Image {
    Image::from_f32(f.width as u32, f.height as u32, 3, f.data.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_shape_and_values() {
        let img = Image::from_u8(3, 2, 2, (0..12).map(|i| i * 20).collect());
        let r = raster_from_image(&img);
        assert_eq!((r.width, r.height, r.channels), (3, 2, 2));
        assert_eq!(r.data[1], 20.0 / 255.0);
        let back = image_from_raster(r.clone());
        assert_eq!(back.to_f32(), r.data);
        assert_eq!((back.width, back.height, back.channels), (3, 2, 2));
    }

    #[test]
    fn eight_bit_levels_survive_the_f32_round_trip() {
        let bytes: Vec<u8> = (0..=255u8).flat_map(|v| [v, 255 - v, v / 3]).collect();
        let img = Image::from_u8(16, 16, 3, bytes.clone());
        let r = rgb8_raster_from_image(&img);
        assert_eq!(r.channels, 3);
        assert_eq!(image_u8_from_raster(&r).to_u8(), bytes);
        let grey = Image::from_u8(2, 1, 1, vec![7, 200]);
        let g = rgb8_raster_from_image(&grey);
        assert_eq!(
            image_u8_from_raster(&g).to_u8(),
            vec![7, 7, 7, 200, 200, 200]
        );
    }
}
