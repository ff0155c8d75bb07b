//! The demonstrating hand: MediaPipe's landmark net ([`LandmarkNet`]) found anywhere in the
//! table camera's frame and tracked from frame to frame, its 21 landmarks lifted into the
//! table frame (millimetres), and the net's measured error for the synthetic evaluation.
//!
//! * [`HandTracker`] — finding and tracking. While the last frame had a hand, this frame's
//!   crop follows from its landmarks ([`Roi::from_landmarks`], MediaPipe's tracking rule) and
//!   the hand is kept while the net's presence stays at or above
//!   [`HandTrackerConfig::min_presence`]. Without one it searches: the recogniser's classical
//!   stage (skin mask, regions, read as hands; [`Recognizer`] without a net) proposes
//!   regions, the largest [`HandTrackerConfig::max_search_runs`] are cropped
//!   ([`Roi::around_box`]) and the most present crop above the threshold wins; when none is,
//!   the most present is looked at again framed on its own landmarks, then the whole frame
//!   once. A search that finds nothing is tried again only every
//!   [`HandTrackerConfig::search_every`] frames, so an empty table costs one classical pass
//!   and a few net runs every K frames. On the real webcam photos the search puts the hand
//!   in its labelled box on 87.9 % of them (`native/tests/hand_tracker.rs`).
//! * [`lift_to_table`] — landmarks (frame pixels) to table millimetres, from a depth frame
//!   or from an assumed hand height.
//! * [`NET_NOISE_PALM`], [`net_noise_mm`], [`noisy_joints`] — true joints made to look like
//!   the net's reading of them.

use crate::image::ImageView;
use crate::parts::camera::CameraCalibration;
use crate::recognizer::landmarks::{Roi, FINGER_MCP, LANDMARKS, WRIST};
use crate::recognizer::{
    CloserLookConfig, LandmarkNet, Recognizer, RecognizerConfig, Verdict, VerifierConfig,
};
use alloc::vec::Vec;
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// 21 landmarks or joints: `[x, y, z]` each.
pub type Joints = [[f32; 3]; LANDMARKS];

/// How the tracker finds and keeps the hand.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct HandTrackerConfig {
    /// A crop holds the hand when the net's presence score reaches this; a tracked hand is
    /// kept while it does.
    pub min_presence: f32,
    /// Net runs per search frame on candidate regions: the largest this many are looked at
    /// (at most two more when none holds a hand: `second_look`, `whole_frame_fallback`).
    pub max_search_runs: usize,
    /// After a search that found nothing, the next one is this many frames later (1 = every
    /// frame; 0 is taken as 1). A hand lost while tracked is searched for at once.
    pub search_every: u32,
    /// Search crop side = this × the candidate region's longer side.
    pub box_margin: f32,
    /// Tracking crop side = this × the landmarks' extent in the hand's own upright frame.
    pub track_scale: f32,
    /// When no region's crop reaches the presence threshold, one more run on the most
    /// present one's landmarks, framed as tracking frames them (a loose box crop often
    /// holds a hand the net sees only dimly).
    pub second_look: bool,
    /// When no region holds a hand, one more run on the whole frame (a hand whose skin
    /// merged with the background, or that the mask missed).
    pub whole_frame_fallback: bool,
    /// The classical stage's working width for the search (as the recogniser's learned
    /// check uses it: the regions need little detail)…
    pub search_work_width: u32,
    /// … and height.
    pub search_work_height: u32,
}

impl Default for HandTrackerConfig {
    fn default() -> Self {
        HandTrackerConfig {
            min_presence: 0.5,
            max_search_runs: 3,
            search_every: 5,
            box_margin: 1.5,
            track_scale: 1.5,
            second_look: true,
            whole_frame_fallback: true,
            search_work_width: 160,
            search_work_height: 120,
        }
    }
}

impl HandTrackerConfig {
    /// The classical recogniser's configuration for the search: the default one at the
    /// search's working size, with no closer look (its crop's regions would replace the
    /// frame's) and no learned stage.
    #[must_use]
    pub fn search_config(&self) -> RecognizerConfig {
        let base = RecognizerConfig::default();
        RecognizerConfig {
            work_width: self.search_work_width,
            work_height: self.search_work_height,
            closer_look: CloserLookConfig {
                max_palm_px: 0.0,
                ..base.closer_look
            },
            landmarks: VerifierConfig {
                enabled: false,
                ..base.landmarks
            },
            ..base
        }
    }
}

/// The hand in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedHand {
    /// The 21 landmarks (wrist, thumb CMC–tip, index … little MCP–tip), frame pixels; `z`
    /// relative to the wrist in the same pixel scale, larger = farther from the camera.
    pub points_px: Joints,
    /// The net's hand-presence score, at least [`HandTrackerConfig::min_presence`].
    pub presence: f32,
    /// The crop the landmarks were read from.
    pub roi: Roi,
    /// The hand was found by a search this frame (first sight, or after losing it), not
    /// followed from the last frame.
    pub reacquired: bool,
}

/// The landmark net, finding and tracking one hand. One per camera; feed it every frame.
#[derive(Debug, Clone)]
pub struct HandTracker {
    net: LandmarkNet,
    config: HandTrackerConfig,
    finder: Recognizer,
    state: TrackState,
    boxes: Vec<[u32; 4]>,
}

impl HandTracker {
    /// A tracker with no hand yet. A search size the recogniser refuses
    /// ([`RecognizerConfig::validate`]) falls back to the recogniser's default.
    #[must_use]
    pub fn new(net: LandmarkNet, config: HandTrackerConfig) -> HandTracker {
        let finder = Recognizer::new(config.search_config()).unwrap_or_default();
        HandTracker {
            net,
            config,
            finder,
            state: TrackState::default(),
            boxes: Vec::new(),
        }
    }

    /// The configuration in use.
    #[must_use]
    pub fn config(&self) -> &HandTrackerConfig {
        &self.config
    }

    /// The hand in `frame`, or `None` (no hand, or no search due this frame).
    pub fn track(&mut self, frame: ImageView<'_>) -> Option<TrackedHand> {
        let HandTracker {
            net,
            config,
            finder,
            state,
            boxes,
        } = self;
        state.step(
            config,
            (frame.width(), frame.height()),
            boxes,
            |roi| net.landmarks(&frame, roi),
            |out| candidate_boxes(finder, &frame, out),
        )
    }

    /// Forgets the hand: the next frame is searched.
    pub fn reset(&mut self) {
        self.state = TrackState::default();
    }
}

/// The classical stage's regions in `frame` that may be the hand, largest first, into `out`.
fn candidate_boxes(finder: &mut Recognizer, frame: &ImageView<'_>, out: &mut Vec<[u32; 4]>) {
    out.clear();
    // The observation lists the analysed regions largest first (ties by label). Regions it
    // calls a face or a palmless strip stay: skipping them lost 2.6 % of the webcam hands
    // (native/tests/hand_tracker.rs, 77.1 against 79.7 % in the box).
    for c in &finder.process(frame).candidates {
        if c.verdict != Verdict::TooSmall {
            out.push(c.bbox);
        }
    }
}

/// The tracking state machine, apart from the net and the classical stage so that its
/// bookkeeping is tested without a model.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct TrackState {
    /// The crop for the next frame, while a hand is tracked.
    next: Option<Roi>,
    /// Frames still to skip before the next search.
    wait: u32,
}

impl TrackState {
    /// One frame of `width × height`: `run` reads a crop (landmarks, presence), `find`
    /// lists candidate boxes largest first into its argument (`boxes` is its reused buffer).
    fn step(
        &mut self,
        config: &HandTrackerConfig,
        (width, height): (u32, u32),
        boxes: &mut Vec<[u32; 4]>,
        mut run: impl FnMut(Roi) -> Option<(Joints, f32)>,
        find: impl FnOnce(&mut Vec<[u32; 4]>),
    ) -> Option<TrackedHand> {
        let min = config.min_presence;
        if let Some(roi) = self.next.take() {
            match run(roi) {
                Some((points, presence)) if presence >= min => {
                    self.next = Some(Roi::from_landmarks(&points, config.track_scale));
                    return Some(TrackedHand {
                        points_px: points,
                        presence,
                        roi,
                        reacquired: false,
                    });
                }
                // Lost: search this very frame.
                _ => self.wait = 0,
            }
        }
        if self.wait > 0 {
            self.wait -= 1;
            return None;
        }
        find(boxes);
        let mut best: Option<TrackedHand> = None;
        for &b in boxes.iter().take(config.max_search_runs) {
            let roi = Roi::around_box(b, config.box_margin);
            let Some((points, presence)) = run(roi) else {
                continue;
            };
            // The first of equals, so the largest region wins a tie.
            if best.is_none_or(|h| presence > h.presence) {
                best = Some(TrackedHand {
                    points_px: points,
                    presence,
                    roi,
                    reacquired: true,
                });
            }
        }
        let found = |b: &Option<TrackedHand>| b.is_some_and(|h| h.presence >= min);
        if let (false, true, Some(dim)) = (found(&best), config.second_look, best) {
            let roi = Roi::from_landmarks(&dim.points_px, config.track_scale);
            if let Some((points, presence)) = run(roi).filter(|r| r.1 > dim.presence) {
                best = Some(TrackedHand {
                    points_px: points,
                    presence,
                    roi,
                    reacquired: true,
                });
            }
        }
        if !found(&best) && config.whole_frame_fallback {
            let (w, h) = (width as f32, height as f32);
            let roi = Roi {
                centre: [w * 0.5, h * 0.5],
                size: w.max(h),
                rotation: 0.0,
            };
            if let Some((points, presence)) = run(roi) {
                best = Some(TrackedHand {
                    points_px: points,
                    presence,
                    roi,
                    reacquired: true,
                });
            }
        }
        match best.filter(|h| h.presence >= min) {
            Some(hand) => {
                self.next = Some(Roi::from_landmarks(&hand.points_px, config.track_scale));
                Some(hand)
            }
            None => {
                self.wait = config.search_every.max(1) - 1;
                None
            }
        }
    }
}

/// Half the side of the square of depth pixels whose median is a landmark's depth (5 × 5).
const DEPTH_RADIUS: i64 = 2;

/// The 21 landmarks of `points_px` (frame pixels, `z` relative in pixels as
/// [`TrackedHand::points_px`]) in the table frame, millimetres.
///
/// * **With a depth frame** (`depth_mm`: values in mm along the optical axis, 0 = no
///   reading, rows of `width`, registered to the colour image; a different size is scaled
///   to it), each landmark is the point at its depth on the ray through its pixel; its depth
///   is the median of the valid readings in the 5 × 5 pixels around it, so one missing or
///   flying pixel at a finger's edge does not throw it. A landmark with no valid reading
///   near it takes the hand's depth (the median over the landmarks that have one of depth
///   less the net's relative z) plus its own relative z. With no valid reading at any
///   landmark the frame is treated as absent.
/// * **Without**, each landmark is where its ray meets the plane `z = assumed_height_mm −
///   dz`, `dz` being the net's relative z in millimetres: pixels × distance along the
///   optical axis to the `assumed_height_mm` plane ÷ focal length. The net's z is relative
///   to the wrist and grows away from the camera; looking down at the table, away from the
///   camera is down, so the wrist sits at the assumed height and a fingertip the net puts
///   farther off sits lower. Every point stays on its pixel's ray, so it projects back onto
///   the landmark exactly, whatever the height error.
///
/// `None` when a ray does not meet its plane in front of the camera, a value is not
/// finite, or the depth frame is malformed (width 0, or a length that is not a whole
/// number of rows).
#[must_use]
pub fn lift_to_table(
    points_px: &Joints,
    calibration: &CameraCalibration,
    depth_mm: Option<(&[u16], u32)>,
    assumed_height_mm: f32,
) -> Option<Joints> {
    let intr = &calibration.intrinsics;
    let focal = 0.5 * (intr.fx + intr.fy);
    if !focal.is_finite() || focal <= 0.0 || points_px.iter().flatten().any(|v| !v.is_finite()) {
        return None;
    }
    let depths = match depth_mm {
        Some((data, width)) => Some(landmark_depths(points_px, calibration, data, width)?),
        None => None,
    };
    let mut out = [[0.0f32; 3]; LANDMARKS];
    match depths.filter(|d| d.iter().any(Option::is_some)) {
        Some(depths) => {
            // The hand's depth at relative z 0, from the landmarks that have a reading.
            let mut offsets = [0.0f32; LANDMARKS];
            let mut n = 0;
            for (p, d) in points_px.iter().zip(&depths) {
                if let Some(d) = *d {
                    if let Some(slot) = offsets.get_mut(n) {
                        *slot = d - p[2] * d / focal;
                        n += 1;
                    }
                }
            }
            let base = median_f32(offsets.get_mut(..n)?)?;
            let cam_to_table = calibration.table_to_camera().inverse();
            for ((o, p), d) in out.iter_mut().zip(points_px).zip(&depths) {
                let d = d.unwrap_or(base + p[2] * base / focal);
                let cam = intr.ray(Vec2::new(p[0], p[1])) * d;
                *o = cam_to_table.apply(cam).to_array();
            }
        }
        None => {
            let to_cam = calibration.table_to_camera();
            for (o, p) in out.iter_mut().zip(points_px) {
                let uv = Vec2::new(p[0], p[1]);
                let on_plane = calibration.table_point(uv, assumed_height_mm)?;
                let dist = to_cam.apply(on_plane).z;
                let dz_mm = p[2] * dist / focal;
                *o = calibration
                    .table_point(uv, assumed_height_mm - dz_mm)?
                    .to_array();
            }
        }
    }
    out.iter().flatten().all(|v| v.is_finite()).then_some(out)
}

/// Each landmark's depth (mm along the optical axis): the median of the valid readings
/// around it; `None` for the frame when it is malformed.
fn landmark_depths(
    points_px: &Joints,
    calibration: &CameraCalibration,
    data: &[u16],
    width: u32,
) -> Option<[Option<f32>; LANDMARKS]> {
    let w = width as usize;
    if w == 0 || !data.len().is_multiple_of(w) {
        return None;
    }
    let h = data.len() / w;
    let intr = &calibration.intrinsics;
    let sx = w as f32 / intr.width.max(1) as f32;
    let sy = h as f32 / intr.height.max(1) as f32;
    let mut out = [None; LANDMARKS];
    for (o, p) in out.iter_mut().zip(points_px) {
        let (cx, cy) = (
            libm::floorf(p[0] * sx) as i64,
            libm::floorf(p[1] * sy) as i64,
        );
        let mut near = [0u16; 25];
        let mut n = 0;
        for y in (cy - DEPTH_RADIUS)..=(cy + DEPTH_RADIUS) {
            for x in (cx - DEPTH_RADIUS)..=(cx + DEPTH_RADIUS) {
                if x < 0 || y < 0 || x as usize >= w || y as usize >= h {
                    continue;
                }
                let v = data.get(y as usize * w + x as usize).copied().unwrap_or(0);
                if let (true, Some(slot)) = (v > 0, near.get_mut(n)) {
                    *slot = v;
                    n += 1;
                }
            }
        }
        if let Some(found) = near.get_mut(..n).filter(|s| !s.is_empty()) {
            found.sort_unstable();
            *o = found.get((n - 1) / 2).map(|&v| f32::from(v));
        }
    }
    Some(out)
}

/// The median of `v` (the lower of the middle two); `None` when empty.
fn median_f32(v: &mut [f32]) -> Option<f32> {
    v.sort_unstable_by(f32::total_cmp);
    v.get(v.len().checked_sub(1)? / 2).copied()
}

/// The net's landmark error, pooled over landmarks and axes: the standard deviation of one
/// landmark coordinate (x or y, frame pixels) across crops of the same hand, in units of
/// the hand's palm length (wrist to middle-finger knuckle).
///
/// Measured with `scripts/measure-net-noise.sh` (`native/examples/net_noise.rs`, the full
/// model, 8 draws per photo, seed 1): each real photo of `webcam-scenes` (from its labelled
/// box) and `asl-digits` is framed on its own landmarks as tracking frames it, then read
/// from crops shifted by up to ±5 % of their side, scaled by up to ±8 % and turned by up to
/// ±8° (uniform). The figure is the RMS over photos, landmarks and the x and y axes of each
/// landmark's spread across the draws: the part that changes from frame to frame, since
/// each tracked frame's crop differs from the last by about such a perturbation.
///
/// | photos | jitter x/y | relative z jitter | offset x/y |
/// |---|---|---|---|
/// | webcam-scenes, 336 with a hand (4 without) | 0.0296 | 0.0162 | 0.0204 |
/// | asl-digits, 589 | 0.0166 | 0.0110 | 0.0126 |
/// | pooled, 925 | **0.0222** | 0.0132 | 0.0159 |
///
/// *Offset* is the RMS of the draws' mean less the tracking crop's own reading: how far the
/// reading shifts with the framing, which a still hand keeps while its crop stays put (not
/// the bias against the true joints: these photos have no labelled joints). *Relative z*
/// is the net's depth relative to the wrist, in the same pixel scale. With the crop at 1.3
/// × the landmarks' extent instead of the tracker's 1.5 the pooled jitter was 0.031.
pub const NET_NOISE_PALM: f32 = 0.0222;

/// Each landmark's share of [`NET_NOISE_PALM`] (its own x/y spread ÷ the pooled one; the
/// RMS over the 21 is 1), measured with it on the pooled photos. The index fingertip (1.43)
/// and the wrist (1.34, the crop's edge) move most, then the middle and ring fingertips
/// (1.2); the thumb's middle joints least (0.73–0.76).
pub const NET_NOISE_SHAPE: [f32; LANDMARKS] = [
    1.342, 0.980, 0.732, 0.757, 0.983, 0.989, 0.975, 0.993, 1.431, 0.955, 0.964, 0.920, 1.208,
    0.875, 0.900, 0.907, 1.194, 0.852, 0.822, 0.860, 1.042,
];

/// The joints' palm length (wrist to middle-finger knuckle, 3-D) × [`NET_NOISE_PALM`]: the
/// pooled landmark error of the net for a hand of this size, in the joints' unit.
#[must_use]
pub fn net_noise_mm(joints: &Joints) -> f32 {
    let w = Vec3::from_array(joints[WRIST]);
    let m = Vec3::from_array(joints[FINGER_MCP[1]]);
    NET_NOISE_PALM * w.distance(m)
}

/// `truth` as the net would read it: every coordinate of landmark `i` moved by
/// `sigma_mm × NET_NOISE_SHAPE[i] × noise()`. `noise` gives standard normal draws (the
/// caller owns the randomness; the core has none); it is called 63 times, landmark by
/// landmark, x, y, z. With `sigma_mm = net_noise_mm(truth)` the pooled error is the
/// measured one. The same σ on z: the net's z jitter relative to the wrist measured about
/// half its x/y jitter, but a hand's absolute depth from one camera is far less certain
/// than that, and the true depth error was not measured (no depth truth).
#[must_use]
pub fn noisy_joints(truth: &Joints, noise: &mut impl FnMut() -> f32, sigma_mm: f32) -> Joints {
    let mut out = *truth;
    for (p, &share) in out.iter_mut().zip(&NET_NOISE_SHAPE) {
        for v in p.iter_mut() {
            *v += sigma_mm * share * noise();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::PixelFormat;
    use crate::pose::Pose;
    use crate::synth::{render, Difficulty, SceneSpec};

    /// The default configuration without the second and whole-frame looks, so each run is
    /// a box's.
    fn base() -> HandTrackerConfig {
        HandTrackerConfig {
            second_look: false,
            whole_frame_fallback: false,
            ..HandTrackerConfig::default()
        }
    }

    /// A flat open hand around `(cx, cy)`: wrist 60 px below, knuckles 20 px above, fingers
    /// straight up.
    fn hand_at(cx: f32, cy: f32) -> Joints {
        let mut p = [[0.0f32; 3]; LANDMARKS];
        p[WRIST] = [cx, cy + 40.0, 0.0];
        for (j, q) in p.iter_mut().enumerate().take(5).skip(1) {
            *q = [cx - 20.0 - 8.0 * j as f32, cy + 30.0 - 12.0 * j as f32, 0.0];
        }
        for (k, &mcp) in FINGER_MCP.iter().enumerate() {
            let x = cx - 15.0 + 10.0 * k as f32;
            for j in 0..4 {
                p[mcp + j] = [x, cy - 20.0 - 15.0 * j as f32, 0.0];
            }
        }
        p
    }

    /// A fake net: the hand at `at` (if any) is seen with presence 0.9 by a crop whose
    /// centre is within a quarter side of the hand's palm, 0.1 otherwise; every crop asked
    /// for is recorded.
    struct FakeNet {
        at: Option<(f32, f32)>,
        asked: Vec<Roi>,
    }

    impl FakeNet {
        fn new(at: Option<(f32, f32)>) -> FakeNet {
            FakeNet {
                at,
                asked: Vec::new(),
            }
        }

        fn run(&mut self, roi: Roi) -> Option<(Joints, f32)> {
            self.asked.push(roi);
            let (x, y) = self.at.unwrap_or((1e6, 1e6));
            let d = libm::hypotf(roi.centre[0] - x, roi.centre[1] - y);
            let presence = if d < roi.size * 0.25 { 0.9 } else { 0.1 };
            Some((hand_at(x.min(1e4), y.min(1e4)), presence))
        }
    }

    fn step(
        s: &mut TrackState,
        cfg: &HandTrackerConfig,
        net: &mut FakeNet,
        boxes: &[[u32; 4]],
        searches: &mut u32,
    ) -> Option<TrackedHand> {
        let mut buf = Vec::new();
        s.step(
            cfg,
            (640, 480),
            &mut buf,
            |roi| net.run(roi),
            |out| {
                *searches += 1;
                out.clear();
                out.extend_from_slice(boxes);
            },
        )
    }

    /// The hand's box and two larger distractors (largest first, as the recogniser lists).
    const BOXES: [[u32; 4]; 3] = [[0, 0, 199, 199], [400, 0, 579, 179], [250, 250, 349, 349]];

    #[test]
    fn a_search_looks_at_the_largest_boxes_and_the_most_present_wins() {
        let cfg = base();
        let mut s = TrackState::default();
        let mut net = FakeNet::new(Some((300.0, 300.0)));
        let mut searches = 0;
        let got = step(&mut s, &cfg, &mut net, &BOXES, &mut searches).expect("found");
        assert_eq!(searches, 1);
        assert_eq!(net.asked.len(), 3);
        assert!(got.reacquired);
        assert_eq!(got.presence, 0.9);
        assert_eq!(got.roi, Roi::around_box(BOXES[2], cfg.box_margin));
        assert_eq!(got.points_px, hand_at(300.0, 300.0));
        // No more runs than the budget, the largest first.
        let tight = HandTrackerConfig {
            max_search_runs: 2,
            ..cfg
        };
        let mut s = TrackState::default();
        let mut net = FakeNet::new(Some((300.0, 300.0)));
        assert!(step(&mut s, &tight, &mut net, &BOXES, &mut searches).is_none());
        assert_eq!(net.asked.len(), 2);
        assert_eq!(net.asked[0], Roi::around_box(BOXES[0], cfg.box_margin));
    }

    #[test]
    fn a_found_hand_is_tracked_from_its_landmarks_without_searching() {
        let cfg = base();
        let mut s = TrackState::default();
        let mut net = FakeNet::new(Some((300.0, 300.0)));
        let mut searches = 0;
        let first = step(&mut s, &cfg, &mut net, &BOXES, &mut searches).expect("found");
        for _ in 0..5 {
            net.asked.clear();
            let next = step(&mut s, &cfg, &mut net, &BOXES, &mut searches).expect("kept");
            assert!(!next.reacquired);
            assert_eq!(net.asked.len(), 1, "one run per tracked frame");
            let want = Roi::from_landmarks(&first.points_px, cfg.track_scale);
            assert_eq!(next.roi, want);
            assert_eq!(net.asked[0], want);
        }
        assert_eq!(searches, 1);
    }

    #[test]
    fn an_empty_scene_is_searched_every_k_frames() {
        let cfg = HandTrackerConfig {
            search_every: 4,
            ..base()
        };
        let mut s = TrackState::default();
        let mut net = FakeNet::new(None);
        let mut searches = 0;
        let mut at = Vec::new();
        for frame in 0..12 {
            let before = searches;
            assert!(step(&mut s, &cfg, &mut net, &BOXES, &mut searches).is_none());
            if searches > before {
                at.push(frame);
            }
        }
        assert_eq!(at, [0, 4, 8]);
        assert_eq!(net.asked.len(), 9, "three runs per search, none between");
        // 0 and 1 both mean every frame.
        for k in [0, 1] {
            let cfg = HandTrackerConfig {
                search_every: k,
                ..cfg
            };
            let (mut s, mut searches) = (TrackState::default(), 0);
            for _ in 0..5 {
                step(&mut s, &cfg, &mut net, &BOXES, &mut searches);
            }
            assert_eq!(searches, 5, "search_every {k}");
        }
    }

    #[test]
    fn a_lost_hand_is_searched_for_in_the_same_frame_then_every_k() {
        let cfg = HandTrackerConfig {
            search_every: 3,
            ..base()
        };
        let mut s = TrackState::default();
        let mut net = FakeNet::new(Some((300.0, 300.0)));
        let mut searches = 0;
        assert!(step(&mut s, &cfg, &mut net, &BOXES, &mut searches).is_some());
        // The hand jumps to the first box: the tracking crop misses it, the search finds it.
        net.at = Some((100.0, 100.0));
        net.asked.clear();
        let got = step(&mut s, &cfg, &mut net, &BOXES, &mut searches).expect("refound");
        assert!(got.reacquired);
        assert_eq!(searches, 2);
        assert_eq!(
            net.asked.len(),
            4,
            "the tracking run, then the search's three"
        );
        assert_eq!(got.roi, Roi::around_box(BOXES[0], cfg.box_margin));
        // It leaves: lost and searched for at once, then not for two frames.
        net.at = None;
        assert!(step(&mut s, &cfg, &mut net, &BOXES, &mut searches).is_none());
        assert_eq!(searches, 3);
        for _ in 0..2 {
            assert!(step(&mut s, &cfg, &mut net, &BOXES, &mut searches).is_none());
        }
        assert_eq!(searches, 3);
        assert!(step(&mut s, &cfg, &mut net, &BOXES, &mut searches).is_none());
        assert_eq!(searches, 4);
    }

    #[test]
    fn presence_below_the_threshold_is_no_hand_and_reset_searches_again() {
        let cfg = HandTrackerConfig {
            min_presence: 0.95,
            ..base()
        };
        let mut s = TrackState::default();
        let mut net = FakeNet::new(Some((300.0, 300.0)));
        let mut searches = 0;
        assert!(step(&mut s, &cfg, &mut net, &BOXES, &mut searches).is_none());
        assert!(s.next.is_none());
        let cfg = base();
        s = TrackState::default();
        assert!(step(&mut s, &cfg, &mut net, &BOXES, &mut searches).is_some());
        assert!(s.next.is_some());
        s = TrackState::default();
        let before = searches;
        let got = step(&mut s, &cfg, &mut net, &BOXES, &mut searches).expect("found");
        assert!(got.reacquired);
        assert_eq!(searches, before + 1);
    }

    #[test]
    fn the_whole_frame_is_looked_at_when_no_region_holds_the_hand() {
        let cfg = HandTrackerConfig {
            second_look: false,
            ..HandTrackerConfig::default()
        };
        assert!(cfg.whole_frame_fallback);
        let mut s = TrackState::default();
        // The hand is near the centre, away from every box.
        let mut net = FakeNet::new(Some((330.0, 250.0)));
        let mut searches = 0;
        let far = [[0u32, 0, 99, 99]];
        let got = step(&mut s, &cfg, &mut net, &far, &mut searches).expect("found");
        assert_eq!(net.asked.len(), 2);
        assert_eq!(got.roi.centre, [320.0, 240.0]);
        assert_eq!(got.roi.size, 640.0);
        assert!(got.reacquired);
        // Not when a region holds it.
        let mut s = TrackState::default();
        net.asked.clear();
        let near = [[280u32, 200, 379, 299]];
        step(&mut s, &cfg, &mut net, &near, &mut searches).expect("found");
        assert_eq!(net.asked.len(), 1);
    }

    #[test]
    fn a_dim_crop_is_looked_at_again_on_its_landmarks() {
        let cfg = HandTrackerConfig {
            whole_frame_fallback: false,
            ..HandTrackerConfig::default()
        };
        let mut s = TrackState::default();
        let mut buf = Vec::new();
        let mut asked = Vec::new();
        let got = s
            .step(
                &cfg,
                (640, 480),
                &mut buf,
                |roi| {
                    asked.push(roi);
                    // Dim from the box, clear from the landmarks' own crop.
                    let from_box = roi == Roi::around_box(BOXES[0], cfg.box_margin);
                    let p = if from_box { 0.3 } else { 0.7 };
                    Some((hand_at(300.0, 300.0), p))
                },
                |out| out.extend_from_slice(&BOXES[..1]),
            )
            .expect("found");
        let want = Roi::from_landmarks(&hand_at(300.0, 300.0), cfg.track_scale);
        assert_eq!(asked.len(), 2);
        assert_eq!((got.roi, got.presence), (want, 0.7));
    }

    #[test]
    fn ties_go_to_the_larger_region() {
        let cfg = base();
        let mut s = TrackState::default();
        let mut buf = Vec::new();
        let mut asked = 0;
        let got = s
            .step(
                &cfg,
                (640, 480),
                &mut buf,
                |_| {
                    asked += 1;
                    Some((hand_at(50.0, 50.0), 0.8))
                },
                |out| out.extend_from_slice(&BOXES),
            )
            .expect("found");
        assert_eq!(asked, 3);
        assert_eq!(got.roi, Roi::around_box(BOXES[0], cfg.box_margin));
    }

    #[test]
    fn the_classical_stage_proposes_the_hand_of_a_synthetic_scene() {
        let (w, h) = (640u32, 480u32);
        let spec = SceneSpec::sample(3, Some(Pose::M5), w, h, Difficulty::Clean);
        let mut px = Vec::new();
        let truth = render(&spec, &mut px);
        let frame = ImageView::packed(&px, w, h, PixelFormat::Rgb8).expect("frame");
        let cfg = base();
        let mut finder = Recognizer::new(cfg.search_config()).expect("valid");
        let mut boxes = Vec::new();
        candidate_boxes(&mut finder, &frame, &mut boxes);
        let [x0, y0, x1, y1] = truth.hand_box;
        let (cx, cy) = ((x0 + x1) as f32 * 0.5, (y0 + y1) as f32 * 0.5);
        let first = boxes.first().expect("a region");
        let roi = Roi::around_box(*first, cfg.box_margin);
        assert!(
            (roi.centre[0] - cx).abs() < roi.size * 0.5
                && (roi.centre[1] - cy).abs() < roi.size * 0.5,
            "{boxes:?} vs {:?}",
            truth.hand_box
        );
        // A blank frame proposes nothing.
        let grey = alloc::vec![128u8; (w * h * 3) as usize];
        let frame = ImageView::packed(&grey, w, h, PixelFormat::Rgb8).expect("frame");
        candidate_boxes(&mut finder, &frame, &mut boxes);
        assert!(boxes.is_empty(), "{boxes:?}");
    }

    /// Table points of a hand 80 mm over the table, spread so their 5 × 5 depth patches do
    /// not overlap, at heights `z` (mm).
    fn table_hand(z: impl Fn(usize) -> f32) -> [Vec3; LANDMARKS] {
        core::array::from_fn(|i| {
            let (col, row) = ((i % 7) as f32, (i / 7) as f32);
            Vec3::new(-90.0 + 30.0 * col, -30.0 + 30.0 * row, z(i))
        })
    }

    /// Landmarks (pixels) of `pts` with the net's relative z for a hand at `assumed` mm.
    fn seen(cal: &CameraCalibration, pts: &[Vec3; LANDMARKS], assumed: f32) -> Joints {
        let f = 0.5 * (cal.intrinsics.fx + cal.intrinsics.fy);
        core::array::from_fn(|i| {
            let uv = cal.project(pts[i]).expect("in view");
            let on_plane = cal.table_point(uv, assumed).expect("meets");
            let dist = cal.table_to_camera().apply(on_plane).z;
            [uv.x, uv.y, (assumed - pts[i].z) * f / dist]
        })
    }

    fn close(a: &Joints, b: &[Vec3; LANDMARKS], tol: f32) {
        for (p, q) in a.iter().zip(b) {
            let d = Vec3::from_array(*p).distance(*q);
            assert!(d < tol, "{p:?} vs {q} ({d} mm)");
        }
    }

    #[test]
    fn lifting_without_depth_inverts_the_projection() {
        let cal = CameraCalibration::default_table_camera();
        let flat = table_hand(|_| 80.0);
        let px = seen(&cal, &flat, 80.0);
        assert!(px.iter().all(|p| p[2].abs() < 1e-3));
        close(
            &lift_to_table(&px, &cal, None, 80.0).expect("lifts"),
            &flat,
            1e-2,
        );
        // Relative z: lower points come back lower, on their own rays.
        let tilted = table_hand(|i| 60.0 + 2.0 * i as f32);
        let px = seen(&cal, &tilted, 80.0);
        let back = lift_to_table(&px, &cal, None, 80.0).expect("lifts");
        close(&back, &tilted, 5e-2);
        for (b, p) in back.iter().zip(&px) {
            let uv = cal.project(Vec3::from_array(*b)).expect("in view");
            assert!((uv - Vec2::new(p[0], p[1])).length() < 1e-2);
        }
        // Larger net z = farther from the camera = lower.
        let mut deeper = px;
        deeper[5][2] += 10.0;
        let lower = lift_to_table(&deeper, &cal, None, 80.0).expect("lifts");
        assert!(
            lower[5][2] < back[5][2] - 5.0,
            "{} vs {}",
            lower[5][2],
            back[5][2]
        );
    }

    /// A depth frame (mm along the optical axis) with each point's depth in the 5 × 5
    /// pixels around it, 0 elsewhere; `w × h` scaled from the 640 × 480 image.
    fn depth_frame(cal: &CameraCalibration, pts: &[Vec3; LANDMARKS], w: u32, h: u32) -> Vec<u16> {
        let mut d = alloc::vec![0u16; (w * h) as usize];
        let (sx, sy) = (w as f32 / 640.0, h as f32 / 480.0);
        for p in pts {
            let z = cal.table_to_camera().apply(*p).z;
            let uv = cal.project(*p).expect("in view");
            let (cx, cy) = ((uv.x * sx) as i64, (uv.y * sy) as i64);
            for y in cy - 2..=cy + 2 {
                for x in cx - 2..=cx + 2 {
                    d[(y * w as i64 + x) as usize] = libm::roundf(z) as u16;
                }
            }
        }
        d
    }

    #[test]
    fn lifting_with_depth_takes_the_median_reading_on_the_ray() {
        let cal = CameraCalibration::default_table_camera();
        // A wrong assumed height and no relative z: the depth frame alone decides.
        let pts = table_hand(|i| 40.0 + 3.0 * i as f32);
        let mut px = seen(&cal, &pts, 80.0);
        for p in px.iter_mut() {
            p[2] = 0.0;
        }
        let mut depth = depth_frame(&cal, &pts, 640, 480);
        // A flying pixel beside landmark 3 is outvoted.
        let (x, y) = (px[3][0] as usize + 1, px[3][1] as usize);
        depth[y * 640 + x] = 2000;
        let back = lift_to_table(&px, &cal, Some((&depth, 640)), 0.0).expect("lifts");
        close(&back, &pts, 1.0);
        // A half-size depth frame is scaled to the image.
        let small = depth_frame(&cal, &pts, 320, 240);
        let back = lift_to_table(&px, &cal, Some((&small, 320)), 0.0).expect("lifts");
        close(&back, &pts, 2.0);
    }

    #[test]
    fn a_landmark_without_depth_takes_the_hands() {
        let cal = CameraCalibration::default_table_camera();
        let to_table = cal.table_to_camera().inverse();
        // Every point 450 mm in front of the camera, so the hand's depth is theirs.
        let pts: [Vec3; LANDMARKS] = core::array::from_fn(|i| {
            let uv = Vec2::new(100.0 + 20.0 * i as f32, 120.0 + 10.0 * i as f32);
            to_table.apply(cal.intrinsics.ray(uv) * 450.0)
        });
        let px: Joints = core::array::from_fn(|i| {
            let uv = cal.project(pts[i]).expect("in view");
            [uv.x, uv.y, 0.0]
        });
        let mut depth = alloc::vec![450u16; 640 * 480];
        let (x, y) = (px[8][0] as usize, px[8][1] as usize);
        for yy in y - 2..=y + 2 {
            for xx in x - 2..=x + 2 {
                depth[yy * 640 + xx] = 0;
            }
        }
        let back = lift_to_table(&px, &cal, Some((&depth, 640)), 0.0).expect("lifts");
        close(&back, &pts, 0.1);
        // No reading anywhere: as without a depth frame.
        let none = alloc::vec![0u16; 640 * 480];
        assert_eq!(
            lift_to_table(&px, &cal, Some((&none, 640)), 30.0),
            lift_to_table(&px, &cal, None, 30.0)
        );
    }

    #[test]
    fn bad_inputs_do_not_lift() {
        let cal = CameraCalibration::default_table_camera();
        let px = seen(&cal, &table_hand(|_| 80.0), 80.0);
        let depth = alloc::vec![450u16; 100];
        assert_eq!(lift_to_table(&px, &cal, Some((&depth, 0)), 80.0), None);
        assert_eq!(lift_to_table(&px, &cal, Some((&depth, 7)), 80.0), None);
        let mut nan = px;
        nan[3][1] = f32::NAN;
        assert_eq!(lift_to_table(&nan, &cal, None, 80.0), None);
        // A plane above the camera is not in front of it.
        assert_eq!(lift_to_table(&px, &cal, None, 900.0), None);
    }

    #[test]
    fn the_noise_is_the_measured_share_of_the_palm() {
        let rms =
            libm::sqrtf(NET_NOISE_SHAPE.iter().map(|s| s * s).sum::<f32>() / LANDMARKS as f32);
        assert!((rms - 1.0).abs() < 2e-3, "{rms}");
        let mut joints = [[0.0f32; 3]; LANDMARKS];
        joints[FINGER_MCP[1]] = [30.0, 40.0, 0.0];
        let sigma = net_noise_mm(&joints);
        assert!((sigma - 50.0 * NET_NOISE_PALM).abs() < 1e-4);
        let mut calls = 0;
        let same = noisy_joints(
            &joints,
            &mut || {
                calls += 1;
                0.0
            },
            sigma,
        );
        assert_eq!((same, calls), (joints, 63));
        let moved = noisy_joints(&joints, &mut || 1.0, 2.0);
        for ((m, j), s) in moved.iter().zip(&joints).zip(&NET_NOISE_SHAPE) {
            for (a, b) in m.iter().zip(j) {
                assert!((a - b - 2.0 * s).abs() < 1e-5);
            }
        }
    }
}
