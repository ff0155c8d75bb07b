//! Tests of [`super`]: areas, centroids, a quarter turn, bad inputs.

use super::*;
use crate::image::PixelFormat;

/// An L-shaped part on a 64 × 48 photo: a red bar along x, a green leg down from its
/// left end; grey around it.
fn photo() -> (Vec<u8>, Plane<u8>) {
    let (w, h) = (64, 48);
    let mut rgb = alloc::vec![90u8; w * h * 3];
    let mut mask = Plane::default();
    mask.reset(w, h, 0);
    for y in 0..h {
        for x in 0..w {
            let colour = if (10..40).contains(&x) && (8..18).contains(&y) {
                [220, 30, 30]
            } else if (10..20).contains(&x) && (18..40).contains(&y) {
                [30, 200, 40]
            } else {
                continue;
            };
            rgb[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&colour);
            mask.set(x, y, 255);
        }
    }
    (rgb, mask)
}

fn spec(step: f32, scales: &[f32]) -> PhotoSpec {
    PhotoSpec {
        rotation_step_deg: step,
        scales: scales.to_vec(),
        margin_px: 4,
    }
}

fn on(t: &RenderedTemplate) -> Vec<(usize, usize)> {
    let w = t.width as usize;
    (0..t.mask.len())
        .filter(|&i| t.mask[i] == 255)
        .map(|i| (i % w, i / w))
        .collect()
}

#[test]
fn area_scales_with_the_square_and_the_centroid_lands_at_the_origin() {
    let (rgb, mask) = photo();
    let view = ImageView::packed(&rgb, 64, 48, PixelFormat::Rgb8).unwrap();
    let area = mask.data.iter().filter(|&&m| m != 0).count() as f32;
    let all = photo_templates(view, &mask, &spec(30.0, &[0.8, 1.0, 1.25])).unwrap();
    assert_eq!(all.len(), 36);
    for t in &all {
        assert_eq!(t.rgb.len(), (t.width * t.height * 3) as usize);
        let px = on(t);
        let s = PHOTO_DISTANCE_MM / t.pose.view.distance_mm;
        let ratio = px.len() as f32 / (area * s * s);
        assert!((ratio - 1.0).abs() < 0.06, "scale {s}: area ratio {ratio}");
        let n = px.len() as f32;
        let cx = px.iter().map(|p| p.0 as f32).sum::<f32>() / n;
        let cy = px.iter().map(|p| p.1 as f32).sum::<f32>() / n;
        let [ox, oy] = t.pose.origin_px;
        assert!(
            libm::hypotf(cx - ox, cy - oy) < 0.6,
            "{cx},{cy} vs {ox},{oy}"
        );
        assert_eq!(t.pose.centre_px, t.pose.origin_px);
        // The x axis turns with the roll, one photo pixel times the scale long.
        let (dx, dy) = (t.pose.x_axis_px[0] - ox, t.pose.x_axis_px[1] - oy);
        let angle = crate::parts::rem_euclid(libm::atan2f(dy, dx).to_degrees(), 360.0);
        let diff = libm::fabsf(angle - t.pose.view.roll_deg);
        assert!(diff < 1e-3 || libm::fabsf(diff - 360.0) < 1e-3, "{angle}");
        assert!((libm::hypotf(dx, dy) - s).abs() < 1e-4);
        // The pose projects the part's origin and x axis where the template says.
        let p = t.pose.part_to_camera();
        let c = p.apply(glam::Vec3::new(1.0, 0.0, 0.0));
        let u = c.x / c.z * t.pose.focal_px;
        assert!((u - dx).abs() < 1e-3, "{u} vs {dx}");
    }
}

#[test]
fn a_quarter_turn_matches_the_mask_turned_by_hand() {
    let (rgb, mask) = photo();
    let view = ImageView::packed(&rgb, 64, 48, PixelFormat::Rgb8).unwrap();
    let all = photo_templates(view, &mask, &spec(90.0, &[1.0])).unwrap();
    let t = &all[1];
    assert_eq!(t.pose.view.roll_deg, 90.0);
    // Image space, y down: (dx, dy) from the centroid goes to (−dy, dx), so the red
    // bar (along +x) points down and the green leg (along +y) to the left.
    let (c, _) = centroid_and_box(&mask).unwrap();
    let [ox, oy] = t.pose.origin_px;
    let mut reference = Vec::new();
    for y in 0..48 {
        for x in 0..64 {
            if mask.data[y * 64 + x] != 0 {
                let (dx, dy) = (x as f32 - c[0], y as f32 - c[1]);
                let (u, v) = (ox - dy, oy + dx);
                reference.push((libm::roundf(u) as usize, libm::roundf(v) as usize));
            }
        }
    }
    let got = on(t);
    let common = got.iter().filter(|p| reference.contains(p)).count() as f32;
    let iou = common / (got.len() + reference.len()) as f32 * 2.0;
    assert!(iou > 0.93, "overlap {iou}");
    let colour = |u: f32, v: f32| {
        let i = (libm::roundf(v) as usize * t.width as usize + libm::roundf(u) as usize) * 3;
        [t.rgb[i], t.rgb[i + 1], t.rgb[i + 2]]
    };
    // The bar's far end (34, 12) and the leg's foot (14, 36).
    let (bx, by) = (34.0 - c[0], 12.0 - c[1]);
    assert_eq!(colour(ox - by, oy + bx), [220, 30, 30]);
    let (lx, ly) = (14.0 - c[0], 36.0 - c[1]);
    assert_eq!(colour(ox - ly, oy + lx), [30, 200, 40]);
    // The photo's pixels are kept outside the mask.
    assert_eq!(colour(1.0, 1.0), [90, 90, 90]);
}

#[test]
fn bad_inputs_give_typed_errors() {
    let (rgb, mask) = photo();
    let view = ImageView::packed(&rgb, 64, 48, PixelFormat::Rgb8).unwrap();
    let ok = spec(10.0, &[1.0]);
    let mut empty = Plane::default();
    empty.reset(64, 48, 0u8);
    assert_eq!(
        photo_templates(view, &empty, &ok),
        Err(PhotoError::EmptyMask)
    );
    let mut small = Plane::default();
    small.reset(32, 48, 255u8);
    assert!(matches!(
        photo_templates(view, &small, &ok),
        Err(PhotoError::MaskSizeMismatch { mask_width: 32, .. })
    ));
    for s in [0.0, -1.0, f32::NAN, 9.0] {
        assert!(matches!(
            photo_templates(view, &mask, &spec(10.0, &[1.0, s])),
            Err(PhotoError::BadScale { .. })
        ));
    }
    assert_eq!(
        photo_templates(view, &mask, &spec(10.0, &[])),
        Err(PhotoError::NoScales)
    );
    for step in [0.0, -5.0, f32::INFINITY] {
        assert!(matches!(
            photo_templates(view, &mask, &spec(step, &[1.0])),
            Err(PhotoError::BadRotationStep { .. })
        ));
    }
}

#[test]
fn the_turn_is_a_whole_number_of_steps() {
    assert_eq!(rotations(&spec(5.0, &[1.0])).unwrap().len(), 72);
    let r = rotations(&spec(7.0, &[1.0])).unwrap();
    assert_eq!(r.len(), 51);
    assert!((r[1] - 360.0 / 51.0).abs() < 1e-5);
    assert_eq!(rotations(&spec(400.0, &[1.0])).unwrap(), [0.0]);
}
