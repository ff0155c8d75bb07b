//! The one arm-moving sequence of the set-up commands (`background --move-arm`,
//! `calibrate --move-arm`): [`ArmMover`] takes the arm to the layout's present pose through
//! the planner's [`Input::MoveTo`] and the run's [`DriverArm`], so every goal is the layout's
//! checked joint solution; [`at_present`] runs the work there once the arm is still, with the
//! servos watched between frames, then parks the arm home with its torque off. A servo alert,
//! a lost bus, a move that does not arrive or Ctrl-C stop the arm where it is and nothing is
//! written.

use crate::bus::serial::Port;
use crate::config::StationConfig;
use crate::error::{place, BackgroundError};
use crate::station::{Clock, DriverArm, FrameRef, FrameSource, PlannerDriver, StationError};
use hrc_core::planner::{Fault, Input, Mode, Planner, PlannerEvent, Target};
use hrc_core::time::Millis;
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

/// The arm moved for the set-up: [`Input::MoveTo`] through the run loop's planner driver
/// ([`PlannerDriver`]), so every goal is the layout's checked joint solution and every fault
/// is handled as in the run loop: the planner holds the arm where it is (torque on) and
/// nothing more moves.
pub struct ArmMover<'a, P: Port> {
    driver: PlannerDriver<P>,
    stop: Option<&'a AtomicBool>,
    /// Where the arm is going or holding.
    target: Target,
    arrived: bool,
    fault: Option<Fault>,
    interrupted: bool,
}

impl<'a, P: Port> ArmMover<'a, P> {
    /// A planner for the config's layout and limits, driving `arm` (connected, torque as it
    /// was); `stop` is the Ctrl-C flag.
    ///
    /// # Errors
    /// [`StationError::Layout`] when the layout does not fit the joint limits (its present
    /// pose out of reach, …): refused before anything is sent to the arm.
    pub fn new(
        cfg: &StationConfig,
        arm: DriverArm<P>,
        stop: Option<&'a AtomicBool>,
    ) -> Result<ArmMover<'a, P>, StationError> {
        let planner = Planner::new(cfg.planner_config(), cfg.layout.clone())?;
        Ok(ArmMover {
            driver: PlannerDriver::new(planner, arm, cfg.timings.servo_poll_ms),
            stop,
            target: Target::Home,
            arrived: false,
            fault: None,
            interrupted: false,
        })
    }

    /// The arm (the simulation and tests look at its bus).
    pub fn arm_mut(&mut self) -> &mut DriverArm<P> {
        self.driver.arm_mut()
    }

    /// The planner.
    #[must_use]
    pub fn planner(&self) -> &Planner {
        self.driver.planner()
    }

    /// Whether a fault or Ctrl-C stopped the arm.
    #[must_use]
    pub fn halted(&self) -> bool {
        self.interrupted || self.fault.is_some()
    }

    /// Feeds one input and acts on every output, as the run loop does.
    fn feed(&mut self, input: Input, out: &mut dyn Write) {
        let now = input.now();
        self.driver.handle(input);
        while let Some(ev) = self.driver.next_event(now, out) {
            match ev {
                PlannerEvent::Arrived { target } => {
                    self.arrived |= target == self.target;
                }
                PlannerEvent::Fault { fault, .. } => {
                    let _ = writeln!(out, "FAULT: {fault:?}; the arm holds its position");
                    self.fault = Some(fault);
                }
                _ => {}
            }
        }
    }

    /// What the run loop does between frames: Ctrl-C, the planner's deadline, the status
    /// poll; then whether the arm was stopped.
    fn service(&mut self, now: Millis, out: &mut dyn Write) -> Result<(), BackgroundError> {
        if !self.halted() {
            if self.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                self.interrupted = true;
                let _ = writeln!(out, "Ctrl-C: stopping the arm");
                self.feed(Input::Stop { now }, out);
            } else {
                if self.driver.timeout_due(now) {
                    self.feed(Input::Timeout { now }, out);
                }
                if !self.halted() {
                    if let Some(input) = self.driver.status_due(now, out) {
                        self.feed(input, out);
                    }
                }
            }
        }
        self.failure()
    }

    fn failure(&self) -> Result<(), BackgroundError> {
        let target = self.target;
        if self.interrupted {
            return Err(BackgroundError::Interrupted { target });
        }
        match &self.fault {
            Some(fault) => Err(BackgroundError::Arm {
                target,
                fault: fault.clone(),
            }),
            None => Ok(()),
        }
    }

    /// Moves the arm to `target` and returns once it has arrived and is still (no joint
    /// moving, each within the planner's arrive tolerance); it then holds there, watched by
    /// [`ArmMover::watch`], until the next move.
    ///
    /// # Errors
    /// [`BackgroundError::Arm`] (a servo alert, a lost bus, not arrived in time, …) or
    /// [`BackgroundError::Interrupted`], with the arm stopped where it was;
    /// [`BackgroundError::NotTaken`] after either.
    pub fn move_to<C: Clock>(
        &mut self,
        target: Target,
        clock: &mut C,
        out: &mut dyn Write,
    ) -> Result<(), BackgroundError> {
        self.failure()?;
        self.target = target;
        self.arrived = false;
        self.feed(
            Input::MoveTo {
                now: clock.now(),
                target,
            },
            out,
        );
        self.failure()?;
        let mode = self.driver.planner().mode();
        if mode != Mode::Running && !self.arrived {
            return Err(BackgroundError::NotTaken { target, mode });
        }
        // Bounded: while it runs the planner always has a deadline (watchdog, motion timer).
        while !self.arrived {
            self.service(clock.now(), out)?;
            if !self.arrived {
                clock.sleep_until(self.driver.wake());
            }
        }
        Ok(())
    }

    /// `source` with the arm watched between frames (the status poll, the planner's
    /// deadlines, Ctrl-C): a fault ends the reading with its error.
    pub fn watch<'s, F: FrameSource>(
        &'s mut self,
        source: &'s mut F,
        out: &'s mut dyn Write,
    ) -> Watched<'s, 'a, F, P> {
        Watched {
            mover: self,
            source,
            out,
        }
    }

    /// Home, then parked as `run` leaves the arm: [`Input::Stop`] at home turns the torque
    /// off.
    ///
    /// # Errors
    /// As [`ArmMover::move_to`].
    pub fn park<C: Clock>(
        &mut self,
        clock: &mut C,
        out: &mut dyn Write,
    ) -> Result<(), BackgroundError> {
        self.move_to(Target::Home, clock, out)?;
        self.feed(Input::Stop { now: clock.now() }, out);
        Ok(())
    }
}

/// A frame source read while [`ArmMover`] watches the arm ([`ArmMover::watch`]).
pub struct Watched<'s, 'a, F, P: Port> {
    mover: &'s mut ArmMover<'a, P>,
    source: &'s mut F,
    out: &'s mut dyn Write,
}

impl<F: FrameSource, P: Port> FrameSource for Watched<'_, '_, F, P> {
    fn next_frame(
        &mut self,
        now: Millis,
        want: bool,
    ) -> Result<Option<FrameRef<'_>>, StationError> {
        self.mover.service(now, self.out)?;
        self.source.next_frame(now, want)
    }

    fn frame_interval_ms(&self) -> u64 {
        self.source.frame_interval_ms()
    }
}

/// The sequence `--move-arm` runs, for `background` and `calibrate` alike, on any bus and
/// clock: the arm to the layout's present pose; `work` once it is there and still (it reads
/// its frames through [`ArmMover::watch`], so a fault or Ctrl-C ends it); unless the arm was
/// stopped, home and its torque off as `run` leaves it; then `keep` (print and write) what
/// `work` took. `what` names it in the messages ("no {what} was taken"). `work` starts on
/// the line "arm: at its present pose and still. ", which it ends.
///
/// What `work` refuses (no frames, a time-out) sends the arm home all the same and keeps
/// nothing; an arm that did not arrive or stopped keeps nothing and stays where it stopped;
/// a fault on the way home keeps what was taken at the present pose, then gives the fault.
///
/// # Errors
/// [`BackgroundError::Arm`] and [`BackgroundError::Interrupted`] (the arm stopped where it
/// was), what `work` or `keep` gives.
pub fn at_present<'a, P: Port, C: Clock, T>(
    mover: &mut ArmMover<'a, P>,
    clock: &mut C,
    what: &str,
    out: &mut dyn Write,
    work: impl FnOnce(&mut ArmMover<'a, P>, &mut C, &mut dyn Write) -> Result<T, StationError>,
    keep: impl FnOnce(&T, &mut dyn Write) -> Result<(), StationError>,
) -> Result<T, StationError> {
    let _ = writeln!(out, "arm: moving to {} …", place(Target::Present));
    if let Err(e) = mover.move_to(Target::Present, clock, out) {
        let _ = writeln!(out, "no {what} was taken");
        return Err(e.into());
    }
    let _ = write!(out, "arm: at its present pose and still. ");
    let taken = work(mover, clock, out);
    if mover.halted() {
        let _ = writeln!(out, "no {what} was written");
        return taken;
    }
    let _ = writeln!(out, "arm: going home …");
    let parked = mover.park(clock, out);
    if parked.is_ok() {
        let _ = writeln!(out, "arm: home, torque off");
    }
    let taken = match taken {
        Ok(taken) => taken,
        Err(e) => {
            if let Err(p) = parked {
                let _ = writeln!(out, "{p}");
            }
            return Err(e);
        }
    };
    // Taken at the present pose, still: kept even when the way home fails.
    keep(&taken, out)?;
    parked?;
    Ok(taken)
}
