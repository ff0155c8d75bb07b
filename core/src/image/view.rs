//! Borrowed frames: the one place where sizes from the outside world are checked.

use serde::{Deserialize, Serialize};

/// Largest width or height accepted (8K UHD is 7680): bigger values are treated as corrupt
/// headers rather than allocations to attempt.
pub const MAX_DIMENSION: u32 = 8192;

/// The pixel layouts the shells hand in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum PixelFormat {
    /// 3 bytes per pixel, R G B (image files, decoded MJPEG).
    Rgb8,
    /// 4 bytes per pixel, R G B A (browser canvas `ImageData`).
    Rgba8,
    /// 4 bytes per pixel, B G R A (some capture APIs).
    Bgra8,
    /// 2 bytes per pixel pair-packed Y0 U Y1 V (V4L2 YUYV 4:2:2); width must be even.
    Yuyv,
}

impl PixelFormat {
    /// Bytes per pixel (YUYV averages 2).
    #[must_use]
    pub fn bytes_per_pixel(self) -> u32 {
        match self {
            PixelFormat::Rgb8 => 3,
            PixelFormat::Rgba8 | PixelFormat::Bgra8 => 4,
            PixelFormat::Yuyv => 2,
        }
    }
}

/// Why a buffer cannot be viewed as a frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ViewError {
    /// Width or height is zero.
    #[error("frame is empty ({width}×{height}); the camera or file delivered no pixels")]
    Empty {
        /// Width given.
        width: u32,
        /// Height given.
        height: u32,
    },
    /// Width or height beyond [`MAX_DIMENSION`].
    #[error("frame {width}×{height} exceeds the {max}×{max} limit; check the capture size")]
    TooLarge {
        /// Width given.
        width: u32,
        /// Height given.
        height: u32,
        /// The limit.
        max: u32,
    },
    /// Stride shorter than one row of pixels.
    #[error("row stride {stride} is shorter than a row of {width} pixels ({min} bytes)")]
    StrideTooSmall {
        /// Stride given.
        stride: usize,
        /// Width given.
        width: u32,
        /// Bytes one row needs.
        min: usize,
    },
    /// The buffer does not hold `height` rows.
    #[error("frame buffer has {len} bytes, {width}×{height} needs {min}; the frame is truncated")]
    BufferTooShort {
        /// Bytes given.
        len: usize,
        /// Bytes needed.
        min: usize,
        /// Width given.
        width: u32,
        /// Height given.
        height: u32,
    },
    /// YUYV needs an even width (pixels come in pairs).
    #[error("YUYV frame width {width} is odd; YUYV packs pixels in pairs")]
    OddYuyvWidth {
        /// Width given.
        width: u32,
    },
}

/// A borrowed, size-checked frame.
#[derive(Debug, Clone, Copy)]
pub struct ImageView<'a> {
    data: &'a [u8],
    width: u32,
    height: u32,
    stride: usize,
    format: PixelFormat,
}

impl<'a> ImageView<'a> {
    /// Checks the sizes once; later code can index rows without re-checking.
    pub fn new(
        data: &'a [u8],
        width: u32,
        height: u32,
        stride: usize,
        format: PixelFormat,
    ) -> Result<Self, ViewError> {
        if width == 0 || height == 0 {
            return Err(ViewError::Empty { width, height });
        }
        if width > MAX_DIMENSION || height > MAX_DIMENSION {
            return Err(ViewError::TooLarge {
                width,
                height,
                max: MAX_DIMENSION,
            });
        }
        if format == PixelFormat::Yuyv && !width.is_multiple_of(2) {
            return Err(ViewError::OddYuyvWidth { width });
        }
        // Cannot overflow: both factors are at most 8192 × 4.
        let row = width as usize * format.bytes_per_pixel() as usize;
        if stride < row {
            return Err(ViewError::StrideTooSmall {
                stride,
                width,
                min: row,
            });
        }
        let min = stride
            .checked_mul(height as usize - 1)
            .and_then(|v| v.checked_add(row))
            .unwrap_or(usize::MAX);
        if data.len() < min {
            return Err(ViewError::BufferTooShort {
                len: data.len(),
                min,
                width,
                height,
            });
        }
        Ok(ImageView {
            data,
            width,
            height,
            stride,
            format,
        })
    }

    /// A tightly packed frame (stride = width × bytes per pixel).
    pub fn packed(
        data: &'a [u8],
        width: u32,
        height: u32,
        format: PixelFormat,
    ) -> Result<Self, ViewError> {
        let stride = (width as usize).saturating_mul(format.bytes_per_pixel() as usize);
        Self::new(data, width, height, stride, format)
    }

    /// The part `[x0, y0, x1, y1]` (inclusive, clamped to the frame) as a view of the same
    /// buffer, or `None` when it is empty. A YUYV crop starts and ends on pixel pairs.
    #[must_use]
    pub fn crop(&self, rect: [u32; 4]) -> Option<ImageView<'a>> {
        let [mut x0, y0, x1, y1] = rect;
        let mut x1 = x1.min(self.width - 1);
        let y1 = y1.min(self.height - 1);
        if self.format == PixelFormat::Yuyv {
            // The width is even, so the last column is odd: the pair's end stays inside.
            x0 &= !1;
            x1 |= 1;
        }
        if x0 > x1 || y0 > y1 {
            return None;
        }
        let (w, h) = (x1 - x0 + 1, y1 - y0 + 1);
        let bpp = self.format.bytes_per_pixel() as usize;
        let start = self.stride * y0 as usize + x0 as usize * bpp;
        let data = self.data.get(start..)?;
        ImageView::new(data, w, h, self.stride, self.format).ok()
    }

    /// Width in pixels.
    #[must_use]
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Height in pixels.
    #[must_use]
    pub fn height(&self) -> u32 {
        self.height
    }
    /// Pixel layout.
    #[must_use]
    pub fn format(&self) -> PixelFormat {
        self.format
    }

    /// The bytes of row `y` (exactly one row of pixels), or an empty slice past the end.
    #[must_use]
    pub fn row(&self, y: u32) -> &'a [u8] {
        let row = self.width as usize * self.format.bytes_per_pixel() as usize;
        let start = self.stride.saturating_mul(y as usize);
        self.data
            .get(start..start.saturating_add(row))
            .unwrap_or(&[])
    }

    /// R, G, B of pixel (x, y); black outside the frame.
    #[must_use]
    pub fn rgb(&self, x: u32, y: u32) -> [u8; 3] {
        let row = self.row(y);
        let x = x as usize;
        match self.format {
            PixelFormat::Rgb8 => match row.get(x * 3..x * 3 + 3) {
                Some(p) => [p[0], p[1], p[2]],
                None => [0; 3],
            },
            PixelFormat::Rgba8 => match row.get(x * 4..x * 4 + 3) {
                Some(p) => [p[0], p[1], p[2]],
                None => [0; 3],
            },
            PixelFormat::Bgra8 => match row.get(x * 4..x * 4 + 3) {
                Some(p) => [p[2], p[1], p[0]],
                None => [0; 3],
            },
            PixelFormat::Yuyv => {
                let pair = (x / 2) * 4;
                match row.get(pair..pair + 4) {
                    Some(p) => {
                        let y = if x.is_multiple_of(2) { p[0] } else { p[2] };
                        yuv_to_rgb(y, p[1], p[3])
                    }
                    None => [0; 3],
                }
            }
        }
    }
}

/// BT.601 limited-range YCbCr → RGB in integer maths (identical on every target).
#[must_use]
pub fn yuv_to_rgb(y: u8, u: u8, v: u8) -> [u8; 3] {
    let c = (i32::from(y) - 16).max(0) * 298;
    let d = i32::from(u) - 128;
    let e = i32::from(v) - 128;
    let clamp = |x: i32| ((x + 128) >> 8).clamp(0, 255) as u8;
    [
        clamp(c + 409 * e),
        clamp(c - 100 * d - 208 * e),
        clamp(c + 516 * d),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec::Vec;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn a_crop_shows_the_frames_pixels_at_its_offset(
            w in 1u32..24, h in 1u32..24, pad in 0usize..5, fmt in 0usize..4,
            rect in proptest::array::uniform4(0u32..30), seed in any::<u64>(),
        ) {
            let format = [PixelFormat::Rgb8, PixelFormat::Rgba8, PixelFormat::Bgra8, PixelFormat::Yuyv][fmt];
            let w = if format == PixelFormat::Yuyv { (w + 1) & !1 } else { w };
            let stride = w as usize * format.bytes_per_pixel() as usize + pad;
            let buf: Vec<u8> = (0..stride * h as usize)
                .map(|i| (seed.wrapping_mul(i as u64 + 1) >> 7) as u8)
                .collect();
            let frame = ImageView::new(&buf, w, h, stride, format).unwrap();
            let Some(c) = frame.crop(rect) else {
                return Ok(());
            };
            let x0 = if format == PixelFormat::Yuyv { rect[0] & !1 } else { rect[0] };
            prop_assert!(c.width() >= 1 && x0 + c.width() <= w && rect[1] + c.height() <= h);
            for y in 0..c.height() {
                for x in 0..c.width() {
                    prop_assert_eq!(c.rgb(x, y), frame.rgb(x0 + x, rect[1] + y));
                }
            }
        }
    }

    #[test]
    fn rejects_bad_sizes_with_typed_errors() {
        let buf = [0u8; 12];
        assert!(matches!(
            ImageView::packed(&buf, 0, 1, PixelFormat::Rgb8),
            Err(ViewError::Empty { .. })
        ));
        assert!(ImageView::packed(&buf, 2, 2, PixelFormat::Rgb8).is_ok());
        assert!(matches!(
            ImageView::packed(&buf, 3, 2, PixelFormat::Rgb8),
            Err(ViewError::BufferTooShort { min: 18, .. })
        ));
        assert!(matches!(
            ImageView::new(&buf, 2, 2, 5, PixelFormat::Rgb8),
            Err(ViewError::StrideTooSmall { .. })
        ));
        assert!(matches!(
            ImageView::packed(&buf, 9000, 1, PixelFormat::Rgb8),
            Err(ViewError::TooLarge { .. })
        ));
        assert!(matches!(
            ImageView::packed(&buf, 3, 1, PixelFormat::Yuyv),
            Err(ViewError::OddYuyvWidth { .. })
        ));
        // The last row need not be padded to the full stride.
        assert!(ImageView::new(&buf, 1, 2, 9, PixelFormat::Rgb8).is_ok());
    }

    #[test]
    fn formats_agree_on_a_pixel() {
        let rgb = [10u8, 20, 30];
        let rgba = [10u8, 20, 30, 255];
        let bgra = [30u8, 20, 10, 255];
        for (buf, f) in [
            (&rgb[..], PixelFormat::Rgb8),
            (&rgba[..], PixelFormat::Rgba8),
            (&bgra[..], PixelFormat::Bgra8),
        ] {
            assert_eq!(
                ImageView::packed(buf, 1, 1, f).unwrap().rgb(0, 0),
                [10, 20, 30]
            );
        }
        assert_eq!(yuv_to_rgb(235, 128, 128), [255, 255, 255]);
        assert_eq!(yuv_to_rgb(16, 128, 128), [0, 0, 0]);
    }

    proptest! {
        #[test]
        fn any_sizes_never_panic(len in 0usize..64, w in 0u32..10, h in 0u32..10, stride in 0usize..40, f in 0u8..4) {
            let buf = std::vec![7u8; len];
            let format = [PixelFormat::Rgb8, PixelFormat::Rgba8, PixelFormat::Bgra8, PixelFormat::Yuyv][f as usize];
            if let Ok(v) = ImageView::new(&buf, w, h, stride, format) {
                for y in 0..h { for x in 0..w { let _ = v.rgb(x, y); } }
                prop_assert!(v.row(h - 1).len() == (w * format.bytes_per_pixel()) as usize);
            }
        }
    }
}
