//! Skin colour: illumination normalisation, YCbCr chroma, and a Gaussian chroma model that
//! starts from a population prior and adapts to the operator's own hand (or a calibration
//! sample). The model is evaluated through a 256×256 lookup table so that per-pixel work is
//! one load, and native and wasm agree bit for bit.

use alloc::vec;
use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

/// BT.601 full-range weights in 8.8 fixed point: row `c` holds channel c's (R, G, B)
/// weight in Y, Cb and Cr.
pub(crate) const YCC_WEIGHTS: [[i32; 3]; 3] = [[77, -43, 128], [150, -85, -107], [29, 128, -21]];

/// Y, Cb, Cr from their weighted sums (`Σ weight · channel` per output): rounding, the
/// chroma offset and clamping to a byte.
#[inline(always)]
pub(crate) fn ycc_from_sums([y, cb, cr]: [i32; 3]) -> [u8; 3] {
    let y = (y + 128) >> 8;
    let cb = 128 + ((cb + 128) >> 8);
    let cr = 128 + ((cr + 128) >> 8);
    [
        y.clamp(0, 255) as u8,
        cb.clamp(0, 255) as u8,
        cr.clamp(0, 255) as u8,
    ]
}

/// BT.601 full-range luma and chroma of an RGB pixel, integer maths.
#[must_use]
pub fn ycbcr(rgb: [u8; 3]) -> [u8; 3] {
    let mut sums = [0i32; 3];
    for (weights, &v) in YCC_WEIGHTS.iter().zip(&rgb) {
        for (sum, w) in sums.iter_mut().zip(weights) {
            *sum += w * i32::from(v);
        }
    }
    ycc_from_sums(sums)
}

/// The per-pixel skin rule of the recogniser's threshold: luma within bounds, Cr above a
/// floor and above Cb by a margin (gates out neutral walls cheaply), then the chroma score.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SkinGates {
    /// Darkest luma kept.
    pub(crate) luma_min: u8,
    /// Brightest luma kept.
    pub(crate) luma_max: u8,
    /// Smallest Cr kept.
    pub(crate) cr_min: u8,
    /// Smallest Cr − Cb kept.
    pub(crate) cr_minus_cb_min: i16,
    /// Smallest table score kept.
    pub(crate) score_min: u8,
}

impl SkinGates {
    /// Whether the pixel `[luma, cb, cr]` is skin under `table`.
    #[inline(always)]
    pub(crate) fn pass(&self, table: &SkinTable, [l, cb, cr]: [u8; 3]) -> bool {
        l >= self.luma_min
            && l <= self.luma_max
            && cr >= self.cr_min
            && i16::from(cr) - i16::from(cb) >= self.cr_minus_cb_min
            && table.score(cb, cr) >= self.score_min
    }

    /// `out[i] = pass(px[i])` as 0 or 1, for `min(px.len(), out.len())` pixels: with wasm
    /// SIMD the gates of 16 pixels at once (the table is looked up only for those that
    /// pass them), else pixel by pixel.
    pub(crate) fn mask_into(&self, table: &SkinTable, px: &[[u8; 3]], out: &mut [u8]) {
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        let (px, out) = {
            let done = wasm::skin_mask(self, table, px, out);
            (
                px.get(done..).unwrap_or(&[]),
                out.get_mut(done..).unwrap_or(&mut []),
            )
        };
        for (m, &p) in out.iter_mut().zip(px) {
            *m = u8::from(self.pass(table, p));
        }
    }
}

/// wasm SIMD (simd128) kernels for the per-pixel colour work, which Cranelift compiles far
/// less well from the scalar table lookups than LLVM does natively. Every lane computes the
/// same integers as the scalar path (the offsets are chosen so no intermediate leaves
/// 0 ..= 65 535), so results stay bit-identical.
#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
pub(crate) mod wasm {
    use super::{SkinGates, SkinTable};
    use core::arch::wasm32::{
        i16x8_add, i16x8_ge, i16x8_mul, i16x8_shl, i16x8_splat, i16x8_sub, i8x16_bitmask,
        i8x16_narrow_i16x8, i8x16_shuffle, u16x8_extend_high_u8x16, u16x8_extend_low_u8x16,
        u16x8_min, u16x8_shr, u16x8_splat, u8x16_ge, u8x16_le, u8x16_narrow_i16x8, u8x16_splat,
        v128, v128_and, v128_load, v128_store,
    };

    /// 16 RGB (or YCbCr) pixels, 48 bytes, split into one vector per channel.
    #[inline(always)]
    pub(crate) fn deinterleave3(a: v128, b: v128, c: v128) -> [v128; 3] {
        let r = i8x16_shuffle::<0, 3, 6, 9, 12, 15, 18, 21, 24, 27, 30, 0, 0, 0, 0, 0>(a, b);
        let r = i8x16_shuffle::<0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 17, 20, 23, 26, 29>(r, c);
        let g = i8x16_shuffle::<1, 4, 7, 10, 13, 16, 19, 22, 25, 28, 31, 0, 0, 0, 0, 0>(a, b);
        let g = i8x16_shuffle::<0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 18, 21, 24, 27, 30>(g, c);
        let bl = i8x16_shuffle::<2, 5, 8, 11, 14, 17, 20, 23, 26, 29, 0, 0, 0, 0, 0, 0>(a, b);
        let bl = i8x16_shuffle::<0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 16, 19, 22, 25, 28, 31>(bl, c);
        [r, g, bl]
    }

    /// The inverse of [`deinterleave3`].
    #[inline(always)]
    fn interleave3(x: v128, y: v128, z: v128) -> [v128; 3] {
        let t = i8x16_shuffle::<0, 16, 0, 1, 17, 0, 2, 18, 0, 3, 19, 0, 4, 20, 0, 5>(x, y);
        let o0 = i8x16_shuffle::<0, 1, 16, 3, 4, 17, 6, 7, 18, 9, 10, 19, 12, 13, 20, 15>(t, z);
        let t = i8x16_shuffle::<21, 0, 6, 22, 0, 7, 23, 0, 8, 24, 0, 9, 25, 0, 10, 26>(x, y);
        let o1 = i8x16_shuffle::<0, 21, 2, 3, 22, 5, 6, 23, 8, 9, 24, 11, 12, 25, 14, 15>(t, z);
        let t = i8x16_shuffle::<0, 11, 27, 0, 12, 28, 0, 13, 29, 0, 14, 30, 0, 15, 31, 0>(x, y);
        let o2 = i8x16_shuffle::<26, 1, 2, 27, 4, 5, 28, 7, 8, 29, 10, 11, 30, 13, 14, 31>(t, z);
        [o0, o1, o2]
    }

    /// The 48 bytes of `px` (16 pixels) as three vectors.
    #[inline(always)]
    pub(crate) fn load48(px: &[[u8; 3]; 16]) -> [v128; 3] {
        let p = px.as_ptr().cast::<u8>();
        // SAFETY: `px` is 48 readable bytes; `v128_load` has no alignment requirement.
        unsafe {
            [
                v128_load(p.cast::<v128>()),
                v128_load(p.add(16).cast::<v128>()),
                v128_load(p.add(32).cast::<v128>()),
            ]
        }
    }

    /// `min((v · g) >> 8, 255)` per u16 lane (v ≤ 255) with `g = hi · 256 + lo`: the
    /// product split so that no lane overflows, exact as the scalar u32 product.
    #[inline(always)]
    fn gain(v: v128, lo: v128, hi: v128) -> v128 {
        let low = u16x8_shr(i16x8_mul(v, lo), 8);
        u16x8_min(i16x8_add(i16x8_mul(v, hi), low), u16x8_splat(255))
    }

    /// Y, Cb, Cr of eight gained pixels (u16 lanes, each ≤ 255). Y's sum + 128 is at most
    /// 65 408; Cb's and Cr's sums lie in ±32 640 and are offset by 128 + 127 · 256, which
    /// keeps them in 0 ..= 65 280 and turns `128 + (sum + 128) >> 8` into `(u >> 8) + 1`
    /// (the 256 it can reach is clamped to 255 by the narrowing).
    #[inline(always)]
    fn ycc8(r: v128, g: v128, b: v128) -> [v128; 3] {
        let k = |c: u16| u16x8_splat(c);
        let y = i16x8_add(
            i16x8_add(i16x8_mul(r, k(77)), i16x8_mul(g, k(150))),
            i16x8_add(i16x8_mul(b, k(29)), k(128)),
        );
        let off = k(128 + 127 * 256);
        let cb = i16x8_sub(
            i16x8_add(off, i16x8_shl(b, 7)),
            i16x8_add(i16x8_mul(r, k(43)), i16x8_mul(g, k(85))),
        );
        let cr = i16x8_sub(
            i16x8_add(off, i16x8_shl(r, 7)),
            i16x8_add(i16x8_mul(g, k(107)), i16x8_mul(b, k(21))),
        );
        [
            u16x8_shr(y, 8),
            i16x8_add(u16x8_shr(cb, 8), k(1)),
            i16x8_add(u16x8_shr(cr, 8), k(1)),
        ]
    }

    /// White balance (per-channel gains `g`, 8.8 fixed point, each ≤ 65 535) and RGB →
    /// YCbCr of whole blocks of 16 pixels in place, as `ycbcr` of
    /// `min((v · g) >> 8, 255)` per channel. Returns the pixels left over (fewer than 16).
    pub(crate) fn gained_ycc(px: &mut [[u8; 3]], g: [u16; 3]) -> &mut [[u8; 3]] {
        let lo = g.map(|v| u16x8_splat(v & 0xff));
        let hi = g.map(|v| u16x8_splat(v >> 8));
        let mut blocks = px.chunks_exact_mut(16);
        for block in &mut blocks {
            let Ok(block) = <&mut [[u8; 3]; 16]>::try_from(block) else {
                continue;
            };
            let [a, b, c] = load48(block);
            let [r, gr, bl] = deinterleave3(a, b, c);
            let [yl, cbl, crl] = ycc8(
                gain(u16x8_extend_low_u8x16(r), lo[0], hi[0]),
                gain(u16x8_extend_low_u8x16(gr), lo[1], hi[1]),
                gain(u16x8_extend_low_u8x16(bl), lo[2], hi[2]),
            );
            let [yh, cbh, crh] = ycc8(
                gain(u16x8_extend_high_u8x16(r), lo[0], hi[0]),
                gain(u16x8_extend_high_u8x16(gr), lo[1], hi[1]),
                gain(u16x8_extend_high_u8x16(bl), lo[2], hi[2]),
            );
            let out = interleave3(
                u8x16_narrow_i16x8(yl, yh),
                u8x16_narrow_i16x8(cbl, cbh),
                u8x16_narrow_i16x8(crl, crh),
            );
            let p = block.as_mut_ptr().cast::<u8>();
            // SAFETY: `block` is 48 writable bytes; `v128_store` has no alignment requirement.
            unsafe {
                v128_store(p.cast::<v128>(), out[0]);
                v128_store(p.add(16).cast::<v128>(), out[1]);
                v128_store(p.add(32).cast::<v128>(), out[2]);
            }
        }
        blocks.into_remainder()
    }

    /// [`SkinGates::mask_into`] for whole blocks of 16 pixels; returns how many pixels it
    /// did (a multiple of 16).
    pub(crate) fn skin_mask(
        gates: &SkinGates,
        table: &SkinTable,
        px: &[[u8; 3]],
        out: &mut [u8],
    ) -> usize {
        let splat = u8x16_splat;
        let (lmin, lmax, crmin) = (
            splat(gates.luma_min),
            splat(gates.luma_max),
            splat(gates.cr_min),
        );
        let dmin = i16x8_splat(gates.cr_minus_cb_min);
        let mut done = 0;
        for (block, dst) in px.chunks_exact(16).zip(out.chunks_exact_mut(16)) {
            let Ok(block) = <&[[u8; 3]; 16]>::try_from(block) else {
                break;
            };
            let [a, b, c] = load48(block);
            let [l, cb, cr] = deinterleave3(a, b, c);
            // Cr − Cb in i16 lanes (it spans ±255), the two halves' masks narrowed back.
            let d = |ext: bool| {
                let (r, b) = if ext {
                    (u16x8_extend_high_u8x16(cr), u16x8_extend_high_u8x16(cb))
                } else {
                    (u16x8_extend_low_u8x16(cr), u16x8_extend_low_u8x16(cb))
                };
                i16x8_ge(i16x8_sub(r, b), dmin)
            };
            let margin = i8x16_narrow_i16x8(d(false), d(true));
            let gate = v128_and(
                v128_and(u8x16_ge(l, lmin), u8x16_le(l, lmax)),
                v128_and(u8x16_ge(cr, crmin), margin),
            );
            let mut bits = i8x16_bitmask(gate);
            dst.fill(0);
            while bits != 0 {
                let i = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                if let (Some(o), Some(&[_, cb, cr])) = (dst.get_mut(i), block.get(i)) {
                    *o = u8::from(table.score(cb, cr) >= gates.score_min);
                }
            }
            done += 16;
        }
        done
    }
}

/// Covariance determinants at or below this make a model degenerate.
const DEGENERATE_DET: f32 = 1e-3;

/// A 2-D Gaussian over (Cb, Cr).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChromaGaussian {
    /// Mean Cb.
    pub mean_cb: f32,
    /// Mean Cr.
    pub mean_cr: f32,
    /// Variance of Cb.
    pub var_cb: f32,
    /// Variance of Cr.
    pub var_cr: f32,
    /// Covariance of Cb and Cr.
    pub cov: f32,
}

impl ChromaGaussian {
    /// The population prior: skin chroma of light to dark skin under indoor light clusters
    /// around Cb≈110, Cr≈150 with Cb and Cr weakly negatively correlated (the skin locus).
    /// Walls and ceilings sit near neutral (128, 128–135), which is why the recogniser also
    /// gates on the distance from neutral and adapts the model to the hand it found.
    pub const PRIOR: ChromaGaussian = ChromaGaussian {
        mean_cb: 110.0,
        mean_cr: 150.0,
        var_cb: 70.0,
        var_cr: 60.0,
        cov: -20.0,
    };

    /// Squared Mahalanobis distance of (cb, cr); `f32::MAX` for a degenerate covariance.
    #[must_use]
    pub fn mahalanobis2(&self, cb: f32, cr: f32) -> f32 {
        let det = self.var_cb * self.var_cr - self.cov * self.cov;
        if det <= DEGENERATE_DET {
            return f32::MAX;
        }
        let (dx, dy) = (cb - self.mean_cb, cr - self.mean_cr);
        (self.var_cr * dx * dx - 2.0 * self.cov * dx * dy + self.var_cb * dy * dy) / det
    }

    /// Fits mean and covariance to accumulated sums; `None` when too few samples.
    #[must_use]
    pub fn from_moments(m: &ChromaMoments, min_samples: u32) -> Option<ChromaGaussian> {
        if m.n < min_samples.max(2) {
            return None;
        }
        let n = m.n as f32;
        let (mx, my) = (m.sum_cb as f32 / n, m.sum_cr as f32 / n);
        Some(ChromaGaussian {
            mean_cb: mx,
            mean_cr: my,
            var_cb: m.sum_cb2 as f32 / n - mx * mx,
            var_cr: m.sum_cr2 as f32 / n - my * my,
            cov: m.sum_cbcr as f32 / n - mx * my,
        })
    }

    /// `self` widened so that no axis is narrower than `min_var` (a hand of one flat colour
    /// would otherwise give a model that rejects its own shadows).
    #[must_use]
    pub fn regularised(mut self, min_var: f32) -> ChromaGaussian {
        self.var_cb = self.var_cb.max(min_var);
        self.var_cr = self.var_cr.max(min_var);
        let lim = 0.9 * libm::sqrtf(self.var_cb * self.var_cr);
        self.cov = self.cov.clamp(-lim, lim);
        self
    }
}

/// Why a chroma model (e.g. a saved calibration) cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SkinModelError {
    /// A field is NaN or infinite.
    #[error("skin model field {field} is {value}, expected a finite number")]
    NotFinite {
        /// The field's name.
        field: &'static str,
        /// Its value.
        value: f32,
    },
    /// A mean lies outside the chroma range.
    #[error("skin model {field} is {value}, expected {min} … {max}")]
    MeanOutOfRange {
        /// The field's name.
        field: &'static str,
        /// Its value.
        value: f32,
        /// Smallest allowed.
        min: f32,
        /// Largest allowed.
        max: f32,
    },
    /// A variance is not positive or larger than the chroma range allows.
    #[error("skin model {field} is {value}, expected more than {min} and at most {max}")]
    VarianceOutOfRange {
        /// The field's name.
        field: &'static str,
        /// Its value.
        value: f32,
        /// The bound it must exceed.
        min: f32,
        /// Largest allowed.
        max: f32,
    },
    /// The covariance makes the model degenerate (every pixel would be far from it).
    #[error("skin model covariance determinant is {det}, expected more than {min}")]
    Degenerate {
        /// var_cb · var_cr − cov².
        det: f32,
        /// The smallest determinant [`ChromaGaussian::mahalanobis2`] accepts.
        min: f32,
    },
}

impl ChromaGaussian {
    /// Checks that the model can score pixels: finite fields, means within 0 … 255,
    /// variances in (0, 255²] and a covariance that leaves the model non-degenerate. For
    /// models that come from outside (a calibration saved by the training page).
    pub fn validate(&self) -> Result<(), SkinModelError> {
        let fields = [
            ("mean_cb", self.mean_cb),
            ("mean_cr", self.mean_cr),
            ("var_cb", self.var_cb),
            ("var_cr", self.var_cr),
            ("cov", self.cov),
        ];
        if let Some(&(field, value)) = fields.iter().find(|(_, v)| !v.is_finite()) {
            return Err(SkinModelError::NotFinite { field, value });
        }
        for (field, value) in [("mean_cb", self.mean_cb), ("mean_cr", self.mean_cr)] {
            if !(0.0..=255.0).contains(&value) {
                return Err(SkinModelError::MeanOutOfRange {
                    field,
                    value,
                    min: 0.0,
                    max: 255.0,
                });
            }
        }
        let max = 255.0 * 255.0;
        for (field, value) in [("var_cb", self.var_cb), ("var_cr", self.var_cr)] {
            if !(value > 0.0 && value <= max) {
                return Err(SkinModelError::VarianceOutOfRange {
                    field,
                    value,
                    min: 0.0,
                    max,
                });
            }
        }
        let det = self.var_cb * self.var_cr - self.cov * self.cov;
        if det <= DEGENERATE_DET {
            return Err(SkinModelError::Degenerate {
                det,
                min: DEGENERATE_DET,
            });
        }
        Ok(())
    }
}

/// Running sums of chroma samples (integer, so order does not change the result).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChromaMoments {
    /// Samples.
    pub n: u32,
    /// Σ Cb.
    pub sum_cb: u64,
    /// Σ Cr.
    pub sum_cr: u64,
    /// Σ Cb².
    pub sum_cb2: u64,
    /// Σ Cr².
    pub sum_cr2: u64,
    /// Σ Cb·Cr.
    pub sum_cbcr: u64,
}

impl ChromaMoments {
    /// Adds one sample.
    pub fn add(&mut self, cb: u8, cr: u8) {
        let (x, y) = (u64::from(cb), u64::from(cr));
        self.n = self.n.saturating_add(1);
        self.sum_cb += x;
        self.sum_cr += y;
        self.sum_cb2 += x * x;
        self.sum_cr2 += y * y;
        self.sum_cbcr += x * y;
    }
}

/// A chroma lookup table: `table[cb * 256 + cr]` is the skin score 0…255.
#[derive(Debug, Clone, PartialEq)]
pub struct SkinTable {
    table: Vec<u8>,
    model: Option<ChromaGaussian>,
    max_d2: f32,
    /// Cb and Cr ranges (inclusive) written by the last build.
    span: (usize, usize, usize, usize),
}

impl Default for SkinTable {
    fn default() -> Self {
        SkinTable {
            table: vec![0; 256 * 256],
            model: None,
            max_d2: 0.0,
            span: (0, 0, 0, 0),
        }
    }
}

impl SkinTable {
    /// Rebuilds the table for `model`: score falls linearly from 255 at the mean to 0 at
    /// squared distance `max_d2`. Skips the work when nothing changed, and touches only the
    /// bounding box of the model's ellipse (plus clearing the previous one), which is a few
    /// thousand entries instead of 65 536.
    pub fn build(&mut self, model: &ChromaGaussian, max_d2: f32) {
        if self.model.as_ref() == Some(model) && self.max_d2 == max_d2 && self.table.len() == 65536
        {
            return;
        }
        self.table.resize(65536, 0);
        let (c0, c1, r0, r1) = self.span;
        for cb in c0..=c1 {
            if let Some(row) = self.table.get_mut(cb * 256 + r0..=cb * 256 + r1) {
                row.fill(0);
            }
        }
        // |Δcb| ≤ sqrt(max_d2 · var_cb) on the ellipse (and likewise for Cr).
        let reach = |var: f32| libm::sqrtf(max_d2.max(0.0) * var.max(0.0)) + 1.0;
        let lim = |mean: f32, r: f32| -> (usize, usize) {
            let lo = (mean - r).clamp(0.0, 255.0) as usize;
            let hi = (mean + r).clamp(0.0, 255.0) as usize;
            (lo, hi)
        };
        let (c0, c1) = lim(model.mean_cb, reach(model.var_cb));
        let (r0, r1) = lim(model.mean_cr, reach(model.var_cr));
        for cb in c0..=c1 {
            for cr in r0..=r1 {
                let d2 = model.mahalanobis2(cb as f32, cr as f32);
                let s = if d2 >= max_d2 {
                    0.0
                } else {
                    255.0 * (1.0 - d2 / max_d2)
                };
                if let Some(v) = self.table.get_mut(cb * 256 + cr) {
                    *v = s as u8;
                }
            }
        }
        self.span = (c0, c1, r0, r1);
        self.model = Some(*model);
        self.max_d2 = max_d2;
    }

    /// Score of one chroma pair.
    #[must_use]
    pub fn score(&self, cb: u8, cr: u8) -> u8 {
        self.table
            .get(usize::from(cb) * 256 + usize::from(cr))
            .copied()
            .unwrap_or(0)
    }
}

/// Per-channel gains that map the frame's bright neutral reference to grey ("white patch"
/// on the brightest pixels, which in rooms are walls and ceilings, and in close-ups the
/// background). Clamped so a frame dominated by one colour is not driven to absurd casts.
#[must_use]
pub fn white_balance_gains(
    hist_r: &[u32; 256],
    hist_g: &[u32; 256],
    hist_b: &[u32; 256],
    top_fraction: f32,
    max_gain: f32,
) -> [f32; 3] {
    let total: u64 = hist_g.iter().map(|&c| u64::from(c)).sum();
    if total == 0 {
        return [1.0; 3];
    }
    let want = ((total as f32) * top_fraction).max(1.0) as u64;
    let mean_top = |h: &[u32; 256]| -> f32 {
        let (mut n, mut s) = (0u64, 0u64);
        for v in (0..256usize).rev() {
            let c = u64::from(h[v]);
            let take = c.min(want - n);
            n += take;
            s += take * v as u64;
            if n >= want {
                break;
            }
        }
        if n == 0 {
            1.0
        } else {
            (s as f32 / n as f32).max(1.0)
        }
    };
    let (r, g, b) = (mean_top(hist_r), mean_top(hist_g), mean_top(hist_b));
    let grey = (r + g + b) / 3.0;
    let lo = 1.0 / max_gain;
    [
        (grey / r).clamp(lo, max_gain),
        (grey / g).clamp(lo, max_gain),
        (grey / b).clamp(lo, max_gain),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ycbcr_is_the_bt601_integer_formula() {
        // The formula written out, as it stood before the weights became a table.
        let reference = |[r, g, b]: [u8; 3]| {
            let (r, g, b) = (i32::from(r), i32::from(g), i32::from(b));
            let y = (77 * r + 150 * g + 29 * b + 128) >> 8;
            let cb = 128 + ((-43 * r - 85 * g + 128 * b + 128) >> 8);
            let cr = 128 + ((128 * r - 107 * g - 21 * b + 128) >> 8);
            [y, cb, cr].map(|v| v.clamp(0, 255) as u8)
        };
        for r in (0..=255u8).step_by(3) {
            for g in (0..=255u8).step_by(5) {
                for b in (0..=255u8).step_by(3) {
                    assert_eq!(ycbcr([r, g, b]), reference([r, g, b]), "{r} {g} {b}");
                }
            }
        }
        assert_eq!(ycbcr([255, 255, 255]), [255, 128, 128]);
        assert_eq!(ycbcr([0, 0, 255]), [29, 255, 107]);
    }

    /// The lane arithmetic of `wasm::gained_ycc` written out per pixel with the same u16
    /// wrapping operations (natively this is the proof of its offsets and of the split
    /// gain product; the parity suite runs the vector code itself under wasm).
    fn simd_lanes(rgb: [u8; 3], g: [u16; 3]) -> [u8; 3] {
        let [r, gr, b] = [0, 1, 2].map(|c| {
            let v = u16::from(rgb[c]);
            let low = v.wrapping_mul(g[c] & 0xff) >> 8;
            v.wrapping_mul(g[c] >> 8).wrapping_add(low).min(255)
        });
        let y = r
            .wrapping_mul(77)
            .wrapping_add(gr.wrapping_mul(150))
            .wrapping_add(b.wrapping_mul(29).wrapping_add(128));
        let off: u16 = 128 + 127 * 256;
        let cb = off
            .wrapping_add(b << 7)
            .wrapping_sub(r.wrapping_mul(43).wrapping_add(gr.wrapping_mul(85)));
        let cr = off
            .wrapping_add(r << 7)
            .wrapping_sub(gr.wrapping_mul(107).wrapping_add(b.wrapping_mul(21)));
        // The narrowing to u8 saturates (every value here is ≥ 0).
        [y >> 8, (cb >> 8) + 1, (cr >> 8) + 1].map(|v| v.min(255) as u8)
    }

    /// What the recogniser's `GainedYcc` computes: `ycbcr` of each channel gained in 8.8
    /// fixed point and clamped.
    fn gained_reference(rgb: [u8; 3], g: [u16; 3]) -> [u8; 3] {
        let gained = [0, 1, 2].map(|c| ((u32::from(rgb[c]) * u32::from(g[c])) >> 8).min(255) as u8);
        ycbcr(gained)
    }

    #[test]
    fn simd_lanes_equal_ycbcr_of_every_pixel_at_unity_and_extreme_gains() {
        for g in [[256u16; 3], [409, 256, 160], [0, 65535, 1]] {
            for r in 0..=255u8 {
                for gr in 0..=255u8 {
                    for b in 0..=255u8 {
                        let p = [r, gr, b];
                        assert_eq!(simd_lanes(p, g), gained_reference(p, g), "{p:?} {g:?}");
                    }
                }
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn simd_lanes_equal_ycbcr_of_the_gained_pixel(
            rgb in proptest::array::uniform3(proptest::num::u8::ANY),
            g in proptest::array::uniform3(proptest::prop_oneof![0u16..=1024, proptest::num::u16::ANY]),
        ) {
            proptest::prop_assert_eq!(simd_lanes(rgb, g), gained_reference(rgb, g));
        }

        /// The gates and the table as one rule, over rows of any length (the vector path
        /// under wasm takes whole blocks of 16, the scalar rest the tail).
        #[test]
        fn mask_into_applies_the_rule_to_every_pixel(
            px in proptest::collection::vec(proptest::array::uniform3(proptest::num::u8::ANY), 0..70),
            luma_min in 0u8..80,
            luma_max in 180u8..=255,
            cr_min in 120u8..150,
            cr_minus_cb_min in -40i16..60,
            score_min in 0u8..200,
        ) {
            let mut table = SkinTable::default();
            table.build(&ChromaGaussian { var_cb: 900.0, var_cr: 900.0, ..ChromaGaussian::PRIOR }, 9.0);
            let gates = SkinGates { luma_min, luma_max, cr_min, cr_minus_cb_min, score_min };
            let mut out = std::vec![7u8; px.len()];
            gates.mask_into(&table, &px, &mut out);
            for (&m, &[l, cb, cr]) in out.iter().zip(&px) {
                let want = l >= luma_min
                    && l <= luma_max
                    && cr >= cr_min
                    && i16::from(cr) - i16::from(cb) >= cr_minus_cb_min
                    && table.score(cb, cr) >= score_min;
                proptest::prop_assert_eq!(m, u8::from(want));
            }
        }
    }

    #[test]
    fn skin_tones_score_high_and_neutrals_low() {
        let mut t = SkinTable::default();
        t.build(&ChromaGaussian::PRIOR, 9.0);
        for rgb in [
            [224u8, 172, 150],
            [198, 134, 105],
            [141, 85, 60],
            [90, 56, 40],
        ] {
            let [_, cb, cr] = ycbcr(rgb);
            assert!(
                t.score(cb, cr) > 60,
                "{rgb:?} → cb {cb} cr {cr} score {}",
                t.score(cb, cr)
            );
        }
        for rgb in [
            [200u8, 200, 200],
            [40, 80, 200],
            [60, 160, 60],
            [20, 20, 20],
        ] {
            let [_, cb, cr] = ycbcr(rgb);
            assert_eq!(t.score(cb, cr), 0, "{rgb:?}");
        }
    }

    #[test]
    fn restricted_build_equals_a_full_evaluation() {
        let mut t = SkinTable::default();
        let other = ChromaGaussian {
            mean_cb: 90.0,
            mean_cr: 170.0,
            ..ChromaGaussian::PRIOR
        };
        t.build(&other, 9.0);
        t.build(&ChromaGaussian::PRIOR, 9.0);
        for cb in 0..=255u8 {
            for cr in 0..=255u8 {
                let d2 = ChromaGaussian::PRIOR.mahalanobis2(f32::from(cb), f32::from(cr));
                let want = if d2 >= 9.0 {
                    0
                } else {
                    (255.0 * (1.0 - d2 / 9.0)) as u8
                };
                assert_eq!(t.score(cb, cr), want, "cb {cb} cr {cr}");
            }
        }
    }

    #[test]
    fn moments_recover_a_gaussian() {
        let mut m = ChromaMoments::default();
        for (cb, cr) in [(100u8, 150u8), (110, 140), (100, 140), (110, 150)] {
            m.add(cb, cr);
        }
        let g = ChromaGaussian::from_moments(&m, 4).unwrap();
        assert_eq!(
            (g.mean_cb, g.mean_cr, g.var_cb, g.var_cr, g.cov),
            (105.0, 145.0, 25.0, 25.0, 0.0)
        );
        assert!(ChromaGaussian::from_moments(&m, 5).is_none());
    }

    #[test]
    fn validation_accepts_real_models_and_names_the_bad_field() {
        assert_eq!(ChromaGaussian::PRIOR.validate(), Ok(()));
        let bad = |f: fn(&mut ChromaGaussian)| {
            let mut g = ChromaGaussian::PRIOR;
            f(&mut g);
            g.validate()
        };
        assert!(matches!(
            bad(|g| g.var_cr = f32::NAN),
            Err(SkinModelError::NotFinite {
                field: "var_cr",
                ..
            })
        ));
        assert!(matches!(
            bad(|g| g.mean_cb = -1.0),
            Err(SkinModelError::MeanOutOfRange {
                field: "mean_cb",
                ..
            })
        ));
        assert!(matches!(
            bad(|g| g.var_cb = 0.0),
            Err(SkinModelError::VarianceOutOfRange {
                field: "var_cb",
                ..
            })
        ));
        assert!(matches!(
            bad(|g| g.cov = 70.0),
            Err(SkinModelError::Degenerate { .. })
        ));
        // What validates is usable: its own mean scores as skin.
        let mut t = SkinTable::default();
        let g = ChromaGaussian {
            mean_cb: 100.0,
            mean_cr: 160.0,
            var_cb: 9.0,
            var_cr: 9.0,
            cov: 8.0,
        };
        assert_eq!(g.validate(), Ok(()));
        t.build(&g, 9.0);
        assert_eq!(t.score(100, 160), 255);
    }

    #[test]
    fn white_balance_neutralises_a_warm_cast() {
        let (mut r, mut g, mut b) = ([0u32; 256], [0u32; 256], [0u32; 256]);
        r[250] = 100;
        g[220] = 100;
        b[180] = 100;
        let gains = white_balance_gains(&r, &g, &b, 0.05, 1.6);
        let out = [250.0 * gains[0], 220.0 * gains[1], 180.0 * gains[2]];
        assert!((out[0] - out[2]).abs() < 1.0, "{out:?}");
    }
}
