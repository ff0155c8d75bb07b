//! Where things are in the cell: the station layout (serde, from a config file), its
//! validation against the arm's limits, and the joint solutions the planner moves to.
//!
//! Place poses are given **per rank plus a material offset**: `rank_place[r]` is the centre of
//! rank r's tray and `material_offset_mm[m]` is added (x, y, z, base frame) for material m, so
//! 14 entries describe all 45 places and a tray can be moved as a whole. Every one of the 45
//! combinations (and its approach pose above it) is checked by [`StationLayout::validate`].

use crate::arm::{
    inverse, ArmLimits, IkError, JointAngles, OperatorZone, ToolPose, Trajectory, TrajectoryError,
    GRIPPER_MAX_MM, GRIPPER_MIN_MM,
};
use crate::pose::{Pose, PoseKind};
use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

/// A named place the arm moves to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Target {
    /// The home (ready) joint position.
    Home,
    /// Above the pick position.
    PickApproach,
    /// The pick position in the uninspected area.
    Pick,
    /// Holding the object up in front of the operator.
    Present,
    /// Above a result's place.
    PlaceApproach {
        /// Rank.
        rank: Pose,
        /// Material.
        material: Pose,
    },
    /// A result's place.
    Place {
        /// Rank.
        rank: Pose,
        /// Material.
        material: Pose,
    },
    /// Above the unresolved tray.
    UnresolvedApproach,
    /// The unresolved tray.
    Unresolved,
}

/// Which gripper setting is wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum GripperSetting {
    /// [`StationLayout::gripper_open_mm`].
    Open,
    /// [`StationLayout::gripper_grip_mm`].
    Grip,
}

/// What is wrong with a layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[non_exhaustive]
pub enum LayoutError {
    /// A pose has no joint solution within the limits.
    #[error("{entry:?}: {error}")]
    Unreachable {
        /// The bad entry.
        entry: Target,
        /// Why.
        error: IkError,
    },
    /// A standard move between two entries cannot be planned (e.g. dips below the floor).
    #[error("{from:?} → {to:?}: {error}")]
    Path {
        /// Start of the move.
        from: Target,
        /// End of the move.
        to: Target,
        /// Why.
        error: TrajectoryError,
    },
    /// A gripper opening outside the stroke, or open not wider than grip.
    #[error("gripper {setting:?} = {opening_mm} mm, must be in {min_mm} … {max_mm} mm")]
    Gripper {
        /// Which setting.
        setting: GripperSetting,
        /// Its value, mm.
        opening_mm: f32,
        /// Lowest allowed, mm.
        min_mm: f32,
        /// Highest allowed, mm.
        max_mm: f32,
    },
    /// The approach height is not a positive finite number.
    #[error("approach height {mm} mm must be positive")]
    ApproachHeight {
        /// Its value, mm.
        mm: f32,
    },
}

/// The cell's geometry; see the module doc.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StationLayout {
    /// Ready position, joint angles.
    pub home: JointAngles,
    /// Where the next uninspected object is gripped.
    pub pick: ToolPose,
    /// Where the object is held up for the operator.
    pub present: ToolPose,
    /// Tray centre per rank RA … RE.
    pub rank_place: [ToolPose; 5],
    /// Offset (x, y, z mm) within a tray per material 1 … 9.
    pub material_offset_mm: [[f32; 3]; 9],
    /// Where objects without an answer go.
    pub unresolved: ToolPose,
    /// Approach poses are this far above pick / place / unresolved, mm.
    pub approach_height_mm: f32,
    /// Gripper opening when releasing / before gripping, mm.
    pub gripper_open_mm: f32,
    /// Gripper goal when gripping, mm (smaller than the object: current-based position mode
    /// squeezes with its current limit instead of reaching it).
    pub gripper_grip_mm: f32,
}

fn down(x_mm: f32, y_mm: f32, z_mm: f32) -> ToolPose {
    ToolPose {
        x_mm,
        y_mm,
        z_mm,
        pitch_deg: 90.0,
    }
}

/// A pose at `radius_mm` from the joint 1 axis at yaw `deg`, gripper pointing down.
fn polar_down(deg: f32, radius_mm: f32, z_mm: f32) -> ToolPose {
    let a = deg.to_radians();
    down(
        crate::arm::kinematics::BASE_X_MM + radius_mm * libm::cosf(a),
        radius_mm * libm::sinf(a),
        z_mm,
    )
}

impl Default for StationLayout {
    /// The operator sits in front (+X, inside [`OperatorZone::default`]); the uninspected
    /// area is to the left (yaw +90°), the unresolved tray back left (+145°), and the five rank
    /// trays fan out on the right at yaw −25°, −55°, −85°, −115°, −145°, 165 mm out, each a
    /// 3 × 3 grid of material places 30 mm apart. Objects are gripped 30 mm above the table.
    fn default() -> Self {
        let mut material_offset_mm = [[0.0; 3]; 9];
        for (i, o) in material_offset_mm.iter_mut().enumerate() {
            let (row, col) = ((i / 3) as f32, (i % 3) as f32);
            *o = [(col - 1.0) * 30.0, (row - 1.0) * 30.0, 0.0];
        }
        StationLayout {
            home: JointAngles([0.0, -1.0, 0.7, 0.3]),
            pick: polar_down(90.0, 200.0, 30.0),
            present: ToolPose {
                x_mm: 260.0,
                y_mm: 0.0,
                z_mm: 200.0,
                pitch_deg: 0.0,
            },
            rank_place: [-25.0f32, -55.0, -85.0, -115.0, -145.0]
                .map(|deg| polar_down(deg, 165.0, 30.0)),
            material_offset_mm,
            unresolved: polar_down(145.0, 165.0, 30.0),
            approach_height_mm: 50.0,
            gripper_open_mm: 70.0,
            gripper_grip_mm: 25.0,
        }
    }
}

/// Joint solutions of every layout entry, computed once.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// [`Target::Home`].
    pub home: JointAngles,
    /// [`Target::PickApproach`].
    pub pick_approach: JointAngles,
    /// [`Target::Pick`].
    pub pick: JointAngles,
    /// [`Target::Present`].
    pub present: JointAngles,
    /// [`Target::UnresolvedApproach`].
    pub unresolved_approach: JointAngles,
    /// [`Target::Unresolved`].
    pub unresolved: JointAngles,
    /// `(approach, place)` per rank × 9 + material.
    pub places: Vec<(JointAngles, JointAngles)>,
}

fn rank_index(rank: Pose) -> Option<usize> {
    (rank.kind() == PoseKind::Rank).then(|| rank.index())
}

fn material_index(material: Pose) -> Option<usize> {
    (material.kind() == PoseKind::Material).then(|| material.index().saturating_sub(5))
}

impl StationLayout {
    /// The place of `rank` × `material` (None if the kinds are swapped).
    #[must_use]
    pub fn place(&self, rank: Pose, material: Pose) -> Option<ToolPose> {
        let base = self.rank_place.get(rank_index(rank)?)?;
        let off = self.material_offset_mm.get(material_index(material)?)?;
        Some(ToolPose {
            x_mm: base.x_mm + off[0],
            y_mm: base.y_mm + off[1],
            z_mm: base.z_mm + off[2],
            pitch_deg: base.pitch_deg,
        })
    }

    /// `pose` raised by the approach height.
    #[must_use]
    pub fn approach(&self, pose: &ToolPose) -> ToolPose {
        ToolPose {
            z_mm: pose.z_mm + self.approach_height_mm,
            ..*pose
        }
    }

    /// Check every entry is reachable within `limits`; the first bad entry is named.
    pub fn validate(&self, limits: &ArmLimits) -> Result<(), LayoutError> {
        self.resolve(limits).map(|_| ())
    }

    /// Check and solve every entry, and check the standard moves between them (with the
    /// default operator zone's timing; the path shape does not depend on the zone).
    pub fn resolve(&self, limits: &ArmLimits) -> Result<Resolved, LayoutError> {
        if !(self.approach_height_mm.is_finite() && self.approach_height_mm > 0.0) {
            return Err(LayoutError::ApproachHeight {
                mm: self.approach_height_mm,
            });
        }
        let in_stroke = |v: f32| (GRIPPER_MIN_MM..=GRIPPER_MAX_MM).contains(&v);
        if !in_stroke(self.gripper_open_mm) {
            return Err(LayoutError::Gripper {
                setting: GripperSetting::Open,
                opening_mm: self.gripper_open_mm,
                min_mm: GRIPPER_MIN_MM,
                max_mm: GRIPPER_MAX_MM,
            });
        }
        if !(in_stroke(self.gripper_grip_mm) && self.gripper_grip_mm < self.gripper_open_mm) {
            return Err(LayoutError::Gripper {
                setting: GripperSetting::Grip,
                opening_mm: self.gripper_grip_mm,
                min_mm: GRIPPER_MIN_MM,
                max_mm: self.gripper_open_mm.min(GRIPPER_MAX_MM),
            });
        }
        let solve = |entry: Target, pose: &ToolPose| {
            inverse(pose, limits).map_err(|error| LayoutError::Unreachable { entry, error })
        };
        limits
            .check(&self.home)
            .map_err(|error| LayoutError::Unreachable {
                entry: Target::Home,
                error,
            })?;
        let pick = solve(Target::Pick, &self.pick)?;
        let pick_approach = solve(Target::PickApproach, &self.approach(&self.pick))?;
        let present = solve(Target::Present, &self.present)?;
        let unresolved = solve(Target::Unresolved, &self.unresolved)?;
        let unresolved_approach =
            solve(Target::UnresolvedApproach, &self.approach(&self.unresolved))?;
        let mut places = Vec::with_capacity(45);
        for rank in Pose::ALL.into_iter().filter(|p| p.kind() == PoseKind::Rank) {
            for material in Pose::ALL
                .into_iter()
                .filter(|p| p.kind() == PoseKind::Material)
            {
                // Both kinds are right here, so `place` is Some.
                let Some(place) = self.place(rank, material) else {
                    continue;
                };
                let a = solve(
                    Target::PlaceApproach { rank, material },
                    &self.approach(&place),
                )?;
                let p = solve(Target::Place { rank, material }, &place)?;
                places.push((a, p));
            }
        }
        let r = Resolved {
            home: self.home,
            pick_approach,
            pick,
            present,
            unresolved_approach,
            unresolved,
            places,
        };
        // The moves of a cycle (cycle.rs), each a straight line in joint space.
        let zone = OperatorZone::default();
        let check = |from: (Target, &JointAngles), to: (Target, &JointAngles)| {
            Trajectory::plan(from.1, to.1, limits, &zone)
                .map(|_| ())
                .map_err(|error| LayoutError::Path {
                    from: from.0,
                    to: to.0,
                    error,
                })
        };
        let home = (Target::Home, &r.home);
        let pa = (Target::PickApproach, &r.pick_approach);
        let present = (Target::Present, &r.present);
        check(home, pa)?;
        check(pa, (Target::Pick, &r.pick))?;
        check((Target::Pick, &r.pick), pa)?;
        check(pa, present)?;
        let mut finals = Vec::new();
        finals.push((
            (Target::UnresolvedApproach, &r.unresolved_approach),
            (Target::Unresolved, &r.unresolved),
        ));
        let mut k = 0;
        for rank in Pose::ALL.into_iter().filter(|p| p.kind() == PoseKind::Rank) {
            for material in Pose::ALL
                .into_iter()
                .filter(|p| p.kind() == PoseKind::Material)
            {
                if let Some((a, p)) = r.places.get(k) {
                    finals.push((
                        (Target::PlaceApproach { rank, material }, a),
                        (Target::Place { rank, material }, p),
                    ));
                }
                k += 1;
            }
        }
        for (approach, place) in finals {
            check(present, approach)?;
            check(approach, place)?;
            check(place, approach)?;
            check(approach, home)?;
        }
        Ok(r)
    }
}

impl Resolved {
    /// `(approach, place)` joints of `rank` × `material`.
    #[must_use]
    pub fn place(&self, rank: Pose, material: Pose) -> Option<(JointAngles, JointAngles)> {
        let i = rank_index(rank)? * 9 + material_index(material)?;
        self.places.get(i).copied()
    }

    /// The joints of `target` (None for a place whose rank and material kinds are swapped).
    #[must_use]
    pub fn joints(&self, target: Target) -> Option<JointAngles> {
        Some(match target {
            Target::Home => self.home,
            Target::PickApproach => self.pick_approach,
            Target::Pick => self.pick,
            Target::Present => self.present,
            Target::PlaceApproach { rank, material } => self.place(rank, material)?.0,
            Target::Place { rank, material } => self.place(rank, material)?.1,
            Target::UnresolvedApproach => self.unresolved_approach,
            Target::Unresolved => self.unresolved,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_layout_is_valid_and_has_45_places() {
        let l = ArmLimits::default();
        let r = StationLayout::default().resolve(&l).unwrap();
        assert_eq!(r.places.len(), 45);
        let lay = StationLayout::default();
        for (approach, place) in &r.places {
            l.check(approach).unwrap();
            l.check(place).unwrap();
        }
        // Index arithmetic: RC-7 is rank tray 2 + offset 6.
        let p = lay.place(Pose::RC, Pose::M7).unwrap();
        assert_eq!(
            p.x_mm,
            lay.rank_place[2].x_mm + lay.material_offset_mm[6][0]
        );
        assert_eq!(
            p.y_mm,
            lay.rank_place[2].y_mm + lay.material_offset_mm[6][1]
        );
        assert_eq!(lay.place(Pose::M7, Pose::RC), None);
        let (_, jp) = r.place(Pose::RC, Pose::M7).unwrap();
        let fk = crate::arm::forward(&jp);
        assert!((fk.x_mm - p.x_mm).abs() < 0.05 && (fk.y_mm - p.y_mm).abs() < 0.05);
        assert!(lay.place(Pose::RE, Pose::M9).is_some());
        assert!(r.place(Pose::RE, Pose::M9).is_some());
    }

    #[test]
    fn bad_entries_are_named() {
        let l = ArmLimits::default();
        let mut lay = StationLayout::default();
        lay.material_offset_mm[8] = [200.0, 0.0, 0.0];
        match lay.validate(&l) {
            Err(LayoutError::Unreachable {
                entry: Target::PlaceApproach { rank, material },
                ..
            }) => {
                assert_eq!((rank, material), (Pose::RA, Pose::M9));
            }
            other => panic!("{other:?}"),
        }
        let mut lay = StationLayout::default();
        lay.present.x_mm = f32::NAN;
        assert!(matches!(
            lay.validate(&l),
            Err(LayoutError::Unreachable {
                entry: Target::Present,
                error: IkError::NotFinite
            })
        ));
        let lay = StationLayout {
            home: JointAngles([0.0, 2.0, 0.0, 0.0]),
            ..StationLayout::default()
        };
        assert!(matches!(
            lay.validate(&l),
            Err(LayoutError::Unreachable {
                entry: Target::Home,
                error: IkError::JointOutOfLimits { joint: 2, .. }
            })
        ));
        let lay = StationLayout {
            gripper_grip_mm: 75.0,
            ..StationLayout::default()
        };
        assert!(matches!(
            lay.validate(&l),
            Err(LayoutError::Gripper {
                setting: GripperSetting::Grip,
                ..
            })
        ));
        let lay = StationLayout {
            approach_height_mm: -1.0,
            ..StationLayout::default()
        };
        assert!(matches!(
            lay.validate(&l),
            Err(LayoutError::ApproachHeight { .. })
        ));
    }

    #[test]
    fn every_target_names_its_solved_joints() {
        let r = StationLayout::default()
            .resolve(&ArmLimits::default())
            .unwrap();
        assert_eq!(r.joints(Target::Home), Some(r.home));
        assert_eq!(r.joints(Target::PickApproach), Some(r.pick_approach));
        assert_eq!(r.joints(Target::Pick), Some(r.pick));
        assert_eq!(r.joints(Target::Present), Some(r.present));
        assert_eq!(
            r.joints(Target::UnresolvedApproach),
            Some(r.unresolved_approach)
        );
        assert_eq!(r.joints(Target::Unresolved), Some(r.unresolved));
        let (a, p) = r.place(Pose::RB, Pose::M4).unwrap();
        let (rank, material) = (Pose::RB, Pose::M4);
        assert_eq!(r.joints(Target::PlaceApproach { rank, material }), Some(a));
        assert_eq!(r.joints(Target::Place { rank, material }), Some(p));
        assert_ne!(a, p);
        // Kinds swapped: no such place.
        let (rank, material) = (Pose::M4, Pose::RB);
        assert_eq!(r.joints(Target::Place { rank, material }), None);
    }

    #[test]
    fn layout_json_round_trip_and_partial_config() {
        let lay = StationLayout::default();
        let json = serde_json::to_string(&lay).unwrap();
        let back: StationLayout = serde_json::from_str(&json).unwrap();
        assert_eq!(back, lay);
        let partial: StationLayout =
            serde_json::from_str(r#"{"approach_height_mm": 80.0}"#).unwrap();
        assert_eq!(partial.approach_height_mm, 80.0);
        assert_eq!(partial.pick, lay.pick);
    }
}
