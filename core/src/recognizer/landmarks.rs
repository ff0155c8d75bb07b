//! Reading a pose from the 21 hand landmarks of the learned second stage.
//!
//! The landmark model (MediaPipe's hand landmark net, see docs/learned-verifier.md) gives 21
//! points per hand in the order wrist, thumb CMC–MCP–IP–tip, then index, middle, ring and
//! little finger each MCP–PIP–DIP–tip. This module owns the geometry on those points: which
//! fingers are extended, θmax at the palm centre, the pose, and the crop rectangle
//! ([`Roi`]) that feeds the net. Everything is plain `f32` maths through `libm`, so native
//! and wasm32 give the same bits.

use crate::image::ImageView;
use crate::pose::{finger, FingerSet, Pose, POSES};
use serde::{Deserialize, Serialize};

/// Number of landmarks per hand.
pub const LANDMARKS: usize = 21;
/// Index of the wrist landmark.
pub const WRIST: usize = 0;
/// Index of the thumb tip landmark.
pub const THUMB_TIP: usize = 4;
/// MCP (knuckle) landmark of index, middle, ring and little finger; PIP, DIP and tip
/// follow each.
pub const FINGER_MCP: [usize; 4] = [5, 9, 13, 17];
/// The landmarks whose mean is the palm centre.
const PALM: [usize; 5] = [0, 5, 9, 13, 17];

/// The thresholds of the landmark rules, all relative to the hand's own size so they hold
/// from 60 px hands to frame-filling ones. Palm length = wrist to middle-finger knuckle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LandmarkRules {
    /// A finger is extended when its bend (knuckle→PIP against PIP→tip) is below this.
    pub finger_max_bend_deg: f32,
    /// …and its tip is this much farther from the wrist than its PIP joint…
    pub finger_reach_ratio: f32,
    /// …and its tip is not touching the thumb tip (closer than this × palm length: an "O").
    pub finger_min_thumb_gap: f32,
    /// The thumb is extended when its bend (CMC→MCP against MCP→tip) is below this…
    pub thumb_max_bend_deg: f32,
    /// …its tip is at least this × palm length from the index knuckle…
    pub thumb_min_index_gap: f32,
    /// …and at least this × palm length from every other fingertip.
    pub thumb_min_tip_gap: f32,
}

impl Default for LandmarkRules {
    fn default() -> Self {
        LandmarkRules {
            finger_max_bend_deg: 60.0,
            finger_reach_ratio: 1.1,
            finger_min_thumb_gap: 0.25,
            thumb_max_bend_deg: 35.0,
            thumb_min_index_gap: 0.3,
            thumb_min_tip_gap: 0.35,
        }
    }
}

/// A square crop of the frame, possibly rotated: what the landmark net looks at.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Roi {
    /// Centre, frame pixels.
    pub centre: [f32; 2],
    /// Side length, frame pixels.
    pub size: f32,
    /// Rotation in radians: the crop's "up" is image up turned clockwise by this.
    pub rotation: f32,
}

impl Roi {
    /// The upright square around a region's box, `margin` times its longer side.
    #[must_use]
    pub fn around_box(bbox: [u32; 4], margin: f32) -> Roi {
        let (x0, y0) = (bbox[0] as f32, bbox[1] as f32);
        let (x1, y1) = (bbox[2] as f32 + 1.0, bbox[3] as f32 + 1.0);
        Roi {
            centre: [(x0 + x1) * 0.5, (y0 + y1) * 0.5],
            size: (x1 - x0).max(y1 - y0) * margin,
            rotation: 0.0,
        }
    }

    /// The crop the net should see next for a hand with these landmarks: turned so the
    /// wrist→middle-knuckle axis points up, `scale` times the landmarks' extent, nudged
    /// toward the fingers (the MediaPipe tracking rule).
    #[must_use]
    pub fn from_landmarks(points: &[[f32; 3]; LANDMARKS], scale: f32) -> Roi {
        let w = points[WRIST];
        let m = points[FINGER_MCP[1]];
        let rotation = libm::atan2f(m[1] - w[1], m[0] - w[0]) + core::f32::consts::FRAC_PI_2;
        let (s, c) = (libm::sinf(rotation), libm::cosf(rotation));
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        for p in points {
            // Into the hand's upright frame: rotate by -rotation about the wrist.
            let (dx, dy) = (p[0] - w[0], p[1] - w[1]);
            let q = [c * dx + s * dy, -s * dx + c * dy];
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        let size = (hi[0] - lo[0]).max(hi[1] - lo[1]) * scale;
        let ctr = [(lo[0] + hi[0]) * 0.5, (lo[1] + hi[1]) * 0.5 - 0.05 * size];
        Roi {
            centre: [
                w[0] + c * ctr[0] - s * ctr[1],
                w[1] + s * ctr[0] + c * ctr[1],
            ],
            size,
            rotation,
        }
    }

    /// The upright square around the landmarks' box, `scale` times its longer side: a crop
    /// that frames the hand the way the net reads best.
    #[must_use]
    pub fn around_points(points: &[[f32; 3]; LANDMARKS], scale: f32) -> Roi {
        let (lo, hi) = bounds(points);
        Roi {
            centre: [(lo[0] + hi[0]) * 0.5, (lo[1] + hi[1]) * 0.5],
            size: (hi[0] - lo[0]).max(hi[1] - lo[1]) * scale,
            rotation: 0.0,
        }
    }

    /// Frame coordinates of point `(u, v)` of a `side × side` crop of this ROI.
    #[must_use]
    pub fn to_frame(&self, u: f32, v: f32, side: f32) -> [f32; 2] {
        let k = self.size / side;
        let (s, c) = (libm::sinf(self.rotation), libm::cosf(self.rotation));
        let (du, dv) = ((u - side * 0.5) * k, (v - side * 0.5) * k);
        [
            self.centre[0] + c * du - s * dv,
            self.centre[1] + s * du + c * dv,
        ]
    }

    /// Whether the ROI is usable: finite, at least 8 px, not absurdly larger than the frame.
    #[must_use]
    pub fn is_sane(&self, width: u32, height: u32) -> bool {
        let limit = 4.0 * (width.max(height) as f32);
        self.centre.iter().all(|v| v.is_finite())
            && self.rotation.is_finite()
            && self.size.is_finite()
            && self.size >= 8.0
            && self.size <= limit
    }
}

/// Samples `roi` of `frame` into `out` as a `side × side × 3` RGB tensor in [0, 1]
/// (bilinear; black outside the frame). `out` must hold `side²·3` values; a shorter one is
/// filled as far as it goes.
pub fn sample_roi(frame: &ImageView<'_>, roi: &Roi, side: usize, out: &mut [f32]) {
    let (w, h) = (frame.width() as i64, frame.height() as i64);
    let sidef = side as f32;
    let k = roi.size / sidef;
    let (s, c) = (libm::sinf(roi.rotation), libm::cosf(roi.rotation));
    // Frame position of the centre of crop pixel (0, 0), and the steps along u and v.
    let origin = roi.to_frame(0.5, 0.5, sidef);
    let (du, dv) = ([c * k, s * k], [-s * k, c * k]);
    let px = |x: i64, y: i64| -> [f32; 3] {
        if x < 0 || y < 0 || x >= w || y >= h {
            return [0.0; 3];
        }
        frame.rgb(x as u32, y as u32).map(f32::from)
    };
    let mut chunks = out.chunks_exact_mut(3);
    for v in 0..side {
        for u in 0..side {
            let (uf, vf) = (u as f32, v as f32);
            // Pixel (x, y) has its centre at (x + 0.5, y + 0.5).
            let fx = origin[0] + du[0] * uf + dv[0] * vf - 0.5;
            let fy = origin[1] + du[1] * uf + dv[1] * vf - 0.5;
            let (x0, y0) = (libm::floorf(fx), libm::floorf(fy));
            let (ax, ay) = (fx - x0, fy - y0);
            let (xi, yi) = (x0 as i64, y0 as i64);
            let (p00, p10) = (px(xi, yi), px(xi + 1, yi));
            let (p01, p11) = (px(xi, yi + 1), px(xi + 1, yi + 1));
            let Some(dst) = chunks.next() else { return };
            for ch in 0..3 {
                let top = p00[ch] + (p10[ch] - p00[ch]) * ax;
                let bottom = p01[ch] + (p11[ch] - p01[ch]) * ax;
                dst[ch] = (top + (bottom - top) * ay) * (1.0 / 255.0);
            }
        }
    }
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn norm(v: [f32; 2]) -> f32 {
    libm::sqrtf(v[0] * v[0] + v[1] * v[1])
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    norm(sub(a, b))
}

/// Angle between two image vectors, degrees in [0, 180]; 0 when either is zero.
fn angle_deg(u: [f32; 2], v: [f32; 2]) -> f32 {
    let cross = u[0] * v[1] - u[1] * v[0];
    let dot = u[0] * v[0] + u[1] * v[1];
    if cross == 0.0 && dot == 0.0 {
        return 0.0;
    }
    libm::fabsf(libm::atan2f(cross, dot)) * (180.0 / core::f32::consts::PI)
}

/// Palm length: wrist to the middle-finger knuckle (never below 1 px).
#[must_use]
pub fn palm_length(points: &[[f32; 3]; LANDMARKS]) -> f32 {
    dist(points[WRIST], points[FINGER_MCP[1]]).max(1.0)
}

/// The palm centre: the mean of the wrist and the four knuckles.
#[must_use]
pub fn palm_centre(points: &[[f32; 3]; LANDMARKS]) -> [f32; 2] {
    let mut c = [0.0f32; 2];
    for &i in &PALM {
        c[0] += points[i][0];
        c[1] += points[i][1];
    }
    [c[0] / PALM.len() as f32, c[1] / PALM.len() as f32]
}

/// Which fingers are extended, by the rules.
#[must_use]
pub fn extended_fingers(points: &[[f32; 3]; LANDMARKS], rules: &LandmarkRules) -> FingerSet {
    let palm = palm_length(points);
    let wrist = points[WRIST];
    let thumb_tip = points[THUMB_TIP];
    let bits = [finger::INDEX, finger::MIDDLE, finger::RING, finger::LITTLE];
    let mut set = 0u8;
    for (&mcp, bit) in FINGER_MCP.iter().zip(bits) {
        let (knuckle, pip, tip) = (points[mcp], points[mcp + 1], points[mcp + 3]);
        let bend = angle_deg(sub(pip, knuckle), sub(tip, pip));
        let reaches = dist(tip, wrist) > dist(pip, wrist) * rules.finger_reach_ratio;
        let free = dist(tip, thumb_tip) / palm > rules.finger_min_thumb_gap;
        if bend < rules.finger_max_bend_deg && reaches && free {
            set |= bit;
        }
    }
    let bend = angle_deg(sub(points[2], points[1]), sub(thumb_tip, points[2]));
    let off_index = dist(thumb_tip, points[FINGER_MCP[0]]) / palm > rules.thumb_min_index_gap;
    let nearest = FINGER_MCP
        .iter()
        .map(|&m| dist(thumb_tip, points[m + 3]))
        .fold(f32::MAX, f32::min);
    if bend < rules.thumb_max_bend_deg && off_index && nearest / palm > rules.thumb_min_tip_gap {
        set |= finger::THUMB;
    }
    FingerSet(set)
}

/// The tips of the extended fingers, thumb first then index to little.
pub fn extended_tips(
    points: &[[f32; 3]; LANDMARKS],
    fingers: FingerSet,
) -> impl Iterator<Item = (u8, [f32; 2])> + '_ {
    let all = [
        (finger::THUMB, THUMB_TIP),
        (finger::INDEX, 8),
        (finger::MIDDLE, 12),
        (finger::RING, 16),
        (finger::LITTLE, 20),
    ];
    all.into_iter()
        .filter(move |(bit, _)| fingers.has(*bit))
        .map(move |(bit, i)| (bit, [points[i][0], points[i][1]]))
}

/// θmax: the largest angle between two extended fingertips seen from the palm centre
/// (docs/poses.md), degrees; 0 with fewer than two fingers.
#[must_use]
pub fn theta_max_deg(points: &[[f32; 3]; LANDMARKS], fingers: FingerSet) -> f32 {
    let c = palm_centre(points);
    let mut best = 0.0f32;
    for (i, (_, a)) in extended_tips(points, fingers).enumerate() {
        for (_, b) in extended_tips(points, fingers).skip(i + 1) {
            let u = [a[0] - c[0], a[1] - c[1]];
            let v = [b[0] - c[0], b[1] - c[1]];
            best = best.max(angle_deg(u, v));
        }
    }
    best
}

/// The pose whose definition (its extended fingers in docs/poses.md) is exactly `fingers`.
#[must_use]
pub fn pose_with_fingers(fingers: FingerSet) -> Option<Pose> {
    POSES.iter().find(|p| p.fingers == fingers).map(|p| p.pose)
}

/// The smallest box around the landmarks' image positions: `(min [x, y], max [x, y])`.
#[must_use]
pub fn bounds(points: &[[f32; 3]; LANDMARKS]) -> ([f32; 2], [f32; 2]) {
    let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::PixelFormat;

    /// An upright right hand (palm to camera), wrist at (100, 200), palm length 60, with
    /// `open` fingers straight up and the others curled onto the palm.
    pub(crate) fn hand(open: FingerSet) -> [[f32; 3]; LANDMARKS] {
        let mut p = [[0.0f32; 3]; LANDMARKS];
        p[WRIST] = [100.0, 200.0, 0.0];
        // Knuckles across the top of the palm.
        let xs = [86.0, 100.0, 114.0, 128.0];
        for (k, &mcp) in FINGER_MCP.iter().enumerate() {
            let x = xs[k];
            let bit = [finger::INDEX, finger::MIDDLE, finger::RING, finger::LITTLE][k];
            p[mcp] = [x, 140.0, 0.0];
            if open.has(bit) {
                // Spread a little outward from the middle.
                let dx = (x - 107.0) * 0.3;
                for j in 1..=3 {
                    p[mcp + j] = [x + dx * j as f32, 140.0 - 22.0 * j as f32, 0.0];
                }
            } else {
                p[mcp + 1] = [x, 118.0, 0.0];
                p[mcp + 2] = [x, 130.0, 0.0];
                p[mcp + 3] = [x, 150.0, 0.0];
            }
        }
        p[1] = [80.0, 190.0, 0.0];
        p[2] = [66.0, 175.0, 0.0];
        if open.has(finger::THUMB) {
            p[3] = [52.0, 160.0, 0.0];
            p[4] = [38.0, 145.0, 0.0];
        } else {
            // Folded across the palm.
            p[3] = [80.0, 168.0, 0.0];
            p[4] = [100.0, 165.0, 0.0];
        }
        p
    }

    #[test]
    fn every_pose_reads_back_from_ideal_landmarks() {
        let rules = LandmarkRules::default();
        for info in POSES {
            let pts = hand(info.fingers);
            let got = extended_fingers(&pts, &rules);
            assert_eq!(got, info.fingers, "{}", info.label);
            assert_eq!(pose_with_fingers(got), Some(info.pose));
        }
    }

    #[test]
    fn fist_has_no_extended_finger() {
        let pts = hand(FingerSet(0));
        assert_eq!(
            extended_fingers(&pts, &LandmarkRules::default()),
            FingerSet(0)
        );
        assert_eq!(theta_max_deg(&pts, FingerSet(0)), 0.0);
    }

    #[test]
    fn theta_max_grows_with_spread() {
        let pts = hand(FingerSet(finger::THUMB | finger::INDEX | finger::LITTLE));
        let wide = theta_max_deg(&pts, FingerSet(finger::THUMB | finger::LITTLE));
        let narrow = theta_max_deg(&pts, FingerSet(finger::INDEX | finger::MIDDLE));
        assert!(wide > narrow, "{wide} vs {narrow}");
    }

    #[test]
    fn rotation_does_not_change_the_reading() {
        let rules = LandmarkRules::default();
        for info in POSES {
            let mut pts = hand(info.fingers);
            let (s, c) = (libm::sinf(1.1), libm::cosf(1.1));
            for p in pts.iter_mut() {
                let (x, y) = (p[0] - 100.0, p[1] - 200.0);
                *p = [300.0 + c * x - s * y, 300.0 + s * x + c * y, 0.0];
            }
            assert_eq!(
                extended_fingers(&pts, &rules),
                info.fingers,
                "{}",
                info.label
            );
        }
    }

    #[test]
    fn roi_from_upright_hand_is_upright_and_covers_it() {
        let pts = hand(FingerSet(0b11111));
        let roi = Roi::from_landmarks(&pts, 2.0);
        assert!(roi.rotation.abs() < 1e-3, "{}", roi.rotation);
        for p in &pts {
            assert!((p[0] - roi.centre[0]).abs() < roi.size * 0.5);
            assert!((p[1] - roi.centre[1]).abs() < roi.size * 0.5);
        }
        // A hand pointing right gets a quarter turn.
        let mut turned = pts;
        for p in turned.iter_mut() {
            let (x, y) = (p[0] - 100.0, p[1] - 200.0);
            *p = [100.0 - y, 200.0 + x, 0.0];
        }
        let r = Roi::from_landmarks(&turned, 2.0);
        assert!(
            (r.rotation - core::f32::consts::FRAC_PI_2).abs() < 1e-3,
            "{}",
            r.rotation
        );
    }

    #[test]
    fn sampling_an_upright_roi_copies_pixels() {
        // A 4×4 RGB frame with distinct pixels; a 4-pixel ROI over it at side 4 is a copy.
        let mut buf = [0u8; 4 * 4 * 3];
        for (i, b) in buf.iter_mut().enumerate() {
            *b = (i * 5) as u8;
        }
        let frame = ImageView::packed(&buf, 4, 4, PixelFormat::Rgb8).expect("frame");
        let roi = Roi {
            centre: [2.0, 2.0],
            size: 4.0,
            rotation: 0.0,
        };
        let mut out = [0.0f32; 4 * 4 * 3];
        sample_roi(&frame, &roi, 4, &mut out);
        for (o, b) in out.iter().zip(buf.iter()) {
            assert!((o * 255.0 - f32::from(*b)).abs() < 1e-3, "{o} vs {b}");
        }
        // Outside the frame is black.
        let away = Roi {
            centre: [100.0, 100.0],
            ..roi
        };
        sample_roi(&frame, &away, 4, &mut out);
        assert!(out.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn insane_rois_are_refused() {
        let ok = Roi {
            centre: [10.0, 10.0],
            size: 50.0,
            rotation: 0.0,
        };
        assert!(ok.is_sane(640, 480));
        assert!(!Roi {
            size: f32::NAN,
            ..ok
        }
        .is_sane(640, 480));
        assert!(!Roi { size: 2.0, ..ok }.is_sane(640, 480));
        assert!(!Roi { size: 1e9, ..ok }.is_sane(640, 480));
        assert!(!Roi {
            centre: [f32::INFINITY, 0.0],
            ..ok
        }
        .is_sane(640, 480));
    }
}
