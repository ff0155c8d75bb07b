//! The synthetic operator shows every pose on the right side of its θmax threshold
//! (docs/poses.md decision table) with at least 10° to spare, on the ground truth of
//! thousands of sampled scenes; and it extends exactly the pose's fingers.

use hrc_core::pose::{finger, DecisionThresholds, Pose};
use hrc_core::synth::{ground_truth, Difficulty, Finger, SceneSpec};

const MARGIN_DEG: f32 = 10.0;

/// The threshold a pose is separated from its twin by, and whether it lies above it.
fn side(p: Pose) -> Option<(f32, bool)> {
    let t = DecisionThresholds::default();
    match p {
        Pose::RB => Some((t.three_thumb_deg, true)),
        Pose::M8 => Some((t.three_thumb_deg, false)),
        Pose::RC => Some((t.two_no_thumb_deg, true)),
        Pose::M2 => Some((t.two_no_thumb_deg, false)),
        Pose::RD => Some((t.three_no_thumb_deg, true)),
        Pose::M3 => Some((t.three_no_thumb_deg, false)),
        Pose::RE => Some((t.four_thumb_deg, true)),
        Pose::M9 => Some((t.four_thumb_deg, false)),
        Pose::M6 => Some((t.two_thumb_deg, true)),
        Pose::M7 => Some((t.two_thumb_deg, false)),
        _ => None,
    }
}

#[test]
fn every_pose_clears_its_threshold_by_ten_degrees() {
    let diffs = [Difficulty::Clean, Difficulty::Typical, Difficulty::Hard];
    let sizes = [(320u32, 240u32), (640, 480), (100, 100), (160, 120)];
    let mut checked = 0;
    for p in Pose::ALL {
        let Some((th, above)) = side(p) else { continue };
        let (mut lo, mut hi) = (f32::MAX, f32::MIN);
        for i in 0..1200u64 {
            let d = diffs[(i % 3) as usize];
            let (w, h) = sizes[(i / 3 % 4) as usize];
            let spec = SceneSpec::sample(i * 7919 + p.index() as u64, Some(p), w, h, d);
            let gt = ground_truth(&spec);
            let t = gt.theta_max_deg();
            lo = lo.min(t);
            hi = hi.max(t);
            if above {
                assert!(
                    t > th + MARGIN_DEG,
                    "{p:?} seed {i}: θmax {t:.1}° not > {th}° + {MARGIN_DEG}°"
                );
            } else {
                assert!(
                    t <= th - MARGIN_DEG,
                    "{p:?} seed {i}: θmax {t:.1}° not ≤ {th}° − {MARGIN_DEG}°"
                );
            }
            checked += 1;
        }
        std::println!(
            "{:>2}: θmax {lo:.1}° … {hi:.1}° (threshold {th}°, above: {above})",
            p.label()
        );
    }
    assert_eq!(checked, 10 * 1200);
}

#[test]
fn fingertips_are_exactly_the_pose_fingers() {
    for p in Pose::ALL.iter().copied().map(Some).chain([None]) {
        for i in 0..200u64 {
            let d = [Difficulty::Clean, Difficulty::Typical, Difficulty::Hard][(i % 3) as usize];
            let spec = SceneSpec::sample(i, p, 320, 240, d);
            let gt = ground_truth(&spec);
            let want = p.map_or(0, |p| p.fingers().0);
            let got = gt.fingertips.iter().fold(0u8, |m, t| m | t.0.bit());
            assert_eq!(got, want, "{p:?} seed {i}");
            assert_eq!(gt.fingertips.len(), want.count_ones() as usize);
            assert_eq!(gt.tip(Finger::Thumb).is_some(), want & finger::THUMB != 0);
            assert_eq!(gt.pose, p);
        }
    }
}

#[test]
fn spread_is_independent_of_tilt_mirroring_and_scale() {
    // θmax is measured in the image; rotating, mirroring or scaling the hand must not move
    // it off its side of the threshold (it should not move at all beyond rounding).
    for p in [Pose::RB, Pose::M8, Pose::RE, Pose::M9] {
        let base = SceneSpec::sample(5, Some(p), 640, 480, Difficulty::Typical);
        let t0 = ground_truth(&base).theta_max_deg();
        for (tilt, left, len) in [(-35.0, false, 80.0), (35.0, true, 300.0), (0.0, true, 61.0)] {
            let mut s = base.clone();
            s.tilt_deg = tilt;
            s.left_hand = left;
            s.hand_len_px = len;
            let t = ground_truth(&s).theta_max_deg();
            assert!(
                (t - t0).abs() < 0.5,
                "{p:?}: {t0} vs {t} at tilt {tilt}, left {left}, len {len}"
            );
        }
    }
}

#[test]
fn reposed_scenes_keep_the_margin_and_the_frame() {
    let all: Vec<Option<Pose>> = Pose::ALL.iter().copied().map(Some).chain([None]).collect();
    for (i, from) in all.iter().enumerate() {
        for (j, to) in all.iter().enumerate() {
            let d = [Difficulty::Clean, Difficulty::Typical, Difficulty::Hard][(i + j) % 3];
            let spec = SceneSpec::sample((i * 100 + j) as u64, *from, 320, 240, d);
            let next = spec.with_pose(*to, 99 + j as u64);
            assert_eq!(next.pose, *to);
            assert_eq!(next.clutter, spec.clutter);
            let gt = ground_truth(&next);
            if let Some((th, above)) = to.and_then(side) {
                let t = gt.theta_max_deg();
                assert!(
                    if above {
                        t > th + MARGIN_DEG
                    } else {
                        t <= th - MARGIN_DEG
                    },
                    "{from:?}→{to:?}: θmax {t}"
                );
            }
            for &(f, x, y) in &gt.fingertips {
                assert!(
                    x >= 1.0 && y >= 1.0 && x < 319.0 && y < 239.0,
                    "{from:?}→{to:?}: {f:?} tip at {x},{y}"
                );
            }
            let want = to.map_or(0, |p| p.fingers().0);
            assert_eq!(gt.fingertips.iter().fold(0u8, |m, t| m | t.0.bit()), want);
        }
    }
}
