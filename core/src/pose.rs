//! The 14 operator poses of `docs/poses.md`: one table that the recogniser, the two-pose
//! protocol, the training page and the tests all read (one source of truth).

use serde::{Deserialize, Serialize};

/// T, I, M, R, L: the five fingers, as bits of [`FingerSet`].
pub mod finger {
    /// Thumb.
    pub const THUMB: u8 = 1 << 0;
    /// Index finger.
    pub const INDEX: u8 = 1 << 1;
    /// Middle finger.
    pub const MIDDLE: u8 = 1 << 2;
    /// Ring finger.
    pub const RING: u8 = 1 << 3;
    /// Little finger.
    pub const LITTLE: u8 = 1 << 4;
}

/// A set of extended fingers, bit `i` per [`finger`] constant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct FingerSet(pub u8);

impl FingerSet {
    /// Whether `f` (a [`finger`] bit) is extended.
    #[must_use]
    pub fn has(self, f: u8) -> bool {
        self.0 & f != 0
    }
    /// Number of extended fingers.
    #[must_use]
    pub fn count(self) -> u8 {
        // count_ones of a u8 is at most 8: the cast cannot truncate.
        self.0.count_ones() as u8
    }
}

/// Which answer a pose gives: a quality rank or a material type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PoseKind {
    /// RA … RE, the first pose of a result.
    Rank,
    /// 1 … 9, the second pose of a result.
    Material,
}

/// One of the 14 operator poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[allow(missing_docs)] // the variants are the labels of docs/poses.md; POSES documents each
pub enum Pose {
    RA,
    RB,
    RC,
    RD,
    RE,
    #[serde(rename = "1")]
    M1,
    #[serde(rename = "2")]
    M2,
    #[serde(rename = "3")]
    M3,
    #[serde(rename = "4")]
    M4,
    #[serde(rename = "5")]
    M5,
    #[serde(rename = "6")]
    M6,
    #[serde(rename = "7")]
    M7,
    #[serde(rename = "8")]
    M8,
    #[serde(rename = "9")]
    M9,
}

/// Everything the table of docs/poses.md says about one pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct PoseInfo {
    /// The pose.
    pub pose: Pose,
    /// Its label as the operator and the log see it: "RA" … "RE", "1" … "9".
    pub label: &'static str,
    /// Rank or material.
    pub kind: PoseKind,
    /// The fingers that are extended.
    pub fingers: FingerSet,
    /// The pose it is most easily confused with (same segment count and thumb flag, or the
    /// same count with the thumb flag flipped).
    pub twin: Pose,
    /// What separates it from its twin, in words for the training page.
    pub distinguish: &'static str,
    /// How to show it, in words for the training page.
    pub how: &'static str,
}

use finger::{INDEX as I, LITTLE as L, MIDDLE as M, RING as R, THUMB as T};

/// The 14 poses, ranks first, in the order of docs/poses.md.
pub const POSES: [PoseInfo; 14] = [
    info(Pose::RA, "RA", PoseKind::Rank, T, Pose::M1, "the thumb is the only finger (vs 1: the index)", "thumbs up: fist with the thumb raised"),
    info(Pose::RB, "RB", PoseKind::Rank, T | I | L, Pose::M8, "thumb, index and little finger spread wide: widest angle over 100° (vs 8: thumb, index, middle)", "thumb, index and little finger out, middle and ring folded"),
    info(Pose::RC, "RC", PoseKind::Rank, I | L, Pose::M2, "index and little finger, widest angle over 50° (vs 2: index and middle, close together)", "horns: index and little finger up, thumb holds middle and ring"),
    info(Pose::RD, "RD", PoseKind::Rank, I | M | L, Pose::M3, "index, middle and little finger, widest angle over 60° (vs 3: index, middle, ring)", "index, middle and little finger up, ring folded, thumb folded"),
    info(Pose::RE, "RE", PoseKind::Rank, T | M | R | L, Pose::M9, "thumb, middle, ring and little finger with the index folded: widest angle over 120° (vs 9)", "open hand with only the index folded"),
    info(Pose::M1, "1", PoseKind::Material, I, Pose::RA, "the index is the only finger, no thumb (vs RA)", "index finger up, thumb folded"),
    info(Pose::M2, "2", PoseKind::Material, I | M, Pose::RC, "index and middle together, widest angle up to 50° (vs RC)", "V: index and middle up, thumb folded"),
    info(Pose::M3, "3", PoseKind::Material, I | M | R, Pose::RD, "index, middle and ring side by side, widest angle up to 60° (vs RD)", "index, middle and ring up, thumb holds the little finger"),
    info(Pose::M4, "4", PoseKind::Material, I | M | R | L, Pose::RE, "four fingers without the thumb (vs RE and 9)", "four fingers up, thumb folded across the palm"),
    info(Pose::M5, "5", PoseKind::Material, T | I | M | R | L, Pose::M4, "all five fingers (the only pose with five)", "open palm, fingers spread"),
    info(Pose::M6, "6", PoseKind::Material, T | L, Pose::M7, "thumb and little finger, widest angle over 90° (vs 7)", "'call me': thumb and little finger out"),
    info(Pose::M7, "7", PoseKind::Material, T | I, Pose::M6, "thumb and index, widest angle up to 90° (vs 6)", "L shape: thumb and index out"),
    info(Pose::M8, "8", PoseKind::Material, T | I | M, Pose::RB, "thumb, index and middle, widest angle up to 100° (vs RB)", "thumb, index and middle out, ring and little folded"),
    info(Pose::M9, "9", PoseKind::Material, T | I | M | R, Pose::RE, "thumb, index, middle and ring, widest angle up to 120° (vs RE)", "open hand with only the little finger folded"),
];

#[allow(clippy::too_many_arguments)] // a private const constructor for the table above
const fn info(
    pose: Pose,
    label: &'static str,
    kind: PoseKind,
    fingers: u8,
    twin: Pose,
    distinguish: &'static str,
    how: &'static str,
) -> PoseInfo {
    PoseInfo {
        pose,
        label,
        kind,
        fingers: FingerSet(fingers),
        twin,
        distinguish,
        how,
    }
}

impl Pose {
    /// All 14 poses in table order.
    pub const ALL: [Pose; 14] = [
        Pose::RA,
        Pose::RB,
        Pose::RC,
        Pose::RD,
        Pose::RE,
        Pose::M1,
        Pose::M2,
        Pose::M3,
        Pose::M4,
        Pose::M5,
        Pose::M6,
        Pose::M7,
        Pose::M8,
        Pose::M9,
    ];

    /// The five rank poses, RA … RE.
    pub const RANKS: [Pose; 5] = [Pose::RA, Pose::RB, Pose::RC, Pose::RD, Pose::RE];

    /// The nine material poses, 1 … 9.
    pub const MATERIALS: [Pose; 9] = [
        Pose::M1,
        Pose::M2,
        Pose::M3,
        Pose::M4,
        Pose::M5,
        Pose::M6,
        Pose::M7,
        Pose::M8,
        Pose::M9,
    ];

    /// Index of the pose in [`POSES`] / [`Pose::ALL`].
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }

    /// The table row of this pose.
    #[must_use]
    pub fn info(self) -> &'static PoseInfo {
        &POSES[self.index()]
    }

    /// "RA" … "RE", "1" … "9".
    #[must_use]
    pub fn label(self) -> &'static str {
        self.info().label
    }

    /// Rank or material.
    #[must_use]
    pub fn kind(self) -> PoseKind {
        self.info().kind
    }

    /// The pose with this label, if any.
    #[must_use]
    pub fn from_label(label: &str) -> Option<Pose> {
        POSES.iter().find(|p| p.label == label).map(|p| p.pose)
    }

    /// The fingers a synthetic operator extends for this pose.
    #[must_use]
    pub fn fingers(self) -> FingerSet {
        self.info().fingers
    }
}

/// The angle thresholds of the decision table (the paper's Table 1), in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DecisionThresholds {
    /// 2 segments with thumb: 6 above, 7 at or below.
    pub two_thumb_deg: f32,
    /// 2 segments without thumb: RC above, 2 at or below.
    pub two_no_thumb_deg: f32,
    /// 3 segments with thumb: RB above, 8 at or below.
    pub three_thumb_deg: f32,
    /// 3 segments without thumb: RD above, 3 at or below.
    pub three_no_thumb_deg: f32,
    /// 4 segments with thumb: RE above, 9 at or below.
    pub four_thumb_deg: f32,
}

impl Default for DecisionThresholds {
    fn default() -> Self {
        DecisionThresholds {
            two_thumb_deg: 90.0,
            two_no_thumb_deg: 50.0,
            three_thumb_deg: 100.0,
            three_no_thumb_deg: 60.0,
            four_thumb_deg: 120.0,
        }
    }
}

/// The outcome of the decision table for one hand.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// The pose, or `None` for 0 or more than 5 segments.
    pub pose: Option<Pose>,
    /// The θmax threshold that was compared, when the row has one.
    pub threshold_deg: Option<f32>,
}

impl DecisionThresholds {
    /// Table 1 of docs/poses.md: segments, thumb flag and θmax (degrees) → pose.
    #[must_use]
    pub fn decide(&self, segments: usize, thumb: bool, theta_max_deg: f32) -> Decision {
        let pick = |th: f32, above: Pose, at_or_below: Pose| Decision {
            pose: Some(if theta_max_deg > th {
                above
            } else {
                at_or_below
            }),
            threshold_deg: Some(th),
        };
        let fixed = |p: Pose| Decision {
            pose: Some(p),
            threshold_deg: None,
        };
        match (segments, thumb) {
            (1, true) => fixed(Pose::RA),
            (1, false) => fixed(Pose::M1),
            (2, true) => pick(self.two_thumb_deg, Pose::M6, Pose::M7),
            (2, false) => pick(self.two_no_thumb_deg, Pose::RC, Pose::M2),
            (3, true) => pick(self.three_thumb_deg, Pose::RB, Pose::M8),
            (3, false) => pick(self.three_no_thumb_deg, Pose::RD, Pose::M3),
            (4, true) => pick(self.four_thumb_deg, Pose::RE, Pose::M9),
            (4, false) => fixed(Pose::M4),
            (5, _) => fixed(Pose::M5),
            _ => Decision {
                pose: None,
                threshold_deg: None,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_in_enum_order_and_labels_round_trip() {
        for (i, p) in Pose::ALL.iter().enumerate() {
            assert_eq!(POSES[i].pose, *p);
            assert_eq!(p.index(), i);
            assert_eq!(Pose::from_label(p.label()), Some(*p));
            let json = serde_json::to_string(p).unwrap();
            assert_eq!(json, std::format!("\"{}\"", p.label()));
        }
        assert_eq!(Pose::from_label("R"), None);
    }

    #[test]
    fn every_pose_is_reached_by_the_table_from_its_own_fingers() {
        let th = DecisionThresholds::default();
        for p in Pose::ALL {
            let f = p.fingers();
            let segs = usize::from(f.count());
            let thumb = f.has(finger::THUMB);
            // The pose's θmax lies on the side of its row's threshold that selects it.
            let d_lo = th.decide(segs, thumb, 0.0).pose;
            let d_hi = th.decide(segs, thumb, 179.0).pose;
            assert!(d_lo == Some(p) || d_hi == Some(p), "{p:?} not reachable");
        }
    }

    #[test]
    fn ranks_and_materials_split_the_table_by_kind() {
        assert!(Pose::RANKS.iter().all(|p| p.kind() == PoseKind::Rank));
        assert!(Pose::MATERIALS
            .iter()
            .all(|p| p.kind() == PoseKind::Material));
        assert_eq!(Pose::RANKS.len() + Pose::MATERIALS.len(), Pose::ALL.len());
    }

    #[test]
    fn thresholds_are_strictly_greater_than() {
        let th = DecisionThresholds::default();
        assert_eq!(th.decide(2, true, 90.0).pose, Some(Pose::M7));
        assert_eq!(th.decide(2, true, 90.1).pose, Some(Pose::M6));
        assert_eq!(th.decide(0, false, 0.0).pose, None);
        assert_eq!(th.decide(6, true, 0.0).pose, None);
    }
}
