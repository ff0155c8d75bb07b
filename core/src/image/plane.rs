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

/// The first index ≥ `x` where `row` is non-zero, or `row.len()`. Eight bytes at a time
/// over empty stretches (most of a mask), then byte by byte.
#[inline]
pub(crate) fn skip_zeros(row: &[u8], mut x: usize) -> usize {
    while let Some(chunk) = row.get(x..x + 8) {
        let mut b = [0u8; 8];
        b.copy_from_slice(chunk);
        if u64::from_le_bytes(b) != 0 {
            break;
        }
        x += 8;
    }
    while row.get(x).is_some_and(|&v| v == 0) {
        x += 1;
    }
    x.min(row.len())
}

/// The first index ≥ `x` where `row` is zero, or `row.len()`: eight bytes at a time while
/// none of them is zero (the classic "has a zero byte" test), then byte by byte.
#[inline]
pub(crate) fn skip_set(row: &[u8], mut x: usize) -> usize {
    while let Some(chunk) = row.get(x..x + 8) {
        let mut b = [0u8; 8];
        b.copy_from_slice(chunk);
        let v = u64::from_le_bytes(b);
        if v.wrapping_sub(ONES) & !v & HIGHS != 0 {
            break;
        }
        x += 8;
    }
    while row.get(x).is_some_and(|&v| v != 0) {
        x += 1;
    }
    x.min(row.len())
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
    }
}
