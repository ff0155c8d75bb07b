//! Operator practice on the training page: which pose to practise next, whether an attempt
//! at a target pose was confirmed, and the per-pose scores (attempts, confirmations, best and
//! mean time-to-correct) that the page keeps between visits.
//!
//! An attempt is confirmed by the same hold rule as the station's two-pose protocol
//! ([`crate::protocol`]): the target must be read for [`ProtocolConfig::hold_ms`]; gaps (no
//! hand, a fist, a reading below [`ProtocolConfig::min_confidence`]) of up to
//! [`ProtocolConfig::max_gap_ms`] do not break the hold, a longer gap does, and another
//! confident pose starts over. So a pose the page confirms is one the station would take.
//!
//! Time-to-correct is measured from the moment the target was shown ([`TrainingSession::begin`])
//! to the frame that completed the hold, so it includes the hold itself.
//!
//! The next target is chosen without randomness: never-practised poses first, then the
//! lowest confirmation rate, then the fewest attempts; a caller-given counter picks among
//! equals, and the pose just practised is not repeated.
//!
//! The scores serialise as a versioned [`TrainingState`] ([`TrainingSession::save_json`],
//! [`TrainingSession::load_json`]); an attempt in progress is not saved, because its times
//! are host times that mean nothing after a reload.

use crate::pose::Pose;
use crate::protocol::{ProtocolConfig, Reading};
use crate::time::Millis;
use alloc::string::{String, ToString};
use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

/// The [`TrainingState::version`] this build writes and reads.
pub const STATE_VERSION: u32 = 1;

/// Why a saved training state was not loaded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum TrainingError {
    /// The bytes are not JSON of the [`TrainingState`] shape.
    #[error("the saved training state is not valid: {0}")]
    Malformed(String),
    /// The state was written by a build with another format.
    #[error("the saved training state has version {found}; this build reads version {expected}")]
    UnsupportedVersion {
        /// The version in the data.
        found: u32,
        /// [`STATE_VERSION`].
        expected: u32,
    },
    /// A pose has more than one score record.
    #[error("pose {} has {count} score records in the saved state; expected at most 1", .pose.label())]
    DuplicatePose {
        /// The pose.
        pose: Pose,
        /// How many records it has.
        count: usize,
    },
    /// More confirmations than attempts.
    #[error("pose {}: {correct} confirmed out of {attempts} attempts; confirmations cannot exceed attempts", .pose.label())]
    MoreCorrectThanAttempts {
        /// The pose.
        pose: Pose,
        /// Confirmed attempts in the data.
        correct: u32,
        /// Attempts in the data.
        attempts: u32,
    },
    /// The time-to-correct figures cannot come from `correct` confirmations.
    #[error("pose {}: best {best_ms:?} ms and total {total_ms} ms do not fit {correct} confirmations", .pose.label())]
    InconsistentTimes {
        /// The pose.
        pose: Pose,
        /// Confirmed attempts in the data.
        correct: u32,
        /// Best time in the data.
        best_ms: Option<u64>,
        /// Total time in the data.
        total_ms: u64,
    },
}

/// The practice record of one pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct PoseScore {
    /// Finished attempts: confirmed or skipped.
    pub attempts: u32,
    /// Confirmed attempts.
    pub correct: u32,
    /// Shortest time-to-correct, ms (`None` until the first confirmation).
    pub best_ms: Option<u64>,
    /// Sum of all times-to-correct, ms (for the mean).
    pub total_ms: u64,
}

impl PoseScore {
    /// Mean time-to-correct, ms, rounded down (`None` until the first confirmation).
    #[must_use]
    pub fn mean_ms(&self) -> Option<u64> {
        (self.correct > 0).then(|| self.total_ms / u64::from(self.correct))
    }

    fn check(&self, pose: Pose) -> Result<(), TrainingError> {
        if self.correct > self.attempts {
            return Err(TrainingError::MoreCorrectThanAttempts {
                pose,
                correct: self.correct,
                attempts: self.attempts,
            });
        }
        let fits = match self.best_ms {
            None => self.correct == 0 && self.total_ms == 0,
            // The best is at most the mean: best · correct ≤ total.
            Some(best) => {
                self.correct > 0
                    && best
                        .checked_mul(u64::from(self.correct))
                        .is_some_and(|b| b <= self.total_ms)
            }
        };
        if fits {
            Ok(())
        } else {
            Err(TrainingError::InconsistentTimes {
                pose,
                correct: self.correct,
                best_ms: self.best_ms,
                total_ms: self.total_ms,
            })
        }
    }
}

/// One pose's record in a [`TrainingState`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PoseRecord {
    /// The pose (its label in JSON).
    pub pose: Pose,
    /// Its score.
    #[serde(flatten)]
    pub score: PoseScore,
}

/// What the page stores: the scores of the practised poses, with a format version.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrainingState {
    /// Format version, [`STATE_VERSION`].
    pub version: u32,
    /// One record per practised pose, in table order (poses never attempted are left out).
    pub scores: Vec<PoseRecord>,
}

/// Only the version, read first so that a state of another version is reported as such
/// rather than as malformed.
#[derive(Deserialize)]
struct VersionProbe {
    version: u32,
}

/// Where an attempt at a target stands after a frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Progress {
    /// No attempt is open (call [`TrainingSession::begin`]).
    Idle,
    /// The target is not being held.
    Waiting {
        /// The target.
        target: Pose,
    },
    /// The target is being held; `progress` runs 0 → 1 over the hold time.
    Holding {
        /// The target.
        target: Pose,
        /// Fraction of the hold time done, 0 … 1.
        progress: f32,
    },
    /// The hold completed: the attempt is scored as correct and closed.
    Confirmed {
        /// The target.
        target: Pose,
        /// From [`TrainingSession::begin`] to the frame that completed the hold, ms.
        time_to_correct_ms: u64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Hold {
    since: Millis,
    last_seen: Millis,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Attempt {
    target: Pose,
    started: Millis,
    hold: Option<Hold>,
}

/// A practice session: the scores of all 14 poses and the attempt in progress.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingSession {
    hold_ms: u64,
    max_gap_ms: u64,
    min_confidence: f32,
    scores: [PoseScore; 14],
    attempt: Option<Attempt>,
    /// The last target begun: not chosen again straight away.
    last_target: Option<Pose>,
}

impl TrainingSession {
    /// An empty session using the hold rules of `config` (the station's protocol timings).
    #[must_use]
    pub fn new(config: &ProtocolConfig) -> TrainingSession {
        TrainingSession {
            hold_ms: config.hold_ms,
            max_gap_ms: config.max_gap_ms,
            min_confidence: config.min_confidence,
            scores: [PoseScore::default(); 14],
            attempt: None,
            last_target: None,
        }
    }

    /// A session with the scores of `state`, validated.
    pub fn from_state(
        config: &ProtocolConfig,
        state: &TrainingState,
    ) -> Result<TrainingSession, TrainingError> {
        if state.version != STATE_VERSION {
            return Err(TrainingError::UnsupportedVersion {
                found: state.version,
                expected: STATE_VERSION,
            });
        }
        let mut s = TrainingSession::new(config);
        let mut seen = [0usize; 14];
        for r in &state.scores {
            seen[r.pose.index()] += 1;
            r.score.check(r.pose)?;
            s.scores[r.pose.index()] = r.score;
        }
        if let Some((i, &count)) = seen.iter().enumerate().find(|(_, &n)| n > 1) {
            return Err(TrainingError::DuplicatePose {
                pose: Pose::ALL[i],
                count,
            });
        }
        Ok(s)
    }

    /// A session with the scores saved by [`TrainingSession::save_json`]. Any bytes are
    /// accepted as input: bad ones give an error, never a panic.
    pub fn load_json(
        config: &ProtocolConfig,
        json: &[u8],
    ) -> Result<TrainingSession, TrainingError> {
        let probe: VersionProbe =
            serde_json::from_slice(json).map_err(|e| TrainingError::Malformed(e.to_string()))?;
        if probe.version != STATE_VERSION {
            return Err(TrainingError::UnsupportedVersion {
                found: probe.version,
                expected: STATE_VERSION,
            });
        }
        let state: TrainingState =
            serde_json::from_slice(json).map_err(|e| TrainingError::Malformed(e.to_string()))?;
        TrainingSession::from_state(config, &state)
    }

    /// The scores as a [`TrainingState`].
    #[must_use]
    pub fn state(&self) -> TrainingState {
        TrainingState {
            version: STATE_VERSION,
            scores: Pose::ALL
                .iter()
                .zip(self.scores.iter())
                .filter(|(_, s)| **s != PoseScore::default())
                .map(|(&pose, &score)| PoseRecord { pose, score })
                .collect(),
        }
    }

    /// The [`TrainingState`] as JSON, for [`TrainingSession::load_json`].
    #[must_use]
    pub fn save_json(&self) -> String {
        // Serialising plain integers, options and pose labels cannot fail; an empty string
        // would load as Malformed rather than as wrong scores.
        serde_json::to_string(&self.state()).unwrap_or_default()
    }

    /// The score of `pose`.
    #[must_use]
    pub fn score(&self, pose: Pose) -> &PoseScore {
        &self.scores[pose.index()]
    }

    /// The scores of all poses, in table order.
    #[must_use]
    pub fn scores(&self) -> &[PoseScore; 14] {
        &self.scores
    }

    /// Clears all scores and the attempt in progress.
    pub fn reset(&mut self) {
        self.scores = [PoseScore::default(); 14];
        self.attempt = None;
        self.last_target = None;
    }

    /// The target of the attempt in progress.
    #[must_use]
    pub fn target(&self) -> Option<Pose> {
        self.attempt.map(|a| a.target)
    }

    /// The pose to practise next: never-practised poses first, then the lowest confirmation
    /// rate, then the fewest attempts. `counter` (any number the host advances, e.g. a count
    /// of picks) chooses among equals, and the last target is skipped while another pose is
    /// as weak. Deterministic: the same scores and counter give the same pose.
    #[must_use]
    pub fn next_target(&self, counter: u64) -> Pose {
        // Weaker sorts first. Rates compare by cross-multiplication (no floats):
        // a.correct / a.attempts < b.correct / b.attempts ⇔ a.correct · b.attempts < ….
        let weaker = |a: &PoseScore, b: &PoseScore| -> core::cmp::Ordering {
            let tried = |s: &PoseScore| s.attempts > 0;
            tried(a)
                .cmp(&tried(b))
                .then_with(|| {
                    (u64::from(a.correct) * u64::from(b.attempts))
                        .cmp(&(u64::from(b.correct) * u64::from(a.attempts)))
                })
                .then(a.attempts.cmp(&b.attempts))
        };
        let eligible = |p: &Pose| self.last_target != Some(*p);
        let Some(weakest) = Pose::ALL
            .iter()
            .filter(|p| eligible(p))
            .map(|p| &self.scores[p.index()])
            .min_by(|a, b| weaker(a, b))
        else {
            return Pose::ALL[0];
        };
        let ties: Vec<Pose> = Pose::ALL
            .iter()
            .copied()
            .filter(|p| eligible(p) && weaker(&self.scores[p.index()], weakest).is_eq())
            .collect();
        // `ties` holds at least the pose `weakest` came from.
        let n = ties.len().max(1) as u64;
        ties.get((counter % n) as usize)
            .copied()
            .unwrap_or(Pose::ALL[0])
    }

    /// Starts an attempt at `target` at `now`. An attempt still open is dropped unscored
    /// (the operator chose another pose; use [`TrainingSession::skip`] to score a miss).
    pub fn begin(&mut self, target: Pose, now: Millis) {
        self.attempt = Some(Attempt {
            target,
            started: now,
            hold: None,
        });
        self.last_target = Some(target);
    }

    /// Ends the open attempt as a miss (counted as an attempt, not as correct). Returns the
    /// target it was for, `None` if no attempt was open.
    pub fn skip(&mut self) -> Option<Pose> {
        let a = self.attempt.take()?;
        let s = &mut self.scores[a.target.index()];
        s.attempts = s.attempts.saturating_add(1);
        Some(a.target)
    }

    /// One camera frame at `now`: the recogniser's reading and its confidence (0 … 1).
    pub fn observe(&mut self, now: Millis, reading: Reading, confidence: f32) -> Progress {
        let Some(a) = self.attempt.as_mut() else {
            return Progress::Idle;
        };
        let target = a.target;
        // NaN confidence fails this test too, as in the protocol.
        let reading = if confidence >= self.min_confidence {
            reading
        } else {
            Reading::NoHand
        };
        if a.hold
            .is_some_and(|h| now.since(h.last_seen) > self.max_gap_ms)
        {
            a.hold = None;
        }
        match reading {
            Reading::Pose(p) if p == target => {
                let h = a.hold.get_or_insert(Hold {
                    since: now,
                    last_seen: now,
                });
                h.last_seen = now;
                let held = now.since(h.since);
                if held >= self.hold_ms {
                    let t = now.since(a.started);
                    self.attempt = None;
                    let s = &mut self.scores[target.index()];
                    s.attempts = s.attempts.saturating_add(1);
                    s.correct = s.correct.saturating_add(1);
                    s.total_ms = s.total_ms.saturating_add(t);
                    s.best_ms = Some(s.best_ms.map_or(t, |b| b.min(t)));
                    Progress::Confirmed {
                        target,
                        time_to_correct_ms: t,
                    }
                } else {
                    Progress::Holding {
                        target,
                        // hold_ms > held ≥ 0 here, so the ratio is in [0, 1).
                        progress: held as f32 / self.hold_ms as f32,
                    }
                }
            }
            Reading::Pose(_) => {
                a.hold = None;
                Progress::Waiting { target }
            }
            // A dropout inside the gap keeps the hold (and its progress so far).
            _ => match a.hold {
                Some(h) => Progress::Holding {
                    target,
                    progress: h.last_seen.since(h.since) as f32 / self.hold_ms.max(1) as f32,
                },
                None => Progress::Waiting { target },
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::vec;

    fn cfg() -> ProtocolConfig {
        ProtocolConfig::default()
    }

    fn feed(s: &mut TrainingSession, from: u64, to: u64, step: u64, r: Reading) -> Vec<Progress> {
        (from..=to)
            .step_by(step as usize)
            .map(|t| s.observe(Millis(t), r, 1.0))
            .collect()
    }

    #[test]
    fn a_held_target_is_confirmed_after_the_hold_time_and_scored() {
        let mut s = TrainingSession::new(&cfg());
        assert_eq!(s.observe(Millis(0), Reading::NoHand, 1.0), Progress::Idle);
        s.begin(Pose::RB, Millis(1000));
        // Shown at 1500; the hold of 800 ms completes at 2300.
        assert_eq!(
            s.observe(Millis(1400), Reading::Pose(Pose::M8), 1.0),
            Progress::Waiting { target: Pose::RB }
        );
        let out = feed(&mut s, 1500, 2300, 50, Reading::Pose(Pose::RB));
        assert_eq!(
            out[1],
            Progress::Holding {
                target: Pose::RB,
                progress: 50.0 / 800.0
            }
        );
        assert_eq!(
            *out.last().unwrap(),
            Progress::Confirmed {
                target: Pose::RB,
                time_to_correct_ms: 1300
            }
        );
        assert!(out[..out.len() - 1]
            .iter()
            .all(|p| matches!(p, Progress::Holding { .. })));
        let sc = s.score(Pose::RB);
        assert_eq!(
            (sc.attempts, sc.correct, sc.best_ms, sc.mean_ms()),
            (1, 1, Some(1300), Some(1300))
        );
        // The attempt is closed.
        assert_eq!(s.target(), None);
        assert_eq!(
            s.observe(Millis(2350), Reading::Pose(Pose::RB), 1.0),
            Progress::Idle
        );
    }

    #[test]
    fn short_dropouts_keep_the_hold_long_ones_and_other_poses_break_it() {
        let mut s = TrainingSession::new(&cfg());
        s.begin(Pose::M3, Millis(0));
        feed(&mut s, 0, 400, 40, Reading::Pose(Pose::M3));
        // No hand 100 ms after the last reading keeps the hold …
        assert_eq!(
            s.observe(Millis(500), Reading::NoHand, 1.0),
            Progress::Holding {
                target: Pose::M3,
                progress: 0.5
            }
        );
        // … as does another pose below the confidence floor …
        assert_eq!(
            s.observe(Millis(540), Reading::Pose(Pose::RD), 0.1),
            Progress::Holding {
                target: Pose::M3,
                progress: 0.5
            }
        );
        // … so the target, back within the 150 ms gap, completes the hold begun at 0.
        assert_eq!(
            s.observe(Millis(550), Reading::Pose(Pose::M3), 1.0),
            Progress::Holding {
                target: Pose::M3,
                progress: 550.0 / 800.0
            }
        );
        let out = feed(&mut s, 600, 800, 50, Reading::Pose(Pose::M3));
        assert_eq!(
            *out.last().unwrap(),
            Progress::Confirmed {
                target: Pose::M3,
                time_to_correct_ms: 800
            }
        );

        // A gap longer than max_gap_ms restarts the hold.
        s.begin(Pose::M3, Millis(10_000));
        feed(&mut s, 10_000, 10_700, 50, Reading::Pose(Pose::M3));
        s.observe(Millis(10_860), Reading::Pose(Pose::M3), 1.0);
        let p = s.observe(Millis(10_900), Reading::Pose(Pose::M3), 1.0);
        assert_eq!(
            p,
            Progress::Holding {
                target: Pose::M3,
                progress: 40.0 / 800.0
            }
        );
        // A confident other pose restarts it at once.
        s.observe(Millis(10_950), Reading::Pose(Pose::RD), 1.0);
        let p = s.observe(Millis(11_000), Reading::Pose(Pose::M3), 1.0);
        assert_eq!(
            p,
            Progress::Holding {
                target: Pose::M3,
                progress: 0.0
            }
        );
    }

    #[test]
    fn skips_are_attempts_and_times_aggregate() {
        let mut s = TrainingSession::new(&cfg());
        s.begin(Pose::M7, Millis(0));
        assert_eq!(s.skip(), Some(Pose::M7));
        assert_eq!(s.skip(), None);
        for (start, shown) in [(10_000u64, 10_200u64), (20_000, 21_000)] {
            s.begin(Pose::M7, Millis(start));
            feed(&mut s, shown, shown + 800, 100, Reading::Pose(Pose::M7));
        }
        let sc = *s.score(Pose::M7);
        assert_eq!(sc.attempts, 3);
        assert_eq!(sc.correct, 2);
        assert_eq!(sc.best_ms, Some(1000));
        assert_eq!(sc.total_ms, 1000 + 1800);
        assert_eq!(sc.mean_ms(), Some(1400));
        // Beginning another target drops an open attempt unscored.
        s.begin(Pose::M7, Millis(30_000));
        s.begin(Pose::M6, Millis(30_100));
        assert_eq!(s.score(Pose::M7).attempts, 3);
        s.reset();
        assert!(s.scores().iter().all(|x| *x == PoseScore::default()));
        assert_eq!(s.target(), None);
    }

    #[test]
    fn next_target_prefers_unpractised_then_weak_poses() {
        let mut s = TrainingSession::new(&cfg());
        // Nothing practised: the counter walks the table.
        assert_eq!(s.next_target(0), Pose::RA);
        assert_eq!(s.next_target(1), Pose::RB);
        assert_eq!(s.next_target(14), Pose::RA);
        // Practise every pose once, confirming all but 8 and 2.
        for (i, p) in Pose::ALL.into_iter().enumerate() {
            let t0 = 10_000 * i as u64;
            s.begin(p, Millis(t0));
            if p == Pose::M8 || p == Pose::M2 {
                s.skip();
            } else {
                feed(&mut s, t0, t0 + 800, 100, Reading::Pose(p));
            }
        }
        // The two misses (rate 0) come first, the counter picks between them.
        assert_eq!(s.next_target(0), Pose::M2);
        assert_eq!(s.next_target(1), Pose::M8);
        // A confirmation of 2 leaves 8 as the only weakest.
        s.begin(Pose::M2, Millis(500_000));
        feed(&mut s, 500_000, 500_800, 100, Reading::Pose(Pose::M2));
        assert_eq!(s.score(Pose::M2).correct, 1);
        for c in 0..5 {
            assert_eq!(s.next_target(c), Pose::M8);
        }
        // The last target is not repeated while another pose is as weak …
        s.begin(Pose::M8, Millis(600_000));
        s.skip();
        let next: Vec<Pose> = (0..3).map(|c| s.next_target(c)).collect();
        assert!(next.iter().all(|p| *p == Pose::M2), "{next:?}");
        // … and a never-practised pose always beats a practised one.
        let fresh = TrainingSession::new(&cfg());
        let mut one = fresh.clone();
        one.begin(Pose::RA, Millis(0));
        one.skip();
        one.begin(Pose::RC, Millis(0));
        assert!((0..20).all(|c| one.next_target(c) != Pose::RA));
    }

    #[test]
    fn state_round_trips_through_json() {
        let mut s = TrainingSession::new(&cfg());
        s.begin(Pose::RE, Millis(0));
        feed(&mut s, 300, 1100, 100, Reading::Pose(Pose::RE));
        s.begin(Pose::M5, Millis(2000));
        s.skip();
        let json = s.save_json();
        assert!(json.starts_with("{\"version\":1,"), "{json}");
        assert!(json.contains("\"pose\":\"RE\""), "{json}");
        assert!(json.contains("\"pose\":\"5\""), "{json}");
        let back = TrainingSession::load_json(&cfg(), json.as_bytes()).unwrap();
        assert_eq!(back.scores(), s.scores());
        assert_eq!(back.state(), s.state());
    }

    #[test]
    fn bad_states_give_typed_errors() {
        let load = |j: &str| TrainingSession::load_json(&cfg(), j.as_bytes());
        assert!(matches!(load(""), Err(TrainingError::Malformed(_))));
        assert!(matches!(
            load("{\"RB\":{\"hits\":1,\"tries\":2}}"),
            Err(TrainingError::Malformed(_))
        ));
        assert_eq!(
            load("{\"version\":7,\"whatever\":[]}"),
            Err(TrainingError::UnsupportedVersion {
                found: 7,
                expected: STATE_VERSION
            })
        );
        assert!(matches!(
            load("{\"version\":1,\"scores\":[{\"pose\":\"RX\",\"attempts\":1,\"correct\":0,\"best_ms\":null,\"total_ms\":0}]}"),
            Err(TrainingError::Malformed(_))
        ));
        let rec = |p: &str, a: u32, c: u32, best: &str, total: u64| {
            std::format!("{{\"pose\":\"{p}\",\"attempts\":{a},\"correct\":{c},\"best_ms\":{best},\"total_ms\":{total}}}")
        };
        let state =
            |recs: &[String]| std::format!("{{\"version\":1,\"scores\":[{}]}}", recs.join(","));
        assert_eq!(
            load(&state(&[rec("RA", 1, 2, "5", 10)])),
            Err(TrainingError::MoreCorrectThanAttempts {
                pose: Pose::RA,
                correct: 2,
                attempts: 1
            })
        );
        assert_eq!(
            load(&state(&[rec("3", 3, 2, "900", 1000)])),
            Err(TrainingError::InconsistentTimes {
                pose: Pose::M3,
                correct: 2,
                best_ms: Some(900),
                total_ms: 1000
            })
        );
        assert!(matches!(
            load(&state(&[rec("3", 3, 1, "null", 0)])),
            Err(TrainingError::InconsistentTimes { .. })
        ));
        assert_eq!(
            load(&state(&[
                rec("4", 1, 0, "null", 0),
                rec("4", 2, 0, "null", 0)
            ])),
            Err(TrainingError::DuplicatePose {
                pose: Pose::M4,
                count: 2
            })
        );
        let ok = load(&state(&[rec("4", 3, 2, "900", 2000)])).unwrap();
        assert_eq!(ok.score(Pose::M4).mean_ms(), Some(1000));
        let msg = TrainingError::UnsupportedVersion {
            found: 0,
            expected: 1,
        }
        .to_string();
        assert!(msg.contains("version 0"), "{msg}");
    }

    /// A reading: about half the time the target (so holds do complete), else any pose,
    /// no hand or a fist.
    fn reading(target: Pose) -> impl Strategy<Value = Reading> {
        (0usize..32).prop_map(move |i| match i {
            0..=13 => Reading::Pose(Pose::ALL[i]),
            14 => Reading::NoHand,
            15 => Reading::Fist,
            _ => Reading::Pose(target),
        })
    }

    fn confidence() -> impl Strategy<Value = f32> {
        prop_oneof![Just(1.0f32), 0.0f32..1.0]
    }

    /// Whether a hold of `target` by the rules of the module doc ends at frame `end`:
    /// walking back from it over the target's frames, without a confident other pose
    /// between them and no gap over `max_gap`, reaches one at least `hold` earlier. Written
    /// independently of `observe` (backwards, from the whole trace since `begin`).
    fn held_until(
        frames: &[(u64, Reading, f32)],
        end: usize,
        target: Pose,
        c: &ProtocolConfig,
    ) -> bool {
        let counts = |&(_, r, conf): &(u64, Reading, f32)| {
            if conf >= c.min_confidence {
                r
            } else {
                Reading::NoHand
            }
        };
        let (t_end, _, _) = frames[end];
        let mut last = t_end;
        for f in frames[..=end].iter().rev() {
            match counts(f) {
                Reading::Pose(p) if p == target => {
                    if last - f.0 > c.max_gap_ms {
                        return false;
                    }
                    last = f.0;
                    if t_end - f.0 >= c.hold_ms {
                        return true;
                    }
                }
                Reading::Pose(_) => return false,
                _ => {}
            }
        }
        false
    }

    proptest! {
        /// A confirmation is only ever scored for a target read for the hold time by the
        /// protocol's rules; the scores count exactly the confirmations and skips.
        #[test]
        fn no_success_without_a_full_hold(
            hold_ms in 0u64..1200,
            max_gap_ms in 0u64..300,
            (target, steps) in (0usize..14).prop_flat_map(|t| (
                Just(Pose::ALL[t]),
                proptest::collection::vec((0u64..250, reading(Pose::ALL[t]), confidence(), 0u8..40), 1..300),
            )),
        ) {
            let c = ProtocolConfig { hold_ms, max_gap_ms, ..ProtocolConfig::default() };
            let mut s = TrainingSession::new(&c);
            let mut now = 0u64;
            s.begin(target, Millis(now));
            let mut since_begin: Vec<(u64, Reading, f32)> = vec![];
            let (mut confirmed, mut skipped) = (0u32, 0u32);
            for (dt, r, conf, action) in steps {
                now += dt;
                match action {
                    0 if s.skip().is_some() => skipped += 1,
                    1 => {
                        s.begin(target, Millis(now));
                        since_begin.clear();
                    }
                    _ => {}
                }
                if s.target().is_none() {
                    s.begin(target, Millis(now));
                    since_begin.clear();
                }
                since_begin.push((now, r, conf));
                let p = s.observe(Millis(now), r, conf);
                if let Progress::Confirmed { time_to_correct_ms, .. } = p {
                    confirmed += 1;
                    prop_assert!(time_to_correct_ms >= hold_ms);
                    prop_assert!(held_until(&since_begin, since_begin.len() - 1, target, &c),
                        "confirmed without a full hold: {since_begin:?}");
                }
                if let Progress::Holding { progress, .. } = p {
                    prop_assert!((0.0..=1.0).contains(&progress));
                }
                let sc = s.score(target);
                prop_assert_eq!(sc.correct, confirmed);
                prop_assert_eq!(sc.attempts, confirmed + skipped);
                prop_assert!(sc.best_ms.is_none_or(|b| b >= hold_ms));
            }
            // Whatever happened, the saved state loads back to the same scores.
            let back = TrainingSession::load_json(&c, s.save_json().as_bytes());
            prop_assert_eq!(back.map(|b| *b.scores()), Ok(*s.scores()));
        }

        /// Loading arbitrary bytes never panics.
        #[test]
        fn loading_any_bytes_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            let _ = TrainingSession::load_json(&cfg(), &bytes);
        }

        /// Loading arbitrary JSON-shaped states never panics, and what loads re-saves to
        /// an equal state.
        #[test]
        fn loading_any_state_never_panics(
            version in 0u32..3,
            recs in proptest::collection::vec(
                (0usize..14, any::<u32>(), any::<u32>(), proptest::option::of(any::<u64>()), any::<u64>()),
                0..20),
        ) {
            let state = TrainingState {
                version,
                scores: recs.iter().map(|&(i, attempts, correct, best_ms, total_ms)| PoseRecord {
                    pose: Pose::ALL[i],
                    score: PoseScore { attempts, correct, best_ms, total_ms },
                }).collect(),
            };
            let json = serde_json::to_vec(&state).unwrap();
            if let Ok(s) = TrainingSession::load_json(&cfg(), &json) {
                let again = TrainingSession::load_json(&cfg(), s.save_json().as_bytes()).unwrap();
                prop_assert_eq!(again.scores(), s.scores());
            }
        }
    }
}
