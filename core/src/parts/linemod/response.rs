//! Similarity lookup tables, response maps and their linearised memories (§2.4–2.5 of the
//! paper), and the scoring of a template at every grid position at once.

use alloc::vec::Vec;

use super::gradient::row;
use super::Feature;
use crate::image::plane::Plane;

/// Similarity of template orientation `i` with image orientation `j` (bins 0..8): OpenCV's
/// `SIMILARITY_LUT` values — 4 for the same bin, 3 for a neighbouring bin (22.5° apart,
/// cyclically: bins 7 and 0 are neighbours), 0 otherwise (≥ 45° apart).
#[must_use]
pub(crate) const fn similarity(i: u8, j: u8) -> u8 {
    let d = (i + 8 - j) % 8;
    let d = if d > 4 { 8 - d } else { d };
    match d {
        0 => 4,
        1 => 3,
        _ => 0,
    }
}

/// The best similarity with orientation `i` of any orientation whose bit is set in `nibble`,
/// orientations `4·high .. 4·high + 4` being bits 0..4.
const fn nibble_best(i: u8, nibble: usize, high: bool) -> u8 {
    let mut best = 0;
    let mut b = 0;
    while b < 4 {
        if nibble & (1 << b) != 0 {
            let s = similarity(i, b as u8 + if high { 4 } else { 0 });
            if s > best {
                best = s;
            }
        }
        b += 1;
    }
    best
}

const fn nibble_lut(high: bool) -> [[u8; 16]; 8] {
    let mut t = [[0u8; 16]; 8];
    let mut i = 0;
    while i < 8 {
        let mut n = 0;
        while n < 16 {
            t[i][n] = nibble_best(i as u8, n, high);
            n += 1;
        }
        i += 1;
    }
    t
}

/// Per template orientation, the response to the low nibble (orientations 0..4) of a
/// spread byte.
pub(crate) const LUT_LOW: [[u8; 16]; 8] = nibble_lut(false);
/// Per template orientation, the response to the high nibble (orientations 4..8).
pub(crate) const LUT_HIGH: [[u8; 16]; 8] = nibble_lut(true);

/// The response of orientation `label` to a spread byte: the paper's trick of two 16-entry
/// tables on its nibbles, and the larger of the two.
#[inline]
#[must_use]
pub(crate) const fn response(label: u8, spread: u8) -> u8 {
    let l = (label & 7) as usize;
    let lo = LUT_LOW[l][(spread & 15) as usize];
    let hi = LUT_HIGH[l][(spread >> 4) as usize];
    if lo > hi {
        lo
    } else {
        hi
    }
}

/// The bit of orientation `label` and those of its two neighbours (cyclically).
#[inline]
pub(crate) fn masks(label: u8) -> (u8, u8) {
    let same = 1u8 << (label & 7);
    (same, same.rotate_left(1) | same.rotate_right(1))
}

/// [`response`] by bit tests instead of table look-ups: without SSSE3's `pshufb` (x86_64's
/// baseline is SSE2) a table cannot be vectorised, compares and selects can. Equal to the
/// nibble tables for every byte and orientation (tested exhaustively).
#[inline(always)]
pub(crate) fn response_by_masks(same: u8, near: u8, spread: u8) -> u8 {
    let a = u8::from(spread & same != 0) * 4;
    let b = u8::from(spread & near != 0) * 3;
    a.max(b)
}

/// [`response`] for all 256 bytes, for scalar look-ups at level 0.
pub(crate) const RESPONSE: [[u8; 256]; 8] = {
    let mut t = [[0u8; 256]; 8];
    let mut i = 0;
    while i < 8 {
        let mut b = 0;
        while b < 256 {
            t[i][b] = response(i as u8, b as u8);
            b += 1;
        }
        i += 1;
    }
    t
};

/// The eight response maps of one pyramid level, linearised: for orientation `l` and cell
/// offset (dy, dx) in 0..T, row `l·T² + dy·T + dx` holds the responses at pixels
/// (gx·T + dx, gy·T + dy) for the padded grid ⌈w/T⌉ × ⌈h/T⌉ in row-major order (0 in the
/// padding). A feature (fx, fy) of a template at grid position j = gy·gw + gx reads the
/// entry `j + (fy/T)·gw + fx/T` of row (fy mod T, fx mod T): for all j at once, one
/// contiguous slice.
#[derive(Debug, Clone, Default)]
pub(crate) struct LinearMemories {
    /// Cell size T.
    pub(crate) t: usize,
    /// Grid width ⌈w/T⌉.
    pub(crate) gw: usize,
    /// Grid height ⌈h/T⌉.
    pub(crate) gh: usize,
    /// The linearised spread image (T² rows of gw·gh).
    lin: Vec<u8>,
    /// 8 · T² rows of gw·gh responses.
    data: Vec<u8>,
}

impl LinearMemories {
    /// Cells per row (gw · gh).
    pub(crate) fn len(&self) -> usize {
        self.gw * self.gh
    }

    /// Builds the memories of `spread` with cell size `t`.
    pub(crate) fn build(&mut self, spread: &Plane<u8>, t: usize) {
        let (w, h) = (spread.width, spread.height);
        let (gw, gh) = (w.div_ceil(t), h.div_ceil(t));
        let len = gw * gh;
        // Cells in the padding are never written: they stay 0 while the size is the same.
        if (self.t, self.gw, self.gh) != (t, gw, gh) || self.lin.len() != t * t * len {
            self.lin.clear();
            self.lin.resize(t * t * len, 0);
        }
        (self.t, self.gw, self.gh) = (t, gw, gh);
        for y in 0..h {
            let (dy, gy) = (y % t, y / t);
            let src = row(spread, y);
            for dx in 0..t {
                let start = (dy * t + dx) * len + gy * self.gw;
                let Some(dst) = self.lin.get_mut(start..start + self.gw) else {
                    continue;
                };
                for (d, &v) in dst.iter_mut().zip(src.iter().skip(dx).step_by(t)) {
                    *d = v;
                }
            }
        }
        // Every response is written below.
        self.data.resize(8 * t * t * len, 0);
        for (label, rows) in self.data.chunks_exact_mut((t * t * len).max(1)).enumerate() {
            let (same, near) = masks(label as u8);
            for (d, &s) in rows.iter_mut().zip(&self.lin) {
                *d = response_by_masks(same, near, s);
            }
        }
    }

    /// The `n` responses feature `f` contributes to grid positions 0..n, if in bounds.
    #[inline]
    pub(crate) fn slice(&self, f: &Feature, n: usize) -> Option<&[u8]> {
        let (t, len) = (self.t, self.len());
        let (fx, fy) = (usize::from(f.x), usize::from(f.y));
        // Shifts and masks for the usual power-of-two T (a division per feature is slow).
        let ((qx, rx), (qy, ry)) = if t.is_power_of_two() {
            let (shift, mask) = (t.trailing_zeros(), t - 1);
            ((fx >> shift, fx & mask), (fy >> shift, fy & mask))
        } else {
            ((fx / t, fx % t), (fy / t, fy % t))
        };
        let r = usize::from(f.label & 7) * t * t + ry * t + rx;
        let start = r * len + qy * self.gw + qx;
        self.data.get(start..start + n)
    }
}

/// The most features one `u8` accumulator sums without overflow (63 × 4 = 252).
pub(crate) const U8_FEATURES: usize = 63;

/// Grid positions summed per block: eight SSE2 / simd128 registers of `u8` lanes.
const BLOCK: usize = 128;

/// Scores `features` at grid positions 0..n of `mem` into `acc` (resized to n): the sum of
/// their responses. For each chunk of up to 63 features, each block of 128 positions is
/// summed over all the chunk's rows in `u8` lanes held in registers (no accumulator
/// traffic), then widened into `acc`.
pub(crate) fn score_grid(mem: &LinearMemories, features: &[Feature], n: usize, acc: &mut Vec<u16>) {
    acc.clear();
    acc.resize(n, 0);
    let mut rows: [&[u8]; U8_FEATURES] = [&[]; U8_FEATURES];
    for part in features.chunks(U8_FEATURES) {
        let mut count = 0;
        for (slot, r) in rows
            .iter_mut()
            .zip(part.iter().filter_map(|f| mem.slice(f, n)))
        {
            *slot = r;
            count += 1;
        }
        let rows = rows.get(..count).unwrap_or(&[]);
        let mut blocks = acc.chunks_exact_mut(BLOCK);
        for (k, out) in blocks.by_ref().enumerate() {
            let mut sum = [0u8; BLOCK];
            for r in rows {
                let block = r.get(k * BLOCK..(k + 1) * BLOCK);
                if let Some(v) = block.and_then(|b| <&[u8; BLOCK]>::try_from(b).ok()) {
                    for (s, &v) in sum.iter_mut().zip(v) {
                        *s = s.wrapping_add(v);
                    }
                }
            }
            for (a, &s) in out.iter_mut().zip(&sum) {
                *a += u16::from(s);
            }
        }
        let tail = blocks.into_remainder();
        let done = n - tail.len();
        let mut sum = [0u8; BLOCK];
        for r in rows {
            for (s, &v) in sum.iter_mut().zip(r.get(done..).unwrap_or(&[])) {
                *s = s.wrapping_add(v);
            }
        }
        for (a, &s) in tail.iter_mut().zip(&sum) {
            *a += u16::from(s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn nibble_luts_equal_the_max_over_set_bits_for_every_byte() {
        for label in 0..8u8 {
            for b in 0..=255u8 {
                let naive = (0..8u8)
                    .filter(|&j| b & (1 << j) != 0)
                    .map(|j| similarity(label, j))
                    .max()
                    .unwrap_or(0);
                assert_eq!(response(label, b), naive, "label {label}, spread {b:#010b}");
                assert_eq!(RESPONSE[usize::from(label)][usize::from(b)], naive);
                let (same, near) = masks(label);
                assert_eq!(response_by_masks(same, near, b), naive);
            }
        }
    }

    #[test]
    fn similarity_is_opencvs_table() {
        assert_eq!(similarity(0, 0), 4);
        assert_eq!(similarity(0, 1), 3);
        assert_eq!(similarity(0, 7), 3, "bins 7 and 0 are 22.5° apart");
        assert_eq!(similarity(0, 2), 0);
        assert_eq!(similarity(3, 7), 0);
        assert_eq!(similarity(5, 4), 3);
    }

    proptest! {
        #[test]
        fn grid_scores_equal_direct_sums_of_response_maps(
            w in 1usize..40, h in 1usize..40, t in 1usize..9,
            pixels in proptest::collection::vec(0u8..=255, 1600),
            feats in proptest::collection::vec((0usize..1000, 0usize..1000, 0u8..8), 1..140),
        ) {
            let spread = Plane { width: w, height: h, data: pixels[..w * h].to_vec() };
            let mut mem = LinearMemories::default();
            mem.build(&spread, t);
            let features: std::vec::Vec<Feature> =
                feats.iter().map(|&(x, y, label)| Feature { x: (x % w) as u16, y: (y % h) as u16, label }).collect();
            let (mx, my) = features.iter().fold((0, 0), |(a, b), f| (a.max(f.x as usize), b.max(f.y as usize)));
            let (max_gx, max_gy) = (mem.gw - 1 - mx / t, mem.gh - 1 - my / t);
            let n = max_gy * mem.gw + max_gx + 1;
            let mut acc = std::vec::Vec::new();
            score_grid(&mem, &features, n, &mut acc);
            for gy in 0..=max_gy {
                for gx in 0..=max_gx {
                    let direct: u32 = features.iter().map(|f| {
                        let (x, y) = (gx * t + f.x as usize, gy * t + f.y as usize);
                        if x < w && y < h { u32::from(response(f.label, spread.data[y * w + x])) } else { 0 }
                    }).sum();
                    prop_assert_eq!(u32::from(acc[gy * mem.gw + gx]), direct, "grid ({}, {})", gx, gy);
                }
            }
        }
    }
}
