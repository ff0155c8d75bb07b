//! Templates taught from a photo of a part and its mask, for a user without CAD: the photo
//! turned in-plane and scaled about the mask's centroid.
//!
//! * Each template is the photo rotated by `roll_deg` (image space, y down: positive turns
//!   clockwise on screen) and scaled by s about the mask's centroid, sampled bilinearly
//!   (colour) and by thresholding the bilinearly sampled mask at ½, cropped to the turned
//!   mask's bounding box plus [`PhotoSpec::margin_px`]. The photo's pixels are kept around
//!   the part (LINEMOD takes its features on the mask's border).
//! * **Pose**: the photo is taken as a face-on view of the part's plane from
//!   [`PHOTO_DISTANCE_MM`] with a focal length of [`PHOTO_FOCAL_PX`], so that one photo
//!   pixel is one part millimetre at scale 1; a template at scale s is that view from
//!   `distance_mm` = [`PHOTO_DISTANCE_MM`] / s. The part frame is the photo's: x right, y
//!   down, z away from the camera, the origin at the mask's centroid.
//! * `origin_px` = `centre_px` is the centroid's image, `x_axis_px` the image of the point
//!   one photo pixel right of it, so that the direction origin → x axis is the template's
//!   image-space rotation.

use alloc::vec::Vec;

use super::templates::{RenderedTemplate, TemplatePose, TemplateView};
use crate::image::plane::Plane;
use crate::image::ImageView;

/// The nominal camera distance of the photo (scale 1), millimetres.
pub const PHOTO_DISTANCE_MM: f32 = 1000.0;
/// The nominal focal length of the photo, pixels.
pub const PHOTO_FOCAL_PX: f32 = 1000.0;
/// Largest side of a template, pixels.
pub const MAX_SIDE_PX: u32 = 4096;

/// Which templates to make from a photo.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhotoSpec {
    /// In-plane rotation step over the full turn, degrees (rounded so that the turn is a
    /// whole number of steps, at most 3600).
    pub rotation_step_deg: f32,
    /// Scales of the photo, each in (0, 8].
    pub scales: Vec<f32>,
    /// Photo pixels kept around the turned mask's bounding box.
    pub margin_px: u32,
}

impl Default for PhotoSpec {
    /// Every 5° and 5 scales from 0.8 to 1.25: 360 templates.
    fn default() -> PhotoSpec {
        PhotoSpec {
            rotation_step_deg: 5.0,
            scales: alloc::vec![0.8, 0.9, 1.0, 1.1, 1.25],
            margin_px: 6,
        }
    }
}

/// Why no templates were made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PhotoError {
    /// The mask is not the photo's size.
    #[error("the mask is {mask_width}×{mask_height} but the photo {image_width}×{image_height}")]
    MaskSizeMismatch {
        /// Mask width.
        mask_width: usize,
        /// Mask height.
        mask_height: usize,
        /// Photo width.
        image_width: u32,
        /// Photo height.
        image_height: u32,
    },
    /// The mask has no non-zero pixel.
    #[error("the mask is empty: no non-zero pixel marks the part")]
    EmptyMask,
    /// A scale is not in (0, 8].
    #[error("scale {scale} is not in (0, 8]")]
    BadScale {
        /// The scale.
        scale: f32,
    },
    /// No scale was given.
    #[error("no scales given")]
    NoScales,
    /// The rotation step is not a positive number of degrees.
    #[error("rotation step {step_deg}° is not positive")]
    BadRotationStep {
        /// The step.
        step_deg: f32,
    },
    /// A template would be larger than [`MAX_SIDE_PX`] on a side.
    #[error("a template at scale {scale} would exceed {MAX_SIDE_PX} pixels on a side")]
    TooLarge {
        /// The scale.
        scale: f32,
    },
}

/// The in-plane rotations of `spec`, degrees: 0, step, 2·step, … over the full turn.
///
/// # Errors
/// [`PhotoError::BadRotationStep`] when the step is not positive.
pub fn rotations(spec: &PhotoSpec) -> Result<Vec<f32>, PhotoError> {
    let step = spec.rotation_step_deg;
    if !(step.is_finite() && step > 0.0) {
        return Err(PhotoError::BadRotationStep { step_deg: step });
    }
    let n = libm::roundf(360.0 / step).clamp(1.0, 3600.0) as u32;
    Ok((0..n).map(|k| k as f32 * 360.0 / n as f32).collect())
}

/// The mask's centroid (mean pixel index) and inclusive bounding box.
fn centroid_and_box(mask: &Plane<u8>) -> Option<([f32; 2], [usize; 4])> {
    let (mut sx, mut sy, mut n) = (0.0f64, 0.0f64, 0u64);
    let mut b = [usize::MAX, usize::MAX, 0, 0];
    for (y, row) in mask.data.chunks_exact(mask.width.max(1)).enumerate() {
        for (x, _) in row.iter().enumerate().filter(|(_, &m)| m != 0) {
            sx += x as f64;
            sy += y as f64;
            n += 1;
            b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
        }
    }
    (n > 0).then(|| ([(sx / n as f64) as f32, (sy / n as f64) as f32], b))
}

/// Bilinear sample of `f(x, y)` (zero outside `w` × `h`) at (x, y).
fn bilinear(w: usize, h: usize, x: f32, y: f32, f: impl Fn(usize, usize) -> f32) -> f32 {
    let (fx, fy) = (libm::floorf(x), libm::floorf(y));
    let (ax, ay) = (x - fx, y - fy);
    let at = |dx: f32, dy: f32| {
        let (px, py) = (fx + dx, fy + dy);
        if px < 0.0 || py < 0.0 || px >= w as f32 || py >= h as f32 {
            0.0
        } else {
            f(px as usize, py as usize)
        }
    };
    let top = at(0.0, 0.0) * (1.0 - ax) + at(1.0, 0.0) * ax;
    let bottom = at(0.0, 1.0) * (1.0 - ax) + at(1.0, 1.0) * ax;
    top * (1.0 - ay) + bottom * ay
}

/// One template: the photo turned by `roll_deg` and scaled by `scale` about `c`.
fn make_template(
    image: ImageView<'_>,
    mask: &Plane<u8>,
    c: [f32; 2],
    bbox: [usize; 4],
    roll_deg: f32,
    scale: f32,
    margin: u32,
) -> Result<RenderedTemplate, PhotoError> {
    let (sin, cos) = (
        libm::sinf(roll_deg.to_radians()),
        libm::cosf(roll_deg.to_radians()),
    );
    // Forward map about the centroid (to a frame where it sits at the origin).
    let fwd = |x: f32, y: f32| {
        let (dx, dy) = ((x - c[0]) * scale, (y - c[1]) * scale);
        (cos * dx - sin * dy, sin * dx + cos * dy)
    };
    // The turned mask box's corners bound the turned mask; cropped tighter below.
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for (x, y) in [
        (bbox[0] as f32 - 0.5, bbox[1] as f32 - 0.5),
        (bbox[2] as f32 + 0.5, bbox[1] as f32 - 0.5),
        (bbox[0] as f32 - 0.5, bbox[3] as f32 + 0.5),
        (bbox[2] as f32 + 0.5, bbox[3] as f32 + 0.5),
    ] {
        let (u, v) = fwd(x, y);
        lo = [lo[0].min(u), lo[1].min(v)];
        hi = [hi[0].max(u), hi[1].max(v)];
    }
    let x0 = libm::floorf(lo[0]) - 1.0;
    let y0 = libm::floorf(lo[1]) - 1.0;
    let (w, h) = (libm::ceilf(hi[0]) + 2.0 - x0, libm::ceilf(hi[1]) + 2.0 - y0);
    let limit = MAX_SIDE_PX as f32 - 2.0 * margin as f32;
    if !(w >= 1.0 && h >= 1.0 && w <= limit && h <= limit) {
        return Err(PhotoError::TooLarge { scale });
    }
    let (w, h) = (w as usize, h as usize);
    // The turned mask over the box, then its tight bounding box.
    let (iw, ih) = (image.width() as usize, image.height() as usize);
    let inverse = |u: f32, v: f32| {
        let (du, dv) = ((u + x0) / scale, (v + y0) / scale);
        (cos * du + sin * dv + c[0], -sin * du + cos * dv + c[1])
    };
    let mut turned = alloc::vec![0u8; w * h];
    let (mut bx0, mut by0, mut bx1, mut by1) = (usize::MAX, usize::MAX, 0, 0);
    for v in 0..h {
        for u in 0..w {
            let (sx, sy) = inverse(u as f32, v as f32);
            let m = bilinear(iw, ih, sx, sy, |x, y| {
                f32::from(u8::from(mask.data.get(y * iw + x).is_some_and(|&m| m != 0)))
            });
            if m >= 0.5 {
                turned[v * w + u] = 255;
                (bx0, by0, bx1, by1) = (bx0.min(u), by0.min(v), bx1.max(u), by1.max(v));
            }
        }
    }
    if bx0 == usize::MAX {
        return Err(PhotoError::EmptyMask);
    }
    // Crop with the margin; the margin may reach outside the box, sampled all the same.
    let m = margin as usize;
    let (cx0, cy0) = (bx0 as isize - m as isize, by0 as isize - m as isize);
    let (tw, th) = (bx1 - bx0 + 1 + 2 * m, by1 - by0 + 1 + 2 * m);
    let mut rgb = Vec::with_capacity(tw * th * 3);
    let mut out_mask = Vec::with_capacity(tw * th);
    for v in 0..th as isize {
        for u in 0..tw as isize {
            let (bu, bv) = (u + cx0, v + cy0);
            let (sx, sy) = inverse(bu as f32, bv as f32);
            for k in 0..3 {
                let value = bilinear(iw, ih, sx, sy, |x, y| {
                    f32::from(image.rgb(x as u32, y as u32)[k])
                });
                rgb.push(libm::roundf(value).clamp(0.0, 255.0) as u8);
            }
            let inside = bu >= 0 && bv >= 0 && (bu as usize) < w && (bv as usize) < h;
            out_mask.push(if inside {
                turned[bv as usize * w + bu as usize]
            } else {
                0
            });
        }
    }
    // The centroid sits at (−x0, −y0) in the box, the box's (cx0, cy0) at the crop's origin.
    let origin = [-x0 - cx0 as f32, -y0 - cy0 as f32];
    let x_axis = [origin[0] + cos * scale, origin[1] + sin * scale];
    let distance_mm = PHOTO_DISTANCE_MM / scale;
    Ok(RenderedTemplate {
        width: tw as u32,
        height: th as u32,
        rgb,
        mask: out_mask,
        pose: TemplatePose {
            view: TemplateView {
                view: 0,
                tilt_deg: 0.0,
                azimuth_deg: 0.0,
                roll_deg,
                distance_mm,
            },
            rotation: [[cos, -sin, 0.0], [sin, cos, 0.0], [0.0, 0.0, 1.0]],
            translation_mm: [0.0, 0.0, distance_mm],
            focal_px: PHOTO_FOCAL_PX,
            origin_px: origin,
            x_axis_px: x_axis,
            centre_px: origin,
            centre_height_mm: 0.0,
        },
    })
}

/// The templates of `spec` from a photo and its mask (non-zero on the part, the photo's
/// size), scale by scale and, within a scale, rotation by rotation.
///
/// # Errors
/// [`PhotoError`] when the mask is empty or of another size, a scale or the step is out of
/// range, or a template would be too large.
pub fn photo_templates(
    image: ImageView<'_>,
    mask: &Plane<u8>,
    spec: &PhotoSpec,
) -> Result<Vec<RenderedTemplate>, PhotoError> {
    if mask.width != image.width() as usize
        || mask.height != image.height() as usize
        || mask.data.len() != mask.width * mask.height
    {
        return Err(PhotoError::MaskSizeMismatch {
            mask_width: mask.width,
            mask_height: mask.height,
            image_width: image.width(),
            image_height: image.height(),
        });
    }
    if spec.scales.is_empty() {
        return Err(PhotoError::NoScales);
    }
    if let Some(&scale) = spec
        .scales
        .iter()
        .find(|s| !(s.is_finite() && **s > 0.0 && **s <= 8.0))
    {
        return Err(PhotoError::BadScale { scale });
    }
    let rolls = rotations(spec)?;
    let (c, bbox) = centroid_and_box(mask).ok_or(PhotoError::EmptyMask)?;
    let mut out = Vec::with_capacity(rolls.len() * spec.scales.len());
    for &scale in &spec.scales {
        for &roll in &rolls {
            out.push(make_template(
                image,
                mask,
                c,
                bbox,
                roll,
                scale,
                spec.margin_px.min(256),
            )?);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
