//! From per-frame likelihoods to steady classes and segments.
//!
//! * [`ForwardFilter`]: an HMM forward pass over the three classes with a sticky
//!   transition matrix (stay with probability `stay`, else switch to one of the other two),
//!   so one odd frame does not flip the class.
//! * [`segments`]: runs of one class, runs shorter than `min_segment` merged into a
//!   neighbour.
//! * [`segment_f1`]: how well predicted segments match the truth (IoU ≥ 0.5, same class).

use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

use super::Action;

/// The temporal filter's and segmenter's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TemporalConfig {
    /// Probability of staying in the same class from one frame to the next.
    pub stay: f32,
    /// Weight of the hand's log-likelihood (1 = plain naive Bayes). The histogram's bins
    /// are not independent, so their product is overconfident; a weight below 1 tempers it.
    pub hand_weight: f32,
    /// Weight of the parts' log-likelihood.
    pub parts_weight: f32,
    /// Segments shorter than this many frames are merged into a neighbour.
    pub min_segment: usize,
}

impl Default for TemporalConfig {
    fn default() -> Self {
        TemporalConfig {
            stay: 0.95,
            hand_weight: 1.0,
            parts_weight: 1.0,
            min_segment: 8,
        }
    }
}

impl TemporalConfig {
    /// Checks the ranges.
    ///
    /// # Errors
    /// A message naming the field at fault.
    pub fn validate(&self) -> Result<(), &'static str> {
        if !(self.stay >= 1.0 / 3.0 && self.stay < 1.0) {
            return Err("stay must be in [1/3, 1)");
        }
        let w = |v: f32| v.is_finite() && (0.0..=10.0).contains(&v);
        if !w(self.hand_weight) || !w(self.parts_weight) {
            return Err("hand_weight and parts_weight must be 0–10");
        }
        if self.min_segment > 10_000 {
            return Err("min_segment must be at most 10000 frames");
        }
        Ok(())
    }
}

/// The HMM forward pass: the filtered class probabilities after each frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForwardFilter {
    belief: [f32; 3],
    stay: f32,
}

impl ForwardFilter {
    /// Starts with a uniform belief.
    #[must_use]
    pub fn new(config: &TemporalConfig) -> ForwardFilter {
        ForwardFilter {
            belief: [1.0 / 3.0; 3],
            stay: config.stay,
        }
    }

    /// The current belief.
    #[must_use]
    pub fn belief(&self) -> [f32; 3] {
        self.belief
    }

    /// Takes one frame's log-likelihoods (non-finite entries are treated as no evidence)
    /// and returns the updated belief.
    pub fn step(&mut self, log_likelihood: [f32; 3]) -> [f32; 3] {
        let switch = (1.0 - self.stay) * 0.5;
        let b = self.belief;
        let prior = [
            self.stay * b[0] + switch * (b[1] + b[2]),
            self.stay * b[1] + switch * (b[0] + b[2]),
            self.stay * b[2] + switch * (b[0] + b[1]),
        ];
        let finite = log_likelihood.iter().all(|l| l.is_finite());
        let l = if finite { log_likelihood } else { [0.0; 3] };
        let m = l.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mut post = [0.0f32; 3];
        for k in 0..3 {
            post[k] = prior[k] * libm::expf(l[k] - m);
        }
        let s: f32 = post.iter().sum();
        self.belief = if s > 0.0 && s.is_finite() {
            post.map(|v| v / s)
        } else {
            prior
        };
        self.belief
    }
}

/// A run of frames of one class, `start..=end`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Segment {
    /// The class.
    pub class: Action,
    /// First frame.
    pub start: usize,
    /// Last frame (inclusive).
    pub end: usize,
}

impl Segment {
    /// Frames covered.
    #[must_use]
    pub fn len(&self) -> usize {
        self.end + 1 - self.start
    }

    /// Never empty (a segment covers at least its start frame).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Intersection over union of the two frame ranges.
    #[must_use]
    pub fn iou(&self, other: &Segment) -> f32 {
        let lo = self.start.max(other.start);
        let hi = self.end.min(other.end);
        let inter = if hi >= lo { hi + 1 - lo } else { 0 };
        let union = self.len() + other.len() - inter;
        inter as f32 / union as f32
    }
}

/// The runs of `classes`; runs shorter than `min_segment` are merged into the longer
/// neighbour (repeatedly, shortest first), so the result has no run shorter than it unless
/// the whole sequence is.
#[must_use]
pub fn segments(classes: &[Action], min_segment: usize) -> Vec<Segment> {
    let mut runs: Vec<Segment> = Vec::new();
    for (i, &c) in classes.iter().enumerate() {
        match runs.last_mut() {
            Some(last) if last.class == c => last.end = i,
            _ => runs.push(Segment {
                class: c,
                start: i,
                end: i,
            }),
        }
    }
    while let Some((k, _)) = runs
        .iter()
        .enumerate()
        .filter(|(_, r)| r.len() < min_segment)
        .min_by_key(|(_, r)| r.len())
    {
        if runs.len() < 2 {
            break;
        }
        let left = k.checked_sub(1).map(|j| runs[j].len());
        let right = runs.get(k + 1).map(Segment::len);
        let into = match (left, right) {
            (Some(l), Some(r)) if r > l => k + 1,
            (Some(_), _) => k - 1,
            _ => k + 1,
        };
        let short = runs.remove(k);
        let into = if into > k { into - 1 } else { into };
        let target = &mut runs[into];
        target.start = target.start.min(short.start);
        target.end = target.end.max(short.end);
        // Merging may join two runs of the same class.
        let mut merged: Vec<Segment> = Vec::with_capacity(runs.len());
        for r in runs {
            match merged.last_mut() {
                Some(last) if last.class == r.class => last.end = r.end,
                _ => merged.push(r),
            }
        }
        runs = merged;
    }
    runs
}

/// Segment F1: a predicted segment is a true positive when it overlaps a not yet matched
/// truth segment of the same class with IoU ≥ 0.5 (at that threshold a match is unique).
/// 1 when both are empty.
#[must_use]
pub fn segment_f1(predicted: &[Segment], truth: &[Segment]) -> f32 {
    if predicted.is_empty() && truth.is_empty() {
        return 1.0;
    }
    let mut used = alloc::vec![false; truth.len()];
    let mut tp = 0usize;
    for p in predicted {
        if let Some(j) = (0..truth.len())
            .find(|&j| !used[j] && truth[j].class == p.class && p.iou(&truth[j]) >= 0.5)
        {
            used[j] = true;
            tp += 1;
        }
    }
    2.0 * tp as f32 / (predicted.len() + truth.len()) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use Action::{Insert as I, Other as O, Screw as S};

    #[test]
    fn the_filter_ignores_one_odd_frame_but_follows_a_lasting_change() {
        let c = TemporalConfig::default();
        let mut f = ForwardFilter::new(&c);
        let screw = [0.0, -3.0, -3.0];
        let insert = [-3.0, 0.0, -3.0];
        for _ in 0..20 {
            f.step(screw);
        }
        assert_eq!(super::super::fusion::argmax(&f.step(insert)), S);
        for _ in 0..5 {
            f.step(insert);
        }
        assert_eq!(super::super::fusion::argmax(&f.belief()), I);
        // No evidence leaves the belief only spread by the transitions.
        let b = f.step([f32::NAN; 3]);
        assert!((b.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn short_runs_merge_into_the_longer_neighbour() {
        let mut classes = alloc::vec![O; 10];
        classes.extend([S; 20]);
        classes.extend([I; 2]);
        classes.extend([S; 15]);
        classes.extend([O; 3]);
        let segs = segments(&classes, 5);
        assert_eq!(
            segs,
            [
                Segment {
                    class: O,
                    start: 0,
                    end: 9
                },
                Segment {
                    class: S,
                    start: 10,
                    end: 49
                },
            ]
        );
        assert!(segments(&[], 5).is_empty());
        assert_eq!(
            segments(&[I, I], 5),
            [Segment {
                class: I,
                start: 0,
                end: 1
            }]
        );
    }

    #[test]
    fn f1_counts_same_class_overlaps_of_at_least_half() {
        let t = [
            Segment {
                class: O,
                start: 0,
                end: 9,
            },
            Segment {
                class: S,
                start: 10,
                end: 29,
            },
        ];
        assert_eq!(segment_f1(&t, &t), 1.0);
        let p = [
            Segment {
                class: O,
                start: 0,
                end: 14,
            },
            Segment {
                class: I,
                start: 15,
                end: 29,
            },
        ];
        // O: IoU 10/15 ≥ 0.5 matches; I has no truth.
        assert!((segment_f1(&p, &t) - 0.5).abs() < 1e-6);
        assert_eq!(segment_f1(&[], &[]), 1.0);
        assert_eq!(segment_f1(&[], &t), 0.0);
    }

    proptest! {
        // Segments tile the sequence in order, each of one class, none (but a lone one)
        // shorter than min_segment, neighbours of different classes.
        #[test]
        fn segments_tile_the_frames(classes in proptest::collection::vec(0usize..3, 0..200), min in 0usize..12) {
            let classes: Vec<Action> = classes.into_iter().map(|k| Action::ALL[k]).collect();
            let segs = segments(&classes, min);
            let mut next = 0;
            for (k, s) in segs.iter().enumerate() {
                prop_assert_eq!(s.start, next);
                prop_assert!(s.end >= s.start);
                next = s.end + 1;
                if segs.len() > 1 { prop_assert!(s.len() >= min); }
                if k > 0 { prop_assert!(segs[k - 1].class != s.class); }
            }
            prop_assert_eq!(next, classes.len());
        }
    }
}
