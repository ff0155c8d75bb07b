//! The reference of the empty scene as a file: a PNG written by `hrc-station background`
//! and read by `run`, `calibrate` and `sim` (`--background`, `[camera] background`), checked
//! against the station's size limits before it is decoded and against the camera's frame
//! size before it is used.

use crate::error::BackgroundError;
use crate::setup::reference::Reference;
use std::path::Path;

/// Largest reference side accepted, pixels (as `camera.width`/`height` in station.toml).
pub const MAX_SIDE: u32 = 4096;

/// The reference as PNG bytes; `path` only names the file in errors.
///
/// # Errors
/// [`BackgroundError::Encode`].
pub fn encode_png(path: &Path, reference: &Reference) -> Result<Vec<u8>, BackgroundError> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(
            &reference.rgb,
            reference.width,
            reference.height,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| BackgroundError::Encode {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    Ok(bytes)
}

/// Decodes PNG bytes into a reference (any PNG colour type, converted to RGB8); `path`
/// only names the file in errors. Images wider or taller than [`MAX_SIDE`] are refused
/// before they are decoded.
///
/// # Errors
/// [`BackgroundError::Decode`].
pub fn decode_png(path: &Path, bytes: &[u8]) -> Result<Reference, BackgroundError> {
    let bad = |message: String| BackgroundError::Decode {
        path: path.to_path_buf(),
        message,
    };
    let mut reader =
        image::ImageReader::with_format(std::io::Cursor::new(bytes), image::ImageFormat::Png);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_SIDE);
    limits.max_image_height = Some(MAX_SIDE);
    // The RGBA16 image at the largest size, with room for the decoder's rows.
    limits.max_alloc = Some(u64::from(MAX_SIDE) * u64::from(MAX_SIDE) * 8 + (16 << 20));
    reader.limits(limits);
    let img = reader.decode().map_err(|e| bad(e.to_string()))?.to_rgb8();
    let (width, height) = img.dimensions();
    if width == 0 || height == 0 {
        return Err(bad(format!("empty image ({width}×{height})")));
    }
    Ok(Reference {
        width,
        height,
        rgb: img.into_raw(),
    })
}

/// Writes the reference as a PNG (through a temporary file, so an old one is never left
/// half written).
///
/// # Errors
/// [`BackgroundError::Encode`] or [`BackgroundError::Write`].
pub fn save_reference(path: &Path, reference: &Reference) -> Result<(), BackgroundError> {
    let bytes = encode_png(path, reference)?;
    crate::write_replacing(path, &bytes).map_err(|reason| BackgroundError::Write {
        path: path.to_path_buf(),
        reason,
    })
}

/// Reads and decodes a reference file.
///
/// # Errors
/// [`BackgroundError::Read`], or what [`decode_png`] finds.
pub fn load_reference(path: &Path) -> Result<Reference, BackgroundError> {
    let bytes = std::fs::read(path).map_err(|reason| BackgroundError::Read {
        path: path.to_path_buf(),
        reason,
    })?;
    decode_png(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::startup::{load_for_run, use_background};
    use hrc_core::recognizer::Recognizer;
    use std::path::PathBuf;

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("hrc-bg-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn checked(e: &BackgroundError) {
        let msg = e.to_string();
        assert!(msg.contains("hrc-station background"), "{msg}");
        assert!(msg.contains("[camera] background"), "{msg}");
    }

    #[test]
    fn a_missing_corrupt_or_wrong_size_file_says_what_to_do() {
        let dir = temp_dir("bad");
        let e = load_reference(&dir.join("none.png")).unwrap_err();
        assert!(matches!(e, BackgroundError::Read { .. }), "{e:?}");
        checked(&e);
        let file = dir.join("bad.png");
        let reference = Reference {
            width: 16,
            height: 12,
            rgb: (0..16 * 12 * 3).map(|v| (v * 7 % 256) as u8).collect(),
        };
        let png = encode_png(&file, &reference).unwrap();
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new(&mut jpeg)
            .encode(&reference.rgb, 16, 12, image::ExtendedColorType::Rgb8)
            .unwrap();
        let mut flipped = png.clone();
        let mid = flipped.len() / 2;
        flipped[mid] ^= 0x5A;
        for bytes in [
            b"not an image".to_vec(),
            Vec::new(),
            png[..png.len() / 2].to_vec(),
            flipped,
            jpeg,
        ] {
            std::fs::write(&file, &bytes).unwrap();
            let e = load_reference(&file).unwrap_err();
            assert!(matches!(e, BackgroundError::Decode { .. }), "{e:?}");
            assert!(e.to_string().contains("bad.png"), "{e}");
            checked(&e);
        }
        // A good file of another size than the camera's frames.
        save_reference(&file, &reference).unwrap();
        let loaded = load_for_run(Some(&file)).unwrap();
        let mut r = Recognizer::default();
        let e = use_background(&mut r, loaded.as_ref(), (320, 240), &mut Vec::new()).unwrap_err();
        let BackgroundError::WrongSize {
            found, expected, ..
        } = &e
        else {
            panic!("expected WrongSize, got {e:?}");
        };
        assert_eq!((*found, *expected), ((16, 12), (320, 240)));
        assert!(e.to_string().contains("16×12"), "{e}");
        checked(&e);
        assert!(!r.has_background());
        let mut out = Vec::new();
        use_background(&mut r, loaded.as_ref(), (16, 12), &mut out).unwrap();
        assert!(r.has_background());
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains("bad.png (16×12)"), "{text}");
        // None clears it.
        use_background(&mut r, None, (16, 12), &mut Vec::new()).unwrap();
        assert!(!r.has_background());
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The PNG chunk CRC (CRC-32, polynomial 0xEDB88320).
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = !0u32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 == 1 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }

    #[test]
    fn a_huge_png_is_refused_before_it_is_decoded() {
        // A valid header claiming 5000 × 5000 pixels, and no data.
        let small = encode_png(
            Path::new("x"),
            &Reference {
                width: 1,
                height: 1,
                rgb: vec![1, 2, 3],
            },
        )
        .unwrap();
        let mut big = small.clone();
        // IHDR's width and height are bytes 16..24, its CRC (of type and data) 29..33.
        big[16..20].copy_from_slice(&5000u32.to_be_bytes());
        big[20..24].copy_from_slice(&5000u32.to_be_bytes());
        let crc = crc32(&big[12..29]);
        big[29..33].copy_from_slice(&crc.to_be_bytes());
        let e = decode_png(Path::new("big"), &big).unwrap_err();
        assert!(e.to_string().contains("limit"), "{e}");
        assert_eq!(
            decode_png(Path::new("small"), &small).unwrap().rgb,
            [1, 2, 3]
        );
    }
}
