//! Fuzz the recogniser's input: arbitrary sizes, strides, pixel formats and bytes (zero,
//! odd and huge dimensions, short buffers, noise, flat colours) must give a typed `ViewError` or an observation,
//! and a calibration region anywhere (even outside the frame) must be refused or used,
//! never a panic. Frames that pass are processed twice, the second time with the
//! calibration taken from them, so both skin tables and the adaptation run.
#![no_main]

use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::recognizer::Recognizer;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 16 {
        return;
    }
    let (head, pixels) = data.split_at(16);
    let u16_at = |i: usize| u16::from_le_bytes([head[i], head[i + 1]]);
    // Mostly small frames (fast iterations), now and then the limits.
    let dim = |v: u16| {
        if v & 0x8000 != 0 {
            u32::from(v) * 4
        } else {
            u32::from(v % 200)
        }
    };
    let (width, height) = (dim(u16_at(0)), dim(u16_at(2)));
    let format = match head[4] % 4 {
        0 => PixelFormat::Rgb8,
        1 => PixelFormat::Rgba8,
        2 => PixelFormat::Bgra8,
        _ => PixelFormat::Yuyv,
    };
    let row = (width as usize).saturating_mul(format.bytes_per_pixel() as usize);
    // Sometimes too small a stride, usually a little padding.
    let stride = row
        .saturating_add(usize::from(head[5]))
        .saturating_sub(usize::from(head[6] % 4));
    let region = [
        u32::from(u16_at(7)),
        u32::from(u16_at(9)),
        u32::from(u16_at(11)),
        u32::from(u16_at(13)),
    ];
    // Usually the bytes are repeated to fill the frame, so most inputs reach the pipeline;
    // with the header's last bit set they are taken as they are (short buffers).
    let needed = stride.saturating_mul(height as usize).min(1 << 22);
    let filled: Vec<u8>;
    let buffer = if head[15] & 1 == 0 && !pixels.is_empty() {
        filled = pixels.iter().copied().cycle().take(needed).collect();
        &filled[..]
    } else {
        pixels
    };
    let Ok(view) = ImageView::new(buffer, width, height, stride, format) else {
        return;
    };
    let mut rec = Recognizer::default();
    let first = rec.process(&view).clone();
    if let Some(hand) = &first.hand {
        assert!(hand.bbox[0] <= hand.bbox[2] && hand.bbox[1] <= hand.bbox[3]);
    }
    if rec.calibrate(&view, region).is_some() {
        assert!(rec.calibration().is_some());
    }
    let _ = rec.process(&view);
});
