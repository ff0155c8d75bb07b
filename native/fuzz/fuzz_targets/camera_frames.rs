//! Fuzz what the camera driver hands over: an MJPEG frame (any bytes, with or without
//! Huffman tables) and a YUYV frame of any size and stride. Each decodes or gives a typed
//! `FrameError`, never a panic; a decoded frame is exactly width × height × 3 bytes.
#![no_main]

use hrc_station::camera::decode::{mjpeg_to_rgb, yuyv_to_rgb};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut rgb = Vec::new();
    if let Ok((w, h)) = mjpeg_to_rgb(data, &mut rgb) {
        assert_eq!(rgb.len(), w as usize * h as usize * 3);
    }
    if data.len() >= 6 {
        let (head, src) = data.split_at(6);
        let width = u32::from(u16::from_le_bytes([head[0], head[1]]) % 1024);
        let height = u32::from(u16::from_le_bytes([head[2], head[3]]) % 1024);
        let stride = (width as usize * 2)
            .saturating_add(usize::from(head[4]))
            .saturating_sub(usize::from(head[5] % 8));
        if yuyv_to_rgb(src, width, height, stride, &mut rgb).is_ok() {
            assert_eq!(rgb.len(), width as usize * height as usize * 3);
        }
    }
});
