//! Exact Euclidean distance transform (Felzenszwalb–Huttenlocher): for every foreground
//! pixel the distance to the nearest background pixel (the border counts as background).

use super::Plane;
use alloc::vec::Vec;

const INF: f32 = 1.0e12;

/// Scratch for [`distance_transform_into`], reused across frames.
#[derive(Debug, Clone, Default)]
pub struct DistanceScratch {
    f: Vec<f32>,
    d: Vec<f32>,
    v: Vec<usize>,
    z: Vec<f32>,
}

// 1-D squared-distance transform of sampled function f (lower envelope of parabolas).
fn dt_1d(s: &mut DistanceScratch, n: usize) {
    let DistanceScratch { f, d, v, z } = s;
    v.clear();
    v.resize(n, 0);
    z.clear();
    z.resize(n + 1, 0.0);
    d.clear();
    d.resize(n, 0.0);
    let mut k = 0usize;
    z[0] = -INF;
    z[1] = INF;
    for q in 1..n {
        loop {
            let p = v[k];
            let sq = ((f[q] + (q * q) as f32) - (f[p] + (p * p) as f32))
                / (2.0 * q as f32 - 2.0 * p as f32);
            if sq <= z[k] && k > 0 {
                k -= 1;
                continue;
            }
            if sq <= z[k] {
                // k == 0: the new parabola replaces the first one.
                v[0] = q;
                z[0] = -INF;
                z[1] = INF;
                break;
            }
            k += 1;
            v[k] = q;
            z[k] = sq;
            z[k + 1] = INF;
            break;
        }
    }
    k = 0;
    for (q, out) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f32 {
            k += 1;
        }
        let p = v[k];
        let dq = q as f32 - p as f32;
        *out = dq * dq + f[p];
    }
}

/// Writes into `dst` the *squared* distance from each non-zero pixel of `mask` to the
/// nearest zero pixel or the outside of the plane; 0 on background.
pub fn distance_transform_into(mask: &Plane<u8>, dst: &mut Plane<f32>, s: &mut DistanceScratch) {
    let (w, h) = (mask.width, mask.height);
    dst.reset(w, h, 0.0);
    if w == 0 || h == 0 {
        return;
    }
    // Columns, with a virtual background row above and below.
    for x in 0..w {
        s.f.clear();
        s.f.push(0.0);
        for y in 0..h {
            s.f.push(if mask.data[y * w + x] != 0 { INF } else { 0.0 });
        }
        s.f.push(0.0);
        dt_1d(s, h + 2);
        for y in 0..h {
            dst.data[y * w + x] = s.d[y + 1];
        }
    }
    // Rows, with virtual background columns.
    for y in 0..h {
        s.f.clear();
        s.f.push(0.0);
        s.f.extend_from_slice(&dst.data[y * w..(y + 1) * w]);
        s.f.push(0.0);
        dt_1d(s, w + 2);
        for x in 0..w {
            dst.data[y * w + x] = if mask.data[y * w + x] != 0 {
                s.d[x + 1]
            } else {
                0.0
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn matches_brute_force_and_is_zero_off_the_blob(w in 1usize..9, h in 1usize..9, bits in proptest::collection::vec(0u8..2, 81)) {
            let m = Plane { width: w, height: h, data: bits[..w * h].to_vec() };
            let mut d = Plane::default();
            let mut s = DistanceScratch::default();
            distance_transform_into(&m, &mut d, &mut s);
            for y in 0..h as i64 { for x in 0..w as i64 {
                let v = d.data[(y as usize) * w + x as usize];
                if m.data[(y as usize) * w + x as usize] == 0 { prop_assert_eq!(v, 0.0); continue; }
                // Brute force over background pixels and the virtual border ring.
                let mut best = i64::MAX;
                for by in -1..=h as i64 { for bx in -1..=w as i64 {
                    let inside = bx >= 0 && by >= 0 && bx < w as i64 && by < h as i64;
                    if inside && m.data[(by as usize) * w + bx as usize] != 0 { continue; }
                    best = best.min((bx - x).pow(2) + (by - y).pow(2));
                }}
                prop_assert_eq!(v, best as f32);
            }}
        }
    }
}
