//! MJPEG decoding, including frames that omit their Huffman tables (as many webcams send).

use hrc_station::camera::decode::{insert_default_dht, mjpeg_to_rgb, standard_dht_segment};
use jpeg_encoder::{ColorType, Encoder, SamplingFactor};

/// A 64x48 test card: horizontal red ramp, vertical green ramp, blue checker.
fn test_card() -> (Vec<u8>, u16, u16) {
    let (w, h) = (64u16, 48u16);
    let mut rgb = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let b = if (x / 8 + y / 8) % 2 == 0 { 40 } else { 200 };
            rgb.extend_from_slice(&[(x * 4) as u8, (y * 5) as u8, b]);
        }
    }
    (rgb, w, h)
}

/// Encodes like a webcam does: baseline, 4:2:2, standard Huffman tables.
fn encode(rgb: &[u8], w: u16, h: u16) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = Encoder::new(&mut out, 90);
    enc.set_sampling_factor(SamplingFactor::R_4_2_2);
    enc.encode(rgb, w, h, ColorType::Rgb).unwrap();
    out
}

/// Removes every DHT segment that precedes the scan.
fn strip_dht(jpeg: &[u8]) -> Vec<u8> {
    let mut out = jpeg[..2].to_vec();
    let mut i = 2;
    loop {
        assert_eq!(jpeg[i], 0xFF);
        let marker = jpeg[i + 1];
        if marker == 0xDA {
            out.extend_from_slice(&jpeg[i..]);
            return out;
        }
        let len = usize::from(u16::from_be_bytes([jpeg[i + 2], jpeg[i + 3]]));
        if marker != 0xC4 {
            out.extend_from_slice(&jpeg[i..i + 2 + len]);
        }
        i += 2 + len;
    }
}

#[test]
fn decodes_a_complete_jpeg() {
    let (rgb, w, h) = test_card();
    let jpeg = encode(&rgb, w, h);
    let mut dst = Vec::new();
    assert_eq!(mjpeg_to_rgb(&jpeg, &mut dst).unwrap(), (64, 48));
    assert_eq!(dst.len(), rgb.len());
    // Lossy, but close to the source on average.
    let err: u64 = dst
        .iter()
        .zip(&rgb)
        .map(|(a, b)| u64::from(a.abs_diff(*b)))
        .sum();
    assert!(
        err / (rgb.len() as u64) < 8,
        "mean abs error {}",
        err / rgb.len() as u64
    );
}

#[test]
fn a_frame_without_dht_decodes_with_the_standard_tables() {
    let (rgb, w, h) = test_card();
    let jpeg = encode(&rgb, w, h);
    let bare = strip_dht(&jpeg);
    assert!(
        bare.len() < jpeg.len(),
        "the encoder wrote a DHT segment to strip"
    );
    assert!(!bare.windows(2).any(|m| m == [0xFF, 0xC4]));

    // Without the insertion the decoder has no tables (the frame carries no AVI1 marker).
    let mut raw =
        zune_jpeg::JpegDecoder::new(zune_jpeg::zune_core::bytestream::ZCursor::new(&bare[..]));
    assert!(
        raw.decode().is_err(),
        "a JPEG without DHT must not decode as is"
    );

    // insert_default_dht puts them back before SOS, and the pixels match the original exactly
    // because the encoder used the same standard tables.
    let fixed = insert_default_dht(&bare);
    assert_eq!(fixed.len(), bare.len() + standard_dht_segment().len());
    let (mut a, mut b) = (Vec::new(), Vec::new());
    assert_eq!(mjpeg_to_rgb(&jpeg, &mut a).unwrap(), (64, 48));
    assert_eq!(mjpeg_to_rgb(&bare, &mut b).unwrap(), (64, 48));
    assert_eq!(a, b);
}

#[test]
fn a_frame_with_dht_is_left_alone() {
    let (rgb, w, h) = test_card();
    let jpeg = encode(&rgb, w, h);
    assert!(matches!(
        insert_default_dht(&jpeg),
        std::borrow::Cow::Borrowed(_)
    ));
}

#[test]
fn a_truncated_frame_is_an_error() {
    let (rgb, w, h) = test_card();
    let jpeg = encode(&rgb, w, h);
    let mut dst = Vec::new();
    for cut in [2, 20, jpeg.len() / 3] {
        assert!(
            mjpeg_to_rgb(&jpeg[..cut], &mut dst).is_err(),
            "cut at {cut}"
        );
    }
}
