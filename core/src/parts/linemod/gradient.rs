//! Quantised colour gradients: planar colour, the 2×2 pyramid, integer Sobel, orientation
//! bins, the 3×3 majority filter and the T×T spread.

use alloc::vec::Vec;

use crate::image::plane::Plane;
use crate::image::{ImageView, PixelFormat};

/// A colour image as three planes R, G, B of the same size.
#[derive(Debug, Clone, Default)]
pub(crate) struct Rgb {
    pub(crate) planes: [Plane<u8>; 3],
}

impl Rgb {
    /// Width in pixels.
    pub(crate) fn width(&self) -> usize {
        self.planes[0].width
    }

    /// Height in pixels.
    pub(crate) fn height(&self) -> usize {
        self.planes[0].height
    }

    /// Copies `view` into the planes (any pixel format), reusing their allocations.
    pub(crate) fn load(&mut self, view: ImageView<'_>) {
        let (w, h) = (view.width() as usize, view.height() as usize);
        for p in &mut self.planes {
            resize(p, w, h);
        }
        let [r, g, b] = &mut self.planes;
        let rows = r
            .data
            .chunks_exact_mut(w.max(1))
            .zip(g.data.chunks_exact_mut(w.max(1)))
            .zip(b.data.chunks_exact_mut(w.max(1)));
        for (y, ((rr, gr), br)) in rows.enumerate() {
            let src = view.row(y as u32);
            let px = rr.iter_mut().zip(gr.iter_mut()).zip(br.iter_mut());
            match view.format() {
                PixelFormat::Rgb8 => {
                    for (((r, g), b), p) in px.zip(src.chunks_exact(3)) {
                        (*r, *g, *b) = (p[0], p[1], p[2]);
                    }
                }
                PixelFormat::Rgba8 => {
                    for (((r, g), b), p) in px.zip(src.chunks_exact(4)) {
                        (*r, *g, *b) = (p[0], p[1], p[2]);
                    }
                }
                PixelFormat::Bgra8 => {
                    for (((r, g), b), p) in px.zip(src.chunks_exact(4)) {
                        (*r, *g, *b) = (p[2], p[1], p[0]);
                    }
                }
                PixelFormat::Yuyv => {
                    for (x, ((r, g), b)) in px.enumerate() {
                        [*r, *g, *b] = view.rgb(x as u32, y as u32);
                    }
                }
            }
        }
    }

    /// The next pyramid level: ⌈w/2⌉ × ⌈h/2⌉, each pixel the rounded mean of a 2×2 block
    /// (the last row or column repeated where the size is odd).
    pub(crate) fn half_into(&self, out: &mut Rgb) {
        for (src, dst) in self.planes.iter().zip(out.planes.iter_mut()) {
            half_plane(src, dst, |a, b, c, d| {
                ((u16::from(a) + u16::from(b) + u16::from(c) + u16::from(d) + 2) / 4) as u8
            });
        }
    }
}

impl Rgb {
    /// Smooths every plane in place with the 5×5 binomial kernel [1 4 6 4 1]²/256
    /// (borders replicated), in integers: the noise OpenCV's Gaussian 7×7 removes.
    pub(crate) fn smooth(&mut self, s: &mut SmoothScratch) {
        for p in &mut self.planes {
            smooth_plane(p, s);
        }
    }
}

/// Buffers of [`Rgb::smooth`].
#[derive(Debug, Clone, Default)]
pub(crate) struct SmoothScratch {
    /// One row padded by two on each side.
    padded: Vec<u16>,
    /// The horizontal pass.
    horizontal: Plane<u16>,
}

fn smooth_plane(p: &mut Plane<u8>, s: &mut SmoothScratch) {
    let (w, h) = (p.width, p.height);
    if w == 0 || h == 0 {
        return;
    }
    resize(&mut s.horizontal, w, h);
    s.padded.clear();
    s.padded.resize(w + 4, 0);
    for (src, dst) in p
        .data
        .chunks_exact(w)
        .zip(s.horizontal.data.chunks_exact_mut(w))
    {
        for (d, &v) in s.padded.iter_mut().skip(2).zip(src) {
            *d = u16::from(v);
        }
        let (first, last) = (src.first().copied(), src.last().copied());
        if let ([a, b, .., c, d], Some(first), Some(last)) = (s.padded.as_mut_slice(), first, last)
        {
            (*a, *b, *c, *d) = (first.into(), first.into(), last.into(), last.into());
        }
        let taps = s.padded.windows(5);
        for (d, t) in dst.iter_mut().zip(taps) {
            *d = t[0] + 4 * t[1] + 6 * t[2] + 4 * t[3] + t[4];
        }
    }
    for (y, dst) in p.data.chunks_exact_mut(w).enumerate() {
        let r = |dy: isize| {
            row(
                &s.horizontal,
                (y as isize + dy).clamp(0, h as isize - 1) as usize,
            )
        };
        let (a, b, c, d, e) = (r(-2), r(-1), r(0), r(1), r(2));
        let rows = a.iter().zip(b).zip(c.iter().zip(d)).zip(e);
        for (o, (((&a, &b), (&c, &d)), &e)) in dst.iter_mut().zip(rows) {
            // At most 16 · 4080 + 128 < 2¹⁶.
            *o = ((a + 4 * b + 6 * c + 4 * d + e + 128) >> 8) as u8;
        }
    }
}

/// Levels 0 and 1 of `view` into `levels`: the frame, and its 2×2 means; each smoothed if
/// `smooth`.
pub(crate) fn pyramid(
    view: ImageView<'_>,
    smooth: bool,
    levels: &mut [Rgb; 2],
    s: &mut SmoothScratch,
) {
    let [l0, l1] = levels;
    l0.load(view);
    l0.half_into(l1);
    if smooth {
        l0.smooth(s);
        l1.smooth(s);
    }
}

/// Halves `src` into `dst` by `f` over each 2×2 block (edges repeated on odd sizes).
pub(crate) fn half_plane(src: &Plane<u8>, dst: &mut Plane<u8>, f: impl Fn(u8, u8, u8, u8) -> u8) {
    let (w, h) = (src.width, src.height);
    let (w2, h2) = (w.div_ceil(2), h.div_ceil(2));
    resize(dst, w2, h2);
    if w == 0 || h == 0 {
        return;
    }
    for (y2, out) in dst.data.chunks_exact_mut(w2).enumerate() {
        let r0 = row(src, 2 * y2);
        let r1 = row(src, (2 * y2 + 1).min(h - 1));
        let pairs = r0.chunks_exact(2).zip(r1.chunks_exact(2));
        for (o, (a, b)) in out.iter_mut().zip(pairs) {
            *o = f(a[0], a[1], b[0], b[1]);
        }
        if w % 2 == 1 {
            let (a, b) = (r0.last().copied(), r1.last().copied());
            if let (Some(o), Some(a), Some(b)) = (out.last_mut(), a, b) {
                *o = f(a, a, b, b);
            }
        }
    }
}

/// Sizes `p` to `w × h`, filling it with zeros only when the size changes: every caller
/// overwrites all values, or leaves some never written (padding), which then stay zero.
/// Saves clearing megabytes per frame.
pub(crate) fn resize<T: Copy + Default>(p: &mut Plane<T>, w: usize, h: usize) {
    if p.width != w || p.height != h || p.data.len() != w * h {
        p.reset(w, h, T::default());
    }
}

/// Row `y` of a plane (empty past the end).
#[inline]
pub(crate) fn row<T>(p: &Plane<T>, y: usize) -> &[T] {
    p.data.get(y * p.width..(y + 1) * p.width).unwrap_or(&[])
}

/// `tan(22.5°)` in 16.16 fixed point (27 145.8 rounded).
pub(crate) const TAN_22_5: i32 = 27_146;
/// `tan(67.5°)` in 16.16 fixed point (158 217.2 rounded).
pub(crate) const TAN_67_5: i32 = 158_217;

/// The orientation bin 0..8 of gradient (dx, dy): bin b covers [22.5·b°, 22.5·(b+1)°) of the
/// direction folded into [0°, 180°) (y down, so 90° points down the image). Integer
/// comparisons against fixed-point tangents, no `atan2`; exact for |dx|, |dy| < 2¹⁴.
#[inline]
#[must_use]
pub(crate) fn orientation_bin(dx: i32, dy: i32) -> u8 {
    // Branch-free (selects only), so that the per-row loop vectorises.
    let flip = (dy < 0) | ((dy == 0) & (dx < 0));
    let (dx, dy) = if flip { (-dx, -dy) } else { (dx, dy) };
    let ax = dx.abs();
    let ys = dy << 16;
    let (a1, a3) = (ax * TAN_22_5, ax * TAN_67_5);
    // Angle in [0°, 90°): each boundary the gradient lies below lowers the bin from 3.
    let right = 3 - ((ys < a1) as i32 + (dy < ax) as i32 + (ys < a3) as i32);
    // Angle in [90°, 180°): 180° − angle below each boundary raises the bin from 4.
    let left = 4 + ((ys <= a1) as i32 + (dy <= ax) as i32 + (ys <= a3) as i32);
    (if dx > 0 { right } else { left }) as u8
}

/// Row buffers of the gradient pass, kept between frames.
#[derive(Debug, Clone, Default)]
pub(crate) struct GradientScratch {
    /// Vertical smoothing `u + 2m + d` of the current channel, padded by one each side.
    vs: Vec<i16>,
    /// Vertical difference `d − u`, padded likewise.
    vd: Vec<i16>,
    dx: Vec<i16>,
    dy: Vec<i16>,
    mag: Vec<i32>,
    /// Of the channel with the largest magnitude so far: dx, dy, magnitude².
    best_d: [Vec<i16>; 2],
    best_mag: Vec<i32>,
    /// Unfiltered orientation bitmask (`1 << bin`, 0 for a zero gradient).
    raw: Plane<u8>,
    /// 1 where the magnitude² exceeds the weak threshold².
    strong: Plane<u8>,
    /// `raw` expanded to one vote counter per nibble.
    votes: [Vec<u32>; 3],
    /// Vertical sums of `votes`, padded by one each side.
    vsum: Vec<u32>,
}

/// Quantised, majority-filtered orientations of `rgb` into `out` (`1 << bin`, 0 for none):
/// per pixel the colour channel with the largest Sobel magnitude² decides; pixels whose
/// magnitude² is at most `weak²` get none, and the others keep the orientation that holds at
/// least 5 of the 9 votes of their 3×3 neighbourhood (OpenCV's hysteresis), else none.
/// With `mag`, also stores each pixel's largest magnitude².
pub(crate) fn quantised_orientations(
    rgb: &Rgb,
    weak: u32,
    s: &mut GradientScratch,
    out: &mut Plane<u8>,
    mut mag: Option<&mut Plane<u32>>,
) {
    let (w, h) = (rgb.width(), rgb.height());
    // Magnitudes² stay below 2²² (|dx|, |dy| ≤ 1020), so a larger threshold never passes.
    let weak_sq = weak.min(4096).pow(2) as i32;
    resize(&mut s.raw, w, h);
    resize(&mut s.strong, w, h);
    if let Some(m) = mag.as_deref_mut() {
        resize(m, w, h);
    }
    for v in [&mut s.vs, &mut s.vd] {
        v.clear();
        v.resize(w + 2, 0);
    }
    for v in [&mut s.dx, &mut s.dy] {
        v.clear();
        v.resize(w, 0);
    }
    s.mag.clear();
    s.mag.resize(w, 0);
    for v in &mut s.best_d {
        v.clear();
        v.resize(w, 0);
    }
    s.best_mag.clear();
    s.best_mag.resize(w, 0);
    if w == 0 || h == 0 {
        resize(out, w, h);
        return;
    }
    for y in 0..h {
        for (c, plane) in rgb.planes.iter().enumerate() {
            sobel_row(plane, y, s);
            let ([bdx, bdy], bmag) = (&mut s.best_d, &mut s.best_mag);
            if c == 0 {
                bdx.copy_from_slice(&s.dx);
                bdy.copy_from_slice(&s.dy);
                bmag.copy_from_slice(&s.mag);
                continue;
            }
            let cols = bdx.iter_mut().zip(bdy.iter_mut()).zip(bmag.iter_mut());
            let new = s.dx.iter().zip(&s.dy).zip(&s.mag);
            for (((bx, by), bm), ((&dx, &dy), &m)) in cols.zip(new) {
                // All ones where this channel is stronger: masks rather than branches.
                let take = -i32::from(m > *bm);
                let t16 = take as i16;
                *bx = (dx & t16) | (*bx & !t16);
                *by = (dy & t16) | (*by & !t16);
                *bm = (m & take) | (*bm & !take);
            }
        }
        let raw = s.raw.data.chunks_exact_mut(w).nth(y).unwrap_or(&mut []);
        let strong = s.strong.data.chunks_exact_mut(w).nth(y).unwrap_or(&mut []);
        let ([bdx, bdy], bmag) = (&s.best_d, &s.best_mag);
        let px = raw.iter_mut().zip(strong.iter_mut());
        for ((r, st), ((&dx, &dy), &m)) in px.zip(bdx.iter().zip(bdy).zip(bmag)) {
            let bit = 1u32 << orientation_bin(dx.into(), dy.into());
            *r = if m > 0 { bit as u8 } else { 0 };
            *st = u8::from(m > weak_sq);
        }
        if let Some(m) = mag.as_deref_mut() {
            let dst = m.data.chunks_exact_mut(w).nth(y).unwrap_or(&mut []);
            for (d, &v) in dst.iter_mut().zip(bmag.iter()) {
                *d = v as u32;
            }
        }
    }
    majority(s, out);
}

/// `v[k..k + w]`, empty if `v` is shorter.
#[inline(always)]
fn shifted<T>(v: &[T], k: usize, w: usize) -> &[T] {
    v.get(k..k + w).unwrap_or(&[])
}

/// Sobel dx, dy and magnitude² of row `y` of `p` (borders replicated) into `s.dx/dy/mag`,
/// in `i16` lanes (|dx|, |dy| ≤ 4 · 255) but for the magnitude².
fn sobel_row(p: &Plane<u8>, y: usize, s: &mut GradientScratch) {
    let w = p.width;
    let up = row(p, y.saturating_sub(1));
    let mid = row(p, y);
    let dn = row(p, (y + 1).min(p.height - 1));
    let inner = s.vs.iter_mut().skip(1).zip(s.vd.iter_mut().skip(1));
    for ((vs, vd), ((&u, &m), &d)) in inner.zip(up.iter().zip(mid).zip(dn)) {
        let (u, m, d) = (i16::from(u), i16::from(m), i16::from(d));
        *vs = u + 2 * m + d;
        *vd = d - u;
    }
    for v in [&mut s.vs, &mut s.vd] {
        let (first, last) = (v.get(1).copied(), v.get(w).copied());
        if let (Some(f), Some(l)) = (first, last) {
            if let Some(p) = v.first_mut() {
                *p = f;
            }
            if let Some(p) = v.last_mut() {
                *p = l;
            }
        }
    }
    let (vl, vr) = (shifted(&s.vs, 0, w), shifted(&s.vs, 2, w));
    let (dl, dm, dr) = (
        shifted(&s.vd, 0, w),
        shifted(&s.vd, 1, w),
        shifted(&s.vd, 2, w),
    );
    let out = s.dx.iter_mut().zip(s.dy.iter_mut()).zip(s.mag.iter_mut());
    let taps = vl.iter().zip(vr).zip(dl.iter().zip(dm).zip(dr));
    for (((dx, dy), mag), ((&l, &r), ((&a, &b), &c))) in out.zip(taps) {
        *dx = r - l;
        *dy = a + 2 * b + c;
        let (x, y) = (i32::from(*dx), i32::from(*dy));
        *mag = x * x + y * y;
    }
}

/// Moves bit i of a byte to bit 4·i: one 4-bit vote counter per orientation.
#[inline(always)]
fn to_nibbles(m: u8) -> u32 {
    let x = u32::from(m);
    let x = (x | (x << 12)) & 0x000F_000F;
    let x = (x | (x << 6)) & 0x0303_0303;
    (x | (x << 3)) & 0x1111_1111
}

/// The inverse of [`to_nibbles`] on bits 4·i.
#[inline(always)]
fn from_nibbles(x: u32) -> u8 {
    let x = x & 0x1111_1111;
    let x = (x | (x >> 3)) & 0x0303_0303;
    let x = (x | (x >> 6)) & 0x000F_000F;
    ((x | (x >> 12)) & 0xFF) as u8
}

/// The 3×3 majority filter of `s.raw` (gated by `s.strong`) into `out`. Votes of the nine
/// neighbours (those inside the image) are summed as eight nibble counters in one `u32`
/// (at most 9 in all, so no carries); adding 3 to every nibble sets its top bit exactly
/// where the count is at least 5, and at most one orientation can reach 5 of 9, so the
/// flags folded back into a byte are that orientation's bitmask.
fn majority(s: &mut GradientScratch, out: &mut Plane<u8>) {
    let (w, h) = (s.raw.width, s.raw.height);
    resize(out, w, h);
    // Vote rows y − 1, y, y + 1 (zeros outside the image), rotated as y advances: three
    // rows stay in the L1 cache where a whole plane of u32 would not.
    for v in &mut s.votes {
        v.clear();
        v.resize(w, 0);
    }
    expand_votes(row(&s.raw, 0), &mut s.votes[1]);
    s.vsum.clear();
    s.vsum.resize(w + 2, 0);
    for y in 0..h {
        let next = if y + 1 < h { row(&s.raw, y + 1) } else { &[] };
        expand_votes(next, &mut s.votes[2]);
        let [up, mid, dn] = &s.votes;
        let cols = up.iter().zip(mid).zip(dn);
        for (v, ((&a, &b), &c)) in s.vsum.iter_mut().skip(1).zip(cols) {
            *v = a + b + c;
        }
        let (l, m, r) = (
            shifted(&s.vsum, 0, w),
            shifted(&s.vsum, 1, w),
            shifted(&s.vsum, 2, w),
        );
        let dst = out.data.chunks_exact_mut(w).nth(y).unwrap_or(&mut []);
        let strong = row(&s.strong, y);
        for ((o, &st), ((&l, &m), &r)) in dst.iter_mut().zip(strong).zip(l.iter().zip(m).zip(r)) {
            let flags = (l + m + r + 0x3333_3333) & 0x8888_8888;
            *o = from_nibbles(flags >> 3) & st.wrapping_neg();
        }
        s.votes.rotate_left(1);
    }
}

/// `dst[x] = to_nibbles(raw[x])`; zeros where `raw` is shorter (rows outside the image).
fn expand_votes(raw: &[u8], dst: &mut [u32]) {
    dst.fill(0);
    for (v, &r) in dst.iter_mut().zip(raw) {
        *v = to_nibbles(r);
    }
}

/// `out(x, y)` = OR of `src` over the `t × t` block whose top-left is (x, y), clipped to
/// the image (OpenCV's `spread`); separable: a horizontal pass into `tmp`, then vertical.
pub(crate) fn spread(src: &Plane<u8>, t: usize, tmp: &mut Plane<u8>, out: &mut Plane<u8>) {
    let (w, h) = (src.width, src.height);
    resize(tmp, w, h);
    resize(out, w, h);
    if w == 0 {
        return;
    }
    for (dst, s) in tmp.data.chunks_exact_mut(w).zip(src.data.chunks_exact(w)) {
        dst.copy_from_slice(s);
        for j in 1..t {
            for (d, &v) in dst.iter_mut().zip(s.iter().skip(j)) {
                *d |= v;
            }
        }
    }
    for (y, dst) in out.data.chunks_exact_mut(w).enumerate() {
        dst.copy_from_slice(row(tmp, y));
        for i in 1..t.min(h - y) {
            for (d, &v) in dst.iter_mut().zip(row(tmp, y + i)) {
                *d |= v;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn each_bin_centre_and_its_opposite_fall_in_that_bin() {
        for b in 0..8u8 {
            let a = (11.25 + 22.5 * f64::from(b)).to_radians();
            let (dx, dy) = (
                (1000.0 * a.cos()).round() as i32,
                (1000.0 * a.sin()).round() as i32,
            );
            assert_eq!(orientation_bin(dx, dy), b, "centre of bin {b}");
            assert_eq!(orientation_bin(-dx, -dy), b, "opposite of bin {b}'s centre");
        }
    }

    #[test]
    fn axes_and_boundaries_fold_as_documented() {
        assert_eq!(orientation_bin(5, 0), 0);
        assert_eq!(orientation_bin(-5, 0), 0, "dy = 0, dx < 0 folds to 0°");
        assert_eq!(orientation_bin(0, 5), 4, "90° starts bin 4");
        assert_eq!(orientation_bin(0, -5), 4);
        assert_eq!(orientation_bin(7, 7), 2, "45° starts bin 2");
        assert_eq!(orientation_bin(-7, 7), 6, "135° starts bin 6");
        assert_eq!(orientation_bin(100, 1), 0);
        assert_eq!(orientation_bin(-100, 1), 7);
    }

    proptest! {
        #[test]
        fn bins_agree_with_atan2_away_from_boundaries(dx in -1020i32..=1020, dy in -1020i32..=1020) {
            prop_assume!(dx != 0 || dy != 0);
            let mut a = f64::from(dy).atan2(f64::from(dx)).to_degrees();
            if a < 0.0 { a += 180.0; }
            if a >= 180.0 { a -= 180.0; }
            let f = a / 22.5;
            prop_assume!((f - f.round()).abs() > 1e-3);
            prop_assert_eq!(orientation_bin(dx, dy), (f.floor() as u8) % 8);
        }

        #[test]
        fn spread_is_the_or_over_the_block(
            w in 1usize..20, h in 1usize..20, t in 1usize..9,
            seed in proptest::collection::vec(0u8..=255, 400),
        ) {
            let src = Plane { width: w, height: h, data: seed[..w * h].to_vec() };
            let (mut tmp, mut out) = (Plane::default(), Plane::default());
            spread(&src, t, &mut tmp, &mut out);
            for y in 0..h {
                for x in 0..w {
                    let mut v = 0;
                    for yy in y..(y + t).min(h) {
                        for xx in x..(x + t).min(w) {
                            v |= src.data[yy * w + xx];
                        }
                    }
                    prop_assert_eq!(out.data[y * w + x], v, "at ({}, {})", x, y);
                }
            }
        }

        #[test]
        fn majority_matches_a_vote_count(
            w in 1usize..12, h in 1usize..12,
            bins in proptest::collection::vec(0u8..9, 144),
            strong in proptest::collection::vec(0u8..2, 144),
        ) {
            let mut s = GradientScratch::default();
            let raw: std::vec::Vec<u8> = bins[..w * h].iter().map(|&b| if b == 8 { 0 } else { 1 << b }).collect();
            s.raw = Plane { width: w, height: h, data: raw.clone() };
            s.strong = Plane { width: w, height: h, data: strong[..w * h].to_vec() };
            let mut out = Plane::default();
            majority(&mut s, &mut out);
            for y in 0..h as isize {
                for x in 0..w as isize {
                    let mut count = [0; 8];
                    for yy in y - 1..=y + 1 {
                        for xx in x - 1..=x + 1 {
                            if let Some(v) = s.raw.get(xx, yy) {
                                if v != 0 { count[v.trailing_zeros() as usize] += 1; }
                            }
                        }
                    }
                    let win = (0..8).find(|&b| count[b] >= 5);
                    let want = match win { Some(b) if s.strong.get(x, y) == Some(1) => 1u8 << b, _ => 0 };
                    prop_assert_eq!(out.get(x, y), Some(want));
                }
            }
        }
    }

    #[test]
    fn a_vertical_edge_gives_horizontal_gradients_along_it() {
        let (w, h) = (9, 7);
        let mut rgb = Rgb::default();
        for (c, p) in rgb.planes.iter_mut().enumerate() {
            p.reset(w, h, 0);
            for y in 0..h {
                for x in 5..w {
                    p.data[y * w + x] = 100 + c as u8;
                }
            }
        }
        let mut out = Plane::default();
        let mut mag = Plane::default();
        quantised_orientations(
            &rgb,
            10,
            &mut GradientScratch::default(),
            &mut out,
            Some(&mut mag),
        );
        // Corner pixels see only 4 of the 6 votes (image edges do not vote).
        assert_eq!(out.data[4], 0);
        for y in 1..h - 1 {
            assert_eq!(out.data[y * w + 4], 1, "row {y} left of the edge");
            assert_eq!(out.data[y * w + 5], 1, "row {y} right of the edge");
            assert_eq!(out.data[y * w + 2], 0);
            // Blue (102) has the largest step: 4 × 102.
            assert_eq!(mag.data[y * w + 4], 408 * 408);
        }
    }
}
