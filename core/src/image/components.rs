//! Connected components of a binary mask, labelled run by run (far fewer unions than pixel
//! labelling), with area, bounding box and centroid per component.

use super::plane::{skip_set, skip_zeros};
use super::Plane;
use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

/// A horizontal run of foreground pixels `[x0, x1)` on row `y`, with its component index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    /// Row.
    pub y: u32,
    /// First column.
    pub x0: u32,
    /// One past the last column.
    pub x1: u32,
    /// Index into [`Components::stats`] once labelling is done.
    pub component: u32,
}

/// Which neighbours join pixels into one component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Connectivity {
    /// Edge neighbours only.
    Four,
    /// Edge and corner neighbours.
    Eight,
}

/// Summary of one component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ComponentStats {
    /// Number of pixels.
    pub area: u32,
    /// Leftmost column.
    pub x_min: u32,
    /// Topmost row.
    pub y_min: u32,
    /// Rightmost column (inclusive).
    pub x_max: u32,
    /// Bottom row (inclusive).
    pub y_max: u32,
    /// Σ x over its pixels.
    pub sum_x: u64,
    /// Σ y over its pixels.
    pub sum_y: u64,
}

impl ComponentStats {
    /// Bounding-box width.
    #[must_use]
    pub fn box_width(&self) -> u32 {
        self.x_max - self.x_min + 1
    }
    /// Bounding-box height.
    #[must_use]
    pub fn box_height(&self) -> u32 {
        self.y_max - self.y_min + 1
    }
}

/// Reusable labelling state: runs, union-find forest and per-component statistics.
#[derive(Debug, Clone, Default)]
pub struct Components {
    /// All runs of the mask, in row order, labelled with their component.
    pub runs: Vec<Run>,
    /// One entry per component.
    pub stats: Vec<ComponentStats>,
    parent: Vec<u32>,
    remap: Vec<u32>,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    let mut root = i;
    while let Some(&p) = parent.get(root as usize) {
        if p == root {
            break;
        }
        root = p;
    }
    while let Some(&p) = parent.get(i as usize) {
        if p == root {
            break;
        }
        parent[i as usize] = root;
        i = p;
    }
    root
}

impl Components {
    /// Labels the pixels of `mask` that are non-zero.
    pub fn label(&mut self, mask: &Plane<u8>, connectivity: Connectivity) {
        self.runs.clear();
        self.stats.clear();
        self.parent.clear();
        let w = mask.width;
        let slack = u32::from(connectivity == Connectivity::Eight);
        let mut prev_start = 0usize;
        for (y, row) in mask
            .data
            .chunks_exact(w.max(1))
            .enumerate()
            .take(mask.height)
        {
            let row_start = self.runs.len();
            let mut x = 0usize;
            while x < w {
                x = skip_zeros(row, x);
                if x >= w {
                    break;
                }
                let x0 = x;
                x = skip_set(row, x);
                let id = self.runs.len() as u32;
                self.runs.push(Run {
                    y: y as u32,
                    x0: x0 as u32,
                    x1: x as u32,
                    component: id,
                });
                self.parent.push(id);
                // Join with overlapping runs of the previous row.
                for j in prev_start..row_start {
                    let p = self.runs[j];
                    if p.x1 + slack <= x0 as u32 {
                        continue;
                    }
                    if p.x0 >= x as u32 + slack {
                        break;
                    }
                    let a = find(&mut self.parent, id);
                    let b = find(&mut self.parent, j as u32);
                    if a != b {
                        // The smaller index becomes the root so labels follow raster order.
                        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                        self.parent[hi as usize] = lo;
                    }
                }
            }
            prev_start = row_start;
        }
        // Compact roots into component indices and accumulate statistics.
        self.remap.clear();
        self.remap.resize(self.runs.len(), u32::MAX);
        for i in 0..self.runs.len() {
            let root = find(&mut self.parent, i as u32) as usize;
            let comp = if self.remap[root] == u32::MAX {
                self.remap[root] = self.stats.len() as u32;
                let r = self.runs[i];
                self.stats.push(ComponentStats {
                    x_min: r.x0,
                    y_min: r.y,
                    x_max: r.x1 - 1,
                    y_max: r.y,
                    ..Default::default()
                });
                self.remap[root]
            } else {
                self.remap[root]
            };
            let r = &mut self.runs[i];
            r.component = comp;
            let s = &mut self.stats[comp as usize];
            let len = r.x1 - r.x0;
            s.area += len;
            s.x_min = s.x_min.min(r.x0);
            s.x_max = s.x_max.max(r.x1 - 1);
            s.y_max = s.y_max.max(r.y);
            s.sum_y += u64::from(r.y) * u64::from(len);
            // Σx over [x0, x1) = len·(x0 + x1 − 1)/2.
            s.sum_x += u64::from(len) * u64::from(r.x0 + r.x1 - 1) / 2;
        }
    }

    /// Writes `value` into `dst` (a plane covering the component's bounding box, offset by
    /// `(ox, oy)`) for every pixel of component `c`.
    pub fn rasterise(&self, c: u32, ox: u32, oy: u32, dst: &mut Plane<u8>, value: u8) {
        for r in self.runs.iter().filter(|r| r.component == c) {
            if r.y < oy || r.x1 <= ox {
                continue;
            }
            let y = (r.y - oy) as usize;
            if y >= dst.height {
                continue;
            }
            let x0 = (r.x0.max(ox) - ox) as usize;
            let x1 = ((r.x1 - ox) as usize).min(dst.width);
            if let Some(row) = dst.data.get_mut(y * dst.width + x0..y * dst.width + x1) {
                row.fill(value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use proptest::prelude::*;

    fn plane(w: usize, h: usize, bits: &[u8]) -> Plane<u8> {
        Plane {
            width: w,
            height: h,
            data: bits.to_vec(),
        }
    }

    #[test]
    fn diagonal_joins_only_with_eight() {
        let m = plane(3, 3, &[1, 0, 0, 0, 1, 0, 0, 0, 1]);
        let mut c = Components::default();
        c.label(&m, Connectivity::Eight);
        assert_eq!(c.stats.len(), 1);
        assert_eq!(c.stats[0].area, 3);
        c.label(&m, Connectivity::Four);
        assert_eq!(c.stats.len(), 3);
    }

    #[test]
    fn u_shape_merges_late() {
        let m = plane(5, 3, &[1, 0, 0, 0, 1, 1, 0, 0, 0, 1, 1, 1, 1, 1, 1]);
        let mut c = Components::default();
        c.label(&m, Connectivity::Four);
        assert_eq!(c.stats.len(), 1);
        let s = c.stats[0];
        assert_eq!(
            (s.area, s.x_min, s.x_max, s.y_min, s.y_max),
            (9, 0, 4, 0, 2)
        );
    }

    /// Reference: flood fill per pixel.
    fn flood_count(m: &Plane<u8>, eight: bool) -> usize {
        let mut seen = std::vec![false; m.data.len()];
        let mut n = 0;
        for i in 0..m.data.len() {
            if m.data[i] == 0 || seen[i] {
                continue;
            }
            n += 1;
            let mut stack = std::vec![i];
            seen[i] = true;
            while let Some(p) = stack.pop() {
                let (x, y) = ((p % m.width) as isize, (p / m.width) as isize);
                for dy in -1..=1isize {
                    for dx in -1..=1isize {
                        if (dx == 0 && dy == 0) || (!eight && dx != 0 && dy != 0) {
                            continue;
                        }
                        if m.get(x + dx, y + dy).unwrap_or(0) != 0 {
                            let q = ((y + dy) as usize) * m.width + (x + dx) as usize;
                            if !seen[q] {
                                seen[q] = true;
                                stack.push(q);
                            }
                        }
                    }
                }
            }
        }
        n
    }

    proptest! {
        #[test]
        fn matches_flood_fill_and_areas_sum(w in 1usize..12, h in 1usize..12, seed in proptest::collection::vec(0u8..2, 144)) {
            let m = plane(w, h, &seed[..w * h]);
            let mut c = Components::default();
            for (conn, eight) in [(Connectivity::Four, false), (Connectivity::Eight, true)] {
                c.label(&m, conn);
                prop_assert_eq!(c.stats.len(), flood_count(&m, eight));
                let total: u32 = c.stats.iter().map(|s| s.area).sum();
                prop_assert_eq!(total as usize, m.data.iter().filter(|&&v| v != 0).count());
            }
            // 8-connectivity never has more components than 4-connectivity.
            c.label(&m, Connectivity::Four);
            let four = c.stats.len();
            c.label(&m, Connectivity::Eight);
            prop_assert!(c.stats.len() <= four);
        }
    }
}
