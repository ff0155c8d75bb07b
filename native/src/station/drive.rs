//! The planner driving the arm: [`PlannerDriver`] hands the planner its inputs, sends each
//! arm command it outputs and keeps its deadline and the servo status poll. The run loop
//! and the set-up's arm sequence ([`crate::setup::arm`]) both drive the planner through it,
//! so every command leaves the same way and every fault is handled the same way.

use crate::bus::serial::Port;
use crate::station::{DriverArm, LinkError};
use hrc_core::planner::{ArmCommand, Input, Output, Planner, PlannerEvent, NO_DEADLINE};
use hrc_core::time::Millis;
use std::io::Write;

/// The planner and the arm it drives, with the planner's next deadline and the next servo
/// status poll.
pub struct PlannerDriver<P: Port> {
    planner: Planner,
    arm: DriverArm<P>,
    /// When the planner next wants [`Input::Timeout`].
    deadline: Millis,
    /// When the servos' status is next read.
    next_status: Millis,
    status_period_ms: u64,
}

impl<P: Port> PlannerDriver<P> {
    /// Drives `arm` with `planner`, reading the servos' status every `status_period_ms`
    /// (at least 1), the first time at once.
    pub fn new(planner: Planner, arm: DriverArm<P>, status_period_ms: u64) -> PlannerDriver<P> {
        PlannerDriver {
            planner,
            arm,
            deadline: NO_DEADLINE,
            next_status: Millis(0),
            status_period_ms: status_period_ms.max(1),
        }
    }

    /// The planner.
    #[must_use]
    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// The arm.
    pub fn arm_mut(&mut self) -> &mut DriverArm<P> {
        &mut self.arm
    }

    /// The arm, to read.
    #[must_use]
    pub fn arm(&self) -> &DriverArm<P> {
        &self.arm
    }

    /// Hands the planner an input; its outputs are read with [`PlannerDriver::next_event`].
    pub fn handle(&mut self, input: Input) {
        self.planner.handle_input(input);
    }

    /// The planner's next event: every arm command output before it is sent first (at
    /// `now`), outputs this shell does not know are shown on `out`, and `None` once the
    /// planner asks for its next timeout (kept as the deadline). Inputs handed in while
    /// events are read are answered by the events that follow.
    pub fn next_event(&mut self, now: Millis, out: &mut dyn Write) -> Option<PlannerEvent> {
        loop {
            match self.planner.poll_output() {
                Output::Timeout(t) => {
                    self.deadline = t;
                    return None;
                }
                Output::Command(cmd) => {
                    send_command(&mut self.planner, &mut self.arm, &cmd, now, out);
                }
                Output::Event(ev) => return Some(ev),
                // Outputs added to the core later are shown, not guessed at.
                other => {
                    let _ = writeln!(out, "(unhandled planner output {other:?})");
                }
            }
        }
    }

    /// Whether the planner's deadline has come.
    #[must_use]
    pub fn timeout_due(&self, now: Millis) -> bool {
        now >= self.deadline
    }

    /// The servos' status as the planner's input when the poll is due,
    /// scheduling the next poll.
    pub fn status_due(&mut self, now: Millis, out: &mut dyn Write) -> Option<Input> {
        if now < self.next_status {
            return None;
        }
        self.next_status = now.plus(self.status_period_ms);
        Some(status_input(&mut self.arm, now, out))
    }

    /// When the driver next has something to do: the deadline or the status poll.
    #[must_use]
    pub fn wake(&self) -> Millis {
        self.deadline.min(self.next_status)
    }

    /// The arm, given back.
    pub fn into_arm(self) -> DriverArm<P> {
        self.arm
    }
}

/// Sends one planner command to the arm; a lost bus or a command the shell refuses goes back
/// to the planner ([`Input::BusLost`], [`Input::EStop`]), which then stops the arm.
fn send_command<P: Port>(
    planner: &mut Planner,
    arm: &mut DriverArm<P>,
    cmd: &ArmCommand,
    now: Millis,
    out: &mut dyn Write,
) {
    match arm.execute(cmd) {
        Ok(()) => {}
        Err(LinkError::Lost(e)) => {
            let _ = writeln!(out, "servo bus: {e}");
            planner.handle_input(Input::BusLost { now });
        }
        Err(why) => {
            let _ = writeln!(out, "refused: {why}; stopping the arm");
            planner.handle_input(Input::EStop { now });
        }
    }
}

/// Reads the servos' status as the planner's input: [`Input::ServoStatus`] (with the
/// hardware error of a servo that raised an alert), or [`Input::BusLost`].
fn status_input<P: Port>(arm: &mut DriverArm<P>, now: Millis, out: &mut dyn Write) -> Input {
    match arm.status() {
        Ok(status) => Input::ServoStatus { now, status },
        Err(LinkError::Lost(e)) => {
            let _ = writeln!(out, "servo bus: {e}");
            Input::BusLost { now }
        }
        // An alert: the planner sees it in the status.
        Err(_) => Input::ServoStatus {
            now,
            status: arm.last_status(),
        },
    }
}
