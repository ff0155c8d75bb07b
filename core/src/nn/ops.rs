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
    pub(crate) fn apply(self, v: f32) -> f32 {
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
pub(crate) const OB: usize = 16;
/// Pixels per tile of the matrix kernel with 128-bit vectors (SSE2, simd128): `PX × OB`
/// accumulators are 8 registers.
const PX: usize = 2;
/// Pixels per tile with 256-bit vectors (AVX2): again 8 accumulator registers, of 8 lanes.
const PX_WIDE: usize = 6;
/// The largest tile: the pointwise and conv kernels need `PX_MAX · k` scratch values.
pub(crate) const PX_MAX: usize = PX_WIDE;
/// Channels per register block of the depthwise kernel.
const DB: usize = 16;
/// Largest kernel (taps) the depthwise fast path handles; larger ones take the plain loop.
const MAX_TAPS: usize = 49;

/// Packs weights `[oc][k]` (1×1 conv: k = ic; conv: k = kh·kw·ic) into blocks of [`OB`]
/// output channels, `[oc / OB][k][OB]`, zero-filled past `oc`, so [`matrix_block`] reads them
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

/// One register block of a matrix product: `P` pixels × the [`OB`] output channels from
/// `o0`, `out[p][o] = act(bias[o] + Σ_i t[i][p]·w[i][o])`, the sum in `i` order. `t` is
/// `[k][P]` (pixels transposed), `wb` this block's `[k][OB]` from [`pack_weights`]; the first
/// `rows` pixels are written, `out` holding them as rows of `oc` values.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn matrix_block<const P: usize>(
    t: &[f32],
    wb: &[f32],
    bias: &[f32],
    o0: usize,
    act: Activation,
    out: &mut [f32],
    oc: usize,
    rows: usize,
) {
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
    for (p, a) in acc.iter_mut().enumerate().take(rows) {
        act.apply_block(a);
        let Some(dst) = out.get_mut(p * oc + o0..p * oc + o0 + n) else {
            return;
        };
        if let Ok(dst) = <&mut [f32; OB]>::try_from(&mut *dst) {
            *dst = *a;
        } else {
            for (d, &v) in dst.iter_mut().zip(a.iter()) {
                *d = v;
            }
        }
    }
}

/// Bytes of packed weights a group of output-channel blocks may take: the group stays in the
/// L2 cache while every pixel tile passes it (256 KiB is the smallest L2 of current x86 cores
/// and fits a browser's wasm too).
const WEIGHT_GROUP_BYTES: usize = 128 << 10;

/// 1×1 convolution: `out[p][o] = act(bias[o] + Σ_i x[p][i]·w[o][i])` (sum in `i` order),
/// weights from [`pack_weights`]. The whole input is first transposed into tiles of `P`
/// pixels, `[tile][i][P]` in `scratch` (`≥ ⌈pixels / P⌉·P·ic` values, the last tile
/// zero-filled); then each group of output-channel blocks that fits in
/// [`WEIGHT_GROUP_BYTES`] passes over all tiles, so weights are read from memory once.
#[inline(always)]
fn pointwise_tiled<const P: usize>(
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
    let tiles = pixels.div_ceil(P);
    let Some(t) = scratch.get_mut(..tiles * P * ic) else {
        return;
    };
    for (tile, tt) in t.chunks_exact_mut(P * ic).enumerate() {
        let first = tile * P;
        let rows = P.min(pixels - first);
        for p in 0..P {
            if p < rows {
                let src = &x[(first + p) * ic..][..ic];
                for (i, &v) in src.iter().enumerate() {
                    tt[i * P + p] = v;
                }
            } else {
                for i in 0..ic {
                    tt[i * P + p] = 0.0;
                }
            }
        }
    }
    let block_len = ic * OB;
    let per_group = (WEIGHT_GROUP_BYTES / (block_len * 4)).max(1);
    for (g, wg) in packed.chunks(per_group * block_len).enumerate() {
        for (tile, tt) in t.chunks_exact(P * ic).enumerate() {
            let first = tile * P;
            let rows = P.min(pixels - first);
            let ot = &mut out[first * oc..(first + rows) * oc];
            for (b, wb) in wg.chunks_exact(block_len).enumerate() {
                let o0 = (g * per_group + b) * OB;
                matrix_block::<P>(tt, wb, bias, o0, act, ot, oc, rows);
            }
        }
    }
}

/// General convolution, weights from [`pack_weights`] of `[oc][kh][kw][ic]`:
/// `out = act(bias + Σ_(ky, kx, i) x·w)`, the sum over all `kh·kw·ic` taps in that order with
/// padded cells read as 0. Each tile of `P` output pixels is unrolled (im2col) into
/// `scratch` (`≥ P·kh·kw·ic` values) and goes through the same matrix kernel as 1×1 convs.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn conv2d_tiled<const P: usize>(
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
    let Some(t) = scratch.get_mut(..P * k) else {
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
    let tiled = pixels / P * P;
    let (oa, ob) = out.split_at_mut(tiled * oc);
    for (tile, ot) in oa.chunks_exact_mut(P * oc).enumerate() {
        unroll(t, tile * P, P);
        for (b, wb) in packed.chunks_exact(k * OB).enumerate() {
            matrix_block::<P>(t, wb, bias, b * OB, act, ot, oc, P);
        }
    }
    for (j, ot) in ob.chunks_exact_mut(oc).enumerate() {
        let t1 = &mut t[..k];
        unroll(t1, tiled + j, 1);
        for (b, wb) in packed.chunks_exact(k * OB).enumerate() {
            matrix_block::<1>(t1, wb, bias, b * OB, act, ot, oc, 1);
        }
    }
}

/// Depthwise convolution (depth multiplier 1), weights `[kh][kw][c]`:
/// `out[c] = act(bias[c] + Σ_(ky, kx) x[c]·w[c])` over the taps inside the input, in tap
/// order. Per output pixel the in-bounds taps are listed once, then each block of [`DB`]
/// channels sums over them in registers.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn depthwise_blocks(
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

/// The instruction set the convolution kernels run with. Every set computes the same sums in
/// the same order (separate multiply and add, no FMA), so the choice changes speed, never bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kernels {
    /// The target's baseline: SSE2 on x86_64, simd128 on wasm32 (when built with it).
    Portable,
    /// 256-bit AVX2 on x86_64, picked at run time when the CPU and the OS support it.
    Avx2,
}

impl Kernels {
    /// The fastest set this CPU runs. No `std` here: on x86_64 it reads CPUID and XCR0 itself.
    #[must_use]
    pub fn detect() -> Kernels {
        if Kernels::Avx2.is_available() {
            Kernels::Avx2
        } else {
            Kernels::Portable
        }
    }

    /// Whether this CPU (and its OS, which must save the 256-bit registers) runs this set.
    #[must_use]
    pub fn is_available(self) -> bool {
        match self {
            Kernels::Portable => true,
            Kernels::Avx2 => cpu_has_avx2(),
        }
    }

    /// Every set this machine runs, baseline first.
    pub fn available() -> impl Iterator<Item = Kernels> {
        [Kernels::Portable, Kernels::Avx2]
            .into_iter()
            .filter(|k| k.is_available())
    }

    /// `"portable"` or `"avx2"`, as `hrc-station nn-bench` prints it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Kernels::Portable => "portable",
            Kernels::Avx2 => "avx2",
        }
    }
}

#[cfg(target_arch = "x86_64")]
fn cpu_has_avx2() -> bool {
    use core::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};
    // CPUID is on every x86_64 CPU.
    if __cpuid(0).eax < 7 {
        return false;
    }
    let ecx = __cpuid(1).ecx;
    let (osxsave, avx) = (ecx & (1 << 27) != 0, ecx & (1 << 28) != 0);
    if !(osxsave && avx) {
        return false;
    }
    // SAFETY: OSXSAVE is set, so XGETBV is enabled; XCR0 bits 1 and 2: the OS saves the
    // XMM and YMM state on a context switch.
    let xcr0 = unsafe { _xgetbv(0) };
    xcr0 & 0b110 == 0b110 && __cpuid_count(7, 0).ebx & (1 << 5) != 0
}

#[cfg(not(target_arch = "x86_64"))]
fn cpu_has_avx2() -> bool {
    false
}

/// One instance of the convolution kernels: a module of them with the pixel tile `tile`, each
/// function compiled with the attributes after it (the target features).
macro_rules! kernel_instance {
    ($(#[$attr:meta])* mod $name:ident; tile $p:expr; $(#[$fattr:meta])*) => {
        $(#[$attr])*
        mod $name {
            use super::*;

            $(#[$fattr])*
            #[inline(never)]
            pub(super) fn pointwise(
                x: &[f32],
                ic: usize,
                packed: &[f32],
                bias: &[f32],
                act: Activation,
                out: &mut [f32],
                scratch: &mut [f32],
            ) {
                pointwise_tiled::<{ $p }>(x, ic, packed, bias, act, out, scratch);
            }

            #[allow(clippy::too_many_arguments)]
            $(#[$fattr])*
            #[inline(never)]
            pub(super) fn conv2d(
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
                conv2d_tiled::<{ $p }>(x, xs, packed, bias, g, act, out, ys, scratch);
            }

            #[allow(clippy::too_many_arguments)]
            $(#[$fattr])*
            #[inline(never)]
            pub(super) fn depthwise(
                x: &[f32],
                xs: Shape,
                w: &[f32],
                bias: &[f32],
                g: &Geometry,
                act: Activation,
                out: &mut [f32],
                ys: Shape,
            ) {
                depthwise_blocks(x, xs, w, bias, g, act, out, ys);
            }
        }
    };
}

kernel_instance!(
    /// The kernels for the target's baseline vectors (128-bit).
    mod portable;
    tile PX;
);

kernel_instance!(
    /// The same kernels compiled for AVX2. Only `avx2` is enabled, not `fma`: LLVM never
    /// fuses without fast-math flags anyway, and leaving it out keeps that true by
    /// construction.
    #[cfg(target_arch = "x86_64")]
    mod avx2;
    tile PX_WIDE;
    #[target_feature(enable = "avx2")]
);

/// Calls the instance of kernel `$f` for `$k`.
macro_rules! dispatch {
    ($k:expr, $f:ident($($arg:expr),* $(,)?)) => {
        match $k {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: a `Kernels::Avx2` only reaches a kernel through `Model`, which takes it
            // only when `is_available()` said this CPU runs AVX2.
            Kernels::Avx2 => unsafe { avx2::$f($($arg),*) },
            _ => portable::$f($($arg),*),
        }
    };
}

/// [`pointwise_tiled`] with the kernels `k`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn pointwise(
    k: Kernels,
    x: &[f32],
    ic: usize,
    packed: &[f32],
    bias: &[f32],
    act: Activation,
    out: &mut [f32],
    scratch: &mut [f32],
) {
    dispatch!(k, pointwise(x, ic, packed, bias, act, out, scratch))
}

/// [`conv2d_tiled`] with the kernels `k`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv2d(
    k: Kernels,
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
    dispatch!(k, conv2d(x, xs, packed, bias, g, act, out, ys, scratch))
}

/// [`depthwise_blocks`] with the kernels `k`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn depthwise(
    k: Kernels,
    x: &[f32],
    xs: Shape,
    w: &[f32],
    bias: &[f32],
    g: &Geometry,
    act: Activation,
    out: &mut [f32],
    ys: Shape,
) {
    dispatch!(k, depthwise(x, xs, w, bias, g, act, out, ys))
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

#[cfg(test)]
pub(crate) mod tests {
    //! Each kernel against a naive loop that sums in the documented order: results must be
    //! bit-identical, whatever the tiling did with the pixels and channels.
    use super::*;
    use proptest::prelude::*;
    use std::vec::Vec;

    /// Deterministic values in [-2, 2) from a seed (an LCG; proptest picks the seed).
    pub(crate) fn values(seed: u64, n: usize) -> Vec<f32> {
        let mut s = seed | 1;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                ((s >> 40) as f32 / (1u64 << 24) as f32) * 4.0 - 2.0
            })
            .collect()
    }

    pub(crate) fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Input index of tap `k` of output `o`, or `None` in the padding.
    fn at(o: usize, s: usize, pad: usize, k: usize, n: usize) -> Option<usize> {
        (o * s + k).checked_sub(pad).filter(|&i| i < n)
    }

    pub(crate) fn out_size(n: usize, k: usize, s: usize, p0: usize, p1: usize) -> usize {
        (n + p0 + p1 - k) / s + 1
    }

    /// Conv, weights `[oc][kh][kw][ic]`: bias, then every tap in (ky, kx, i) order, padding
    /// read as 0 (as the im2col kernel does).
    pub(crate) fn naive_conv(
        x: &[f32],
        xs: Shape,
        w: &[f32],
        bias: &[f32],
        g: &Geometry,
        act: Activation,
        ys: Shape,
    ) -> Vec<f32> {
        let mut out = vec![0.0; ys.len()];
        for oy in 0..ys.h {
            for ox in 0..ys.w {
                for o in 0..ys.c {
                    let mut s = bias[o];
                    for ky in 0..g.kh {
                        for kx in 0..g.kw {
                            for i in 0..xs.c {
                                let v = match (
                                    at(oy, g.sh, g.pt, ky, xs.h),
                                    at(ox, g.sw, g.pl, kx, xs.w),
                                ) {
                                    (Some(iy), Some(ix)) => x[(iy * xs.w + ix) * xs.c + i],
                                    _ => 0.0,
                                };
                                s += v * w[((o * g.kh + ky) * g.kw + kx) * xs.c + i];
                            }
                        }
                    }
                    out[(oy * ys.w + ox) * ys.c + o] = act.apply(s);
                }
            }
        }
        out
    }

    /// Depthwise, weights `[kh][kw][c]`: bias, then the in-bounds taps in (ky, kx) order.
    pub(crate) fn naive_depthwise(
        x: &[f32],
        xs: Shape,
        w: &[f32],
        bias: &[f32],
        g: &Geometry,
        act: Activation,
        ys: Shape,
    ) -> Vec<f32> {
        let mut out = vec![0.0; ys.len()];
        for oy in 0..ys.h {
            for ox in 0..ys.w {
                for c in 0..xs.c {
                    let mut s = bias[c];
                    for ky in 0..g.kh {
                        for kx in 0..g.kw {
                            if let (Some(iy), Some(ix)) =
                                (at(oy, g.sh, g.pt, ky, xs.h), at(ox, g.sw, g.pl, kx, xs.w))
                            {
                                s +=
                                    x[(iy * xs.w + ix) * xs.c + c] * w[(ky * g.kw + kx) * xs.c + c];
                            }
                        }
                    }
                    out[(oy * ys.w + ox) * ys.c + c] = act.apply(s);
                }
            }
        }
        out
    }

    pub(crate) fn naive_max_pool(
        x: &[f32],
        xs: Shape,
        g: &Geometry,
        act: Activation,
        ys: Shape,
    ) -> Vec<f32> {
        let mut out = vec![0.0; ys.len()];
        for oy in 0..ys.h {
            for ox in 0..ys.w {
                for c in 0..xs.c {
                    let mut m: Option<f32> = None;
                    for ky in 0..g.kh {
                        for kx in 0..g.kw {
                            if let (Some(iy), Some(ix)) =
                                (at(oy, g.sh, g.pt, ky, xs.h), at(ox, g.sw, g.pl, kx, xs.w))
                            {
                                let v = x[(iy * xs.w + ix) * xs.c + c];
                                // The kernel's rule: a later tap wins only if greater.
                                m = Some(match m {
                                    Some(m) if v > m => v,
                                    Some(m) => m,
                                    None => v,
                                });
                            }
                        }
                    }
                    out[(oy * ys.w + ox) * ys.c + c] = act.apply(m.unwrap_or(0.0));
                }
            }
        }
        out
    }

    pub(crate) fn naive_fc(x: &[f32], w: &[f32], bias: &[f32], act: Activation) -> Vec<f32> {
        bias.iter()
            .enumerate()
            .map(|(o, &b)| {
                let mut s = b;
                for (i, &v) in x.iter().enumerate() {
                    s += v * w[o * x.len() + i];
                }
                act.apply(s)
            })
            .collect()
    }

    fn act_of(k: u8) -> Activation {
        [Activation::None, Activation::Relu, Activation::Relu6][usize::from(k % 3)]
    }

    /// SAME padding as TFLite computes it: (output size, pad before, pad after).
    pub(crate) fn same(n: usize, k: usize, s: usize) -> (usize, usize, usize) {
        let out = n.div_ceil(s);
        let total = ((out - 1) * s + k).saturating_sub(n);
        (out, total / 2, total - total / 2)
    }

    fn geom(xs: Shape, k: usize, s: usize) -> (Geometry, usize, usize) {
        let (oh, pt, pb) = same(xs.h, k, s);
        let (ow, pl, pr) = same(xs.w, k, s);
        let g = Geometry {
            kh: k,
            kw: k,
            sh: s,
            sw: s,
            pt,
            pb,
            pl,
            pr,
        };
        (g, oh, ow)
    }

    #[test]
    fn relu6_clamps_and_sends_nan_to_zero() {
        let a = Activation::Relu6;
        assert_eq!(a.apply(7.5), 6.0);
        assert_eq!(a.apply(6.0), 6.0);
        assert_eq!(a.apply(2.5), 2.5);
        assert_eq!(a.apply(-3.0).to_bits(), 0.0f32.to_bits());
        assert_eq!(a.apply(-0.0).to_bits(), 0.0f32.to_bits());
        assert_eq!(a.apply(f32::NAN), 0.0);
        assert_eq!(Activation::Relu.apply(1e30), 1e30);
        assert_eq!(Activation::Relu.apply(-1e30), 0.0);
        let mut blk = [7.0, -1.0, 3.0, f32::NAN];
        a.apply_block(&mut blk);
        assert_eq!(blk, [6.0, 0.0, 3.0, 0.0]);
    }

    #[test]
    fn taps_stay_inside_the_input() {
        // 224 wide, 3×3 stride 2, SAME: pad 0 before, 1 after; the last output drops tap 2.
        assert_eq!(taps(0, 2, 0, 3, 224), 0..3);
        assert_eq!(taps(111, 2, 0, 3, 224), 0..2);
        // 5×5 stride 1 pad 2: the first output skips taps 0 and 1.
        assert_eq!(taps(0, 1, 2, 5, 7), 2..5);
        assert_eq!(taps(6, 1, 2, 5, 7), 0..3);
    }

    /// Every kernel set's 1×1 convolution against [`naive_conv`], bit for bit.
    fn check_pointwise(
        pixels: usize,
        ic: usize,
        oc: usize,
        act: Activation,
        seed: u64,
    ) -> Result<(), TestCaseError> {
        let xs = Shape {
            h: 1,
            w: pixels,
            c: ic,
        };
        let ys = Shape {
            h: 1,
            w: pixels,
            c: oc,
        };
        let x = values(seed, xs.len());
        let w = values(seed ^ 1, oc * ic);
        let b = values(seed ^ 2, oc);
        let g = Geometry {
            kh: 1,
            kw: 1,
            sh: 1,
            sw: 1,
            pt: 0,
            pb: 0,
            pl: 0,
            pr: 0,
        };
        let want = bits(&naive_conv(&x, xs, &w, &b, &g, act, ys));
        let packed = pack_weights(&w, oc, ic);
        for k in Kernels::available() {
            let mut out = vec![f32::NAN; ys.len()];
            let mut scratch = vec![0.0; pixels.div_ceil(PX_MAX) * PX_MAX * ic];
            pointwise(k, &x, ic, &packed, &b, act, &mut out, &mut scratch);
            prop_assert_eq!(bits(&out), want.clone(), "{:?}", k);
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]
        /// Wide layers: the weights split into several groups of [`WEIGHT_GROUP_BYTES`].
        #[test]
        fn pointwise_in_weight_groups_matches_naive(
            pixels in 1usize..15, ic in 520usize..700, oc in 70usize..130, a in 0u8..3,
            seed in any::<u64>()
        ) {
            prop_assert!(oc.div_ceil(OB) > WEIGHT_GROUP_BYTES / (ic * OB * 4));
            check_pointwise(pixels, ic, oc, act_of(a), seed)?;
        }
    }

    proptest! {
        #[test]
        fn pointwise_matches_naive(
            pixels in 1usize..23, ic in 1usize..40, oc in 1usize..40, a in 0u8..3, seed in any::<u64>()
        ) {
            check_pointwise(pixels, ic, oc, act_of(a), seed)?;
        }

        #[test]
        fn conv2d_matches_naive(
            h in 1usize..9, wd in 1usize..9, ic in 1usize..6, oc in 1usize..20,
            k in prop::sample::select(vec![1usize, 2, 3, 5]), s in 1usize..3,
            a in 0u8..3, seed in any::<u64>()
        ) {
            let xs = Shape { h, w: wd, c: ic };
            let (g, oh, ow) = geom(xs, k, s);
            let ys = Shape { h: oh, w: ow, c: oc };
            let x = values(seed, xs.len());
            let w = values(seed ^ 1, oc * k * k * ic);
            let b = values(seed ^ 2, oc);
            let want = bits(&naive_conv(&x, xs, &w, &b, &g, act_of(a), ys));
            let packed = pack_weights(&w, oc, k * k * ic);
            for kernels in Kernels::available() {
                let mut out = vec![f32::NAN; ys.len()];
                let mut scratch = vec![0.0; PX_MAX * k * k * ic];
                conv2d(kernels, &x, xs, &packed, &b, &g, act_of(a), &mut out, ys, &mut scratch);
                prop_assert_eq!(bits(&out), want.clone(), "{:?}", kernels);
            }
        }

        #[test]
        fn depthwise_matches_naive(
            h in 1usize..10, wd in 1usize..10, c in 1usize..45,
            k in prop::sample::select(vec![1usize, 3, 5, 8]), s in 1usize..3,
            a in 0u8..3, seed in any::<u64>()
        ) {
            let xs = Shape { h, w: wd, c };
            let (g, oh, ow) = geom(xs, k, s);
            let ys = Shape { h: oh, w: ow, c };
            let x = values(seed, xs.len());
            let w = values(seed ^ 1, k * k * c);
            let b = values(seed ^ 2, c);
            let want = bits(&naive_depthwise(&x, xs, &w, &b, &g, act_of(a), ys));
            for kernels in Kernels::available() {
                let mut out = vec![f32::NAN; ys.len()];
                // k = 8 has 64 taps: the plain path.
                depthwise(kernels, &x, xs, &w, &b, &g, act_of(a), &mut out, ys);
                prop_assert_eq!(bits(&out), want.clone(), "{:?}", kernels);
            }
        }

        #[test]
        fn max_pool_matches_naive(
            h in 1usize..10, wd in 1usize..10, c in 1usize..20,
            k in 1usize..4, s in 1usize..3, same_pad in any::<bool>(), a in 0u8..3, seed in any::<u64>()
        ) {
            let xs = Shape { h, w: wd, c };
            let (g, oh, ow) = if same_pad {
                geom(xs, k, s)
            } else {
                let k = k.min(h).min(wd);
                let g = Geometry { kh: k, kw: k, sh: s, sw: s, pt: 0, pb: 0, pl: 0, pr: 0 };
                (g, out_size(h, k, s, 0, 0), out_size(wd, k, s, 0, 0))
            };
            let ys = Shape { h: oh, w: ow, c };
            let x = values(seed, xs.len());
            let mut out = vec![f32::NAN; ys.len()];
            max_pool(&x, xs, &g, act_of(a), &mut out, ys);
            prop_assert_eq!(bits(&out), bits(&naive_max_pool(&x, xs, &g, act_of(a), ys)));
        }

        #[test]
        fn elementwise_and_reductions_match_naive(
            h in 1usize..8, wd in 1usize..8, c in 1usize..30, n_out in 1usize..12,
            a in 0u8..3, seed in any::<u64>()
        ) {
            let xs = Shape { h, w: wd, c };
            let x = values(seed, xs.len());
            let y = values(seed ^ 3, xs.len());
            let mut out = vec![0.0; xs.len()];
            add(&x, &y, act_of(a), &mut out);
            let want: Vec<f32> = x.iter().zip(&y).map(|(p, q)| act_of(a).apply(p + q)).collect();
            prop_assert_eq!(bits(&out), bits(&want));

            let mut m = vec![f32::NAN; c];
            mean(&x, xs, &mut m);
            for (ch, &v) in m.iter().enumerate() {
                let mut s = 0.0f32;
                for p in 0..h * wd {
                    s += x[p * c + ch];
                }
                prop_assert_eq!(v.to_bits(), (s / (h * wd) as f32).to_bits());
            }

            let w = values(seed ^ 4, n_out * xs.len());
            let b = values(seed ^ 5, n_out);
            let mut fc = vec![f32::NAN; n_out];
            fully_connected(&x, &w, &b, act_of(a), &mut fc);
            prop_assert_eq!(bits(&fc), bits(&naive_fc(&x, &w, &b, act_of(a))));

            let mut lg = vec![f32::NAN; xs.len()];
            logistic(&x, &mut lg);
            for (&v, &a) in lg.iter().zip(&x) {
                prop_assert!(v > 0.0 && v < 1.0);
                prop_assert!((f64::from(v) - 1.0 / (1.0 + (-f64::from(a)).exp())).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn logistic_saturates_without_nan() {
        let x = [-1000.0, -88.0, 0.0, 88.0, 1000.0];
        let mut out = [f32::NAN; 5];
        logistic(&x, &mut out);
        assert_eq!(out[0], 0.0);
        assert_eq!(out[2], 0.5);
        assert_eq!(out[4], 1.0);
        assert!(out.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn conv_sums_are_not_reassociated() {
        // 1e8 + 1 - 1e8 in order is 0 in f32 (1 is lost); any regrouping would give 1.
        let x = [1e8f32, 1.0, -1e8];
        let w = [1.0f32, 1.0, 1.0];
        for k in Kernels::available() {
            let mut out = [f32::NAN; PX_MAX];
            let mut scratch = [0.0; PX_MAX * 3];
            let xs8: Vec<f32> = x.iter().cycle().take(3 * PX_MAX).copied().collect();
            let packed = pack_weights(&w, 1, 3);
            pointwise(
                k,
                &xs8,
                3,
                &packed,
                &[0.0],
                Activation::None,
                &mut out,
                &mut scratch,
            );
            assert_eq!(out, [0.0; PX_MAX], "{k:?}");
        }
    }
}
