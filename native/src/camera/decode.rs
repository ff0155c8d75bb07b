//! What the camera driver hands over, decoded to packed RGB: YUYV (4:2:2, BT.601 limited
//! range) of any stride, and MJPEG through `zune-jpeg`, with the standard Huffman tables
//! inserted when a webcam omits them (many do, as the MJPEG format allows). Bad bytes give a
//! typed [`FrameError`], never a panic.

use std::borrow::Cow;

/// Why one frame could not be turned into RGB.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// Width or height is zero, or the frame is too large to address.
    #[error("bad frame size {width}x{height}")]
    BadSize {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// YUYV carries two pixels per macropixel: the width must be even.
    #[error("YUYV width {width} is odd")]
    OddWidth {
        /// Width.
        width: u32,
    },
    /// The row stride is shorter than a row.
    #[error("stride {stride} is shorter than a row of {min} bytes")]
    BadStride {
        /// Stride given.
        stride: usize,
        /// Bytes in one row.
        min: usize,
    },
    /// The buffer holds fewer bytes than the frame needs.
    #[error("frame has {len} bytes, expected at least {expected}")]
    Short {
        /// Bytes present.
        len: usize,
        /// Bytes needed.
        expected: usize,
    },
    /// The JPEG data could not be decoded.
    #[error("MJPEG decode failed: {0}")]
    Mjpeg(String),
    /// The JPEG decoded to a different size than negotiated.
    #[error("MJPEG frame is {width}x{height}, expected {expected_width}x{expected_height}")]
    MjpegSize {
        /// Decoded width.
        width: u32,
        /// Decoded height.
        height: u32,
        /// Negotiated width.
        expected_width: u32,
        /// Negotiated height.
        expected_height: u32,
    },
}

/// One BT.601 limited-range (Y 16..235, Cb/Cr 16..240) YCbCr sample to RGB, in integer maths
/// (8-bit fixed point, coefficients ×256 and rounded). This is the core's conversion
/// (`hrc_core::image::view::yuv_to_rgb`), so a YUYV frame converted here gives exactly the
/// pixels the recogniser would read from the same YUYV bytes in the browser or under wasm.
#[inline]
#[must_use]
pub fn ycbcr601_to_rgb(y: u8, cb: u8, cr: u8) -> [u8; 3] {
    hrc_core::image::view::yuv_to_rgb(y, cb, cr)
}

/// Converts a YUYV 4:2:2 frame (`Y0 U Y1 V` per two pixels, rows `stride` bytes apart) to
/// packed RGB8 in `dst` (resized to `width * height * 3`).
///
/// # Errors
/// A zero or odd width, a stride shorter than a row, or a buffer shorter than the frame.
pub fn yuyv_to_rgb(
    src: &[u8],
    width: u32,
    height: u32,
    stride: usize,
    dst: &mut Vec<u8>,
) -> Result<(), FrameError> {
    if width == 0 || height == 0 {
        return Err(FrameError::BadSize { width, height });
    }
    if width & 1 == 1 {
        return Err(FrameError::OddWidth { width });
    }
    let w = width as usize;
    let h = height as usize;
    let row = w * 2;
    if stride < row {
        return Err(FrameError::BadStride { stride, min: row });
    }
    // The last row needs only `row` bytes, not a full stride.
    let expected = stride
        .checked_mul(h - 1)
        .and_then(|v| v.checked_add(row))
        .ok_or(FrameError::BadSize { width, height })?;
    if src.len() < expected {
        return Err(FrameError::Short {
            len: src.len(),
            expected,
        });
    }
    dst.clear();
    dst.resize(w * h * 3, 0);
    for (src_row, dst_row) in src.chunks(stride).zip(dst.chunks_exact_mut(w * 3)) {
        let src_row = src_row.get(..row).unwrap_or(&[]);
        for (m, px) in src_row.chunks_exact(4).zip(dst_row.chunks_exact_mut(6)) {
            let (y0, u, y1, v) = (m[0], m[1], m[2], m[3]);
            px[..3].copy_from_slice(&ycbcr601_to_rgb(y0, u, v));
            px[3..].copy_from_slice(&ycbcr601_to_rgb(y1, u, v));
        }
    }
    Ok(())
}

// The standard Huffman tables of ITU-T T.81 Annex K.3 (tables K.3–K.6): 16 code-length counts,
// then the symbol values. Many webcams send MJPEG frames without a DHT segment and expect
// the decoder to use exactly these (the OpenDML MJPEG convention).
const DC_LUMA_BITS: [u8; 16] = [0, 1, 5, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0];

const DC_CHROMA_BITS: [u8; 16] = [0, 3, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0];

const DC_VALUES: [u8; 12] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11];

const AC_LUMA_BITS: [u8; 16] = [0, 2, 1, 3, 3, 2, 4, 3, 5, 5, 4, 4, 0, 0, 1, 0x7D];

const AC_LUMA_VALUES: [u8; 162] = [
    0x01, 0x02, 0x03, 0x00, 0x04, 0x11, 0x05, 0x12, 0x21, 0x31, 0x41, 0x06, 0x13, 0x51, 0x61, 0x07,
    0x22, 0x71, 0x14, 0x32, 0x81, 0x91, 0xA1, 0x08, 0x23, 0x42, 0xB1, 0xC1, 0x15, 0x52, 0xD1, 0xF0,
    0x24, 0x33, 0x62, 0x72, 0x82, 0x09, 0x0A, 0x16, 0x17, 0x18, 0x19, 0x1A, 0x25, 0x26, 0x27, 0x28,
    0x29, 0x2A, 0x34, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3A, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48, 0x49,
    0x4A, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5A, 0x63, 0x64, 0x65, 0x66, 0x67, 0x68, 0x69,
    0x6A, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7A, 0x83, 0x84, 0x85, 0x86, 0x87, 0x88, 0x89,
    0x8A, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9A, 0xA2, 0xA3, 0xA4, 0xA5, 0xA6, 0xA7,
    0xA8, 0xA9, 0xAA, 0xB2, 0xB3, 0xB4, 0xB5, 0xB6, 0xB7, 0xB8, 0xB9, 0xBA, 0xC2, 0xC3, 0xC4, 0xC5,
    0xC6, 0xC7, 0xC8, 0xC9, 0xCA, 0xD2, 0xD3, 0xD4, 0xD5, 0xD6, 0xD7, 0xD8, 0xD9, 0xDA, 0xE1, 0xE2,
    0xE3, 0xE4, 0xE5, 0xE6, 0xE7, 0xE8, 0xE9, 0xEA, 0xF1, 0xF2, 0xF3, 0xF4, 0xF5, 0xF6, 0xF7, 0xF8,
    0xF9, 0xFA,
];

const AC_CHROMA_BITS: [u8; 16] = [0, 2, 1, 2, 4, 4, 3, 4, 7, 5, 4, 4, 0, 1, 2, 0x77];

const AC_CHROMA_VALUES: [u8; 162] = [
    0x00, 0x01, 0x02, 0x03, 0x11, 0x04, 0x05, 0x21, 0x31, 0x06, 0x12, 0x41, 0x51, 0x07, 0x61, 0x71,
    0x13, 0x22, 0x32, 0x81, 0x08, 0x14, 0x42, 0x91, 0xA1, 0xB1, 0xC1, 0x09, 0x23, 0x33, 0x52, 0xF0,
    0x15, 0x62, 0x72, 0xD1, 0x0A, 0x16, 0x24, 0x34, 0xE1, 0x25, 0xF1, 0x17, 0x18, 0x19, 0x1A, 0x26,
    0x27, 0x28, 0x29, 0x2A, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3A, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48,
    0x49, 0x4A, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5A, 0x63, 0x64, 0x65, 0x66, 0x67, 0x68,
    0x69, 0x6A, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7A, 0x82, 0x83, 0x84, 0x85, 0x86, 0x87,
    0x88, 0x89, 0x8A, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9A, 0xA2, 0xA3, 0xA4, 0xA5,
    0xA6, 0xA7, 0xA8, 0xA9, 0xAA, 0xB2, 0xB3, 0xB4, 0xB5, 0xB6, 0xB7, 0xB8, 0xB9, 0xBA, 0xC2, 0xC3,
    0xC4, 0xC5, 0xC6, 0xC7, 0xC8, 0xC9, 0xCA, 0xD2, 0xD3, 0xD4, 0xD5, 0xD6, 0xD7, 0xD8, 0xD9, 0xDA,
    0xE2, 0xE3, 0xE4, 0xE5, 0xE6, 0xE7, 0xE8, 0xE9, 0xEA, 0xF2, 0xF3, 0xF4, 0xF5, 0xF6, 0xF7, 0xF8,
    0xF9, 0xFA,
];

/// The DHT segment (marker included) holding the four standard tables.
#[must_use]
pub fn standard_dht_segment() -> Vec<u8> {
    let tables: [(u8, &[u8; 16], &[u8]); 4] = [
        (0x00, &DC_LUMA_BITS, &DC_VALUES),
        (0x01, &DC_CHROMA_BITS, &DC_VALUES),
        (0x10, &AC_LUMA_BITS, &AC_LUMA_VALUES),
        (0x11, &AC_CHROMA_BITS, &AC_CHROMA_VALUES),
    ];
    let body: usize = tables.iter().map(|(_, b, v)| 1 + b.len() + v.len()).sum();
    let len = 2 + body; // the length field counts itself
    let mut seg = Vec::with_capacity(2 + len);
    seg.extend_from_slice(&[0xFF, 0xC4]);
    // 418 bytes: fits in u16 by construction.
    seg.extend_from_slice(&u16::try_from(len).unwrap_or(u16::MAX).to_be_bytes());
    for (class_id, bits, values) in tables {
        seg.push(class_id);
        seg.extend_from_slice(bits);
        seg.extend_from_slice(values);
    }
    seg
}

/// Where the DHT segment must go when `jpeg` lacks one: the offset of its SOS marker, or
/// `None` if it already has a DHT before the scan (or is not a parseable JPEG, which the
/// decoder will then report).
fn missing_dht_insert_point(jpeg: &[u8]) -> Option<usize> {
    if jpeg.get(..2) != Some(&[0xFF, 0xD8]) {
        return None;
    }
    let mut i = 2;
    loop {
        // Markers may be preceded by any number of 0xFF fill bytes.
        while jpeg.get(i) == Some(&0xFF) && jpeg.get(i + 1) == Some(&0xFF) {
            i += 1;
        }
        if jpeg.get(i) != Some(&0xFF) {
            return None;
        }
        let marker = *jpeg.get(i + 1)?;
        match marker {
            0xC4 => return None,
            0xDA => return Some(i),
            // Standalone markers without a length.
            0x01 | 0xD0..=0xD7 => i += 2,
            _ => {
                let hi = *jpeg.get(i + 2)?;
                let lo = *jpeg.get(i + 3)?;
                let seg_len = usize::from(u16::from_be_bytes([hi, lo]));
                if seg_len < 2 {
                    return None;
                }
                i += 2 + seg_len;
            }
        }
    }
}

/// Returns `jpeg` with the standard DHT segment inserted before the scan when the frame has
/// no Huffman tables of its own (borrowed unchanged otherwise).
#[must_use]
pub fn insert_default_dht(jpeg: &[u8]) -> Cow<'_, [u8]> {
    match missing_dht_insert_point(jpeg) {
        None => Cow::Borrowed(jpeg),
        Some(at) => {
            let dht = standard_dht_segment();
            let mut out = Vec::with_capacity(jpeg.len() + dht.len());
            out.extend_from_slice(jpeg.get(..at).unwrap_or(&[]));
            out.extend_from_slice(&dht);
            out.extend_from_slice(jpeg.get(at..).unwrap_or(&[]));
            Cow::Owned(out)
        }
    }
}

/// Decodes one MJPEG frame to packed RGB8 in `dst`, inserting the standard Huffman tables
/// when the frame has none. Returns the decoded (width, height).
///
/// # Errors
/// Undecodable data ([`FrameError::Mjpeg`]).
pub fn mjpeg_to_rgb(jpeg: &[u8], dst: &mut Vec<u8>) -> Result<(u32, u32), FrameError> {
    use zune_jpeg::zune_core::colorspace::ColorSpace;
    use zune_jpeg::zune_core::options::DecoderOptions;

    let data = insert_default_dht(jpeg);
    let options = DecoderOptions::default().jpeg_set_out_colorspace(ColorSpace::RGB);
    // A decoder bug on a corrupt frame must cost one frame, not the station: contain a panic
    // inside the dependency and report it as a bad frame.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut dec = zune_jpeg::JpegDecoder::new_with_options(
            zune_jpeg::zune_core::bytestream::ZCursor::new(&data[..]),
            options,
        );
        dec.decode_headers()
            .map_err(|e| FrameError::Mjpeg(format!("{e:?}")))?;
        let (w, h) = dec
            .dimensions()
            .ok_or_else(|| FrameError::Mjpeg("no dimensions after headers".to_owned()))?;
        let size = dec
            .output_buffer_size()
            .ok_or_else(|| FrameError::Mjpeg("no output size after headers".to_owned()))?;
        if size != w * h * 3 {
            return Err(FrameError::Mjpeg(format!(
                "decoder output is {size} bytes, not RGB {w}x{h}"
            )));
        }
        dst.clear();
        dst.resize(size, 0);
        dec.decode_into(dst)
            .map_err(|e| FrameError::Mjpeg(format!("{e:?}")))?;
        Ok((w, h))
    }));
    let (w, h) = match result {
        Ok(r) => r?,
        Err(_) => return Err(FrameError::Mjpeg("decoder panicked".to_owned())),
    };
    let w = u32::try_from(w).map_err(|_| FrameError::Mjpeg("width overflow".to_owned()))?;
    let h = u32::try_from(h).map_err(|_| FrameError::Mjpeg("height overflow".to_owned()))?;
    Ok((w, h))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bt601_reference_points() {
        // Limited range: Y 16 is black, Y 235 is white, neutral chroma gives grey.
        assert_eq!(ycbcr601_to_rgb(16, 128, 128), [0, 0, 0]);
        assert_eq!(ycbcr601_to_rgb(235, 128, 128), [255, 255, 255]);
        assert_eq!(ycbcr601_to_rgb(126, 128, 128), [128, 128, 128]);
        // Below black and above white clamp.
        assert_eq!(ycbcr601_to_rgb(0, 128, 128), [0, 0, 0]);
        assert_eq!(ycbcr601_to_rgb(255, 128, 128), [255, 255, 255]);
        // BT.601 limited-range primaries (Y, Cb, Cr of 100 % red, green, blue).
        let near = |a: [u8; 3], b: [u8; 3]| a.iter().zip(b).all(|(x, y)| x.abs_diff(y) <= 2);
        assert!(near(ycbcr601_to_rgb(81, 90, 240), [255, 0, 0]));
        assert!(near(ycbcr601_to_rgb(145, 54, 34), [0, 255, 0]));
        assert!(near(ycbcr601_to_rgb(41, 240, 110), [0, 0, 255]));
    }

    #[test]
    fn yuyv_frames_match_the_core_view_pixel_for_pixel() {
        use hrc_core::image::{ImageView, PixelFormat as CorePf};
        let (w, h) = (8u32, 4u32);
        let src: Vec<u8> = (0..w * h * 2).map(|i| (i * 37 % 256) as u8).collect();
        let mut dst = Vec::new();
        yuyv_to_rgb(&src, w, h, w as usize * 2, &mut dst).unwrap();
        let view = ImageView::packed(&src, w, h, CorePf::Yuyv).unwrap();
        for y in 0..h {
            for x in 0..w {
                let i = ((y * w + x) * 3) as usize;
                assert_eq!(&dst[i..i + 3], &view.rgb(x, y), "pixel ({x}, {y})");
            }
        }
    }

    #[test]
    fn yuyv_two_pixels_share_chroma() {
        let src = [16, 128, 235, 128];
        let mut dst = Vec::new();
        yuyv_to_rgb(&src, 2, 1, 4, &mut dst).unwrap();
        assert_eq!(dst, vec![0, 0, 0, 255, 255, 255]);
    }

    #[test]
    fn yuyv_honours_stride_padding() {
        // 2x2 frame with 4 padding bytes per row; the padding must be ignored.
        let src = [
            16, 128, 16, 128, 9, 9, 9, 9, //
            235, 128, 235, 128, 9, 9, 9, 9,
        ];
        let mut dst = Vec::new();
        yuyv_to_rgb(&src, 2, 2, 8, &mut dst).unwrap();
        assert_eq!(dst, [[0u8; 6], [255u8; 6]].concat());
        // The last row may stop right after its pixels.
        yuyv_to_rgb(&src[..12], 2, 2, 8, &mut dst).unwrap();
        assert_eq!(dst, [[0u8; 6], [255u8; 6]].concat());
    }

    #[test]
    fn yuyv_rejects_bad_input() {
        let mut dst = Vec::new();
        assert_eq!(
            yuyv_to_rgb(&[0; 8], 0, 1, 4, &mut dst),
            Err(FrameError::BadSize {
                width: 0,
                height: 1
            })
        );
        assert_eq!(
            yuyv_to_rgb(&[0; 8], 3, 1, 6, &mut dst),
            Err(FrameError::OddWidth { width: 3 })
        );
        assert_eq!(
            yuyv_to_rgb(&[0; 8], 2, 1, 3, &mut dst),
            Err(FrameError::BadStride { stride: 3, min: 4 })
        );
        assert_eq!(
            yuyv_to_rgb(&[0; 7], 2, 2, 4, &mut dst),
            Err(FrameError::Short {
                len: 7,
                expected: 8
            })
        );
    }

    proptest::proptest! {
        #[test]
        fn yuyv_never_panics_and_sizes_output(
            src in proptest::collection::vec(proptest::num::u8::ANY, 0..200),
            w in 0u32..12, h in 0u32..6, pad in 0usize..4,
        ) {
            let mut dst = Vec::new();
            let stride = w as usize * 2 + pad;
            if yuyv_to_rgb(&src, w, h, stride, &mut dst).is_ok() {
                proptest::prop_assert_eq!(dst.len(), (w * h * 3) as usize);
            }
        }

        #[test]
        fn neutral_chroma_is_grey_and_monotone(y in 0u8..255) {
            let a = ycbcr601_to_rgb(y, 128, 128);
            let b = ycbcr601_to_rgb(y + 1, 128, 128);
            proptest::prop_assert!(a[0] == a[1] && a[1] == a[2]);
            proptest::prop_assert!(b[0] >= a[0]);
        }

        #[test]
        fn dht_insertion_never_panics(src in proptest::collection::vec(proptest::num::u8::ANY, 0..64)) {
            let mut with_soi = vec![0xFF, 0xD8];
            with_soi.extend_from_slice(&src);
            let _ = insert_default_dht(&with_soi);
            let _ = insert_default_dht(&src);
        }

        #[test]
        fn mjpeg_garbage_is_an_error_not_a_panic(src in proptest::collection::vec(proptest::num::u8::ANY, 0..256)) {
            let mut with_soi = vec![0xFF, 0xD8];
            with_soi.extend_from_slice(&src);
            let mut dst = Vec::new();
            proptest::prop_assert!(mjpeg_to_rgb(&with_soi, &mut dst).is_err());
        }
    }

    #[test]
    fn standard_dht_has_the_right_length() {
        let seg = standard_dht_segment();
        assert_eq!(seg.len(), 420);
        assert_eq!(&seg[..4], &[0xFF, 0xC4, 0x01, 0xA2]);
        // Each table's value count equals the sum of its bit counts.
        assert_eq!(
            DC_LUMA_BITS.iter().map(|&b| usize::from(b)).sum::<usize>(),
            12
        );
        assert_eq!(
            DC_CHROMA_BITS
                .iter()
                .map(|&b| usize::from(b))
                .sum::<usize>(),
            12
        );
        assert_eq!(
            AC_LUMA_BITS.iter().map(|&b| usize::from(b)).sum::<usize>(),
            162
        );
        assert_eq!(
            AC_CHROMA_BITS
                .iter()
                .map(|&b| usize::from(b))
                .sum::<usize>(),
            162
        );
    }
}
