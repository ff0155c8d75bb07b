//! What the planner asks of the shell: arm commands, events for the operator display and the
//! durable log, and the next deadline. Plain data (serde), one trace format with the inputs.

use super::layout::Target;
use crate::arm::{JointAngles, ToolPose, TrajectoryError};
use crate::pose::Pose;
use crate::protocol;
use crate::time::Millis;
use serde::{Deserialize, Serialize};

/// "No deadline": what [`Output::Timeout`] carries when no timer is armed.
pub const NO_DEADLINE: Millis = Millis(u64::MAX);

/// A high-level arm command. Joint goals are inside the configured joint limits by
/// construction (checked again when the move is planned).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ArmCommand {
    /// Torque Enable = 1 on servos 11–15.
    TorqueOn,
    /// Torque Enable = 0 on servos 11–15 (only sent when the arm is parked at rest).
    TorqueOff,
    /// Write Profile Velocity / Profile Acceleration (in the units of the configured
    /// [`crate::arm::DriveProfile`]), then Goal Position of servos 11–14.
    MoveJoints {
        /// Goal joint angles (`goal.to_ticks()` gives Goal Position).
        goal: JointAngles,
        /// Profile Velocity (112) of servos 11–14.
        profile_velocity: [u32; 4],
        /// Profile Acceleration (108) of servos 11–14.
        profile_acceleration: [u32; 4],
        /// Planned duration of the move, ms.
        duration_ms: u64,
    },
    /// Goal Position of the gripper servo 15.
    Gripper {
        /// Opening, mm.
        opening_mm: f32,
        /// The same as Goal Position ticks ([`crate::arm::gripper_mm_to_ticks`]).
        ticks: i32,
    },
    /// Stop where the arm is: Goal Position = Present Position on servos 11–15, torque kept
    /// (so an arm holding an object does not drop under gravity).
    HoldPosition,
}

/// Why the planner stopped the arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Fault {
    /// [`super::Input::EStop`].
    EStop,
    /// [`super::Input::BusLost`].
    BusLost,
    /// A servo reported a hardware error or the Alert bit.
    ServoAlert {
        /// Hardware Error Status of servos 11–15.
        hardware_error: [u8; 5],
        /// Alert bit seen.
        alert: bool,
    },
    /// No servo status within the watchdog time.
    StatusTimeout,
    /// The arm did not arrive at `target` in time.
    MotionTimeout {
        /// Where it was going.
        target: Target,
    },
    /// A move to `target` could not be planned.
    Plan {
        /// Where it was going.
        target: Target,
        /// Why.
        error: TrajectoryError,
    },
    /// The shell did not confirm the result of `cycle` was logged.
    LogNotConfirmed {
        /// The cycle.
        cycle: u32,
    },
}

/// How a cycle ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Outcome {
    /// A confirmed result, placed in its tray.
    Filed {
        /// Rank.
        rank: Pose,
        /// Material.
        material: Pose,
    },
    /// No answer: placed in the unresolved tray.
    Unresolved,
}

/// Something the shell shows or logs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum PlannerEvent {
    /// Cycle `cycle` began (1, 2, …).
    CycleStarted {
        /// The cycle number.
        cycle: u32,
    },
    /// A move to `target` was commanded.
    Moving {
        /// The cycle.
        cycle: u32,
        /// Where to.
        target: Target,
        /// Planned duration, ms.
        duration_ms: u64,
    },
    /// An event of the two-pose protocol; show [`protocol::prompt_text`] of it.
    Protocol {
        /// The cycle.
        cycle: u32,
        /// The event.
        event: protocol::Event,
    },
    /// The operator confirmed a result: write it to the durable log, fsync, then send
    /// [`super::Input::ResultLogged`]. Emitted exactly once per confirmed result.
    ResultConfirmed {
        /// The cycle.
        cycle: u32,
        /// Accepted rank.
        rank: Pose,
        /// Accepted material.
        material: Pose,
        /// Where the object will be placed.
        place: ToolPose,
    },
    /// No answer: the object goes to the unresolved tray (nothing is filed).
    Unresolved {
        /// The cycle.
        cycle: u32,
        /// Where the object will be placed.
        place: ToolPose,
    },
    /// The arm arrived at the target of an [`super::Input::MoveTo`] and is still: no joint
    /// moving, every joint within [`super::PlannerConfig::arrive_tolerance_rad`].
    Arrived {
        /// Where it is.
        target: Target,
    },
    /// The cycle finished and the arm is back home, ready.
    CycleDone {
        /// The cycle.
        cycle: u32,
        /// How it ended.
        outcome: Outcome,
    },
    /// The arm was stopped by a fault; nothing unconfirmed was filed. Needs `Reset`.
    Fault {
        /// The cycle (0 before the first).
        cycle: u32,
        /// Why.
        fault: Fault,
    },
    /// [`super::Input::Stop`] was handled.
    Stopped,
    /// [`super::Input::Reset`] was handled: idle.
    Reset,
}

/// What [`super::Planner::poll_output`] returns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Output {
    /// Send this to the arm.
    Command(ArmCommand),
    /// Show or log this.
    Event(PlannerEvent),
    /// Nothing more now: call `handle_input(Input::Timeout { now })` at this time (or feed
    /// another input earlier). [`NO_DEADLINE`] when no timer is armed.
    Timeout(Millis),
}
