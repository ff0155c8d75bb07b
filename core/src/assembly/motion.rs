//! The hand-motion feature: how a point (a fingertip) moved over a short window.
//!
//! The window is cut into chunks of consecutive positions; each chunk's first principal
//! axis says along which line the point moved then. Two chunks `offset` frames apart give
//! a normal `n = v₁ × v₂`; the angle θ between `n` and the reference axis (the base plate's
//! axis, or the camera's for image tracks) is histogrammed over the window. A rotary motion
//! (screwing about the shaft) turns the chunk axes in the plane normal to the shaft, so `n`
//! lies along it (θ ≈ 0); a straight motion (inserting along the shaft) keeps the axes
//! parallel, so `n` vanishes.
//!
//! Beyond the design, two outcomes the θ histogram cannot express get bins of their own:
//! **parallel** (the two axes within `parallel_deg` of each other: `n` has no direction)
//! and **still** (neither chunk moved more than `still_extent`: the axes are noise). The
//! histogram is normalised to sum 1, so windows of any length compare.

use alloc::vec::Vec;
use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::pca::principal_axes;

/// How the motion histogram is taken. Lengths in the track's own unit (pixels for image
/// tracks, millimetres for joints in the base plate's frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionConfig {
    /// Frames per window: the histogram at a frame looks at this many positions.
    pub window: usize,
    /// Positions per chunk (≥ 3: a principal axis needs a spread).
    pub chunk: usize,
    /// Frames between the two chunks whose axes are crossed.
    pub offset: usize,
    /// A chunk whose spread (standard deviation along its first axis) is below this did
    /// not move.
    pub still_extent: f32,
    /// Two chunk axes closer than this angle (degrees) are parallel.
    pub parallel_deg: f32,
    /// Bins of θ over [0°, 90°] (θ is folded: an axis has no sign).
    pub theta_bins: usize,
    /// Half-width of the centred moving average the track is smoothed with first (0: not
    /// smoothed): a landmark net's per-frame jitter would otherwise turn a slow straight
    /// motion into noise.
    #[serde(default)]
    pub smooth: usize,
}

impl Default for MotionConfig {
    /// The shape chosen on the even rows of `hand-tracks` (16-frame windows, image pixels).
    fn default() -> Self {
        MotionConfig {
            window: 16,
            chunk: 5,
            offset: 2,
            still_extent: 3.0,
            parallel_deg: 20.0,
            theta_bins: 3,
            smooth: 0,
        }
    }
}

/// Why no histogram was taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    /// The track is shorter than one chunk pair.
    #[error("a track of {len} positions is too short: the motion feature needs at least {need} (chunk + offset)")]
    TooShort {
        /// Positions given.
        len: usize,
        /// Positions needed.
        need: usize,
    },
    /// A position is NaN or infinite.
    #[error("position {index} of the track is not a finite number")]
    NonFinite {
        /// Its index.
        index: usize,
    },
    /// The reference axis has no direction.
    #[error("the reference axis has zero length or is not finite")]
    BadReference,
    /// The configuration cannot work.
    #[error("motion config: {0}")]
    BadConfig(&'static str),
}

impl MotionConfig {
    /// Checks that the configuration can produce a histogram.
    ///
    /// # Errors
    /// [`MotionError::BadConfig`] naming the field at fault.
    pub fn validate(&self) -> Result<(), MotionError> {
        let bad = MotionError::BadConfig;
        if self.chunk < 3 || self.chunk > 64 {
            return Err(bad("chunk must be 3–64 positions"));
        }
        if self.offset == 0 || self.offset > 64 {
            return Err(bad("offset must be 1–64 frames"));
        }
        if self.window < self.chunk + self.offset || self.window > 1024 {
            return Err(bad(
                "window must hold chunk + offset positions and be at most 1024",
            ));
        }
        if !self.still_extent.is_finite() || self.still_extent < 0.0 {
            return Err(bad("still_extent must be a finite length ≥ 0"));
        }
        if !(self.parallel_deg > 0.0 && self.parallel_deg < 90.0) {
            return Err(bad("parallel_deg must be between 0 and 90"));
        }
        if self.theta_bins == 0 || self.theta_bins > 18 {
            return Err(bad("theta_bins must be 1–18"));
        }
        if self.smooth > 16 {
            return Err(bad("smooth must be 0–16 frames"));
        }
        Ok(())
    }

    /// Length of the histogram: θ bins, then parallel, then still.
    #[must_use]
    pub fn bins(&self) -> usize {
        self.theta_bins + 2
    }

    /// Index of the parallel bin.
    #[must_use]
    pub fn parallel_bin(&self) -> usize {
        self.theta_bins
    }

    /// Index of the still bin.
    #[must_use]
    pub fn still_bin(&self) -> usize {
        self.theta_bins + 1
    }
}

/// The motion histogram of `track` (positions in consecutive frames) about `reference`,
/// summing to 1.
///
/// # Errors
/// A bad configuration, a track shorter than one chunk pair, a non-finite position or a
/// reference axis without direction.
pub fn motion_histogram(
    track: &[Vec3],
    reference: Vec3,
    config: &MotionConfig,
) -> Result<Vec<f32>, MotionError> {
    config.validate()?;
    let need = config.chunk + config.offset;
    if track.len() < need {
        return Err(MotionError::TooShort {
            len: track.len(),
            need,
        });
    }
    if let Some(index) = track.iter().position(|p| !p.is_finite()) {
        return Err(MotionError::NonFinite { index });
    }
    let reference = reference.try_normalize().ok_or(MotionError::BadReference)?;
    let smoothed = smoothed(track, config.smooth);
    let chunks: Vec<(Vec3, f32)> = smoothed
        .windows(config.chunk)
        .filter_map(principal_axes)
        .map(|pa| (pa.first(), pa.extent()))
        .collect();
    let sin_parallel = libm::sinf(config.parallel_deg.to_radians());
    let mut histogram = alloc::vec![0.0f32; config.bins()];
    let pairs = chunks.len().saturating_sub(config.offset);
    for s in 0..pairs {
        let (a, ea) = chunks[s];
        let (b, eb) = chunks[s + config.offset];
        let bin = if ea.max(eb) < config.still_extent {
            config.still_bin()
        } else {
            let n = a.cross(b);
            let m = n.length();
            if m < sin_parallel {
                config.parallel_bin()
            } else {
                let cos = (n.dot(reference).abs() / m).min(1.0);
                let theta = libm::acosf(cos).to_degrees();
                ((theta / 90.0 * config.theta_bins as f32) as usize).min(config.theta_bins - 1)
            }
        };
        histogram[bin] += 1.0;
    }
    let total = pairs.max(1) as f32;
    for h in &mut histogram {
        *h /= total;
    }
    Ok(histogram)
}

/// The centred moving average of `track` with half-width `half` (shorter at the ends).
#[must_use]
pub fn smoothed(track: &[Vec3], half: usize) -> Vec<Vec3> {
    if half == 0 {
        return track.to_vec();
    }
    (0..track.len())
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(track.len());
            track[lo..hi].iter().fold(Vec3::ZERO, |a, p| a + *p) / (hi - lo) as f32
        })
        .collect()
}

/// A point track of image positions (pixels, y down) as 3-D points on the image plane,
/// whose reference axis is the camera's (+z).
#[must_use]
pub fn image_track(points: &[[f32; 2]]) -> Vec<Vec3> {
    points.iter().map(|p| Vec3::new(p[0], p[1], 0.0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::TAU;
    use proptest::prelude::*;

    fn circle(n: usize, r: f32, turns: f32) -> Vec<Vec3> {
        (0..n)
            .map(|k| {
                let a = TAU * turns * k as f32 / n as f32;
                Vec3::new(r * libm::cosf(a), r * libm::sinf(a), 0.0)
            })
            .collect()
    }

    #[test]
    fn a_circle_about_the_reference_fills_the_first_theta_bin() {
        let c = MotionConfig::default();
        let h = motion_histogram(&circle(16, 40.0, 1.0), Vec3::Z, &c).unwrap();
        assert!(h[0] > 0.99, "{h:?}");
    }

    #[test]
    fn a_circle_about_a_perpendicular_axis_fills_the_last_theta_bin() {
        let c = MotionConfig::default();
        let track: Vec<Vec3> = circle(16, 40.0, 1.0)
            .into_iter()
            .map(|p| Vec3::new(p.x, 0.0, p.y))
            .collect();
        let h = motion_histogram(&track, Vec3::Z, &c).unwrap();
        assert!(h[c.theta_bins - 1] > 0.99, "{h:?}");
    }

    #[test]
    fn a_straight_motion_is_parallel_and_a_still_point_is_still() {
        let c = MotionConfig::default();
        let line: Vec<Vec3> = (0..16)
            .map(|k| Vec3::new(0.0, 0.0, 4.0 * k as f32))
            .collect();
        let h = motion_histogram(&line, Vec3::Z, &c).unwrap();
        assert_eq!(h[c.parallel_bin()], 1.0, "{h:?}");
        let still: Vec<Vec3> = (0..16)
            .map(|k| Vec3::new((k % 2) as f32, (k % 3) as f32 * 0.5, 0.0))
            .collect();
        let h = motion_histogram(&still, Vec3::Z, &c).unwrap();
        assert_eq!(h[c.still_bin()], 1.0, "{h:?}");
    }

    #[test]
    fn smoothing_keeps_a_line_and_shrinks_jitter() {
        let line: Vec<Vec3> = (0..9).map(|k| Vec3::new(k as f32, 0.0, 0.0)).collect();
        let s = smoothed(&line, 2);
        assert_eq!(s[4], line[4]);
        assert_eq!(s[0], Vec3::new(1.0, 0.0, 0.0));
        let jitter: Vec<Vec3> = (0..9)
            .map(|k| Vec3::new(0.0, (k % 2) as f32 * 2.0 - 1.0, 0.0))
            .collect();
        assert!(smoothed(&jitter, 2)[4].y.abs() < 0.21);
        assert_eq!(smoothed(&line, 0), line);
    }

    #[test]
    fn bad_tracks_and_configs_are_typed_errors() {
        let c = MotionConfig::default();
        assert_eq!(
            motion_histogram(&[Vec3::ZERO; 4], Vec3::Z, &c),
            Err(MotionError::TooShort { len: 4, need: 7 })
        );
        let mut t = circle(16, 10.0, 1.0);
        t[3].y = f32::INFINITY;
        assert_eq!(
            motion_histogram(&t, Vec3::Z, &c),
            Err(MotionError::NonFinite { index: 3 })
        );
        assert_eq!(
            motion_histogram(&circle(16, 10.0, 1.0), Vec3::ZERO, &c),
            Err(MotionError::BadReference)
        );
        let bad = MotionConfig { chunk: 2, ..c };
        assert!(matches!(
            motion_histogram(&circle(16, 10.0, 1.0), Vec3::Z, &bad),
            Err(MotionError::BadConfig(_))
        ));
    }

    proptest! {
        // The histogram sums to 1 and does not depend on where the track lies or which way
        // round the reference axis points.
        #[test]
        fn sums_to_one_and_is_translation_invariant(
            pts in proptest::collection::vec((-30.0f32..30.0, -30.0f32..30.0, -30.0f32..30.0), 7..40),
            shift in (-500.0f32..500.0, -500.0f32..500.0, -500.0f32..500.0),
        ) {
            let c = MotionConfig { window: 40, ..MotionConfig::default() };
            let track: Vec<Vec3> = pts.iter().map(|&(x, y, z)| Vec3::new(x, y, z)).collect();
            let h = motion_histogram(&track, Vec3::Z, &c).unwrap();
            let sum: f32 = h.iter().sum();
            prop_assert!((sum - 1.0).abs() < 1e-5);
            let flipped = motion_histogram(&track, -Vec3::Z, &c).unwrap();
            prop_assert_eq!(&h, &flipped);
            // Exact equality under a shift is too strict for f32 PCA; the bins may move for
            // pairs on a bin edge, so compare in total variation.
            let s = Vec3::new(shift.0, shift.1, shift.2);
            let moved: Vec<Vec3> = track.iter().map(|p| *p + s).collect();
            let g = motion_histogram(&moved, Vec3::Z, &c).unwrap();
            let tv: f32 = h.iter().zip(&g).map(|(a, b)| (a - b).abs()).sum();
            prop_assert!(tv <= 0.5, "{h:?} vs {g:?}");
        }
    }
}
