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

use crate::image::Plane;

/// How a reference frame is compared with each frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BackgroundConfig {
    /// A working pixel has changed when |ΔR| + |ΔG| + |ΔB| against the reference reaches
    /// this (8-bit levels). On the synthetic rooms 20 measured best (16 and 24 lose 1–2
    /// points; 12 lets sensor noise through, 36 loses hands on similar walls).
    pub min_difference: u16,
    /// When more than this fraction of the frame changed, the reference no longer matches
    /// the scene and is not used for that frame.
    pub max_changed_fraction: f32,
}

impl Default for BackgroundConfig {
    fn default() -> Self {
        BackgroundConfig {
            min_difference: 20,
            max_changed_fraction: 0.6,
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

    #[test]
    fn an_identical_frame_has_nothing_changed() {
        let a = [[10u8, 200, 30]; 16];
        let mut out = [1u8; 16];
        assert_eq!(changed_into(&a, &a, 1, &mut out), 0);
        assert!(out.iter().all(|&v| v == 0));
    }
}
