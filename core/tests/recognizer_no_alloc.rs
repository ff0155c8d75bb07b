//! Once warm, `Recognizer::process` allocates nothing: a counting global allocator checks it.

use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::recognizer::Recognizer;

mod counting_alloc;

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

/// A frame with a skin-coloured hand-like blob whose fingers move with `k`.
fn frame(w: usize, h: usize, k: usize) -> Vec<u8> {
    let mut px = vec![60u8; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f32 - w as f32 / 2.0, y as f32 - h as f32 * 0.6);
            let palm = fx * fx + fy * fy < (h as f32 * 0.15).powi(2);
            let finger = fy < 0.0
                && fy > -(h as f32) * 0.4
                && ((fx + (k as f32 * 3.0)) % 24.0).abs() < 5.0
                && fx.abs() < h as f32 * 0.2;
            let arm = fy > 0.0 && fx.abs() < h as f32 * 0.1;
            if palm || finger || arm {
                px[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[214, 160, 130]);
            }
        }
    }
    px
}

#[test]
fn process_allocates_nothing_once_warm() {
    let frames: Vec<Vec<u8>> = (0..4).map(|k| frame(640, 480, k)).collect();
    let mut rec = Recognizer::default();
    // With a reference of the empty scene too, so the comparison with it is measured.
    let empty = vec![60u8; 640 * 480 * 3];
    rec.set_background(&ImageView::packed(&empty, 640, 480, PixelFormat::Rgb8).unwrap());
    // And calibrated on the palm, so each region's colour is measured against it.
    let palm = ImageView::packed(&frames[0], 640, 480, PixelFormat::Rgb8).unwrap();
    rec.calibrate(&palm, [300, 270, 340, 300])
        .expect("the palm is skin");
    // Warm up: every frame once, so each buffer has grown to its largest size.
    // The recogniser cycles three hand buffers, so three rounds grow them all.
    for _ in 0..3 {
        for f in &frames {
            let v = ImageView::packed(f, 640, 480, PixelFormat::Rgb8).unwrap();
            rec.process(&v);
        }
    }
    let before = counting_alloc::allocations();
    let mut fingers = 0;
    for _ in 0..3 {
        for f in &frames {
            let v = ImageView::packed(f, 640, 480, PixelFormat::Rgb8).unwrap();
            fingers += rec
                .process(&v)
                .hand
                .as_ref()
                .map_or(0, |h| h.finger_count());
        }
    }
    let after = counting_alloc::allocations();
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
    assert_eq!(after - before, 0, "allocations per warm frame");
}
