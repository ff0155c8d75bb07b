//! The recogniser with its learned second stage installed (the lite landmark model of
//! `scripts/fetch-model.sh`): a real hand is found and read, tracking takes over on the next
//! frame, frames without a hand give no pose, bad frames never panic, and a warm frame
//! allocates nothing. Skipped, with a notice, when `models/` has not been generated.

use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::pose::Pose;
use hrc_core::recognizer::{LandmarkNet, Recognizer, RecognizerConfig};
use proptest::prelude::*;

mod counting_alloc;

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

/// The allocation count is global: tests here run one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn models() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

fn net() -> Option<LandmarkNet> {
    let path = models().join("hand_landmark_lite.hrcnn");
    let Ok(bytes) = std::fs::read(&path) else {
        println!(
            "NOTICE: skipped: {} not found; run scripts/fetch-model.sh",
            path.display()
        );
        return None;
    };
    Some(LandmarkNet::from_bytes(&bytes).expect("the converted model is a landmark net"))
}

/// The golden file's real hand photo (an open palm, ASL 5) pasted into a 448×336 grey
/// frame, or `None` when the golden file was made without it.
fn open_palm_frame() -> Option<(Vec<u8>, u32, u32)> {
    let text = std::fs::read_to_string(models().join("hand_landmark_lite.golden.json")).ok()?;
    let golden: serde_json::Value = serde_json::from_str(&text).ok()?;
    let case = golden["cases"]
        .as_array()?
        .iter()
        .find(|c| c["name"] == "hand")?;
    let hex = case["input"]["rgb8_hex"].as_str()?.as_bytes();
    let nib = |c: u8| (c as char).to_digit(16).expect("hex digit") as u8;
    let crop: Vec<u8> = hex
        .chunks_exact(2)
        .map(|p| nib(p[0]) << 4 | nib(p[1]))
        .collect();
    let (w, h) = (448u32, 336u32);
    let mut frame = vec![128u8; (w * h * 3) as usize];
    for y in 0..224usize {
        for x in 0..224usize {
            let dst = ((y + 56) * w as usize + x + 112) * 3;
            let src = (y * 224 + x) * 3;
            frame[dst..dst + 3].copy_from_slice(&crop[src..src + 3]);
        }
    }
    Some((frame, w, h))
}

#[test]
fn a_real_open_palm_is_found_read_and_then_tracked() {
    let _serial = serial();
    let Some(net) = net() else { return };
    let Some((frame, w, h)) = open_palm_frame() else {
        println!("NOTICE: skipped: the golden file has no hand photo (no ../shared/data when it was made)");
        return;
    };
    let mut rec = Recognizer::default();
    rec.set_landmark_net(Some(net));
    let view = ImageView::packed(&frame, w, h, PixelFormat::Rgb8).unwrap();
    let first = rec.process(&view).clone();
    let lm = first.landmarks.expect("the net finds the hand");
    assert!(lm.presence > 0.9, "presence {}", lm.presence);
    assert!(!lm.tracked);
    assert_eq!(first.pose, Some(Pose::M5), "{first:?}");
    let hand = first.hand.as_ref().expect("a hand");
    assert_eq!(hand.finger_count(), 5);
    // The box lies on the pasted photo.
    assert!(
        hand.bbox[0] >= 100 && hand.bbox[2] <= 350,
        "{:?}",
        hand.bbox
    );
    let second = rec.process(&view).clone();
    let lm2 = second.landmarks.expect("still found");
    assert!(
        lm2.tracked,
        "the second frame starts from the first frame's hand"
    );
    assert_eq!(lm2.runs, 1);
    assert_eq!(second.pose, Some(Pose::M5));
    // Without tracking every frame is a fresh search.
    rec.reset_tracking();
    assert!(!rec.process(&view).landmarks.expect("found").tracked);
}

#[test]
fn no_hand_gives_no_pose() {
    let _serial = serial();
    let Some(net) = net() else { return };
    let mut rec = Recognizer::default();
    rec.set_landmark_net(Some(net));
    for fill in [0u8, 128, 255] {
        let frame = vec![fill; 320 * 240 * 3];
        let view = ImageView::packed(&frame, 320, 240, PixelFormat::Rgb8).unwrap();
        let obs = rec.process(&view);
        assert_eq!(obs.pose, None, "fill {fill}");
        assert!(obs.landmarks.is_none());
    }
}

#[test]
fn a_warm_frame_allocates_nothing() {
    let _serial = serial();
    let Some(net) = net() else { return };
    let Some((frame, w, h)) = open_palm_frame() else {
        return;
    };
    let mut cfg = RecognizerConfig::default();
    cfg.landmarks.track = false;
    let mut rec = Recognizer::new(cfg).unwrap();
    rec.set_landmark_net(Some(net));
    let view = ImageView::packed(&frame, w, h, PixelFormat::Rgb8).unwrap();
    for _ in 0..3 {
        rec.process(&view);
    }
    let before = counting_alloc::allocations();
    for _ in 0..2 {
        rec.process(&view);
    }
    assert_eq!(counting_alloc::allocations() - before, 0);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Any small frame of any content, with the net installed: an observation, never a panic.
    #[test]
    fn odd_frames_never_panic(w in 1u32..40, h in 1u32..40, seed in any::<u64>()) {
        let _serial = serial();
        let Some(net) = net() else { return Ok(()) };
        let mut rec = Recognizer::default();
        rec.set_landmark_net(Some(net));
        let mut state = seed | 1;
        let frame: Vec<u8> = (0..w * h * 3)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 24) as u8
            })
            .collect();
        let view = ImageView::packed(&frame, w, h, PixelFormat::Rgb8).unwrap();
        let obs = rec.process(&view);
        prop_assert!(obs.confidence.is_finite());
        // A second frame exercises tracking from whatever the first found.
        rec.process(&view);
    }
}
