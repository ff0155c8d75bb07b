//! Once warm, `Recognizer::process` allocates nothing: a counting global allocator checks it.

use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::recognizer::{Observation, Recognizer};

mod counting_alloc;

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

/// The count is the whole process's: the tests take turns, so one's set-up is not counted
/// in another's warm frames.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A frame with a skin-coloured hand-like blob whose fingers move with `k`.
fn frame(w: usize, h: usize, k: usize) -> Vec<u8> {
    frame_with_hand(w, h, k, h as f32)
}

/// … with the hand drawn to `size` (the frame's height for [`frame`]).
fn frame_with_hand(w: usize, h: usize, k: usize, size: f32) -> Vec<u8> {
    let mut px = vec![60u8; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f32 - w as f32 / 2.0, y as f32 - h as f32 * 0.6);
            let palm = fx * fx + fy * fy < (size * 0.15).powi(2);
            let finger = fy < 0.0
                && fy > -size * 0.4
                && ((fx + (k as f32 * 3.0)) % (size * 0.1).max(12.0)).abs()
                    < (size * 0.02).max(2.5)
                && fx.abs() < size * 0.2;
            let arm = fy > 0.0 && fx.abs() < size * 0.1;
            if palm || finger || arm {
                px[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[214, 160, 130]);
            }
        }
    }
    px
}

/// Reads the 640 × 480 `frames` three rounds to warm up (every buffer grows to its largest
/// size; the recogniser cycles three hand buffers, so three rounds grow them all), then
/// three more, each observation seen by `seen`; returns the allocations of the last three.
fn allocations_once_warm(
    rec: &mut Recognizer,
    frames: &[Vec<u8>],
    mut seen: impl FnMut(&Observation),
) -> usize {
    for _ in 0..3 {
        for f in frames {
            rec.process(&ImageView::packed(f, 640, 480, PixelFormat::Rgb8).unwrap());
        }
    }
    let before = counting_alloc::allocations();
    for _ in 0..3 {
        for f in frames {
            seen(rec.process(&ImageView::packed(f, 640, 480, PixelFormat::Rgb8).unwrap()));
        }
    }
    counting_alloc::allocations() - before
}

#[test]
fn process_allocates_nothing_once_warm() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let frames: Vec<Vec<u8>> = (0..4).map(|k| frame(640, 480, k)).collect();
    let mut rec = Recognizer::default();
    // With a reference of the empty scene too, so the comparison with it is measured.
    let empty = vec![60u8; 640 * 480 * 3];
    rec.set_background(&ImageView::packed(&empty, 640, 480, PixelFormat::Rgb8).unwrap());
    // And calibrated on the palm, so each region's colour is measured against it.
    let palm = ImageView::packed(&frames[0], 640, 480, PixelFormat::Rgb8).unwrap();
    rec.calibrate(&palm, [300, 270, 340, 300])
        .expect("the palm is skin");
    let mut fingers = 0;
    let allocations = allocations_once_warm(&mut rec, &frames, |obs| {
        fingers += obs.hand.as_ref().map_or(0, |h| h.finger_count());
    });
    assert!(fingers > 0, "the frames must exercise the finger stage");
    assert_eq!(
        rec.observation().mask.background,
        hrc_core::recognizer::BackgroundUse::Used
    );
    assert!(rec
        .observation()
        .candidates
        .iter()
        .any(|c| c.colour_d2.is_some()));
    assert_eq!(allocations, 0, "allocations per warm frame");
}

#[test]
fn the_closer_look_at_a_small_hand_allocates_nothing_once_warm() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // A hand of 120 px in 640 × 480: its palm is under 7 working pixels, so every frame is
    // read twice, the second time at a crop around the hand.
    let frames: Vec<Vec<u8>> = (0..4)
        .map(|k| frame_with_hand(640, 480, k, 120.0))
        .collect();
    let mut rec = Recognizer::default();
    let mut looked = 0;
    let allocations = allocations_once_warm(&mut rec, &frames, |obs| {
        looked += u32::from(obs.closer_look.is_some());
    });
    assert_eq!(looked, 12, "every frame needs the closer look");
    assert_eq!(allocations, 0, "allocations per warm frame");
}
