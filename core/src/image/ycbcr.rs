//! Planar Y′CbCr to packed RGB8 (BT.601 matrix, full range): the decoding of y4m video
//! frames. In the core, so it runs optimised wherever the shells are built and the same bits
//! come out on every target.

use alloc::vec::Vec;

/// How the chroma planes follow the luma plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChromaPlanes {
    /// 4:2:0: Cb and Cr planes of ⌈W/2⌉ × ⌈H/2⌉.
    Half,
    /// 4:4:4: Cb and Cr planes of W × H.
    Full,
    /// Luma only (grey).
    None,
}

/// Converts `planes` (Y, then Cb and Cr as `chroma` says) of a `width × height` frame to
/// packed RGB8 in `out` (resized to `3 × width × height`). Samples missing from a short
/// buffer count as black luma and neutral chroma, so no input panics.
pub fn planes_to_rgb_into(
    planes: &[u8],
    width: usize,
    height: usize,
    chroma: ChromaPlanes,
    out: &mut Vec<u8>,
) {
    let (w, h) = (width, height);
    let (cw, ch) = match chroma {
        ChromaPlanes::Half => (w.div_ceil(2), h.div_ceil(2)),
        ChromaPlanes::Full | ChromaPlanes::None => (w, h),
    };
    out.clear();
    out.resize(w * h * 3, 0);
    let (y_plane, rest) = planes.split_at(planes.len().min(w * h));
    let (u_plane, v_plane) = rest.split_at(rest.len().min(cw * ch));
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let luma = f32::from(y_plane.get(i).copied().unwrap_or(0));
            let c = match chroma {
                ChromaPlanes::Half => (y / 2) * cw + x / 2,
                _ => i,
            };
            let (u, v) = match chroma {
                ChromaPlanes::None => (0.0, 0.0),
                _ => (
                    f32::from(u_plane.get(c).copied().unwrap_or(128)) - 128.0,
                    f32::from(v_plane.get(c).copied().unwrap_or(128)) - 128.0,
                ),
            };
            if let Some(px) = out.get_mut(3 * i..3 * i + 3) {
                px[0] = clamp_u8(luma + 1.402 * v);
                px[1] = clamp_u8(luma - 0.344_136 * u - 0.714_136 * v);
                px[2] = clamp_u8(luma + 1.772 * u);
            }
        }
    }
}

/// Rounds to the nearest 8-bit value, saturating.
fn clamp_u8(v: f32) -> u8 {
    // In [0.5, 255.5] after the clamp: the truncating cast is in range.
    (v + 0.5).clamp(0.0, 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;

    #[test]
    fn grey_neutral_and_saturated_colours_decode_as_bt601_says() {
        // 2 × 2 in 4:2:0: one chroma sample for all four pixels.
        let planes = [0, 128, 255, 64, 128, 128];
        let mut out = Vec::new();
        planes_to_rgb_into(&planes, 2, 2, ChromaPlanes::Half, &mut out);
        assert_eq!(out, vec![0, 0, 0, 128, 128, 128, 255, 255, 255, 64, 64, 64]);
        // White with the most red chroma: R saturates at 255, G drops by 0.714 × 127.
        planes_to_rgb_into(&[255, 128, 255], 1, 1, ChromaPlanes::Full, &mut out);
        assert_eq!(out, vec![255, 164, 255]);
        // Black with the least: clamps at 0 from below.
        planes_to_rgb_into(&[0, 0, 128], 1, 1, ChromaPlanes::Full, &mut out);
        assert_eq!(out, vec![0, 44, 0]);
    }

    #[test]
    fn short_buffers_decode_as_black_and_neutral_without_panicking() {
        let mut out = vec![9; 4];
        planes_to_rgb_into(&[200], 3, 2, ChromaPlanes::Half, &mut out);
        assert_eq!(out.len(), 18);
        assert_eq!(&out[..3], &[200, 200, 200]);
        assert!(out[3..].iter().all(|&v| v == 0));
        planes_to_rgb_into(&[], 0, 5, ChromaPlanes::None, &mut out);
        assert!(out.is_empty());
    }
}
