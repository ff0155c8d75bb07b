//! The renderer's frame buffer: linear-ish RGB in f32 (0–255 scale), painted shape by shape
//! inside each shape's bounding box with coverage = clamp(0.5 − signed distance), then lit,
//! blurred, noised and quantised to RGB8.

use alloc::vec::Vec;

use super::rng::SplitMix64;
use super::sdf::{Bbox, V2};
use super::Lighting;

/// An RGB f32 image, row-major, 3 floats per pixel.
pub(crate) struct Canvas {
    pub(crate) w: usize,
    pub(crate) h: usize,
    pub(crate) px: Vec<f32>,
}

/// The pixel range `[x0, x1) × [y0, y1)` a box touches, clipped to the canvas.
pub(crate) fn pixel_range(b: &Bbox, w: usize, h: usize) -> (usize, usize, usize, usize) {
    let clip = |v: f32, hi: usize| -> usize {
        if v.is_nan() || v <= 0.0 {
            0
        } else if v >= hi as f32 {
            hi
        } else {
            // v is in (0, hi): the truncating cast is exact and in range.
            v as usize
        }
    };
    let x0 = clip(libm::floorf(b[0] - 1.0), w);
    let y0 = clip(libm::floorf(b[1] - 1.0), h);
    let x1 = clip(libm::ceilf(b[2] + 1.0), w);
    let y1 = clip(libm::ceilf(b[3] + 1.0), h);
    (x0, x1.max(x0), y0, y1.max(y0))
}

/// A cheap, smooth stand-in for e^(−x), x ≥ 0 (within 0.02 of it everywhere and
/// vanishing beyond): shading needs a soft falloff, not the exact exponential, and this is
/// far cheaper than `libm::expf` in the per-pixel loops.
pub(crate) fn soft_exp_neg(x: f32) -> f32 {
    let x = x.max(0.0);
    let p = 1.0 + x * (1.0 + x * (0.5 + x * (0.166_666_67 + x * 0.041_666_668)));
    1.0 / p
}

/// Anti-aliasing coverage of a pixel whose centre is `sd` pixels from the edge.
pub(crate) fn coverage(sd: f32) -> f32 {
    (0.5 - sd).clamp(0.0, 1.0)
}

impl Canvas {
    pub(crate) fn new(w: usize, h: usize) -> Canvas {
        Canvas {
            w,
            h,
            px: alloc::vec![0.0; w * h * 3],
        }
    }

    /// Paint a shape inside `bbox`: `sd` is its signed distance (a lower bound of the true
    /// distance outside the shape), `col(p, sd)` its colour; `alpha` scales the coverage.
    /// Tiles of 8 × 8 pixels whose centre is farther outside than the tile's half-diagonal
    /// are skipped whole.
    pub(crate) fn paint_sd(
        &mut self,
        bbox: &Bbox,
        alpha: f32,
        sd: impl Fn(V2) -> f32,
        col: impl Fn(V2, f32) -> [f32; 3],
    ) {
        const TILE: usize = 8;
        let reach = TILE as f32 * 0.7072 + 1.0;
        let (x0, x1, y0, y1) = pixel_range(bbox, self.w, self.h);
        let w = self.w;
        let mut ty = y0;
        while ty < y1 {
            let ty1 = (ty + TILE).min(y1);
            let mut tx = x0;
            while tx < x1 {
                let tx1 = (tx + TILE).min(x1);
                let c = V2 {
                    x: (tx + tx1) as f32 * 0.5,
                    y: (ty + ty1) as f32 * 0.5,
                };
                if sd(c) <= reach {
                    for y in ty..ty1 {
                        for x in tx..tx1 {
                            let p = V2 {
                                x: x as f32 + 0.5,
                                y: y as f32 + 0.5,
                            };
                            let d = sd(p);
                            let a = coverage(d) * alpha;
                            if a <= 0.0 {
                                continue;
                            }
                            let cl = col(p, d);
                            let i = (y * w + x) * 3;
                            if let Some(dst) = self.px.get_mut(i..i + 3) {
                                for (o, v) in dst.iter_mut().zip(cl) {
                                    *o += (v - *o) * a;
                                }
                            }
                        }
                    }
                }
                tx = tx1;
            }
            ty = ty1;
        }
    }

    /// Approximately Gaussian blur of standard deviation `sigma` pixels: a 3-tap kernel for
    /// small sigma, otherwise two box passes per axis (running sums, edge-clamped).
    pub(crate) fn blur(&mut self, sigma: f32) {
        if sigma.is_nan() || sigma <= 0.05 || self.w == 0 || self.h == 0 {
            return;
        }
        let sigma = sigma.min(64.0);
        if sigma < 0.8 {
            // Weights a, 1 − 2a, a have variance 2a = σ².
            let a = sigma * sigma * 0.5;
            self.tap3_rows(a);
            self.tap3_cols(a);
            return;
        }
        // Two passes of a box of width 2r+1 have variance 2((2r+1)² − 1)/12 = σ².
        let wbox = libm::sqrtf(6.0 * sigma * sigma + 1.0);
        let r = libm::roundf((wbox - 1.0) * 0.5).max(1.0) as usize;
        for _ in 0..2 {
            self.box_rows(r);
            self.box_cols(r);
        }
    }

    fn tap3_rows(&mut self, a: f32) {
        let c = 1.0 - 2.0 * a;
        let n3 = self.w * 3;
        let mut src = alloc::vec![0.0f32; n3];
        for row in self.px.chunks_exact_mut(n3) {
            src.copy_from_slice(row);
            for (i, o) in row.iter_mut().enumerate() {
                let l = if i >= 3 { src[i - 3] } else { src[i] };
                let r = if i + 3 < n3 { src[i + 3] } else { src[i] };
                *o = c * src[i] + a * (l + r);
            }
        }
    }

    fn tap3_cols(&mut self, a: f32) {
        let c = 1.0 - 2.0 * a;
        let n3 = self.w * 3;
        let h = self.h;
        // The original previous row, kept because its slot is overwritten first.
        let mut prev = alloc::vec![0.0f32; n3];
        let mut cur = alloc::vec![0.0f32; n3];
        prev.copy_from_slice(&self.px[..n3]);
        for y in 0..h {
            cur.copy_from_slice(&self.px[y * n3..(y + 1) * n3]);
            let next_y = (y + 1).min(h - 1);
            for i in 0..n3 {
                let nx = if next_y == y {
                    cur[i]
                } else {
                    self.px[next_y * n3 + i]
                };
                self.px[y * n3 + i] = c * cur[i] + a * (prev[i] + nx);
            }
            core::mem::swap(&mut prev, &mut cur);
        }
    }

    fn box_rows(&mut self, r: usize) {
        let n = self.w;
        let inv = 1.0 / (2 * r + 1) as f32;
        let mut src = alloc::vec![0.0f32; n * 3];
        let at = |i: isize| -> usize { i.clamp(0, n as isize - 1) as usize * 3 };
        for row in self.px.chunks_exact_mut(n * 3) {
            src.copy_from_slice(row);
            let mut s = [0.0f32; 3];
            for i in -(r as isize)..=(r as isize) {
                let j = at(i);
                for (k, sk) in s.iter_mut().enumerate() {
                    *sk += src[j + k];
                }
            }
            for x in 0..n {
                let add = at((x + r + 1) as isize);
                let sub = at(x as isize - r as isize);
                for (k, sk) in s.iter_mut().enumerate() {
                    row[x * 3 + k] = *sk * inv;
                    *sk += src[add + k] - src[sub + k];
                }
            }
        }
    }

    /// Vertical box pass over whole rows at a time (cache friendly), with a ring of the
    /// last r+1 original rows because the output overwrites them.
    fn box_cols(&mut self, r: usize) {
        let (n3, h) = (self.w * 3, self.h);
        let inv = 1.0 / (2 * r + 1) as f32;
        let slots = r + 1;
        let mut ring = alloc::vec![0.0f32; slots * n3];
        let mut sums = alloc::vec![0.0f32; n3];
        for j in -(r as isize)..=(r as isize) {
            let y = j.clamp(0, h as isize - 1) as usize;
            for (s, v) in sums.iter_mut().zip(&self.px[y * n3..(y + 1) * n3]) {
                *s += *v;
            }
        }
        for y in 0..h {
            let slot = (y % slots) * n3;
            ring[slot..slot + n3].copy_from_slice(&self.px[y * n3..(y + 1) * n3]);
            for (o, s) in self.px[y * n3..(y + 1) * n3].iter_mut().zip(&sums) {
                *o = *s * inv;
            }
            if y + 1 == h {
                break;
            }
            // Rows after y are still original in place; rows up to y are in the ring.
            let add = (y + r + 1).min(h - 1) * n3;
            let sub_y = y.saturating_sub(r);
            let sub = (sub_y % slots) * n3;
            for i in 0..n3 {
                sums[i] += self.px[add + i] - ring[sub + i];
            }
        }
    }

    /// Average the chroma (BT.601 Cb, Cr) of each horizontal pixel pair, keeping each
    /// pixel's luma: what a YUYV 4:2:2 camera stream does to colour edges.
    pub(crate) fn chroma_422(&mut self) {
        if self.w == 0 {
            return;
        }
        // Pairs never straddle rows; an odd last pixel keeps its own colour.
        for pair in self
            .px
            .chunks_exact_mut(self.w * 3)
            .flat_map(|row| row.chunks_exact_mut(6))
        {
            let y0 = 0.299 * pair[0] + 0.587 * pair[1] + 0.114 * pair[2];
            let y1 = 0.299 * pair[3] + 0.587 * pair[4] + 0.114 * pair[5];
            // Mean of (B − Y) and (R − Y) over the pair, then rebuilt around each luma.
            let db = ((pair[2] - y0) + (pair[5] - y1)) * 0.5;
            let dr = ((pair[0] - y0) + (pair[3] - y1)) * 0.5;
            for (k, y) in [(0usize, y0), (3, y1)] {
                let r = y + dr;
                let b = y + db;
                let g = (y - 0.299 * r - 0.114 * b) / 0.587;
                pair[k] = r;
                pair[k + 1] = g;
                pair[k + 2] = b;
            }
        }
    }

    /// Light the frame (level × colour cast × a linear gradient across the frame × a soft
    /// vignette; smooth, so applying it after the blur is equivalent), add sensor noise (a
    /// shared luminance part and a per-channel part, `sigma` in 8-bit levels) and quantise
    /// to RGB8.
    pub(crate) fn finish(&self, l: &Lighting, sigma: f32, rng: &mut SplitMix64, out: &mut Vec<u8>) {
        out.clear();
        out.resize(self.px.len(), 0);
        let sigma = if sigma.is_finite() {
            sigma.clamp(0.0, 100.0)
        } else {
            0.0
        };
        let fin = |v: f32, d: f32| if v.is_finite() { v } else { d };
        let level = fin(l.level, 1.0).clamp(0.0, 10.0);
        let grad = fin(l.gradient, 0.0).clamp(-2.0, 2.0);
        let vig = fin(l.vignette, 0.0).clamp(0.0, 1.0);
        let cast = l.cast.map(|c| fin(c, 1.0).clamp(0.0, 4.0));
        let gd = fin(l.gradient_dir_deg, 0.0).to_radians();
        let (gx, gy) = (libm::cosf(gd), libm::sinf(gd));
        let (w, h) = (self.w as f32, self.h as f32);
        let inv_half = 2.0 / libm::sqrtf((w * w + h * h).max(1.0));
        if self.w == 0 {
            return;
        }
        // Noise from a table of 4096 normal samples indexed by 12-bit slices of one draw per
        // pixel: four draws' worth of Gaussian noise for the price of one.
        let noisy = sigma > 0.0;
        let mut table = alloc::vec![0.0f32; 4096];
        if noisy {
            for v in &mut table {
                *v = rng.gauss();
            }
        }
        let (k_shared, k_own) = (0.6 * sigma, 0.8 * sigma);
        let row_len = self.w * 3;
        for (y, (row, orow)) in self
            .px
            .chunks_exact(row_len)
            .zip(out.chunks_exact_mut(row_len))
            .enumerate()
        {
            let yc = (y as f32 + 0.5 - h * 0.5) * inv_half;
            for (x, (p, o)) in row
                .chunks_exact(3)
                .zip(orow.chunks_exact_mut(3))
                .enumerate()
            {
                let xc = (x as f32 + 0.5 - w * 0.5) * inv_half;
                // t in about [-1, 1] along the gradient direction.
                let t = xc * gx + yc * gy;
                let g = (level * (1.0 + grad * t) * (1.0 - vig * (xc * xc + yc * yc))).max(0.0);
                let mut n = [0.0f32; 3];
                if noisy {
                    let bits = rng.next_u64();
                    // A 12-bit index into the 4096 entries: always in bounds.
                    let pick = |k: u32| table[((bits >> (12 * k)) & 0xFFF) as usize];
                    let shared = pick(0) * k_shared;
                    n = [
                        shared + pick(1) * k_own,
                        shared + pick(2) * k_own,
                        shared + pick(3) * k_own,
                    ];
                }
                for k in 0..3 {
                    // `as u8` saturates (NaN → 0) identically on every target.
                    o[k] = (p[k] * g * cast[k] + n[k] + 0.5).clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
}
