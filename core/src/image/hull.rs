//! Convex hull (Andrew's monotone chain) and polygon area.

use alloc::vec::Vec;

fn cross(o: (i32, i32), a: (i32, i32), b: (i32, i32)) -> i64 {
    i64::from(a.0 - o.0) * i64::from(b.1 - o.1) - i64::from(a.1 - o.1) * i64::from(b.0 - o.0)
}

/// Convex hull of `points` in counter-clockwise order (in y-up terms), collinear points
/// dropped. `scratch` is sorted in place; `out` receives the hull.
pub fn convex_hull_into(
    points: &[(i32, i32)],
    scratch: &mut Vec<(i32, i32)>,
    out: &mut Vec<(i32, i32)>,
) {
    out.clear();
    scratch.clear();
    scratch.extend_from_slice(points);
    scratch.sort_unstable();
    scratch.dedup();
    if scratch.len() < 3 {
        out.extend_from_slice(scratch);
        return;
    }
    for &p in scratch.iter() {
        while out.len() >= 2 && cross(out[out.len() - 2], out[out.len() - 1], p) <= 0 {
            out.pop();
        }
        out.push(p);
    }
    let lower_len = out.len() + 1;
    for &p in scratch.iter().rev().skip(1) {
        while out.len() >= lower_len && cross(out[out.len() - 2], out[out.len() - 1], p) <= 0 {
            out.pop();
        }
        out.push(p);
    }
    out.pop();
}

/// Absolute area of a simple polygon (shoelace).
#[must_use]
pub fn polygon_area(poly: &[(i32, i32)]) -> f32 {
    let n = poly.len();
    if n < 3 {
        return 0.0;
    }
    let mut twice: i64 = 0;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        twice += i64::from(a.0) * i64::from(b.1) - i64::from(b.0) * i64::from(a.1);
    }
    twice.unsigned_abs() as f32 / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn square_hull() {
        let pts = [(0, 0), (2, 0), (2, 2), (0, 2), (1, 1), (1, 0)];
        let (mut s, mut h) = (Vec::new(), Vec::new());
        convex_hull_into(&pts, &mut s, &mut h);
        assert_eq!(h.len(), 4);
        assert_eq!(polygon_area(&h), 4.0);
    }

    proptest! {
        #[test]
        fn hull_contains_its_points(pts in proptest::collection::vec((-50i32..50, -50i32..50), 0..60)) {
            let (mut s, mut h) = (Vec::new(), Vec::new());
            convex_hull_into(&pts, &mut s, &mut h);
            if h.len() >= 3 {
                for &p in &pts {
                    for i in 0..h.len() {
                        // Every point is on the inner side of (or on) every hull edge.
                        prop_assert!(cross(h[i], h[(i + 1) % h.len()], p) >= 0);
                    }
                }
            }
        }
    }
}
