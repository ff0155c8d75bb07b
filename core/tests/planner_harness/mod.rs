//! Test harness for the planner, like quinn's `Pair`: a fake clock, a fake arm that executes
//! commands the way XM430s in time-based profile mode do, a scripted operator who reacts to the
//! prompts, and a bounded driver that records every input and output.
// Each test file uses a different part of the harness, and `pub` here only means "visible to
// the test file that includes this module".
#![allow(dead_code, unreachable_pub)]

use hrc_core::arm::{forward, ArmLimits, JointAngles, OperatorZone, ToolPose};
use hrc_core::planner::{
    ArmCommand, ArmStatus, Input, Output, Planner, PlannerConfig, PlannerEvent, StationLayout,
};
use hrc_core::pose::Pose;
use hrc_core::protocol::{Event, Reading};
use hrc_core::time::Millis;
use std::collections::VecDeque;

/// A servo-side trapezoid: what the XM430 executes for Profile Velocity = `t` ms and Profile
/// Acceleration = `ta` ms in time-based mode (independent of the planner's own code).
#[derive(Debug, Clone)]
pub struct ServoMove {
    pub t0: u64,
    pub from: [f32; 4],
    pub to: [f32; 4],
    pub t: f32,
    pub ta: f32,
}

impl ServoMove {
    pub fn at(&self, now_ms: f32) -> [f32; 4] {
        let tau = now_ms - self.t0 as f32;
        let (t, ta) = (self.t, self.ta.min(self.t / 2.0));
        let v = 1.0 / (t - ta);
        let a = v / ta;
        let s = if tau <= 0.0 {
            0.0
        } else if tau < ta {
            0.5 * a * tau * tau
        } else if tau < t - ta {
            0.5 * a * ta * ta + v * (tau - ta)
        } else if tau < t {
            1.0 - 0.5 * a * (t - tau) * (t - tau)
        } else {
            1.0
        };
        if s >= 1.0 {
            return self.to;
        }
        let mut q = self.from;
        for (qi, to) in q.iter_mut().zip(self.to.iter()) {
            *qi += (to - *qi) * s;
        }
        q
    }
    pub fn done(&self, now: u64) -> bool {
        now as f32 >= self.t0 as f32 + self.t
    }
}

/// Where an object ended up.
#[derive(Debug, Clone, PartialEq)]
pub struct Release {
    pub at: ToolPose,
    pub time: u64,
}

/// The fake arm.
#[derive(Debug, Clone)]
pub struct FakeArm {
    pub limits: ArmLimits,
    pub zone: OperatorZone,
    pub torque: bool,
    pub joints: [f32; 4],
    pub motion: Option<ServoMove>,
    pub gripper_mm: f32,
    pub holding: bool,
    /// Width of the object in the pick area, mm.
    pub object_mm: f32,
    pub releases: Vec<Release>,
    /// Tool poses where the gripper closed on the object.
    pub picks: Vec<ToolPose>,
    /// Goals outside the joint limits (must stay empty).
    pub limit_violations: Vec<JointAngles>,
    /// Fastest tool speed seen inside the operator zone, mm/s (sampled every 0.5 ms).
    pub max_zone_speed: f32,
    pub moves: u32,
    pub hardware_error: [u8; 5],
    pub commands: Vec<(u64, ArmCommand)>,
    /// Ignore move commands (a jammed joint): the arm never arrives.
    pub stall: bool,
}

impl FakeArm {
    pub fn new(start: JointAngles, limits: ArmLimits, zone: OperatorZone) -> FakeArm {
        FakeArm {
            limits,
            zone,
            torque: false,
            joints: start.0,
            motion: None,
            gripper_mm: 40.0,
            holding: false,
            object_mm: 30.0,
            releases: Vec::new(),
            picks: Vec::new(),
            limit_violations: Vec::new(),
            max_zone_speed: 0.0,
            moves: 0,
            hardware_error: [0; 5],
            commands: Vec::new(),
            stall: false,
        }
    }

    fn settle(&mut self, now: u64) {
        if let Some(m) = &self.motion {
            self.joints = m.at(now as f32);
            if m.done(now) {
                self.motion = None;
            }
        }
    }

    pub fn tool(&self) -> ToolPose {
        forward(&JointAngles(self.joints))
    }

    pub fn apply(&mut self, now: u64, cmd: &ArmCommand) {
        self.settle(now);
        self.commands.push((now, cmd.clone()));
        match cmd {
            ArmCommand::TorqueOn => self.torque = true,
            ArmCommand::TorqueOff => {
                self.torque = false;
                self.motion = None;
            }
            ArmCommand::HoldPosition => self.motion = None,
            ArmCommand::MoveJoints {
                goal,
                profile_velocity,
                profile_acceleration,
                ..
            } => {
                if self.limits.check(goal).is_err() {
                    self.limit_violations.push(*goal);
                }
                assert!(self.torque, "move without torque");
                let m = ServoMove {
                    t0: now,
                    from: self.joints,
                    to: goal.0,
                    t: profile_velocity[0] as f32,
                    ta: profile_acceleration[0] as f32,
                };
                // Time-based mode: one PV/PA for all joints.
                assert!(profile_velocity.iter().all(|v| *v == profile_velocity[0]));
                self.measure_speed(&m);
                if !self.stall {
                    self.motion = Some(m);
                }
                self.moves += 1;
            }
            ArmCommand::Gripper { opening_mm, .. } => {
                let tool = self.tool();
                if *opening_mm < self.object_mm && !self.holding && self.motion.is_none() {
                    // Closing on the object: the gripper stalls at its width.
                    self.holding = true;
                    self.picks.push(tool);
                    self.gripper_mm = self.object_mm;
                } else if *opening_mm >= self.object_mm && self.holding {
                    self.holding = false;
                    self.releases.push(Release {
                        at: tool,
                        time: now,
                    });
                    self.gripper_mm = *opening_mm;
                } else {
                    self.gripper_mm = if self.holding {
                        self.object_mm
                    } else {
                        *opening_mm
                    };
                }
            }
            _ => panic!("unknown command {cmd:?}"),
        }
    }

    fn measure_speed(&mut self, m: &ServoMove) {
        let steps = (m.t * 2.0) as u64 + 2;
        let mut prev = forward(&JointAngles(m.from));
        for k in 1..=steps {
            let t = m.t0 as f32 + k as f32 * 0.5;
            let p = forward(&JointAngles(m.at(t)));
            let d = ((p.x_mm - prev.x_mm).powi(2)
                + (p.y_mm - prev.y_mm).powi(2)
                + (p.z_mm - prev.z_mm).powi(2))
            .sqrt();
            let mid = [
                (p.x_mm + prev.x_mm) / 2.0,
                (p.y_mm + prev.y_mm) / 2.0,
                (p.z_mm + prev.z_mm) / 2.0,
            ];
            if self.zone.contains(mid) {
                self.max_zone_speed = self.max_zone_speed.max(d / 0.0005);
            }
            prev = p;
        }
    }

    pub fn status(&mut self, now: u64) -> ArmStatus {
        self.settle(now);
        ArmStatus {
            present_ticks: JointAngles(self.joints).to_ticks(),
            gripper_ticks: hrc_core::arm::gripper_mm_to_ticks(self.gripper_mm),
            moving: self.motion.is_some(),
            hardware_error: self.hardware_error,
            alert: self.hardware_error.iter().any(|e| *e != 0),
        }
    }
}

/// How the operator answers one cycle.
#[derive(Debug, Clone, PartialEq)]
pub enum Answer {
    /// Show `rank`, drop the hand, show `material`.
    Give(Pose, Pose),
    /// Never shows anything.
    Silent,
    /// Shows `material` during the rank phase until told it is the wrong kind, then answers.
    WrongKindFirst(Pose, Pose),
    /// Shows `first_rank`, then a fist in the material phase until cancelled, then answers.
    CancelThenGive {
        first_rank: Pose,
        rank: Pose,
        material: Pose,
    },
    /// Gives the rank, then stays silent (phase 2 times out).
    RankOnly(Pose),
}

/// A scripted operator who reacts to the planner's protocol events.
#[derive(Debug, Clone)]
pub struct Operator {
    pub answers: VecDeque<Answer>,
    pub current: Answer,
    pub showing: Reading,
    pub pending: Option<(u64, Reading)>,
    cancelled: bool,
    pub reaction_ms: u64,
}

impl Operator {
    pub fn new(answers: impl IntoIterator<Item = Answer>) -> Operator {
        Operator {
            answers: answers.into_iter().collect(),
            current: Answer::Silent,
            showing: Reading::NoHand,
            pending: None,
            cancelled: false,
            reaction_ms: 300,
        }
    }

    fn later(&mut self, now: u64, r: Reading) {
        self.showing = Reading::NoHand;
        self.pending = Some((now + self.reaction_ms, r));
    }

    pub fn reading(&mut self, now: u64) -> Reading {
        if let Some((t, r)) = self.pending {
            if now >= t {
                self.showing = r;
                self.pending = None;
            }
        }
        self.showing
    }

    pub fn on_event(&mut self, now: u64, e: &PlannerEvent) {
        use hrc_core::protocol::{Phase, PromptKind};
        match e {
            PlannerEvent::CycleStarted { .. } => {
                self.current = self.answers.pop_front().unwrap_or(Answer::Silent);
                self.cancelled = false;
                self.showing = Reading::NoHand;
                self.pending = None;
            }
            PlannerEvent::Protocol { event, .. } => match (&self.current.clone(), event) {
                (Answer::Silent, _) => {}
                (Answer::Give(r, _), Event::Prompt(PromptKind::ShowRank))
                | (Answer::RankOnly(r), Event::Prompt(PromptKind::ShowRank)) => {
                    self.later(now, Reading::Pose(*r))
                }
                (Answer::Give(_, m), Event::Prompt(PromptKind::ShowMaterial)) => {
                    self.later(now, Reading::Pose(*m))
                }
                (Answer::RankOnly(_), Event::Prompt(PromptKind::ShowMaterial)) => {
                    self.later(now, Reading::NoHand)
                }
                (Answer::WrongKindFirst(_, m), Event::Prompt(PromptKind::ShowRank)) => {
                    self.later(now, Reading::Pose(*m))
                }
                (Answer::WrongKindFirst(r, _), Event::WrongKind { .. }) => {
                    self.later(now, Reading::Pose(*r))
                }
                (Answer::WrongKindFirst(_, m), Event::Prompt(PromptKind::ShowMaterial)) => {
                    self.later(now, Reading::Pose(*m))
                }
                (
                    Answer::CancelThenGive {
                        first_rank, rank, ..
                    },
                    Event::Prompt(PromptKind::ShowRank),
                ) => {
                    let r = if self.cancelled { *rank } else { *first_rank };
                    self.later(now, Reading::Pose(r))
                }
                (
                    Answer::CancelThenGive { material, .. },
                    Event::Prompt(PromptKind::ShowMaterial),
                ) => {
                    let r = if self.cancelled {
                        Reading::Pose(*material)
                    } else {
                        Reading::Fist
                    };
                    self.later(now, r)
                }
                (
                    Answer::CancelThenGive { .. },
                    Event::Cancelled {
                        phase: Phase::Material,
                    },
                ) => {
                    self.cancelled = true;
                    self.showing = Reading::NoHand;
                }
                _ => {}
            },
            _ => {}
        }
    }
}

/// One recorded step: the time, and an input or an output.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Rec {
    In(Input),
    Out(Output),
}

/// Planner + fake arm + operator + clock.
pub struct Sim {
    pub planner: Planner,
    pub arm: FakeArm,
    pub operator: Operator,
    pub now: u64,
    pub trace: Vec<Rec>,
    pub events: Vec<(u64, PlannerEvent)>,
    /// The "disk": results the shell logged before acknowledging.
    pub disk: Vec<PlannerEvent>,
    /// Acknowledge ResultConfirmed automatically after writing it to `disk`.
    pub auto_log: bool,
    pub status_every_ms: u64,
    pub frame_every_ms: u64,
    next_status: u64,
    next_frame: u64,
    deadline: Millis,
    /// Faults to inject: (time, input).
    pub inject: VecDeque<(u64, Input)>,
    /// Set the arm's hardware error at this time.
    pub alert_at: Option<u64>,
    pub bus_dead: bool,
    /// Per camera frame, in order: Some(reading) replaces what the operator shows (misreads).
    pub noise: VecDeque<Option<Reading>>,
}

impl Sim {
    pub fn new(answers: impl IntoIterator<Item = Answer>) -> Sim {
        Sim::with(PlannerConfig::default(), StationLayout::default(), answers)
    }

    pub fn with(
        cfg: PlannerConfig,
        layout: StationLayout,
        answers: impl IntoIterator<Item = Answer>,
    ) -> Sim {
        let arm = FakeArm::new(
            JointAngles([0.0, -1.2, 1.0, 0.2]),
            cfg.limits.clone(),
            cfg.zone.clone(),
        );
        Sim {
            planner: Planner::new(cfg, layout).expect("default layout is valid"),
            arm,
            operator: Operator::new(answers),
            now: 0,
            trace: Vec::new(),
            events: Vec::new(),
            disk: Vec::new(),
            auto_log: true,
            status_every_ms: 20,
            frame_every_ms: 33,
            next_status: 0,
            next_frame: 0,
            deadline: Millis(u64::MAX),
            inject: VecDeque::new(),
            alert_at: None,
            bus_dead: false,
            noise: VecDeque::new(),
        }
    }

    /// Feed one input and drain the outputs (acting on them).
    pub fn input(&mut self, input: Input) {
        let mut queue = VecDeque::from([input]);
        while let Some(i) = queue.pop_front() {
            self.trace.push(Rec::In(i.clone()));
            self.planner.handle_input(i);
            loop {
                let o = self.planner.poll_output();
                self.trace.push(Rec::Out(o.clone()));
                match o {
                    Output::Timeout(t) => {
                        self.deadline = t;
                        break;
                    }
                    Output::Command(c) => {
                        if !self.bus_dead {
                            self.arm.apply(self.now, &c)
                        }
                    }
                    Output::Event(e) => {
                        self.operator.on_event(self.now, &e);
                        if let PlannerEvent::ResultConfirmed { cycle, .. } = &e {
                            if self.auto_log {
                                self.disk.push(e.clone());
                                queue.push_back(Input::ResultLogged {
                                    now: Millis(self.now),
                                    cycle: *cycle,
                                });
                            }
                        }
                        self.events.push((self.now, e));
                    }
                    _ => panic!("unknown output"),
                }
            }
        }
    }

    /// Run until `until` ms or until `stop` says so (checked after each step).
    pub fn run_until(&mut self, until: u64, mut stop: impl FnMut(&Sim) -> bool) {
        while self.now < until && !stop(self) {
            let inj = self.inject.front().map(|(t, _)| *t).unwrap_or(u64::MAX);
            let alert = self.alert_at.unwrap_or(u64::MAX);
            let next = self
                .next_status
                .min(self.next_frame)
                .min(self.deadline.0)
                .min(inj)
                .min(alert)
                .min(until);
            self.now = next.max(self.now);
            let now = Millis(self.now);
            if alert <= self.now {
                self.alert_at = None;
                self.arm.hardware_error = [0, 0x20, 0, 0, 0]; // overload on servo 12
            }
            if inj <= self.now {
                if let Some((_, i)) = self.inject.pop_front() {
                    if matches!(i, Input::BusLost { .. }) {
                        self.bus_dead = true;
                    }
                    self.input(i);
                }
            }
            if self.deadline <= now {
                self.input(Input::Timeout { now });
            }
            if self.next_status <= self.now {
                self.next_status = self.now + self.status_every_ms;
                if !self.bus_dead {
                    let status = self.arm.status(self.now);
                    self.input(Input::ServoStatus { now, status });
                }
            }
            if self.next_frame <= self.now {
                self.next_frame = self.now + self.frame_every_ms;
                let shown = self.operator.reading(self.now);
                let reading = self.noise.pop_front().flatten().unwrap_or(shown);
                self.input(Input::Reading {
                    now,
                    reading,
                    confidence: 0.9,
                });
            }
        }
    }

    /// Start a cycle and run until it is done (ready), faulted, or `limit_ms` passes.
    pub fn cycle(&mut self, limit_ms: u64) {
        self.input(Input::Start {
            now: Millis(self.now),
        });
        let end = self.now + limit_ms;
        self.run_until(end, |s| {
            matches!(
                s.planner.mode(),
                hrc_core::planner::Mode::Ready
                    | hrc_core::planner::Mode::Faulted
                    | hrc_core::planner::Mode::Stopped
            )
        });
    }

    pub fn commands(&self) -> impl Iterator<Item = &ArmCommand> {
        self.trace.iter().filter_map(|r| match r {
            Rec::Out(Output::Command(c)) => Some(c),
            _ => None,
        })
    }

    pub fn count(&self, f: impl Fn(&PlannerEvent) -> bool) -> usize {
        self.events.iter().filter(|(_, e)| f(e)).count()
    }

    /// Check the safety invariants over the whole trace: every MoveJoints goal in limits;
    /// every ResultConfirmed preceded, in its cycle, by accepted rank and material that match;
    /// at most one ResultConfirmed per cycle; no command other than a stop after a fault.
    pub fn check_invariants(&self) {
        use hrc_core::protocol::Phase;
        let limits = &self.planner.config().limits;
        for c in self.commands() {
            if let ArmCommand::MoveJoints { goal, .. } = c {
                assert!(limits.check(goal).is_ok(), "goal out of limits: {goal:?}");
            }
        }
        check_result_invariants(self.events.iter().map(|(_, e)| e));
        let mut faulted = false;
        for r in &self.trace {
            match r {
                Rec::Out(Output::Event(PlannerEvent::Fault { .. })) => faulted = true,
                Rec::Out(Output::Event(PlannerEvent::Reset)) => faulted = false,
                Rec::Out(Output::Command(c)) if faulted => assert!(
                    matches!(c, ArmCommand::HoldPosition | ArmCommand::TorqueOff),
                    "{c:?} after a fault"
                ),
                _ => {}
            }
        }
        let _ = Phase::Rank;
    }
}

/// ResultConfirmed only after both poses were accepted in the same cycle (the last accepted
/// ones, after any cancel), at most once per cycle, never after a fault in that cycle.
pub fn check_result_invariants<'a>(events: impl Iterator<Item = &'a PlannerEvent>) {
    use hrc_core::protocol::Phase;
    use std::collections::HashMap;
    let mut rank: HashMap<u32, Pose> = HashMap::new();
    let mut material: HashMap<u32, Pose> = HashMap::new();
    let mut confirmed: HashMap<u32, u32> = HashMap::new();
    let mut faulted: HashMap<u32, bool> = HashMap::new();
    for e in events {
        match e {
            PlannerEvent::Protocol { cycle, event } => match event {
                Event::Accepted {
                    phase: Phase::Rank,
                    pose,
                } => {
                    rank.insert(*cycle, *pose);
                    material.remove(cycle);
                }
                Event::Accepted {
                    phase: Phase::Material,
                    pose,
                } => {
                    assert!(rank.contains_key(cycle), "material before rank");
                    material.insert(*cycle, *pose);
                }
                Event::Cancelled { .. } => {
                    rank.remove(cycle);
                    material.remove(cycle);
                }
                _ => {}
            },
            PlannerEvent::Fault { cycle, .. } => {
                faulted.insert(*cycle, true);
            }
            PlannerEvent::ResultConfirmed {
                cycle,
                rank: r,
                material: m,
                ..
            } => {
                assert!(!faulted.get(cycle).copied().unwrap_or(false));
                assert_eq!(rank.get(cycle), Some(r), "rank not accepted");
                assert_eq!(material.get(cycle), Some(m), "material not accepted");
                let n = confirmed.entry(*cycle).or_insert(0);
                *n += 1;
                assert_eq!(*n, 1, "two results in cycle {cycle}");
            }
            _ => {}
        }
    }
}
