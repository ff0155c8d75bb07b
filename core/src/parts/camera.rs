//! Pinhole cameras, rigid poses and the table calibration that turns pixels into table
//! coordinates.
//!
//! Frames: the **camera** frame is OpenCV's (x right, y down, z forward along the optical
//! axis); the **table** frame has its origin on the table top, z up along the table's
//! normal; a **part** frame (see [`super::mesh::Mesh`]) rests on the table at z = 0.

use glam::{Mat3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// A rigid transform: `p_to = rotation · p_from + translation` (millimetres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation part.
    pub rotation: Mat3,
    /// Translation part, millimetres.
    pub translation: Vec3,
}

impl Pose {
    /// The identity.
    pub const IDENTITY: Pose = Pose {
        rotation: Mat3::IDENTITY,
        translation: Vec3::ZERO,
    };

    /// Maps a point.
    #[must_use]
    pub fn apply(&self, p: Vec3) -> Vec3 {
        self.rotation * p + self.translation
    }

    /// `self ∘ inner`: first `inner`, then `self`.
    #[must_use]
    pub fn then_after(&self, inner: &Pose) -> Pose {
        Pose {
            rotation: self.rotation * inner.rotation,
            translation: self.rotation * inner.translation + self.translation,
        }
    }

    /// The inverse transform (the rotation is orthonormal).
    #[must_use]
    pub fn inverse(&self) -> Pose {
        let rt = self.rotation.transpose();
        Pose {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// The transform from a rotation's rows and a translation, as files store them.
    #[must_use]
    pub fn from_rows(rows: [[f32; 3]; 3], translation: [f32; 3]) -> Pose {
        Pose {
            rotation: Mat3::from_cols(rows[0].into(), rows[1].into(), rows[2].into()).transpose(),
            translation: translation.into(),
        }
    }

    /// The rotation's rows, as files store them.
    #[must_use]
    pub fn rotation_rows(&self) -> [[f32; 3]; 3] {
        // The columns of Rᵀ are the rows of R.
        let r = self.rotation.transpose();
        [r.x_axis.into(), r.y_axis.into(), r.z_axis.into()]
    }

    /// A part lying on the table at (x, y) turned by `yaw_deg` about the table normal:
    /// the part-to-table transform.
    #[must_use]
    pub fn on_table(x_mm: f32, y_mm: f32, yaw_deg: f32) -> Pose {
        Pose {
            rotation: Mat3::from_rotation_z(yaw_deg.to_radians()),
            translation: Vec3::new(x_mm, y_mm, 0.0),
        }
    }

    /// The world-to-camera transform of a camera at `eye` looking at `target`, its image
    /// "up" (−y) as close to `up` as the viewing direction allows, then rolled by
    /// `roll_deg` about the optical axis.
    /// `None` when `eye` is at `target` or `up` is along the viewing direction.
    #[must_use]
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3, roll_deg: f32) -> Option<Pose> {
        let z = (target - eye).try_normalize()?;
        let x = z.cross(up).try_normalize()?;
        let y = z.cross(x);
        let (s, c) = (
            libm::sinf(roll_deg.to_radians()),
            libm::cosf(roll_deg.to_radians()),
        );
        let (x, y) = (x * c + y * s, y * c - x * s);
        // Rows are the camera axes in world coordinates.
        let rotation = Mat3::from_cols(x, y, z).transpose();
        Some(Pose {
            rotation,
            translation: -(rotation * eye),
        })
    }
}

/// Pinhole intrinsics of an image `width × height` (no distortion: undistort first).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f32,
    /// Focal length along y, pixels.
    pub fy: f32,
    /// Principal point x, pixels (pixel centres are at +0.5).
    pub cx: f32,
    /// Principal point y, pixels.
    pub cy: f32,
}

impl Intrinsics {
    /// Projects a camera-frame point; `None` behind or too close to the camera.
    #[must_use]
    pub fn project(&self, p: Vec3) -> Option<Vec2> {
        (p.z > 1e-3)
            .then(|| Vec2::new(self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }

    /// The camera-frame direction (z = 1) through pixel position `uv`.
    #[must_use]
    pub fn ray(&self, uv: Vec2) -> Vec3 {
        Vec3::new((uv.x - self.cx) / self.fx, (uv.y - self.cy) / self.fy, 1.0)
    }

    /// The same camera for an image scaled by `s` (supersampling, pyramids).
    #[must_use]
    pub fn scaled(&self, s: f32) -> Intrinsics {
        Intrinsics {
            width: (self.width as f32 * s) as u32,
            height: (self.height as f32 * s) as u32,
            fx: self.fx * s,
            fy: self.fy * s,
            cx: self.cx * s,
            cy: self.cy * s,
        }
    }
}

/// Why a camera calibration was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// Size or focal length is zero, negative or not finite.
    #[error("the camera calibration has image size {width}×{height} and focal lengths {fx}, {fy}; all must be positive")]
    BadIntrinsics {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// fx.
        fx: f32,
        /// fy.
        fy: f32,
    },
    /// The rotation is not a rotation (rows not orthonormal within 1e-3).
    #[error("the camera calibration's rotation is not orthonormal (error {error}); write it with 6 or more decimals")]
    NotARotation {
        /// Largest deviation of RᵀR from the identity.
        error: f32,
    },
    /// A value is NaN or infinite.
    #[error("the camera calibration has a value that is not a finite number")]
    NotFinite,
    /// The camera is below the table or looks away from it.
    #[error("the camera is at height {height_mm} mm over the table; it must be above the table, looking down at it")]
    NotAboveTable {
        /// Camera height over the table plane.
        height_mm: f32,
    },
}

/// Where the camera is relative to the table: intrinsics plus the table-to-camera pose.
/// This is the file `camera.json` (`assembly render` writes it; `parts detect` reads it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraCalibration {
    /// The camera's intrinsics.
    pub intrinsics: Intrinsics,
    /// Table-to-camera rotation, rows.
    pub rotation: [[f32; 3]; 3],
    /// Table-to-camera translation, millimetres.
    pub translation_mm: [f32; 3],
}

impl CameraCalibration {
    /// A camera at `eye` (table frame) looking at `target` on the table.
    #[must_use]
    pub fn looking_at(
        intrinsics: Intrinsics,
        eye: Vec3,
        target: Vec3,
    ) -> Option<CameraCalibration> {
        let pose = Pose::look_at(eye, target, Vec3::Y, 0.0)?;
        Some(CameraCalibration {
            intrinsics,
            rotation: pose.rotation_rows(),
            translation_mm: pose.translation.into(),
        })
    }

    /// [`CameraCalibration::default_table_camera`] for a frame of `width × height`: its
    /// intrinsics scaled to the width, the principal point's height at the frame's middle
    /// (the camera of the synthetic table scenes and demonstrations).
    #[must_use]
    pub fn table_camera_for(width: u32, height: u32) -> CameraCalibration {
        let mut camera = CameraCalibration::default_table_camera();
        let s = width as f32 / camera.intrinsics.width as f32;
        camera.intrinsics = camera.intrinsics.scaled(s);
        camera.intrinsics.width = width;
        camera.intrinsics.height = height;
        camera.intrinsics.cy = height as f32 * 0.5;
        camera
    }

    /// The default table camera of the synthetic scenes: 640×480, 600 px focal length
    /// (a 56° horizontal field, a common webcam), 500 mm above the table and 100 mm in
    /// front of its centre, looking at the centre (79° down from the horizontal).
    #[must_use]
    pub fn default_table_camera() -> CameraCalibration {
        let intrinsics = Intrinsics {
            width: 640,
            height: 480,
            fx: 600.0,
            fy: 600.0,
            cx: 320.0,
            cy: 240.0,
        };
        let eye = Vec3::new(0.0, -100.0, 500.0);
        match CameraCalibration::looking_at(intrinsics, eye, Vec3::ZERO) {
            Some(c) => c,
            // Unreachable: eye ≠ target and the view is not along +y.
            None => CameraCalibration {
                intrinsics,
                rotation: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
                translation_mm: [0.0, 0.0, 500.0],
            },
        }
    }

    /// Checks sizes, finiteness, that the rotation is one and that the camera is above
    /// the table.
    ///
    /// # Errors
    /// [`CalibrationError`] saying which.
    pub fn validate(&self) -> Result<(), CalibrationError> {
        let i = &self.intrinsics;
        let finite = self
            .rotation
            .iter()
            .flatten()
            .chain(self.translation_mm.iter())
            .all(|v| v.is_finite())
            && [i.fx, i.fy, i.cx, i.cy].iter().all(|v| v.is_finite());
        if !finite {
            return Err(CalibrationError::NotFinite);
        }
        if i.width == 0 || i.height == 0 || i.fx <= 0.0 || i.fy <= 0.0 {
            return Err(CalibrationError::BadIntrinsics {
                width: i.width,
                height: i.height,
                fx: i.fx,
                fy: i.fy,
            });
        }
        let r = self.table_to_camera().rotation;
        let e = (r.transpose() * r - Mat3::IDENTITY).to_cols_array();
        let error = e.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        if error > 1e-3 {
            return Err(CalibrationError::NotARotation { error });
        }
        let eye = self.table_to_camera().inverse().translation;
        if eye.z <= 1.0 {
            return Err(CalibrationError::NotAboveTable { height_mm: eye.z });
        }
        Ok(())
    }

    /// The table-to-camera transform.
    #[must_use]
    pub fn table_to_camera(&self) -> Pose {
        Pose::from_rows(self.rotation, self.translation_mm)
    }

    /// Where a table-frame point appears in the image.
    #[must_use]
    pub fn project(&self, p_table: Vec3) -> Option<Vec2> {
        self.intrinsics
            .project(self.table_to_camera().apply(p_table))
    }

    /// The point at height `z_mm` over the table seen at pixel `uv` (ray–plane
    /// intersection); `None` when the ray does not reach that plane in front of the camera.
    #[must_use]
    pub fn table_point(&self, uv: Vec2, z_mm: f32) -> Option<Vec3> {
        let cam_to_table = self.table_to_camera().inverse();
        let origin = cam_to_table.translation;
        let dir = cam_to_table.rotation * self.intrinsics.ray(uv);
        if dir.z.abs() < 1e-6 {
            return None;
        }
        let s = (z_mm - origin.z) / dir.z;
        (s > 0.0).then(|| origin + dir * s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_camera_is_valid_and_sees_the_table_centre_at_the_principal_point() {
        let c = CameraCalibration::default_table_camera();
        c.validate().unwrap();
        let uv = c.project(Vec3::ZERO).unwrap();
        assert!((uv - Vec2::new(320.0, 240.0)).length() < 1e-3, "{uv}");
        // Table +x is image right; table +y (away from the camera) is image up.
        let right = c.project(Vec3::new(50.0, 0.0, 0.0)).unwrap();
        let far = c.project(Vec3::new(0.0, 50.0, 0.0)).unwrap();
        assert!(right.x > 320.0 + 40.0 && (right.y - 240.0).abs() < 1.0);
        assert!(far.y < 240.0 - 40.0);
    }

    #[test]
    fn table_point_inverts_project() {
        let c = CameraCalibration::default_table_camera();
        for (x, y, z) in [(0.0, 0.0, 0.0), (120.0, -80.0, 0.0), (-90.0, 60.0, 12.0)] {
            let p = Vec3::new(x, y, z);
            let back = c.table_point(c.project(p).unwrap(), z).unwrap();
            assert!((back - p).length() < 1e-2, "{p} → {back}");
        }
    }

    #[test]
    fn poses_compose_and_invert() {
        let a = Pose::on_table(10.0, -5.0, 30.0);
        let b = Pose::look_at(Vec3::new(1.0, 2.0, 300.0), Vec3::ZERO, Vec3::Y, 15.0).unwrap();
        let p = Vec3::new(3.0, 4.0, 5.0);
        let ab = b.then_after(&a);
        assert!((ab.apply(p) - b.apply(a.apply(p))).length() < 1e-3);
        assert!((ab.inverse().apply(ab.apply(p)) - p).length() < 1e-3);
    }

    #[test]
    fn bad_calibrations_are_refused() {
        let mut c = CameraCalibration::default_table_camera();
        c.rotation[0][0] = 2.0;
        assert!(matches!(
            c.validate(),
            Err(CalibrationError::NotARotation { .. })
        ));
        let mut c = CameraCalibration::default_table_camera();
        c.intrinsics.fx = 0.0;
        assert!(matches!(
            c.validate(),
            Err(CalibrationError::BadIntrinsics { .. })
        ));
        let mut c = CameraCalibration::default_table_camera();
        c.translation_mm[1] = f32::NAN;
        assert_eq!(c.validate(), Err(CalibrationError::NotFinite));
        let below = CameraCalibration::looking_at(
            CameraCalibration::default_table_camera().intrinsics,
            Vec3::new(0.0, -100.0, -300.0),
            Vec3::ZERO,
        )
        .unwrap();
        assert!(matches!(
            below.validate(),
            Err(CalibrationError::NotAboveTable { .. })
        ));
    }
}
