//! A reusable single-channel raster owned by the recogniser's scratch space.

use alloc::vec::Vec;

/// A `width × height` grid of `T`, row-major, no padding. Resizing keeps the allocation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Plane<T> {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` values.
    pub data: Vec<T>,
}

impl<T: Copy> Plane<T> {
    /// Resizes to `width × height` and fills with `value`, reusing the allocation.
    pub fn reset(&mut self, width: usize, height: usize, value: T) {
        self.width = width;
        self.height = height;
        self.data.clear();
        self.data.resize(width * height, value);
    }

    /// The value at (x, y), `None` outside.
    #[must_use]
    pub fn get(&self, x: isize, y: isize) -> Option<T> {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return None;
        }
        self.data.get(y as usize * self.width + x as usize).copied()
    }

    /// Sets (x, y) when inside; ignores writes outside.
    pub fn set(&mut self, x: usize, y: usize, value: T) {
        if x < self.width {
            if let Some(v) = self.data.get_mut(y * self.width + x) {
                *v = value;
            }
        }
    }
}

const ONES: u64 = 0x0101_0101_0101_0101;
const HIGHS: u64 = 0x8080_8080_8080_8080;

/// The eight bytes of `row` at `x..x + 8`, little-endian, if all are there.
#[inline(always)]
fn word_at(row: &[u8], x: usize) -> Option<u64> {
    let chunk: [u8; 8] = row.get(x..x + 8)?.try_into().ok()?;
    Some(u64::from_le_bytes(chunk))
}

/// The first index ≥ `x` where `row` is non-zero, or `row.len()`. Sixteen bytes at a time
/// with wasm SIMD, eight at a time otherwise, over empty stretches (most of a mask); the
/// word that holds a set byte gives its position by its trailing zeros.
#[inline]
pub(crate) fn skip_zeros(row: &[u8], mut x: usize) -> usize {
    #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
    {
        match wasm::skip_zeros(row, x) {
            Ok(found) => return found,
            Err(next) => x = next,
        }
    }
    while let Some(v) = word_at(row, x) {
        if v != 0 {
            return x + (v.trailing_zeros() / 8) as usize;
        }
        x += 8;
    }
    while row.get(x).is_some_and(|&v| v == 0) {
        x += 1;
    }
    x.min(row.len())
}

/// The first index ≥ `x` where `row` is zero, or `row.len()`: sixteen bytes at a time
/// with wasm SIMD, else eight at a time by the classic "has a zero byte" test, whose
/// lowest flagged byte is always the first zero (a false flag needs a borrow from a true
/// zero below it).
#[inline]
pub(crate) fn skip_set(row: &[u8], mut x: usize) -> usize {
    #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
    {
        match wasm::skip_set(row, x) {
            Ok(found) => return found,
            Err(next) => x = next,
        }
    }
    while let Some(v) = word_at(row, x) {
        let zeros = v.wrapping_sub(ONES) & !v & HIGHS;
        if zeros != 0 {
            return x + (zeros.trailing_zeros() / 8) as usize;
        }
        x += 8;
    }
    while row.get(x).is_some_and(|&v| v != 0) {
        x += 1;
    }
    x.min(row.len())
}

/// wasm SIMD (simd128) scans: Cranelift compiles the scalar word loops less well than
/// LLVM does natively, and a 16-byte compare with a lane bitmask finds the byte directly.
#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
pub(crate) mod wasm {
    use core::arch::wasm32::{
        i8x16_add, i8x16_bitmask, i8x16_eq, i8x16_splat, u8x16_ge, u8x16_splat, v128, v128_and,
        v128_load, v128_not, v128_store,
    };

    /// The 16 bytes of `row` at `x..x + 16` as a vector, if all are there.
    #[inline(always)]
    pub(crate) fn load16(row: &[u8], x: usize) -> Option<v128> {
        let chunk = row.get(x..x + 16)?;
        // SAFETY: `chunk` is 16 readable bytes; `v128_load` has no alignment requirement.
        Some(unsafe { v128_load(chunk.as_ptr().cast::<v128>()) })
    }

    /// Bit i set where byte x + i of `row` is zero, for the 16 bytes at `x`.
    #[inline(always)]
    fn zero_lanes(row: &[u8], x: usize) -> Option<u32> {
        load16(row, x).map(|v| i8x16_bitmask(i8x16_eq(v, i8x16_splat(0))) as u32)
    }

    /// `Ok(i)`: the first non-zero byte at or after `x` is at `i`; `Err(x')`: none in
    /// whole 16-byte blocks, continue at `x'` (fewer than 16 bytes remain).
    #[inline(always)]
    pub(crate) fn skip_zeros(row: &[u8], mut x: usize) -> Result<usize, usize> {
        while let Some(z) = zero_lanes(row, x) {
            if z != 0xffff {
                return Ok(x + (!z).trailing_zeros() as usize);
            }
            x += 16;
        }
        Err(x)
    }

    /// Of a majority filter's row, `row[x] = (cur[x] ≠ 0) & (vsum[x − 1] + vsum[x] +
    /// vsum[x + 1] ≥ need)` (u8 sums, wrapping as the scalar ones) for x from 1 in blocks of
    /// 16 while `vsum[x + 16]` exists; returns the first x not done.
    pub(crate) fn majority_inner(cur: &[u8], vsum: &[u8], row: &mut [u8], need: u8) -> usize {
        let mut x = 1;
        while let (Some(l), Some(m), Some(r), Some(c), Some(out)) = (
            load16(vsum, x - 1),
            load16(vsum, x),
            load16(vsum, x + 1),
            load16(cur, x),
            row.get_mut(x..x + 16),
        ) {
            let s = i8x16_add(i8x16_add(l, m), r);
            let keep = v128_and(
                v128_and(
                    v128_not(i8x16_eq(c, i8x16_splat(0))),
                    u8x16_ge(s, u8x16_splat(need)),
                ),
                u8x16_splat(1),
            );
            // SAFETY: `out` is 16 writable bytes; `v128_store` has no alignment requirement.
            unsafe { v128_store(out.as_mut_ptr().cast::<v128>(), keep) };
            x += 16;
        }
        x
    }

    /// As [`skip_zeros`] for the first zero byte.
    #[inline(always)]
    pub(crate) fn skip_set(row: &[u8], mut x: usize) -> Result<usize, usize> {
        while let Some(z) = zero_lanes(row, x) {
            if z != 0 {
                return Ok(x + z.trailing_zeros() as usize);
            }
            x += 16;
        }
        Err(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        #[test]
        fn skips_match_a_byte_scan(row in proptest::collection::vec(proptest::prop_oneof![3 => proptest::strategy::Just(0u8), 1 => 1u8..=255], 0..70), x in 0usize..75) {
            let zeros = (x..row.len()).find(|&i| row[i] != 0).unwrap_or(row.len()).max(x.min(row.len()));
            let set = (x..row.len()).find(|&i| row[i] == 0).unwrap_or(row.len()).max(x.min(row.len()));
            proptest::prop_assert_eq!(skip_zeros(&row, x), zeros);
            proptest::prop_assert_eq!(skip_set(&row, x), set);
        }

        /// Long alternating runs, so whole 8- and 16-byte blocks of either kind occur, with
        /// the byte values at the edges of the zero-byte test's borrows (1, 0x80, 0xff).
        #[test]
        fn skips_match_a_byte_scan_over_long_runs(
            runs in proptest::collection::vec((0usize..40, proptest::prop_oneof![
                proptest::strategy::Just(1u8),
                proptest::strategy::Just(0x80u8),
                proptest::strategy::Just(0xffu8),
                1u8..=255,
            ]), 0..8),
            x in 0usize..200,
        ) {
            let mut row = Vec::new();
            for (i, &(len, v)) in runs.iter().enumerate() {
                row.extend(core::iter::repeat_n(if i % 2 == 0 { 0 } else { v }, len));
            }
            let zeros = (x..row.len()).find(|&i| row[i] != 0).unwrap_or(row.len()).max(x.min(row.len()));
            let set = (x..row.len()).find(|&i| row[i] == 0).unwrap_or(row.len()).max(x.min(row.len()));
            proptest::prop_assert_eq!(skip_zeros(&row, x), zeros);
            proptest::prop_assert_eq!(skip_set(&row, x), set);
        }
    }
}
