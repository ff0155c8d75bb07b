//! One frame's evidence as an [`Observation`](super::understand::Observation), the step
//! every shell shares: the parts detector's matches as [`PartSighting`]s in
//! [`PART_ORDER`], the landmark net's hand lifted to the table, and the per-frame line
//! `understand --json` prints.

use alloc::vec::Vec;
use serde::Serialize;

use super::hand::{lift_to_table, Joints};
use super::understand::{FrameResult, PartSighting, PlanarPose};
use crate::parts::builtin::PartKind;
use crate::parts::camera::CameraCalibration;
use crate::parts::detect::{Detection, PartLibrary};

/// The parts in the order of the visibility vector (the parts model's order).
pub const PART_ORDER: [PartKind; 3] = [PartKind::Gear, PartKind::Shaft, PartKind::Base];

/// Height of the wrist above the table assumed when there is no depth frame: a hand
/// working on the plate's parts.
pub const ASSUMED_HAND_HEIGHT_MM: f32 = 60.0;

/// The detector's matches `found` (of `library`'s parts) as sightings in [`PART_ORDER`]:
/// a part the library lacks or the detector did not report has visibility 0; a pose is
/// kept only for a visible part.
#[must_use]
pub fn sightings_from(library: &PartLibrary, found: &[Detection]) -> Vec<PartSighting> {
    PART_ORDER
        .iter()
        .map(|kind| {
            let d = library
                .names()
                .iter()
                .position(|n| n == kind.name())
                .and_then(|i| found.iter().find(|d| d.part == i));
            PartSighting {
                visibility: d.map_or(0.0, |d| d.visibility),
                pose: d
                    .filter(|d| d.visible)
                    .and_then(|d| d.pose)
                    .map(|p| PlanarPose {
                        x_mm: p.x_mm,
                        y_mm: p.y_mm,
                        yaw_deg: p.yaw_deg,
                    }),
            }
        })
        .collect()
}

/// The net's landmarks (frame pixels) on the table (see [`lift_to_table`]), the wrist at
/// [`ASSUMED_HAND_HEIGHT_MM`] unless a depth frame (`data`, width) places it.
#[must_use]
pub fn hand_on_table(
    points_px: &Joints,
    calibration: &CameraCalibration,
    depth_mm: Option<(&[u16], u32)>,
) -> Option<Joints> {
    lift_to_table(points_px, calibration, depth_mm, ASSUMED_HAND_HEIGHT_MM)
}

/// The three probabilities of a [`FrameLine`], rounded to 3 decimals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LineP {
    /// p(Insert).
    pub insert: f64,
    /// p(Other).
    pub other: f64,
    /// p(Screw).
    pub screw: f64,
}

/// One frame's result as `assembly understand --json` prints it:
/// `{"class":"screw","frame":12,"p":{"insert":0.1,"other":0.2,"screw":0.7}}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameLine {
    /// The most probable class.
    pub class: &'static str,
    /// The frame's index.
    pub frame: usize,
    /// The filtered probabilities.
    pub p: LineP,
}

impl FrameLine {
    /// The line of `r`.
    #[must_use]
    pub fn of(r: &FrameResult) -> FrameLine {
        let round3 = |v: f32| libm::round(f64::from(v) * 1000.0) / 1000.0;
        FrameLine {
            class: r.class.name(),
            frame: r.frame,
            p: LineP {
                insert: round3(r.p[1]),
                other: round3(r.p[2]),
                screw: round3(r.p[0]),
            },
        }
    }
}
