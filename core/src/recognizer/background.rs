//! A reference frame of the empty scene, taken with the camera where it will be when the
//! operator answers (the arm at its present pose). A skin-coloured door, wood or wall that
//! looks as it did in the reference is not the operator's hand, so it can no longer merge
//! with it or be chosen instead of it; only what changed since the reference may be skin.
//!
//! The comparison is made on the working-resolution RGB before white balance (the gains
//! change when a hand enters the frame). A frame in which most pixels changed (the light
//! changed, the camera moved) does not use the reference, and says so in its observation,
//! so a stale reference degrades to the plain colour reading rather than losing the hand.

use serde::{Deserialize, Serialize};

use alloc::vec::Vec;

use crate::image::Plane;

/// How a reference frame is compared with each frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BackgroundConfig {
    /// A working pixel has changed when |ΔR| + |ΔG| + |ΔB| against the reference reaches
    /// this (8-bit levels; with `smoothed`, the differences averaged over its 3×3 window).
    /// On the synthetic rooms, averaged, 9–11 measured best (14 and 20 lose 0.5–2.6 points
    /// calibrated); pixel by pixel, 20 (12 lets sensor noise through, 36 loses hands on
    /// similar walls).
    pub min_difference: u16,
    /// When more than this fraction of the frame changed, the reference no longer matches
    /// the scene (the light changed, the camera moved) and is not used for that frame. An
    /// operator close to the camera, face, body and arm, changes 60–70 % of it: at 0.6 such
    /// frames lost the reference and their skin-coloured walls merged with the hand (on
    /// the synthetic rooms 0.8 and 0.9 read alike, 4 frames in 1400 more than 0.6).
    pub max_changed_fraction: f32,
    /// Compare each pixel's 3×3 average with the reference's rather than the pixel alone:
    /// sensor noise averages out, so a lower `min_difference` keeps a hand a little
    /// unlike the wall behind it whole (pixel by pixel, such a hand is speckled with holes
    /// that break its outline into false fingers and cost it its score). The edges blur by
    /// one working pixel.
    pub smoothed: bool,
}

impl Default for BackgroundConfig {
    fn default() -> Self {
        BackgroundConfig {
            min_difference: 10,
            max_changed_fraction: 0.8,
            smoothed: true,
        }
    }
}

/// Whether a frame was read against a reference frame of the empty scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum BackgroundUse {
    /// No reference was set.
    None,
    /// Only pixels that changed since the reference could be skin.
    Used,
    /// Too much of the frame changed since the reference (light or camera moved): not used.
    /// Take a new reference.
    Stale,
    /// The reference was taken at another frame size or working size: not used.
    OtherSize,
}

/// The stored reference: the empty scene reduced to each working size the recogniser may
/// use (the classical stage's, and the coarser one it uses with the learned check), and the
/// frame size it was taken at.
#[derive(Debug, Clone, Default)]
pub(crate) struct Background {
    pub(crate) classical: Plane<[u8; 3]>,
    pub(crate) learned: Plane<[u8; 3]>,
    pub(crate) frame: (u32, u32),
}

impl Background {
    /// The reference for a `frame`-sized frame reduced to `work`, if it was taken at that
    /// size.
    pub(crate) fn at(&self, frame: (u32, u32), work: (usize, usize)) -> Option<&Plane<[u8; 3]>> {
        if self.frame != frame {
            return None;
        }
        [&self.classical, &self.learned]
            .into_iter()
            .find(|p| (p.width, p.height) == work)
    }
}

/// Writes 1 into `changed` where `now` differs from `reference` by at least
/// `min_difference` (sum of absolute RGB differences), 0 elsewhere; returns how many
/// changed. Works over the shortest of the three slices.
pub(crate) fn changed_into(
    reference: &[[u8; 3]],
    now: &[[u8; 3]],
    min_difference: u16,
    changed: &mut [u8],
) -> u32 {
    let mut n = 0u32;
    for ((c, a), b) in changed.iter_mut().zip(reference).zip(now) {
        let d: u16 = (0..3).map(|k| u16::from(a[k].abs_diff(b[k]))).sum();
        let hit = d >= min_difference;
        *c = u8::from(hit);
        n += u32::from(hit);
    }
    n
}

/// Scratch of [`changed_smoothed_into`], one plane per channel so the sums vectorise.
#[derive(Debug, Clone, Default)]
pub(crate) struct SmoothScratch {
    /// Each pixel's signed difference in the channel being summed.
    diff: Vec<i16>,
    /// … summed over its row's 3-pixel window.
    rows: [Vec<i16>; 3],
    /// One row's sum of the three channels' absolute 3×3 sums.
    total: Vec<u16>,
}

/// As [`changed_into`], but on the difference summed over each pixel's 3×3 window (the
/// frame's edges repeated), against 9 × `min_difference`: sensor noise averages out while
/// a hand a little unlike the wall behind it stays changed over its whole area, so its
/// mask has no speckle holes. Returns 0 and leaves `changed` alone when the sizes disagree.
pub(crate) fn changed_smoothed_into(
    reference: &Plane<[u8; 3]>,
    now: &Plane<[u8; 3]>,
    min_difference: u16,
    scratch: &mut SmoothScratch,
    changed: &mut [u8],
) -> u32 {
    let (w, h) = (now.width, now.height);
    let n = w * h;
    if n == 0 || reference.data.len() != n || now.data.len() != n || changed.len() != n {
        return 0;
    }
    let SmoothScratch { diff, rows, total } = scratch;
    for (k, r) in rows.iter_mut().enumerate() {
        diff.clear();
        diff.extend(
            reference
                .data
                .iter()
                .zip(&now.data)
                .map(|(p, q)| i16::from(q[k]) - i16::from(p[k])),
        );
        r.clear();
        r.resize(n, 0);
        for (src, out) in diff.chunks_exact(w).zip(r.chunks_exact_mut(w)) {
            for (o, win) in out[1..].iter_mut().zip(src.windows(3)) {
                *o = win[0] + win[1] + win[2];
            }
            // The row's end pixels repeated beyond its ends.
            out[0] = 2 * src[0] + src[1.min(w - 1)];
            out[w - 1] = 2 * src[w - 1] + src[w.saturating_sub(2)];
        }
    }
    // Each channel's sum is at most 9 × 255 = 2295, three of them fit a u16.
    let limit = u16::try_from(9 * u32::from(min_difference)).unwrap_or(u16::MAX);
    let mut count = 0u32;
    total.clear();
    total.resize(w, 0);
    for y in 0..h {
        let (up, down) = (y.saturating_sub(1) * w, (y + 1).min(h - 1) * w);
        total.fill(0);
        for r in rows.iter() {
            let (a, b, c) = (&r[up..][..w], &r[y * w..][..w], &r[down..][..w]);
            for (((t, &p), &q), &s) in total.iter_mut().zip(a).zip(b).zip(c) {
                *t += (p + q + s).unsigned_abs();
            }
        }
        for (c, &t) in changed[y * w..][..w].iter_mut().zip(total.iter()) {
            let hit = t >= limit;
            *c = u8::from(hit);
            count += u32::from(hit);
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The count is the number of ones, and a one is exactly a large enough difference.
        #[test]
        fn changed_marks_exactly_the_pixels_that_differ_enough(
            px in proptest::collection::vec(
                (proptest::array::uniform3(proptest::num::u8::ANY),
                 proptest::array::uniform3(proptest::num::u8::ANY)), 0..60),
            min in 0u16..800,
        ) {
            let (a, b): (std::vec::Vec<_>, std::vec::Vec<_>) = px.iter().copied().unzip();
            let mut out = std::vec![9u8; px.len()];
            let n = changed_into(&a, &b, min, &mut out);
            prop_assert_eq!(n as usize, out.iter().filter(|&&v| v == 1).count());
            for ((&o, p), q) in out.iter().zip(&a).zip(&b) {
                let d: i32 = (0..3).map(|k| (i32::from(p[k]) - i32::from(q[k])).abs()).sum();
                prop_assert_eq!(o, u8::from(d >= i32::from(min)));
            }
        }
    }

    fn plane(w: usize, h: usize, data: std::vec::Vec<[u8; 3]>) -> Plane<[u8; 3]> {
        Plane {
            width: w,
            height: h,
            data,
        }
    }

    proptest! {
        /// The smoothed comparison is the plain 3×3 sum of the signed differences with the
        /// frame's edge pixels repeated, however small the frame.
        #[test]
        fn smoothed_is_the_windowed_sum_of_the_differences(
            (w, h, a, b) in (1usize..7, 1usize..7).prop_flat_map(|(w, h)| {
                let px = || proptest::collection::vec(
                    proptest::array::uniform3(proptest::num::u8::ANY), w * h);
                (Just(w), Just(h), px(), px())
            }),
            min in 0u16..300,
        ) {
            let (reference, now) = (plane(w, h, a), plane(w, h, b));
            let mut out = std::vec![9u8; w * h];
            let n = changed_smoothed_into(
                &reference, &now, min, &mut SmoothScratch::default(), &mut out);
            let at = |x: isize, y: isize, k: usize| -> i32 {
                let (x, y) = (x.clamp(0, w as isize - 1) as usize, y.clamp(0, h as isize - 1) as usize);
                i32::from(now.data[y * w + x][k]) - i32::from(reference.data[y * w + x][k])
            };
            for y in 0..h as isize {
                for x in 0..w as isize {
                    let sum: i32 = (0..3)
                        .map(|k| {
                            let mut s = 0;
                            for dy in -1..=1 {
                                for dx in -1..=1 {
                                    s += at(x + dx, y + dy, k);
                                }
                            }
                            s.abs()
                        })
                        .sum();
                    prop_assert_eq!(out[y as usize * w + x as usize], u8::from(sum >= 9 * i32::from(min)));
                }
            }
            prop_assert_eq!(n as usize, out.iter().filter(|&&v| v == 1).count());
        }
    }

    /// A hand only a little unlike the wall behind it, under sensor noise: pixel by pixel
    /// it is full of holes; averaged over 3×3 it is whole, and less of the bare wall is marked.
    #[test]
    fn smoothing_fills_a_faint_hand_and_keeps_the_noise_out() {
        let (w, h) = (40usize, 30usize);
        let mut state = 12345u32;
        let mut noise = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            // About ±6 levels per channel, roughly as a webcam's sensor noise.
            ((state >> 24) % 13) as i16 - 6
        };
        let wall = [150u8, 120, 100];
        let mut now = std::vec::Vec::new();
        let mut reference = std::vec::Vec::new();
        let inside = |x: usize, y: usize| (10..30).contains(&x) && (8..22).contains(&y);
        for y in 0..h {
            for x in 0..w {
                let base = if inside(x, y) {
                    [158u8, 126, 106]
                } else {
                    wall
                };
                now.push(base.map(|c| (i16::from(c) + noise()).clamp(0, 255) as u8));
                reference.push(wall.map(|c| (i16::from(c) + noise()).clamp(0, 255) as u8));
            }
        }
        let (reference, now) = (plane(w, h, reference), plane(w, h, now));
        let mut plain = std::vec![0u8; w * h];
        let mut smooth = std::vec![0u8; w * h];
        changed_into(&reference.data, &now.data, 20, &mut plain);
        changed_smoothed_into(
            &reference,
            &now,
            10,
            &mut SmoothScratch::default(),
            &mut smooth,
        );
        let holes = |m: &[u8]| {
            (9..21)
                .flat_map(|y| (11..29).map(move |x| (x, y)))
                .filter(|&(x, y)| m[y * w + x] == 0)
                .count()
        };
        let wall_hits = |m: &[u8]| {
            (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .filter(|&(x, y)| !(8..32).contains(&x) || !(6..24).contains(&y))
                .filter(|&(x, y)| m[y * w + x] == 1)
                .count()
        };
        // Pixel by pixel at the old default threshold, 20: (about 90 of the 216 inner pixels
        // missed, 99 wall pixels marked); averaged at 10: none missed, 8 wall pixels (single
        // ones, which the mask's majority filter removes).
        assert!(
            holes(&plain) > 40,
            "pixel by pixel: {} holes",
            holes(&plain)
        );
        assert_eq!(holes(&smooth), 0);
        assert!(
            wall_hits(&smooth) * 5 < wall_hits(&plain),
            "{} wall pixels marked averaged, {} pixel by pixel",
            wall_hits(&smooth),
            wall_hits(&plain)
        );
    }

    #[test]
    fn an_identical_frame_has_nothing_changed() {
        let a = [[10u8, 200, 30]; 16];
        let mut out = [1u8; 16];
        assert_eq!(changed_into(&a, &a, 1, &mut out), 0);
        assert!(out.iter().all(|&v| v == 0));
    }
}
