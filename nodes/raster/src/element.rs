//! [`Element`]: the value type of a [`crate::Raster`] (`f32` by default, `f64` where a
//! kernel is tested to 1e-9).

use std::fmt::Debug;

/// A raster value: `f32` or `f64`.
pub trait Element: Copy + Default + PartialOrd + Send + Sync + Debug + 'static {
    /// Converts from `f64` (rounding for `f32`).
    fn from_f64(v: f64) -> Self;
    /// Converts to `f64` (exact).
    fn to_f64(self) -> f64;
    /// True when neither NaN nor infinite.
    fn is_finite(self) -> bool;
    /// `|self − other|`, computed in the element type, as `f64`.
    fn abs_diff(self, other: Self) -> f64;
}

macro_rules! impl_element {
    ($t:ty) => {
        impl Element for $t {
            #[inline]
            fn from_f64(v: f64) -> Self {
                v as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline]
            fn abs_diff(self, other: Self) -> f64 {
                (self - other).abs() as f64
            }
        }
    };
}
impl_element!(f32);
impl_element!(f64);
