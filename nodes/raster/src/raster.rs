//! [`Raster`]: the interleaved multi-channel image (`f32` values unless stated).

use crate::{Element, RasterError};

/// An interleaved multi-channel image: all channels of a pixel are contiguous, so one
/// row of a `p`-pixel patch is `p * channels` contiguous values. Values are `f32` unless
/// the element type says otherwise (`Raster<f64>` for kernels checked to 1e-9).
#[derive(Debug, Clone, PartialEq)]
pub struct Raster<T = f32> {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    /// `width * height * channels` values, row-major, channels interleaved.
    pub data: Vec<T>,
}

/// Constructors build `f32` rasters (the default element type, and what every kernel
/// but the layers' `f64` accuracy checks uses); other element types come from [`Raster::map`]
/// or a struct literal.
impl Raster {
    /// A zero-filled raster.
    pub fn new(width: usize, height: usize, channels: usize) -> Self {
        Raster {
            width,
            height,
            channels,
            data: vec![0.0; width * height * channels],
        }
    }

    /// A raster with every pixel set to `px` (its length is the channel count).
    pub fn filled(width: usize, height: usize, px: &[f32]) -> Self {
        let mut data = Vec::with_capacity(width * height * px.len());
        for _ in 0..width * height {
            data.extend_from_slice(px);
        }
        Raster {
            width,
            height,
            channels: px.len(),
            data,
        }
    }

    /// Wraps existing data; fails (naming `input`) if the length does not match.
    pub fn from_data(
        input: &str,
        width: usize,
        height: usize,
        channels: usize,
        data: Vec<f32>,
    ) -> Result<Self, RasterError> {
        let want = width * height * channels;
        if data.len() != want {
            return Err(RasterError::Shape {
                input: input.into(),
                detail: format!(
                    "expected {width}x{height}x{channels} = {want} values, got {}",
                    data.len()
                ),
            });
        }
        Ok(Raster {
            width,
            height,
            channels,
            data,
        })
    }

    /// Builds a raster from a per-pixel closure writing `channels` values.
    pub fn from_fn(
        width: usize,
        height: usize,
        channels: usize,
        mut f: impl FnMut(usize, usize, &mut [f32]),
    ) -> Self {
        let mut img = Raster::new(width, height, channels);
        if channels == 0 {
            return img;
        }
        for (i, px) in img.data.chunks_exact_mut(channels).enumerate() {
            f(i % width, i / width, px);
        }
        img
    }
}

impl<T: Element> Raster<T> {
    /// Number of pixels.
    pub fn pixels(&self) -> usize {
        self.width * self.height
    }

    /// `(width, height)`.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The channels of pixel `(x, y)`.
    #[inline]
    pub fn pixel(&self, x: usize, y: usize) -> &[T] {
        let o = (y * self.width + x) * self.channels;
        &self.data[o..o + self.channels]
    }

    /// Mutable channels of pixel `(x, y)`.
    #[inline]
    pub fn pixel_mut(&mut self, x: usize, y: usize) -> &mut [T] {
        let o = (y * self.width + x) * self.channels;
        &mut self.data[o..o + self.channels]
    }

    /// The first `N` channels of pixel `p` (row-major pixel index) as an array: a typed
    /// view for kernels with a fixed channel layout (RGB frames, RGBA layers).
    #[inline]
    pub fn px<const N: usize>(&self, p: usize) -> [T; N] {
        let o = p * self.channels;
        let mut out = [T::default(); N];
        out.copy_from_slice(&self.data[o..o + N]);
        out
    }

    /// Writes the first `N` channels of pixel `p` (row-major pixel index).
    #[inline]
    pub fn set_px<const N: usize>(&mut self, p: usize, v: [T; N]) {
        let o = p * self.channels;
        self.data[o..o + N].copy_from_slice(&v);
    }

    /// Channel `c` of pixel `(x, y)`.
    #[inline]
    pub fn get(&self, x: usize, y: usize, c: usize) -> T {
        self.data[(y * self.width + x) * self.channels + c]
    }

    /// Pixel `(x, y)` with coordinates clamped to the raster (replicated border).
    #[inline]
    pub fn pixel_clamped(&self, x: isize, y: isize) -> &[T] {
        let x = x.clamp(0, self.width as isize - 1) as usize;
        let y = y.clamp(0, self.height as isize - 1) as usize;
        self.pixel(x, y)
    }

    /// Errors (naming `input`) if the raster is empty, its data length is wrong, or a
    /// value is not finite.
    pub fn validate(&self, input: &str) -> Result<(), RasterError> {
        if self.width == 0 || self.height == 0 || self.channels == 0 {
            return Err(RasterError::Shape {
                input: input.into(),
                detail: format!(
                    "size {}x{} with {} channel(s) is empty",
                    self.width, self.height, self.channels
                ),
            });
        }
        let want = self.width * self.height * self.channels;
        if self.data.len() != want {
            return Err(RasterError::Shape {
                input: input.into(),
                detail: format!("data has {} values, expected {want}", self.data.len()),
            });
        }
        if let Some(i) = self.data.iter().position(|v| !v.is_finite()) {
            let p = i / self.channels;
            return Err(RasterError::NonFinite {
                input: input.into(),
                x: p % self.width,
                y: p / self.width,
                c: i % self.channels,
            });
        }
        Ok(())
    }

    /// Errors if `self` (named `a`) and `other` (named `b`) differ in width or height.
    pub fn check_same_size<U: Element>(
        &self,
        a: &str,
        other: &Raster<U>,
        b: &str,
    ) -> Result<(), RasterError> {
        if self.size() != other.size() {
            return Err(RasterError::SizeMismatch {
                a: a.into(),
                aw: self.width,
                ah: self.height,
                b: b.into(),
                bw: other.width,
                bh: other.height,
            });
        }
        Ok(())
    }

    /// Errors if `self` (named `a`) and `other` (named `b`) differ in size or channels.
    pub fn check_same_shape<U: Element>(
        &self,
        a: &str,
        other: &Raster<U>,
        b: &str,
    ) -> Result<(), RasterError> {
        self.check_same_size(a, other, b)?;
        if self.channels != other.channels {
            return Err(RasterError::ChannelMismatch {
                a: a.into(),
                ac: self.channels,
                b: b.into(),
                bc: other.channels,
            });
        }
        Ok(())
    }

    /// Copies the listed channels into a new raster.
    pub fn select_channels(&self, chans: &[usize]) -> Raster<T> {
        let mut out = Raster {
            width: self.width,
            height: self.height,
            channels: chans.len(),
            data: vec![T::default(); self.pixels() * chans.len()],
        };
        if self.channels == 0 || chans.is_empty() {
            return out;
        }
        for (src, dst) in self
            .data
            .chunks_exact(self.channels)
            .zip(out.data.chunks_exact_mut(chans.len()))
        {
            for (d, &c) in dst.iter_mut().zip(chans) {
                *d = src[c];
            }
        }
        out
    }

    /// The same raster with every value mapped by `f` (e.g. `f32` to `f64`).
    pub fn map<U: Element>(&self, f: impl Fn(T) -> U) -> Raster<U> {
        Raster {
            width: self.width,
            height: self.height,
            channels: self.channels,
            data: self.data.iter().map(|&v| f(v)).collect(),
        }
    }

    /// Concatenates the channels of same-sized rasters; `names` label errors.
    pub fn concat_channels(
        images: &[&Raster<T>],
        names: &[&str],
    ) -> Result<Raster<T>, RasterError> {
        let Some(first) = images.first() else {
            return Err(RasterError::Shape {
                input: "images".into(),
                detail: "no rasters to concatenate".into(),
            });
        };
        let name = |i: usize| names.get(i).copied().unwrap_or("image");
        for (i, img) in images.iter().enumerate() {
            img.validate(name(i))?;
            first.check_same_size(name(0), img, name(i))?;
        }
        let c: usize = images.iter().map(|i| i.channels).sum();
        let mut out = Raster {
            width: first.width,
            height: first.height,
            channels: c,
            data: vec![T::default(); first.pixels() * c],
        };
        for (p, px) in out.data.chunks_exact_mut(c).enumerate() {
            let mut o = 0;
            for img in images {
                let k = img.channels;
                px[o..o + k].copy_from_slice(&img.data[p * k..(p + 1) * k]);
                o += k;
            }
        }
        Ok(out)
    }
}

impl Raster {
    /// Luminance (Rec. 601 weights) of the first three channels, or channel 0 for 1–2
    /// channels.
    pub fn luminance(&self) -> Raster {
        let mut out = Raster::new(self.width, self.height, 1);
        if self.channels == 0 {
            return out;
        }
        for (o, px) in out
            .data
            .iter_mut()
            .zip(self.data.chunks_exact(self.channels))
        {
            *o = if self.channels >= 3 {
                0.299 * px[0] + 0.587 * px[1] + 0.114 * px[2]
            } else {
                px[0]
            };
        }
        out
    }

    /// Converts an 8-bit image of any colour type; values become `v / 255`.
    pub fn from_dynamic(img: &image::DynamicImage) -> Raster {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let (ch, bytes): (usize, Vec<u8>) = match img.color().channel_count() {
            1 => (1, img.to_luma8().into_raw()),
            2 => (2, img.to_luma_alpha8().into_raw()),
            3 => (3, img.to_rgb8().into_raw()),
            _ => (4, img.to_rgba8().into_raw()),
        };
        Raster {
            width: w,
            height: h,
            channels: ch,
            data: bytes.iter().map(|&b| b as f32 / 255.0).collect(),
        }
    }

    /// Quantises to 8 bits (clamped, rounded) as a `DynamicImage` with 1–4 channels
    /// (rasters with more channels keep their first four).
    pub fn to_dynamic(&self) -> image::DynamicImage {
        let ch = self.channels.clamp(1, 4);
        let mut bytes = Vec::with_capacity(self.pixels() * ch);
        for px in self.data.chunks_exact(self.channels.max(1)) {
            for &v in &px[..ch.min(px.len())] {
                bytes.push(to_u8(v));
            }
        }
        let (w, h) = (self.width as u32, self.height as u32);
        // The buffer lengths match w * h * ch by construction.
        match ch {
            1 => image::DynamicImage::ImageLuma8(image::GrayImage::from_raw(w, h, bytes).unwrap()),
            2 => image::DynamicImage::ImageLumaA8(
                image::GrayAlphaImage::from_raw(w, h, bytes).unwrap(),
            ),
            3 => image::DynamicImage::ImageRgb8(image::RgbImage::from_raw(w, h, bytes).unwrap()),
            _ => image::DynamicImage::ImageRgba8(image::RgbaImage::from_raw(w, h, bytes).unwrap()),
        }
    }
}

/// `v` in `[0, 1]` to 8 bits, clamped and rounded.
#[inline]
pub fn to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_fn_visits_pixels_in_row_order() {
        let r = Raster::from_fn(3, 2, 2, |x, y, px| {
            px[0] = x as f32;
            px[1] = y as f32;
        });
        assert_eq!(r.pixel(2, 1), &[2.0, 1.0]);
        assert_eq!(r.pixel(0, 1), &[0.0, 1.0]);
    }

    #[test]
    fn typed_pixel_views_read_and_write_the_interleaved_data() {
        let mut r = Raster::from_fn(3, 2, 4, |x, y, px| {
            for (c, v) in px.iter_mut().enumerate() {
                *v = (10 * (y * 3 + x) + c) as f32;
            }
        });
        assert_eq!(r.px::<3>(4), [40.0, 41.0, 42.0]);
        assert_eq!(r.px::<4>(5), [50.0, 51.0, 52.0, 53.0]);
        r.set_px(1, [-1.0, -2.0]);
        assert_eq!(r.pixel(1, 0), &[-1.0, -2.0, 12.0, 13.0]);
    }

    #[test]
    fn validate_names_the_input_and_the_pixel() {
        let mut r = Raster::new(4, 3, 2);
        r.data[(2 * 4 + 1) * 2 + 1] = f32::NAN;
        let e = r.validate("style").unwrap_err();
        assert_eq!(
            e,
            RasterError::NonFinite {
                input: "style".into(),
                x: 1,
                y: 2,
                c: 1
            }
        );
        assert!(Raster::new(0, 3, 1)
            .validate("mask")
            .unwrap_err()
            .to_string()
            .starts_with("mask:"));
    }

    #[test]
    fn dynamic_round_trip_is_exact_on_8_bit_values() {
        let r = Raster::from_fn(5, 4, 3, |x, y, px| {
            for (c, v) in px.iter_mut().enumerate() {
                *v = ((x * 37 + y * 11 + c * 5) % 256) as f32 / 255.0;
            }
        });
        assert_eq!(Raster::from_dynamic(&r.to_dynamic()), r);
    }

    #[test]
    fn concat_then_select_gives_the_parts_back() {
        let a = Raster::from_fn(3, 3, 1, |x, _, p| p[0] = x as f32);
        let b = Raster::from_fn(3, 3, 2, |_, y, p| p.copy_from_slice(&[y as f32, 7.0]));
        let ab = Raster::concat_channels(&[&a, &b], &["a", "b"]).unwrap();
        assert_eq!(ab.select_channels(&[0]), a);
        assert_eq!(ab.select_channels(&[1, 2]), b);
        let c = Raster::new(2, 3, 1);
        assert!(matches!(
            Raster::concat_channels(&[&a, &c], &["a", "c"]),
            Err(RasterError::SizeMismatch { .. })
        ));
    }
}
