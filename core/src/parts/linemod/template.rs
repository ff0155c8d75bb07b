//! Templates: scattered strong-gradient features of a masked view on both pyramid levels.

use alloc::vec::Vec;

use super::gradient::{half_plane, pyramid, quantised_orientations, GradientScratch, Rgb};
use super::{Feature, LinemodConfig, LinemodError, Template};
use crate::image::plane::Plane;
use crate::image::ImageView;

/// The inclusive bounding box `[x0, y0, x1, y1]` of the non-zero pixels of `mask`; its
/// top-left is a template's origin.
pub(crate) fn bounding_box(mask: &Plane<u8>) -> Option<[usize; 4]> {
    let mut b: Option<[usize; 4]> = None;
    for (y, r) in mask.data.chunks_exact(mask.width.max(1)).enumerate() {
        let (Some(first), Some(last)) = (
            r.iter().position(|&v| v != 0),
            r.iter().rposition(|&v| v != 0),
        ) else {
            continue;
        };
        b = Some(match b {
            None => [first, y, last, y],
            Some([x0, y0, x1, _]) => [x0.min(first), y0, x1.max(last), y],
        });
    }
    b
}

/// Whether (x, y) or one of its 8 neighbours is set in `mask` (a 3×3 dilation).
fn near_mask(mask: &Plane<u8>, x: usize, y: usize) -> bool {
    let (x, y) = (x as isize, y as isize);
    (-1..=1).any(|dy| (-1..=1).any(|dx| mask.get(x + dx, y + dy).is_some_and(|v| v != 0)))
}

/// The features of one pyramid level: pixels inside `bbox` within one pixel of the mask,
/// with an orientation and a magnitude² above `strong²`, scattered as OpenCV's
/// `selectScatteredFeatures`; coordinates relative to the box's top-left.
fn level_features(
    rgb: &Rgb,
    mask: &Plane<u8>,
    bbox: [usize; 4],
    config: &LinemodConfig,
    count: usize,
) -> Vec<Feature> {
    let (mut ori, mut mag) = (Plane::default(), Plane::default());
    let mut scratch = GradientScratch::default();
    quantised_orientations(
        rgb,
        config.weak_threshold,
        &mut scratch,
        &mut ori,
        Some(&mut mag),
    );
    let strong_sq = u64::from(config.strong_threshold) * u64::from(config.strong_threshold);
    let [x0, y0, x1, y1] = bbox;
    // (magnitude², x, y, label) of every candidate.
    let mut candidates: Vec<(u32, usize, usize, u8)> = Vec::new();
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (Some(o), Some(m)) = (
                ori.get(x as isize, y as isize),
                mag.get(x as isize, y as isize),
            ) else {
                continue;
            };
            if o != 0 && u64::from(m) > strong_sq && near_mask(mask, x, y) {
                candidates.push((m, x, y, o.trailing_zeros() as u8));
            }
        }
    }
    candidates.sort_unstable_by_key(|&(m, x, y, _)| (core::cmp::Reverse(m), y, x));
    let chosen = scatter(&candidates, count);
    chosen
        .into_iter()
        .map(|(_, x, y, label)| Feature {
            x: (x - x0) as u16,
            y: (y - y0) as u16,
            label,
        })
        .collect()
}

/// Greedy scattering: keep candidates (strongest first) at least `d` apart from those kept,
/// starting from `d = candidates / count + 1` and lowering `d` by one after each pass, until
/// `count` are kept (all of them when there are at most `count`).
fn scatter(candidates: &[(u32, usize, usize, u8)], count: usize) -> Vec<(u32, usize, usize, u8)> {
    if candidates.len() <= count {
        return candidates.to_vec();
    }
    let mut taken = alloc::vec![false; candidates.len()];
    let mut kept: Vec<(u32, usize, usize, u8)> = Vec::with_capacity(count);
    let mut d = candidates.len() / count.max(1) + 1;
    while kept.len() < count {
        let d_sq = d * d;
        for (c, t) in candidates.iter().zip(taken.iter_mut()) {
            if kept.len() >= count {
                break;
            }
            let far = kept.iter().all(|k| {
                let (dx, dy) = (c.1.abs_diff(k.1), c.2.abs_diff(k.2));
                dx * dx + dy * dy >= d_sq
            });
            if !*t && far {
                *t = true;
                kept.push(*c);
            }
        }
        if d == 0 {
            break;
        }
        d -= 1;
    }
    kept
}

/// Extracts a template from `image` (a view of the part, e.g. rendered on black) and `mask`
/// (non-zero on the part, same size): up to `config.num_features` features at level 0 and
/// `config.num_features_coarse` at level 1 (from the half-size image and mask), inside the
/// mask dilated by one pixel so that the silhouette's edge counts, and within the mask's
/// bounding box, whose top-left is the template's origin and whose size is the template's.
pub fn extract_template(
    image: ImageView<'_>,
    mask: &Plane<u8>,
    config: &LinemodConfig,
) -> Result<Template, LinemodError> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    if mask.width != w || mask.height != h || mask.data.len() != w * h {
        return Err(LinemodError::MaskSizeMismatch {
            mask_width: mask.width,
            mask_height: mask.height,
            image_width: w,
            image_height: h,
        });
    }
    let bbox = bounding_box(mask).ok_or(LinemodError::EmptyMask)?;
    let mut levels: [Rgb; 2] = Default::default();
    pyramid(image, config.smooth, &mut levels, &mut Default::default());
    let [rgb, half] = &levels;
    let level0 = level_features(rgb, mask, bbox, config, config.num_features);
    let mut mask1 = Plane::default();
    half_plane(mask, &mut mask1, |a, b, c, d| a | b | c | d);
    let [x0, y0, x1, y1] = bbox;
    let bbox1 = [x0 / 2, y0 / 2, x1 / 2, y1 / 2];
    let level1 = level_features(half, &mask1, bbox1, config, config.num_features_coarse);
    let needed = config.min_features.max(1);
    for (level, f) in [&level0, &level1].into_iter().enumerate() {
        if f.len() < needed {
            return Err(LinemodError::TooFewFeatures {
                level,
                found: f.len(),
                needed,
            });
        }
    }
    Ok(Template {
        width: (x1 - x0 + 1) as u16,
        height: (y1 - y0 + 1) as u16,
        levels: [level0, level1],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::PixelFormat;
    use alloc::vec;

    fn square(w: usize, h: usize, r: core::ops::Range<usize>) -> (Vec<u8>, Plane<u8>) {
        let mut px = vec![0u8; w * h * 3];
        let mut mask = Plane::default();
        mask.reset(w, h, 0);
        for y in r.clone() {
            for x in r.clone() {
                px[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[200, 120, 40]);
                mask.data[y * w + x] = 255;
            }
        }
        (px, mask)
    }

    #[test]
    fn errors_say_what_is_wrong() {
        let cfg = LinemodConfig::default();
        let (px, mask) = square(32, 32, 8..24);
        let view = ImageView::packed(&px, 32, 32, PixelFormat::Rgb8).unwrap();
        let mut empty = Plane::default();
        empty.reset(32, 32, 0);
        assert_eq!(
            extract_template(view, &empty, &cfg),
            Err(LinemodError::EmptyMask)
        );
        let mut small = Plane::default();
        small.reset(31, 32, 1);
        assert!(matches!(
            extract_template(view, &small, &cfg),
            Err(LinemodError::MaskSizeMismatch {
                mask_width: 31,
                image_width: 32,
                ..
            })
        ));
        // A flat part has no gradients inside: only its silhouette, too few for 200.
        let many = LinemodConfig {
            min_features: 200,
            num_features: 300,
            ..cfg.clone()
        };
        assert!(matches!(
            extract_template(view, &mask, &many),
            Err(LinemodError::TooFewFeatures { level: 0, .. })
        ));
        let flat = vec![90u8; 32 * 32 * 3];
        let flat = ImageView::packed(&flat, 32, 32, PixelFormat::Rgb8).unwrap();
        assert!(matches!(
            extract_template(flat, &mask, &cfg),
            Err(LinemodError::TooFewFeatures { found: 0, .. })
        ));
        let t = extract_template(view, &mask, &cfg).unwrap();
        assert_eq!((t.width, t.height), (16, 16));
        assert!(t.levels[0].len() >= cfg.min_features && t.levels[0].len() <= cfg.num_features);
        assert!(t.levels[0]
            .iter()
            .all(|f| f.x < 16 && f.y < 16 && f.label < 8));
        assert!(t.levels[1].iter().all(|f| f.x < 8 && f.y < 8));
    }

    #[test]
    fn scattering_keeps_the_strongest_far_apart() {
        let c: Vec<_> = (0..100)
            .map(|i| (1000 - i as u32, i % 10, i / 10, 0))
            .collect();
        let kept = scatter(&c, 10);
        assert_eq!(kept.len(), 10);
        assert_eq!(kept[0], c[0]);
        for (i, a) in kept.iter().enumerate() {
            for b in &kept[i + 1..] {
                assert!(a.1.abs_diff(b.1) + a.2.abs_diff(b.2) >= 2, "{a:?} {b:?}");
            }
        }
        assert_eq!(scatter(&c[..5], 10).len(), 5);
    }
}
