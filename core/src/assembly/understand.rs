//! The streaming classifier: one observation per frame in (the hand's joints, the parts'
//! visibility and poses), one result per frame out, `delay` frames later, then segments.
//!
//! Per frame: the working fingertip's positions over a window centred on the frame,
//! expressed in the base plate's frame (its last seen pose), give the motion histogram y;
//! the parts' visibility vector is x; the naive-Bayes fusion of p(y | c) and p(x | c)
//! (either may be left out) goes through the HMM forward filter. The window is centred so
//! that a frame's motion is judged by what happens around it, which costs a fixed delay
//! of half a window.

use alloc::collections::VecDeque;
use alloc::string::String;
use alloc::vec::Vec;
use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::fusion::{argmax, softmax};
use super::params::{AssemblyParams, HandModel, PartsModel};
use super::temporal::{segments, ForwardFilter, Segment, TemporalConfig};
use super::Action;
use crate::recognizer::landmarks::LANDMARKS;

/// Which point of the hand's 21 landmarks is tracked for its motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TrackedPoint {
    /// The index fingertip (as in the real tracks).
    #[default]
    IndexTip,
    /// The wrist.
    Wrist,
    /// The middle finger's knuckle: far from a screwing grip's axis, so it sweeps widest.
    MiddleKnuckle,
    /// The mean of the wrist and the four knuckles.
    PalmCentre,
    /// The mean of the thumb, index and middle fingertips.
    Grip,
}

impl TrackedPoint {
    /// Every choice, for fitting.
    pub const ALL: [TrackedPoint; 5] = [
        TrackedPoint::IndexTip,
        TrackedPoint::Wrist,
        TrackedPoint::MiddleKnuckle,
        TrackedPoint::PalmCentre,
        TrackedPoint::Grip,
    ];

    /// The point of `joints`.
    #[must_use]
    pub fn of(self, joints: &[[f32; 3]; LANDMARKS]) -> Vec3 {
        let mean = |idx: &[usize]| {
            idx.iter()
                .fold(Vec3::ZERO, |a, &i| a + Vec3::from_array(joints[i]))
                / idx.len() as f32
        };
        match self {
            TrackedPoint::IndexTip => Vec3::from_array(joints[8]),
            TrackedPoint::Wrist => Vec3::from_array(joints[0]),
            TrackedPoint::MiddleKnuckle => Vec3::from_array(joints[9]),
            TrackedPoint::PalmCentre => mean(&[0, 5, 9, 13, 17]),
            TrackedPoint::Grip => mean(&[4, 8, 12]),
        }
    }
}

/// Which features the classifier uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Features {
    /// The hand's motion only.
    Hand,
    /// The parts' state only.
    Parts,
    /// Both, fused.
    #[default]
    Both,
}

/// A part's pose on the table: position and yaw about the table normal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanarPose {
    /// Millimetres.
    pub x_mm: f32,
    /// Millimetres.
    pub y_mm: f32,
    /// Degrees, counter-clockwise seen from above.
    pub yaw_deg: f32,
}

impl PlanarPose {
    /// A table point in this pose's frame.
    #[must_use]
    pub fn to_local(&self, p: Vec3) -> Vec3 {
        let (s, c) = libm::sincosf(-self.yaw_deg.to_radians());
        let d = p - Vec3::new(self.x_mm, self.y_mm, 0.0);
        Vec3::new(c * d.x - s * d.y, s * d.x + c * d.y, d.z)
    }

    /// `other` (a table pose) in this pose's frame.
    #[must_use]
    pub fn relative(&self, other: &PlanarPose) -> PlanarPose {
        let p = self.to_local(Vec3::new(other.x_mm, other.y_mm, 0.0));
        PlanarPose {
            x_mm: p.x,
            y_mm: p.y,
            yaw_deg: crate::parts::detect::wrap_deg(other.yaw_deg - self.yaw_deg),
        }
    }
}

/// One part as the parts half saw it in a frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PartSighting {
    /// Visibility in [0, 1].
    pub visibility: f32,
    /// Its table pose when found.
    pub pose: Option<PlanarPose>,
}

/// What one frame shows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Observation {
    /// The working hand's 21 landmarks in the table frame (millimetres), when found.
    pub joints: Option<[[f32; 3]; LANDMARKS]>,
    /// The parts in the parts model's order (gear, shaft, base), when the parts half ran.
    pub parts: Option<Vec<PartSighting>>,
}

/// The result for one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameResult {
    /// The frame's index.
    pub frame: usize,
    /// The filtered class probabilities, in [`Action::ALL`] order.
    pub p: [f32; 3],
    /// The fused probabilities of this frame alone, before the filter.
    pub instant: [f32; 3],
    /// The most probable class.
    pub class: Action,
    /// Whether the hand's motion took part.
    pub hand_used: bool,
    /// Whether the parts' state took part.
    pub parts_used: bool,
}

/// A part's pose before or after a segment, in the base plate's frame (the base's own in
/// the table frame).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartPose {
    /// The part's name.
    pub part: String,
    /// `"base"` (relative to the base plate) or `"table"`.
    pub frame: String,
    /// The pose.
    #[serde(flatten)]
    pub pose: PlanarPose,
}

/// A segment with what a robot needs to repeat it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskSegment {
    /// The class.
    pub class: Action,
    /// First frame.
    pub start: usize,
    /// Last frame (inclusive).
    pub end: usize,
    /// The parts the action works on (Screw: shaft into base; Insert: gear onto shaft).
    pub parts: Vec<String>,
    /// The parts' last known poses before the segment.
    pub before: Vec<PartPose>,
    /// Their first known poses after it.
    pub after: Vec<PartPose>,
}

/// Why the classifier cannot start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnderstandError {
    /// The parameter file lacks a model the features need.
    #[error("the parameter file has no `{0}` model, which --features needs; fit one with `hrc-station assembly fit`")]
    MissingModel(&'static str),
}

/// One frame's features, `delay` frames after it went in.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameFeatures {
    /// The frame's index.
    pub frame: usize,
    /// The tracked joint's positions in the base plate's frame over the window centred on
    /// the frame (frames without a hand left out).
    pub track: Vec<Vec3>,
    /// The parts' visibility vector, when the parts half ran.
    pub parts: Option<[f32; 3]>,
}

/// The feature half of the classifier: windows of the tracked joint in the base plate's
/// frame, and the parts' visibility, aligned frame by frame. `assembly fit` takes the
/// same features as `understand`.
#[derive(Debug, Clone)]
pub struct FeatureStream {
    window_len: usize,
    point: TrackedPoint,
    /// The last `window_len` observations: (frame, tracked joint in the base frame).
    window: VecDeque<(usize, Option<Vec3>)>,
    /// Parts evidence waiting for its frame's turn (the hand's is judged `delay` late).
    pending_parts: VecDeque<Option<[f32; 3]>>,
    base_pose: Option<PlanarPose>,
    /// Per frame: the known table poses of the parts.
    poses: Vec<Vec<Option<PlanarPose>>>,
    next_in: usize,
    next_out: usize,
}

impl FeatureStream {
    /// A stream of windows of `window_len` frames (1: no hand motion, no delay) of `point`.
    #[must_use]
    pub fn new(window_len: usize, point: TrackedPoint) -> FeatureStream {
        FeatureStream {
            window_len: window_len.max(1),
            point,
            window: VecDeque::new(),
            pending_parts: VecDeque::new(),
            base_pose: None,
            poses: Vec::new(),
            next_in: 0,
            next_out: 0,
        }
    }

    /// Frames between an observation going in and its features coming out.
    #[must_use]
    pub fn delay(&self) -> usize {
        self.window_len / 2
    }

    /// Takes the next frame's observation; returns the features of the frame `delay`
    /// earlier once there are some.
    pub fn push(&mut self, obs: &Observation) -> Option<FrameFeatures> {
        let frame = self.next_in;
        self.next_in += 1;
        let sightings = obs.parts.as_deref().unwrap_or(&[]);
        if let Some(base) = sightings.get(2).and_then(|s| s.pose) {
            self.base_pose = Some(base);
        }
        self.poses.push(sightings.iter().map(|s| s.pose).collect());
        let joint = obs
            .joints
            .map(|j| self.point.of(&j))
            .filter(|p| p.is_finite())
            .map(|p| self.base_pose.map_or(p, |b| b.to_local(p)));
        self.window.push_back((frame, joint));
        while self.window.len() > self.window_len {
            self.window.pop_front();
        }
        let x = obs.parts.as_ref().and_then(|s| {
            let v: Vec<f32> = s.iter().map(|s| s.visibility).collect();
            <[f32; 3]>::try_from(v.as_slice()).ok()
        });
        self.pending_parts.push_back(x);
        (frame >= self.delay()).then(|| self.emit())
    }

    /// The features of the frames still held back (the end of the video: their windows
    /// are cut short).
    pub fn flush(&mut self) -> Vec<FrameFeatures> {
        let mut out = Vec::new();
        while self.next_out < self.next_in {
            // Drop the oldest positions as the window's centre moves past the last frame.
            let centre = self.next_out;
            let half = self.delay();
            while self.window.front().is_some_and(|(f, _)| *f + half < centre) {
                self.window.pop_front();
            }
            out.push(self.emit());
        }
        out
    }

    fn emit(&mut self) -> FrameFeatures {
        let frame = self.next_out;
        self.next_out += 1;
        FrameFeatures {
            frame,
            track: self.window.iter().filter_map(|(_, p)| *p).collect(),
            parts: self.pending_parts.pop_front().flatten(),
        }
    }
}

/// The streaming classifier.
#[derive(Debug, Clone)]
pub struct Understanding {
    hand: Option<HandModel>,
    parts: Option<PartsModel>,
    temporal: TemporalConfig,
    filter: ForwardFilter,
    features: FeatureStream,
    classes: Vec<Action>,
}

impl Understanding {
    /// A classifier with the parameters' models for `features`.
    ///
    /// # Errors
    /// [`UnderstandError::MissingModel`] when a needed model is absent.
    pub fn new(
        params: &AssemblyParams,
        features: Features,
    ) -> Result<Understanding, UnderstandError> {
        let hand = match features {
            Features::Parts => None,
            _ => Some(
                params
                    .joints
                    .clone()
                    .ok_or(UnderstandError::MissingModel("joints"))?,
            ),
        };
        let parts = match features {
            Features::Hand => None,
            _ => Some(
                params
                    .parts
                    .clone()
                    .ok_or(UnderstandError::MissingModel("parts"))?,
            ),
        };
        let window = hand.as_ref().map_or(1, |h| h.motion.window);
        let point = hand.as_ref().map_or(TrackedPoint::default(), |h| h.point);
        Ok(Understanding {
            hand,
            parts,
            temporal: params.temporal,
            filter: ForwardFilter::new(&params.temporal),
            features: FeatureStream::new(window, point),
            classes: Vec::new(),
        })
    }

    /// Frames between an observation going in and its result coming out.
    #[must_use]
    pub fn delay(&self) -> usize {
        self.features.delay()
    }

    /// Takes the next frame's observation; returns the result of the frame `delay` earlier
    /// once there is one.
    pub fn push(&mut self, obs: &Observation) -> Option<FrameResult> {
        let f = self.features.push(obs)?;
        Some(self.push_features(&f))
    }

    /// The results of the frames still held back.
    pub fn flush(&mut self) -> Vec<FrameResult> {
        let held = self.features.flush();
        held.iter().map(|f| self.push_features(f)).collect()
    }

    /// Classifies one frame's features (what [`Understanding::push`] does once the
    /// features are out): for replaying features taken once, as `assembly fit` does when
    /// it chooses the temporal settings.
    pub fn push_features(&mut self, f: &FrameFeatures) -> FrameResult {
        let mut sum = [0.0f32; 3];
        let mut hand_used = false;
        if let Some(h) = &self.hand {
            if let Ok(l) = h.log_likelihoods(&f.track, Vec3::Z) {
                for k in 0..3 {
                    sum[k] += l[k] * self.temporal.hand_weight;
                }
                hand_used = true;
            }
        }
        let mut parts_used = false;
        if let (Some(m), Some(x)) = (&self.parts, f.parts) {
            if let Some(l) = m.likelihoods.log_likelihoods(&x) {
                for k in 0..3 {
                    sum[k] += l[k] * self.temporal.parts_weight;
                }
                parts_used = true;
            }
        }
        let instant = softmax(sum);
        let p = self.filter.step(sum);
        let class = argmax(&p);
        self.classes.push(class);
        FrameResult {
            frame: f.frame,
            p,
            instant,
            class,
            hand_used,
            parts_used,
        }
    }

    /// The segments of every frame emitted so far, with the parts and their poses: a
    /// part's pose before a segment is its median over the segment before it (after: the
    /// segment after it), so a passing false match does not become the task.
    #[must_use]
    pub fn segments(&self, part_names: &[&str]) -> Vec<TaskSegment> {
        let segs = segments(&self.classes, self.temporal.min_segment);
        (0..segs.len())
            .map(|k| {
                let s = &segs[k];
                let before = k
                    .checked_sub(1)
                    .map_or(0..0, |j| segs[j].start..segs[j].end + 1);
                let after = segs.get(k + 1).map_or(0..0, |n| n.start..n.end + 1);
                self.task(s, before, after, part_names)
            })
            .collect()
    }

    fn task(
        &self,
        s: &Segment,
        before: core::ops::Range<usize>,
        after: core::ops::Range<usize>,
        names: &[&str],
    ) -> TaskSegment {
        let involved: &[usize] = match s.class {
            Action::Screw => &[1, 2],
            Action::Insert => &[0, 1],
            Action::Other => &[],
        };
        let describe = |frames: core::ops::Range<usize>| -> Vec<PartPose> {
            involved
                .iter()
                .filter_map(|&k| {
                    let name = String::from(*names.get(k)?);
                    let seen = |k: usize, f: usize| {
                        self.features
                            .poses
                            .get(f)
                            .and_then(|p| p.get(k).copied().flatten())
                    };
                    if k == 2 {
                        let poses: Vec<PlanarPose> =
                            frames.clone().filter_map(|f| seen(2, f)).collect();
                        return Some(PartPose {
                            part: name,
                            frame: String::from("table"),
                            pose: median_pose(&poses)?,
                        });
                    }
                    // Relative to the base in the same frame, where both were seen.
                    let relative: Vec<PlanarPose> = frames
                        .clone()
                        .filter_map(|f| Some(seen(2, f)?.relative(&seen(k, f)?)))
                        .collect();
                    if let Some(pose) = median_pose(&relative) {
                        return Some(PartPose {
                            part: name,
                            frame: String::from("base"),
                            pose,
                        });
                    }
                    let table: Vec<PlanarPose> =
                        frames.clone().filter_map(|f| seen(k, f)).collect();
                    Some(PartPose {
                        part: name,
                        frame: String::from("table"),
                        pose: median_pose(&table)?,
                    })
                })
                .collect()
        };
        TaskSegment {
            class: s.class,
            start: s.start,
            end: s.end,
            parts: involved
                .iter()
                .filter_map(|&k| names.get(k).map(|n| String::from(*n)))
                .collect(),
            before: describe(before),
            after: describe(after),
        }
    }
}

/// The per-coordinate median of poses (yaw about the first one's, so the wrap at ±180°
/// does not split them); `None` when empty.
fn median_pose(poses: &[PlanarPose]) -> Option<PlanarPose> {
    let first = poses.first()?;
    let median = |mut v: Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    let wrap = crate::parts::detect::wrap_deg;
    Some(PlanarPose {
        x_mm: median(poses.iter().map(|p| p.x_mm).collect()),
        y_mm: median(poses.iter().map(|p| p.y_mm).collect()),
        yaw_deg: wrap(
            first.yaw_deg
                + median(
                    poses
                        .iter()
                        .map(|p| wrap(p.yaw_deg - first.yaw_deg))
                        .collect(),
                ),
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::fusion::{ClassLikelihoods, Gaussian};
    use crate::assembly::motion::MotionConfig;
    use crate::assembly::params::PARAMS_VERSION;
    use core::f32::consts::TAU;

    fn params() -> AssemblyParams {
        let g = |m: &[f32], v: f32| Gaussian {
            mean: m.to_vec(),
            var: alloc::vec![v; m.len()],
        };
        AssemblyParams {
            version: PARAMS_VERSION,
            fitted_on: String::new(),
            tracks: None,
            joints: Some(HandModel {
                point: TrackedPoint::IndexTip,
                motion: MotionConfig {
                    still_extent: 2.0,
                    ..MotionConfig::default()
                },
                likelihoods: ClassLikelihoods {
                    screw: g(&[1.0, 0.0, 0.0, 0.0, 0.0], 0.02),
                    insert: g(&[0.0, 0.0, 0.0, 1.0, 0.0], 0.02),
                    other: g(&[0.5; 5], 0.2),
                },
            }),
            parts: Some(PartsModel::design()),
            temporal: TemporalConfig::default(),
        }
    }

    /// A take: 30 still frames, 60 circling about the base's hole, 30 still, 40 moving down.
    fn take() -> Vec<(Action, Observation)> {
        let base = PlanarPose {
            x_mm: 20.0,
            y_mm: -10.0,
            yaw_deg: 30.0,
        };
        let seen = |v: [f32; 3]| {
            Some(
                v.iter()
                    .enumerate()
                    .map(|(k, &visibility)| PartSighting {
                        visibility,
                        pose: (visibility > 0.5).then_some(if k == 2 {
                            base
                        } else {
                            PlanarPose {
                                x_mm: 100.0 + k as f32,
                                y_mm: 0.0,
                                yaw_deg: 0.0,
                            }
                        }),
                    })
                    .collect(),
            )
        };
        let mut v = Vec::new();
        let hand = |p: Vec3| {
            let mut j = [[0.0; 3]; LANDMARKS];
            j[8] = p.to_array();
            Some(j)
        };
        for k in 0..30 {
            v.push((
                Action::Other,
                Observation {
                    joints: hand(Vec3::new(0.0, -200.0 + (k % 2) as f32 * 0.3, 50.0)),
                    parts: seen([1.0, 1.0, 1.0]),
                },
            ));
        }
        for k in 0..60 {
            let a = TAU * k as f32 / 20.0;
            v.push((
                Action::Screw,
                Observation {
                    joints: hand(Vec3::new(30.0 * libm::cosf(a), 30.0 * libm::sinf(a), 60.0)),
                    parts: seen([1.0, 0.0, 0.0]),
                },
            ));
        }
        for _ in 0..30 {
            v.push((
                Action::Other,
                Observation {
                    joints: hand(Vec3::new(0.0, -200.0, 50.0)),
                    parts: seen([1.0, 1.0, 1.0]),
                },
            ));
        }
        for k in 0..40 {
            v.push((
                Action::Insert,
                Observation {
                    joints: hand(Vec3::new(0.0, 0.0, 120.0 - 2.0 * k as f32)),
                    parts: seen([0.0, 0.0, 0.0]),
                },
            ));
        }
        v
    }

    fn run(features: Features) -> (Vec<FrameResult>, Understanding) {
        let mut u = Understanding::new(&params(), features).unwrap();
        let mut out: Vec<FrameResult> = take().iter().filter_map(|(_, o)| u.push(o)).collect();
        out.extend(u.flush());
        (out, u)
    }

    #[test]
    fn every_frame_gets_one_result_in_order() {
        for f in [Features::Hand, Features::Parts, Features::Both] {
            let (out, _) = run(f);
            assert_eq!(out.len(), take().len(), "{f:?}");
            assert!(out.iter().enumerate().all(|(i, r)| r.frame == i));
            assert!(out
                .iter()
                .all(|r| (r.p.iter().sum::<f32>() - 1.0).abs() < 1e-4));
        }
    }

    #[test]
    fn a_clear_take_is_classified_and_segmented() {
        let (out, u) = run(Features::Both);
        let truth: Vec<Action> = take().iter().map(|(c, _)| *c).collect();
        let right = out
            .iter()
            .zip(&truth)
            .filter(|(r, t)| r.class == **t)
            .count();
        assert!(
            right as f32 >= 0.9 * truth.len() as f32,
            "{right}/{}",
            truth.len()
        );
        let segs = u.segments(&["gear", "shaft", "base"]);
        let classes: Vec<Action> = segs.iter().map(|s| s.class).collect();
        assert_eq!(
            classes,
            [Action::Other, Action::Screw, Action::Other, Action::Insert]
        );
        // The screw works on shaft and base; the base's pose is in the table frame.
        let screw = &segs[1];
        assert_eq!(screw.parts, ["shaft", "base"]);
        let base = screw.before.iter().find(|p| p.part == "base").unwrap();
        assert_eq!(base.frame, "table");
        let shaft = screw.before.iter().find(|p| p.part == "shaft").unwrap();
        assert_eq!(shaft.frame, "base");
    }

    #[test]
    fn a_missing_model_is_a_typed_error() {
        let mut p = params();
        p.joints = None;
        assert_eq!(
            Understanding::new(&p, Features::Both).unwrap_err(),
            UnderstandError::MissingModel("joints")
        );
        assert!(Understanding::new(&p, Features::Parts).is_ok());
    }

    #[test]
    fn frames_without_anything_seen_are_still_answered() {
        let mut u = Understanding::new(&params(), Features::Both).unwrap();
        let mut n = 0;
        for _ in 0..40 {
            n += usize::from(u.push(&Observation::default()).is_some());
        }
        n += u.flush().len();
        assert_eq!(n, 40);
    }

    #[test]
    fn relative_poses_undo_the_base_pose() {
        let b = PlanarPose {
            x_mm: 10.0,
            y_mm: 20.0,
            yaw_deg: 90.0,
        };
        let p = b.to_local(Vec3::new(10.0, 30.0, 5.0));
        assert!((p - Vec3::new(10.0, 0.0, 5.0)).length() < 1e-4, "{p}");
        let r = b.relative(&PlanarPose {
            x_mm: 0.0,
            y_mm: 20.0,
            yaw_deg: 100.0,
        });
        assert!(
            (r.x_mm - 0.0).abs() < 1e-4
                && (r.y_mm - 10.0).abs() < 1e-4
                && (r.yaw_deg - 10.0).abs() < 1e-3,
            "{r:?}"
        );
    }
}
