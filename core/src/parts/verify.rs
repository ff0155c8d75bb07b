//! Render-and-compare refinement of a found part: the part's mesh rendered at its estimated
//! table pose through the real camera (off-axis perspective included, which no template
//! rendered on the optical axis has), its LINEMOD template scored a few pixels around the
//! expected place. The best place gives the similarity and the refined position. (Trying
//! the yaw ±2° as well changed nothing on the tuning seeds and tripled the cost.)
//!
//! Templates are rendered with the camera aimed at the part; a large part seen 25° off the
//! camera's axis appears about 10 % stretched along that direction, enough for its far
//! edges to miss their spread cells. Rendering the hypothesis exactly removes that error.
//! This stage renders and extracts a template per found part, so unlike the matcher it
//! allocates a little per frame.

use alloc::vec::Vec;
use glam::Vec2;

use super::camera::{CameraCalibration, Intrinsics, Pose};
use super::detect::{border_of, TablePose};
use super::linemod::{bounding_box, extract_template, LinemodConfig, Matcher};
use super::mesh::Mesh;
use super::render::{Framebuffer, Lighting};
use crate::image::plane::Plane;
use crate::image::{ImageView, PixelFormat};

/// Pixels searched either side of the expected place.
const SEARCH_PX: i32 = 3;

/// The refined result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Refined {
    pub(crate) similarity: f32,
    pub(crate) pose: TablePose,
    pub(crate) box_px: [i32; 4],
}

/// Scratch buffers of the refinement.
#[derive(Debug, Clone, Default)]
pub(crate) struct Verifier {
    fb: Framebuffer,
    rgb: Vec<u8>,
    mask: Plane<u8>,
}

impl Verifier {
    /// Renders the part at `pose` and scores it a few pixels around its expected place.
    pub(crate) fn refine(
        &mut self,
        matcher: &Matcher,
        mesh: &Mesh,
        colour: [f32; 3],
        calibration: &CameraCalibration,
        pose: TablePose,
        config: &LinemodConfig,
    ) -> Option<Refined> {
        let table_to_camera = calibration.table_to_camera();
        let to_cam =
            table_to_camera.then_after(&Pose::on_table(pose.x_mm, pose.y_mm, pose.yaw_deg));
        let intr = calibration.intrinsics;
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for &p in mesh.positions() {
            let uv = intr.project(to_cam.apply(p))?;
            lo = lo.min(uv);
            hi = hi.max(uv);
        }
        let x0 = libm::floorf(lo.x) - 2.0;
        let y0 = libm::floorf(lo.y) - 2.0;
        let (w, h) = (libm::ceilf(hi.x) + 2.0 - x0, libm::ceilf(hi.y) + 2.0 - y0);
        if !(w >= 4.0 && h >= 4.0 && w <= 2048.0 && h <= 2048.0) {
            return None;
        }
        let (w, h) = (w as usize, h as usize);
        let crop = Intrinsics {
            width: w as u32,
            height: h as u32,
            cx: intr.cx - x0,
            cy: intr.cy - y0,
            ..intr
        };
        let ss = 2;
        self.fb.reset(w * ss, h * ss, [0.0; 3]);
        let lighting = Lighting::default();
        self.fb.draw_mesh(
            mesh,
            &to_cam,
            &table_to_camera,
            &crop.scaled(ss as f32),
            colour,
            &lighting,
            1,
        );
        let small = self.fb.downsampled(ss);
        small.to_rgb8(&mut self.rgb);
        let mut mask = core::mem::take(&mut self.mask.data);
        small.mask_of(1, &mut mask);
        self.mask = Plane {
            width: w,
            height: h,
            data: mask,
        };
        let view = ImageView::packed(&self.rgb, w as u32, h as u32, PixelFormat::Rgb8).ok()?;
        let template = extract_template(view, &border_of(&self.mask), config).ok()?;
        let origin = bounding_box(&self.mask)?;
        let (ex, ey) = (x0 as i32 + origin[0] as i32, y0 as i32 + origin[1] as i32);
        let mut best = (f32::MIN, 0, 0);
        for dy in -SEARCH_PX..=SEARCH_PX {
            for dx in -SEARCH_PX..=SEARCH_PX {
                let s = matcher.similarity_at(&template, ex + dx, ey + dy);
                if s > best.0 {
                    best = (s, dx, dy);
                }
            }
        }
        // The shift found moves the part's centre by the same pixels.
        let (lo3, hi3) = mesh.bounds();
        let centre = (lo3 + hi3) * 0.5;
        let centre_px = intr.project(to_cam.apply(centre))?;
        let moved = centre_px + Vec2::new(best.1 as f32, best.2 as f32);
        let p = calibration.table_point(moved, centre.z)?;
        let (bx, by) = (ex + best.1, ey + best.2);
        Some(Refined {
            similarity: best.0,
            pose: TablePose {
                x_mm: p.x,
                y_mm: p.y,
                yaw_deg: pose.yaw_deg,
            },
            box_px: [
                bx,
                by,
                bx + i32::from(template.width),
                by + i32::from(template.height),
            ],
        })
    }
}
