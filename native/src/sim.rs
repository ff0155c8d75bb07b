//! The scripted synthetic operator of `hrc-station sim`: for each cycle it means one
//! (rank, material) answer, and it reacts to the station's prompts by showing poses over
//! simulated time, with deliberate misreads on the way (a wrong pose shown too briefly to
//! count, pauses with no hand, a brief fist, a fist held long enough to cancel, a pose of the
//! wrong kind, an absence long enough to time out). The same seed gives the same script.
//!
//! The operator only decides *what is shown when*; turning that into frames is the
//! synthetic renderer's job, and reading the frames is the real recogniser's.

use std::cell::Cell;
use std::path::PathBuf;
use std::rc::Rc;

use hrc_core::planner::{Planner, PlannerEvent, Target};
use hrc_core::pose::{Pose, PoseKind};
use hrc_core::protocol::{Event as ProtocolEvent, Phase, PromptKind};
use hrc_core::recognizer::Recognizer;
use hrc_core::servo::control_table::xm430;
use hrc_core::servo::sim::{SimBus, SimConfig};
use hrc_core::servo::HardwareError;
use hrc_core::synth::{self, Difficulty, SceneSpec};
use hrc_core::time::Millis;
use serde::{Deserialize, Serialize};

use crate::background::{
    self, capture_reference, load_for_run, use_background, Capture, CaptureOptions,
    LoadedReference, INSTRUCTION as BACKGROUND_INSTRUCTION,
};
use crate::calibrate::{
    calibrate_on_palm, report, use_skin_calibration, PalmCalibration, PalmOptions, INSTRUCTION,
};
use crate::config::StationConfig;
use crate::driver::Driver;
use crate::inspection_log::InspectionLog;
use crate::serial::{Port, PortError, SerialPort};
use crate::station::{
    make_recognizer, run_loop, ArmIds, Clock, DriverArm, FrameRef, FrameSource, LoopSetup,
    SimClock, StationError, Summary, WallClock,
};

/// A small deterministic generator (SplitMix64): the simulation must be reproducible from
/// its seed, on every platform, without a dependency.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator with this seed.
    #[must_use]
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `lo..hi` (`lo` when the range is empty).
    pub fn range(&mut self, lo: u64, hi: u64) -> u64 {
        if hi <= lo {
            return lo;
        }
        lo + self.next_u64() % (hi - lo)
    }

    /// Fisher–Yates shuffle.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = usize::try_from(self.range(0, i as u64 + 1)).unwrap_or(0);
            items.swap(i, j);
        }
    }
}

/// What the operator's hand shows at one moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Shown {
    /// No hand in view.
    NoHand,
    /// A pose.
    Pose(Pose),
    /// A closed fist.
    Fist,
}

/// What the station asks the operator for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Ask {
    /// The quality rank.
    Rank,
    /// The material.
    Material,
}

/// A deliberate imperfection in how the operator answers one phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Quirk {
    /// A clean answer.
    Clean,
    /// The twin of the pose meant, shown for a fraction of the hold time first.
    BriefWrongPose,
    /// No hand for longer than the protocol's gap tolerance first.
    Pause,
    /// A fist for less than the cancel time first.
    BriefFist,
    /// A fist held past the cancel time: the station starts the answer again.
    CancelFist,
    /// A pose of the other kind held past the hold time first (the station says so).
    WrongKind,
    /// No hand until the phase times out and the station re-prompts.
    Absent,
}

/// The protocol timings the operator's behaviour is scaled to, ms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OperatorTiming {
    /// How long a pose must be held to count.
    pub hold_ms: u64,
    /// Longest gap that does not break a hold.
    pub max_gap_ms: u64,
    /// How long a fist must be held to cancel.
    pub fist_cancel_ms: u64,
    /// Time per phase before a re-prompt.
    pub phase_timeout_ms: u64,
}

/// One cycle of the script: the answer meant, and how each phase is answered the first time
/// it is asked (later asks of the same cycle are answered cleanly).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CyclePlan {
    /// The rank meant.
    pub rank: Pose,
    /// The material meant.
    pub material: Pose,
    /// How the rank is first answered.
    pub rank_quirk: Quirk,
    /// How the material is first answered.
    pub material_quirk: Quirk,
}

const RANKS: [Pose; 5] = Pose::RANKS;
const MATERIALS: [Pose; 9] = Pose::MATERIALS;
const QUIRK_DECK: [Quirk; 10] = [
    Quirk::Clean,
    Quirk::Clean,
    Quirk::Clean,
    Quirk::Clean,
    Quirk::BriefWrongPose,
    Quirk::Pause,
    Quirk::BriefFist,
    Quirk::CancelFist,
    Quirk::WrongKind,
    Quirk::Absent,
];

/// Draws from a shuffled deck, reshuffling a fresh copy when it runs out, so every item
/// turns up once per pass through the deck.
fn deal<T: Copy>(rng: &mut SplitMix64, deck: &[T], n: usize) -> Vec<T> {
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let mut pass = deck.to_vec();
        rng.shuffle(&mut pass);
        out.extend(pass);
    }
    out.truncate(n);
    out
}

/// The script for `cycles` cycles. Ranks and materials are dealt from shuffled decks, so any
/// 5 consecutive cycles (aligned) use every rank and any 9 every material; quirks likewise.
#[must_use]
pub fn plan(seed: u64, cycles: usize) -> Vec<CyclePlan> {
    // One stream per deck, so the plan for n cycles is the start of the plan for more.
    let ranks = deal(&mut SplitMix64::new(seed ^ 0x52414E4B), &RANKS, cycles);
    let materials = deal(&mut SplitMix64::new(seed ^ 0x4D415445), &MATERIALS, cycles);
    let quirks = deal(
        &mut SplitMix64::new(seed ^ 0x5155524B),
        &QUIRK_DECK,
        cycles * 2,
    );
    (0..cycles)
        .map(|i| CyclePlan {
            rank: ranks[i],
            material: materials[i],
            rank_quirk: quirks[2 * i],
            material_quirk: quirks[2 * i + 1],
        })
        .collect()
}

/// A stretch of time in which the hand shows one thing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Segment {
    until: Millis,
    shown: Shown,
    /// Which presentation this is: a new one puts the hand somewhere else (a new scene).
    scene: u32,
}

/// The operator's reaction time to what the station shows, ms.
const REACTION_MS: u64 = 250;

/// How long the operator holds up the palm for calibration before presenting it again, ms.
const PALM_PRESENTATION_MS: u64 = 3000;

/// The synthetic operator: call [`Operator::on_prompt`] when the station asks, feed it the
/// station's display events, and call [`Operator::shown`] for each frame.
///
/// Like a real operator it watches the display: when the station shows it holding a pose
/// other than the one meant, or nothing happens for a while, it pulls the hand away and
/// presents it again (a *correction*); when a wrong rank was taken anyway, it cancels with a
/// fist. A wrong material cannot be taken back: that would be filed, and is reported.
#[derive(Debug, Clone)]
pub struct Operator {
    plans: Vec<CyclePlan>,
    cycle: usize,
    timing: OperatorTiming,
    rng: SplitMix64,
    /// Quirks are used once per phase per cycle.
    rank_quirk_used: bool,
    material_quirk_used: bool,
    /// What the station is asking for, as far as the operator knows.
    asking: Option<Ask>,
    /// A fist to take back a wrong rank is under way: the material prompt is ignored.
    cancelling: bool,
    /// Presentations so far (scene ids).
    scene: u32,
    /// Misreads corrected per cycle.
    corrections: Vec<u32>,
    /// What is shown from now on, in order; NoHand after the last segment.
    timeline: Vec<Segment>,
}

impl Operator {
    /// An operator following `plans`.
    #[must_use]
    pub fn new(plans: Vec<CyclePlan>, timing: OperatorTiming, seed: u64) -> Operator {
        let n = plans.len();
        Operator {
            plans,
            cycle: 0,
            timing,
            // A stream independent of the plan's, so the plan of a seed does not change
            // when the reaction model does.
            rng: SplitMix64::new(seed ^ 0x5EED_0F0B_E7A7_0B00),
            rank_quirk_used: false,
            material_quirk_used: false,
            asking: None,
            cancelling: false,
            scene: 0,
            corrections: vec![0; n],
            timeline: Vec::new(),
        }
    }

    /// The plan of the current cycle, if any is left.
    #[must_use]
    pub fn current(&self) -> Option<&CyclePlan> {
        self.plans.get(self.cycle)
    }

    /// The plan of cycle `index` (0-based).
    #[must_use]
    pub fn plan_of(&self, index: usize) -> Option<&CyclePlan> {
        self.plans.get(index)
    }

    /// Index of the current cycle (0-based).
    #[must_use]
    pub fn cycle_index(&self) -> usize {
        self.cycle
    }

    /// Misreads corrected in cycle `index`.
    #[must_use]
    pub fn corrections(&self, index: usize) -> u32 {
        self.corrections.get(index).copied().unwrap_or(0)
    }

    /// Cycle `index` (0-based) begins.
    pub fn begin_cycle(&mut self, index: usize) {
        self.cycle = index;
        self.rank_quirk_used = false;
        self.material_quirk_used = false;
        self.asking = None;
        self.cancelling = false;
        self.timeline.clear();
    }

    /// The current cycle is over: the next one begins.
    pub fn next_cycle(&mut self) {
        self.begin_cycle(self.cycle + 1);
    }

    fn target(&self, ask: Ask) -> Option<Pose> {
        self.current().map(|p| match ask {
            Ask::Rank => p.rank,
            Ask::Material => p.material,
        })
    }

    fn count_correction(&mut self) {
        if let Some(c) = self.corrections.get_mut(self.cycle) {
            *c += 1;
        }
    }

    fn push(&mut self, at: &mut Millis, ms: u64, shown: Shown) {
        *at = at.plus(ms);
        self.timeline.push(Segment {
            until: *at,
            shown,
            scene: self.scene,
        });
    }

    /// Hand down, then up again somewhere else showing `target`.
    fn represent(&mut self, now: Millis, keep_ms: u64, target: Pose) {
        let current = self.shown(now);
        self.timeline.clear();
        let mut at = now;
        if keep_ms > 0 {
            self.push(&mut at, keep_ms, current);
        }
        self.push(&mut at, self.timing.max_gap_ms * 3, Shown::NoHand);
        self.scene += 1;
        self.push(&mut at, self.timing.hold_ms * 3, Shown::Pose(target));
    }

    /// The station asks for `ask` at `now`: the operator plans what to show.
    pub fn on_prompt(&mut self, now: Millis, ask: Ask) {
        if self.cancelling && ask == Ask::Material {
            return;
        }
        self.cancelling = false;
        self.asking = Some(ask);
        let Some(plan) = self.current().copied() else {
            self.timeline.clear();
            return;
        };
        let (target, quirk) = match ask {
            Ask::Rank => {
                let q = if self.rank_quirk_used {
                    Quirk::Clean
                } else {
                    plan.rank_quirk
                };
                self.rank_quirk_used = true;
                (plan.rank, q)
            }
            Ask::Material => {
                let q = if self.material_quirk_used {
                    Quirk::Clean
                } else {
                    plan.material_quirk
                };
                self.material_quirk_used = true;
                (plan.material, q)
            }
        };
        let t = self.timing;
        let mut at = now;
        self.timeline.clear();
        self.scene += 1;
        // Reaction time: the hand comes up a moment after the prompt.
        let reaction = self.rng.range(250, 600);
        self.push(&mut at, reaction, Shown::NoHand);
        match quirk {
            Quirk::Clean => {}
            Quirk::BriefWrongPose => {
                // A third of the hold: never long enough to count.
                self.push(&mut at, t.hold_ms / 3, Shown::Pose(target.info().twin));
            }
            Quirk::Pause => {
                let pause = t.max_gap_ms * 4 + self.rng.range(0, 500);
                self.push(&mut at, pause, Shown::NoHand);
            }
            Quirk::BriefFist => self.push(&mut at, t.fist_cancel_ms / 3, Shown::Fist),
            Quirk::CancelFist => {
                // Held past the cancel time; then the hand drops and the operator waits for
                // the station to ask again (the new prompt replaces this timeline).
                self.push(&mut at, t.fist_cancel_ms + 400, Shown::Fist);
                return;
            }
            Quirk::WrongKind => {
                let other = other_kind(target, &mut self.rng);
                self.push(&mut at, t.hold_ms + 400, Shown::Pose(other));
                self.push(&mut at, t.max_gap_ms * 3, Shown::NoHand);
            }
            Quirk::Absent => {
                // Away until the re-prompt replaces this timeline.
                self.push(&mut at, t.phase_timeout_ms * 2, Shown::NoHand);
                self.asking = None;
                return;
            }
        }
        // The answer, held well past the hold time.
        self.push(&mut at, t.hold_ms * 3, Shown::Pose(target));
    }

    /// The station's display shows it holding (or refusing as the wrong kind) `read` while
    /// the operator's hand is up: if that is not the answer meant, the hand goes down and
    /// comes up again with the answer (whatever the hand was doing: answering, a deliberate
    /// slip, or a fist).
    pub fn on_reading_shown(&mut self, now: Millis, read: Pose) {
        let Some(ask) = self.asking else { return };
        let Some(target) = self.target(ask) else {
            return;
        };
        if read == target || self.shown(now) == Shown::NoHand {
            return;
        }
        // Already pulling the hand away, within a reaction time? (A later planned pause
        // does not count: the misread would be accepted before it comes.)
        let mut upcoming = self.timeline.iter().filter(|s| s.until > now);
        let (current, next) = (upcoming.next(), upcoming.next());
        let pulling_away = match (current, next) {
            (Some(c), _) if c.shown == Shown::NoHand => true,
            (Some(c), Some(n)) => c.until <= now.plus(REACTION_MS) && n.shown == Shown::NoHand,
            _ => false,
        };
        if pulling_away {
            return;
        }
        self.count_correction();
        self.represent(now, REACTION_MS, target);
    }

    /// The station took `pose` for `ask`.
    pub fn on_accepted(&mut self, now: Millis, ask: Ask, pose: Pose) {
        self.asking = None;
        if ask == Ask::Rank && self.target(Ask::Rank).is_some_and(|t| t != pose) {
            // The wrong rank was taken: cancel it with a fist, then answer again.
            self.count_correction();
            self.timeline.clear();
            let mut at = now;
            self.push(&mut at, REACTION_MS, Shown::NoHand);
            self.push(&mut at, self.timing.fist_cancel_ms + 400, Shown::Fist);
            self.cancelling = true;
        }
    }

    /// The answer ended (result or unresolved): the hand goes down.
    pub fn on_answer_over(&mut self, now: Millis) {
        self.asking = None;
        self.cancelling = false;
        self.lower_hand(now);
    }

    /// The hand goes down, whatever it was showing.
    pub fn lower_hand(&mut self, now: Millis) {
        self.timeline.retain(|s| s.until <= now);
    }

    /// The station asks for an open palm to calibrate on, until `until`: after a reaction
    /// time the operator holds one up, and if it has not been taken after a while lowers
    /// the hand and presents it again somewhere else.
    pub fn show_open_palm(&mut self, now: Millis, until: Millis) {
        self.timeline.clear();
        let mut at = now;
        self.push(&mut at, REACTION_MS, Shown::NoHand);
        while at < until {
            self.scene += 1;
            self.push(&mut at, PALM_PRESENTATION_MS, Shown::Pose(Pose::M5));
            self.push(&mut at, self.timing.max_gap_ms * 3, Shown::NoHand);
        }
    }

    /// Time passes: an operator whose answer has not been taken after showing it for a while
    /// presents it again.
    pub fn tick(&mut self, now: Millis) {
        let ask = match (self.asking, self.cancelling) {
            (Some(ask), _) => ask,
            (None, true) => Ask::Rank,
            (None, false) => return,
        };
        let Some(target) = self.target(ask) else {
            return;
        };
        let ended = self.timeline.last().is_none_or(|s| s.until <= now);
        if !ended {
            return;
        }
        self.count_correction();
        if self.cancelling {
            // The fist did not take: try it again.
            let mut at = now;
            self.push(&mut at, self.timing.max_gap_ms * 3, Shown::NoHand);
            self.push(&mut at, self.timing.fist_cancel_ms + 400, Shown::Fist);
        } else {
            self.represent(now, 0, target);
        }
    }

    /// What the hand shows at `now`.
    #[must_use]
    pub fn shown(&self, now: Millis) -> Shown {
        self.shown_scene(now).0
    }

    /// What the hand shows at `now` and in which presentation.
    #[must_use]
    pub fn shown_scene(&self, now: Millis) -> (Shown, u32) {
        self.timeline
            .iter()
            .find(|s| now < s.until)
            .map_or((Shown::NoHand, self.scene), |s| (s.shown, s.scene))
    }
}

/// A pose of the other kind than `p`.
fn other_kind(p: Pose, rng: &mut SplitMix64) -> Pose {
    let pool: &[Pose] = match p.kind() {
        PoseKind::Rank => &MATERIALS,
        PoseKind::Material => &RANKS,
    };
    let i = usize::try_from(rng.range(0, pool.len() as u64)).unwrap_or(0);
    pool.get(i).copied().unwrap_or(Pose::M5)
}

/// What goes wrong in a simulated fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum FaultKind {
    /// The e-stop is pressed.
    EStop,
    /// The bus cable is pulled: the port fails from then on.
    Disconnect,
    /// A servo reports an overload (Hardware Error Status bit 5, Alert bit).
    ServoAlert {
        /// Servo ID.
        id: u8,
    },
}

/// When a simulated fault strikes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum FaultWhen {
    /// During the material prompt: the rank is accepted, the answer is not complete.
    MaterialPrompt,
    /// During the move to the place, after the result was confirmed and logged.
    PlaceMove,
}

/// A fault the simulation injects, to show the station ends safe: `after_ms` after the
/// first `when` in a cycle numbered `from_cycle` or later.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimFault {
    /// What goes wrong.
    pub kind: FaultKind,
    /// Earliest cycle (1-based).
    pub from_cycle: u32,
    /// The moment it is tied to.
    pub when: FaultWhen,
    /// Delay after that moment, ms.
    pub after_ms: u64,
}

/// Switches the simulation's faults flip: shared by the frame source (which knows when) and
/// the port and loop (which act).
#[derive(Debug, Clone, Default)]
pub struct FaultSwitches {
    /// The e-stop button (read by the loop).
    pub estop: Rc<Cell<bool>>,
    /// The bus cable is out (read by [`SimTimePort`]).
    pub disconnected: Rc<Cell<bool>>,
    /// A servo to give an overload at the next bus write (read by [`SimTimePort`]).
    pub alert: Rc<Cell<Option<u8>>>,
    /// Replies to lose on the wire, one per request that gets any (read by [`SimTimePort`]).
    pub lost_replies: Rc<Cell<u32>>,
}

/// The simulated servo bus as a [`Port`] on simulated time: writes are answered at the
/// simulation's now, and a read with nothing pending returns at once (a silent bus), so the
/// real [`crate::driver::Driver`] runs unchanged without waiting on the wall clock.
pub struct SimTimePort {
    bus: SimBus,
    clock: SimClock,
    pending: Vec<u8>,
    switches: FaultSwitches,
}

impl SimTimePort {
    pub fn new(bus: SimBus, clock: SimClock, switches: FaultSwitches) -> SimTimePort {
        SimTimePort {
            bus,
            clock,
            pending: Vec::new(),
            switches,
        }
    }

    fn now(&self) -> Millis {
        self.clock.now()
    }

    fn gone(&self) -> Result<(), PortError> {
        if self.switches.disconnected.get() {
            return Err(PortError::Disconnected {
                path: self.name(),
                reason: std::io::Error::from_raw_os_error(libc::EIO),
            });
        }
        Ok(())
    }

    pub fn bus(&self) -> &SimBus {
        &self.bus
    }
}

impl Port for SimTimePort {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), PortError> {
        self.gone()?;
        if let Some(id) = self.switches.alert.take() {
            self.bus.inject(id, HardwareError(0x20));
        }
        let now = self.now();
        let before = self.pending.len();
        self.bus.handle(now, bytes, &mut self.pending);
        let lose = self.switches.lost_replies.get();
        if lose > 0 && self.pending.len() > before {
            self.switches.lost_replies.set(lose - 1);
            self.pending.truncate(before);
        }
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], _deadline: std::time::Instant) -> Result<usize, PortError> {
        self.gone()?;
        if self.pending.is_empty() {
            let now = self.now();
            self.bus.advance(now);
            return Ok(0);
        }
        let n = buf.len().min(self.pending.len());
        if let (Some(dst), Some(src)) = (buf.get_mut(..n), self.pending.get(..n)) {
            dst.copy_from_slice(src);
        }
        self.pending.drain(..n);
        Ok(n)
    }

    fn discard_input(&mut self) -> Result<(), PortError> {
        self.pending.clear();
        Ok(())
    }

    fn baud(&self) -> u32 {
        1_000_000
    }

    fn latency_margin(&self) -> std::time::Duration {
        std::time::Duration::from_millis(2)
    }

    fn name(&self) -> String {
        "simulated servo bus".to_owned()
    }
}

/// How the synthetic camera renders the operator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraSim {
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Frames per second (simulated).
    pub fps: u32,
    /// How hard the scenes are.
    pub difficulty: Difficulty,
}

impl Default for CameraSim {
    fn default() -> Self {
        CameraSim {
            width: 320,
            height: 240,
            fps: 20,
            difficulty: Difficulty::Clean,
        }
    }
}

fn mix(seed: u64, a: u64, b: u64) -> u64 {
    let mut r = SplitMix64::new(seed ^ a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.rotate_left(32));
    r.next_u64()
}

/// The synthetic operator in front of a synthetic camera: renders what the operator shows
/// with `hrc_core::synth`, and flips the fault switches at the planned moment.
pub struct SynthSource {
    operator: Operator,
    camera: CameraSim,
    seed: u64,
    /// The run's room, drawn once: its walls, doors and furniture, its light, the camera's
    /// blur, noise level and chroma subsampling, and the operator's skin tone are the same
    /// in every scene (what a skin calibration or a reference of the empty room taken at
    /// the start relies on). The hand's place, pose and sleeve, the people and other hands
    /// in view, and each frame's sensor noise change from scene to scene.
    room: SceneSpec,
    /// Show the empty room (no hand, no people) instead of the operator.
    empty_room: bool,
    /// From this time on the room's light level is multiplied by the factor.
    light_change: Option<(Millis, f32)>,
    buf: Vec<u8>,
    cache: Option<((usize, u32, Shown), SceneSpec)>,
    frame_no: u64,
    fault: Option<SimFault>,
    fault_at: Option<Millis>,
    switches: FaultSwitches,
}

impl SynthSource {
    pub fn new(
        operator: Operator,
        camera: CameraSim,
        seed: u64,
        fault: Option<SimFault>,
        switches: FaultSwitches,
    ) -> SynthSource {
        // One operator in one room: one scene's room, light and skin drawn for the run.
        let room = SceneSpec::sample(
            mix(seed, u64::MAX, 0),
            Some(Pose::M5),
            camera.width,
            camera.height,
            camera.difficulty,
        );
        SynthSource {
            operator,
            camera,
            seed,
            room,
            empty_room: false,
            light_change: None,
            buf: Vec::new(),
            cache: None,
            frame_no: 0,
            fault,
            fault_at: None,
            switches,
        }
    }

    fn spec_for(&mut self, shown: Shown, scene: u32) -> SceneSpec {
        let cycle = self.operator.cycle_index();
        let key = (cycle, scene, shown);
        if let Some((k, spec)) = &self.cache {
            if *k == key {
                return spec.clone();
            }
        }
        let target = self.operator.current().map_or(Pose::M5, |p| p.rank);
        let scene_seed = mix(self.seed, cycle as u64, u64::from(scene));
        let (w, h, d) = (
            self.camera.width,
            self.camera.height,
            self.camera.difficulty,
        );
        let mut spec = match shown {
            Shown::Pose(p) => SceneSpec::sample(scene_seed, Some(p), w, h, d),
            Shown::Fist => SceneSpec::sample(scene_seed, None, w, h, d),
            Shown::NoHand => {
                // The same room with the hand out of view.
                let mut s = SceneSpec::sample(scene_seed, Some(target), w, h, d);
                s.centre = (-10.0 * w as f32, -10.0 * h as f32);
                s
            }
        };
        let room = &self.room;
        (spec.skin, spec.light) = (room.skin, room.light);
        (spec.blur_px, spec.noise_sigma, spec.chroma_subsample) =
            (room.blur_px, room.noise_sigma, room.chroma_subsample);
        // The walls and furniture stay; people and other hands come and go. (Walls and
        // furniture are drawn without regard to the hand, so any of them may be behind it.)
        spec.clutter.wall = room.clutter.wall;
        spec.clutter.blocks.clone_from(&room.clutter.blocks);
        self.cache = Some((key, spec.clone()));
        spec
    }

    /// With `true`, the camera shows the run's room empty, as for the reference of the empty
    /// scene: no hand and no people (fresh sensor noise in every frame); with `false`, the
    /// operator again.
    pub fn show_empty_room(&mut self, empty: bool) {
        self.empty_room = empty;
    }

    /// From `at` on, the room's light level is multiplied by `factor` (a lamp switched off,
    /// a cloud): what makes a reference of the empty scene stale.
    pub fn change_light_at(&mut self, at: Millis, factor: f32) {
        self.light_change = Some((at, factor));
    }

    /// The run's room (walls, furniture, light, camera, skin).
    #[must_use]
    pub fn room(&self) -> &SceneSpec {
        &self.room
    }

    /// Starts the fault's countdown at the first matching moment.
    fn arm_fault(&mut self, now: Millis, cycle: u32, when: FaultWhen, matches: bool) {
        if let Some(f) = self.fault {
            if matches && self.fault_at.is_none() && f.when == when && cycle >= f.from_cycle {
                self.fault_at = Some(now.plus(f.after_ms));
            }
        }
    }

    fn check_fault(&mut self, now: Millis) {
        let (Some(fault), Some(at)) = (self.fault, self.fault_at) else {
            return;
        };
        if now < at {
            return;
        }
        match fault.kind {
            FaultKind::EStop => self.switches.estop.set(true),
            FaultKind::Disconnect => self.switches.disconnected.set(true),
            FaultKind::ServoAlert { id } => self.switches.alert.set(Some(id)),
        }
        self.fault = None;
        self.fault_at = None;
    }
}

impl FrameSource for SynthSource {
    fn next_frame(
        &mut self,
        now: Millis,
        want: bool,
    ) -> Result<Option<FrameRef<'_>>, StationError> {
        self.check_fault(now);
        self.operator.tick(now);
        self.frame_no += 1;
        if !want {
            return Ok(None);
        }
        let mut spec = if self.empty_room {
            self.room.clone()
        } else {
            let (shown, scene) = self.operator.shown_scene(now);
            self.spec_for(shown, scene)
        };
        // Fresh sensor noise in every frame.
        spec.seed = mix(self.seed, 0xF4A3, self.frame_no);
        if let Some((at, factor)) = self.light_change {
            if now >= at {
                spec.light.level *= factor;
            }
        }
        let (w, h) = spec.effective_size();
        if self.empty_room {
            synth::render_background(&spec, &mut self.buf);
        } else {
            synth::render(&spec, &mut self.buf);
        }
        Ok(Some(FrameRef {
            data: &self.buf,
            width: w,
            height: h,
        }))
    }

    fn frame_interval_ms(&self) -> u64 {
        1000 / u64::from(self.camera.fps.max(1))
    }

    fn on_event(&mut self, now: Millis, event: &PlannerEvent) {
        match event {
            PlannerEvent::Moving {
                cycle,
                target: Target::PlaceApproach { .. },
                ..
            } => self.arm_fault(now, *cycle, FaultWhen::PlaceMove, true),
            PlannerEvent::CycleStarted { cycle } => {
                self.operator
                    .begin_cycle(usize::try_from(cycle.saturating_sub(1)).unwrap_or(0));
            }
            PlannerEvent::Protocol { cycle, event } => match event {
                ProtocolEvent::Prompt(kind) => {
                    let ask = match kind {
                        PromptKind::ShowRank => Ask::Rank,
                        _ => Ask::Material,
                    };
                    self.arm_fault(now, *cycle, FaultWhen::MaterialPrompt, ask == Ask::Material);
                    self.operator.on_prompt(now, ask);
                }
                ProtocolEvent::Holding { pose, .. } => self.operator.on_reading_shown(now, *pose),
                ProtocolEvent::WrongKind { got, .. } => self.operator.on_reading_shown(now, *got),
                ProtocolEvent::Accepted { phase, pose } => {
                    let ask = match phase {
                        Phase::Rank => Ask::Rank,
                        _ => Ask::Material,
                    };
                    self.operator.on_accepted(now, ask, *pose);
                }
                ProtocolEvent::Result { .. } | ProtocolEvent::Unresolved { .. } => {
                    self.operator.on_answer_over(now);
                }
                _ => {}
            },
            _ => {}
        }
    }

    fn intended(&self, cycle: u32) -> Option<(Pose, Pose)> {
        let i = usize::try_from(cycle.checked_sub(1)?).ok()?;
        self.operator.plan_of(i).map(|p| (p.rank, p.material))
    }

    fn corrections(&self, cycle: u32) -> u32 {
        cycle
            .checked_sub(1)
            .and_then(|c| usize::try_from(c).ok())
            .map_or(0, |i| self.operator.corrections(i))
    }
}

/// Everything `hrc-station sim` takes.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Cycles to run.
    pub cycles: u32,
    /// Seed of the operator's script and the scenes.
    pub seed: u64,
    /// The inspection log to append to.
    pub log: PathBuf,
    /// The station configuration (layout, protocol, recogniser, bus IDs).
    pub config: StationConfig,
    /// The synthetic camera.
    pub camera: CameraSim,
    /// A fault to inject.
    pub fault: Option<SimFault>,
    /// Print every event and reading change.
    pub verbose: bool,
    /// Drive the servos on this serial port (the real arm, or `sim-bus --pty`) on the wall
    /// clock instead of the in-process bus on simulated time.
    pub bus: Option<PathBuf>,
    /// Skin calibration file (overrides `[skin] calibration` of the config).
    pub skin_calibration: Option<PathBuf>,
    /// Before the first cycle, calibrate the skin model on the synthetic operator's open
    /// palm, as `hrc-station calibrate` does on the camera (instead of loading a file).
    pub calibrate: bool,
    /// The reference frame of the empty scene.
    pub background: SimBackground,
    /// At this simulated time, ms, the room's light level drops to [`LIGHT_CHANGE_FACTOR`]
    /// of what it was (to see a reference go stale).
    pub light_change_ms: Option<u64>,
}

/// What the simulated station's light level is multiplied by at
/// [`SimOptions::light_change_ms`]: a lamp switched off.
pub const LIGHT_CHANGE_FACTOR: f32 = 0.6;

/// Where `sim` gets its reference frame of the empty scene.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum SimBackground {
    /// None: frames are read on colour alone.
    #[default]
    None,
    /// This PNG (from `hrc-station background`, or saved from a simulated room).
    File(PathBuf),
    /// Taken before the first cycle from the simulated room, empty, with the routine of
    /// `hrc-station background`.
    Capture,
}

/// What a simulation run did, beyond the loop's summary.
#[derive(Debug, Clone)]
pub struct SimReport {
    /// The loop's summary.
    pub summary: Summary,
    /// Simulated time the run took, ms.
    pub sim_ms: u64,
    /// Present Position of servos 11–15 at the end, ticks.
    pub final_ticks: Vec<i32>,
    /// Whether every servo still had torque at the end (a held object is not dropped).
    pub torque_on: bool,
    /// The calibration taken with [`SimOptions::calibrate`].
    pub calibration: Option<PalmCalibration>,
    /// The reference taken with [`SimBackground::Capture`].
    pub background: Option<Capture>,
}

/// `sim --calibrate`: the synthetic operator is asked for an open palm and the station's
/// calibration routine reads it from the operator's frames, on the loop's clock.
fn calibrate_in_sim<C: Clock>(
    source: &mut SynthSource,
    clock: &mut C,
    recognizer: &mut Recognizer,
    out: &mut dyn std::io::Write,
) -> Result<PalmCalibration, StationError> {
    let opts = PalmOptions::default();
    let _ = writeln!(
        out,
        "skin calibration: the operator is asked to {INSTRUCTION}"
    );
    let now = clock.now();
    source
        .operator
        .show_open_palm(now, now.plus(opts.timeout_ms));
    let cal = calibrate_on_palm(source, clock, recognizer, &opts)?;
    source.operator.lower_hand(clock.now());
    report(out, &cal);
    Ok(cal)
}

/// `sim --background`: the camera shows the run's room with nobody in it, and the routine
/// of `hrc-station background` takes the reference from it, on the loop's clock.
fn background_in_sim<C: Clock>(
    source: &mut SynthSource,
    clock: &mut C,
    opts: &CaptureOptions,
    out: &mut dyn std::io::Write,
) -> Result<Capture, StationError> {
    let _ = writeln!(
        out,
        "reference of the empty scene: the room is cleared ({BACKGROUND_INSTRUCTION})"
    );
    source.show_empty_room(true);
    let cap = capture_reference(source, clock, opts);
    source.show_empty_room(false);
    let cap = cap?;
    background::report(out, &cap);
    Ok(cap)
}

/// Runs the whole station with no hardware: the planner drives the simulated servo bus
/// through the real driver, the synthetic operator's frames go through the real recogniser,
/// all on simulated time. Deterministic for a seed.
///
/// # Errors
/// A bad layout, servos missing, or a log that cannot be opened.
pub fn run_sim(opts: &SimOptions, out: &mut dyn std::io::Write) -> Result<SimReport, StationError> {
    let cfg = &opts.config;
    let planner_cfg = cfg.planner_config();
    let ids = ArmIds {
        joints: cfg.bus.joint_ids,
        gripper: cfg.bus.gripper_id,
    };
    let timing = OperatorTiming {
        hold_ms: planner_cfg.protocol.hold_ms,
        max_gap_ms: planner_cfg.protocol.max_gap_ms,
        fist_cancel_ms: planner_cfg.protocol.fist_cancel_ms,
        phase_timeout_ms: planner_cfg.protocol.phase_timeout_ms,
    };
    let n = usize::try_from(opts.cycles).unwrap_or(0);
    let operator = Operator::new(plan(opts.seed, n), timing, opts.seed);
    let switches = FaultSwitches::default();
    let limits = planner_cfg.limits.clone();
    let profile = planner_cfg.drive_profile;
    let planner = Planner::new(planner_cfg, cfg.layout.clone())?;
    // A calibration file that cannot be used stops the run before anything starts.
    let mut recognizer = make_recognizer(cfg, None, out)?;
    if !opts.calibrate {
        use_skin_calibration(&mut recognizer, opts.skin_calibration.as_deref(), cfg, out)?;
    }
    let mut source = SynthSource::new(
        operator,
        opts.camera,
        opts.seed,
        opts.fault,
        switches.clone(),
    );
    if let Some(ms) = opts.light_change_ms {
        source.change_light_at(Millis(ms), LIGHT_CHANGE_FACTOR);
    }
    // A reference file is checked against the simulated camera's frames before the bus.
    // The config's `[camera] background` is a picture of the real cell, not of this room.
    if let Some(p) = &cfg.camera.background {
        let _ = writeln!(
            out,
            "(sim does not use [camera] background {}: it shows the real cell, not the \
             simulated room)",
            p.display()
        );
    }
    let frame_size = source.room().effective_size();
    match &opts.background {
        SimBackground::File(p) => {
            let loaded = load_for_run(Some(p))?;
            use_background(&mut recognizer, loaded.as_ref(), frame_size, out)?;
        }
        SimBackground::None => use_background(&mut recognizer, None, frame_size, out)?,
        _ => {}
    }
    // The servos: the in-process bus on simulated time, or a serial port on the wall clock.
    enum Arm {
        Sim(DriverArm<SimTimePort>, SimClock),
        Serial(DriverArm<SerialPort>, WallClock),
    }
    let mut arm = match &opts.bus {
        None => {
            let clock = SimClock::new(Millis(0));
            let bus = SimBus::new_at(SimConfig::with_ids(&ids.all()), Millis(0));
            let port = SimTimePort::new(bus, clock.clone(), switches.clone());
            let (arm, notes) = DriverArm::connect(Driver::new(port), ids, limits, profile)?;
            for n in notes {
                let _ = writeln!(out, "{n}");
            }
            Arm::Sim(arm, clock)
        }
        Some(path) => {
            let port = SerialPort::open(Some(path), cfg.bus.baud)
                .map_err(|e| StationError::Bus(e.to_string()))?;
            let (arm, notes) = DriverArm::connect(Driver::new(port), ids, limits, profile)?;
            for n in notes {
                let _ = writeln!(out, "{n}");
            }
            Arm::Serial(arm, WallClock::new())
        }
    };
    let (log, existing) = InspectionLog::open(&opts.log)?;
    for w in existing.warnings(&opts.log) {
        let _ = writeln!(out, "warning: {w}");
    }
    let background = if opts.background == SimBackground::Capture {
        let capture = CaptureOptions::default();
        let cap = match &mut arm {
            Arm::Sim(_, clock) => background_in_sim(&mut source, clock, &capture, out),
            Arm::Serial(_, clock) => background_in_sim(&mut source, clock, &capture, out),
        }?;
        let loaded = LoadedReference {
            path: None,
            reference: cap.reference.clone(),
        };
        use_background(&mut recognizer, Some(&loaded), frame_size, out)?;
        Some(cap)
    } else {
        None
    };
    let calibration = if opts.calibrate {
        Some(match &mut arm {
            Arm::Sim(_, clock) => calibrate_in_sim(&mut source, clock, &mut recognizer, out),
            Arm::Serial(_, clock) => calibrate_in_sim(&mut source, clock, &mut recognizer, out),
        }?)
    } else {
        None
    };
    let setup = LoopSetup {
        planner,
        recognizer,
        log,
        cycles: Some(opts.cycles),
        status_period_ms: cfg.timings.servo_poll_ms,
        out,
        wall_time: false,
        stop: None,
        estop: Some(switches.estop.clone()),
        verbose: opts.verbose,
    };
    let mut end = None;
    let (summary, sim_ms) = match arm {
        Arm::Sim(arm, clock) => {
            let summary = run_loop(setup, source, arm, clock.clone(), |arm| {
                // The simulated servos themselves, not what the bus last said.
                let bus = arm.driver_mut().port().bus();
                end = Some((
                    bus.servos()
                        .iter()
                        .map(|s| s.get(&xm430::PRESENT_POSITION))
                        .collect::<Vec<_>>(),
                    bus.servos().iter().all(|s| s.torque_enabled()),
                ));
            })?;
            (summary, clock.now().0)
        }
        Arm::Serial(arm, clock) => {
            let all = ids.all();
            let summary = run_loop(setup, source, arm, clock.clone(), |arm| {
                let s = arm.last_status();
                let mut ticks = s.present_ticks.to_vec();
                ticks.push(s.gripper_ticks);
                let torque = all.iter().all(|&id| {
                    arm.driver_mut()
                        .read_item(id, &xm430::TORQUE_ENABLE)
                        .is_ok_and(|t| t == 1)
                });
                end = Some((ticks, torque));
            })?;
            (summary, clock.now().0)
        }
    };
    let (final_ticks, torque_on) = end.unwrap_or_default();
    Ok(SimReport {
        summary,
        sim_ms,
        final_ticks,
        torque_on,
        calibration,
        background,
    })
}

/// `hrc-station sim`: the whole station cycle with no hardware.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// Number of inspection cycles.
    #[arg(long, default_value_t = 20)]
    cycles: u32,
    /// Seed of the synthetic operator (answers, misreads, scenes): same seed, same run.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Inspection log to append to.
    #[arg(long, default_value = "inspection-sim.jsonl")]
    log: PathBuf,
    /// Station configuration (layout, protocol, recogniser); built-in defaults without it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Synthetic camera frame rate.
    #[arg(long, default_value_t = 20)]
    fps: u32,
    /// Synthetic camera width.
    #[arg(long, default_value_t = 320)]
    width: u32,
    /// Synthetic camera height.
    #[arg(long, default_value_t = 240)]
    height: u32,
    /// Scene difficulty: clean, typical or hard.
    #[arg(long, default_value = "clean", value_parser = parse_difficulty)]
    difficulty: Difficulty,
    /// Inject a fault: estop:CYCLE, disconnect:CYCLE or alert@ID:CYCLE, 600 ms into the first
    /// material prompt from that cycle on; append :place for 600 ms into the move to a place.
    #[arg(long, value_parser = parse_fault)]
    fault: Option<SimFault>,
    /// Print every planner event and every change of reading, with its simulated time.
    #[arg(long, short)]
    verbose: bool,
    /// Drive real servos on this serial port, on the wall clock, with the synthetic operator
    /// (a dry run of the arm, or against `hrc-station sim-bus --pty`). Injected faults other
    /// than the e-stop need the in-process bus.
    #[arg(long)]
    bus: Option<PathBuf>,
    /// Skin calibration from `hrc-station calibrate` (default: [skin] calibration of the
    /// config, else the population skin prior).
    #[arg(long, value_name = "FILE", conflicts_with = "calibrate")]
    skin_calibration: Option<PathBuf>,
    /// Before the first cycle, calibrate the skin model on the synthetic operator's open
    /// palm with the routine of `hrc-station calibrate`.
    #[arg(long)]
    calibrate: bool,
    /// Read frames against a reference of the empty room: FILE (a PNG of the simulated
    /// camera's size), or with no FILE one taken before the first cycle from the simulated
    /// room, emptied, with the routine of `hrc-station background`.
    #[arg(long, value_name = "FILE", num_args = 0..=1)]
    background: Option<Option<PathBuf>>,
    /// At this simulated time the room's light dims (to see a reference go stale).
    #[arg(long, value_name = "SECONDS")]
    light_change: Option<u64>,
}

fn parse_difficulty(s: &str) -> Result<Difficulty, String> {
    match s {
        "clean" => Ok(Difficulty::Clean),
        "typical" => Ok(Difficulty::Typical),
        "hard" => Ok(Difficulty::Hard),
        _ => Err(format!("{s:?}: expected clean, typical or hard")),
    }
}

/// `KIND:CYCLE[:place]` with KIND `estop`, `disconnect` or `alert@ID`: the fault strikes
/// 600 ms into the first material prompt of cycle CYCLE or later, or with `:place` 600 ms
/// into the first move to a place.
///
/// # Errors
/// Text that is not of that form.
pub fn parse_fault(s: &str) -> Result<SimFault, String> {
    let bad = || {
        format!("{s:?}: expected estop:CYCLE, disconnect:CYCLE or alert@ID:CYCLE, optionally followed by :place")
    };
    let parts: Vec<&str> = s.split(':').collect();
    let kind = match parts.first().copied() {
        Some("estop") => FaultKind::EStop,
        Some("disconnect") => FaultKind::Disconnect,
        Some(k) if k.starts_with("alert@") => FaultKind::ServoAlert {
            id: k.trim_start_matches("alert@").parse().map_err(|_| bad())?,
        },
        _ => return Err(bad()),
    };
    let from_cycle = parts.get(1).and_then(|c| c.parse().ok()).ok_or_else(bad)?;
    let when = match parts.get(2).copied() {
        None => FaultWhen::MaterialPrompt,
        Some("place") => FaultWhen::PlaceMove,
        Some(_) => return Err(bad()),
    };
    if parts.len() > 3 {
        return Err(bad());
    }
    Ok(SimFault {
        kind,
        from_cycle,
        when,
        after_ms: 600,
    })
}

/// Runs `hrc-station sim` and prints each cycle and the summary.
///
/// # Errors
/// Start-up failures (config, layout, log).
pub fn cli(args: SimArgs) -> anyhow::Result<std::process::ExitCode> {
    use anyhow::Context;
    let config = match &args.config {
        Some(p) => StationConfig::load(p)?,
        None => StationConfig::from_toml(std::path::Path::new("(defaults)"), "")?,
    };
    let opts = SimOptions {
        cycles: args.cycles,
        seed: args.seed,
        log: args.log.clone(),
        config,
        camera: CameraSim {
            width: args.width,
            height: args.height,
            fps: args.fps,
            difficulty: args.difficulty,
        },
        fault: args.fault,
        verbose: args.verbose,
        bus: args.bus.clone(),
        skin_calibration: args.skin_calibration.clone(),
        calibrate: args.calibrate,
        background: match &args.background {
            None => SimBackground::None,
            Some(None) => SimBackground::Capture,
            Some(Some(p)) => SimBackground::File(p.clone()),
        },
        light_change_ms: args.light_change.map(|s| s.saturating_mul(1000)),
    };
    let started = std::time::Instant::now();
    let mut stdout = std::io::stdout();
    let report = run_sim(&opts, &mut stdout).context("simulation")?;
    println!("{}", report.summary);
    println!(
        "simulated {:.1} s in {:.1} s; log: {}",
        report.sim_ms as f64 / 1000.0,
        started.elapsed().as_secs_f64(),
        args.log.display()
    );
    let ok = report.summary.fault.is_none()
        && report.summary.mismatches() == 0
        && report.summary.cycles.len() == opts.cycles as usize;
    Ok(if ok {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::FAILURE
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TIMING: OperatorTiming = OperatorTiming {
        hold_ms: 800,
        max_gap_ms: 150,
        fist_cancel_ms: 1500,
        phase_timeout_ms: 15_000,
    };

    #[test]
    fn one_operator_in_one_room_for_the_whole_run() {
        let operator = Operator::new(plan(5, 4), TIMING, 5);
        let mut source = SynthSource::new(
            operator,
            CameraSim::default(),
            5,
            None,
            FaultSwitches::default(),
        );
        let a = source.spec_for(Shown::Pose(Pose::RB), 0);
        let b = source.spec_for(Shown::Pose(Pose::M3), 1);
        let c = source.spec_for(Shown::Fist, 2);
        for other in [&b, &c] {
            assert_eq!(other.skin, a.skin);
            assert_eq!(other.light, a.light);
            // The same walls, doors and furniture, seen by the same camera.
            assert_eq!(other.clutter.wall, a.clutter.wall);
            assert_eq!(other.clutter.blocks, a.clutter.blocks);
            assert_eq!(
                (other.blur_px, other.noise_sigma, other.chroma_subsample),
                (a.blur_px, a.noise_sigma, a.chroma_subsample)
            );
        }
        // The hand's place still differs.
        assert_ne!(a.centre, b.centre);
        // Another run is another operator.
        let mut other_run = SynthSource::new(
            Operator::new(plan(6, 4), TIMING, 6),
            CameraSim::default(),
            6,
            None,
            FaultSwitches::default(),
        );
        assert_ne!(other_run.spec_for(Shown::Pose(Pose::RB), 0).skin, a.skin);
    }

    #[test]
    fn the_empty_room_is_the_run_s_room_with_nobody_in_it_until_the_light_changes() {
        let camera = CameraSim {
            difficulty: Difficulty::Typical,
            ..CameraSim::default()
        };
        let operator = Operator::new(plan(5, 2), TIMING, 5);
        let mut source = SynthSource::new(operator, camera, 5, None, FaultSwitches::default());
        source.show_empty_room(true);
        let room = source.room().clone();
        let frame = |source: &mut SynthSource, t: u64| {
            let f = source.next_frame(Millis(t), true).unwrap().unwrap();
            (f.data.to_vec(), f.width, f.height)
        };
        let (a, w, h) = frame(&mut source, 0);
        let (b, _, _) = frame(&mut source, 50);
        assert_eq!((w, h), (320, 240));
        // Fresh noise, same room: close but not equal.
        assert_ne!(a, b);
        let mut expected = room.clone();
        expected.seed = mix(5, 0xF4A3, 1);
        let mut drawn = Vec::new();
        synth::render_background(&expected, &mut drawn);
        assert_eq!(a, drawn);
        // From the change on, the light is dimmer.
        source.change_light_at(Millis(1000), LIGHT_CHANGE_FACTOR);
        let (dim, _, _) = frame(&mut source, 1000);
        let mean = |v: &[u8]| v.iter().map(|&x| f64::from(x)).sum::<f64>() / v.len() as f64;
        assert!(mean(&dim) < 0.75 * mean(&b), "{} {}", mean(&dim), mean(&b));
    }

    #[test]
    fn the_same_seed_gives_the_same_plan() {
        assert_eq!(plan(7, 20), plan(7, 20));
        assert_ne!(plan(7, 20), plan(8, 20));
        assert_eq!(
            plan(7, 8)[..],
            plan(7, 20)[..8],
            "a shorter run is a prefix"
        );
    }

    #[test]
    fn twenty_cycles_cover_every_rank_material_and_quirk() {
        for seed in 0..50 {
            let p = plan(seed, 20);
            for r in RANKS {
                assert!(p.iter().any(|c| c.rank == r), "seed {seed}: {r:?}");
            }
            for m in MATERIALS {
                assert!(p.iter().any(|c| c.material == m), "seed {seed}: {m:?}");
            }
            for q in QUIRK_DECK {
                assert!(
                    p.iter().any(|c| c.rank_quirk == q || c.material_quirk == q),
                    "seed {seed}: {q:?}"
                );
            }
        }
    }

    fn sample(op: &Operator, from: u64, to: u64) -> Vec<Shown> {
        (from..to)
            .step_by(10)
            .map(|t| op.shown(Millis(t)))
            .collect()
    }

    fn longest_run(shown: &[Shown], what: Shown) -> u64 {
        let (mut best, mut run) = (0, 0);
        for s in shown {
            run = if *s == what { run + 10 } else { 0 };
            best = best.max(run);
        }
        best
    }

    fn plan_of(rank_quirk: Quirk, material_quirk: Quirk) -> Vec<CyclePlan> {
        vec![CyclePlan {
            rank: Pose::RB,
            material: Pose::M8,
            rank_quirk,
            material_quirk,
        }]
    }

    #[test]
    fn a_clean_answer_holds_the_pose_past_the_hold_time() {
        let mut op = Operator::new(plan_of(Quirk::Clean, Quirk::Clean), TIMING, 1);
        op.on_prompt(Millis(0), Ask::Rank);
        let s = sample(&op, 0, 5000);
        assert_eq!(s[0], Shown::NoHand, "a reaction time first");
        assert!(longest_run(&s, Shown::Pose(Pose::RB)) >= 2 * TIMING.hold_ms);
        op.on_prompt(Millis(5000), Ask::Material);
        let s = sample(&op, 5000, 10_000);
        assert!(longest_run(&s, Shown::Pose(Pose::M8)) >= 2 * TIMING.hold_ms);
    }

    #[test]
    fn a_brief_wrong_pose_is_too_short_to_count() {
        let mut op = Operator::new(plan_of(Quirk::BriefWrongPose, Quirk::Clean), TIMING, 1);
        op.on_prompt(Millis(0), Ask::Rank);
        let s = sample(&op, 0, 5000);
        let twin = Shown::Pose(Pose::RB.info().twin);
        let run = longest_run(&s, twin);
        assert!(run > 0 && run < TIMING.hold_ms, "{run}");
        // The quirk is used once: asked again, the answer is clean.
        op.on_prompt(Millis(5000), Ask::Rank);
        assert_eq!(longest_run(&sample(&op, 5000, 9000), twin), 0);
    }

    #[test]
    fn a_cancel_fist_lasts_past_the_cancel_time_and_a_brief_one_does_not() {
        let mut op = Operator::new(plan_of(Quirk::CancelFist, Quirk::BriefFist), TIMING, 1);
        op.on_prompt(Millis(0), Ask::Rank);
        let s = sample(&op, 0, 5000);
        assert!(longest_run(&s, Shown::Fist) > TIMING.fist_cancel_ms);
        assert_eq!(
            longest_run(&s, Shown::Pose(Pose::RB)),
            0,
            "waits for the re-prompt"
        );
        // The rank prompt that follows the cancel is answered.
        op.on_prompt(Millis(3000), Ask::Rank);
        assert!(longest_run(&sample(&op, 3000, 7000), Shown::Pose(Pose::RB)) > TIMING.hold_ms);

        let mut op = Operator::new(plan_of(Quirk::Clean, Quirk::BriefFist), TIMING, 1);
        op.on_prompt(Millis(5000), Ask::Material);
        let s = sample(&op, 5000, 10_000);
        let run = longest_run(&s, Shown::Fist);
        assert!(run > 0 && run < TIMING.fist_cancel_ms, "{run}");
    }

    #[test]
    fn wrong_kind_then_pause_then_absent() {
        let mut op = Operator::new(plan_of(Quirk::WrongKind, Quirk::Pause), TIMING, 1);
        op.on_prompt(Millis(0), Ask::Rank);
        let s = sample(&op, 0, 6000);
        let wrong: Vec<_> = s
            .iter()
            .filter_map(|x| match x {
                Shown::Pose(p) if p.kind() == PoseKind::Material => Some(*p),
                _ => None,
            })
            .collect();
        assert!(wrong.len() as u64 * 10 > TIMING.hold_ms);
        op.on_prompt(Millis(6000), Ask::Material);
        let s = sample(&op, 6000, 12_000);
        assert!(longest_run(&s, Shown::NoHand) > TIMING.max_gap_ms * 3);

        let mut op = Operator::new(plan_of(Quirk::Absent, Quirk::Clean), TIMING, 1);
        op.on_prompt(Millis(0), Ask::Rank);
        assert!(sample(&op, 0, 16_000).iter().all(|s| *s == Shown::NoHand));
    }

    #[test]
    fn a_misread_on_the_display_makes_the_operator_present_again() {
        let mut op = Operator::new(plan_of(Quirk::Clean, Quirk::Clean), TIMING, 1);
        op.on_prompt(Millis(0), Ask::Rank);
        let first_up = (0..2000)
            .step_by(10)
            .find(|&t| op.shown(Millis(t)) != Shown::NoHand)
            .unwrap();
        let (_, scene) = op.shown_scene(Millis(first_up));
        // The display says it holds 8 while RB is shown.
        op.on_reading_shown(Millis(first_up + 20), Pose::M8);
        assert_eq!(op.corrections(0), 1);
        // Still shown for the reaction time, then the hand goes down, then up in a new scene.
        assert_eq!(op.shown(Millis(first_up + 100)), Shown::Pose(Pose::RB));
        let s = sample(&op, first_up + 20, first_up + 3000);
        assert!(longest_run(&s, Shown::NoHand) > TIMING.max_gap_ms);
        let later = first_up + 20 + REACTION_MS + TIMING.max_gap_ms * 3 + 10;
        let (shown, new_scene) = op.shown_scene(Millis(later));
        assert_eq!(shown, Shown::Pose(Pose::RB));
        assert_ne!(new_scene, scene);
        // Reading it right needs no correction.
        op.on_reading_shown(Millis(later), Pose::RB);
        assert_eq!(op.corrections(0), 1);
    }

    #[test]
    fn a_wrong_rank_taken_is_cancelled_with_a_fist() {
        let mut op = Operator::new(plan_of(Quirk::Clean, Quirk::Clean), TIMING, 1);
        op.on_prompt(Millis(0), Ask::Rank);
        op.on_accepted(Millis(1500), Ask::Rank, Pose::RC);
        op.on_prompt(Millis(1500), Ask::Material);
        let s = sample(&op, 1500, 5000);
        assert!(longest_run(&s, Shown::Fist) > TIMING.fist_cancel_ms);
        assert!(
            !s.contains(&Shown::Pose(Pose::M8)),
            "no material before the cancel"
        );
        assert_eq!(op.corrections(0), 1);
        // A right rank taken needs nothing.
        let mut op = Operator::new(plan_of(Quirk::Clean, Quirk::Clean), TIMING, 1);
        op.on_prompt(Millis(0), Ask::Rank);
        op.on_accepted(Millis(1500), Ask::Rank, Pose::RB);
        op.on_prompt(Millis(1500), Ask::Material);
        assert!(longest_run(&sample(&op, 1500, 5000), Shown::Pose(Pose::M8)) > TIMING.hold_ms);
        assert_eq!(op.corrections(0), 0);
    }

    #[test]
    fn an_answer_not_taken_is_presented_again() {
        let mut op = Operator::new(plan_of(Quirk::Clean, Quirk::Clean), TIMING, 1);
        op.on_prompt(Millis(0), Ask::Rank);
        for t in (0..10_000).step_by(50) {
            op.tick(Millis(t));
        }
        assert!(op.corrections(0) >= 2, "{}", op.corrections(0));
        // Once the answer is over nothing more is shown.
        op.on_answer_over(Millis(10_000));
        op.tick(Millis(10_050));
        assert!(sample(&op, 10_100, 15_000)
            .iter()
            .all(|s| *s == Shown::NoHand));
    }

    #[test]
    fn no_plan_left_means_no_hand() {
        let mut op = Operator::new(plan_of(Quirk::Clean, Quirk::Clean), TIMING, 1);
        op.next_cycle();
        op.on_prompt(Millis(0), Ask::Rank);
        assert!(sample(&op, 0, 5000).iter().all(|s| *s == Shown::NoHand));
    }
}
