//! Every threshold of the recogniser, in one serde-able value (the paper's values as
//! defaults where they help), and the ranges a configuration must keep to: a config file can
//! hold anything, so [`RecognizerConfig::validate`] refuses, naming the field and its range,
//! every value that would panic, overflow, loop without bound or silently read nothing.

use crate::image::skin::{ChromaGaussian, SkinModelError};
use crate::pose::DecisionThresholds;
use alloc::vec::Vec;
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

/// All recogniser settings. Any value serde accepts can be written here; the ones that
/// could panic, overflow or read nothing are refused by [`RecognizerConfig::validate`],
/// which names the field and its range.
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
    /// … and so are regions of fewer frame pixels than this: about the area of a 60 px
    /// hand with its wrist, the smallest the recogniser is made for. Fragments of faces,
    /// necks and shirts are often smaller, and read as a pose in a frame without a hand
    /// (at 320 × 240 this took a quarter of such misreads away, and no hand).
    pub min_hand_area_px: u32,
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
    /// When the region's deepest point lies within this many of its radii of where the
    /// region leaves the frame, it may be the far end of a forearm that widens toward the
    /// elbow rather than the palm …
    pub palm_exit_ratio: f32,
    /// … when the region also reaches this many radii from there (an arm with its hand; a
    /// torso or a face at the frame's edge does not) …
    pub palm_reach_ratio: f32,
    /// … and the palm is then the deepest point of the part of the region at least this
    /// deep (× the deepest) that lies farthest from the frame's edge (0 = always the deepest
    /// point).
    pub palm_plateau: f32,
    /// A finger reaches at least this far beyond the circle, × the palm radius.
    pub finger_min_length_ratio: f32,
    /// A protrusion other than the forearm reaching further than this beyond the circle,
    /// × the palm radius, is not a finger but a hand at the end of an arm that was deeper
    /// than its palm (the whole arm in view of a far camera): the palm is sought again near
    /// its tip (0 = never).
    pub finger_max_length_ratio: f32,
    /// … as the deepest pixel no farther from that tip than this × its own depth …
    pub palm_tip_reach_ratio: f32,
    /// … at least this deep, × the first palm's radius (a hand at the end of an arm is
    /// nearly as deep as the arm; a noisy mask's fingers are not).
    pub palm_tip_min_depth: f32,
    /// A finger's tip lies above this line, × the palm radius along the axis below the palm
    /// centre (a spread thumb may point downward, beside a folded index most of all; the
    /// wrist is at about −1), unless it is a [`SpreadThumbConfig`] one.
    pub finger_min_tip_ratio: f32,
    /// A thumb spread sideways and down, whose tip lies below that line.
    pub spread_thumb: SpreadThumbConfig,
    /// A hand merged with the operator's face or body: the region's other deep parts.
    pub other_palms: OtherPalmsConfig,
    /// A thumb too short to count as a finger beside three or four fingers.
    pub short_thumb: ShortThumbConfig,
    /// A thumb held up beside three fingers, short and far apart from them.
    pub apart_thumb: ApartThumbConfig,
    /// A protrusion read as one finger is at least this wide on average (area over length,
    /// × the palm radius): a thinner one is the mask leaking along an edge beside the hand.
    /// Real fingers measure 0.3–0.6, a little finger seen edge-on about 0.2 (0.2 loses
    /// many of them; 0 turns the rule off).
    pub finger_min_width_ratio: f32,
    /// A protrusion read as one finger lies along an edge of the frame ahead of the palm
    /// (one the hand's axis points at) for at most this many of its mean widths: one that
    /// lies along it further is a region cut by the frame beside its palm (a face at the
    /// top edge, its two sides read as fingers), not a finger leaving the frame, which
    /// crosses the edge about as wide as it is (0 = no limit). The edge behind the palm,
    /// where the arm leaves, is exempt: a thumb spread beside the wrist lies along it.
    /// 1.2 measured best: on the synthetic rooms calibrated and against the empty room
    /// 98.4 → 98.6 %, with no hand in view 332 → 309 poses read of 1400. Before the
    /// exemption, 1.5 kept more of those phantoms (308 against 302) and 2 gained a frame
    /// less.
    pub finger_max_border_ratio: f32,
    /// Width of one finger, × the palm radius: fingers crossing a counting circle are
    /// runs at least 0.3 of it wide.
    pub finger_width_ratio: f32,
    /// Neighbouring runs on a counting circle that together span no more than this, × the
    /// palm radius (the gap between them included), are one finger the mask cracked along
    /// its length: a crease, or against the empty room a finger over a door or a bar of its
    /// own colour (0 = never joined). Two fingers side by side span more than one and a half
    /// of [`RecognizerConfig::finger_width_ratio`]; 0.55 is about 1.2 of it. Measured on
    /// this change against 0: synthetic calibrated and against the empty room 1384 → 1386
    /// of 1400 (from 1.2 to 1.8 finger widths alike; 1.1 gains one, 1.0 none); real ASL
    /// classical finger count 91.2 → 91.7 %, webcam unchanged (at 1.5 widths it lost 2).
    pub finger_crack_max_span_ratio: f32,
    /// A run on the counting circle at least this wide, × the palm radius, and as wide on
    /// the next circle out, is two touching fingers (0 = never split so): the seam the
    /// blurred mask and the shading both missed, in a group that has other fingers beside
    /// it. 0.8 is a little under two of [`RecognizerConfig::finger_width_ratio`]. Against
    /// 0 (measured on this change, with the bound below): synthetic calibrated and against
    /// the empty room 1380 → 1383 of 1400, with no hand in view 309 → 304 poses read; real
    /// ASL classical finger count 87.9 → 91.2 %; webcam classical finger count 59.1 → 58.5
    /// %, located 69.4 → 68.8 %, the frames lost mostly regions that are not the hand; the
    /// learned check's figures unchanged. 0.7 loses synthetic frames, 0.9 half the ASL
    /// gain.
    pub finger_pair_min_run_ratio: f32,
    /// … and at most this wide: a run wider than three fingers is a wall or a body joined
    /// to the hand. Without the bound a terracotta wall read as skin, with a pale palm in
    /// it, read as an open hand (the calibration took it for the operator's palm); 1.35
    /// (three of [`RecognizerConfig::finger_width_ratio`]) keeps every gain above.
    pub finger_pair_max_run_ratio: f32,
    /// Against a reference of the empty room, a run of a protrusion on a counting circle is
    /// split where its luma dips by at least this fraction below the brighter parts either
    /// side: the dark seam between two touching fingers, which the blurred mask joins
    /// (0 = never split by shading). Only then, and only on a region whose mask alone
    /// already shows two fingers. Without the reference the mask lets in skin-coloured
    /// walls and wood, whose edges with a finger are such dips too (on the synthetic rooms
    /// read as they come, it cost 2 points). On any region, faces and other people's hands
    /// read as one finger became two or three: a thumbs-up (RA, which the material phase
    /// refuses as a rank) became a material, which it accepts, and the no-hand frames read
    /// as 2 or 3 doubled; the simulation filed 2 wrong results in 260 cycles more. With both
    /// limits, the synthetic rooms read calibrated and against the empty room 97.4 %
    /// instead of 96.9 %, and the simulation files as many wrong results as without
    /// (seeds 1–25); 0.06–0.12 read alike.
    pub finger_valley_contrast: f32,
    /// A protrusion at least this wide (× palm radius) and not a finger group is a forearm.
    pub forearm_min_width_ratio: f32,
    /// Failing a long forearm, a stub (the arm cut by a sleeve or the frame just beyond the
    /// palm circle) is a protrusion at least this wide where it leaves the palm circle,
    /// × the palm radius …
    pub forearm_stub_min_base_ratio: f32,
    /// … that leaves it within this angle of image down (degrees): a spread thumb is as wide
    /// at its root, but leaves sideways.
    pub forearm_stub_max_tilt_deg: f32,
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
    /// With a calibration, a region's score loses this much per unit of the squared
    /// Mahalanobis distance of its colour from the operator's calibrated skin (up to
    /// `calibrated_colour_max_d2`, from the nearest region's): another person's hand or arm
    /// that the calibrated mask still lets in is rarely exactly the operator's tone (0 =
    /// colour is no evidence).
    pub calibrated_colour_weight: f32,
    /// The distance at which that penalty stops growing.
    pub calibrated_colour_max_d2: f32,
    /// A region's colour is its palm's, as the calibration sampled the operator's palm
    /// (else its mean, which mixes in its forearm, a sleeve's edge and its shading: the
    /// operator's own hand with a redder forearm then loses to a bystander's). A region
    /// without a palm is always measured by its mean.
    pub calibrated_colour_of_palm: bool,
    /// The finer second look at a hand too small to read at the working resolution.
    pub closer_look: CloserLookConfig,
    /// The learned second stage (used when a landmark model is loaded).
    pub landmarks: super::verifier::VerifierConfig,
}

/// With the index folded (RE), the thumb is spread so far from the other fingers that its
/// tip can lie below the wrist line of [`RecognizerConfig::finger_min_tip_ratio`]. Such a
/// protrusion is still a finger when it leaves the palm circle at the side, not at the
/// bottom where the arm does, and is shaped like a finger rather than a part of the arm
/// or sleeve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SpreadThumbConfig {
    /// It leaves the palm circle no lower than this, × the palm radius along the axis below
    /// the palm centre (the circle's bottom is at about −1.35).
    pub max_base_drop_ratio: f32,
    /// It is at most this wide (area over length, × the palm radius).
    pub max_width_ratio: f32,
    /// It reaches at least this far beyond the palm circle, × the palm radius.
    pub min_length_ratio: f32,
    /// Its tip lies within this angle of the hand's axis (degrees): a wrist or a sleeve's
    /// edge points further down. 0 turns the rule off (a tip on the axis is above the line).
    pub max_angle_deg: f32,
}

impl Default for SpreadThumbConfig {
    fn default() -> Self {
        SpreadThumbConfig {
            max_base_drop_ratio: 0.8,
            max_width_ratio: 0.7,
            min_length_ratio: 1.0,
            max_angle_deg: 120.0,
        }
    }
}

/// Seen from the front, a spread thumb is foreshortened: on an open hand (5) or on 9 it can
/// reach less than [`RecognizerConfig::finger_min_length_ratio`] beyond the palm circle.
/// When a hand shows three or four fingers and none of them is the thumb, the longest such
/// short protrusion that leaves the palm low and at the side, apart from the fingers (by
/// [`RecognizerConfig::thumb_min_gap_deg`]), is counted as the thumb.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ShortThumbConfig {
    /// It reaches at least this far beyond the palm circle, × the palm radius (0 turns the
    /// rule off).
    pub min_length_ratio: f32,
    /// Its tip points at least this far from the hand's axis (degrees) …
    pub min_angle_deg: f32,
    /// … and at most this far: a folded thumb's knuckle or the wrist's edge points down.
    pub max_angle_deg: f32,
    /// It leaves the palm circle at least this high, × the palm radius along the axis from
    /// the palm centre (at most [`RecognizerConfig::thumb_max_base_ratio`]): the bumps of
    /// a fist and a wrist leave it lower.
    pub min_base_ratio: f32,
    /// It is at most this wide (area over length, × the palm radius).
    pub max_width_ratio: f32,
}

impl Default for ShortThumbConfig {
    fn default() -> Self {
        ShortThumbConfig {
            min_length_ratio: 0.2,
            min_angle_deg: 50.0,
            max_angle_deg: 110.0,
            min_base_ratio: 0.0,
            max_width_ratio: 0.8,
        }
    }
}

/// 9 (T I M R) with its thumb held nearly upright: none of its four segments is lateral
/// enough for [`RecognizerConfig::thumb_min_angle_deg`], and it would read as 4 (I M R L).
/// An end segment of such a hand that is short beside the others and set far apart from
/// them (by [`RecognizerConfig::thumb_min_gap_deg`] and a multiple of the widest gap between
/// the others) is the thumb: a little finger is longer, and beside the ring finger. Only on
/// four segments: on three, I M L (RD) has its little finger set apart too.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ApartThumbConfig {
    /// It is at most this long, × the longest of the other segments (0 turns the rule off).
    pub max_length_ratio: f32,
    /// Its gap to its neighbour is at least this many times the widest gap between the
    /// other segments.
    pub min_gap_ratio: f32,
}

impl Default for ApartThumbConfig {
    fn default() -> Self {
        ApartThumbConfig {
            max_length_ratio: 0.5,
            min_gap_ratio: 2.2,
        }
    }
}

/// A hand held in front of the operator's face, chest or bare arm (or a shirt of skin
/// colour) is one region with them, and the region's deepest point is the face or the chest:
/// read from there, the region shows one "finger" (the neck, the hair) or none. When the
/// first reading shows at most one finger, the region's other deep parts are read as palms
/// too; one that shows at least two fingers by the mask alone, with a forearm, none of them
/// longer than [`RecognizerConfig::finger_max_length_ratio`], is the hand (the most fingers
/// win, then the deepest). Only against a reference of the empty room, where a region is
/// what changed (the operator): without one, a hand's region merges with walls and doors,
/// whose deep parts read as junk hands (on the real webcam photos, 6 of 340 finger counts
/// lost).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OtherPalmsConfig {
    /// How many other deep parts are read, the deepest first (0 turns the rule off).
    pub max_tried: u32,
    /// A deep part is at least this deep, × the first palm's radius (a hand's palm is about
    /// half as deep as a face held beside it; a forearm a third).
    pub min_depth_ratio: f32,
}

impl Default for OtherPalmsConfig {
    fn default() -> Self {
        OtherPalmsConfig {
            max_tried: 2,
            min_depth_ratio: 0.4,
        }
    }
}

/// A hand far from the camera is a few working pixels across once a large frame is reduced
/// to the working size: its fingers, half a palm radius wide, fall below a pixel. The
/// classical stage then looks again at a crop of the frame around the chosen region,
/// reduced only as much as the hand needs (the learned stage reads its own crops at full
/// resolution and does not need this).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CloserLookConfig {
    /// A chosen hand whose palm radius is below this many working pixels is looked at
    /// again (0 = never). A 90 px hand in a 640 × 480 frame has about 6.
    pub max_palm_px: f32,
    /// The crop is reduced so that the palm radius is about this many working pixels (a
    /// hand the size of the working frame's sharpest readings), never below 1:1.
    pub palm_px: f32,
    /// The crop reaches this far beyond the chosen region, × its palm radius (fingers too
    /// thin for the coarse mask lie outside the region).
    pub margin_ratio: f32,
}

impl Default for CloserLookConfig {
    fn default() -> Self {
        CloserLookConfig {
            max_palm_px: 7.0,
            palm_px: 10.0,
            margin_ratio: 2.0,
        }
    }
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
            min_hand_area_px: 900,
            max_candidates: 6,
            shape: ShapeRanges::default(),
            shape_weight: 0.5,
            size_weight: 0.4,
            convex_solidity: 0.9,
            min_hand_score: 0.5,
            palm_circle_ratio: 1.35,
            palm_exit_ratio: 1.5,
            palm_reach_ratio: 4.5,
            palm_plateau: 0.75,
            finger_min_length_ratio: 0.45,
            finger_max_length_ratio: 4.0,
            palm_tip_reach_ratio: 4.0,
            palm_tip_min_depth: 0.5,
            finger_min_tip_ratio: 0.9,
            spread_thumb: SpreadThumbConfig::default(),
            other_palms: OtherPalmsConfig::default(),
            short_thumb: ShortThumbConfig::default(),
            apart_thumb: ApartThumbConfig::default(),
            finger_min_width_ratio: 0.12,
            finger_max_border_ratio: 1.2,
            finger_width_ratio: 0.45,
            finger_crack_max_span_ratio: 0.55,
            finger_pair_min_run_ratio: 0.8,
            finger_pair_max_run_ratio: 1.35,
            finger_valley_contrast: 0.08,
            forearm_min_width_ratio: 0.95,
            forearm_stub_min_base_ratio: 0.8,
            forearm_stub_max_tilt_deg: 45.0,
            thumb_min_angle_deg: 40.0,
            thumb_min_gap_deg: 28.0,
            thumb_max_base_ratio: 0.75,
            single_thumb_max_length_ratio: 1.27,
            single_thumb_min_angle_deg: 18.0,
            single_thumb_max_tip_ratio: 2.35,
            decision: DecisionThresholds::default(),
            background: super::background::BackgroundConfig::default(),
            calibrated_gate_sd: 2.0,
            calibrated_colour_weight: 0.5,
            calibrated_colour_max_d2: 4.0,
            calibrated_colour_of_palm: true,
            closer_look: CloserLookConfig::default(),
            landmarks: super::verifier::VerifierConfig::default(),
        }
    }
}

/// Why a [`RecognizerConfig`] cannot be used. `field` is the dotted path of the entry inside
/// the configuration (`background.min_difference`, `shape.solidity.min`), as it is spelled
/// under `[recognizer]` in station.toml and in the page's JSON.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// A number is NaN or infinite.
    #[error("{field} is {value}, expected a finite number in {min} ..= {max}")]
    NotFinite {
        /// The entry.
        field: &'static str,
        /// Its value.
        value: f32,
        /// Smallest allowed.
        min: f32,
        /// Largest allowed.
        max: f32,
    },
    /// A number lies outside its range.
    #[error("{field} is {value}, expected {min} ..= {max}")]
    OutOfRange {
        /// The entry.
        field: &'static str,
        /// Its value.
        value: f32,
        /// Smallest allowed.
        min: f32,
        /// Largest allowed.
        max: f32,
    },
    /// A whole number lies outside its range.
    #[error("{field} is {value}, expected {min} ..= {max}")]
    IntegerOutOfRange {
        /// The entry.
        field: &'static str,
        /// Its value (wide enough for every integer field exactly).
        value: i128,
        /// Smallest allowed.
        min: i128,
        /// Largest allowed.
        max: i128,
    },
    /// The lower end of a range lies above its upper end (nothing could ever pass).
    #[error("{low_field} is {low}, above {high_field} ({high})")]
    Reversed {
        /// The lower end's entry.
        low_field: &'static str,
        /// Its value.
        low: f32,
        /// The upper end's entry.
        high_field: &'static str,
        /// Its value.
        high: f32,
    },
    /// The population skin model cannot score pixels.
    #[error("skin_prior: {error}")]
    SkinPrior {
        /// What is wrong with it.
        error: SkinModelError,
    },
}

impl ConfigError {
    /// The dotted path of the entry at fault (the lower end's for [`ConfigError::Reversed`]).
    #[must_use]
    pub fn field(&self) -> &'static str {
        match *self {
            ConfigError::NotFinite { field, .. }
            | ConfigError::OutOfRange { field, .. }
            | ConfigError::IntegerOutOfRange { field, .. } => field,
            ConfigError::Reversed { low_field, .. } => low_field,
            ConfigError::SkinPrior { .. } => "skin_prior",
        }
    }
}

/// Collects every [`ConfigError`] of one configuration.
struct Checker(Vec<ConfigError>);

impl Checker {
    /// [`Checker::float`] for each `(field, value, range)`.
    fn floats(&mut self, fields: &[(&'static str, f32, (f32, f32))]) {
        for &(field, value, range) in fields {
            self.float(field, value, range);
        }
    }

    /// `value` must be finite and within `min ..= max`.
    fn float(&mut self, field: &'static str, value: f32, (min, max): (f32, f32)) {
        if !value.is_finite() {
            self.0.push(ConfigError::NotFinite {
                field,
                value,
                min,
                max,
            });
        } else if !(min..=max).contains(&value) {
            self.0.push(ConfigError::OutOfRange {
                field,
                value,
                min,
                max,
            });
        }
    }

    /// `value` must be within `min ..= max`.
    fn int(&mut self, field: &'static str, value: i128, (min, max): (i128, i128)) {
        if !(min..=max).contains(&value) {
            self.0.push(ConfigError::IntegerOutOfRange {
                field,
                value,
                min,
                max,
            });
        }
    }

    /// `low` must not lie above `high` (both already checked on their own).
    fn ordered(
        &mut self,
        (low_field, low): (&'static str, f32),
        (high_field, high): (&'static str, f32),
    ) {
        if low > high {
            self.0.push(ConfigError::Reversed {
                low_field,
                low,
                high_field,
                high,
            });
        }
    }

    /// A [`SoftRange`] whose ends are fractions (shape measures lie in 0 … 1).
    fn soft_fraction(&mut self, fields: [&'static str; 3], r: &SoftRange) {
        let [min, max, tolerance] = fields;
        self.float(min, r.min, UNIT);
        self.float(max, r.max, UNIT);
        self.float(tolerance, r.tolerance, RATIO);
        self.ordered((min, r.min), (max, r.max));
    }
}

/// Fractions of something (of the frame, of the pixels, a score out of 1).
const UNIT: (f32, f32) = (0.0, 1.0);
/// Multiples of the palm radius (or a crop margin), and weights: 10 is far beyond any
/// hand's proportions.
const RATIO: (f32, f32) = (0.0, 10.0);
/// The same, for positions along the hand's axis, which may lie below the palm centre.
const SIGNED_RATIO: (f32, f32) = (-10.0, 10.0);
/// Angles between directions seen from the palm centre.
const ANGLE: (f32, f32) = (0.0, 180.0);
/// Working sizes: [`work_scale`] treats anything below 16 as 16, and a working size above
/// 4096 is larger than any camera frame the station accepts.
const WORK_SIZE: (i128, i128) = (16, 4096);
/// Squared Mahalanobis distances at which a skin score reaches 0: at 0 nothing is skin,
/// past 1000 every colour is.
const MAX_D2: (f32, f32) = (0.1, 1000.0);
/// Search budgets of the learned stage (net runs per frame grow with them; the search
/// loops are bounded by them).
const RUNS: (i128, i128) = (0, 16);

impl RecognizerConfig {
    /// Checks every numeric field against its range (NaN and infinities refused) and the
    /// skin prior with [`ChromaGaussian::validate`]; returns the first problem.
    /// [`crate::recognizer::Recognizer::new`] calls it, so a recogniser never runs on a
    /// configuration that could panic, overflow or loop without bound.
    ///
    /// # Errors
    /// The first [`ConfigError`] of [`RecognizerConfig::problems`].
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self.problems().into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Every problem of the configuration, in field order (empty when it is usable).
    #[must_use]
    pub fn problems(&self) -> Vec<ConfigError> {
        let mut c = Checker(Vec::new());
        c.int("work_width", self.work_width.into(), WORK_SIZE);
        c.int("work_height", self.work_height.into(), WORK_SIZE);
        c.float("wb_top_fraction", self.wb_top_fraction, UNIT);
        // Below 1 the gain clamp's bounds cross (a panic in `f32::clamp`, NaN included);
        // a gain never exceeds 255 (grey ≤ 255 over a channel mean ≥ 1), so a larger
        // limit would read as 255.
        c.float("wb_max_gain", self.wb_max_gain, (1.0, 255.0));
        if let Err(error) = self.skin_prior.validate() {
            c.0.push(ConfigError::SkinPrior { error });
        }
        c.float("skin_max_d2", self.skin_max_d2, MAX_D2);
        // skin_min_score and min_cr_excess: every u8 is meaningful (the Cr gate saturates).
        // Cr − Cb lies in −255 … 255: beyond, the gate passes everything or nothing.
        c.int("min_cr_minus_cb", self.min_cr_minus_cb.into(), (-255, 255));
        // A 3×3 neighbourhood holds at most 9 skin pixels.
        c.int("majority", self.majority.into(), (0, 9));
        c.ordered(
            ("luma_min", f32::from(self.luma_min)),
            ("luma_max", f32::from(self.luma_max)),
        );
        c.float("adapt_max_d2", self.adapt_max_d2, MAX_D2);
        // From 0.1 up a regularised model (|cov| ≤ 0.9 σ_cb σ_cr) is never degenerate.
        c.float("adapt_min_var", self.adapt_min_var, (0.1, 255.0 * 255.0));
        c.float("min_region_fraction", self.min_region_fraction, UNIT);
        c.int(
            "min_hand_area_px",
            self.min_hand_area_px.into(),
            (0, 1 << 24),
        );
        // 0 would never analyse a region.
        c.int("max_candidates", self.max_candidates as i128, (1, 64));
        let s = &self.shape;
        c.soft_fraction(
            [
                "shape.solidity.min",
                "shape.solidity.max",
                "shape.solidity.tolerance",
            ],
            &s.solidity,
        );
        c.soft_fraction(
            [
                "shape.circularity.min",
                "shape.circularity.max",
                "shape.circularity.tolerance",
            ],
            &s.circularity,
        );
        c.soft_fraction(
            [
                "shape.extent.min",
                "shape.extent.max",
                "shape.extent.tolerance",
            ],
            &s.extent,
        );
        c.float("shape_weight", self.shape_weight, RATIO);
        c.float("size_weight", self.size_weight, RATIO);
        c.float("convex_solidity", self.convex_solidity, UNIT);
        c.float("min_hand_score", self.min_hand_score, SIGNED_RATIO);
        // Below 1 the palm itself would count as protrusions.
        c.float("palm_circle_ratio", self.palm_circle_ratio, (1.0, 10.0));
        c.float("finger_min_width_ratio", self.finger_min_width_ratio, RATIO);
        c.float(
            "finger_max_border_ratio",
            self.finger_max_border_ratio,
            RATIO,
        );
        c.float("palm_exit_ratio", self.palm_exit_ratio, RATIO);
        c.float("palm_reach_ratio", self.palm_reach_ratio, (0.0, 100.0));
        c.float("palm_plateau", self.palm_plateau, UNIT);
        c.float(
            "finger_min_length_ratio",
            self.finger_min_length_ratio,
            RATIO,
        );
        c.float(
            "finger_min_tip_ratio",
            self.finger_min_tip_ratio,
            SIGNED_RATIO,
        );
        c.float("finger_width_ratio", self.finger_width_ratio, RATIO);
        c.float(
            "finger_crack_max_span_ratio",
            self.finger_crack_max_span_ratio,
            RATIO,
        );
        c.float(
            "finger_pair_min_run_ratio",
            self.finger_pair_min_run_ratio,
            RATIO,
        );
        c.float(
            "finger_pair_max_run_ratio",
            self.finger_pair_max_run_ratio,
            RATIO,
        );
        c.ordered(
            ("finger_pair_min_run_ratio", self.finger_pair_min_run_ratio),
            ("finger_pair_max_run_ratio", self.finger_pair_max_run_ratio),
        );
        c.float(
            "finger_valley_contrast",
            self.finger_valley_contrast,
            (0.0, 1.0),
        );
        c.float(
            "forearm_min_width_ratio",
            self.forearm_min_width_ratio,
            RATIO,
        );
        c.floats(&[
            (
                "finger_max_length_ratio",
                self.finger_max_length_ratio,
                (0.0, 100.0),
            ),
            ("palm_tip_reach_ratio", self.palm_tip_reach_ratio, RATIO),
            ("palm_tip_min_depth", self.palm_tip_min_depth, UNIT),
            (
                "forearm_stub_min_base_ratio",
                self.forearm_stub_min_base_ratio,
                RATIO,
            ),
            (
                "forearm_stub_max_tilt_deg",
                self.forearm_stub_max_tilt_deg,
                ANGLE,
            ),
        ]);
        c.float("thumb_min_angle_deg", self.thumb_min_angle_deg, ANGLE);
        c.float("thumb_min_gap_deg", self.thumb_min_gap_deg, ANGLE);
        c.float(
            "thumb_max_base_ratio",
            self.thumb_max_base_ratio,
            SIGNED_RATIO,
        );
        c.float(
            "single_thumb_max_length_ratio",
            self.single_thumb_max_length_ratio,
            RATIO,
        );
        c.float(
            "single_thumb_min_angle_deg",
            self.single_thumb_min_angle_deg,
            ANGLE,
        );
        c.float(
            "single_thumb_max_tip_ratio",
            self.single_thumb_max_tip_ratio,
            SIGNED_RATIO,
        );
        // θmax lies in 0 … 180°; a NaN threshold would read every θ as "at or below".
        let d = &self.decision;
        c.float("decision.two_thumb_deg", d.two_thumb_deg, ANGLE);
        c.float("decision.two_no_thumb_deg", d.two_no_thumb_deg, ANGLE);
        c.float("decision.three_thumb_deg", d.three_thumb_deg, ANGLE);
        c.float("decision.three_no_thumb_deg", d.three_no_thumb_deg, ANGLE);
        c.float("decision.four_thumb_deg", d.four_thumb_deg, ANGLE);
        // |ΔR| + |ΔG| + |ΔB| lies in 0 … 765: at 0 every pixel changed, above 765 none.
        let b = &self.background;
        c.int(
            "background.min_difference",
            b.min_difference.into(),
            (1, 765),
        );
        c.float(
            "background.max_changed_fraction",
            b.max_changed_fraction,
            UNIT,
        );
        c.float("calibrated_gate_sd", self.calibrated_gate_sd, (0.0, 10.0));
        c.float(
            "calibrated_colour_weight",
            self.calibrated_colour_weight,
            RATIO,
        );
        c.float(
            "calibrated_colour_max_d2",
            self.calibrated_colour_max_d2,
            (0.0, 100.0),
        );
        let st = &self.spread_thumb;
        c.floats(&[
            (
                "spread_thumb.max_base_drop_ratio",
                st.max_base_drop_ratio,
                RATIO,
            ),
            ("spread_thumb.max_width_ratio", st.max_width_ratio, RATIO),
            ("spread_thumb.min_length_ratio", st.min_length_ratio, RATIO),
            ("spread_thumb.max_angle_deg", st.max_angle_deg, ANGLE),
        ]);
        let op = &self.other_palms;
        c.int("other_palms.max_tried", op.max_tried.into(), (0, 16));
        c.float("other_palms.min_depth_ratio", op.min_depth_ratio, UNIT);
        let sh = &self.short_thumb;
        c.floats(&[
            ("short_thumb.min_length_ratio", sh.min_length_ratio, RATIO),
            ("short_thumb.min_angle_deg", sh.min_angle_deg, ANGLE),
            ("short_thumb.max_angle_deg", sh.max_angle_deg, ANGLE),
            ("short_thumb.min_base_ratio", sh.min_base_ratio, RATIO),
            ("short_thumb.max_width_ratio", sh.max_width_ratio, RATIO),
        ]);
        let at = &self.apart_thumb;
        c.floats(&[
            ("apart_thumb.max_length_ratio", at.max_length_ratio, UNIT),
            ("apart_thumb.min_gap_ratio", at.min_gap_ratio, RATIO),
        ]);
        let cl = &self.closer_look;
        c.float("closer_look.max_palm_px", cl.max_palm_px, (0.0, 1000.0));
        // Below 1 working pixel a palm has no fingers to read.
        c.float("closer_look.palm_px", cl.palm_px, (1.0, 1000.0));
        c.float("closer_look.margin_ratio", cl.margin_ratio, RATIO);
        let l = &self.landmarks;
        c.int("landmarks.work_width", l.work_width.into(), WORK_SIZE);
        c.int("landmarks.work_height", l.work_height.into(), WORK_SIZE);
        c.int(
            "landmarks.max_candidates",
            l.max_candidates as i128,
            (0, 64),
        );
        c.float("landmarks.box_margin", l.box_margin, RATIO);
        c.int("landmarks.refine", l.refine as i128, RUNS);
        c.float("landmarks.refine_scale", l.refine_scale, RATIO);
        c.int("landmarks.polish", l.polish as i128, RUNS);
        c.float("landmarks.extra_margin", l.extra_margin, RATIO);
        c.float("landmarks.min_presence", l.min_presence, UNIT);
        c.float("landmarks.stop_presence", l.stop_presence, (0.0, 2.0));
        c.int("landmarks.fallback_grid", l.fallback_grid as i128, RUNS);
        c.float("landmarks.fallback_window", l.fallback_window, UNIT);
        let r = &l.rules;
        c.float(
            "landmarks.rules.finger_max_bend_deg",
            r.finger_max_bend_deg,
            ANGLE,
        );
        c.float(
            "landmarks.rules.finger_reach_ratio",
            r.finger_reach_ratio,
            RATIO,
        );
        c.float(
            "landmarks.rules.finger_min_thumb_gap",
            r.finger_min_thumb_gap,
            RATIO,
        );
        c.float(
            "landmarks.rules.thumb_max_bend_deg",
            r.thumb_max_bend_deg,
            ANGLE,
        );
        c.float(
            "landmarks.rules.thumb_min_index_gap",
            r.thumb_min_index_gap,
            RATIO,
        );
        c.float(
            "landmarks.rules.thumb_min_tip_gap",
            r.thumb_min_tip_gap,
            RATIO,
        );
        c.0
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
    use crate::recognizer::Recognizer;
    use alloc::string::ToString;

    /// The default configuration with `f` applied, validated.
    fn check(f: impl FnOnce(&mut RecognizerConfig)) -> Result<(), ConfigError> {
        let mut c = RecognizerConfig::default();
        f(&mut c);
        c.validate()
    }

    #[test]
    fn the_defaults_and_the_papers_values_are_valid() {
        assert_eq!(RecognizerConfig::default().validate(), Ok(()));
        assert!(RecognizerConfig::default().problems().is_empty());
        // docs/poses.md: θmax thresholds 50 … 120°, shape ranges within 0.1 … 0.75.
        assert_eq!(
            check(|c| {
                c.decision = DecisionThresholds {
                    two_thumb_deg: 90.0,
                    two_no_thumb_deg: 50.0,
                    three_thumb_deg: 100.0,
                    three_no_thumb_deg: 60.0,
                    four_thumb_deg: 120.0,
                };
                c.shape = ShapeRanges::default();
            }),
            Ok(())
        );
        // The values the docs report trying (min_difference 12 … 36, gate sd 2 … 3, the
        // learned stage's working size for the classical stage).
        for d in [12, 16, 24, 36] {
            assert_eq!(check(|c| c.background.min_difference = d), Ok(()));
        }
        for k in [0.0, 2.5, 3.0] {
            assert_eq!(check(|c| c.calibrated_gate_sd = k), Ok(()));
        }
        assert_eq!(
            check(|c| (c.work_width, c.work_height) = (160, 120)),
            Ok(())
        );
        assert!(Recognizer::new(RecognizerConfig::default()).is_ok());
    }

    #[test]
    fn nan_and_infinities_are_refused_by_name() {
        for v in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let e = check(|c| c.wb_top_fraction = v).unwrap_err();
            assert!(
                matches!(e, ConfigError::NotFinite { field: "wb_top_fraction", min, max, .. } if (min, max) == (0.0, 1.0)),
                "{e:?}"
            );
            let e = check(|c| c.landmarks.rules.thumb_min_tip_gap = v).unwrap_err();
            assert_eq!(e.field(), "landmarks.rules.thumb_min_tip_gap");
        }
        let e = check(|c| c.decision.three_thumb_deg = f32::NAN).unwrap_err();
        assert_eq!(
            e.to_string(),
            "decision.three_thumb_deg is NaN, expected a finite number in 0 ..= 180"
        );
    }

    #[test]
    fn floats_out_of_range_are_refused_and_the_ends_kept() {
        // Below 1 the white-balance clamp's bounds would cross.
        assert_eq!(
            check(|c| c.wb_max_gain = 0.99),
            Err(ConfigError::OutOfRange {
                field: "wb_max_gain",
                value: 0.99,
                min: 1.0,
                max: 255.0
            })
        );
        assert_eq!(check(|c| c.wb_max_gain = 1.0), Ok(()));
        assert_eq!(check(|c| c.wb_max_gain = 255.0), Ok(()));
        let e = check(|c| c.background.max_changed_fraction = -0.1).unwrap_err();
        assert_eq!(
            e.to_string(),
            "background.max_changed_fraction is -0.1, expected 0 ..= 1"
        );
        assert_eq!(
            check(|c| c.adapt_min_var = 0.0).map_err(|e| e.field()),
            Err("adapt_min_var")
        );
        assert_eq!(
            check(|c| c.palm_circle_ratio = 0.5).map_err(|e| e.field()),
            Err("palm_circle_ratio")
        );
    }

    #[test]
    fn integers_out_of_range_are_refused_and_the_ends_kept() {
        assert_eq!(
            check(|c| c.background.min_difference = 0),
            Err(ConfigError::IntegerOutOfRange {
                field: "background.min_difference",
                value: 0,
                min: 1,
                max: 765
            })
        );
        assert!(check(|c| c.background.min_difference = 766).is_err());
        assert_eq!(check(|c| c.background.min_difference = 1), Ok(()));
        assert_eq!(check(|c| c.background.min_difference = 765), Ok(()));
        assert!(check(|c| c.majority = 10).is_err());
        assert_eq!(check(|c| c.majority = 9), Ok(()));
        assert!(check(|c| c.max_candidates = 0).is_err());
        assert!(check(|c| c.work_width = 15).is_err());
        assert!(check(|c| c.min_cr_minus_cb = i16::MIN).is_err());
        // Every u8 of the Cr excess is usable: the gate saturates.
        assert_eq!(check(|c| c.min_cr_excess = u8::MAX), Ok(()));
        // The learned stage's search budgets: a huge one would loop without bound.
        let e = check(|c| c.landmarks.polish = usize::MAX).unwrap_err();
        assert_eq!(
            e,
            ConfigError::IntegerOutOfRange {
                field: "landmarks.polish",
                value: usize::MAX as i128,
                min: 0,
                max: 16
            }
        );
        assert_eq!(
            e.to_string(),
            alloc::format!("landmarks.polish is {}, expected 0 ..= 16", usize::MAX)
        );
    }

    #[test]
    fn reversed_ranges_and_a_bad_prior_are_refused() {
        assert_eq!(
            check(|c| (c.luma_min, c.luma_max) = (200, 100)),
            Err(ConfigError::Reversed {
                low_field: "luma_min",
                low: 200.0,
                high_field: "luma_max",
                high: 100.0
            })
        );
        assert_eq!(check(|c| (c.luma_min, c.luma_max) = (100, 100)), Ok(()));
        let e = check(|c| c.finger_pair_min_run_ratio = 1.5).unwrap_err();
        assert_eq!(
            e.to_string(),
            "finger_pair_min_run_ratio is 1.5, above finger_pair_max_run_ratio (1.35)"
        );
        assert_eq!(check(|c| c.finger_pair_min_run_ratio = 0.0), Ok(()));
        let e = check(|c| c.shape.extent.min = 0.7).unwrap_err();
        assert_eq!(
            e.to_string(),
            "shape.extent.min is 0.7, above shape.extent.max (0.6)"
        );
        let e = check(|c| c.skin_prior.var_cr = 0.0).unwrap_err();
        assert!(
            matches!(
                e,
                ConfigError::SkinPrior {
                    error: SkinModelError::VarianceOutOfRange {
                        field: "var_cr",
                        ..
                    }
                }
            ),
            "{e:?}"
        );
        assert_eq!(e.field(), "skin_prior");
    }

    #[test]
    fn every_problem_is_listed_and_the_recogniser_refuses_the_first() {
        let mut c = RecognizerConfig {
            work_height: 0,
            skin_max_d2: -1.0,
            ..RecognizerConfig::default()
        };
        c.landmarks.fallback_grid = 17;
        let fields: Vec<&str> = c.problems().iter().map(ConfigError::field).collect();
        assert_eq!(
            fields,
            ["work_height", "skin_max_d2", "landmarks.fallback_grid"]
        );
        assert_eq!(
            Recognizer::new(c).map(|_| ()).map_err(|e| e.field()),
            Err("work_height")
        );
    }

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
