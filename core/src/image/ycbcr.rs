//! Planar Y′CbCr to packed RGB8 and back (BT.601 matrix): the decoding and encoding of y4m
//! video frames. In the core, so it runs optimised wherever the shells are built and the same
//! bits come out on every target.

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

/// Converts `planes` (Y, then Cb and Cr as `chroma` says; samples in `range`) of a
/// `width × height` frame to packed RGB8 in `out` (resized to `3 × width × height`). Samples
/// missing from a short buffer count as zero luma and neutral chroma, so no input panics.
pub fn planes_to_rgb_into(
    planes: &[u8],
    width: usize,
    height: usize,
    chroma: ChromaPlanes,
    range: YuvRange,
    out: &mut Vec<u8>,
) {
    // R = Y' + kr·Cr, G = Y' − kgu·Cb − kgv·Cr, B = Y' + kb·Cb, Y' = (Y − offset)·scale.
    let (offset, scale, kr, kgu, kgv, kb) = match range {
        YuvRange::Full => (0.0, 1.0, 1.402, 0.344_136, 0.714_136, 1.772),
        YuvRange::Limited => (16.0, 1.164_383, 1.596_027, 0.391_762, 0.812_968, 2.017_232),
    };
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
            let luma = (f32::from(y_plane.get(i).copied().unwrap_or(0)) - offset) * scale;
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
                px[0] = clamp_u8(luma + kr * v);
                px[1] = clamp_u8(luma - kgu * u - kgv * v);
                px[2] = clamp_u8(luma + kb * u);
            }
        }
    }
}

/// The range of the Y, Cb, Cr samples (BT.601 matrix either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YuvRange {
    /// 0–255, the JPEG convention (`C420jpeg` files here).
    Full,
    /// Y 16–235, chroma 16–240: "studio" range, what browsers assume for camera frames.
    Limited,
}

impl YuvRange {
    fn luma(self, r: f32, g: f32, b: f32) -> u8 {
        match self {
            YuvRange::Full => clamp_u8(0.299 * r + 0.587 * g + 0.114 * b),
            YuvRange::Limited => clamp_u8(16.0 + (65.481 * r + 128.553 * g + 24.966 * b) / 255.0),
        }
    }

    fn chroma(self, r: f32, g: f32, b: f32) -> (u8, u8) {
        match self {
            YuvRange::Full => (
                clamp_u8(128.0 - 0.168_736 * r - 0.331_264 * g + 0.5 * b),
                clamp_u8(128.0 + 0.5 * r - 0.418_688 * g - 0.081_312 * b),
            ),
            YuvRange::Limited => (
                clamp_u8(128.0 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255.0),
                clamp_u8(128.0 + (112.0 * r - 93.786 * g - 18.214 * b) / 255.0),
            ),
        }
    }
}

/// Packed RGB8 (`width × height × 3` bytes; pixels past the end of a short buffer count as
/// black) to planar 4:2:0 (Y, Cb, Cr) in `range` into `out`: chroma planes ⌈w/2⌉ × ⌈h/2⌉,
/// each the mean of the pixels of its block inside the frame.
pub fn rgb_to_420_into(
    rgb: &[u8],
    width: usize,
    height: usize,
    range: YuvRange,
    out: &mut Vec<u8>,
) {
    let (w, h) = (width, height);
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    out.clear();
    out.resize(w * h + 2 * cw * ch, 0);
    let (y_plane, uv) = out.split_at_mut(w * h);
    let (u_plane, v_plane) = uv.split_at_mut(cw * ch);
    for (px, y) in rgb.chunks_exact(3).zip(y_plane.iter_mut()) {
        *y = range.luma(f32::from(px[0]), f32::from(px[1]), f32::from(px[2]));
    }
    let sample = |i: usize| f32::from(rgb.get(i).copied().unwrap_or(0));
    for cy in 0..ch {
        for cx in 0..cw {
            let (mut s, mut n) = ([0.0f32; 3], 0.0f32);
            for y in 2 * cy..(2 * cy + 2).min(h) {
                for x in 2 * cx..(2 * cx + 2).min(w) {
                    let o = (y * w + x) * 3;
                    for (k, acc) in s.iter_mut().enumerate() {
                        *acc += sample(o + k);
                    }
                    n += 1.0;
                }
            }
            let [r, g, b] = s.map(|v| v / n);
            let (u, v) = range.chroma(r, g, b);
            if let (Some(us), Some(vs)) =
                (u_plane.get_mut(cy * cw + cx), v_plane.get_mut(cy * cw + cx))
            {
                (*us, *vs) = (u, v);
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
        planes_to_rgb_into(&planes, 2, 2, ChromaPlanes::Half, YuvRange::Full, &mut out);
        assert_eq!(out, vec![0, 0, 0, 128, 128, 128, 255, 255, 255, 64, 64, 64]);
        // White with the most red chroma: R saturates at 255, G drops by 0.714 × 127.
        planes_to_rgb_into(
            &[255, 128, 255],
            1,
            1,
            ChromaPlanes::Full,
            YuvRange::Full,
            &mut out,
        );
        assert_eq!(out, vec![255, 164, 255]);
        // Black with the least: clamps at 0 from below.
        planes_to_rgb_into(
            &[0, 0, 128],
            1,
            1,
            ChromaPlanes::Full,
            YuvRange::Full,
            &mut out,
        );
        assert_eq!(out, vec![0, 44, 0]);
    }

    #[test]
    fn grey_encodes_to_neutral_chroma_and_back_in_both_ranges() {
        let rgb = [100u8; 3 * 3 * 3];
        let mut planes = Vec::new();
        let mut back = Vec::new();
        rgb_to_420_into(&rgb, 3, 3, YuvRange::Full, &mut planes);
        // 9 luma samples, then 2 × 2 Cb and 2 × 2 Cr.
        assert_eq!(planes.len(), 9 + 8);
        assert!(planes[..9].iter().all(|&v| v == 100));
        assert!(planes[9..].iter().all(|&v| v == 128));
        planes_to_rgb_into(&planes, 3, 3, ChromaPlanes::Half, YuvRange::Full, &mut back);
        assert_eq!(back, rgb);
        rgb_to_420_into(&rgb, 3, 3, YuvRange::Limited, &mut planes);
        // 16 + 219 · 100 / 255 = 101.9.
        assert!(planes[..9].iter().all(|&v| v == 102));
        // (102 − 16) · 1.164 = 100.1: back to the grey it was.
        planes_to_rgb_into(
            &planes,
            3,
            3,
            ChromaPlanes::Half,
            YuvRange::Limited,
            &mut back,
        );
        assert_eq!(back, rgb);
        // A short buffer: no panic, the missing pixels count as black.
        rgb_to_420_into(&rgb[..5], 3, 3, YuvRange::Full, &mut planes);
        assert_eq!(planes.len(), 17);
    }

    #[test]
    fn short_buffers_decode_as_black_and_neutral_without_panicking() {
        let mut out = vec![9; 4];
        planes_to_rgb_into(&[200], 3, 2, ChromaPlanes::Half, YuvRange::Full, &mut out);
        assert_eq!(out.len(), 18);
        assert_eq!(&out[..3], &[200, 200, 200]);
        assert!(out[3..].iter().all(|&v| v == 0));
        planes_to_rgb_into(&[], 0, 5, ChromaPlanes::None, YuvRange::Full, &mut out);
        assert!(out.is_empty());
    }
}
