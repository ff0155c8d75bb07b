//! The renderer's only source of variation: SplitMix64, a tiny seeded PRNG whose output is
//! the same on every target (integer arithmetic only; floats are derived by exact scaling).

/// SplitMix64 (Steele, Lea & Flood 2014): 64-bit state, one add and a mixing function per
/// output. Not cryptographic; plenty for scene sampling and sensor noise.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator whose sequence is fixed by `seed`.
    #[must_use]
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), 24 bits of resolution (exactly representable in f32).
    pub fn unit(&mut self) -> f32 {
        // The top 24 bits fit an f32 mantissa exactly, so the conversion is exact everywhere.
        ((self.next_u64() >> 40) as u32) as f32 * (1.0 / 16_777_216.0)
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f32) -> bool {
        self.unit() < p
    }

    /// Uniform integer in [0, n) (0 when n is 0).
    pub fn below(&mut self, n: u32) -> u32 {
        if n == 0 {
            return 0;
        }
        // Multiply-shift: unbiased enough for scene choices and free of division.
        (((self.next_u64() >> 32) * u64::from(n)) >> 32) as u32
    }

    /// Uniform integer in `lo..hi` by remainder (`lo` when the range is empty). The
    /// simulation's operator script draws with it; its slight bias is part of that script.
    pub fn range_u64(&mut self, lo: u64, hi: u64) -> u64 {
        if hi <= lo {
            return lo;
        }
        lo + self.next_u64() % (hi - lo)
    }

    /// Fisher–Yates shuffle drawing with [`SplitMix64::range_u64`].
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = usize::try_from(self.range_u64(0, i as u64 + 1)).unwrap_or(0);
            items.swap(i, j);
        }
    }

    /// Approximately standard normal: the Irwin–Hall sum of four uniforms from one draw,
    /// rescaled to unit variance. Bounded to ±3.46, which keeps noise free of outliers.
    pub fn gauss(&mut self) -> f32 {
        let v = self.next_u64();
        let s = (v & 0xFFFF) + ((v >> 16) & 0xFFFF) + ((v >> 32) & 0xFFFF) + (v >> 48);
        // s is at most 4 * 65535, exact in f32.
        let u = s as f32 * (1.0 / 65_536.0);
        (u - 2.0) * 1.732_050_8
    }

    /// A generator for a sub-stream, so adding draws to one part of a scene does not change
    /// the rest.
    #[must_use]
    pub fn fork(&mut self, salt: u64) -> SplitMix64 {
        SplitMix64::new(self.next_u64() ^ salt.wrapping_mul(0xD134_2543_DE82_EF95))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_sequence_for_seed_zero() {
        // Reference values of SplitMix64 with seed 0 (from the public reference implementation).
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(r.next_u64(), 0x06C4_5D18_8009_454F);
    }

    #[test]
    fn unit_range_and_gauss_moments() {
        let mut r = SplitMix64::new(7);
        let n = 20_000;
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let u = r.unit();
            assert!((0.0..1.0).contains(&u));
            let g = f64::from(r.gauss());
            s += g;
            s2 += g * g;
            assert!(r.below(5) < 5);
        }
        let mean = s / f64::from(n);
        let var = s2 / f64::from(n) - mean * mean;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "var {var}");
        assert_eq!(r.below(0), 0);
    }
}
