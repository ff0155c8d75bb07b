//! The task planner: the whole inspection cycle as one sans-I/O state machine (str0m/quinn
//! style). It owns the sequence ready → pick (approach, descend, grip, lift) → present →
//! answer (the embedded [`crate::protocol::TwoPose`]) → log → place → release → return →
//! ready, the safe reaction to faults, and the timers.
//!
//! # Contract
//! * Feed every input with [`Planner::handle_input`], then call [`Planner::poll_output`]
//!   until it returns [`Output::Timeout`]; at that time (unless another input comes first)
//!   feed [`Input::Timeout`]. [`NO_DEADLINE`] means no timer is armed.
//! * While a cycle runs, feed [`Input::ServoStatus`] at least every
//!   [`PlannerConfig::status_timeout_ms`] (a watchdog stops the arm otherwise), and camera
//!   readings while an answer is asked for.
//! * [`PlannerEvent::ResultConfirmed`] is emitted once per confirmed result; the planner only
//!   moves on to place the object after [`Input::ResultLogged`] for that cycle, so a result is
//!   on disk before the station acts on it (and before it reports it as done).
//! * E-stop, lost bus, a servo alert, a watchdog or motion timeout, or an unplannable move:
//!   [`ArmCommand::HoldPosition`] (stop in place, torque kept so a held object is not dropped),
//!   [`PlannerEvent::Fault`], and nothing more until [`Input::Reset`]. A cycle whose result
//!   was not confirmed by the operator files nothing.
//! * Every [`ArmCommand::MoveJoints`] goal is a validated layout solution and is checked
//!   against the joint limits again when the move is planned.
//! * Outside a cycle, [`Input::MoveTo`] moves the arm to one named layout target and holds it
//!   there ([`PlannerEvent::Arrived`] once it is still), with the same checks, watchdog and
//!   fault handling as a cycle's moves: the set-up moves of the shell (the empty-scene
//!   reference is taken at [`Target::Present`]) need no motion code of their own.
//!
//! Time is the host's [`Millis`]; nothing here reads a clock.

mod input;
pub mod layout;
mod output;
pub mod timer;

pub use input::{ArmStatus, Input};
pub use layout::{GripperSetting, LayoutError, Resolved, StationLayout, Target};
pub use output::{ArmCommand, Fault, Outcome, Output, PlannerEvent, NO_DEADLINE};
pub use timer::{Timer, TimerTable};

use crate::arm::{
    gripper_mm_to_ticks, ArmLimits, DriveProfile, JointAngles, OperatorZone, Trajectory,
};
use crate::pose::Pose;
use crate::protocol::{Event, ProtocolConfig, TwoPose};
use crate::time::Millis;
use alloc::collections::VecDeque;
use serde::{Deserialize, Serialize};

/// Planner settings (serde, with defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlannerConfig {
    /// The two-pose protocol.
    pub protocol: ProtocolConfig,
    /// Joint limits.
    pub limits: ArmLimits,
    /// Reduced-speed zone near the operator.
    pub zone: OperatorZone,
    /// How the shell set up the joint servos' Drive Mode.
    pub drive_profile: DriveProfile,
    /// A move has arrived when no joint is moving and every joint is this close, rad.
    pub arrive_tolerance_rad: f32,
    /// A move that has not arrived this long after its planned duration is a fault, ms.
    pub motion_margin_ms: u64,
    /// Time given to the gripper to close or open, ms.
    pub gripper_settle_ms: u64,
    /// Time the shell has to confirm a result is logged, ms.
    pub log_timeout_ms: u64,
    /// Longest time without a servo status while a cycle runs, ms.
    pub status_timeout_ms: u64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            protocol: ProtocolConfig::default(),
            limits: ArmLimits::default(),
            zone: OperatorZone::default(),
            drive_profile: DriveProfile::TimeBased,
            // ≈ 20 ticks: the servo's own position loop settles well inside this.
            arrive_tolerance_rad: 0.03,
            motion_margin_ms: 2000,
            gripper_settle_ms: 1000,
            log_timeout_ms: 5000,
            status_timeout_ms: 500,
        }
    }
}

/// The planner's coarse state, for display.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Mode {
    /// Not started (or reset): waiting for `Start`.
    Idle,
    /// A cycle (or the homing before it) is running, or an [`Input::MoveTo`] is under way
    /// or holding at its target.
    Running,
    /// Home, waiting for `Start`.
    Ready,
    /// Stopped by a fault: waiting for `Reset`.
    Faulted,
    /// Shut down: waiting for `Reset`.
    Stopped,
}

/// One step of a cycle's script.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Step {
    Move(Target, JointAngles),
    Gripper(f32),
    Ask,
    AwaitLog,
    Finish(Outcome),
    /// The end of a [`Input::MoveTo`]: say so, then hold (or, at home, be ready).
    Arrive(Target),
}

/// The step in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Active {
    None,
    Move {
        target: Target,
        goal: JointAngles,
    },
    Gripper,
    Ask,
    AwaitLog,
    /// Holding at the target of a [`Input::MoveTo`].
    Hold(Target),
}

/// The inspection-cycle state machine; see the module doc.
#[derive(Debug, Clone)]
pub struct Planner {
    cfg: PlannerConfig,
    layout: StationLayout,
    resolved: Resolved,
    mode: Mode,
    steps: VecDeque<Step>,
    active: Active,
    protocol: TwoPose,
    timers: TimerTable,
    out: VecDeque<Output>,
    status: Option<ArmStatus>,
    cycle: u32,
}

impl Planner {
    /// A planner for `layout`, which is validated against `config.limits` first.
    pub fn new(config: PlannerConfig, layout: StationLayout) -> Result<Planner, LayoutError> {
        let resolved = layout.resolve(&config.limits)?;
        Ok(Planner {
            protocol: TwoPose::new(config.protocol.clone()),
            cfg: config,
            layout,
            resolved,
            mode: Mode::Idle,
            steps: VecDeque::new(),
            active: Active::None,
            timers: TimerTable::default(),
            out: VecDeque::new(),
            status: None,
            cycle: 0,
        })
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &PlannerConfig {
        &self.cfg
    }

    /// The layout.
    #[must_use]
    pub fn layout(&self) -> &StationLayout {
        &self.layout
    }

    /// The coarse state.
    #[must_use]
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The current (or last) cycle number, 0 before the first.
    #[must_use]
    pub fn cycle(&self) -> u32 {
        self.cycle
    }

    /// The next output; [`Output::Timeout`] when there is nothing more to do now.
    pub fn poll_output(&mut self) -> Output {
        self.out
            .pop_front()
            .unwrap_or_else(|| Output::Timeout(self.timers.next().unwrap_or(NO_DEADLINE)))
    }

    fn command(&mut self, c: ArmCommand) {
        self.out.push_back(Output::Command(c));
    }

    fn event(&mut self, e: PlannerEvent) {
        self.out.push_back(Output::Event(e));
    }

    /// Feed one input; then drain [`Planner::poll_output`].
    pub fn handle_input(&mut self, input: Input) {
        match input {
            Input::Start { now } => self.on_start(now),
            Input::Reading {
                now,
                reading,
                confidence,
            } => {
                if self.mode == Mode::Running && self.active == Active::Ask {
                    self.protocol.handle_frame(now, reading, confidence);
                    self.drain_protocol(now);
                }
            }
            Input::ServoStatus { now, status } => self.on_status(now, status),
            Input::ResultLogged { now, cycle } => {
                if self.mode == Mode::Running
                    && self.active == Active::AwaitLog
                    && cycle == self.cycle
                {
                    self.timers.clear(Timer::Log);
                    self.active = Active::None;
                    self.advance(now);
                }
            }
            Input::BusLost { .. } => self.fault(Fault::BusLost),
            Input::EStop { .. } => self.fault(Fault::EStop),
            Input::Timeout { now } => self.on_timeout(now),
            Input::Reset { .. } => {
                if matches!(self.mode, Mode::Faulted | Mode::Stopped) {
                    self.clear_run();
                    self.mode = Mode::Idle;
                    self.event(PlannerEvent::Reset);
                }
            }
            Input::Stop { .. } => self.on_stop(),
            Input::MoveTo { now, target } => self.on_move_to(now, target),
        }
    }

    /// Torque on, gripper open and the move home: how the planner leaves idle.
    fn home_first(&mut self) {
        self.command(ArmCommand::TorqueOn);
        self.steps
            .push_back(Step::Gripper(self.layout.gripper_open_mm));
        self.steps
            .push_back(Step::Move(Target::Home, self.resolved.home));
    }

    fn on_move_to(&mut self, now: Millis, target: Target) {
        let homing = match (self.mode, self.active) {
            (Mode::Idle, _) => true,
            (Mode::Ready, _) | (Mode::Running, Active::Hold(_)) => false,
            _ => return,
        };
        let Some(goal) = self.resolved.joints(target) else {
            return;
        };
        self.mode = Mode::Running;
        self.active = Active::None;
        if homing {
            self.home_first();
        }
        if !(homing && target == Target::Home) {
            self.steps.push_back(Step::Move(target, goal));
        }
        self.steps.push_back(Step::Arrive(target));
        self.timers
            .set(Timer::Status, now.plus(self.cfg.status_timeout_ms));
        self.advance(now);
    }

    fn on_start(&mut self, now: Millis) {
        let homing = match self.mode {
            Mode::Idle => true,
            Mode::Ready => false,
            Mode::Running | Mode::Faulted | Mode::Stopped => return,
        };
        self.cycle = self.cycle.saturating_add(1);
        self.mode = Mode::Running;
        self.event(PlannerEvent::CycleStarted { cycle: self.cycle });
        if homing {
            self.home_first();
        }
        let r = &self.resolved;
        let script = [
            Step::Gripper(self.layout.gripper_open_mm),
            Step::Move(Target::PickApproach, r.pick_approach),
            Step::Move(Target::Pick, r.pick),
            Step::Gripper(self.layout.gripper_grip_mm),
            Step::Move(Target::PickApproach, r.pick_approach),
            Step::Move(Target::Present, r.present),
            Step::Ask,
        ];
        self.steps.extend(script);
        self.timers
            .set(Timer::Status, now.plus(self.cfg.status_timeout_ms));
        self.advance(now);
    }

    fn on_status(&mut self, now: Millis, status: ArmStatus) {
        self.status = Some(status);
        if matches!(self.mode, Mode::Faulted | Mode::Stopped) {
            return;
        }
        if status.has_alert() {
            self.fault(Fault::ServoAlert {
                hardware_error: status.hardware_error,
                alert: status.alert,
            });
            return;
        }
        if self.mode != Mode::Running {
            return;
        }
        self.timers
            .set(Timer::Status, now.plus(self.cfg.status_timeout_ms));
        if let Active::Move { goal, .. } = self.active {
            let present = JointAngles::from_ticks(status.present_ticks);
            if !status.moving && present.max_abs_diff(&goal) <= self.cfg.arrive_tolerance_rad {
                self.timers.clear(Timer::Motion);
                self.active = Active::None;
            }
        }
        self.advance(now);
    }

    fn on_timeout(&mut self, now: Millis) {
        for t in Timer::ALL {
            if !self.timers.is_due(t, now) {
                continue;
            }
            self.timers.clear(t);
            match t {
                Timer::Status => self.fault(Fault::StatusTimeout),
                Timer::Motion => {
                    let target = match self.active {
                        Active::Move { target, .. } => target,
                        _ => Target::Home, // the timer is only armed during a move
                    };
                    self.fault(Fault::MotionTimeout { target });
                }
                Timer::Log => self.fault(Fault::LogNotConfirmed { cycle: self.cycle }),
                Timer::Gripper => {
                    if self.active == Active::Gripper {
                        self.active = Active::None;
                        self.advance(now);
                    }
                }
                Timer::Protocol => {
                    self.protocol.handle_timeout(now);
                    self.drain_protocol(now);
                }
            }
        }
    }

    fn on_stop(&mut self) {
        if self.mode == Mode::Stopped {
            return;
        }
        // Torque off only when parked at rest; anywhere else the arm would fall.
        let parked = matches!(self.mode, Mode::Idle | Mode::Ready);
        self.clear_run();
        self.command(if parked {
            ArmCommand::TorqueOff
        } else {
            ArmCommand::HoldPosition
        });
        self.mode = Mode::Stopped;
        self.event(PlannerEvent::Stopped);
    }

    fn clear_run(&mut self) {
        self.steps.clear();
        self.active = Active::None;
        self.timers.clear_all();
        self.protocol.reset();
    }

    fn fault(&mut self, fault: Fault) {
        if matches!(self.mode, Mode::Faulted | Mode::Stopped) {
            return;
        }
        self.clear_run();
        self.command(ArmCommand::HoldPosition);
        self.mode = Mode::Faulted;
        self.event(PlannerEvent::Fault {
            cycle: self.cycle,
            fault,
        });
    }

    /// Forward protocol events and act on the answer.
    fn drain_protocol(&mut self, now: Millis) {
        while let Some(e) = self.protocol.poll_event() {
            let cycle = self.cycle;
            self.event(PlannerEvent::Protocol {
                cycle,
                event: e.clone(),
            });
            match e {
                Event::Result { rank, material } => self.on_answer(now, Some((rank, material))),
                Event::Unresolved { .. } => self.on_answer(now, None),
                _ => {}
            }
        }
        if self.active == Active::Ask {
            self.timers
                .set_opt(Timer::Protocol, self.protocol.poll_timeout());
        }
    }

    fn on_answer(&mut self, now: Millis, answer: Option<(Pose, Pose)>) {
        if self.active != Active::Ask {
            return;
        }
        self.timers.clear(Timer::Protocol);
        self.protocol.reset();
        let cycle = self.cycle;
        let home = Step::Move(Target::Home, self.resolved.home);
        let open = Step::Gripper(self.layout.gripper_open_mm);
        let found = answer.and_then(|(rank, material)| {
            let pose = self.layout.place(rank, material)?;
            let joints = self.resolved.place(rank, material)?;
            Some((rank, material, pose, joints))
        });
        self.steps.clear();
        if let Some((rank, material, place, (a, p))) = found {
            self.event(PlannerEvent::ResultConfirmed {
                cycle,
                rank,
                material,
                place,
            });
            self.steps.extend([
                Step::AwaitLog,
                Step::Move(Target::PlaceApproach { rank, material }, a),
                Step::Move(Target::Place { rank, material }, p),
                open,
                Step::Move(Target::PlaceApproach { rank, material }, a),
                home,
                Step::Finish(Outcome::Filed { rank, material }),
            ]);
        } else {
            // No answer (or, impossibly, one without a place): nothing is filed.
            let place = self.layout.unresolved;
            self.event(PlannerEvent::Unresolved { cycle, place });
            let r = &self.resolved;
            let script = [
                Step::Move(Target::UnresolvedApproach, r.unresolved_approach),
                Step::Move(Target::Unresolved, r.unresolved),
                open,
                Step::Move(Target::UnresolvedApproach, r.unresolved_approach),
                home,
                Step::Finish(Outcome::Unresolved),
            ];
            self.steps.extend(script);
        }
        self.active = Active::None;
        self.advance(now);
    }

    /// Start steps until one is in progress.
    fn advance(&mut self, now: Millis) {
        while self.mode == Mode::Running && self.active == Active::None {
            let Some(step) = self.steps.pop_front() else {
                return;
            };
            match step {
                Step::Move(target, goal) => {
                    let Some(status) = self.status else {
                        // No position yet: wait for a status (the watchdog bounds the wait).
                        self.steps.push_front(step);
                        return;
                    };
                    let start = JointAngles::from_ticks(status.present_ticks);
                    match Trajectory::plan(&start, &goal, &self.cfg.limits, &self.cfg.zone) {
                        Ok(t) => {
                            let profile = t.servo_profile(self.cfg.drive_profile);
                            self.command(ArmCommand::MoveJoints {
                                goal,
                                profile_velocity: profile.velocity,
                                profile_acceleration: profile.acceleration,
                                duration_ms: t.duration_ms(),
                            });
                            self.event(PlannerEvent::Moving {
                                cycle: self.cycle,
                                target,
                                duration_ms: t.duration_ms(),
                            });
                            self.timers.set(
                                Timer::Motion,
                                now.plus(t.duration_ms().saturating_add(self.cfg.motion_margin_ms)),
                            );
                            self.active = Active::Move { target, goal };
                        }
                        Err(error) => self.fault(Fault::Plan { target, error }),
                    }
                }
                Step::Gripper(mm) => {
                    self.command(ArmCommand::Gripper {
                        opening_mm: mm,
                        ticks: gripper_mm_to_ticks(mm),
                    });
                    self.timers
                        .set(Timer::Gripper, now.plus(self.cfg.gripper_settle_ms));
                    self.active = Active::Gripper;
                }
                Step::Ask => {
                    self.active = Active::Ask;
                    self.protocol.start(now);
                    self.drain_protocol(now);
                }
                Step::AwaitLog => {
                    self.timers
                        .set(Timer::Log, now.plus(self.cfg.log_timeout_ms));
                    self.active = Active::AwaitLog;
                }
                Step::Finish(outcome) => {
                    self.steps.clear();
                    self.timers.clear_all();
                    self.mode = Mode::Ready;
                    self.event(PlannerEvent::CycleDone {
                        cycle: self.cycle,
                        outcome,
                    });
                }
                Step::Arrive(target) => {
                    self.event(PlannerEvent::Arrived { target });
                    if target == Target::Home {
                        // Parked as after a cycle: `Start` begins one, `Stop` turns torque off.
                        self.steps.clear();
                        self.timers.clear_all();
                        self.mode = Mode::Ready;
                    } else {
                        self.active = Active::Hold(target);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drain(p: &mut Planner) -> alloc::vec::Vec<Output> {
        let mut v = alloc::vec::Vec::new();
        loop {
            match p.poll_output() {
                Output::Timeout(_) => return v,
                o => v.push(o),
            }
        }
    }

    #[test]
    fn start_waits_for_a_status_then_moves() {
        let cfg = PlannerConfig {
            status_timeout_ms: 5000,
            ..PlannerConfig::default()
        };
        let mut p = Planner::new(cfg, StationLayout::default()).unwrap();
        p.handle_input(Input::Start { now: Millis(0) });
        let out = drain(&mut p);
        assert!(out.contains(&Output::Command(ArmCommand::TorqueOn)));
        assert!(matches!(
            out.last(),
            Some(Output::Command(ArmCommand::Gripper { .. }))
        ));
        // Gripper settles; the move home waits for a status.
        p.handle_input(Input::Timeout { now: Millis(1000) });
        assert!(drain(&mut p).is_empty());
        assert_eq!(p.poll_output(), Output::Timeout(Millis(5000)));
        p.handle_input(Input::ServoStatus {
            now: Millis(1400),
            status: ArmStatus {
                present_ticks: JointAngles([0.0, -1.5, 1.3, 0.0]).to_ticks(),
                ..ArmStatus::default()
            },
        });
        let out = drain(&mut p);
        assert!(matches!(
            out.first(),
            Some(Output::Command(ArmCommand::MoveJoints { .. }))
        ));
    }

    #[test]
    fn watchdog_stops_a_silent_bus() {
        let mut p = Planner::new(PlannerConfig::default(), StationLayout::default()).unwrap();
        p.handle_input(Input::Start { now: Millis(0) });
        drain(&mut p);
        assert_eq!(p.poll_output(), Output::Timeout(Millis(500)));
        p.handle_input(Input::Timeout { now: Millis(500) });
        let out = drain(&mut p);
        assert_eq!(out[0], Output::Command(ArmCommand::HoldPosition));
        assert!(matches!(
            out[1],
            Output::Event(PlannerEvent::Fault {
                fault: Fault::StatusTimeout,
                ..
            })
        ));
        assert_eq!(p.mode(), Mode::Faulted);
        assert_eq!(p.poll_output(), Output::Timeout(NO_DEADLINE));
    }

    fn at(q: JointAngles, moving: bool) -> ArmStatus {
        ArmStatus {
            present_ticks: q.to_ticks(),
            moving,
            ..ArmStatus::default()
        }
    }

    fn goals(out: &[Output]) -> alloc::vec::Vec<JointAngles> {
        out.iter()
            .filter_map(|o| match o {
                Output::Command(ArmCommand::MoveJoints { goal, .. }) => Some(*goal),
                _ => None,
            })
            .collect()
    }

    fn arrived(out: &[Output]) -> alloc::vec::Vec<Target> {
        out.iter()
            .filter_map(|o| match o {
                Output::Event(PlannerEvent::Arrived { target }) => Some(*target),
                _ => None,
            })
            .collect()
    }

    /// A planner that was told to go to `target` from idle and is holding there at 3000 ms.
    fn holding_at(target: Target) -> (Planner, Resolved) {
        let layout = StationLayout::default();
        let r = layout.resolve(&ArmLimits::default()).unwrap();
        let mut p = Planner::new(PlannerConfig::default(), layout).unwrap();
        p.handle_input(Input::MoveTo {
            now: Millis(0),
            target,
        });
        let out = drain(&mut p);
        assert_eq!(out[0], Output::Command(ArmCommand::TorqueOn));
        // Gripper open, then home from where the arm rests, then the target.
        let rest = JointAngles([0.0; 4]);
        for t in [100, 550] {
            p.handle_input(Input::ServoStatus {
                now: Millis(t),
                status: at(rest, false),
            });
            assert!(goals(&drain(&mut p)).is_empty(), "the gripper opens first");
        }
        p.handle_input(Input::Timeout { now: Millis(1000) });
        assert_eq!(goals(&drain(&mut p)), [r.home]);
        p.handle_input(Input::ServoStatus {
            now: Millis(1400),
            status: at(r.home, false),
        });
        let out = drain(&mut p);
        assert_eq!(goals(&out), [r.joints(target).unwrap()]);
        assert!(arrived(&out).is_empty(), "home is not the target");
        (p, r)
    }

    #[test]
    fn move_to_present_homes_first_then_says_when_it_is_there_and_still() {
        let (mut p, r) = holding_at(Target::Present);
        // Within the tolerance but still moving, then still but short: not there yet.
        for (status, t) in [
            (at(r.present, true), 1800),
            (at(JointAngles(r.present.0.map(|q| q + 0.05)), false), 2200),
        ] {
            p.handle_input(Input::ServoStatus {
                now: Millis(t),
                status,
            });
            assert!(arrived(&drain(&mut p)).is_empty());
        }
        p.handle_input(Input::ServoStatus {
            now: Millis(2600),
            status: at(r.present, false),
        });
        assert_eq!(arrived(&drain(&mut p)), [Target::Present]);
        assert_eq!(p.mode(), Mode::Running);
        assert_eq!(p.cycle(), 0, "no inspection cycle");
        // Holding: no cycle starts, readings are not answers, the watchdog stays armed.
        p.handle_input(Input::Start { now: Millis(2700) });
        assert!(drain(&mut p).is_empty());
        assert_eq!(p.poll_output(), Output::Timeout(Millis(3100)));
        // Stop away from home holds the arm (torque kept), it does not drop it.
        p.handle_input(Input::Stop { now: Millis(2800) });
        let out = drain(&mut p);
        assert_eq!(out[0], Output::Command(ArmCommand::HoldPosition));
        assert_eq!(p.mode(), Mode::Stopped);
    }

    #[test]
    fn from_holding_a_move_home_leaves_the_planner_ready_and_parked() {
        let (mut p, r) = holding_at(Target::Present);
        p.handle_input(Input::ServoStatus {
            now: Millis(2600),
            status: at(r.present, false),
        });
        drain(&mut p);
        p.handle_input(Input::MoveTo {
            now: Millis(3000),
            target: Target::Home,
        });
        let out = drain(&mut p);
        assert_eq!(goals(&out), [r.home]);
        assert!(out
            .iter()
            .all(|o| o != &Output::Command(ArmCommand::TorqueOn)));
        p.handle_input(Input::ServoStatus {
            now: Millis(4500),
            status: at(r.home, false),
        });
        assert_eq!(arrived(&drain(&mut p)), [Target::Home]);
        assert_eq!(p.mode(), Mode::Ready);
        assert_eq!(p.poll_output(), Output::Timeout(NO_DEADLINE));
        // Ready at home: Stop turns the torque off, as at the end of a run.
        p.handle_input(Input::Stop { now: Millis(5000) });
        assert_eq!(drain(&mut p)[0], Output::Command(ArmCommand::TorqueOff));
    }

    #[test]
    fn every_target_is_reached_with_its_checked_joints() {
        let limits = ArmLimits::default();
        let layout = StationLayout::default();
        let r = layout.resolve(&limits).unwrap();
        let mut targets = alloc::vec![
            Target::Home,
            Target::PickApproach,
            Target::Pick,
            Target::Present,
            Target::UnresolvedApproach,
            Target::Unresolved,
        ];
        for rank in [Pose::RA, Pose::RE] {
            for material in [Pose::M1, Pose::M9] {
                targets.push(Target::PlaceApproach { rank, material });
                targets.push(Target::Place { rank, material });
            }
        }
        // From ready at home, one after the other, each from where the last one ended
        // (statuses only every second here: the watchdog is set to allow it).
        let cfg = PlannerConfig {
            status_timeout_ms: 5000,
            ..PlannerConfig::default()
        };
        let mut p = Planner::new(cfg, layout).unwrap();
        let mut now = 0;
        let mut pos = JointAngles([0.0; 4]);
        let feed = |p: &mut Planner, input: Input| {
            p.handle_input(input);
            drain(p)
        };
        let mut step = |p: &mut Planner, target: Target| -> alloc::vec::Vec<Output> {
            now += 1000;
            let mut out = feed(
                p,
                Input::MoveTo {
                    now: Millis(now),
                    target,
                },
            );
            // Feed statuses (the arm jumps to each goal) until it says it arrived.
            for _ in 0..6 {
                now += 20;
                let g = goals(&out);
                if let Some(goal) = g.last() {
                    pos = *goal;
                }
                if !arrived(&out).is_empty() {
                    return out;
                }
                out.extend(feed(
                    p,
                    Input::ServoStatus {
                        now: Millis(now),
                        status: at(pos, false),
                    },
                ));
                now += 1000;
                out.extend(feed(p, Input::Timeout { now: Millis(now) }));
            }
            out
        };
        step(&mut p, Target::Home);
        assert_eq!(p.mode(), Mode::Ready);
        for t in targets {
            let out = step(&mut p, t);
            let g = goals(&out);
            assert_eq!(g, [r.joints(t).unwrap()], "{t:?}");
            limits.check(&g[0]).unwrap();
            assert_eq!(arrived(&out), [t], "{t:?}");
        }
    }

    #[test]
    fn a_move_to_is_ignored_during_a_cycle_a_fault_or_for_a_place_that_does_not_exist() {
        let mut p = Planner::new(PlannerConfig::default(), StationLayout::default()).unwrap();
        // Kinds swapped: nothing happens at all.
        let (rank, material) = (Pose::M1, Pose::RA);
        p.handle_input(Input::MoveTo {
            now: Millis(0),
            target: Target::Place { rank, material },
        });
        assert!(drain(&mut p).is_empty());
        assert_eq!(p.mode(), Mode::Idle);
        p.handle_input(Input::Start { now: Millis(0) });
        drain(&mut p);
        p.handle_input(Input::MoveTo {
            now: Millis(10),
            target: Target::Present,
        });
        assert!(drain(&mut p).is_empty());
        p.handle_input(Input::EStop { now: Millis(20) });
        drain(&mut p);
        p.handle_input(Input::MoveTo {
            now: Millis(30),
            target: Target::Present,
        });
        assert!(drain(&mut p).is_empty());
        assert_eq!(p.mode(), Mode::Faulted);
    }

    #[test]
    fn an_alert_or_a_move_that_never_arrives_stops_the_arm_short_of_the_target() {
        let (mut p, r) = holding_at(Target::Present);
        let mut status = at(r.home, true);
        status.hardware_error[1] = 0x20;
        p.handle_input(Input::ServoStatus {
            now: Millis(1600),
            status,
        });
        let out = drain(&mut p);
        assert_eq!(out[0], Output::Command(ArmCommand::HoldPosition));
        assert!(matches!(
            out[1],
            Output::Event(PlannerEvent::Fault {
                fault: Fault::ServoAlert { .. },
                ..
            })
        ));
        assert!(arrived(&out).is_empty());
        // Stuck half way, statuses coming: the motion timer names the target.
        let (mut p, r) = holding_at(Target::Present);
        let Output::Timeout(deadline) = p.poll_output() else {
            panic!("a deadline is armed");
        };
        let mut t = 1400;
        let half = JointAngles(core::array::from_fn(|i| {
            (r.home.0[i] + r.present.0[i]) / 2.0
        }));
        let mut faults = alloc::vec::Vec::new();
        while faults.is_empty() && t < 60_000 {
            t += 100;
            p.handle_input(Input::ServoStatus {
                now: Millis(t),
                status: at(half, false),
            });
            p.handle_input(Input::Timeout { now: Millis(t) });
            for o in drain(&mut p) {
                if let Output::Event(PlannerEvent::Fault { fault, .. }) = o {
                    faults.push(fault);
                }
            }
        }
        assert_eq!(
            faults,
            [Fault::MotionTimeout {
                target: Target::Present
            }]
        );
        assert!(t >= deadline.0, "{t} {deadline:?}");
    }
}
