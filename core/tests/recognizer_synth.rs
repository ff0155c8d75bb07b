//! The 14 poses on synthetic frames with clutter (faces, arms, other hands, skin-coloured
//! walls, lighting, blur, noise): the recogniser against the renderer's ground truth, read
//! as they come, after a skin calibration, and against a reference frame of the empty room.

use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::pose::Pose;
use hrc_core::recognizer::{CloserLookConfig, Recognizer, RecognizerConfig};
use hrc_core::synth::{render, render_background, Difficulty, GroundTruth, SceneSpec};

/// How each frame is read.
#[derive(Clone, Copy, PartialEq)]
struct Reading {
    /// First the operator's skin colour is taken from the inner part of their palm in that
    /// frame, as the training page's calibration box does.
    calibrated: bool,
    /// Against a reference frame of the same room with nobody in it.
    against_empty_room: bool,
}

const PLAIN: Reading = Reading {
    calibrated: false,
    against_empty_room: false,
};

/// The inner part of the palm (the square of 1.2 palm radii around its centre), where the
/// training page's calibration box samples.
fn inner_palm(truth: &GroundTruth, (w, h): (u32, u32)) -> [u32; 4] {
    let ((cx, cy), r) = (truth.palm_centre, truth.palm_radius * 0.6);
    [
        (cx - r).max(0.0) as u32,
        (cy - r).max(0.0) as u32,
        ((cx + r).max(0.0) as u32).min(w - 1),
        ((cy + r).max(0.0) as u32).min(h - 1),
    ]
}

/// Reads every frame as `reading` says.
fn accuracy(
    difficulty: Difficulty,
    per_pose: u64,
    (w, h): (u32, u32),
    reading: Reading,
) -> (usize, usize, Vec<String>) {
    let mut rec = Recognizer::default();
    let (mut buf, mut room) = (Vec::new(), Vec::new());
    let (mut ok, mut n) = (0, 0);
    let mut misses = Vec::new();
    for (pi, pose) in Pose::ALL.iter().enumerate() {
        for k in 0..per_pose {
            let seed = 1_000_003 * pi as u64 + k;
            let spec = SceneSpec::sample(seed, Some(*pose), w, h, difficulty);
            let truth = render(&spec, &mut buf);
            let v = ImageView::packed(&buf, w, h, PixelFormat::Rgb8).unwrap();
            if reading.against_empty_room {
                render_background(&spec, &mut room);
                rec.set_background(&ImageView::packed(&room, w, h, PixelFormat::Rgb8).unwrap());
            }
            if reading.calibrated {
                rec.clear_calibration();
                rec.calibrate(&v, inner_palm(&truth, (w, h)));
            }
            let obs = rec.process(&v);
            n += 1;
            if obs.pose == Some(*pose) {
                ok += 1;
            } else {
                let h = obs.hand.as_ref();
                misses.push(format!(
                    "{:>2} seed {seed}: read {:?} ({} segs, thumb {}, θmax {:.0}, truth θ {:.0})",
                    pose.label(),
                    obs.pose.map(Pose::label),
                    h.map_or(0, |h| h.finger_count()),
                    h.is_some_and(|h| h.thumb),
                    h.map_or(0.0, |h| h.theta_max_deg),
                    truth.theta_max_deg()
                ));
            }
        }
    }
    (ok, n, misses)
}

/// Prints the accuracy and the first misses, then returns the accuracy (of ≥ 1400 frames).
fn measured(what: &str, difficulty: Difficulty, reading: Reading) -> f64 {
    let (ok, n, misses) = accuracy(difficulty, 100, (320, 240), reading);
    let acc = ok as f64 / n as f64;
    eprintln!("synthetic {what}: {ok}/{n} = {:.1} %", acc * 100.0);
    for m in misses.iter().take(30) {
        eprintln!("  {m}");
    }
    assert!(n >= 1400);
    acc
}

#[test]
fn fourteen_poses_with_clutter() {
    let acc = measured("Typical", Difficulty::Typical, PLAIN);
    // Regression floor just under the figure measured when it was set (58.1 %): about a
    // third of these frames lose the hand to a skin-coloured door or wall it merges with.
    // The target is 99 %.
    assert!(acc >= 0.57, "accuracy {acc}");
}

#[test]
fn fourteen_poses_with_clutter_after_calibration() {
    let acc = measured(
        "Typical, skin calibrated on the palm",
        Difficulty::Typical,
        Reading {
            calibrated: true,
            ..PLAIN
        },
    );
    // Floor just under the figure measured when it was set (74.1 %): a calibrated skin model
    // keeps other people's skin tones and orange sleeves out of the mask, and of the regions
    // left, the one whose palm is nearest the operator's own tone has the most evidence.
    assert!(acc >= 0.74, "accuracy {acc}");
}

#[test]
fn fourteen_poses_on_plain_backgrounds() {
    let acc = measured("Clean", Difficulty::Clean, PLAIN);
    // The 14 poses' target, 99 %, on plain backgrounds (99.6 % when set): what is left to
    // miss here is the pose logic itself (finger count, thumb, θmax), not segmentation.
    assert!(acc >= 0.99, "accuracy {acc}");
}

#[test]
fn fourteen_poses_with_clutter_against_the_empty_room() {
    let acc = measured(
        "Typical, against the empty room",
        Difficulty::Typical,
        Reading {
            against_empty_room: true,
            ..PLAIN
        },
    );
    // Floor just under the figure measured when it was set (82.8 %): the room's doors,
    // wood and bricks no longer merge with the hand, but its people (faces, arms, other
    // hands) are still in the frame, and a hand the colour of what is behind it loses
    // pixels to the comparison.
    assert!(acc >= 0.825, "accuracy {acc}");
}

#[test]
fn fourteen_poses_with_clutter_calibrated_and_against_the_empty_room() {
    let acc = measured(
        "Typical, calibrated and against the empty room",
        Difficulty::Typical,
        Reading {
            calibrated: true,
            against_empty_room: true,
        },
    );
    // The station set up as the README says (skin calibration, reference of the empty
    // scene): the target, 99 % (1386 of 1400 when it was first met; 1386 / 1400 and
    // 0.99 round to the same f64). What is left is mostly thumbs-up read as a raised index
    // (read from a perfect mask, the pose logic alone gets 1393 of 1400), other people's
    // hands and arms of nearly the operator's tone chosen or merged, and a hand over a door
    // of its own colour.
    assert!(acc >= 0.99, "accuracy {acc}");
}

/// The station's worst misread is a pose read where there is no hand: a face, a neck, a
/// bystander's arm or hand, held still, could be taken as an answer. Each Typical room
/// again with the operator's hand out of view (the station set up as the README says:
/// calibrated on the operator's palm in that room, against the empty room): how often
/// a pose is read.
#[test]
fn rooms_without_the_operators_hand_read_as_a_pose() {
    let (w, h) = (320, 240);
    let mut rec = Recognizer::default();
    let (mut buf, mut room) = (Vec::new(), Vec::new());
    let (mut phantoms, mut n) = (0, 0);
    let mut read = std::collections::BTreeMap::<&str, u32>::new();
    for (pi, pose) in Pose::ALL.iter().enumerate() {
        for k in 0..100 {
            let spec = SceneSpec::sample(
                1_000_003 * pi as u64 + k,
                Some(*pose),
                w,
                h,
                Difficulty::Typical,
            );
            let truth = render(&spec, &mut buf);
            let v = ImageView::packed(&buf, w, h, PixelFormat::Rgb8).unwrap();
            render_background(&spec, &mut room);
            rec.set_background(&ImageView::packed(&room, w, h, PixelFormat::Rgb8).unwrap());
            rec.clear_calibration();
            rec.calibrate(&v, inner_palm(&truth, (w, h)));
            let mut away = spec.clone();
            away.centre = (-10.0 * w as f32, -10.0 * h as f32);
            render(&away, &mut buf);
            let v = ImageView::packed(&buf, w, h, PixelFormat::Rgb8).unwrap();
            n += 1;
            if let Some(p) = rec.process(&v).pose {
                phantoms += 1;
                *read.entry(p.label()).or_default() += 1;
            }
        }
    }
    let rate = phantoms as f64 / n as f64;
    eprintln!(
        "synthetic Typical without the operator's hand, calibrated and against the empty \
         room: a pose read in {phantoms}/{n} = {:.1} % ({read:?})",
        rate * 100.0
    );
    // Ceiling just over the figure measured when it was set (22.1 %; 34.6 % before regions
    // smaller than a 60 px hand were dropped, 23.7 % before the sides of a head cut by the
    // frame stopped being fingers; most of the rest are faces, necks and other people's
    // hands). The target is none: until then a phantom held still can be taken
    // as an answer, and the operator must watch the display (a fist cancels).
    assert!(
        rate <= 0.23,
        "a pose read in {rate} of frames without a hand"
    );
}

/// Poses with the hand `len` px long in a `w × h` frame, on plain backgrounds, or in Typical
/// rooms read against the empty room: (read right, of).
fn small_hands(
    config: RecognizerConfig,
    (w, h): (u32, u32),
    len: f32,
    per_pose: u64,
    in_rooms: bool,
) -> (u32, u32) {
    let mut rec = Recognizer::new(config).expect("valid config");
    let (mut buf, mut room) = (Vec::new(), Vec::new());
    let (mut right, mut n) = (0, 0);
    let difficulty = if in_rooms {
        Difficulty::Typical
    } else {
        Difficulty::Clean
    };
    for (pi, pose) in Pose::ALL.iter().enumerate() {
        for k in 0..per_pose {
            let seed = 1_000_003 * pi as u64 + k;
            let mut spec = SceneSpec::sample(seed, Some(*pose), w, h, difficulty);
            spec.hand_len_px = len;
            render(&spec, &mut buf);
            if in_rooms {
                render_background(&spec, &mut room);
                let empty = ImageView::packed(&room, w, h, PixelFormat::Rgb8).expect("room");
                rec.set_background(&empty);
            }
            let frame = ImageView::packed(&buf, w, h, PixelFormat::Rgb8).expect("frame");
            let obs = rec.process(&frame);
            n += 1;
            right += u32::from(obs.pose == Some(*pose));
            if let (Some(look), Some(hand)) = (obs.closer_look, obs.hand.as_ref()) {
                // The closer look's hand is reported in whole-frame pixels, inside its crop.
                let [x0, y0, x1, y1] = look.crop;
                let [px, py] = hand.palm_centre;
                assert!(
                    px >= x0 as f32 && px <= x1 as f32 && py >= y0 as f32 && py <= y1 as f32,
                    "palm {px},{py} outside the crop {:?}",
                    look.crop
                );
                assert!(
                    look.scale < obs.scale,
                    "{look:?} at frame scale {}",
                    obs.scale
                );
            }
        }
    }
    (right, n)
}

fn without_closer_look() -> RecognizerConfig {
    RecognizerConfig {
        closer_look: CloserLookConfig {
            max_palm_px: 0.0,
            ..CloserLookConfig::default()
        },
        ..RecognizerConfig::default()
    }
}

#[test]
fn a_hand_of_60_px_in_a_640_by_480_frame_is_read_by_a_closer_look() {
    let (without, n) = small_hands(without_closer_look(), (640, 480), 60.0, 3, false);
    let (with, _) = small_hands(RecognizerConfig::default(), (640, 480), 60.0, 3, false);
    println!("60 px hands at 640×480: {with}/{n} with the closer look, {without}/{n} without");
    // 140 frames measured 96 % with it and 44 % without (the fingers, a third of the palm
    // radius wide, fall below a working pixel).
    assert!(f64::from(with) >= 0.7 * f64::from(n), "{with}/{n}");
    assert!(with >= without + n / 4, "{with} vs {without} of {n}");
}

#[test]
fn the_closer_look_keeps_to_what_changed_since_the_empty_room() {
    // The crop is gated by the frame's comparison with the reference: in Typical rooms
    // 140 frames of 60 px hands measured 48 % with the closer look and 25 % without; these
    // 70 read 35 with it and 18 without (30, 17 and 25 with an ungated crop when set).
    let (without, n) = small_hands(without_closer_look(), (640, 480), 60.0, 5, true);
    let (with, _) = small_hands(RecognizerConfig::default(), (640, 480), 60.0, 5, true);
    println!(
        "60 px hands in rooms at 640×480: {with}/{n} with the closer look, {without}/{n} without"
    );
    assert!(with >= without + n / 6, "{with} vs {without} of {n}");
}
