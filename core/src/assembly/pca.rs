//! Principal axes of a chunk of 3-D points: the covariance matrix and its eigen
//! decomposition by cyclic Jacobi rotations (exact for symmetric 3 × 3 matrices within a few
//! sweeps, branch-light, the same bits on every target).

use glam::Vec3;

/// The principal axes of a point set, largest spread first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrincipalAxes {
    /// Unit eigenvectors of the covariance, in order of decreasing eigenvalue. The sign of
    /// each is arbitrary (an axis, not a direction).
    pub axes: [Vec3; 3],
    /// The eigenvalues (variances along each axis), decreasing, ≥ 0.
    pub variances: [f32; 3],
    /// The points' mean.
    pub mean: Vec3,
}

impl PrincipalAxes {
    /// The first principal axis: the direction the points spread most along.
    #[must_use]
    pub fn first(&self) -> Vec3 {
        self.axes[0]
    }

    /// The standard deviation along the first axis: how far the chunk moved.
    #[must_use]
    pub fn extent(&self) -> f32 {
        libm::sqrtf(self.variances[0])
    }
}

/// The principal axes of `points`; `None` for fewer than two points or a non-finite one.
#[must_use]
pub fn principal_axes(points: &[Vec3]) -> Option<PrincipalAxes> {
    if points.len() < 2 || points.iter().any(|p| !p.is_finite()) {
        return None;
    }
    let n = points.len() as f32;
    let mean = points.iter().fold(Vec3::ZERO, |a, p| a + *p) / n;
    let mut c = [[0.0f32; 3]; 3];
    for p in points {
        let d = (*p - mean).to_array();
        for (i, row) in c.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v += d[i] * d[j];
            }
        }
    }
    for row in &mut c {
        for v in row {
            *v /= n;
        }
    }
    let (values, vectors) = symmetric_eigen(c);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
    let column = |k: usize| Vec3::new(vectors[0][k], vectors[1][k], vectors[2][k]);
    Some(PrincipalAxes {
        axes: order.map(column),
        variances: order.map(|k| values[k].max(0.0)),
        mean,
    })
}

/// Eigenvalues and eigenvectors (the columns of the second result) of a symmetric 3 × 3
/// matrix, by cyclic Jacobi sweeps until the off-diagonal vanishes.
#[must_use]
#[allow(clippy::needless_range_loop)] // the index form is the textbook's
pub fn symmetric_eigen(mut a: [[f32; 3]; 3]) -> ([f32; 3], [[f32; 3]; 3]) {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let scale = a.iter().flatten().fold(0.0f32, |m, x| m.max(x.abs()));
    for _sweep in 0..16 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off <= scale * 1e-9 || off == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            // The rotation that zeroes a[p][q] (Golub & Van Loan, Alg. 8.4.1).
            let tau = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = if tau >= 0.0 {
                1.0 / (tau + libm::sqrtf(1.0 + tau * tau))
            } else {
                -1.0 / (-tau + libm::sqrtf(1.0 + tau * tau))
            };
            let c = 1.0 / libm::sqrtf(1.0 + t * t);
            let s = t * c;
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in &mut v {
                let (vkp, vkq) = (row[p], row[q]);
                row[p] = c * vkp - s * vkq;
                row[q] = s * vkp + c * vkq;
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2]], v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec::Vec;
    use proptest::prelude::*;

    fn reference(c: [[f32; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
        let m = nalgebra::Matrix3::from_fn(|i, j| f64::from(c[i][j]));
        let e = nalgebra::SymmetricEigen::new(m);
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
        let vals = idx.map(|k| e.eigenvalues[k]);
        let vecs = idx.map(|k| {
            [
                e.eigenvectors[(0, k)],
                e.eigenvectors[(1, k)],
                e.eigenvectors[(2, k)],
            ]
        });
        (vals, vecs)
    }

    #[test]
    fn points_on_a_line_have_that_line_as_first_axis() {
        let d = Vec3::new(1.0, 2.0, -0.5).normalize();
        let pts: Vec<Vec3> = (0..8)
            .map(|k| Vec3::new(3.0, -1.0, 7.0) + d * k as f32)
            .collect();
        let pa = principal_axes(&pts).unwrap();
        assert!(pa.first().dot(d).abs() > 0.9999, "{:?}", pa);
        assert!(pa.variances[1] < 1e-4 && pa.variances[2] < 1e-4);
    }

    #[test]
    fn too_few_or_non_finite_points_have_no_axes() {
        assert!(principal_axes(&[]).is_none());
        assert!(principal_axes(&[Vec3::ONE]).is_none());
        assert!(principal_axes(&[Vec3::ONE, Vec3::new(f32::NAN, 0.0, 0.0)]).is_none());
    }

    #[test]
    fn coincident_points_have_zero_extent() {
        let pa = principal_axes(&[Vec3::ONE; 5]).unwrap();
        assert_eq!(pa.extent(), 0.0);
        assert!((pa.first().length() - 1.0).abs() < 1e-6);
    }

    proptest! {
        // Against nalgebra's symmetric eigen solver (f64): the same eigenvalues, and
        // eigenvectors equal up to sign where the eigenvalue is well separated.
        #[test]
        fn agrees_with_the_reference_solver(pts in proptest::collection::vec(
            (-100.0f32..100.0, -100.0f32..100.0, -100.0f32..100.0), 3..12)) {
            let pts: Vec<Vec3> = pts.into_iter().map(|(x, y, z)| Vec3::new(x, y, z)).collect();
            let pa = principal_axes(&pts).unwrap();
            let m = pa.mean;
            let mut c = [[0.0f32; 3]; 3];
            for p in &pts {
                let d = (*p - m).to_array();
                for i in 0..3 { for j in 0..3 { c[i][j] += d[i] * d[j] / pts.len() as f32; } }
            }
            let (vals, vecs) = reference(c);
            let scale = vals[0].max(1.0);
            for k in 0..3 {
                prop_assert!((f64::from(pa.variances[k]) - vals[k].max(0.0)).abs() < 1e-4 * scale,
                    "eigenvalue {k}: {:?} vs {:?}", pa.variances, vals);
            }
            for k in 0..3 {
                let gap = (0..3).filter(|&j| j != k).map(|j| (vals[k] - vals[j]).abs()).fold(f64::MAX, f64::min);
                if gap > 1e-2 * scale {
                    let a = pa.axes[k];
                    let dot = f64::from(a.x) * vecs[k][0] + f64::from(a.y) * vecs[k][1] + f64::from(a.z) * vecs[k][2];
                    prop_assert!(dot.abs() > 0.999, "axis {k}: {a:?} vs {:?}", vecs[k]);
                }
            }
        }

        #[test]
        fn axes_are_orthonormal(pts in proptest::collection::vec(
            (-50.0f32..50.0, -50.0f32..50.0, -5.0f32..5.0), 2..20)) {
            let pts: Vec<Vec3> = pts.into_iter().map(|(x, y, z)| Vec3::new(x, y, z)).collect();
            let pa = principal_axes(&pts).unwrap();
            for i in 0..3 {
                prop_assert!((pa.axes[i].length() - 1.0).abs() < 1e-4);
                for j in 0..i { prop_assert!(pa.axes[i].dot(pa.axes[j]).abs() < 1e-4); }
            }
            prop_assert!(pa.variances[0] >= pa.variances[1] && pa.variances[1] >= pa.variances[2]);
        }
    }
}
