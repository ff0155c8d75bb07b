//! The OpenMANIPULATOR-X arm model (docs/robot.md §3): joint and tool-pose types, joint limits,
//! forward and inverse kinematics ([`kinematics`]), time-parameterised joint moves with the
//! near-operator speed cap ([`trajectory`]), the unit conversions between radians, millimetres
//! and servo ticks, and the control-table writes each arm command makes ([`bus`]). Pure
//! functions: nothing here touches the bus or reads a clock.
//!
//! Frame: the noetic/humble base frame of robot.md §3.2 (origin on the base plate, +X forward,
//! +Z up, joint 1 axis at x = 12 mm), millimetres and radians.

pub mod bus;
pub mod kinematics;
pub mod trajectory;

pub use bus::{
    command_writes, gripper_current_write, hold_position_write, setup_writes, wanted_modes, ArmIds,
    BusRead, BusWrite, CommandRefused, CommandWrites, ServoModes, WriteKind, GRIPPER_GOAL_CURRENT,
};
pub use kinematics::{forward, inverse, tool_velocity_mm, IkError};
pub use trajectory::{DriveProfile, OperatorZone, ServoProfile, Trajectory, TrajectoryError};

use serde::{Deserialize, Serialize};

/// Joint angles of joints 1–4 (servo IDs 11–14), radians, 0 = servo tick 2048.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct JointAngles(pub [f32; 4]);

/// The tool point (robot.md `end_effector_link`, 126 mm past the wrist joint) and the tool's
/// pitch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ToolPose {
    /// Forward, mm.
    pub x_mm: f32,
    /// Left, mm.
    pub y_mm: f32,
    /// Up, mm.
    pub z_mm: f32,
    /// Tool pitch relative to horizontal in degrees, positive = tool pointing down (the sign of
    /// joints 2–4: `pitch = q2 + q3 + q4`). 90 = straight down, 0 = horizontal forward.
    pub pitch_deg: f32,
}

/// Joint position, velocity and acceleration limits, plus the table floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ArmLimits {
    /// Lower joint limits, rad.
    pub min_rad: [f32; 4],
    /// Upper joint limits, rad.
    pub max_rad: [f32; 4],
    /// Per-joint maximum speed, rad/s.
    pub max_velocity_rad_s: [f32; 4],
    /// Per-joint maximum acceleration, rad/s².
    pub max_acceleration_rad_s2: [f32; 4],
    /// Lowest tool-point height, mm: [`inverse`] rejects goals below it and a trajectory may
    /// not descend below it.
    pub min_tool_z_mm: f32,
}

impl Default for ArmLimits {
    /// The intersection of the three ROBOTIS limit sets of robot.md §3.3 (URDF main/humble, URDF
    /// noetic, noetic libs), so no ROBOTIS stack would refuse a goal we send; speed 1.5 rad/s and
    /// acceleration 3 rad/s², well under the MoveIt 5.0 / 5.0 because a person shares the cell.
    fn default() -> Self {
        use core::f32::consts::PI;
        ArmLimits {
            min_rad: [-0.9 * PI, -1.5, -0.3 * PI, -1.7],
            max_rad: [0.9 * PI, 1.5, 1.382_3, 1.97],
            max_velocity_rad_s: [1.5; 4],
            max_acceleration_rad_s2: [3.0; 4],
            min_tool_z_mm: 5.0,
        }
    }
}

impl ArmLimits {
    /// Ok when every joint of `q` is finite and inside `[min_rad, max_rad]`; otherwise the first
    /// offending joint (1-based) with its value and limits.
    pub fn check(&self, q: &JointAngles) -> Result<(), IkError> {
        for (i, &v) in q.0.iter().enumerate() {
            let (lo, hi) = (self.min_rad[i], self.max_rad[i]);
            // Written so that NaN fails the test.
            if !(v >= lo && v <= hi) {
                return Err(IkError::JointOutOfLimits {
                    joint: joint_number(i),
                    value_rad: v,
                    min_rad: lo,
                    max_rad: hi,
                });
            }
        }
        Ok(())
    }
}

/// 1-based joint number of array index `i` (0..4).
fn joint_number(i: usize) -> u8 {
    // i < 4 here; the fallback is never taken but avoids a cast that could truncate.
    u8::try_from(i + 1).unwrap_or(u8::MAX)
}

/// Servo ticks per revolution (robot.md §2).
pub const TICKS_PER_REV: i32 = crate::servo::units::PULSES_PER_REV;
/// The tick that means 0 rad (robot.md §3.2).
pub const CENTRE_TICKS: i32 = crate::servo::units::CENTRE;
/// Radians per tick: 2π / 4096.
pub const RAD_PER_TICK: f32 = crate::servo::units::RAD_PER_PULSE;

// Joint radians ↔ Goal/Present Position ticks are the servo's own unit conversion (nearest
// tick, NaN → centre, saturating; no overflow for any raw value).
pub use crate::servo::units::{rad_to_ticks, ticks_to_rad};

impl JointAngles {
    /// Goal Position ticks of servos 11–14.
    #[must_use]
    pub fn to_ticks(&self) -> [i32; 4] {
        self.0.map(rad_to_ticks)
    }

    /// From Present Position ticks of servos 11–14.
    #[must_use]
    pub fn from_ticks(ticks: [i32; 4]) -> JointAngles {
        JointAngles(ticks.map(ticks_to_rad))
    }

    /// Largest absolute per-joint difference, rad.
    #[must_use]
    pub fn max_abs_diff(&self, other: &JointAngles) -> f32 {
        self.0
            .iter()
            .zip(other.0.iter())
            .map(|(a, b)| libm::fabsf(a - b))
            .fold(0.0, f32::max)
    }
}

/// Gripper finger travel per tick, mm: the `main`/`jazzy` calibration of robot.md §3.5
/// (finger \[m\] = (raw − 2048) × 17.626 µm, in the Drive Mode 5 = reversed coordinates).
pub const GRIPPER_MM_PER_TICK: f32 = 0.017_626_622;
/// Opening at finger joint 0: the URDF puts the finger frames at y = ±21 mm.
pub const GRIPPER_OPENING_AT_ZERO_MM: f32 = 42.0;
/// Smallest opening: finger joint −0.010 m (SRDF "close").
pub const GRIPPER_MIN_MM: f32 = GRIPPER_OPENING_AT_ZERO_MM - 20.0;
/// Largest opening: finger joint +0.019 m (SRDF "open").
pub const GRIPPER_MAX_MM: f32 = GRIPPER_OPENING_AT_ZERO_MM + 38.0;

/// Gripper opening (distance between the two finger frames, mm) → servo 15 Goal Position ticks.
/// Each finger moves by the finger-joint value (robot.md §3.5), so the opening changes by twice
/// it. The opening is clamped to [`GRIPPER_MIN_MM`, `GRIPPER_MAX_MM`] (NaN → closed), so the
/// result is always a tick the gripper accepts. This and [`gripper_ticks_to_mm`] are the only
/// place the calibration lives.
#[must_use]
pub fn gripper_mm_to_ticks(opening_mm: f32) -> i32 {
    let mm = if opening_mm.is_nan() {
        GRIPPER_MIN_MM
    } else {
        opening_mm.clamp(GRIPPER_MIN_MM, GRIPPER_MAX_MM)
    };
    let finger_mm = (mm - GRIPPER_OPENING_AT_ZERO_MM) / 2.0;
    CENTRE_TICKS + libm::roundf(finger_mm / GRIPPER_MM_PER_TICK) as i32
}

/// Servo 15 Present Position ticks → gripper opening in mm (not clamped: a reading outside the
/// stroke is reported as it is).
#[must_use]
pub fn gripper_ticks_to_mm(ticks: i32) -> f32 {
    let finger_mm = (f64::from(ticks) - f64::from(CENTRE_TICKS)) * f64::from(GRIPPER_MM_PER_TICK);
    (f64::from(GRIPPER_OPENING_AT_ZERO_MM) + 2.0 * finger_mm) as f32
}

/// Proptest strategies shared by the arm's test modules.
#[cfg(test)]
pub(crate) mod test_support {
    use super::{ArmLimits, JointAngles};
    use proptest::prelude::*;

    /// Any joint vector inside the default limits.
    pub(crate) fn joints_in_limits() -> impl Strategy<Value = JointAngles> {
        let l = ArmLimits::default();
        (
            l.min_rad[0]..l.max_rad[0],
            l.min_rad[1]..l.max_rad[1],
            l.min_rad[2]..l.max_rad[2],
            l.min_rad[3]..l.max_rad[3],
        )
            .prop_map(|(a, b, c, d)| JointAngles([a, b, c, d]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_round_trip_and_centre() {
        assert_eq!(rad_to_ticks(0.0), 2048);
        assert_eq!(rad_to_ticks(core::f32::consts::PI), 4096);
        assert_eq!(rad_to_ticks(-core::f32::consts::FRAC_PI_2), 1024);
        assert_eq!(rad_to_ticks(f32::NAN), 2048);
        for t in [0, 1, 1024, 2047, 2048, 2049, 3000, 4095] {
            assert_eq!(rad_to_ticks(ticks_to_rad(t)), t);
        }
        assert!((ticks_to_rad(2048 + 1) - 0.001_533_98).abs() < 1e-7);
        let q = JointAngles([0.1, -1.0, 0.7, 0.3]);
        let back = JointAngles::from_ticks(q.to_ticks());
        assert!(back.max_abs_diff(&q) <= RAD_PER_TICK / 2.0 + 1e-6);
    }

    #[test]
    fn gripper_endpoints_match_robot_md() {
        // robot.md §3.5 (computed): finger 0.019 m ↔ raw ≈ 3126, −0.010 m ↔ ≈ 1481.
        assert_eq!(gripper_mm_to_ticks(GRIPPER_MAX_MM), 3126);
        assert_eq!(gripper_mm_to_ticks(GRIPPER_MIN_MM), 1481);
        assert_eq!(gripper_mm_to_ticks(1000.0), 3126);
        assert_eq!(gripper_mm_to_ticks(f32::NAN), 1481);
        assert_eq!(gripper_mm_to_ticks(GRIPPER_OPENING_AT_ZERO_MM), 2048);
        for t in [1481, 1800, 2048, 2500, 3126] {
            assert_eq!(gripper_mm_to_ticks(gripper_ticks_to_mm(t)), t);
        }
    }

    #[test]
    fn limits_name_the_joint_and_reject_nan() {
        let l = ArmLimits::default();
        assert!(l.check(&JointAngles([0.0, -1.0, 0.7, 0.3])).is_ok());
        match l.check(&JointAngles([0.0, 0.0, 1.5, 0.0])) {
            Err(IkError::JointOutOfLimits {
                joint,
                value_rad,
                max_rad,
                ..
            }) => {
                assert_eq!(joint, 3);
                assert_eq!(value_rad, 1.5);
                assert!(max_rad < 1.5);
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            l.check(&JointAngles([0.0, f32::NAN, 0.0, 0.0])),
            Err(IkError::JointOutOfLimits { joint: 2, .. })
        ));
    }
}
