//! Time-parameterised joint moves: a synchronised trapezoidal profile along the straight line
//! from a start to a goal joint vector, within per-joint speed and acceleration limits, slowed
//! as a whole when the tool passes through the near-operator zone so that the tool point never
//! exceeds the zone's Cartesian speed cap (ISO 10218-1 reduced speed, 250 mm/s).
//!
//! All joints share one normalised profile `s(t)` (accelerate for `accel_ms`, cruise, decelerate
//! for `accel_ms`, total `duration_ms`, both whole milliseconds). That is exactly what the
//! XM430's *time-based* profile executes (Drive Mode bit 2: Profile Velocity = total time,
//! Profile Acceleration = ramp time, robot.md §2/§3.4), so [`DriveProfile::TimeBased`] realises
//! the planned motion to the millisecond. The velocity-based values are per-joint upper bounds.
//!
//! Speed cap: scaling time by `f` scales the tool speed at every point of the (unchanged) path
//! by `1/f`, so the plan samples the tool speed along the path, and if any sample whose stretch
//! of path could reach the zone exceeds 95 % of the cap, stretches the whole move by the ratio.
//! "Could reach" is judged by distance, not containment: a fast sweep may cut a corner of the
//! zone between two samples neither of which is inside. Rounding the times up
//! to whole milliseconds only lowers speeds (the trapezoid's speed at every path point is
//! monotone in its peak speed and acceleration).

use super::kinematics::{forward, tool_velocity_mm};
use super::{ArmLimits, IkError, JointAngles};
use serde::{Deserialize, Serialize};

/// Samples along the path for the speed cap and floor checks.
const PATH_SAMPLES: usize = 256;
/// Target fraction of the cap at the fastest sample (headroom for speed between samples).
const CAP_MARGIN: f32 = 0.95;
/// Longest move the time-based Profile Velocity can express, ms (range 0–32767).
pub const MAX_DURATION_MS: u32 = 32_767;
/// Profile Velocity unit in velocity-based mode, rad/s (0.229 rpm).
pub const PROFILE_VELOCITY_UNIT_RAD_S: f32 = 0.229 * core::f32::consts::TAU / 60.0;
/// Profile Acceleration unit in velocity-based mode, rad/s² (214.577 rev/min²).
pub const PROFILE_ACCELERATION_UNIT_RAD_S2: f32 = 214.577 * core::f32::consts::TAU / 3600.0;

/// The region near the operator where the tool speed is capped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OperatorZone {
    /// Box corner with the smallest x, y, z (mm, base frame).
    pub min_mm: [f32; 3],
    /// Box corner with the largest x, y, z (mm, base frame).
    pub max_mm: [f32; 3],
    /// Tool-point speed cap inside the box, mm/s.
    pub max_tool_speed_mm_s: f32,
}

impl Default for OperatorZone {
    /// The operator sits in front of the robot (+X): everything forward of x = 180 mm, the
    /// ISO 10218-1 reduced speed of 250 mm/s.
    fn default() -> Self {
        OperatorZone {
            min_mm: [180.0, -400.0, -100.0],
            max_mm: [1000.0, 400.0, 1000.0],
            max_tool_speed_mm_s: 250.0,
        }
    }
}

impl OperatorZone {
    /// Whether the point `[x, y, z]` (mm) is inside the zone.
    #[must_use]
    pub fn contains(&self, p: [f32; 3]) -> bool {
        (0..3).all(|k| p[k] >= self.min_mm[k] && p[k] <= self.max_mm[k])
    }

    /// Distance from the point `[x, y, z]` (mm) to the zone, mm: 0 inside.
    #[must_use]
    pub fn distance_mm(&self, p: [f32; 3]) -> f32 {
        let mut sum = 0.0;
        for ((lo, hi), x) in self.min_mm.iter().zip(&self.max_mm).zip(&p) {
            let out = (lo - x).max(x - hi).max(0.0);
            sum += out * out;
        }
        libm::sqrtf(sum)
    }
}

/// How the station has configured the joint servos' Drive Mode (robot.md §2), which decides
/// the meaning of Profile Velocity / Profile Acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum DriveProfile {
    /// Drive Mode bit 2 set (ROBOTIS `main`): values are the total and ramp times in ms; the
    /// servos then run exactly this trajectory.
    #[default]
    TimeBased,
    /// Drive Mode bit 2 clear: values in 0.229 rpm and 214.577 rev/min², rounded down (never
    /// faster than planned; the servos then finish each joint at its own time).
    VelocityBased,
}

/// Profile Velocity (112) and Profile Acceleration (108) values for servos 11–14.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ServoProfile {
    /// Profile Velocity per joint.
    pub velocity: [u32; 4],
    /// Profile Acceleration per joint.
    pub acceleration: [u32; 4],
}

/// Why a move cannot be planned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// A start or goal angle, or a limit, is NaN/infinite or a limit is not positive.
    #[error("start, goal or limits not finite/positive")]
    NotFinite,
    /// The goal is outside the joint limits.
    #[error("goal: {0}")]
    Goal(IkError),
    /// The move would take longer than the servo profile can express.
    #[error("move needs {duration_ms} ms, longest is {max_ms} ms")]
    TooSlow {
        /// Needed duration, ms.
        duration_ms: f32,
        /// [`MAX_DURATION_MS`].
        max_ms: u32,
    },
    /// The path dips below the floor (and below where it started).
    #[error("path reaches z = {z_mm} mm, floor is {min_z_mm} mm")]
    BelowFloor {
        /// Lowest sampled tool height, mm.
        z_mm: f32,
        /// [`ArmLimits::min_tool_z_mm`].
        min_z_mm: f32,
    },
}

/// A planned move; see the module doc.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    start: JointAngles,
    goal: JointAngles,
    duration_ms: u32,
    accel_ms: u32,
}

/// One of the plan's samples along the path, for the speed cap.
#[derive(Clone, Copy)]
struct PathSample {
    /// Tool point, mm.
    point: [f32; 3],
    /// Distance from the tool point to the operator zone, mm (0 inside).
    zone_distance: f32,
    /// Tool speed per unit path fraction, mm.
    path_speed: f32,
    /// Tool speed on the planned profile, mm/s.
    speed: f32,
}

/// An upper bound on the length of the tool's path between two neighbouring samples, mm: the
/// larger of the chord and the faster sample's speed over the step, with a quarter to spare
/// for the path's curvature and the speed's change between the samples.
fn arc_bound_mm(a: &PathSample, b: &PathSample) -> f32 {
    let mut chord2 = 0.0;
    for (pa, pb) in a.point.iter().zip(&b.point) {
        chord2 += (pb - pa) * (pb - pa);
    }
    let by_speed = a.path_speed.max(b.path_speed) / PATH_SAMPLES as f32;
    1.25 * libm::sqrtf(chord2).max(by_speed)
}

/// Normalised trapezoid: position and speed (per ms) at `t` ms, total `t_total`, ramp `ta`.
fn profile(t: f32, t_total: f32, ta: f32) -> (f32, f32) {
    let v = 1.0 / (t_total - ta);
    let a = v / ta;
    if t <= 0.0 {
        (0.0, 0.0)
    } else if t < ta {
        (0.5 * a * t * t, a * t)
    } else if t < t_total - ta {
        (0.5 * a * ta * ta + v * (t - ta), v)
    } else if t < t_total {
        let rest = t_total - t;
        (1.0 - 0.5 * a * rest * rest, a * rest)
    } else {
        (1.0, 0.0)
    }
}

/// Normalised trapezoid speed (per ms) at path fraction `s` (0..1).
fn speed_at_fraction(s: f32, t_total: f32, ta: f32) -> f32 {
    let v = 1.0 / (t_total - ta);
    let a = v / ta;
    let ramp_up = libm::sqrtf(2.0 * a * s.max(0.0));
    let ramp_down = libm::sqrtf(2.0 * a * (1.0 - s).max(0.0));
    v.min(ramp_up).min(ramp_down)
}

fn lerp(a: &JointAngles, b: &JointAngles, s: f32) -> JointAngles {
    if s >= 1.0 {
        return *b; // exactly the goal, not a + (b − a)
    }
    let mut q = *a;
    for (qi, (ai, bi)) in q.0.iter_mut().zip(a.0.iter().zip(b.0.iter())) {
        *qi = ai + (bi - ai) * s;
    }
    q
}

impl Trajectory {
    /// Plan the fastest synchronised move from `start` to `goal` within `limits` and the
    /// `zone`'s speed cap. The goal must be inside the joint limits (the start need not be: a
    /// move may recover from a pushed arm); the path may not descend below the floor.
    pub fn plan(
        start: &JointAngles,
        goal: &JointAngles,
        limits: &ArmLimits,
        zone: &OperatorZone,
    ) -> Result<Trajectory, TrajectoryError> {
        limits.check(goal).map_err(TrajectoryError::Goal)?;
        let finite_pos = |v: &[f32; 4]| v.iter().all(|x| x.is_finite() && *x > 0.0);
        let inputs_ok = start.0.iter().all(|x| x.is_finite())
            && finite_pos(&limits.max_velocity_rad_s)
            && finite_pos(&limits.max_acceleration_rad_s2)
            && zone.max_tool_speed_mm_s.is_finite()
            && zone.max_tool_speed_mm_s > 0.0;
        if !inputs_ok {
            return Err(TrajectoryError::NotFinite);
        }
        // Normalised limits (path fraction per second): the slowest joint decides.
        let mut v_max = f32::INFINITY;
        let mut a_max = f32::INFINITY;
        for i in 0..4 {
            let d = libm::fabsf(goal.0[i] - start.0[i]);
            if d > 0.0 {
                v_max = v_max.min(limits.max_velocity_rad_s[i] / d);
                a_max = a_max.min(limits.max_acceleration_rad_s2[i] / d);
            }
        }
        // Seconds.
        let (mut t_total, mut ta) = if !v_max.is_finite() {
            (0.0, 0.0) // no displacement
        } else if v_max * v_max / a_max >= 1.0 {
            let ta = libm::sqrtf(1.0 / a_max);
            (2.0 * ta, ta)
        } else {
            let ta = v_max / a_max;
            (1.0 / v_max + ta, ta)
        };
        t_total *= 1000.0;
        ta *= 1000.0;
        let mut traj = Trajectory {
            start: *start,
            goal: *goal,
            duration_ms: 0,
            accel_ms: 0,
        };
        if t_total > 0.0 {
            // Cap: the fastest sample whose stretch of path could reach the zone sets the stretch
            // factor.
            let mut worst = 0.0f32;
            let mut prev: Option<PathSample> = None;
            let mut lowest = f32::INFINITY;
            let z_start = forward(start).z_mm;
            let d = traj.delta();
            for k in 0..=PATH_SAMPLES {
                let s = k as f32 / PATH_SAMPLES as f32;
                let q = lerp(start, goal, s);
                let p = forward(&q);
                lowest = lowest.min(p.z_mm);
                let dp = tool_velocity_mm(&q, &d); // mm per unit s
                let path_speed = libm::sqrtf(dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2]);
                let point = [p.x_mm, p.y_mm, p.z_mm];
                let here = PathSample {
                    point,
                    zone_distance: zone.distance_mm(point),
                    path_speed,
                    speed: path_speed * speed_at_fraction(s, t_total, ta) * 1000.0, // mm/s
                };
                // The path between two samples can cross a corner of the zone with neither
                // sample inside, so both samples count whenever the arc between them could
                // reach the zone: the two distances to it together are no more than the arc.
                if let Some(before) = prev {
                    if before.zone_distance + here.zone_distance <= arc_bound_mm(&before, &here) {
                        worst = worst.max(before.speed).max(here.speed);
                    }
                }
                prev = Some(here);
            }
            if lowest < limits.min_tool_z_mm && lowest < z_start - 0.5 {
                return Err(TrajectoryError::BelowFloor {
                    z_mm: lowest,
                    min_z_mm: limits.min_tool_z_mm,
                });
            }
            let ratio = worst / (zone.max_tool_speed_mm_s * CAP_MARGIN);
            if ratio > 1.0 {
                t_total *= ratio;
                ta *= ratio;
            }
        }
        // Whole ms, rounded so that neither peak speed nor acceleration grows; at least 2 ms so
        // that Profile Velocity is never 0 (= "no limit" on the servo).
        let ta_ms = libm::ceilf(ta).max(1.0);
        let t_ms = libm::ceilf(t_total + (ta_ms - ta)).max(2.0 * ta_ms);
        if t_ms > MAX_DURATION_MS as f32 {
            return Err(TrajectoryError::TooSlow {
                duration_ms: t_ms,
                max_ms: MAX_DURATION_MS,
            });
        }
        // Both are whole numbers in 1..=32767 here.
        traj.duration_ms = t_ms as u32;
        traj.accel_ms = ta_ms as u32;
        Ok(traj)
    }

    /// Where the move starts.
    #[must_use]
    pub fn start(&self) -> &JointAngles {
        &self.start
    }

    /// Where the move ends.
    #[must_use]
    pub fn goal(&self) -> &JointAngles {
        &self.goal
    }

    /// Total time, ms (≥ 2).
    #[must_use]
    pub fn duration_ms(&self) -> u64 {
        u64::from(self.duration_ms)
    }

    /// Ramp time (acceleration = deceleration), ms.
    #[must_use]
    pub fn accel_ms(&self) -> u64 {
        u64::from(self.accel_ms)
    }

    fn delta(&self) -> [f32; 4] {
        let mut d = [0.0; 4];
        for (di, (g, s)) in d
            .iter_mut()
            .zip(self.goal.0.iter().zip(self.start.0.iter()))
        {
            *di = g - s;
        }
        d
    }

    fn times(&self) -> (f32, f32) {
        (self.duration_ms as f32, self.accel_ms as f32)
    }

    /// Joint angles `t_ms` after the start (clamped to the start before 0 and the goal after
    /// [`Trajectory::duration_ms`]).
    #[must_use]
    pub fn sample(&self, t_ms: f32) -> JointAngles {
        let (t_total, ta) = self.times();
        let (s, _) = profile(t_ms, t_total, ta);
        lerp(&self.start, &self.goal, s)
    }

    /// Joint speeds at `t_ms`, rad/s.
    #[must_use]
    pub fn velocity(&self, t_ms: f32) -> [f32; 4] {
        let (t_total, ta) = self.times();
        let (_, sd) = profile(t_ms, t_total, ta);
        self.delta().map(|d| d * sd * 1000.0)
    }

    /// Tool-point speed at `t_ms`, mm/s.
    #[must_use]
    pub fn tool_speed_mm_s(&self, t_ms: f32) -> f32 {
        let v = tool_velocity_mm(&self.sample(t_ms), &self.velocity(t_ms));
        libm::sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    }

    /// The Profile Velocity / Profile Acceleration values that make servos 11–14 run this move.
    #[must_use]
    pub fn servo_profile(&self, mode: DriveProfile) -> ServoProfile {
        match mode {
            DriveProfile::TimeBased => ServoProfile {
                velocity: [self.duration_ms; 4],
                acceleration: [self.accel_ms; 4],
            },
            DriveProfile::VelocityBased => {
                let (t_total, ta) = self.times();
                let v = 1000.0 / (t_total - ta); // path fraction per s
                let a = v / (ta / 1000.0);
                let d = self.delta();
                // Round down (never faster than planned), at least 1 (0 = unlimited).
                let units = |x: f32, unit: f32| -> u32 {
                    libm::floorf(x / unit).clamp(1.0, MAX_DURATION_MS as f32) as u32
                };
                ServoProfile {
                    velocity: d.map(|di| units(libm::fabsf(di) * v, PROFILE_VELOCITY_UNIT_RAD_S)),
                    acceleration: d
                        .map(|di| units(libm::fabsf(di) * a, PROFILE_ACCELERATION_UNIT_RAD_S2)),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::test_support::joints_in_limits;
    use crate::arm::{inverse, ToolPose};
    use proptest::prelude::*;

    fn max_in_zone_speed(t: &Trajectory, zone: &OperatorZone) -> f32 {
        let mut worst = 0.0f32;
        let steps = t.duration_ms() * 4;
        for k in 0..=steps {
            let tm = k as f32 / 4.0;
            let p = forward(&t.sample(tm));
            if zone.contains([p.x_mm, p.y_mm, p.z_mm]) {
                worst = worst.max(t.tool_speed_mm_s(tm));
            }
        }
        worst
    }

    fn check_limits(t: &Trajectory, l: &ArmLimits) {
        let d = t.duration_ms() as f32;
        let mut prev = t.velocity(0.0);
        for k in 0..=(t.duration_ms() * 2) {
            let tm = k as f32 / 2.0;
            let v = t.velocity(tm);
            for i in 0..4 {
                assert!(v[i].abs() <= l.max_velocity_rad_s[i] * 1.0001, "v{i} {v:?}");
                let acc = (v[i] - prev[i]).abs() / 0.0005;
                assert!(acc <= l.max_acceleration_rad_s2[i] * 1.01, "a{i} {acc}");
            }
            prev = v;
        }
        assert_eq!(t.sample(-5.0), *t.start());
        assert_eq!(t.sample(d + 1.0), *t.goal());
    }

    /// The servos' own maximum (robot.md §3.1, 4.8 rad/s), so the cap is what binds.
    fn fast_limits() -> ArmLimits {
        ArmLimits {
            max_velocity_rad_s: [4.8; 4],
            max_acceleration_rad_s2: [10.0; 4],
            ..ArmLimits::default()
        }
    }

    #[test]
    fn presentation_move_is_capped_near_the_operator() {
        let l = fast_limits();
        let zone = OperatorZone::default();
        let home = JointAngles([0.0, -1.0, 0.7, 0.3]);
        let present = inverse(
            &ToolPose {
                x_mm: 300.0,
                y_mm: 0.0,
                z_mm: 150.0,
                pitch_deg: 0.0,
            },
            &l,
        )
        .unwrap();
        let uncapped = Trajectory::plan(
            &home,
            &present,
            &l,
            &OperatorZone {
                max_tool_speed_mm_s: 1e9,
                ..zone.clone()
            },
        )
        .unwrap();
        let capped = Trajectory::plan(&home, &present, &l, &zone).unwrap();
        // The cap is active here (the free move is faster than 250 mm/s in the zone) …
        assert!(max_in_zone_speed(&uncapped, &zone) > 250.0);
        assert!(capped.duration_ms() > uncapped.duration_ms());
        // … and respected at 0.25 ms resolution.
        let worst = max_in_zone_speed(&capped, &zone);
        assert!(worst <= 250.0, "{worst}");
        assert!(worst > 200.0, "cap too conservative: {worst}");
        check_limits(&capped, &l);
    }

    #[test]
    fn profiles_in_servo_units() {
        let l = ArmLimits::default();
        let t = Trajectory::plan(
            &JointAngles([0.0; 4]),
            &JointAngles([1.5, 0.0, 0.0, 0.0]),
            &l,
            &OperatorZone {
                max_tool_speed_mm_s: 1e9,
                ..OperatorZone::default()
            },
        )
        .unwrap();
        // 1.5 rad at 1.5 rad/s, 3 rad/s²: ramp 0.5 s, total 1.5 s.
        assert_eq!(t.accel_ms(), 500);
        assert_eq!(t.duration_ms(), 1500);
        let tb = t.servo_profile(DriveProfile::TimeBased);
        assert_eq!(tb.velocity, [1500; 4]);
        assert_eq!(tb.acceleration, [500; 4]);
        let vb = t.servo_profile(DriveProfile::VelocityBased);
        // 1.5 rad/s / 0.023981 = 62.5 → 62; 3 rad/s² / 0.37451 = 8.01 → 8; idle joints get 1.
        assert_eq!(vb.velocity, [62, 1, 1, 1]);
        assert_eq!(vb.acceleration, [8, 1, 1, 1]);
        check_limits(&t, &l);
    }

    #[test]
    fn zero_move_and_bad_input() {
        let l = ArmLimits::default();
        let z = OperatorZone::default();
        let q = JointAngles([0.1, 0.2, 0.3, 0.4]);
        let t = Trajectory::plan(&q, &q, &l, &z).unwrap();
        assert_eq!(t.duration_ms(), 2);
        assert_eq!(t.servo_profile(DriveProfile::TimeBased).velocity, [2; 4]);
        assert!(matches!(
            Trajectory::plan(&q, &JointAngles([0.0, 0.0, 3.0, 0.0]), &l, &z),
            Err(TrajectoryError::Goal(IkError::JointOutOfLimits {
                joint: 3,
                ..
            }))
        ));
        assert_eq!(
            Trajectory::plan(&JointAngles([f32::NAN; 4]), &q, &l, &z),
            Err(TrajectoryError::NotFinite)
        );
        let slow = ArmLimits {
            max_velocity_rad_s: [1e-4; 4],
            ..l.clone()
        };
        assert!(matches!(
            Trajectory::plan(&JointAngles([0.0; 4]), &q, &slow, &z),
            Err(TrajectoryError::TooSlow { .. })
        ));
    }

    #[test]
    fn floor_is_enforced_along_the_path() {
        let l = ArmLimits {
            min_tool_z_mm: 150.0,
            ..ArmLimits::default()
        };
        // From straight up-forward to a pose that is high at both ends is fine …
        let a = JointAngles([0.0, 0.0, 0.0, 0.0]); // z 204.5
        let b = JointAngles([0.0, 0.0, 0.0, 0.2]);
        assert!(Trajectory::plan(&a, &b, &l, &OperatorZone::default()).is_ok());
        // … a goal that points the tool down to z ≈ 78 is not.
        let c = JointAngles([0.0, 0.0, 0.0, 1.0]);
        assert!(matches!(
            Trajectory::plan(&a, &c, &l, &OperatorZone::default()),
            Err(TrajectoryError::BelowFloor { .. })
        ));
    }

    /// Found by `random_moves_respect_limits_and_cap` in CI: a fast sweep that cuts the
    /// zone's lower front edge (x = 180, z = −100) for under 1 ms, between two path samples
    /// neither of which is inside. It was planned at 933 mm/s there.
    #[test]
    fn a_path_cutting_a_corner_of_the_zone_between_samples_is_capped() {
        let l = ArmLimits {
            min_tool_z_mm: -1e9,
            ..fast_limits()
        };
        let zone = OperatorZone::default();
        let a = JointAngles([-1.877_531_8, 0.495_222_27, 0.442_181_32, 0.993_009_6]);
        let b = JointAngles([1.085_470_4, 1.397_085_2, -0.230_965_85, -0.080_437_265]);
        let t = Trajectory::plan(&a, &b, &l, &zone).unwrap();
        let worst = max_in_zone_speed(&t, &zone);
        assert!(worst > 0.0, "the path must still touch the zone");
        assert!(worst <= zone.max_tool_speed_mm_s, "{worst}");
    }

    #[test]
    fn distance_to_the_zone_is_zero_inside_and_euclidean_outside() {
        let zone = OperatorZone::default();
        assert_eq!(zone.distance_mm([300.0, 0.0, 100.0]), 0.0);
        assert_eq!(zone.distance_mm([170.0, 0.0, 100.0]), 10.0);
        let corner = zone.distance_mm([177.0, 0.0, -104.0]);
        assert!((corner - 5.0).abs() < 1e-4, "{corner}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Any in-limits move: joint speed/acceleration limits hold, and the tool speed in the
        /// zone stays at or under the cap when sampled every 0.25 ms.
        #[test]
        fn random_moves_respect_limits_and_cap(a in joints_in_limits(), b in joints_in_limits()) {
            let l = ArmLimits { min_tool_z_mm: -1e9, ..fast_limits() };
            let zone = OperatorZone::default();
            let t = Trajectory::plan(&a, &b, &l, &zone).unwrap();
            check_limits(&t, &l);
            let worst = max_in_zone_speed(&t, &zone);
            prop_assert!(worst <= zone.max_tool_speed_mm_s, "{}", worst);
        }
    }
}
