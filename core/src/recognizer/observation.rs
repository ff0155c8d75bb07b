//! What the recogniser saw: every intermediate result a page needs to draw and explain it.
//! All coordinates are frame pixels (x right, y down); angles are degrees.

use super::background::BackgroundUse;
use super::landmarks::{pose_with_fingers, Roi, LANDMARKS};
use super::RecognizerConfig;
use crate::image::components::ComponentStats;
use crate::image::skin::ChromaGaussian;
use crate::pose::{FingerSet, Pose};
use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

/// Skin mask summary.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MaskStats {
    /// Skin pixels (frame pixels, estimated from the working resolution).
    pub skin_pixels: u32,
    /// Fraction of the frame that is skin.
    pub skin_fraction: f32,
    /// White-balance gains applied (R, G, B).
    pub gains: [f32; 3],
    /// The chroma model that produced the final mask.
    pub model: ChromaGaussian,
    /// Whether that model was adapted to the chosen hand.
    pub adapted: bool,
    /// Whether the frame was read against a reference frame of the empty scene.
    pub background: BackgroundUse,
    /// Fraction of the frame that changed since that reference (0 without one).
    pub changed_fraction: f32,
}

impl Default for MaskStats {
    fn default() -> Self {
        MaskStats {
            skin_pixels: 0,
            skin_fraction: 0.0,
            gains: [1.0; 3],
            model: ChromaGaussian::PRIOR,
            adapted: false,
            background: BackgroundUse::None,
            changed_fraction: 0.0,
        }
    }
}

/// Why a region was or was not taken as the operator's hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Verdict {
    /// The operator's hand.
    Chosen,
    /// Analysed, but another region had more evidence of being the hand.
    Dropped,
    /// Too small to analyse.
    TooSmall,
    /// Solid, fingerless and with holes (eyes, mouth): a face.
    FaceLike,
    /// No palm could be found (a thin strip).
    NoPalm,
}

/// One skin region and the evidence about it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// `[xmin, ymin, xmax, ymax]`, frame pixels, inclusive.
    pub bbox: [u32; 4],
    /// Area in frame pixels.
    pub area: u32,
    /// area / convex-hull area (holes filled).
    pub solidity: f32,
    /// 4π·area / perimeter².
    pub circularity: f32,
    /// area / bounding-box area.
    pub extent: f32,
    /// Fraction of the filled region that is holes (eyes and mouths make faces holey).
    pub hole_fraction: f32,
    /// Finger segments found when analysed as a hand.
    pub fingers: u8,
    /// Whether a forearm was found.
    pub forearm: bool,
    /// Combined evidence of being the operator's hand.
    pub score: f32,
    /// The outcome.
    pub verdict: Verdict,
    /// The landmark net's hand-presence score for this region's crop, when it looked.
    #[serde(default)]
    pub presence: Option<f32>,
    /// With a calibration: the squared Mahalanobis distance of the region's colour (its
    /// palm's, see `RecognizerConfig::calibrated_colour_of_palm`) from the operator's
    /// calibrated skin (0 = exactly their tone).
    #[serde(default)]
    pub colour_d2: Option<f32>,
    /// Index of the region in the recogniser's labelling (internal).
    #[serde(skip)]
    pub(crate) component: u32,
}

impl Candidate {
    pub(crate) fn from_stats(s: &ComponentStats, scale: u32) -> Candidate {
        Candidate {
            bbox: [
                s.x_min * scale,
                s.y_min * scale,
                (s.x_max + 1) * scale - 1,
                (s.y_max + 1) * scale - 1,
            ],
            // Saturating: more than 2³² frame pixels cannot overflow.
            area: s.area.saturating_mul(scale.saturating_mul(scale)),
            solidity: 0.0,
            circularity: 0.0,
            extent: 0.0,
            hole_fraction: 0.0,
            fingers: 0,
            forearm: false,
            score: 0.0,
            verdict: Verdict::Dropped,
            presence: None,
            colour_d2: None,
            component: 0,
        }
    }
}

/// One finger segment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Segment {
    /// Fingertip (the segment's farthest point from the palm centre).
    pub tip: [f32; 2],
    /// Where the segment leaves the palm circle.
    pub base: [f32; 2],
    /// Angle of the tip seen from the palm centre, relative to the hand's axis
    /// (positive = clockwise on screen).
    pub angle_deg: f32,
    /// Length beyond the palm circle.
    pub length: f32,
    /// Mean width.
    pub width: f32,
    /// Whether this is the thumb.
    pub thumb: bool,
    /// 1, or how many touching fingers this segment was split from.
    pub group: u8,
}

/// The operator's hand, fully analysed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Hand {
    /// `[xmin, ymin, xmax, ymax]` of hand and fingers (forearm beyond the wrist excluded).
    pub bbox: [u32; 4],
    /// The region's outer contour, decimated to at most 256 points.
    pub contour: Vec<[f32; 2]>,
    /// Palm centre (distance-transform maximum).
    pub palm_centre: [f32; 2],
    /// Palm's inscribed radius.
    pub palm_radius: f32,
    /// Radius of the circle that separates fingers from the palm.
    pub circle_radius: f32,
    /// Direction from wrist to fingers, degrees clockwise from image up.
    pub axis_deg: f32,
    /// Whether the axis came from a visible forearm (else image up is assumed).
    pub forearm: bool,
    /// The wrist line's two ends.
    pub wrist: [[f32; 2]; 2],
    /// Finger segments, ordered by angle.
    pub segments: Vec<Segment>,
    /// Whether one segment is the thumb.
    pub thumb: bool,
    /// Largest angle between two segment tips at the palm centre.
    pub theta_max_deg: f32,
}

impl Hand {
    /// Converts working-resolution coordinates to frame pixels.
    pub(crate) fn scale_to_frame(&mut self, scale: u32) {
        let s = scale as f32;
        let off = if scale > 1 { s * 0.5 } else { 0.0 };
        let p = |q: [f32; 2]| [q[0] * s + off, q[1] * s + off];
        self.bbox = [
            self.bbox[0] * scale,
            self.bbox[1] * scale,
            (self.bbox[2] + 1) * scale - 1,
            (self.bbox[3] + 1) * scale - 1,
        ];
        for c in self.contour.iter_mut() {
            *c = p(*c);
        }
        self.palm_centre = p(self.palm_centre);
        self.palm_radius *= s;
        self.circle_radius *= s;
        self.wrist = [p(self.wrist[0]), p(self.wrist[1])];
        for seg in self.segments.iter_mut() {
            seg.tip = p(seg.tip);
            seg.base = p(seg.base);
            seg.length *= s;
            seg.width *= s;
        }
    }

    /// Becomes a copy of `other` in its own buffers (no allocation once they are large
    /// enough; the derived `clone_from` would allocate).
    pub(crate) fn copy_from(&mut self, other: &Hand) {
        // Destructured, so a new field cannot be forgotten here.
        let Hand {
            bbox,
            contour,
            palm_centre,
            palm_radius,
            circle_radius,
            axis_deg,
            forearm,
            wrist,
            segments,
            thumb,
            theta_max_deg,
        } = other;
        self.bbox = *bbox;
        self.contour.clear();
        self.contour.extend_from_slice(contour);
        self.palm_centre = *palm_centre;
        self.palm_radius = *palm_radius;
        self.circle_radius = *circle_radius;
        self.axis_deg = *axis_deg;
        self.forearm = *forearm;
        self.wrist = *wrist;
        self.segments.clear();
        self.segments.extend_from_slice(segments);
        self.thumb = *thumb;
        self.theta_max_deg = *theta_max_deg;
    }

    /// Moves every coordinate by `(dx, dy)` frame pixels: from a crop's frame to the whole
    /// frame's.
    pub(crate) fn translate(&mut self, (dx, dy): (u32, u32)) {
        let (fx, fy) = (dx as f32, dy as f32);
        let p = |q: [f32; 2]| [q[0] + fx, q[1] + fy];
        self.bbox = translate_box(self.bbox, (dx, dy));
        for c in self.contour.iter_mut() {
            *c = p(*c);
        }
        self.palm_centre = p(self.palm_centre);
        self.wrist = [p(self.wrist[0]), p(self.wrist[1])];
        for seg in self.segments.iter_mut() {
            seg.tip = p(seg.tip);
            seg.base = p(seg.base);
        }
    }

    /// Number of fingers (a split group counts each of its fingers).
    #[must_use]
    pub fn finger_count(&self) -> usize {
        self.segments.len()
    }
}

/// Why there is no pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum NoPose {
    /// No skin-coloured pixels at all.
    NoSkin,
    /// Skin, but no region looked like a hand.
    NoHand,
    /// A hand with no finger: a closed fist.
    Fist,
    /// More segments than a hand has.
    TooManySegments,
}

/// The result of one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Observation {
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Working-resolution reduction factor.
    pub scale: u32,
    /// Skin mask summary.
    pub mask: MaskStats,
    /// The largest skin regions and the verdict on each.
    pub candidates: Vec<Candidate>,
    /// The operator's hand, if one was found.
    pub hand: Option<Hand>,
    /// The pose, if the hand shows one.
    pub pose: Option<Pose>,
    /// The θmax threshold the decision compared with, if its row has one.
    pub threshold_deg: Option<f32>,
    /// Why there is no pose.
    pub no_pose: Option<NoPose>,
    /// 0…1: how sure the recogniser is that the chosen region is a hand.
    pub confidence: f32,
    /// What the learned second stage saw, when it ran and found a hand.
    #[serde(default)]
    pub landmarks: Option<Landmarks>,
    /// When the hand was too small to read at the working resolution: the finer second
    /// look that read it. `candidates` and `hand` are then that look's.
    #[serde(default)]
    pub closer_look: Option<CloserLook>,
}

/// `[xmin, ymin, xmax, ymax]` moved by `(dx, dy)`.
pub(crate) fn translate_box(b: [u32; 4], (dx, dy): (u32, u32)) -> [u32; 4] {
    [b[0] + dx, b[1] + dy, b[2] + dx, b[3] + dy]
}

/// A second look at a small hand: a crop of the frame around it at a finer reduction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CloserLook {
    /// The crop, `[xmin, ymin, xmax, ymax]`, frame pixels, inclusive.
    pub crop: [u32; 4],
    /// Its reduction factor (the frame's is [`Observation::scale`]).
    pub scale: u32,
}

/// The landmark net's reading of the operator's hand (see [`super::verifier`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Landmarks {
    /// The 21 landmarks, frame pixels (x, y) and relative depth z (same scale).
    pub points: [[f32; 3]; LANDMARKS],
    /// Hand-presence score, 0…1.
    pub presence: f32,
    /// The net's handedness score (1 = right hand as seen by the camera).
    pub handedness: f32,
    /// The crop the net looked at.
    pub roi: Roi,
    /// The extended fingers by the landmark rules.
    pub fingers: FingerSet,
    /// Index in `candidates` of the region the hand was found in, if any.
    pub candidate: Option<u32>,
    /// Whether the crop came from the last frame's hand (tracking) rather than a search.
    pub tracked: bool,
    /// Net runs this frame.
    pub runs: u32,
}

impl Observation {
    /// What the two-pose protocol reads from this frame: the pose, else a fist, else no hand.
    /// The station, the simulation and the page all read frames this way.
    #[must_use]
    pub fn reading(&self) -> crate::protocol::Reading {
        use crate::protocol::Reading;
        match self.pose {
            Some(p) => Reading::Pose(p),
            None if self.is_fist() => Reading::Fist,
            None => Reading::NoHand,
        }
    }

    pub(crate) fn reset(&mut self, width: u32, height: u32, scale: u32) {
        self.width = width;
        self.height = height;
        self.scale = scale;
        self.candidates.clear();
        self.hand = None;
        self.pose = None;
        self.threshold_deg = None;
        self.no_pose = None;
        self.confidence = 0.0;
        self.landmarks = None;
        self.closer_look = None;
    }

    pub(crate) fn decide(&mut self, found: bool, skin_pixels: u32, config: &RecognizerConfig) {
        let Some(hand) = self.hand.as_ref().filter(|_| found) else {
            self.no_pose = Some(if skin_pixels == 0 {
                NoPose::NoSkin
            } else {
                NoPose::NoHand
            });
            return;
        };
        let best = self
            .candidates
            .iter()
            .find(|c| c.verdict == Verdict::Chosen)
            .map_or(0.0, |c| c.score);
        self.confidence = (best / 2.5).clamp(0.0, 1.0);
        let n = hand.finger_count();
        if n == 0 {
            self.no_pose = Some(NoPose::Fist);
            return;
        }
        let d = config.decision.decide(n, hand.thumb, hand.theta_max_deg);
        self.pose = d.pose;
        self.threshold_deg = d.threshold_deg;
        if d.pose.is_none() {
            self.no_pose = Some(NoPose::TooManySegments);
        }
    }

    /// The decision from the landmark reading: the pose whose definition is exactly the
    /// extended fingers, else the decision table on their count, thumb and θmax.
    pub(crate) fn decide_landmarks(
        &mut self,
        fingers: FingerSet,
        presence: f32,
        config: &RecognizerConfig,
    ) {
        self.confidence = presence.clamp(0.0, 1.0);
        let Some(hand) = self.hand.as_ref() else {
            self.no_pose = Some(NoPose::NoHand);
            return;
        };
        let n = usize::from(fingers.count());
        if n == 0 {
            self.no_pose = Some(NoPose::Fist);
            return;
        }
        let d = config.decision.decide(n, hand.thumb, hand.theta_max_deg);
        self.pose = pose_with_fingers(fingers).or(d.pose);
        self.threshold_deg = d.threshold_deg;
        if self.pose.is_none() {
            self.no_pose = Some(NoPose::TooManySegments);
        }
    }

    /// The closed-fist flag the two-pose protocol uses to cancel a phase.
    #[must_use]
    pub fn is_fist(&self) -> bool {
        self.no_pose == Some(NoPose::Fist)
    }
}
