//! Every threshold of the recogniser, in one serde-able value (the paper's values as
//! defaults where they help).

use crate::image::skin::ChromaGaussian;
use crate::pose::DecisionThresholds;
use serde::{Deserialize, Serialize};

/// An inclusive `[min, max]` range with a soft tolerance outside it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SoftRange {
    /// Lower end.
    pub min: f32,
    /// Upper end.
    pub max: f32,
    /// How far outside the range the evidence falls to about 37 % (exp(−1)).
    pub tolerance: f32,
}

impl SoftRange {
    /// 1 inside the range, falling as a Gaussian outside it.
    #[must_use]
    pub fn evidence(&self, v: f32) -> f32 {
        let d = if v < self.min {
            self.min - v
        } else if v > self.max {
            v - self.max
        } else {
            0.0
        };
        let t = self.tolerance.max(1e-6);
        libm::expf(-(d / t) * (d / t))
    }
}

/// The paper's shape filters, used as soft evidence (they reject most real hands as gates).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShapeRanges {
    /// area / convex-hull area; the paper's [0.6, 0.75].
    pub solidity: SoftRange,
    /// 4π·area / perimeter²; the paper's [0.1, 0.25].
    pub circularity: SoftRange,
    /// area / bounding-box area; the paper's [0.4, 0.6].
    pub extent: SoftRange,
}

impl Default for ShapeRanges {
    fn default() -> Self {
        ShapeRanges {
            solidity: SoftRange {
                min: 0.6,
                max: 0.75,
                tolerance: 0.15,
            },
            circularity: SoftRange {
                min: 0.1,
                max: 0.25,
                tolerance: 0.15,
            },
            extent: SoftRange {
                min: 0.4,
                max: 0.6,
                tolerance: 0.15,
            },
        }
    }
}

/// All recogniser settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RecognizerConfig {
    /// The working width: frames are reduced by the integer factor that brings them
    /// nearest to this size (see [`work_scale`]). 240 × 180 reduces 640 × 480 by 3, which
    /// measured as accurate as by 2 on real rooms and synthetic scenes, at half the cost.
    #[serde(alias = "max_work_width")]
    pub work_width: u32,
    /// … and height.
    #[serde(alias = "max_work_height")]
    pub work_height: u32,
    /// Normalise the illumination colour from the frame's bright pixels.
    pub white_balance: bool,
    /// Fraction of brightest pixels taken as the white reference (0.5 measured best on
    /// real rooms: between white-patch and grey-world).
    pub wb_top_fraction: f32,
    /// Largest per-channel white-balance gain (and 1/gain the smallest).
    pub wb_max_gain: f32,
    /// The population skin model used until calibration.
    pub skin_prior: ChromaGaussian,
    /// Squared Mahalanobis distance at which the prior's skin score reaches 0.
    pub skin_max_d2: f32,
    /// Skin score (0–255) a pixel needs to be skin.
    pub skin_min_score: u8,
    /// Skin is never near-neutral: Cr must exceed 128 by this much.
    pub min_cr_excess: u8,
    /// Skin is redder than it is blue: Cr − Cb must reach this (walls and ceilings under
    /// warm light have Cr above 128 too, but far less Cr − Cb).
    pub min_cr_minus_cb: i16,
    /// A skin pixel needs this many skin pixels in its 3×3 neighbourhood (itself included);
    /// removes speckle that would join the hand to the background.
    pub majority: u8,
    /// Darkest luma taken as skin.
    pub luma_min: u8,
    /// Brightest luma taken as skin (blown highlights carry no colour).
    pub luma_max: u8,
    /// Re-segment with a model fitted to the chosen hand's own colour.
    pub adapt: bool,
    /// Squared Mahalanobis distance at which the adapted model's score reaches 0.
    pub adapt_max_d2: f32,
    /// Smallest chroma variance of an adapted or calibrated model.
    pub adapt_min_var: f32,
    /// Regions smaller than this fraction of the working frame are ignored.
    pub min_region_fraction: f32,
    /// At most this many regions (largest first) are analysed as hands.
    pub max_candidates: usize,
    /// The paper's shape ranges, as soft evidence.
    pub shape: ShapeRanges,
    /// Weight of the shape evidence in a candidate's score.
    pub shape_weight: f32,
    /// Weight of the region's size relative to the largest region.
    pub size_weight: f32,
    /// A region at least this solid (area / hull area) has no valleys between fingers:
    /// its protrusions count as fingers only as much as a fist's would.
    pub convex_solidity: f32,
    /// A chosen region needs at least this score to count as a hand.
    pub min_hand_score: f32,
    /// Radius of the circle that separates fingers from the palm, × the palm radius.
    pub palm_circle_ratio: f32,
    /// A finger reaches at least this far beyond the circle, × the palm radius.
    pub finger_min_length_ratio: f32,
    /// A finger's tip lies above this line, × the palm radius along the axis below the palm
    /// centre (a spread thumb may point downward, beside a folded index most of all; the
    /// wrist is at about −1).
    pub finger_min_tip_ratio: f32,
    /// Width of one finger, × the palm radius: fingers crossing a counting circle are
    /// runs at least 0.3 of it wide.
    pub finger_width_ratio: f32,
    /// A protrusion at least this wide (× palm radius) and not a finger group is a forearm.
    pub forearm_min_width_ratio: f32,
    /// The thumb points at least this far from the hand's axis (degrees).
    pub thumb_min_angle_deg: f32,
    /// … and is separated from its neighbour by at least this angle (degrees).
    pub thumb_min_gap_deg: f32,
    /// … and leaves the palm circle no higher than this along the axis, × the palm radius
    /// (fingers leave it near the top; the thumb beside the palm centre).
    pub thumb_max_base_ratio: f32,
    /// A lone segment is a thumbs-up when it is at most this long (× palm radius; a raised
    /// index is 1.3 or more) …
    pub single_thumb_max_length_ratio: f32,
    /// … and leans at least this far from the axis (degrees).
    pub single_thumb_min_angle_deg: f32,
    /// A lone segment is also a thumbs-up when its tip rises no higher than this above the
    /// palm centre along the axis, × the palm radius, however upright: a thumbs-up's tip
    /// clears the fist by little, a raised index's by a finger's length. 2.35 measured
    /// best with the real photos (2.5 reads more drawn thumbs, and 8 more real raised
    /// indexes as thumbs).
    pub single_thumb_max_tip_ratio: f32,
    /// The decision table's θmax thresholds.
    pub decision: DecisionThresholds,
    /// How a reference frame of the empty scene, when set, is compared with each frame.
    pub background: super::background::BackgroundConfig,
    /// With a calibration and a reference frame of the empty scene in use, the Cr and
    /// Cr − Cb gates are lowered to the operator's mean less this many standard deviations
    /// when that is lower (0 = the fixed gates always). 2 measured best on the synthetic
    /// rooms (2.5 and 3 a little lower). Without a reference the fixed gates stay: lowered,
    /// they let near-neutral walls in (one simulated run went from 16 to 54 corrections).
    pub calibrated_gate_sd: f32,
    /// The learned second stage (used when a landmark model is loaded).
    pub landmarks: super::verifier::VerifierConfig,
}

impl Default for RecognizerConfig {
    fn default() -> Self {
        RecognizerConfig {
            work_width: 240,
            work_height: 180,
            white_balance: true,
            wb_top_fraction: 0.5,
            wb_max_gain: 1.5,
            skin_prior: ChromaGaussian::PRIOR,
            skin_max_d2: 9.0,
            skin_min_score: 1,
            min_cr_excess: 6,
            min_cr_minus_cb: 0,
            majority: 5,
            luma_min: 30,
            luma_max: 250,
            adapt: true,
            adapt_max_d2: 9.0,
            adapt_min_var: 9.0,
            min_region_fraction: 0.003,
            max_candidates: 6,
            shape: ShapeRanges::default(),
            shape_weight: 0.5,
            size_weight: 0.4,
            convex_solidity: 0.9,
            min_hand_score: 0.5,
            palm_circle_ratio: 1.35,
            finger_min_length_ratio: 0.45,
            finger_min_tip_ratio: 0.9,
            finger_width_ratio: 0.45,
            forearm_min_width_ratio: 0.95,
            thumb_min_angle_deg: 40.0,
            thumb_min_gap_deg: 28.0,
            thumb_max_base_ratio: 0.75,
            single_thumb_max_length_ratio: 1.27,
            single_thumb_min_angle_deg: 18.0,
            single_thumb_max_tip_ratio: 2.35,
            decision: DecisionThresholds::default(),
            background: super::background::BackgroundConfig::default(),
            calibrated_gate_sd: 2.0,
            landmarks: super::verifier::VerifierConfig::default(),
        }
    }
}

/// The integer reduction factor that brings a `width × height` frame nearest to a
/// `work_width × work_height` working size: per axis the nearest integer ratio, the larger
/// of the two, at least 1. Nearest, not "fits within": 320 × 240 stays whole for a
/// 240 × 180 target, where rounding up would halve it.
#[must_use]
pub fn work_scale(width: u32, height: u32, work_width: u32, work_height: u32) -> u32 {
    let nearest = |n: u32, target: u32| {
        let t = target.max(16);
        (n.saturating_add(t / 2) / t).max(1)
    };
    nearest(width, work_width).max(nearest(height, work_height))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_scale_is_the_nearest_integer_reduction() {
        let c = RecognizerConfig::default();
        let at = |w, h| work_scale(w, h, c.work_width, c.work_height);
        assert_eq!(at(640, 480), 3);
        assert_eq!(at(320, 240), 1);
        assert_eq!(at(1920, 1080), 8);
        assert_eq!(at(1280, 720), 5);
        assert_eq!(at(100, 100), 1);
        assert_eq!(at(1, 1), 1);
        // Degenerate targets are clamped, never a division by zero.
        assert_eq!(work_scale(640, 480, 0, 0), 40);
        assert_eq!(work_scale(u32::MAX, u32::MAX, 240, 180), u32::MAX / 180);
        // The learned check's 160 × 120.
        assert_eq!(work_scale(640, 480, 160, 120), 4);
        assert_eq!(work_scale(1920, 1080, 160, 120), 12);
    }
}
