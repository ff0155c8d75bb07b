//! Forward and inverse kinematics of the OpenMANIPULATOR-X from the URDF geometry of robot.md
//! §3.2 (noetic/humble frame), and the tool-point velocity used by the speed cap.
//!
//! Joint 1 yaws the arm about a vertical axis at x = 12 mm; joints 2–4 pitch a planar chain
//! (shoulder 76.5 mm up, upper arm 24 mm forward + 128 mm up, forearm 124 mm, tool 126 mm) in
//! the vertical plane through that axis. Positive joints 2–4 pitch forward/down.

use super::{ArmLimits, JointAngles, ToolPose};
use serde::{Deserialize, Serialize};

/// Joint 1 axis x offset from the base origin, mm.
pub const BASE_X_MM: f32 = 12.0;
/// Shoulder (joint 2) height above the base origin, mm (17 + 59.5).
pub const SHOULDER_Z_MM: f32 = 76.5;
/// Upper arm, shoulder → elbow, forward component at q2 = 0, mm.
pub const UPPER_ARM_X_MM: f32 = 24.0;
/// Upper arm, shoulder → elbow, vertical component at q2 = 0, mm.
pub const UPPER_ARM_Z_MM: f32 = 128.0;
/// Forearm, elbow → wrist, mm.
pub const FOREARM_MM: f32 = 124.0;
/// Wrist → tool point, mm.
pub const TOOL_MM: f32 = 126.0;

/// Why a tool pose has no joint solution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[non_exhaustive]
pub enum IkError {
    /// A coordinate is NaN or infinite.
    #[error("tool pose is not finite")]
    NotFinite,
    /// The wrist centre is farther from the shoulder than upper arm + forearm.
    #[error("wrist {distance_mm} mm from the shoulder, reach is {reach_mm} mm")]
    Unreachable {
        /// Shoulder → wrist distance the pose needs, mm.
        distance_mm: f32,
        /// Upper arm + forearm, mm.
        reach_mm: f32,
    },
    /// The wrist centre is closer to the shoulder than the arm can fold.
    #[error("wrist {distance_mm} mm from the shoulder, closest is {min_mm} mm")]
    TooClose {
        /// Shoulder → wrist distance the pose needs, mm.
        distance_mm: f32,
        /// |upper arm − forearm|, mm.
        min_mm: f32,
    },
    /// The pose is below the table floor of [`ArmLimits::min_tool_z_mm`].
    #[error("tool at z = {z_mm} mm, floor is {min_z_mm} mm")]
    BelowFloor {
        /// Requested tool height, mm.
        z_mm: f32,
        /// The floor, mm.
        min_z_mm: f32,
    },
    /// The (elbow-up) solution puts a joint outside its limits.
    #[error("joint {joint} at {value_rad} rad, limits {min_rad} … {max_rad} rad")]
    JointOutOfLimits {
        /// 1 … 4 (servo ID 10 + joint).
        joint: u8,
        /// The solved angle, rad.
        value_rad: f32,
        /// Lower limit, rad.
        min_rad: f32,
        /// Upper limit, rad.
        max_rad: f32,
    },
}

/// Upper arm length, mm.
fn upper_arm_len() -> f32 {
    libm::hypotf(UPPER_ARM_X_MM, UPPER_ARM_Z_MM)
}

/// Angle of the upper arm forward of vertical at q2 = 0 (the 24 mm offset), rad.
fn upper_arm_offset() -> f32 {
    libm::atan2f(UPPER_ARM_X_MM, UPPER_ARM_Z_MM)
}

/// Tool point in the arm plane: (radial distance from the joint 1 axis, height), mm.
fn planar(q: &[f32; 4]) -> (f32, f32) {
    let [_, q2, q3, q4] = *q;
    let (s2, c2) = (libm::sinf(q2), libm::cosf(q2));
    let (s23, c23) = (libm::sinf(q2 + q3), libm::cosf(q2 + q3));
    let (s234, c234) = (libm::sinf(q2 + q3 + q4), libm::cosf(q2 + q3 + q4));
    let r = UPPER_ARM_X_MM * c2 + UPPER_ARM_Z_MM * s2 + FOREARM_MM * c23 + TOOL_MM * c234;
    let z = SHOULDER_Z_MM - UPPER_ARM_X_MM * s2 + UPPER_ARM_Z_MM * c2
        - FOREARM_MM * s23
        - TOOL_MM * s234;
    (r, z)
}

/// Forward kinematics: joint angles → tool pose.
#[must_use]
pub fn forward(q: &JointAngles) -> ToolPose {
    let (r, z) = planar(&q.0);
    let q1 = q.0[0];
    ToolPose {
        x_mm: BASE_X_MM + r * libm::cosf(q1),
        y_mm: r * libm::sinf(q1),
        z_mm: z,
        pitch_deg: (q.0[1] + q.0[2] + q.0[3]).to_degrees(),
    }
}

/// Tool-point velocity (mm per unit of `qdot`'s time base) at joints `q` moving with joint
/// rates `qdot`: the analytic Jacobian times `qdot`, as `[vx, vy, vz]`.
#[must_use]
pub fn tool_velocity_mm(q: &JointAngles, qdot: &[f32; 4]) -> [f32; 3] {
    let [q1, q2, q3, q4] = q.0;
    let [d1, d2, d3, d4] = *qdot;
    let (s2, c2) = (libm::sinf(q2), libm::cosf(q2));
    let (s23, c23) = (libm::sinf(q2 + q3), libm::cosf(q2 + q3));
    let (s234, c234) = (libm::sinf(q2 + q3 + q4), libm::cosf(q2 + q3 + q4));
    let (d23, d234) = (d2 + d3, d2 + d3 + d4);
    let r = UPPER_ARM_X_MM * c2 + UPPER_ARM_Z_MM * s2 + FOREARM_MM * c23 + TOOL_MM * c234;
    let dr = (-UPPER_ARM_X_MM * s2 + UPPER_ARM_Z_MM * c2) * d2
        - FOREARM_MM * s23 * d23
        - TOOL_MM * s234 * d234;
    let dz = (-UPPER_ARM_X_MM * c2 - UPPER_ARM_Z_MM * s2) * d2
        - FOREARM_MM * c23 * d23
        - TOOL_MM * c234 * d234;
    let (s1, c1) = (libm::sinf(q1), libm::cosf(q1));
    [dr * c1 - r * s1 * d1, dr * s1 + r * c1 * d1, dz]
}

/// Wrap an angle into (−π, π].
fn wrap(a: f32) -> f32 {
    use core::f32::consts::{PI, TAU};
    let w = a - TAU * libm::floorf((a + PI) / TAU);
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

/// Inverse kinematics: the elbow-up solution for `pose`, checked against `limits`.
///
/// Joint 1 faces the tool point (`atan2`), so a pose on the joint 1 axis takes joint 1 = 0.
/// Elbow-up is the only branch the default limits allow anyway (joint 3 ≥ −0.3π keeps the
/// elbow above the shoulder→wrist line).
pub fn inverse(pose: &ToolPose, limits: &ArmLimits) -> Result<JointAngles, IkError> {
    let ToolPose {
        x_mm,
        y_mm,
        z_mm,
        pitch_deg,
    } = *pose;
    if !(x_mm.is_finite() && y_mm.is_finite() && z_mm.is_finite() && pitch_deg.is_finite()) {
        return Err(IkError::NotFinite);
    }
    // A NaN floor (bad config) rejects everything rather than nothing.
    if z_mm < limits.min_tool_z_mm || limits.min_tool_z_mm.is_nan() {
        return Err(IkError::BelowFloor {
            z_mm,
            min_z_mm: limits.min_tool_z_mm,
        });
    }
    let dx = x_mm - BASE_X_MM;
    let q1 = libm::atan2f(y_mm, dx);
    let r = libm::hypotf(dx, y_mm);
    let phi = pitch_deg.to_radians();
    // Wrist centre in the arm plane, relative to the shoulder.
    let wr = r - TOOL_MM * libm::cosf(phi);
    let wz = z_mm + TOOL_MM * libm::sinf(phi) - SHOULDER_Z_MM;
    let d = libm::hypotf(wr, wz);
    let (l1, l2) = (upper_arm_len(), FOREARM_MM);
    if d > l1 + l2 {
        return Err(IkError::Unreachable {
            distance_mm: d,
            reach_mm: l1 + l2,
        });
    }
    if d < libm::fabsf(l1 - l2) {
        return Err(IkError::TooClose {
            distance_mm: d,
            min_mm: libm::fabsf(l1 - l2),
        });
    }
    // Angles measured from the +r axis, counter-clockwise (up). γ = forearm − upper arm.
    let c = ((d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
    let gamma = -libm::acosf(c); // elbow up: the forearm bends down from the upper arm
    let beta1 =
        libm::atan2f(wz, wr) - libm::atan2f(l2 * libm::sinf(gamma), l1 + l2 * libm::cosf(gamma));
    let q2 = wrap(core::f32::consts::FRAC_PI_2 - beta1 - upper_arm_offset());
    let theta23 = -(beta1 + gamma);
    let q3 = wrap(theta23 - q2);
    let q4 = wrap(phi - theta23);
    let q = JointAngles([q1, q2, q3, q4]);
    limits.check(&q)?;
    Ok(q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::test_support::joints_in_limits;
    use proptest::prelude::*;

    fn close(a: &ToolPose, b: &ToolPose, mm: f32, deg: f32) -> bool {
        (a.x_mm - b.x_mm).abs() < mm
            && (a.y_mm - b.y_mm).abs() < mm
            && (a.z_mm - b.z_mm).abs() < mm
            && (wrap((a.pitch_deg - b.pitch_deg).to_radians()))
                .abs()
                .to_degrees()
                < deg
    }

    #[test]
    fn zero_pose_matches_robot_md() {
        // robot.md §3.2: at all-zero joints the tool point is at x = 0.286 m, z = 0.2045 m.
        let p = forward(&JointAngles([0.0; 4]));
        assert!((p.x_mm - 286.0).abs() < 1e-3, "{p:?}");
        assert!(p.y_mm.abs() < 1e-3);
        assert!((p.z_mm - 204.5).abs() < 1e-3);
        assert_eq!(p.pitch_deg, 0.0);
        let q = inverse(&p, &ArmLimits::default()).unwrap();
        assert!(q.max_abs_diff(&JointAngles([0.0; 4])) < 1e-3, "{q:?}");
    }

    #[test]
    fn named_poses_round_trip() {
        // SRDF home, bringup initial positions, and a yawed variant.
        let l = ArmLimits::default();
        for q in [
            JointAngles([0.0, -1.0, 0.7, 0.3]),
            JointAngles([0.0, -1.0, 1.0, 0.0]),
            JointAngles([1.2, 0.3, 0.2, 1.0]),
        ] {
            let p = forward(&q);
            let back = inverse(&p, &l).unwrap();
            assert!(back.max_abs_diff(&q) < 2e-3, "{q:?} → {p:?} → {back:?}");
        }
        // Home: q2+q3+q4 = 0 → tool horizontal; tool above the shoulder and behind joint 3.
        let home = forward(&JointAngles([0.0, -1.0, 0.7, 0.3]));
        assert!(home.pitch_deg.abs() < 1e-4);
        assert!(home.z_mm > SHOULDER_Z_MM);
    }

    #[test]
    fn straight_up_and_down_geometry() {
        // Pointing straight down at (200, 0, 50): the wrist is directly above, 126 mm up.
        let l = ArmLimits::default();
        let target = ToolPose {
            x_mm: 200.0,
            y_mm: 0.0,
            z_mm: 50.0,
            pitch_deg: 90.0,
        };
        let q = inverse(&target, &l).unwrap();
        assert!(close(&forward(&q), &target, 0.01, 0.01));
        assert!((q.0[1] + q.0[2] + q.0[3] - core::f32::consts::FRAC_PI_2).abs() < 1e-4);
    }

    #[test]
    fn typed_errors() {
        let l = ArmLimits::default();
        let far = ToolPose {
            x_mm: 600.0,
            y_mm: 0.0,
            z_mm: 100.0,
            pitch_deg: 0.0,
        };
        match inverse(&far, &l) {
            Err(IkError::Unreachable {
                distance_mm,
                reach_mm,
            }) => {
                assert!(distance_mm > reach_mm);
                assert!((reach_mm - (130.234 + 124.0)).abs() < 0.01);
            }
            other => panic!("{other:?}"),
        }
        let low = ToolPose { z_mm: -20.0, ..far };
        assert!(matches!(inverse(&low, &l), Err(IkError::BelowFloor { .. })));
        let nan = ToolPose {
            x_mm: f32::NAN,
            ..far
        };
        assert_eq!(inverse(&nan, &l), Err(IkError::NotFinite));
        // Reachable by distance but needs the wrist bent back beyond joint 4's limit.
        let bent = ToolPose {
            x_mm: 150.0,
            y_mm: 0.0,
            z_mm: 250.0,
            pitch_deg: -90.0,
        };
        assert!(matches!(
            inverse(&bent, &l),
            Err(IkError::JointOutOfLimits { joint: 4, .. })
        ));
        // Straight behind the robot at low height: joint 1 at π is outside ±0.9π.
        let behind = ToolPose {
            x_mm: -150.0,
            y_mm: 0.0,
            z_mm: 60.0,
            pitch_deg: 90.0,
        };
        assert!(matches!(
            inverse(&behind, &l),
            Err(IkError::JointOutOfLimits { joint: 1, .. })
        ));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]
        /// Over the whole in-limits joint space: IK of FK finds the same joints whenever the tool
        /// point is in front of the joint 1 axis (r > 1 mm, where atan2 picks the same q1) and
        /// above the floor; in every case a solution it does return reproduces the pose.
        #[test]
        fn fk_ik_round_trip(q in joints_in_limits()) {
            let l = ArmLimits::default();
            let p = forward(&q);
            let (r, _) = planar(&q.0);
            match inverse(&p, &l) {
                Ok(back) => {
                    prop_assert!(l.check(&back).is_ok());
                    prop_assert!(close(&forward(&back), &p, 0.05, 0.01), "{:?} vs {:?}", forward(&back), p);
                    if r > 1.0 {
                        prop_assert!(back.max_abs_diff(&q) < 5e-3, "{:?} → {:?}", q, back);
                    }
                }
                Err(e) => {
                    // Only poses behind the axis (other q1 branch) or below the floor may fail.
                    prop_assert!(r <= 1.0 || p.z_mm < l.min_tool_z_mm, "{:?}: {:?} {}", q, e, r);
                }
            }
        }

        /// The analytic tool velocity equals the finite difference of FK.
        #[test]
        fn velocity_matches_finite_difference(q in joints_in_limits(), d in proptest::array::uniform4(-1.0f32..1.0)) {
            let h = 1e-3f32;
            let mut qp = q; let mut qm = q;
            for ((p, m), di) in qp.0.iter_mut().zip(qm.0.iter_mut()).zip(d.iter()) { *p += di * h; *m -= di * h; }
            let (a, b) = (forward(&qp), forward(&qm));
            let fd = [(a.x_mm - b.x_mm) / (2.0 * h), (a.y_mm - b.y_mm) / (2.0 * h), (a.z_mm - b.z_mm) / (2.0 * h)];
            let v = tool_velocity_mm(&q, &d);
            for k in 0..3 { prop_assert!((fd[k] - v[k]).abs() < 2.0, "{:?} vs {:?}", fd, v); }
        }
    }
}
