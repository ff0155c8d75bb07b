//! The scripted synthetic operator of `hrc-station sim`: for each cycle it means one
//! (rank, material) answer, and it reacts to the station's prompts by showing poses over
//! simulated time, with deliberate misreads on the way (a wrong pose shown too briefly to
//! count, pauses with no hand, a brief fist, a fist held long enough to cancel, a pose of the
//! wrong kind, an absence long enough to time out). The same seed gives the same script.
//!
//! The operator only decides *what is shown when*; turning that into frames is the
//! synthetic renderer's job ([`super::source`]), and reading the frames is the real
//! recogniser's.

use hrc_core::pose::{Pose, PoseKind};
use hrc_core::synth::rng::SplitMix64;
use hrc_core::time::Millis;
use serde::{Deserialize, Serialize};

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
        let reaction = self.rng.range_u64(250, 600);
        self.push(&mut at, reaction, Shown::NoHand);
        match quirk {
            Quirk::Clean => {}
            Quirk::BriefWrongPose => {
                // A third of the hold: never long enough to count.
                self.push(&mut at, t.hold_ms / 3, Shown::Pose(target.info().twin));
            }
            Quirk::Pause => {
                let pause = t.max_gap_ms * 4 + self.rng.range_u64(0, 500);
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
    let i = usize::try_from(rng.range_u64(0, pool.len() as u64)).unwrap_or(0);
    pool.get(i).copied().unwrap_or(Pose::M5)
}

/// The protocol timings the operator tests (here and in [`super::source`]) script against.
#[cfg(test)]
pub(crate) const TEST_TIMING: OperatorTiming = OperatorTiming {
    hold_ms: 800,
    max_gap_ms: 150,
    fist_cancel_ms: 1500,
    phase_timeout_ms: 15_000,
};

#[cfg(test)]
mod tests {
    use super::*;

    const TIMING: OperatorTiming = TEST_TIMING;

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
