//! Triangle meshes in millimetres, checked once when built so the renderer can trust them.

use alloc::vec::Vec;
use glam::Vec3;

/// Most triangles a mesh may have: a part model, not a scan. 2 M triangles render a template
/// in well under a second and bound the loader's memory to about 100 MB.
pub const MAX_TRIANGLES: usize = 2_000_000;

/// Largest coordinate magnitude accepted, in millimetres (a 20 m part is a unit mistake).
pub const MAX_COORDINATE_MM: f32 = 10_000.0;

/// Why a mesh was refused. The loader in the native shell adds the file and the place in it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// No triangles at all.
    #[error("the mesh has no triangles; export the part as a solid (STL or OBJ with faces)")]
    Empty,
    /// More triangles than [`MAX_TRIANGLES`].
    #[error("the mesh has {count} triangles, more than {max}; decimate it in the CAD tool")]
    TooManyTriangles {
        /// Triangles in the file.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// A triangle names a vertex that does not exist.
    #[error("triangle {triangle} uses vertex {index}, but the mesh has {vertices} vertices")]
    IndexOutOfRange {
        /// Triangle number (0-based).
        triangle: usize,
        /// The bad index.
        index: u32,
        /// Vertices in the mesh.
        vertices: usize,
    },
    /// A coordinate is NaN, infinite or implausibly large.
    #[error(
        "vertex {vertex} is at ({x}, {y}, {z}); coordinates must be finite millimetres \
         within ±{max}; check the export units"
    )]
    BadCoordinate {
        /// Vertex number (0-based).
        vertex: usize,
        /// Its coordinates as read.
        x: f32,
        /// y.
        y: f32,
        /// z.
        z: f32,
        /// [`MAX_COORDINATE_MM`].
        max: f32,
    },
    /// All triangles have zero area: nothing would be drawn.
    #[error("every triangle of the mesh has zero area; the file holds no surface")]
    NoArea,
}

/// An indexed triangle mesh, millimetres, in the part's own frame: z up from the face the part
/// rests on, origin on that face below the part's reference point.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// Checks and wraps vertices and triangles.
    ///
    /// # Errors
    /// [`MeshError`] when the mesh is empty, too large, has an index out of range, a
    /// non-finite or huge coordinate, or no triangle with area.
    pub fn new(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<Mesh, MeshError> {
        if triangles.is_empty() {
            return Err(MeshError::Empty);
        }
        if triangles.len() > MAX_TRIANGLES {
            return Err(MeshError::TooManyTriangles {
                count: triangles.len(),
                max: MAX_TRIANGLES,
            });
        }
        for (vertex, p) in positions.iter().enumerate() {
            let ok = |v: f32| v.is_finite() && v.abs() <= MAX_COORDINATE_MM;
            if !(ok(p.x) && ok(p.y) && ok(p.z)) {
                return Err(MeshError::BadCoordinate {
                    vertex,
                    x: p.x,
                    y: p.y,
                    z: p.z,
                    max: MAX_COORDINATE_MM,
                });
            }
        }
        let mut any_area = false;
        for (triangle, t) in triangles.iter().enumerate() {
            for &index in t {
                if index as usize >= positions.len() {
                    return Err(MeshError::IndexOutOfRange {
                        triangle,
                        index,
                        vertices: positions.len(),
                    });
                }
            }
            let [a, b, c] = t.map(|i| positions[i as usize]);
            any_area |= (b - a).cross(c - a).length_squared() > 0.0;
        }
        if !any_area {
            return Err(MeshError::NoArea);
        }
        Ok(Mesh {
            positions,
            triangles,
        })
    }

    /// The vertices.
    #[must_use]
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// The triangles, as indices into [`Mesh::positions`].
    #[must_use]
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The three corners of triangle `i` (all indices were checked in [`Mesh::new`]).
    #[must_use]
    pub fn corners(&self, i: usize) -> Option<[Vec3; 3]> {
        let t = self.triangles.get(i)?;
        Some([
            *self.positions.get(t[0] as usize)?,
            *self.positions.get(t[1] as usize)?,
            *self.positions.get(t[2] as usize)?,
        ])
    }

    /// Axis-aligned bounds `(min, max)` of the vertices the triangles use.
    #[must_use]
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for t in &self.triangles {
            for &i in t {
                if let Some(&p) = self.positions.get(i as usize) {
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
            }
        }
        (lo, hi)
    }

    /// The same surface moved so that it rests on z = 0 with its footprint centred on the
    /// origin: how a user's CAD file (any origin) becomes a part lying on the table.
    #[must_use]
    pub fn rested_on_table(mut self) -> Mesh {
        let (lo, hi) = self.bounds();
        let shift = Vec3::new(-(lo.x + hi.x) * 0.5, -(lo.y + hi.y) * 0.5, -lo.z);
        for p in &mut self.positions {
            *p += shift;
        }
        self
    }
}

/// Builds meshes from primitives; used by the built-in parts.
#[derive(Debug, Default)]
pub(crate) struct MeshBuilder {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

impl MeshBuilder {
    fn vertex(&mut self, p: Vec3) -> u32 {
        self.positions.push(p);
        (self.positions.len() - 1) as u32
    }

    /// A triangle a, b, c (counter-clockwise seen from outside).
    pub(crate) fn triangle(&mut self, a: Vec3, b: Vec3, c: Vec3) {
        let i = [self.vertex(a), self.vertex(b), self.vertex(c)];
        self.triangles.push(i);
    }

    /// A quad a, b, c, d (counter-clockwise seen from outside).
    pub(crate) fn quad(&mut self, a: Vec3, b: Vec3, c: Vec3, d: Vec3) {
        self.triangle(a, b, c);
        self.triangle(a, c, d);
    }

    /// A flat ring at height `z` between two star-shaped outlines sampled at the same
    /// angles: `outer[k]` and `inner[k]` are points of the same angle. Facing up when `up`.
    pub(crate) fn ring(&mut self, outer: &[Vec3], inner: &[Vec3], up: bool) {
        let n = outer.len().min(inner.len());
        for k in 0..n {
            let j = (k + 1) % n;
            if up {
                self.quad(inner[k], outer[k], outer[j], inner[j]);
            } else {
                self.quad(inner[k], inner[j], outer[j], outer[k]);
            }
        }
    }

    /// The side wall between an outline at z0 and the same outline at z1; facing outwards
    /// when `outwards` (an outer wall), inwards otherwise (a bore).
    pub(crate) fn wall(&mut self, outline: &[Vec3], z0: f32, z1: f32, outwards: bool) {
        let n = outline.len();
        for k in 0..n {
            let j = (k + 1) % n;
            let (a, b) = (outline[k], outline[j]);
            let (a0, b0) = (a.with_z(z0), b.with_z(z0));
            let (a1, b1) = (a.with_z(z1), b.with_z(z1));
            if outwards {
                self.quad(a0, b0, b1, a1);
            } else {
                self.quad(a0, a1, b1, b0);
            }
        }
    }

    /// A surface of revolution about z from a profile of `(radius, z)` points, bottom to top,
    /// with flat caps where the profile starts or ends off the axis.
    pub(crate) fn revolve(&mut self, profile: &[(f32, f32)], segments: usize) {
        let at = |r: f32, z: f32, k: usize| {
            let a = core::f32::consts::TAU * k as f32 / segments as f32;
            Vec3::new(r * libm::cosf(a), r * libm::sinf(a), z)
        };
        for w in profile.windows(2) {
            let ((r0, z0), (r1, z1)) = (w[0], w[1]);
            for k in 0..segments {
                self.quad(
                    at(r0, z0, k),
                    at(r0, z0, k + 1),
                    at(r1, z1, k + 1),
                    at(r1, z1, k),
                );
            }
        }
        let centre = |z: f32| Vec3::new(0.0, 0.0, z);
        if let Some(&(r, z)) = profile.first() {
            if r > 0.0 {
                for k in 0..segments {
                    self.triangle(centre(z), at(r, z, k + 1), at(r, z, k));
                }
            }
        }
        if let Some(&(r, z)) = profile.last() {
            if r > 0.0 {
                for k in 0..segments {
                    self.triangle(centre(z), at(r, z, k), at(r, z, k + 1));
                }
            }
        }
    }

    /// The finished mesh.
    pub(crate) fn build(self) -> Result<Mesh, MeshError> {
        Mesh::new(self.positions, self.triangles)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;

    fn tri() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        (vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]])
    }

    #[test]
    fn a_triangle_is_a_mesh() {
        let (p, t) = tri();
        let m = Mesh::new(p, t).unwrap();
        assert_eq!(m.bounds(), (Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0)));
    }

    #[test]
    fn bad_meshes_are_refused_with_the_place() {
        let (p, _) = tri();
        assert_eq!(Mesh::new(p.clone(), vec![]), Err(MeshError::Empty));
        assert_eq!(
            Mesh::new(p.clone(), vec![[0, 1, 2], [0, 1, 3]]),
            Err(MeshError::IndexOutOfRange {
                triangle: 1,
                index: 3,
                vertices: 3
            })
        );
        let mut nan = p.clone();
        nan[2].z = f32::NAN;
        assert!(matches!(
            Mesh::new(nan, vec![[0, 1, 2]]),
            Err(MeshError::BadCoordinate { vertex: 2, .. })
        ));
        assert_eq!(Mesh::new(p, vec![[0, 0, 1]]), Err(MeshError::NoArea));
    }

    #[test]
    fn resting_on_the_table_centres_the_footprint() {
        let p = vec![
            Vec3::new(10.0, 20.0, 5.0),
            Vec3::new(14.0, 20.0, 5.0),
            Vec3::new(10.0, 26.0, 9.0),
        ];
        let m = Mesh::new(p, vec![[0, 1, 2]]).unwrap().rested_on_table();
        assert_eq!(
            m.bounds(),
            (Vec3::new(-2.0, -3.0, 0.0), Vec3::new(2.0, 3.0, 4.0))
        );
    }
}
