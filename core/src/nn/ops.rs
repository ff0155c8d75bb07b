//! The kernels of [`super::Model::run`]: convolutions, pooling, elementwise ops, on NHWC f32
//! slices whose lengths the caller has checked against the shapes.
//!
//! Determinism rule: each output value is one chain of additions in a fixed order — the bias
//! first, then the kernel taps row by row, and within a tap the input channels in order. Loops
//! run *across* independent outputs (channels, pixels) in the innermost position, so LLVM
//! vectorises them without reassociating any sum; Rust never contracts `a * b + c` into an FMA.
//! Results are therefore the same bits on every target, and the same whether a pixel goes
//! through the tiled fast path or the remainder path.

use alloc::vec;
use alloc::vec::Vec;

/// Shape of one activation tensor, batch 1, NHWC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct Shape {
    pub(crate) h: usize,
    pub(crate) w: usize,
    pub(crate) c: usize,
}

impl Shape {
    /// Number of values. The parser caps the sum of all shapes, so this cannot overflow.
    pub(crate) fn len(&self) -> usize {
        self.h * self.w * self.c
    }
}

/// Kernel size, strides and explicit padding of a convolution or pooling layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Geometry {
    pub(crate) kh: usize,
    pub(crate) kw: usize,
    pub(crate) sh: usize,
    pub(crate) sw: usize,
    pub(crate) pt: usize,
    pub(crate) pb: usize,
    pub(crate) pl: usize,
    pub(crate) pr: usize,
}

impl Geometry {
    /// A 1×1 kernel at stride 1 without padding: each output pixel reads one input pixel.
    pub(crate) fn is_pointwise(&self) -> bool {
        self.kh == 1 && self.kw == 1 && self.sh == 1 && self.sw == 1
    }
}

/// Activation fused after an op.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Activation {
    None,
    Relu,
    Relu6,
}

impl Activation {
    /// Comparisons rather than `f32::max`, whose NaN and signed-zero choices are not pinned
    /// down across targets.
    #[inline(always)]
    fn apply(self, v: f32) -> f32 {
        match self {
            Activation::None => v,
            Activation::Relu => {
                if v > 0.0 {
                    v
                } else {
                    0.0
                }
            }
            Activation::Relu6 => {
                if v > 6.0 {
                    6.0
                } else if v > 0.0 {
                    v
                } else {
                    0.0
                }
            }
        }
    }

    fn apply_all(self, out: &mut [f32]) {
        match self {
            Activation::None => {}
            Activation::Relu => out.iter_mut().for_each(|v| *v = Activation::Relu.apply(*v)),
            Activation::Relu6 => out
                .iter_mut()
                .for_each(|v| *v = Activation::Relu6.apply(*v)),
        }
    }
}

/// The kernel taps `k` of output `o` that land inside an input of `n` (padding `pad` before
/// it, stride `s`, kernel size `k_len`); tap `k` reads input `o·s + k − pad`.
#[inline]
fn taps(o: usize, s: usize, pad: usize, k_len: usize, n: usize) -> core::ops::Range<usize> {
    let start = o * s;
    let lo = pad.saturating_sub(start);
    let hi = (n + pad).saturating_sub(start).min(k_len);
    lo..hi.max(lo)
}

/// Output channels per register block of the pointwise kernel.
pub(crate) const OB: usize = 8;
/// Pixels per tile of the pointwise kernel.
pub(crate) const PX: usize = 4;

/// Packs 1×1 conv weights `[oc][ic]` into blocks of [`OB`] output channels,
/// `[oc / OB][ic][OB]`, zero-filled past `oc`, so the kernel reads them sequentially.
pub(crate) fn pack_pointwise(w: &[f32], oc: usize, ic: usize) -> Vec<f32> {
    let blocks = oc.div_ceil(OB);
    let mut packed = vec![0.0; blocks * ic * OB];
    for (o, row) in w.chunks_exact(ic.max(1)).take(oc).enumerate() {
        let base = (o / OB) * ic * OB + o % OB;
        for (i, &v) in row.iter().enumerate() {
            if let Some(p) = packed.get_mut(base + i * OB) {
                *p = v;
            }
        }
    }
    packed
}

/// Transposes conv weights `[oc][k]` (k = kh·kw·ic) into `[k][oc]`.
pub(crate) fn transpose_conv(w: &[f32], oc: usize, k: usize) -> Vec<f32> {
    let mut t = vec![0.0; w.len()];
    for (o, row) in w.chunks_exact(k.max(1)).take(oc).enumerate() {
        for (i, &v) in row.iter().enumerate() {
            if let Some(p) = t.get_mut(i * oc + o) {
                *p = v;
            }
        }
    }
    t
}

/// 1×1 convolution: `out[p][o] = bias[o] + Σ_i x[p][i]·w[i][o]` (sum in `i` order), with
/// weights from [`pack_pointwise`]. Pixels go in tiles of [`PX`], transposed into `scratch`
/// (`≥ PX·ic`), and output channels in register blocks of [`OB`].
pub(crate) fn pointwise(
    x: &[f32],
    ic: usize,
    packed: &[f32],
    bias: &[f32],
    act: Activation,
    out: &mut [f32],
    scratch: &mut [f32],
) {
    let oc = bias.len();
    if ic == 0 || oc == 0 {
        return;
    }
    let pixels = (x.len() / ic).min(out.len() / oc);
    let tiled = pixels / PX * PX;
    let (xa, xb) = x.split_at(tiled * ic);
    let (oa, ob) = out.split_at_mut(tiled * oc);
    for (xt, ot) in xa.chunks_exact(PX * ic).zip(oa.chunks_exact_mut(PX * oc)) {
        pointwise_tile::<PX>(xt, ic, packed, bias, act, ot, scratch);
    }
    for (xt, ot) in xb.chunks_exact(ic).zip(ob.chunks_exact_mut(oc)) {
        pointwise_tile::<1>(xt, ic, packed, bias, act, ot, scratch);
    }
}

#[inline(always)]
fn pointwise_tile<const P: usize>(
    x: &[f32],
    ic: usize,
    packed: &[f32],
    bias: &[f32],
    act: Activation,
    out: &mut [f32],
    scratch: &mut [f32],
) {
    let oc = bias.len();
    let Some(t) = scratch.get_mut(..P * ic) else {
        return;
    };
    for (i, tr) in t.chunks_exact_mut(P).enumerate() {
        for (p, v) in tr.iter_mut().enumerate() {
            *v = x[p * ic + i];
        }
    }
    let t = &*t;
    for (b, wb) in packed.chunks_exact(ic * OB).enumerate() {
        let o0 = b * OB;
        let n = OB.min(oc - o0);
        let mut init = [0.0f32; OB];
        init[..n].copy_from_slice(&bias[o0..o0 + n]);
        let mut acc = [init; P];
        for (wr, xr) in wb.chunks_exact(OB).zip(t.chunks_exact(P)) {
            let (Ok(wr), Ok(xr)) = (<&[f32; OB]>::try_from(wr), <&[f32; P]>::try_from(xr)) else {
                continue;
            };
            for p in 0..P {
                let a = xr[p];
                for j in 0..OB {
                    acc[p][j] += a * wr[j];
                }
            }
        }
        for (p, a) in acc.iter().enumerate() {
            let dst = &mut out[p * oc + o0..p * oc + o0 + n];
            for (d, &v) in dst.iter_mut().zip(a) {
                *d = act.apply(v);
            }
        }
    }
}

/// General convolution, weights `[kh][kw][ic][oc]`: `out = bias + Σ_(ky, kx, i) x·w` over
/// the taps inside the input (padding contributes nothing).
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv2d(
    x: &[f32],
    xs: Shape,
    w: &[f32],
    bias: &[f32],
    g: &Geometry,
    act: Activation,
    out: &mut [f32],
    ys: Shape,
) {
    let (ic, oc) = (xs.c, ys.c);
    if ic == 0 || oc == 0 || ys.w == 0 {
        return;
    }
    for (oy, orow) in out.chunks_exact_mut(ys.w * oc).enumerate() {
        let ry = taps(oy, g.sh, g.pt, g.kh, xs.h);
        for (ox, o) in orow.chunks_exact_mut(oc).enumerate() {
            let rx = taps(ox, g.sw, g.pl, g.kw, xs.w);
            o.copy_from_slice(bias);
            for ky in ry.clone() {
                let iy = oy * g.sh + ky - g.pt;
                for kx in rx.clone() {
                    let ix = ox * g.sw + kx - g.pl;
                    let xi = &x[(iy * xs.w + ix) * ic..][..ic];
                    let wk = &w[(ky * g.kw + kx) * ic * oc..][..ic * oc];
                    for (&a, wrow) in xi.iter().zip(wk.chunks_exact(oc)) {
                        for (d, &b) in o.iter_mut().zip(wrow) {
                            *d += a * b;
                        }
                    }
                }
            }
            act.apply_all(o);
        }
    }
}

/// Depthwise convolution (depth multiplier 1), weights `[kh][kw][c]`:
/// `out[c] = bias[c] + Σ_(ky, kx) x[c]·w[c]` over the taps inside the input.
#[allow(clippy::too_many_arguments)]
pub(crate) fn depthwise(
    x: &[f32],
    xs: Shape,
    w: &[f32],
    bias: &[f32],
    g: &Geometry,
    act: Activation,
    out: &mut [f32],
    ys: Shape,
) {
    let c = xs.c;
    if c == 0 || ys.w == 0 {
        return;
    }
    for (oy, orow) in out.chunks_exact_mut(ys.w * c).enumerate() {
        let ry = taps(oy, g.sh, g.pt, g.kh, xs.h);
        for (ox, o) in orow.chunks_exact_mut(c).enumerate() {
            let rx = taps(ox, g.sw, g.pl, g.kw, xs.w);
            o.copy_from_slice(bias);
            for ky in ry.clone() {
                let iy = oy * g.sh + ky - g.pt;
                for kx in rx.clone() {
                    let ix = ox * g.sw + kx - g.pl;
                    let xi = &x[(iy * xs.w + ix) * c..][..c];
                    let wk = &w[(ky * g.kw + kx) * c..][..c];
                    for ((d, &a), &b) in o.iter_mut().zip(xi).zip(wk) {
                        *d += a * b;
                    }
                }
            }
            act.apply_all(o);
        }
    }
}

/// Max pooling over the taps inside the input (padding never wins).
pub(crate) fn max_pool(
    x: &[f32],
    xs: Shape,
    g: &Geometry,
    act: Activation,
    out: &mut [f32],
    ys: Shape,
) {
    let c = xs.c;
    if c == 0 || ys.w == 0 {
        return;
    }
    for (oy, orow) in out.chunks_exact_mut(ys.w * c).enumerate() {
        let ry = taps(oy, g.sh, g.pt, g.kh, xs.h);
        for (ox, o) in orow.chunks_exact_mut(c).enumerate() {
            let rx = taps(ox, g.sw, g.pl, g.kw, xs.w);
            let mut first = true;
            for ky in ry.clone() {
                let iy = oy * g.sh + ky - g.pt;
                for kx in rx.clone() {
                    let ix = ox * g.sw + kx - g.pl;
                    let xi = &x[(iy * xs.w + ix) * c..][..c];
                    if first {
                        o.copy_from_slice(xi);
                        first = false;
                    } else {
                        for (d, &a) in o.iter_mut().zip(xi) {
                            if a > *d {
                                *d = a;
                            }
                        }
                    }
                }
            }
            act.apply_all(o);
        }
    }
}

/// Elementwise `out = act(a + b)`.
pub(crate) fn add(a: &[f32], b: &[f32], act: Activation, out: &mut [f32]) {
    for ((d, &p), &q) in out.iter_mut().zip(a).zip(b) {
        *d = act.apply(p + q);
    }
}

/// Mean over height and width: `out[c] = (Σ_pixels x[c]) / (h·w)`, pixels in order.
pub(crate) fn mean(x: &[f32], xs: Shape, out: &mut [f32]) {
    out.fill(0.0);
    if xs.c == 0 {
        return;
    }
    for px in x.chunks_exact(xs.c) {
        for (d, &a) in out.iter_mut().zip(px) {
            *d += a;
        }
    }
    // h·w ≤ 2^24 (the parser's cap), so the count is exact in f32.
    let n = (xs.h * xs.w) as f32;
    for d in out.iter_mut() {
        *d /= n;
    }
}

/// `out[o] = act(bias[o] + Σ_i x[i]·w[o][i])`, weights `[out][in]`.
pub(crate) fn fully_connected(
    x: &[f32],
    w: &[f32],
    bias: &[f32],
    act: Activation,
    out: &mut [f32],
) {
    if x.is_empty() {
        return;
    }
    for ((d, row), &b) in out.iter_mut().zip(w.chunks_exact(x.len())).zip(bias) {
        let mut s = b;
        for (&a, &v) in x.iter().zip(row) {
            s += a * v;
        }
        *d = act.apply(s);
    }
}

/// `out = 1 / (1 + e^-x)`, with `libm::expf` so every target rounds alike.
pub(crate) fn logistic(x: &[f32], out: &mut [f32]) {
    for (d, &a) in out.iter_mut().zip(x) {
        *d = 1.0 / (1.0 + libm::expf(-a));
    }
}
