//! Outer boundary of a blob by Moore-neighbour tracing, and its length.

use super::Plane;
use alloc::vec::Vec;

// Clockwise neighbour order in image coordinates (y down), starting east.
const DIRS: [(i32, i32); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

/// Traces the outer contour of the blob that contains the first non-zero pixel in raster
/// order; pushes its boundary pixels (in order, each once per visit) into `out`.
/// Stops after `max_points` points so a pathological mask cannot loop for long.
pub fn trace_outer_into(mask: &Plane<u8>, out: &mut Vec<(i32, i32)>, max_points: usize) {
    out.clear();
    let Some(first) = mask.data.iter().position(|&v| v != 0) else {
        return;
    };
    let w = mask.width.max(1);
    let start = ((first % w) as i32, (first / w) as i32);
    let on = |x: i32, y: i32| mask.get(x as isize, y as isize).unwrap_or(0) != 0;
    out.push(start);
    // We entered the start pixel scanning from the west, so backtrack direction is west (4).
    let mut cur = start;
    let mut back = 4usize;
    let mut start_dir: Option<usize> = None;
    while out.len() < max_points {
        let mut found = None;
        for k in 1..=8 {
            let d = (back + k) % 8;
            let (dx, dy) = DIRS[d];
            if on(cur.0 + dx, cur.1 + dy) {
                found = Some(d);
                break;
            }
        }
        let Some(d) = found else { return }; // isolated pixel
                                             // Jacob's stopping criterion: back at the start, leaving in the same direction.
        if cur == start {
            match start_dir {
                Some(sd) if sd == d => {
                    out.pop();
                    return;
                }
                None => start_dir = Some(d),
                _ => {}
            }
        }
        let (dx, dy) = DIRS[d];
        cur = (cur.0 + dx, cur.1 + dy);
        out.push(cur);
        // The next search starts just after the pixel we came from.
        back = (d + 5) % 8;
    }
}

/// Length of a closed pixel chain: 1 per edge step, √2 per diagonal step.
#[must_use]
pub fn closed_length(points: &[(i32, i32)]) -> f32 {
    let n = points.len();
    if n < 2 {
        return n as f32;
    }
    let mut straight = 0u32;
    let mut diagonal = 0u32;
    for i in 0..n {
        let a = points[i];
        let b = points[(i + 1) % n];
        if a.0 != b.0 && a.1 != b.1 {
            diagonal += 1;
        } else {
            straight += 1;
        }
    }
    straight as f32 + diagonal as f32 * core::f32::consts::SQRT_2
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn square_contour() {
        let mut m = Plane::default();
        m.reset(5, 5, 0u8);
        for y in 1..4 {
            for x in 1..4 {
                m.set(x, y, 1);
            }
        }
        let mut c = Vec::new();
        trace_outer_into(&m, &mut c, 1000);
        assert_eq!(c.len(), 8, "{c:?}");
        assert!((closed_length(&c) - 8.0).abs() < 1e-6);
    }

    proptest! {
        #[test]
        fn contour_points_lie_on_the_mask_boundary(w in 1usize..10, h in 1usize..10, bits in proptest::collection::vec(0u8..2, 100)) {
            let m = Plane { width: w, height: h, data: bits[..w * h].to_vec() };
            let mut c = Vec::new();
            trace_outer_into(&m, &mut c, 10_000);
            for &(x, y) in &c {
                prop_assert_eq!(m.get(x as isize, y as isize), Some(1));
                // A boundary pixel has a background (or outside) 4-neighbour... or is a
                // thin-diagonal pixel; at least one of its 8 neighbours is background.
                let bg = (-1..=1).any(|dy| (-1..=1).any(|dx| m.get((x + dx) as isize, (y + dy) as isize).unwrap_or(0) == 0));
                prop_assert!(bg);
            }
            prop_assert!(c.len() < 10_000);
        }
    }
}
