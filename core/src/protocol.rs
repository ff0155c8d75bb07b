//! The two-pose answer protocol (docs/poses.md, design.md "temporal protocol"): a sans-I/O
//! state machine fed one recogniser reading per camera frame, which turns a noisy stream of
//! readings into an accepted rank, then an accepted material, with prompts on the way. The
//! training page (wasm) and the station run exactly this, and show [`prompt_text`] of its
//! events, so both use the same words.
//!
//! Rules:
//! * a pose counts once it is held for [`ProtocolConfig::hold_ms`]; gaps (no hand, low
//!   confidence, a fist, another pose) of up to [`ProtocolConfig::max_gap_ms`] do not break a
//!   hold, a longer absence does, and a different pose starts a new hold;
//! * phase 1 accepts only ranks, phase 2 only materials; a pose of the other kind held as long
//!   gives [`Event::WrongKind`] (once per hold) and is never taken;
//! * after the rank is accepted, phase 2 starts counting only once the reading has changed
//!   (no hand, a fist, or another pose), so a rank still on show is never read on as phase 2;
//! * a fist held for [`ProtocolConfig::fist_cancel_ms`] cancels: in phase 1 the rank prompt
//!   restarts; in phase 2 the accepted rank is dropped too and the protocol goes back to the
//!   rank (nothing is on record but the rank, and a fist at that point means "not that");
//! * each phase times out after [`ProtocolConfig::phase_timeout_ms`]; it re-prompts up to
//!   [`ProtocolConfig::max_reprompts`] times, then ends with [`Event::Unresolved`].
//!
//! Contract: call [`TwoPose::start`], then [`TwoPose::handle_frame`] per frame and
//! [`TwoPose::handle_timeout`] when [`TwoPose::poll_timeout`] is due; drain
//! [`TwoPose::poll_event`] after each call.

use crate::pose::{Pose, PoseKind};
use crate::time::Millis;
use alloc::collections::VecDeque;
use alloc::format;
use alloc::string::String;
use serde::{Deserialize, Serialize};

/// What the recogniser saw in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Reading {
    /// No hand, or a hand without a recognised pose.
    NoHand,
    /// One of the 14 poses.
    Pose(Pose),
    /// A closed fist: a hand with no finger segment.
    Fist,
}

/// The two phases of an answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Phase {
    /// Phase 1: quality rank RA … RE.
    Rank,
    /// Phase 2: material 1 … 9.
    Material,
}

impl Phase {
    /// The pose kind this phase accepts.
    #[must_use]
    pub fn kind(self) -> PoseKind {
        match self {
            Phase::Rank => PoseKind::Rank,
            Phase::Material => PoseKind::Material,
        }
    }
}

/// What the operator is asked to show.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum PromptKind {
    /// Show the rank (RA … RE).
    ShowRank,
    /// Show the material (1 … 9).
    ShowMaterial,
}

/// What the protocol tells its host.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Event {
    /// Ask the operator for a pose.
    Prompt(PromptKind),
    /// A pose of the right kind is being held; `progress` runs 0 → 1 over the hold time.
    Holding {
        /// The pose held.
        pose: Pose,
        /// Fraction of the hold time done, 0 … 1.
        progress: f32,
    },
    /// A phase's pose was accepted.
    Accepted {
        /// Which phase.
        phase: Phase,
        /// The accepted pose.
        pose: Pose,
    },
    /// A pose of the other kind was held: it is not taken.
    WrongKind {
        /// The kind this phase wants.
        expected: PoseKind,
        /// What was shown.
        got: Pose,
    },
    /// A held fist cancelled `phase`; the rank is asked for again.
    Cancelled {
        /// The phase that was cancelled.
        phase: Phase,
    },
    /// `phase` timed out and is asked for again; `reprompts` counts the re-prompts so far.
    TimedOut {
        /// The phase that timed out.
        phase: Phase,
        /// 1 … max_reprompts.
        reprompts: u32,
    },
    /// `phase` timed out after the last re-prompt: no result.
    Unresolved {
        /// The phase that ran out.
        phase: Phase,
        /// The rank, if phase 1 was accepted.
        rank: Option<Pose>,
    },
    /// Both poses accepted: the answer.
    Result {
        /// The accepted rank.
        rank: Pose,
        /// The accepted material.
        material: Pose,
    },
}

/// Timing and thresholds of the protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ProtocolConfig {
    /// How long a pose must be held to count, ms.
    pub hold_ms: u64,
    /// Longest gap in a hold (dropouts, misreads) that does not break it, ms.
    pub max_gap_ms: u64,
    /// How long a fist must be held to cancel, ms.
    pub fist_cancel_ms: u64,
    /// Time per phase before a re-prompt, ms.
    pub phase_timeout_ms: u64,
    /// Re-prompts per phase before giving up.
    pub max_reprompts: u32,
    /// Readings with a lower recogniser confidence are treated as no hand.
    pub min_confidence: f32,
}

impl Default for ProtocolConfig {
    fn default() -> Self {
        ProtocolConfig {
            hold_ms: 800,
            max_gap_ms: 150,
            fist_cancel_ms: 1500,
            phase_timeout_ms: 15_000,
            max_reprompts: 2,
            min_confidence: 0.5,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Track {
    since: Millis,
    last_seen: Millis,
    /// Already acted on (WrongKind reported / cancel fired): do not act again in this track.
    latched: bool,
}

#[derive(Debug, Clone, PartialEq)]
struct Asking {
    phase: Phase,
    rank: Option<Pose>,
    deadline: Millis,
    reprompts: u32,
    /// Phase 2 waits until the reading is no longer this rank.
    need_change: Option<Pose>,
    candidate: Option<(Pose, Track)>,
    fist: Option<Track>,
}

#[derive(Debug, Clone, PartialEq)]
enum State {
    Idle,
    Asking(Asking),
    Done,
}

/// The two-pose protocol state machine; see the module doc.
#[derive(Debug, Clone)]
pub struct TwoPose {
    config: ProtocolConfig,
    state: State,
    events: VecDeque<Event>,
}

/// A phase just prompted at `now`.
fn fresh(cfg: &ProtocolConfig, phase: Phase, rank: Option<Pose>, now: Millis) -> Asking {
    Asking {
        phase,
        rank,
        deadline: now.plus(cfg.phase_timeout_ms),
        reprompts: 0,
        need_change: None,
        candidate: None,
        fist: None,
    }
}

fn prompt_for(phase: Phase) -> PromptKind {
    match phase {
        Phase::Rank => PromptKind::ShowRank,
        Phase::Material => PromptKind::ShowMaterial,
    }
}

impl TwoPose {
    /// A protocol that waits for [`TwoPose::start`].
    #[must_use]
    pub fn new(config: ProtocolConfig) -> TwoPose {
        TwoPose {
            config,
            state: State::Idle,
            events: VecDeque::new(),
        }
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &ProtocolConfig {
        &self.config
    }

    /// Begin (or restart) an answer at `now`: prompts for the rank.
    pub fn start(&mut self, now: Millis) {
        self.state = State::Asking(fresh(&self.config, Phase::Rank, None, now));
        self.events.push_back(Event::Prompt(PromptKind::ShowRank));
    }

    /// Abandon any answer in progress without an event (the host stopped asking).
    pub fn reset(&mut self) {
        self.state = State::Idle;
        self.events.clear();
    }

    /// The phase being asked, if an answer is in progress.
    #[must_use]
    pub fn phase(&self) -> Option<Phase> {
        match &self.state {
            State::Asking(a) => Some(a.phase),
            _ => None,
        }
    }

    /// Whether the last answer ended (result or unresolved).
    #[must_use]
    pub fn is_done(&self) -> bool {
        self.state == State::Done
    }

    /// The next event, if any.
    pub fn poll_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }

    /// When [`TwoPose::handle_timeout`] must be called next, if an answer is in progress.
    #[must_use]
    pub fn poll_timeout(&self) -> Option<Millis> {
        match &self.state {
            State::Asking(a) => Some(a.deadline),
            _ => None,
        }
    }

    /// Time passes: handles a due phase timeout.
    pub fn handle_timeout(&mut self, now: Millis) {
        let State::Asking(a) = &mut self.state else {
            return;
        };
        if now < a.deadline {
            return;
        }
        if a.reprompts < self.config.max_reprompts {
            a.reprompts += 1;
            a.deadline = now.plus(self.config.phase_timeout_ms);
            a.candidate = None;
            self.events.push_back(Event::TimedOut {
                phase: a.phase,
                reprompts: a.reprompts,
            });
            self.events.push_back(Event::Prompt(prompt_for(a.phase)));
        } else {
            self.events.push_back(Event::Unresolved {
                phase: a.phase,
                rank: a.rank,
            });
            self.state = State::Done;
        }
    }

    /// One camera frame at `now`: the recogniser's reading and its confidence (0 … 1).
    pub fn handle_frame(&mut self, now: Millis, reading: Reading, confidence: f32) {
        self.handle_timeout(now);
        let cfg = &self.config;
        let State::Asking(a) = &mut self.state else {
            return;
        };
        // NaN confidence fails this test too.
        let reading = if confidence >= cfg.min_confidence {
            reading
        } else {
            Reading::NoHand
        };
        let gap = cfg.max_gap_ms;
        let alive = |t: &Track| now.since(t.last_seen) <= gap;
        if let Some(prev) = a.need_change {
            if reading == Reading::Pose(prev) {
                return;
            }
            a.need_change = None;
        }
        if a.fist.as_ref().is_some_and(|t| !alive(t)) {
            a.fist = None;
        }
        if a.candidate.as_ref().is_some_and(|(_, t)| !alive(t)) {
            a.candidate = None;
        }
        match reading {
            Reading::NoHand => {}
            Reading::Fist => {
                let t = a.fist.get_or_insert(Track {
                    since: now,
                    last_seen: now,
                    latched: false,
                });
                t.last_seen = now;
                if !t.latched && now.since(t.since) >= cfg.fist_cancel_ms {
                    t.latched = true;
                    let cancelled = a.phase;
                    let fist = a.fist; // stays latched until the fist goes away
                    *a = Asking {
                        fist,
                        ..fresh(cfg, Phase::Rank, None, now)
                    };
                    self.events.push_back(Event::Cancelled { phase: cancelled });
                    self.events.push_back(Event::Prompt(PromptKind::ShowRank));
                }
            }
            Reading::Pose(p) => {
                let mut t = match a.candidate {
                    Some((q, t)) if q == p => Track {
                        last_seen: now,
                        ..t
                    },
                    _ => Track {
                        since: now,
                        last_seen: now,
                        latched: false,
                    },
                };
                let held = now.since(t.since);
                let wrong = p.kind() != a.phase.kind();
                let report_wrong = wrong && held >= cfg.hold_ms && !t.latched;
                t.latched |= report_wrong;
                a.candidate = Some((p, t));
                if wrong {
                    if report_wrong {
                        self.events.push_back(Event::WrongKind {
                            expected: a.phase.kind(),
                            got: p,
                        });
                    }
                } else if held < cfg.hold_ms {
                    // hold_ms > held ≥ 0 here, so the ratio is in [0, 1).
                    let progress = held as f32 / cfg.hold_ms as f32;
                    self.events.push_back(Event::Holding { pose: p, progress });
                } else {
                    self.events.push_back(Event::Holding {
                        pose: p,
                        progress: 1.0,
                    });
                    self.events.push_back(Event::Accepted {
                        phase: a.phase,
                        pose: p,
                    });
                    match (a.phase, a.rank) {
                        (Phase::Rank, _) => {
                            *a = Asking {
                                need_change: Some(p),
                                fist: a.fist,
                                ..fresh(cfg, Phase::Material, Some(p), now)
                            };
                            self.events
                                .push_back(Event::Prompt(PromptKind::ShowMaterial));
                        }
                        (Phase::Material, Some(rank)) => {
                            self.events.push_back(Event::Result { rank, material: p });
                            self.state = State::Done;
                        }
                        // Phase 2 always has a rank; if that ever broke, ask again from the
                        // start rather than report half an answer.
                        (Phase::Material, None) => {
                            *a = fresh(cfg, Phase::Rank, None, now);
                            self.events.push_back(Event::Prompt(PromptKind::ShowRank));
                        }
                    }
                }
            }
        }
    }
}

fn kind_labels(kind: PoseKind) -> &'static str {
    match kind {
        PoseKind::Rank => "a rank (RA–RE)",
        PoseKind::Material => "a material (1–9)",
    }
}

fn phase_request(phase: Phase) -> &'static str {
    match phase {
        Phase::Rank => "Show the quality rank (RA–RE).",
        Phase::Material => "Show the material (1–9).",
    }
}

/// The words the page and the station show for `event`.
#[must_use]
pub fn prompt_text(event: &Event) -> String {
    match event {
        Event::Prompt(PromptKind::ShowRank) => String::from(phase_request(Phase::Rank)),
        Event::Prompt(PromptKind::ShowMaterial) => String::from(phase_request(Phase::Material)),
        Event::Holding { pose, progress } => {
            // Clamped and NaN-safe (`as` maps NaN to 0).
            let pct = (progress.clamp(0.0, 1.0) * 100.0) as u32;
            format!("Hold {} still… {pct} %", pose.label())
        }
        Event::Accepted {
            phase: Phase::Rank,
            pose,
        } => format!(
            "Rank {} accepted. Now change to the material.",
            pose.label()
        ),
        Event::Accepted {
            phase: Phase::Material,
            pose,
        } => format!("Material {} accepted.", pose.label()),
        Event::WrongKind { expected, got } => {
            let got_kind = match got.kind() {
                PoseKind::Rank => "rank",
                PoseKind::Material => "material",
            };
            format!(
                "{} is a {got_kind} pose; please show {}.",
                got.label(),
                kind_labels(*expected)
            )
        }
        Event::Cancelled { .. } => {
            format!("Cancelled. {}", phase_request(Phase::Rank))
        }
        Event::TimedOut { phase, reprompts } => {
            format!(
                "No answer yet (reminder {reprompts}). {}",
                phase_request(*phase)
            )
        }
        Event::Unresolved { .. } => {
            String::from("No answer: the object goes to the unresolved tray.")
        }
        Event::Result { rank, material } => {
            format!("Result {}-{}.", rank.label(), material.label())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec::Vec;
    use proptest::prelude::*;

    /// Feed `reading` every 33 ms from `t` for `ms`; returns the new time and the events.
    fn feed(p: &mut TwoPose, t: &mut u64, reading: Reading, ms: u64) -> Vec<Event> {
        let end = *t + ms;
        let mut out = Vec::new();
        while *t < end {
            p.handle_frame(Millis(*t), reading, 0.9);
            out.extend(core::iter::from_fn(|| p.poll_event()));
            *t += 33;
        }
        out
    }

    fn started() -> (TwoPose, u64) {
        let mut p = TwoPose::new(ProtocolConfig::default());
        p.start(Millis(0));
        assert_eq!(p.poll_event(), Some(Event::Prompt(PromptKind::ShowRank)));
        (p, 0)
    }

    #[test]
    fn full_answer() {
        let (mut p, mut t) = started();
        let ev = feed(&mut p, &mut t, Reading::Pose(Pose::RB), 1000);
        assert!(ev.contains(&Event::Accepted {
            phase: Phase::Rank,
            pose: Pose::RB
        }));
        assert!(ev.contains(&Event::Prompt(PromptKind::ShowMaterial)));
        // Holding progress rises monotonically to 1.
        let prog: Vec<f32> = ev
            .iter()
            .filter_map(|e| match e {
                Event::Holding { progress, .. } => Some(*progress),
                _ => None,
            })
            .collect();
        assert!(prog.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(prog.last(), Some(&1.0));
        let ev2 = feed(&mut p, &mut t, Reading::NoHand, 200);
        assert!(ev2.is_empty());
        let ev3 = feed(&mut p, &mut t, Reading::Pose(Pose::M7), 1000);
        assert!(ev3.contains(&Event::Result {
            rank: Pose::RB,
            material: Pose::M7
        }));
        assert!(p.is_done());
    }

    #[test]
    fn hold_takes_the_configured_time() {
        let (mut p, mut t) = started();
        // 792 ms of RA (frames at 0 … 792): not yet.
        let ev = feed(&mut p, &mut t, Reading::Pose(Pose::RA), 793);
        assert!(!ev.iter().any(|e| matches!(e, Event::Accepted { .. })));
        p.handle_frame(Millis(800), Reading::Pose(Pose::RA), 0.9);
        assert!(core::iter::from_fn(|| p.poll_event()).any(|e| e
            == Event::Accepted {
                phase: Phase::Rank,
                pose: Pose::RA
            }));
    }

    #[test]
    fn dropouts_are_tolerated_up_to_the_gap() {
        let (mut p, _) = started();
        // RA with 3 missing frames at 33 ms (132 ms between sightings): still one hold.
        let mut accepted_at = None;
        for k in 0..40u64 {
            let t = k * 33;
            let r = if (5..8).contains(&k) {
                Reading::NoHand
            } else {
                Reading::Pose(Pose::RA)
            };
            p.handle_frame(Millis(t), r, 0.9);
            while let Some(e) = p.poll_event() {
                if matches!(e, Event::Accepted { .. }) && accepted_at.is_none() {
                    accepted_at = Some(t);
                }
            }
        }
        assert_eq!(accepted_at, Some(825)); // first frame at or after 800 ms
                                            // A 200 ms hole (> 150) restarts the hold.
        let (mut p, _) = started();
        let mut accepted_at = None;
        for k in 0..60u64 {
            let t = k * 33;
            let r = if (5..11).contains(&k) {
                Reading::NoHand
            } else {
                Reading::Pose(Pose::RA)
            };
            p.handle_frame(Millis(t), r, 0.9);
            while let Some(e) = p.poll_event() {
                if matches!(e, Event::Accepted { .. }) && accepted_at.is_none() {
                    accepted_at = Some(t);
                }
            }
        }
        assert_eq!(accepted_at, Some(11 * 33 + 825));
    }

    #[test]
    fn low_confidence_is_no_hand() {
        let (mut p, _) = started();
        for k in 0..60u64 {
            p.handle_frame(Millis(k * 33), Reading::Pose(Pose::RA), 0.2);
        }
        assert!(core::iter::from_fn(|| p.poll_event()).next().is_none());
        p.handle_frame(Millis(2000), Reading::Pose(Pose::RA), f32::NAN);
        assert!(p.poll_event().is_none());
    }

    #[test]
    fn wrong_kind_is_reported_once_and_never_taken() {
        let (mut p, mut t) = started();
        let ev = feed(&mut p, &mut t, Reading::Pose(Pose::M3), 3000);
        let wrong: Vec<_> = ev
            .iter()
            .filter(|e| matches!(e, Event::WrongKind { .. }))
            .collect();
        assert_eq!(
            wrong,
            [&Event::WrongKind {
                expected: PoseKind::Rank,
                got: Pose::M3
            }]
        );
        assert!(!ev
            .iter()
            .any(|e| matches!(e, Event::Accepted { .. } | Event::Holding { .. })));
        assert!(prompt_text(wrong[0]).contains("please show a rank"));
        // Phase 2 refuses ranks.
        feed(&mut p, &mut t, Reading::Pose(Pose::RC), 1000);
        feed(&mut p, &mut t, Reading::NoHand, 300);
        let ev = feed(&mut p, &mut t, Reading::Pose(Pose::RD), 1000);
        assert!(ev.contains(&Event::WrongKind {
            expected: PoseKind::Material,
            got: Pose::RD
        }));
        assert_eq!(p.phase(), Some(Phase::Material));
    }

    #[test]
    fn phase_two_waits_for_the_hand_to_change() {
        let (mut p, mut t) = started();
        feed(&mut p, &mut t, Reading::Pose(Pose::RA), 900);
        // Still showing RA: nothing counts, however long.
        let ev = feed(&mut p, &mut t, Reading::Pose(Pose::RA), 2000);
        assert!(ev.is_empty(), "{ev:?}");
        // Changing straight to a material counts from the change.
        let ev = feed(&mut p, &mut t, Reading::Pose(Pose::M1), 900);
        assert!(ev.contains(&Event::Result {
            rank: Pose::RA,
            material: Pose::M1
        }));
    }

    #[test]
    fn fist_cancels_and_returns_to_rank() {
        let (mut p, mut t) = started();
        // A short fist is just "no answer yet".
        let ev = feed(&mut p, &mut t, Reading::Fist, 1000);
        assert!(ev.is_empty());
        feed(&mut p, &mut t, Reading::NoHand, 300);
        feed(&mut p, &mut t, Reading::Pose(Pose::RE), 900);
        assert_eq!(p.phase(), Some(Phase::Material));
        let ev = feed(&mut p, &mut t, Reading::Fist, 1600);
        assert_eq!(
            ev,
            [
                Event::Cancelled {
                    phase: Phase::Material
                },
                Event::Prompt(PromptKind::ShowRank)
            ]
        );
        // Keeping the fist closed does not cancel again.
        assert!(feed(&mut p, &mut t, Reading::Fist, 3000).is_empty());
        assert_eq!(p.phase(), Some(Phase::Rank));
        feed(&mut p, &mut t, Reading::Pose(Pose::RD), 900);
        feed(&mut p, &mut t, Reading::NoHand, 100);
        let ev = feed(&mut p, &mut t, Reading::Pose(Pose::M9), 900);
        assert!(ev.contains(&Event::Result {
            rank: Pose::RD,
            material: Pose::M9
        }));
    }

    #[test]
    fn timeouts_reprompt_then_unresolved() {
        let (mut p, _) = started();
        let mut ev = Vec::new();
        for s in 1..=60u64 {
            p.handle_timeout(Millis(s * 1000));
            ev.extend(core::iter::from_fn(|| p.poll_event()));
        }
        assert_eq!(
            ev,
            [
                Event::TimedOut {
                    phase: Phase::Rank,
                    reprompts: 1
                },
                Event::Prompt(PromptKind::ShowRank),
                Event::TimedOut {
                    phase: Phase::Rank,
                    reprompts: 2
                },
                Event::Prompt(PromptKind::ShowRank),
                Event::Unresolved {
                    phase: Phase::Rank,
                    rank: None
                },
            ]
        );
        assert!(p.is_done());
        assert_eq!(p.poll_timeout(), None);
    }

    #[test]
    fn texts() {
        assert_eq!(
            prompt_text(&Event::Result {
                rank: Pose::RA,
                material: Pose::M1
            }),
            "Result RA-1."
        );
        assert_eq!(
            prompt_text(&Event::Holding {
                pose: Pose::M5,
                progress: 0.5
            }),
            "Hold 5 still… 50 %"
        );
        assert!(prompt_text(&Event::Prompt(PromptKind::ShowMaterial)).contains("1–9"));
    }

    fn reading() -> impl Strategy<Value = Reading> {
        prop_oneof![
            Just(Reading::NoHand),
            Just(Reading::Fist),
            (0usize..14).prop_map(|i| Reading::Pose(Pose::ALL[i])),
        ]
    }

    proptest! {
        /// Whatever the stream: a Result follows an accepted rank and an accepted material of
        /// the right kinds, in this answer, and nothing follows a Result or Unresolved.
        #[test]
        fn results_only_from_accepted_poses(
            frames in proptest::collection::vec((reading(), 1u64..400, 0.0f32..1.0), 0..400)
        ) {
            let mut p = TwoPose::new(ProtocolConfig::default());
            p.start(Millis(0));
            let mut t = 0u64;
            let mut rank = None;
            let mut material = None;
            let mut ended = false;
            for (r, dt, c) in frames {
                t += dt;
                p.handle_frame(Millis(t), r, c);
                while let Some(e) = p.poll_event() {
                    prop_assert!(!ended, "event after the end: {:?}", e);
                    match e {
                        Event::Accepted { phase: Phase::Rank, pose } => {
                            prop_assert_eq!(pose.kind(), PoseKind::Rank);
                            rank = Some(pose);
                        }
                        Event::Accepted { phase: Phase::Material, pose } => {
                            prop_assert_eq!(pose.kind(), PoseKind::Material);
                            prop_assert!(rank.is_some());
                            material = Some(pose);
                        }
                        Event::Cancelled { .. } => { rank = None; material = None; }
                        Event::Result { rank: r2, material: m2 } => {
                            prop_assert_eq!(Some(r2), rank);
                            prop_assert_eq!(Some(m2), material);
                            ended = true;
                        }
                        Event::Unresolved { .. } => ended = true,
                        Event::Holding { progress, .. } => prop_assert!((0.0..=1.0).contains(&progress)),
                        _ => {}
                    }
                }
            }
        }
    }
}
