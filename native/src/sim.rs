//! The scripted synthetic operator of `hrc-station sim`: for each cycle it means one
//! (rank, material) answer, and it reacts to the station's prompts by showing poses over
//! simulated time, with deliberate misreads on the way (a wrong pose shown too briefly to
//! count, pauses with no hand, a brief fist, a fist held long enough to cancel, a pose of the
//! wrong kind, an absence long enough to time out). The same seed gives the same script.
//!
//! The operator only decides *what is shown when*; turning that into frames is the
//! synthetic renderer's job, and reading the frames is the real recogniser's.

use hrc_core::pose::{Pose, PoseKind};
use hrc_core::time::Millis;
use serde::{Deserialize, Serialize};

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

const RANKS: [Pose; 5] = [Pose::RA, Pose::RB, Pose::RC, Pose::RD, Pose::RE];
const MATERIALS: [Pose; 9] = [
    Pose::M1,
    Pose::M2,
    Pose::M3,
    Pose::M4,
    Pose::M5,
    Pose::M6,
    Pose::M7,
    Pose::M8,
    Pose::M9,
];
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
    let mut rng = SplitMix64::new(seed);
    let ranks = deal(&mut rng, &RANKS, cycles);
    let materials = deal(&mut rng, &MATERIALS, cycles);
    let quirks = deal(&mut rng, &QUIRK_DECK, cycles * 2);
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
}

/// The synthetic operator: call [`Operator::on_prompt`] when the station asks, and
/// [`Operator::shown`] for each frame.
#[derive(Debug, Clone)]
pub struct Operator {
    plans: Vec<CyclePlan>,
    cycle: usize,
    timing: OperatorTiming,
    rng: SplitMix64,
    /// Quirks are used once per phase per cycle.
    rank_quirk_used: bool,
    material_quirk_used: bool,
    /// What is shown from now on, in order; NoHand after the last segment.
    timeline: Vec<Segment>,
}

impl Operator {
    /// An operator following `plans`.
    #[must_use]
    pub fn new(plans: Vec<CyclePlan>, timing: OperatorTiming, seed: u64) -> Operator {
        Operator {
            plans,
            cycle: 0,
            timing,
            // A stream independent of the plan's, so the plan of a seed does not change
            // when the reaction model does.
            rng: SplitMix64::new(seed ^ 0x5EED_0F0B_E7A7_0B00),
            rank_quirk_used: false,
            material_quirk_used: false,
            timeline: Vec::new(),
        }
    }

    /// The plan of the current cycle, if any is left.
    #[must_use]
    pub fn current(&self) -> Option<&CyclePlan> {
        self.plans.get(self.cycle)
    }

    /// Index of the current cycle (0-based).
    #[must_use]
    pub fn cycle_index(&self) -> usize {
        self.cycle
    }

    /// The current cycle is over (its result was filed or abandoned): the next one begins.
    pub fn next_cycle(&mut self) {
        self.cycle += 1;
        self.rank_quirk_used = false;
        self.material_quirk_used = false;
        self.timeline.clear();
    }

    /// The station asks for `ask` at `now`: the operator plans what to show.
    pub fn on_prompt(&mut self, now: Millis, ask: Ask) {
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
        let mut timeline = Vec::new();
        let mut push = |at: &mut Millis, ms: u64, shown: Shown| {
            *at = at.plus(ms);
            timeline.push(Segment { until: *at, shown });
        };
        // Reaction time: the hand comes up a moment after the prompt.
        let reaction = self.rng.range(250, 600);
        push(&mut at, reaction, Shown::NoHand);
        match quirk {
            Quirk::Clean => {}
            Quirk::BriefWrongPose => {
                // A third of the hold: never long enough to count.
                push(&mut at, t.hold_ms / 3, Shown::Pose(target.info().twin));
            }
            Quirk::Pause => {
                let pause = t.max_gap_ms * 4 + self.rng.range(0, 500);
                push(&mut at, pause, Shown::NoHand);
            }
            Quirk::BriefFist => push(&mut at, t.fist_cancel_ms / 3, Shown::Fist),
            Quirk::CancelFist => {
                // Held past the cancel time; then the hand drops and the operator waits for
                // the station to ask again (the new prompt replaces this timeline).
                push(&mut at, t.fist_cancel_ms + 400, Shown::Fist);
                self.timeline = timeline;
                return;
            }
            Quirk::WrongKind => {
                let other = other_kind(target, &mut self.rng);
                push(&mut at, t.hold_ms + 400, Shown::Pose(other));
                push(&mut at, t.max_gap_ms * 3, Shown::NoHand);
            }
            Quirk::Absent => {
                // Away until the re-prompt replaces this timeline.
                push(&mut at, t.phase_timeout_ms * 2, Shown::NoHand);
                self.timeline = timeline;
                return;
            }
        }
        // The answer, held well past the hold time; then the hand drops.
        push(&mut at, t.hold_ms * 3, Shown::Pose(target));
        self.timeline = timeline;
    }

    /// What the hand shows at `now`.
    #[must_use]
    pub fn shown(&self, now: Millis) -> Shown {
        self.timeline
            .iter()
            .find(|s| now < s.until)
            .map_or(Shown::NoHand, |s| s.shown)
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
    fn the_same_seed_gives_the_same_plan() {
        assert_eq!(plan(7, 20), plan(7, 20));
        assert_ne!(plan(7, 20), plan(8, 20));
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
    fn no_plan_left_means_no_hand() {
        let mut op = Operator::new(plan_of(Quirk::Clean, Quirk::Clean), TIMING, 1);
        op.next_cycle();
        op.on_prompt(Millis(0), Ask::Rank);
        assert!(sample(&op, 0, 5000).iter().all(|s| *s == Shown::NoHand));
    }
}
