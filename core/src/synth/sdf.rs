//! 2-D signed distance functions (negative inside, in pixels) for the analytic shapes the
//! renderer draws, and their bounding boxes. Only `+ - * /` and `libm` are used, so every
//! target computes the same distances.

use libm::sqrtf;

/// A 2-D point or vector in image pixels (x right, y down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct V2 {
    pub(crate) x: f32,
    pub(crate) y: f32,
}

pub(crate) const fn v2(x: f32, y: f32) -> V2 {
    V2 { x, y }
}

impl V2 {
    pub(crate) fn add(self, o: V2) -> V2 {
        v2(self.x + o.x, self.y + o.y)
    }
    pub(crate) fn sub(self, o: V2) -> V2 {
        v2(self.x - o.x, self.y - o.y)
    }
    pub(crate) fn scale(self, k: f32) -> V2 {
        v2(self.x * k, self.y * k)
    }
    pub(crate) fn dot(self, o: V2) -> f32 {
        self.x * o.x + self.y * o.y
    }
    pub(crate) fn cross(self, o: V2) -> f32 {
        self.x * o.y - self.y * o.x
    }
    pub(crate) fn len(self) -> f32 {
        sqrtf(self.dot(self))
    }
}

/// Axis-aligned box `[xmin, ymin, xmax, ymax]` in pixels.
pub(crate) type Bbox = [f32; 4];

pub(crate) const EMPTY_BOX: Bbox = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];

pub(crate) fn box_union(a: Bbox, b: Bbox) -> Bbox {
    [
        a[0].min(b[0]),
        a[1].min(b[1]),
        a[2].max(b[2]),
        a[3].max(b[3]),
    ]
}

pub(crate) fn box_grow(a: Bbox, m: f32) -> Bbox {
    [a[0] - m, a[1] - m, a[2] + m, a[3] + m]
}

pub(crate) fn box_contains(b: &Bbox, p: V2) -> bool {
    p.x >= b[0] && p.x <= b[2] && p.y >= b[1] && p.y <= b[3]
}

pub(crate) fn circle_box(c: V2, r: f32) -> Bbox {
    [c.x - r, c.y - r, c.x + r, c.y + r]
}

/// A capsule whose radius changes linearly from `ra` at `a` to `rb` at `b` (a finger, an
/// arm). Exact distance (Quilez's "uneven capsule").
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Taper {
    pub(crate) a: V2,
    pub(crate) b: V2,
    pub(crate) ra: f32,
    pub(crate) rb: f32,
    // Precomputed frame: unit axis, length and the cone's slope terms.
    dir: V2,
    h: f32,
    sb: f32,
    sa: f32,
}

impl Taper {
    pub(crate) fn new(a: V2, b: V2, ra: f32, rb: f32) -> Taper {
        let ab = b.sub(a);
        let mut h = ab.len();
        let dir = if h > 1e-6 {
            ab.scale(1.0 / h)
        } else {
            h = 1e-6;
            v2(0.0, 1.0)
        };
        // A cone steeper than the segment degenerates to the larger sphere; clamp the slope.
        let mut sb = (ra - rb) / h;
        sb = sb.clamp(-0.999, 0.999);
        let sa = sqrtf(1.0 - sb * sb);
        Taper {
            a,
            b,
            ra,
            rb,
            dir,
            h,
            sb,
            sa,
        }
    }

    pub(crate) fn sd(&self, p: V2) -> f32 {
        let q = p.sub(self.a);
        let qy = q.dot(self.dir);
        let qx = self.dir.cross(q).abs();
        let k = -self.sb * qx + self.sa * qy;
        if k < 0.0 {
            return sqrtf(qx * qx + qy * qy) - self.ra;
        }
        if k > self.sa * self.h {
            let dy = qy - self.h;
            return sqrtf(qx * qx + dy * dy) - self.rb;
        }
        qx * self.sa + qy * self.sb - self.ra
    }

    pub(crate) fn bbox(&self) -> Bbox {
        box_union(circle_box(self.a, self.ra), circle_box(self.b, self.rb))
    }

    /// Length of the axis from `a` to `b`.
    pub(crate) fn axis_len(&self) -> f32 {
        self.h
    }

    /// Position along the axis, 0 at `a`, 1 at `b`.
    pub(crate) fn along(&self, p: V2) -> f32 {
        p.sub(self.a).dot(self.dir) / self.h
    }
}

/// A convex polygon grown by `round` (a palm, a block with soft corners).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RoundPoly {
    pub(crate) pts: alloc::vec::Vec<V2>,
    pub(crate) round: f32,
}

impl RoundPoly {
    /// Exact signed distance to a simple polygon (Quilez's winding-number form) minus the
    /// rounding radius.
    pub(crate) fn sd(&self, p: V2) -> f32 {
        let n = self.pts.len();
        let Some(&first) = self.pts.first() else {
            return f32::MAX;
        };
        let mut d = p.sub(first).dot(p.sub(first));
        let mut s = 1.0f32;
        let mut j = n - 1;
        for i in 0..n {
            let vi = self.pts[i];
            let vj = self.pts[j];
            let e = vj.sub(vi);
            let w = p.sub(vi);
            let ee = e.dot(e);
            let t = if ee > 0.0 {
                (w.dot(e) / ee).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let b = w.sub(e.scale(t));
            d = d.min(b.dot(b));
            let c1 = p.y >= vi.y;
            let c2 = p.y < vj.y;
            let c3 = e.x * w.y > e.y * w.x;
            if (c1 && c2 && c3) || (!c1 && !c2 && !c3) {
                s = -s;
            }
            j = i;
        }
        s * sqrtf(d) - self.round
    }

    pub(crate) fn bbox(&self) -> Bbox {
        let mut b = EMPTY_BOX;
        for p in &self.pts {
            b = box_union(b, [p.x, p.y, p.x, p.y]);
        }
        box_grow(b, self.round)
    }
}

/// An ellipse with semi-axes `rx`, `ry`, rotated by `rot` radians (given as cos, sin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Ellipse {
    pub(crate) c: V2,
    pub(crate) rx: f32,
    pub(crate) ry: f32,
    pub(crate) cos: f32,
    pub(crate) sin: f32,
}

impl Ellipse {
    pub(crate) fn new(c: V2, rx: f32, ry: f32, rot_rad: f32) -> Ellipse {
        Ellipse {
            c,
            rx: rx.max(1e-3),
            ry: ry.max(1e-3),
            cos: libm::cosf(rot_rad),
            sin: libm::sinf(rot_rad),
        }
    }

    /// A first-order distance estimate, exact on the boundary and good to a fraction of a
    /// pixel near it, which is all anti-aliasing needs.
    pub(crate) fn sd(&self, p: V2) -> f32 {
        let q = p.sub(self.c);
        let x = q.x * self.cos + q.y * self.sin;
        let y = -q.x * self.sin + q.y * self.cos;
        let ax = x / self.rx;
        let ay = y / self.ry;
        let k0 = sqrtf(ax * ax + ay * ay);
        let bx = ax / self.rx;
        let by = ay / self.ry;
        let k1 = sqrtf(bx * bx + by * by);
        if k1 < 1e-9 {
            return -self.rx.min(self.ry);
        }
        k0 * (k0 - 1.0) / k1
    }

    pub(crate) fn bbox(&self) -> Bbox {
        let ex = sqrtf(
            self.rx * self.rx * self.cos * self.cos + self.ry * self.ry * self.sin * self.sin,
        );
        let ey = sqrtf(
            self.rx * self.rx * self.sin * self.sin + self.ry * self.ry * self.cos * self.cos,
        );
        [self.c.x - ex, self.c.y - ey, self.c.x + ex, self.c.y + ey]
    }
}

/// Signed distance to an axis-aligned box with rounded corners.
pub(crate) fn sd_rect(p: V2, b: &Bbox, round: f32) -> f32 {
    let cx = (b[0] + b[2]) * 0.5;
    let cy = (b[1] + b[3]) * 0.5;
    let hx = ((b[2] - b[0]) * 0.5 - round).max(0.0);
    let hy = ((b[3] - b[1]) * 0.5 - round).max(0.0);
    let dx = (p.x - cx).abs() - hx;
    let dy = (p.y - cy).abs() - hy;
    let ox = dx.max(0.0);
    let oy = dy.max(0.0);
    sqrtf(ox * ox + oy * oy) + dx.max(dy).min(0.0) - round
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taper_distances() {
        let t = Taper::new(v2(0.0, 0.0), v2(0.0, 10.0), 3.0, 2.0);
        assert!((t.sd(v2(0.0, -3.0))).abs() < 1e-4);
        assert!((t.sd(v2(0.0, 12.0))).abs() < 1e-4);
        assert!(t.sd(v2(0.0, 5.0)) < -2.0);
        assert!((t.sd(v2(10.0, 5.0)) - (10.0 - 2.5)).abs() < 0.1);
    }

    #[test]
    fn polygon_and_rect_distances() {
        let sq = RoundPoly {
            pts: alloc::vec![v2(0.0, 0.0), v2(10.0, 0.0), v2(10.0, 10.0), v2(0.0, 10.0)],
            round: 1.0,
        };
        assert!((sq.sd(v2(5.0, 5.0)) + 6.0).abs() < 1e-4);
        assert!((sq.sd(v2(15.0, 5.0)) - 4.0).abs() < 1e-4);
        assert!((sd_rect(v2(5.0, 5.0), &[0.0, 0.0, 10.0, 10.0], 0.0) + 5.0).abs() < 1e-4);
        assert!((sd_rect(v2(12.0, 5.0), &[0.0, 0.0, 10.0, 10.0], 0.0) - 2.0).abs() < 1e-4);
    }

    #[test]
    fn ellipse_boundary_is_zero() {
        let e = Ellipse::new(v2(0.0, 0.0), 10.0, 5.0, 0.0);
        assert!(e.sd(v2(10.0, 0.0)).abs() < 1e-3);
        assert!(e.sd(v2(0.0, 5.0)).abs() < 1e-3);
        assert!(e.sd(v2(0.0, 0.0)) < 0.0);
        assert!((e.sd(v2(12.0, 0.0)) - 2.0).abs() < 0.3);
    }
}
