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
                // Two selects (a max then a min); NaN becomes 0.
                let v = if v > 0.0 { v } else { 0.0 };
                if v < 6.0 {
                    v
                } else {
                    6.0
                }
            }
        }
    }

    /// [`Activation::apply`] on a register block, the match outside the loop so it vectorises.
    #[inline(always)]
    fn apply_block<const N: usize>(self, v: &mut [f32; N]) {
        match self {
            Activation::None => {}
            Activation::Relu => v.iter_mut().for_each(|x| *x = Activation::Relu.apply(*x)),
            Activation::Relu6 => v.iter_mut().for_each(|x| *x = Activation::Relu6.apply(*x)),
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

/// Output channels per register block of the matrix kernel.
pub(crate) const OB: usize = 8;
/// Pixels per tile of the matrix kernel.
pub(crate) const PX: usize = 4;
/// Channels per register block of the depthwise kernel.
const DB: usize = 16;
/// Largest kernel (taps) the depthwise fast path handles; larger ones take the plain loop.
const MAX_TAPS: usize = 49;

/// Packs weights `[oc][k]` (1×1 conv: k = ic; conv: k = kh·kw·ic) into blocks of [`OB`]
/// output channels, `[oc / OB][k][OB]`, zero-filled past `oc`, so [`matrix_tile`] reads them
/// sequentially.
pub(crate) fn pack_weights(w: &[f32], oc: usize, k: usize) -> Vec<f32> {
    let blocks = oc.div_ceil(OB);
    let mut packed = vec![0.0; blocks * k * OB];
    for (o, row) in w.chunks_exact(k.max(1)).take(oc).enumerate() {
        let base = (o / OB) * k * OB + o % OB;
        for (i, &v) in row.iter().enumerate() {
            if let Some(p) = packed.get_mut(base + i * OB) {
                *p = v;
            }
        }
    }
    packed
}

/// `P` output pixels of a matrix product: `out[p][o] = act(bias[o] + Σ_i t[i][p]·w[i][o])`,
/// the sum in `i` order. `t` is `[k][P]` (pixels transposed), `packed` from [`pack_weights`],
/// `out` holds `P` rows of `bias.len()` values. Accumulators stay in registers: a block of
/// `P × OB` outputs per pass over `k`.
#[inline(always)]
fn matrix_tile<const P: usize>(
    t: &[f32],
    packed: &[f32],
    k: usize,
    bias: &[f32],
    act: Activation,
    out: &mut [f32],
) {
    let oc = bias.len();
    if k == 0 {
        return;
    }
    for (b, wb) in packed.chunks_exact(k * OB).enumerate() {
        let o0 = b * OB;
        let n = OB.min(oc.saturating_sub(o0));
        // Element loops, not `copy_from_slice`: a runtime-length copy becomes a memcpy call.
        let mut init = [0.0f32; OB];
        for (d, &b) in init.iter_mut().zip(&bias[o0..o0 + n]) {
            *d = b;
        }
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
        for (p, a) in acc.iter_mut().enumerate() {
            act.apply_block(a);
            let dst = &mut out[p * oc + o0..p * oc + o0 + n];
            if let Ok(dst) = <&mut [f32; OB]>::try_from(&mut *dst) {
                *dst = *a;
            } else {
                for (d, &v) in dst.iter_mut().zip(a.iter()) {
                    *d = v;
                }
            }
        }
    }
}

/// 1×1 convolution: `out[p][o] = act(bias[o] + Σ_i x[p][i]·w[o][i])` (sum in `i` order),
/// weights from [`pack_weights`]. Pixels go in tiles of [`PX`], transposed into `scratch`
/// (`≥ PX·ic` values).
#[inline(never)]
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
    let Some(t) = scratch.get_mut(..PX * ic) else {
        return;
    };
    for (xt, ot) in xa.chunks_exact(PX * ic).zip(oa.chunks_exact_mut(PX * oc)) {
        for (i, tr) in t.chunks_exact_mut(PX).enumerate() {
            for (p, v) in tr.iter_mut().enumerate() {
                *v = xt[p * ic + i];
            }
        }
        matrix_tile::<PX>(t, packed, ic, bias, act, ot);
    }
    for (xt, ot) in xb.chunks_exact(ic).zip(ob.chunks_exact_mut(oc)) {
        matrix_tile::<1>(xt, packed, ic, bias, act, ot);
    }
}

/// General convolution, weights from [`pack_weights`] of `[oc][kh][kw][ic]`:
/// `out = act(bias + Σ_(ky, kx, i) x·w)`, the sum over all `kh·kw·ic` taps in that order with
/// padded cells read as 0. Each tile of [`PX`] output pixels is unrolled (im2col) into
/// `scratch` (`≥ PX·kh·kw·ic` values) and goes through the same matrix kernel as 1×1 convs.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
pub(crate) fn conv2d(
    x: &[f32],
    xs: Shape,
    packed: &[f32],
    bias: &[f32],
    g: &Geometry,
    act: Activation,
    out: &mut [f32],
    ys: Shape,
    scratch: &mut [f32],
) {
    let (ic, oc) = (xs.c, ys.c);
    let k = g.kh * g.kw * ic;
    if k == 0 || oc == 0 || ys.w == 0 {
        return;
    }
    let pixels = out.len() / oc;
    let Some(t) = scratch.get_mut(..PX * k) else {
        return;
    };
    // im2col of output pixels `first..first + P` into `t` as `[k][P]`.
    let unroll = |t: &mut [f32], first: usize, p_n: usize| {
        t.fill(0.0);
        for p in 0..p_n {
            let (oy, ox) = ((first + p) / ys.w, (first + p) % ys.w);
            let rx = taps(ox, g.sw, g.pl, g.kw, xs.w);
            for ky in taps(oy, g.sh, g.pt, g.kh, xs.h) {
                let iy = oy * g.sh + ky - g.pt;
                for kx in rx.clone() {
                    let ix = ox * g.sw + kx - g.pl;
                    let src = &x[(iy * xs.w + ix) * ic..][..ic];
                    let dst = (ky * g.kw + kx) * ic;
                    for (i, &v) in src.iter().enumerate() {
                        t[(dst + i) * p_n + p] = v;
                    }
                }
            }
        }
    };
    let tiled = pixels / PX * PX;
    let (oa, ob) = out.split_at_mut(tiled * oc);
    for (tile, ot) in oa.chunks_exact_mut(PX * oc).enumerate() {
        unroll(t, tile * PX, PX);
        matrix_tile::<PX>(t, packed, k, bias, act, ot);
    }
    for (j, ot) in ob.chunks_exact_mut(oc).enumerate() {
        let t1 = &mut t[..k];
        unroll(t1, tiled + j, 1);
        matrix_tile::<1>(t1, packed, k, bias, act, ot);
    }
}

/// Depthwise convolution (depth multiplier 1), weights `[kh][kw][c]`:
/// `out[c] = act(bias[c] + Σ_(ky, kx) x[c]·w[c])` over the taps inside the input, in tap
/// order. Per output pixel the in-bounds taps are listed once, then each block of [`DB`]
/// channels sums over them in registers.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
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
    if g.kh * g.kw > MAX_TAPS {
        depthwise_plain(x, xs, w, bias, g, act, out, ys);
        return;
    }
    let mut offs = [(0usize, 0usize); MAX_TAPS];
    for (oy, orow) in out.chunks_exact_mut(ys.w * c).enumerate() {
        let ry = taps(oy, g.sh, g.pt, g.kh, xs.h);
        for (ox, o) in orow.chunks_exact_mut(c).enumerate() {
            let rx = taps(ox, g.sw, g.pl, g.kw, xs.w);
            // (input offset, weight offset) of each in-bounds tap, in tap order.
            let mut n = 0;
            for ky in ry.clone() {
                let iy = oy * g.sh + ky - g.pt;
                for kx in rx.clone() {
                    let ix = ox * g.sw + kx - g.pl;
                    if let Some(slot) = offs.get_mut(n) {
                        *slot = ((iy * xs.w + ix) * c, (ky * g.kw + kx) * c);
                        n += 1;
                    }
                }
            }
            let list = &offs[..n];
            let (head, rest) = o.split_at_mut(c / DB * DB);
            for (b, ob) in head.chunks_exact_mut(DB).enumerate() {
                depthwise_block::<DB>(x, w, bias, list, b * DB, act, ob);
            }
            let c8 = c / DB * DB;
            let (mid, tail) = rest.split_at_mut(rest.len() / 8 * 8);
            for (b, ob) in mid.chunks_exact_mut(8).enumerate() {
                depthwise_block::<8>(x, w, bias, list, c8 + b * 8, act, ob);
            }
            let c1 = c8 + mid.len();
            for (j, d) in tail.iter_mut().enumerate() {
                depthwise_block::<1>(x, w, bias, list, c1 + j, act, core::slice::from_mut(d));
            }
        }
    }
}

/// `N` channels from `c0` of one depthwise output pixel, summed over the taps of `list`
/// (input offset, weight offset) in registers.
#[inline(always)]
fn depthwise_block<const N: usize>(
    x: &[f32],
    w: &[f32],
    bias: &[f32],
    list: &[(usize, usize)],
    c0: usize,
    act: Activation,
    out: &mut [f32],
) {
    let Ok(&(mut acc)) = <&[f32; N]>::try_from(&bias[c0..c0 + N]) else {
        return;
    };
    for &(xo, wo) in list {
        let (Ok(xv), Ok(wv)) = (
            <&[f32; N]>::try_from(&x[xo + c0..xo + c0 + N]),
            <&[f32; N]>::try_from(&w[wo + c0..wo + c0 + N]),
        ) else {
            continue;
        };
        for j in 0..N {
            acc[j] += xv[j] * wv[j];
        }
    }
    act.apply_block(&mut acc);
    if let Ok(out) = <&mut [f32; N]>::try_from(out) {
        *out = acc;
    }
}

/// [`depthwise`] for kernels of more than [`MAX_TAPS`] taps: same sums, same order.
#[allow(clippy::too_many_arguments)]
fn depthwise_plain(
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
#[inline(never)]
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
#[inline(never)]
pub(crate) fn add(a: &[f32], b: &[f32], act: Activation, out: &mut [f32]) {
    for ((d, &p), &q) in out.iter_mut().zip(a).zip(b) {
        *d = act.apply(p + q);
    }
}

/// Mean over height and width: `out[c] = (Σ_pixels x[c]) / (h·w)`, pixels in order.
#[inline(never)]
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
#[inline(never)]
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
#[inline(never)]
pub(crate) fn logistic(x: &[f32], out: &mut [f32]) {
    for (d, &a) in out.iter_mut().zip(x) {
        *d = 1.0 / (1.0 + libm::expf(-a));
    }
}
