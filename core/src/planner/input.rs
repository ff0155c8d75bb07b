//! What the shell feeds the planner: time-stamped inputs, plain data (serde) so a trace of
//! inputs replays a run exactly.

use super::layout::Target;
use crate::protocol::Reading;
use crate::time::Millis;
use serde::{Deserialize, Serialize};

/// One read of the arm's servos (IDs 11–15), as the shell decoded it from the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ArmStatus {
    /// Present Position (132) of servos 11–14, ticks.
    pub present_ticks: [i32; 4],
    /// Present Position of the gripper servo 15, ticks.
    pub gripper_ticks: i32,
    /// Moving (122) of any of servos 11–14.
    pub moving: bool,
    /// Hardware Error Status (70) of servos 11–15 (0 = none).
    pub hardware_error: [u8; 5],
    /// The Alert bit (0x80) was set in a status packet of any servo.
    pub alert: bool,
}

impl ArmStatus {
    /// Whether any servo reports a hardware problem.
    #[must_use]
    pub fn has_alert(&self) -> bool {
        self.alert || self.hardware_error.iter().any(|e| *e != 0)
    }
}

/// An input to [`crate::planner::Planner::handle_input`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Input {
    /// Begin a cycle (from idle this first enables torque and homes the arm). Ignored unless
    /// the planner is idle or ready.
    Start {
        /// Host time.
        now: Millis,
    },
    /// One recogniser reading of the operator camera.
    Reading {
        /// Host time of the frame.
        now: Millis,
        /// What was seen.
        reading: Reading,
        /// Recogniser confidence, 0 … 1.
        confidence: f32,
    },
    /// A fresh servo status.
    ServoStatus {
        /// Host time of the read.
        now: Millis,
        /// The status.
        status: ArmStatus,
    },
    /// The shell has written and fsynced `ResultConfirmed` of `cycle` to the durable log.
    ResultLogged {
        /// Host time.
        now: Millis,
        /// The cycle of the logged result.
        cycle: u32,
    },
    /// The servo bus stopped answering.
    BusLost {
        /// Host time.
        now: Millis,
    },
    /// The emergency stop was pressed.
    EStop {
        /// Host time.
        now: Millis,
    },
    /// A deadline from [`crate::planner::Output::Timeout`] has passed.
    Timeout {
        /// Host time.
        now: Millis,
    },
    /// Leave a fault or stop: back to idle (torque state unchanged; `Start` re-homes).
    Reset {
        /// Host time.
        now: Millis,
    },
    /// Shut down: stop where the arm is (torque off only if it is parked at rest).
    Stop {
        /// Host time.
        now: Millis,
    },
    /// Outside an inspection cycle, move to the layout's `target` and hold there (a set-up
    /// move: the empty-scene reference is taken at [`Target::Present`]). Accepted when idle
    /// (torque on, gripper open and the move home first, as for `Start`), ready, or holding
    /// after an earlier `MoveTo`; ignored otherwise. The goal is the layout's validated joint
    /// solution, planned and checked against the joint limits like every move of a cycle.
    /// [`crate::planner::PlannerEvent::Arrived`] says when the arm is there and still; at
    /// [`Target::Home`] the planner is then ready, elsewhere it holds there (status watchdog
    /// armed) until the next `MoveTo`, `Stop` or a fault.
    MoveTo {
        /// Host time.
        now: Millis,
        /// Where to.
        target: Target,
    },
}

impl Input {
    /// The host time the input carries.
    #[must_use]
    pub fn now(&self) -> Millis {
        match self {
            Input::Start { now }
            | Input::Reading { now, .. }
            | Input::ServoStatus { now, .. }
            | Input::ResultLogged { now, .. }
            | Input::BusLost { now }
            | Input::EStop { now }
            | Input::Timeout { now }
            | Input::Reset { now }
            | Input::Stop { now }
            | Input::MoveTo { now, .. } => *now,
        }
    }
}
