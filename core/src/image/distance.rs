//! Exact Euclidean distance transform (Felzenszwalb–Huttenlocher): for every foreground
//! pixel the distance to the nearest background pixel (the border counts as background).

use super::plane::{skip_set, skip_zeros};
use super::Plane;
use alloc::vec::Vec;

const INF: f32 = 1.0e12;

/// Scratch for [`distance_transform_into`], reused across frames.
#[derive(Debug, Clone, Default)]
pub struct DistanceScratch {
    g: Vec<u32>,
    row: Vec<u32>,
    out: Vec<f32>,
    v: Vec<usize>,
    z: Vec<f32>,
    /// Per row: (upper bound of its squared distances, row index), for [`deepest_point`].
    rows: Vec<(u32, u32)>,
    /// Per pixel: an upper bound of its distance, for [`deepest_point`].
    bound: Vec<u32>,
}

/// Lower envelope of the parabolas `(q − p)² + g[p]²` over `g` (Felzenszwalb–Huttenlocher),
/// sampled at every `q` into `out`. `g[p]` = `u32::MAX` marks "no background in this column".
fn envelope(g: &[u32], out: &mut [f32], v: &mut Vec<usize>, z: &mut Vec<f32>) {
    let n = g.len();
    if v.len() < n {
        v.resize(n, 0);
    }
    if z.len() < n + 1 {
        z.resize(n + 1, 0.0);
    }
    let f = |p: usize| -> f32 {
        let d = g[p];
        if d == u32::MAX {
            INF
        } else {
            (d as f32) * (d as f32)
        }
    };
    let mut k = 0usize;
    v[0] = 0;
    z[0] = -INF;
    z[1] = INF;
    for q in 1..n {
        let fq = f(q) + (q * q) as f32;
        loop {
            let p = v[k];
            let sq = (fq - (f(p) + (p * p) as f32)) / (2.0 * (q as f32 - p as f32));
            if sq <= z[k] {
                if k == 0 {
                    v[0] = q;
                    z[0] = -INF;
                    z[1] = INF;
                    break;
                }
                k -= 1;
                continue;
            }
            k += 1;
            v[k] = q;
            z[k] = sq;
            z[k + 1] = INF;
            break;
        }
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate().take(n) {
        while z[k + 1] < q as f32 {
            k += 1;
        }
        let p = v[k];
        let dq = q as f32 - p as f32;
        *o = dq * dq + f(p);
    }
}

/// Per pixel of a non-empty `mask`, the distance to the nearest background pixel in its
/// own column, counting the outside of the plane as background. Two row-major sweeps.
fn column_distances(mask: &Plane<u8>, g: &mut Vec<u32>) {
    let (w, h) = (mask.width, mask.height);
    g.clear();
    g.resize(w * h, 0);
    if w == 0 || h == 0 || mask.data.len() < w * h {
        return;
    }
    // Row by row over zipped slices: no index arithmetic, and the loops vectorise.
    for (d, &m) in g[..w].iter_mut().zip(&mask.data[..w]) {
        *d = u32::from(m != 0);
    }
    for y in 1..h {
        let (done, rest) = g.split_at_mut(y * w);
        let above = &done[(y - 1) * w..];
        let row = &mask.data[y * w..(y + 1) * w];
        for ((d, &up), &m) in rest[..w].iter_mut().zip(above).zip(row) {
            *d = if m == 0 { 0 } else { up + 1 };
        }
    }
    for v in g[(h - 1) * w..].iter_mut() {
        *v = (*v).min(1);
    }
    for y in (0..h.saturating_sub(1)).rev() {
        let (head, below) = g.split_at_mut((y + 1) * w);
        for (d, &down) in head[y * w..].iter_mut().zip(&below[..w]) {
            *d = (*d).min(down + 1);
        }
    }
}

/// The deepest pixel of `mask`: `(index, squared distance)` of the non-zero pixel farthest
/// from the background (the outside counts as background), the first in raster order on
/// ties; `(0, 0.0)` for an empty mask. The same answer as the maximum of
/// [`distance_transform_into`], without the whole field.
///
/// A pixel's squared distance is at most `min(column distance, row distance)²`, since the
/// nearest background pixels in its column and in its row are candidates. Rows are visited
/// by that bound, highest first, and the search stops once no unvisited row can beat the
/// best found: on a hand, the palm rows are visited and most finger and forearm rows not.
pub fn deepest_point(mask: &Plane<u8>, s: &mut DistanceScratch) -> (usize, f32) {
    let (w, h) = (mask.width, mask.height);
    if w == 0 || h == 0 || mask.data.len() < w * h {
        return (0, 0.0);
    }
    column_distances(mask, &mut s.g);
    // Per pixel the bound min(column distance, row distance); per row its maximum.
    s.bound.clear();
    s.bound.resize(w * h, 0);
    s.rows.clear();
    for y in 0..h {
        let row = &mask.data[y * w..(y + 1) * w];
        let g = &s.g[y * w..(y + 1) * w];
        let ub = &mut s.bound[y * w..(y + 1) * w];
        let mut row_bound = 0u32;
        let mut x = 0usize;
        while x < w {
            let start = skip_zeros(row, x);
            let end = skip_set(row, start);
            for k in start..end {
                let across = (k - start + 1).min(end - k) as u32;
                let b = g[k].min(across);
                ub[k] = b;
                row_bound = row_bound.max(b);
            }
            x = end;
        }
        if row_bound > 0 {
            s.rows.push((row_bound * row_bound, y as u32));
        }
    }
    // Highest bound first; ties in row order, so the visiting order is the same everywhere.
    s.rows
        .sort_unstable_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    s.row.clear();
    s.row.resize(w + 2, 0);
    s.out.clear();
    s.out.resize(w + 2, 0.0);
    // Squared distances are integers below 2^24 here, so exact in f32 and u32 alike.
    let mut best = (0usize, 0u32);
    for k in 0..s.rows.len() {
        let (row_bound, y) = s.rows[k];
        if row_bound < best.1 {
            break;
        }
        let y = y as usize;
        let g = &s.g[y * w..(y + 1) * w];
        let ub = &s.bound[y * w..(y + 1) * w];
        // Only pixels whose bound reaches the best can win. Each costs about 2·bound column
        // reads searched directly; when that beats the O(w) envelope, search directly.
        let direct_cost: usize = ub
            .iter()
            .filter(|&&b| b * b >= best.1 && b > 0)
            .map(|&b| 2 * b as usize)
            .sum();
        let consider = |x: usize, d: u32, best: &mut (usize, u32)| {
            let i = y * w + x;
            if d > best.1 || (d == best.1 && d > 0 && i < best.0) {
                *best = (i, d);
            }
        };
        if direct_cost <= 4 * w {
            for (x, &b) in ub.iter().enumerate() {
                if b == 0 || b * b < best.1 {
                    continue;
                }
                // The nearest background is within `b`: search the columns outwards.
                let mut d = b * b;
                let mut dx = 1usize;
                while (dx * dx) < d as usize {
                    let step = (dx * dx) as u32;
                    for p in [x.wrapping_sub(dx), x + dx] {
                        if let Some(&gp) = g.get(p) {
                            d = d.min(step + gp * gp);
                        }
                    }
                    dx += 1;
                }
                consider(x, d, &mut best);
            }
        } else {
            s.row[0] = 0;
            s.row[1..=w].copy_from_slice(g);
            s.row[w + 1] = 0;
            envelope(&s.row, &mut s.out, &mut s.v, &mut s.z);
            for x in 0..w {
                if mask.data[y * w + x] != 0 {
                    consider(x, s.out[x + 1] as u32, &mut best);
                }
            }
        }
    }
    (best.0, best.1 as f32)
}

/// Writes into `dst` the *squared* distance from each non-zero pixel of `mask` to the
/// nearest zero pixel or the outside of the plane; 0 on background.
///
/// Meijster's split: per column, the distance to the nearest background pixel in that column
/// comes from two row-major sweeps (cache-friendly, no division); each row then takes the
/// lower envelope of parabolas over those column distances.
pub fn distance_transform_into(mask: &Plane<u8>, dst: &mut Plane<f32>, s: &mut DistanceScratch) {
    let (w, h) = (mask.width, mask.height);
    dst.reset(w, h, 0.0);
    if w == 0 || h == 0 {
        return;
    }
    column_distances(mask, &mut s.g);
    let g = &s.g;
    // Rows, with a virtual background column at each end (distance 0).
    s.row.clear();
    s.row.resize(w + 2, 0);
    s.out.clear();
    s.out.resize(w + 2, 0.0);
    for y in 0..h {
        let row = &g[y * w..(y + 1) * w];
        if row.iter().all(|&d| d == 0) {
            continue;
        }
        s.row[0] = 0;
        s.row[1..=w].copy_from_slice(row);
        s.row[w + 1] = 0;
        envelope(&s.row, &mut s.out, &mut s.v, &mut s.z);
        for x in 0..w {
            dst.data[y * w + x] = if mask.data[y * w + x] != 0 {
                s.out[x + 1]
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

    /// The reference: the first maximum of the whole field.
    fn first_maximum(m: &Plane<u8>) -> (usize, f32) {
        let mut d = Plane::default();
        distance_transform_into(m, &mut d, &mut DistanceScratch::default());
        let mut want = (0usize, 0.0f32);
        for (i, &v) in d.data.iter().enumerate() {
            if v > want.1 {
                want = (i, v);
            }
        }
        want
    }

    proptest! {
        #[test]
        fn deepest_point_is_the_first_maximum_of_the_field(w in 1usize..24, h in 1usize..24, bits in proptest::collection::vec(0u8..4, 576)) {
            // Three of four pixels set: blobs with holes, thin parts and ties.
            let m = Plane { width: w, height: h, data: bits[..w * h].iter().map(|&b| u8::from(b != 0)).collect() };
            prop_assert_eq!(deepest_point(&m, &mut DistanceScratch::default()), first_maximum(&m));
        }

        #[test]
        fn deepest_point_of_blobs_is_the_first_maximum(w in 8usize..80, h in 8usize..80, discs in proptest::collection::vec((0usize..80, 0usize..80, 1usize..30), 1..5)) {
            // Unions of discs: deep regions, so both the direct search and the envelope run.
            let mut m = Plane::default();
            m.reset(w, h, 0u8);
            for &(cx, cy, r) in &discs {
                for y in 0..h { for x in 0..w {
                    let (dx, dy) = (x as i64 - cx as i64, y as i64 - cy as i64);
                    if dx * dx + dy * dy <= (r * r) as i64 { m.data[y * w + x] = 1; }
                }}
            }
            prop_assert_eq!(deepest_point(&m, &mut DistanceScratch::default()), first_maximum(&m));
        }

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
