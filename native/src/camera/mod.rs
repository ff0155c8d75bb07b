//! The V4L2 camera: opening `/dev/videoN`, negotiating YUYV or MJPEG at the size closest to
//! the one asked for, mmap streaming, and turning each frame into packed RGB8.
//!
//! The pixel conversions ([`yuyv_to_rgb`], [`mjpeg_to_rgb`], [`insert_default_dht`]) and the
//! negotiation choices ([`nearest_size`], [`choose_format`]) are pure functions so they can be
//! tested without a camera; [`Camera`] is the thin shell around the `v4l` crate.
//!
//! MJPEG is decoded with `zune-jpeg`: pure safe Rust (no C library to install beside
//! libclang for `v4l`), SIMD-accelerated baseline decoding fast enough for 640×480 at 30 fps
//! on one core, and it decodes straight into a caller-owned buffer, so the station reuses one
//! RGB buffer for every frame. (`jpeg-decoder` is in maintenance mode and is slower.)

use std::borrow::Cow;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use v4l::buffer::Type as BufType;
use v4l::capability::Flags as CapFlags;
use v4l::framesize::FrameSizeEnum;
use v4l::io::mmap::Stream as MmapStream;
use v4l::io::traits::CaptureStream;
use v4l::video::Capture;
use v4l::{Device, FourCC};

/// The pixel format the station asks the camera for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum FormatChoice {
    /// Whichever of YUYV and MJPEG offers the size closest to the one asked for (YUYV on a tie:
    /// no decode cost and no compression artefacts on the skin mask).
    #[default]
    Auto,
    /// Uncompressed 4:2:2 YUYV only.
    Yuyv,
    /// Motion JPEG only.
    Mjpeg,
}

/// A pixel format this station can read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum PixelFormat {
    /// YUYV 4:2:2 (fourcc `YUYV`).
    Yuyv,
    /// Motion JPEG (fourcc `MJPG`).
    Mjpeg,
}

impl PixelFormat {
    /// The V4L2 fourcc code.
    #[must_use]
    pub fn fourcc(self) -> [u8; 4] {
        match self {
            PixelFormat::Yuyv => *b"YUYV",
            PixelFormat::Mjpeg => *b"MJPG",
        }
    }

    fn from_fourcc(code: [u8; 4]) -> Option<PixelFormat> {
        match &code {
            b"YUYV" => Some(PixelFormat::Yuyv),
            b"MJPG" => Some(PixelFormat::Mjpeg),
            _ => None,
        }
    }
}

/// Frame sizes a camera offers for one format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SizeRange {
    /// Exactly this size.
    Discrete {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// Any size in the range on the step grid (continuous ranges have step 1).
    Stepwise {
        /// Smallest width.
        min_width: u32,
        /// Largest width.
        max_width: u32,
        /// Width step.
        step_width: u32,
        /// Smallest height.
        min_height: u32,
        /// Largest height.
        max_height: u32,
        /// Height step.
        step_height: u32,
    },
}

impl fmt::Display for SizeRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            SizeRange::Discrete { width, height } => write!(f, "{width}x{height}"),
            SizeRange::Stepwise {
                min_width,
                max_width,
                min_height,
                max_height,
                ..
            } => write!(f, "{min_width}x{min_height}..{max_width}x{max_height}"),
        }
    }
}

/// One format a camera offers, as enumerated.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OfferedFormat {
    /// The fourcc code, e.g. `b"YUYV"`.
    pub fourcc: [u8; 4],
    /// The driver's description, e.g. "YUYV 4:2:2".
    pub description: String,
    /// The frame sizes offered (empty when the driver does not enumerate sizes).
    pub sizes: Vec<SizeRange>,
}

impl fmt::Display for OfferedFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ({})",
            String::from_utf8_lossy(&self.fourcc),
            self.description
        )?;
        if !self.sizes.is_empty() {
            let sizes: Vec<String> = self.sizes.iter().map(ToString::to_string).collect();
            write!(f, " [{}]", sizes.join(", "))?;
        }
        Ok(())
    }
}

fn list_offered(offered: &[OfferedFormat]) -> String {
    if offered.is_empty() {
        return "nothing".to_owned();
    }
    let parts: Vec<String> = offered.iter().map(ToString::to_string).collect();
    parts.join("; ")
}

/// Why a camera could not be opened or read. Each message says what to do about it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CameraError {
    /// The path contains a NUL byte and cannot name a device.
    #[error("camera path {path:?} contains a NUL byte")]
    InvalidPath {
        /// The path as given.
        path: PathBuf,
    },
    /// No device at that path.
    #[error("camera {}: no such device; plug the camera in and check `ls /dev/video*` (`v4l2-ctl --list-devices` names each one)", path.display())]
    NotFound {
        /// The path as given.
        path: PathBuf,
    },
    /// Opening was refused.
    #[error("camera {}: permission denied; add your user to the video group (`sudo usermod -aG video $USER`, then log in again)", path.display())]
    PermissionDenied {
        /// The path as given.
        path: PathBuf,
    },
    /// Another program holds the camera.
    #[error("camera {}: busy during {op}: another program is using it; close it (`fuser {}` shows which) and try again", path.display(), path.display())]
    Busy {
        /// The path as given.
        path: PathBuf,
        /// The operation that was refused.
        op: &'static str,
    },
    /// The path is not a V4L2 device at all.
    #[error("{} is not a V4L2 video device ({reason}); give a /dev/videoN path", path.display())]
    NotV4l2 {
        /// The path as given.
        path: PathBuf,
        /// What the kernel said.
        reason: io::Error,
    },
    /// A V4L2 device that cannot capture single-planar video with streaming I/O.
    #[error("{} ({card}) is not a streaming video capture device (capabilities: {caps}); a UVC webcam also creates a metadata node, try the camera's other /dev/videoN", path.display())]
    NotCapture {
        /// The path as given.
        path: PathBuf,
        /// The device's card name.
        card: String,
        /// Its capability flags.
        caps: String,
    },
    /// The camera offers neither YUYV nor MJPEG (or not the one required by the config).
    #[error("{} ({card}) offers no format this station can read (wanted {wanted:?}; the station reads YUYV and MJPEG); it offers: {}", path.display(), list_offered(offered))]
    NoSupportedFormat {
        /// The path as given.
        path: PathBuf,
        /// The device's card name.
        card: String,
        /// What the configuration asked for.
        wanted: FormatChoice,
        /// Everything the camera offers.
        offered: Vec<OfferedFormat>,
    },
    /// The driver replaced the format asked for with another one.
    #[error("{}: asked for {} {}x{} but the driver set {} {}x{}", path.display(), String::from_utf8_lossy(&asked.0), asked.1, asked.2, String::from_utf8_lossy(&got.0), got.1, got.2)]
    FormatRefused {
        /// The path as given.
        path: PathBuf,
        /// (fourcc, width, height) asked for.
        asked: ([u8; 4], u32, u32),
        /// (fourcc, width, height) the driver set.
        got: ([u8; 4], u32, u32),
    },
    /// The camera went away (unplugged).
    #[error("camera {}: disconnected ({reason}); check the USB cable", path.display())]
    Disconnected {
        /// The path as given.
        path: PathBuf,
        /// What the kernel said.
        reason: io::Error,
    },
    /// No frame arrived in time.
    #[error("camera {}: no frame within {timeout_ms} ms; is the lens covered or the USB bus saturated?", path.display())]
    Timeout {
        /// The path as given.
        path: PathBuf,
        /// The timeout.
        timeout_ms: u64,
    },
    /// Any other system error, with the operation that failed.
    #[error("camera {}: {op} failed: {reason}", path.display())]
    Io {
        /// The path as given.
        path: PathBuf,
        /// The operation.
        op: &'static str,
        /// What the kernel said.
        reason: io::Error,
    },
    /// One frame could not be converted; the next one may be fine.
    #[error("camera frame: {0}")]
    Frame(#[from] FrameError),
}

impl CameraError {
    /// Whether the caller may simply take the next frame (a corrupt or short frame) rather
    /// than stop.
    #[must_use]
    pub fn is_transient(&self) -> bool {
        matches!(self, CameraError::Frame(_))
    }
}

/// Maps an OS error from `op` on the camera at `path` to the error that tells the user what
/// to do. Pure, so that every branch is tested without the device.
#[must_use]
pub fn classify_os_error(path: &Path, op: &'static str, err: io::Error) -> CameraError {
    let path = path.to_path_buf();
    match err.raw_os_error() {
        Some(libc::ENOENT) => CameraError::NotFound { path },
        Some(libc::EACCES | libc::EPERM) => CameraError::PermissionDenied { path },
        Some(libc::EBUSY) => CameraError::Busy { path, op },
        Some(libc::ENOTTY | libc::EISDIR) => CameraError::NotV4l2 { path, reason: err },
        Some(libc::ENODEV | libc::ENXIO) => CameraError::Disconnected { path, reason: err },
        _ if err.kind() == io::ErrorKind::NotFound => CameraError::NotFound { path },
        _ if err.kind() == io::ErrorKind::PermissionDenied => {
            CameraError::PermissionDenied { path }
        }
        _ => CameraError::Io {
            path,
            op,
            reason: err,
        },
    }
}

/// Why one frame could not be turned into RGB.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// Width or height is zero, or the frame is too large to address.
    #[error("bad frame size {width}x{height}")]
    BadSize {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// YUYV carries two pixels per macropixel: the width must be even.
    #[error("YUYV width {width} is odd")]
    OddWidth {
        /// Width.
        width: u32,
    },
    /// The row stride is shorter than a row.
    #[error("stride {stride} is shorter than a row of {min} bytes")]
    BadStride {
        /// Stride given.
        stride: usize,
        /// Bytes in one row.
        min: usize,
    },
    /// The buffer holds fewer bytes than the frame needs.
    #[error("frame has {len} bytes, expected at least {expected}")]
    Short {
        /// Bytes present.
        len: usize,
        /// Bytes needed.
        expected: usize,
    },
    /// The JPEG data could not be decoded.
    #[error("MJPEG decode failed: {0}")]
    Mjpeg(String),
    /// The JPEG decoded to a different size than negotiated.
    #[error("MJPEG frame is {width}x{height}, expected {expected_width}x{expected_height}")]
    MjpegSize {
        /// Decoded width.
        width: u32,
        /// Decoded height.
        height: u32,
        /// Negotiated width.
        expected_width: u32,
        /// Negotiated height.
        expected_height: u32,
    },
}

/// One BT.601 limited-range (Y 16..235, Cb/Cr 16..240) YCbCr sample to RGB, in integer maths
/// (8-bit fixed point, coefficients ×256 and rounded). This is the core's conversion
/// (`hrc_core::image::view::yuv_to_rgb`), so a YUYV frame converted here gives exactly the
/// pixels the recogniser would read from the same YUYV bytes in the browser or under wasm.
#[inline]
#[must_use]
pub fn ycbcr601_to_rgb(y: u8, cb: u8, cr: u8) -> [u8; 3] {
    hrc_core::image::view::yuv_to_rgb(y, cb, cr)
}

/// Converts a YUYV 4:2:2 frame (`Y0 U Y1 V` per two pixels, rows `stride` bytes apart) to
/// packed RGB8 in `dst` (resized to `width * height * 3`).
///
/// # Errors
/// A zero or odd width, a stride shorter than a row, or a buffer shorter than the frame.
pub fn yuyv_to_rgb(
    src: &[u8],
    width: u32,
    height: u32,
    stride: usize,
    dst: &mut Vec<u8>,
) -> Result<(), FrameError> {
    if width == 0 || height == 0 {
        return Err(FrameError::BadSize { width, height });
    }
    if width & 1 == 1 {
        return Err(FrameError::OddWidth { width });
    }
    let w = width as usize;
    let h = height as usize;
    let row = w * 2;
    if stride < row {
        return Err(FrameError::BadStride { stride, min: row });
    }
    // The last row needs only `row` bytes, not a full stride.
    let expected = stride
        .checked_mul(h - 1)
        .and_then(|v| v.checked_add(row))
        .ok_or(FrameError::BadSize { width, height })?;
    if src.len() < expected {
        return Err(FrameError::Short {
            len: src.len(),
            expected,
        });
    }
    dst.clear();
    dst.resize(w * h * 3, 0);
    for (src_row, dst_row) in src.chunks(stride).zip(dst.chunks_exact_mut(w * 3)) {
        let src_row = src_row.get(..row).unwrap_or(&[]);
        for (m, px) in src_row.chunks_exact(4).zip(dst_row.chunks_exact_mut(6)) {
            let (y0, u, y1, v) = (m[0], m[1], m[2], m[3]);
            px[..3].copy_from_slice(&ycbcr601_to_rgb(y0, u, v));
            px[3..].copy_from_slice(&ycbcr601_to_rgb(y1, u, v));
        }
    }
    Ok(())
}

// The standard Huffman tables of ITU-T T.81 Annex K.3 (tables K.3–K.6): 16 code-length counts,
// then the symbol values. Many webcams send MJPEG frames without a DHT segment and expect
// the decoder to use exactly these (the OpenDML MJPEG convention).
const DC_LUMA_BITS: [u8; 16] = [0, 1, 5, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0];
const DC_CHROMA_BITS: [u8; 16] = [0, 3, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0];
const DC_VALUES: [u8; 12] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11];
const AC_LUMA_BITS: [u8; 16] = [0, 2, 1, 3, 3, 2, 4, 3, 5, 5, 4, 4, 0, 0, 1, 0x7D];
const AC_LUMA_VALUES: [u8; 162] = [
    0x01, 0x02, 0x03, 0x00, 0x04, 0x11, 0x05, 0x12, 0x21, 0x31, 0x41, 0x06, 0x13, 0x51, 0x61, 0x07,
    0x22, 0x71, 0x14, 0x32, 0x81, 0x91, 0xA1, 0x08, 0x23, 0x42, 0xB1, 0xC1, 0x15, 0x52, 0xD1, 0xF0,
    0x24, 0x33, 0x62, 0x72, 0x82, 0x09, 0x0A, 0x16, 0x17, 0x18, 0x19, 0x1A, 0x25, 0x26, 0x27, 0x28,
    0x29, 0x2A, 0x34, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3A, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48, 0x49,
    0x4A, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5A, 0x63, 0x64, 0x65, 0x66, 0x67, 0x68, 0x69,
    0x6A, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7A, 0x83, 0x84, 0x85, 0x86, 0x87, 0x88, 0x89,
    0x8A, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9A, 0xA2, 0xA3, 0xA4, 0xA5, 0xA6, 0xA7,
    0xA8, 0xA9, 0xAA, 0xB2, 0xB3, 0xB4, 0xB5, 0xB6, 0xB7, 0xB8, 0xB9, 0xBA, 0xC2, 0xC3, 0xC4, 0xC5,
    0xC6, 0xC7, 0xC8, 0xC9, 0xCA, 0xD2, 0xD3, 0xD4, 0xD5, 0xD6, 0xD7, 0xD8, 0xD9, 0xDA, 0xE1, 0xE2,
    0xE3, 0xE4, 0xE5, 0xE6, 0xE7, 0xE8, 0xE9, 0xEA, 0xF1, 0xF2, 0xF3, 0xF4, 0xF5, 0xF6, 0xF7, 0xF8,
    0xF9, 0xFA,
];
const AC_CHROMA_BITS: [u8; 16] = [0, 2, 1, 2, 4, 4, 3, 4, 7, 5, 4, 4, 0, 1, 2, 0x77];
const AC_CHROMA_VALUES: [u8; 162] = [
    0x00, 0x01, 0x02, 0x03, 0x11, 0x04, 0x05, 0x21, 0x31, 0x06, 0x12, 0x41, 0x51, 0x07, 0x61, 0x71,
    0x13, 0x22, 0x32, 0x81, 0x08, 0x14, 0x42, 0x91, 0xA1, 0xB1, 0xC1, 0x09, 0x23, 0x33, 0x52, 0xF0,
    0x15, 0x62, 0x72, 0xD1, 0x0A, 0x16, 0x24, 0x34, 0xE1, 0x25, 0xF1, 0x17, 0x18, 0x19, 0x1A, 0x26,
    0x27, 0x28, 0x29, 0x2A, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3A, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48,
    0x49, 0x4A, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5A, 0x63, 0x64, 0x65, 0x66, 0x67, 0x68,
    0x69, 0x6A, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7A, 0x82, 0x83, 0x84, 0x85, 0x86, 0x87,
    0x88, 0x89, 0x8A, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9A, 0xA2, 0xA3, 0xA4, 0xA5,
    0xA6, 0xA7, 0xA8, 0xA9, 0xAA, 0xB2, 0xB3, 0xB4, 0xB5, 0xB6, 0xB7, 0xB8, 0xB9, 0xBA, 0xC2, 0xC3,
    0xC4, 0xC5, 0xC6, 0xC7, 0xC8, 0xC9, 0xCA, 0xD2, 0xD3, 0xD4, 0xD5, 0xD6, 0xD7, 0xD8, 0xD9, 0xDA,
    0xE2, 0xE3, 0xE4, 0xE5, 0xE6, 0xE7, 0xE8, 0xE9, 0xEA, 0xF2, 0xF3, 0xF4, 0xF5, 0xF6, 0xF7, 0xF8,
    0xF9, 0xFA,
];

/// The DHT segment (marker included) holding the four standard tables.
#[must_use]
pub fn standard_dht_segment() -> Vec<u8> {
    let tables: [(u8, &[u8; 16], &[u8]); 4] = [
        (0x00, &DC_LUMA_BITS, &DC_VALUES),
        (0x01, &DC_CHROMA_BITS, &DC_VALUES),
        (0x10, &AC_LUMA_BITS, &AC_LUMA_VALUES),
        (0x11, &AC_CHROMA_BITS, &AC_CHROMA_VALUES),
    ];
    let body: usize = tables.iter().map(|(_, b, v)| 1 + b.len() + v.len()).sum();
    let len = 2 + body; // the length field counts itself
    let mut seg = Vec::with_capacity(2 + len);
    seg.extend_from_slice(&[0xFF, 0xC4]);
    // 418 bytes: fits in u16 by construction.
    seg.extend_from_slice(&u16::try_from(len).unwrap_or(u16::MAX).to_be_bytes());
    for (class_id, bits, values) in tables {
        seg.push(class_id);
        seg.extend_from_slice(bits);
        seg.extend_from_slice(values);
    }
    seg
}

/// Where the DHT segment must go when `jpeg` lacks one: the offset of its SOS marker, or
/// `None` if it already has a DHT before the scan (or is not a parseable JPEG, which the
/// decoder will then report).
fn missing_dht_insert_point(jpeg: &[u8]) -> Option<usize> {
    if jpeg.get(..2) != Some(&[0xFF, 0xD8]) {
        return None;
    }
    let mut i = 2;
    loop {
        // Markers may be preceded by any number of 0xFF fill bytes.
        while jpeg.get(i) == Some(&0xFF) && jpeg.get(i + 1) == Some(&0xFF) {
            i += 1;
        }
        if jpeg.get(i) != Some(&0xFF) {
            return None;
        }
        let marker = *jpeg.get(i + 1)?;
        match marker {
            0xC4 => return None,
            0xDA => return Some(i),
            // Standalone markers without a length.
            0x01 | 0xD0..=0xD7 => i += 2,
            _ => {
                let hi = *jpeg.get(i + 2)?;
                let lo = *jpeg.get(i + 3)?;
                let seg_len = usize::from(u16::from_be_bytes([hi, lo]));
                if seg_len < 2 {
                    return None;
                }
                i += 2 + seg_len;
            }
        }
    }
}

/// Returns `jpeg` with the standard DHT segment inserted before the scan when the frame has
/// no Huffman tables of its own (borrowed unchanged otherwise).
#[must_use]
pub fn insert_default_dht(jpeg: &[u8]) -> Cow<'_, [u8]> {
    match missing_dht_insert_point(jpeg) {
        None => Cow::Borrowed(jpeg),
        Some(at) => {
            let dht = standard_dht_segment();
            let mut out = Vec::with_capacity(jpeg.len() + dht.len());
            out.extend_from_slice(jpeg.get(..at).unwrap_or(&[]));
            out.extend_from_slice(&dht);
            out.extend_from_slice(jpeg.get(at..).unwrap_or(&[]));
            Cow::Owned(out)
        }
    }
}

/// Decodes one MJPEG frame to packed RGB8 in `dst`, inserting the standard Huffman tables
/// when the frame has none. Returns the decoded (width, height).
///
/// # Errors
/// Undecodable data ([`FrameError::Mjpeg`]).
pub fn mjpeg_to_rgb(jpeg: &[u8], dst: &mut Vec<u8>) -> Result<(u32, u32), FrameError> {
    use zune_jpeg::zune_core::colorspace::ColorSpace;
    use zune_jpeg::zune_core::options::DecoderOptions;

    let data = insert_default_dht(jpeg);
    let options = DecoderOptions::default().jpeg_set_out_colorspace(ColorSpace::RGB);
    // A decoder bug on a corrupt frame must cost one frame, not the station: contain a panic
    // inside the dependency and report it as a bad frame.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut dec = zune_jpeg::JpegDecoder::new_with_options(
            zune_jpeg::zune_core::bytestream::ZCursor::new(&data[..]),
            options,
        );
        dec.decode_headers()
            .map_err(|e| FrameError::Mjpeg(format!("{e:?}")))?;
        let (w, h) = dec
            .dimensions()
            .ok_or_else(|| FrameError::Mjpeg("no dimensions after headers".to_owned()))?;
        let size = dec
            .output_buffer_size()
            .ok_or_else(|| FrameError::Mjpeg("no output size after headers".to_owned()))?;
        if size != w * h * 3 {
            return Err(FrameError::Mjpeg(format!(
                "decoder output is {size} bytes, not RGB {w}x{h}"
            )));
        }
        dst.clear();
        dst.resize(size, 0);
        dec.decode_into(dst)
            .map_err(|e| FrameError::Mjpeg(format!("{e:?}")))?;
        Ok((w, h))
    }));
    let (w, h) = match result {
        Ok(r) => r?,
        Err(_) => return Err(FrameError::Mjpeg("decoder panicked".to_owned())),
    };
    let w = u32::try_from(w).map_err(|_| FrameError::Mjpeg("width overflow".to_owned()))?;
    let h = u32::try_from(h).map_err(|_| FrameError::Mjpeg("height overflow".to_owned()))?;
    Ok((w, h))
}

/// The nearest grid point to `want` in `min..=max` stepping by `step` from `min`.
fn nearest_on_grid(min: u32, max: u32, step: u32, want: u32) -> u32 {
    if want <= min || max <= min {
        return min;
    }
    let step = step.max(1);
    let want = want.min(max);
    let below = min + (want - min) / step * step;
    let above = below.saturating_add(step);
    if above <= max && above - want < want - below {
        above
    } else {
        below
    }
}

fn size_distance(a: (u32, u32), b: (u32, u32)) -> u64 {
    u64::from(a.0.abs_diff(b.0)) + u64::from(a.1.abs_diff(b.1))
}

/// The offered size closest to `want` (exact if offered; otherwise smallest |Δw| + |Δh|, the
/// larger one on a tie so the recogniser never gets less detail than asked for).
#[must_use]
pub fn nearest_size(ranges: &[SizeRange], want: (u32, u32)) -> Option<(u32, u32)> {
    let mut best: Option<(u32, u32)> = None;
    for r in ranges {
        let cand = match *r {
            SizeRange::Discrete { width, height } => (width, height),
            SizeRange::Stepwise {
                min_width,
                max_width,
                step_width,
                min_height,
                max_height,
                step_height,
            } => (
                nearest_on_grid(min_width, max_width, step_width, want.0),
                nearest_on_grid(min_height, max_height, step_height, want.1),
            ),
        };
        best = Some(match best {
            None => cand,
            Some(b) => {
                let (db, dc) = (size_distance(b, want), size_distance(cand, want));
                let larger =
                    u64::from(cand.0) * u64::from(cand.1) > u64::from(b.0) * u64::from(b.1);
                if dc < db || (dc == db && larger) {
                    cand
                } else {
                    b
                }
            }
        });
    }
    best
}

/// Picks the format and size to ask for among what the camera offers. A format offered with
/// no enumerated sizes is tried at the requested size (the driver will adjust it).
#[must_use]
pub fn choose_format(
    offered: &[OfferedFormat],
    choice: FormatChoice,
    want: (u32, u32),
) -> Option<(PixelFormat, u32, u32)> {
    let allowed: &[PixelFormat] = match choice {
        FormatChoice::Auto => &[PixelFormat::Yuyv, PixelFormat::Mjpeg],
        FormatChoice::Yuyv => &[PixelFormat::Yuyv],
        FormatChoice::Mjpeg => &[PixelFormat::Mjpeg],
    };
    let mut best: Option<(PixelFormat, u32, u32, u64)> = None;
    for pf in allowed {
        let Some(f) = offered.iter().find(|f| f.fourcc == pf.fourcc()) else {
            continue;
        };
        let size = if f.sizes.is_empty() {
            want
        } else {
            match nearest_size(&f.sizes, want) {
                Some(s) => s,
                None => continue,
            }
        };
        let d = size_distance(size, want);
        // Strictly better only: on a tie the earlier (YUYV) wins.
        if best.is_none_or(|b| d < b.3) {
            best = Some((*pf, size.0, size.1, d));
        }
    }
    best.map(|(pf, w, h, _)| (pf, w, h))
}

/// What was agreed with the driver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Negotiated {
    /// The pixel format.
    pub format: PixelFormat,
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Bytes per row (YUYV).
    pub stride: u32,
    /// The size the configuration asked for.
    pub requested: (u32, u32),
}

/// One frame as packed RGB8, borrowed from the camera until the next frame.
#[derive(Debug, Clone, Copy)]
pub struct RgbFrame<'a> {
    /// `width * height * 3` bytes, rows top to bottom.
    pub data: &'a [u8],
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The driver's frame sequence number (gaps mean dropped frames).
    pub sequence: u32,
}

/// What the configuration asks of the camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CameraRequest {
    /// Preferred width.
    pub width: u32,
    /// Preferred height.
    pub height: u32,
    /// Pixel format.
    pub format: FormatChoice,
    /// How long to wait for a frame.
    pub timeout: Duration,
}

impl Default for CameraRequest {
    fn default() -> Self {
        CameraRequest {
            width: 640,
            height: 480,
            format: FormatChoice::Auto,
            timeout: Duration::from_secs(2),
        }
    }
}

/// An open, streaming V4L2 capture device handing out RGB8 frames.
pub struct Camera {
    // Field order is drop order: the stream (buffers, STREAMOFF) goes before the device fd.
    stream: MmapStream<'static>,
    _device: Device,
    path: PathBuf,
    card: String,
    negotiated: Negotiated,
    timeout_ms: u64,
    rgb: Vec<u8>,
}

impl fmt::Debug for Camera {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Camera")
            .field("path", &self.path)
            .field("card", &self.card)
            .field("negotiated", &self.negotiated)
            .finish_non_exhaustive()
    }
}

fn enumerate(dev: &Device) -> Vec<OfferedFormat> {
    // A device that cannot enumerate formats offers nothing we can pick.
    let Ok(formats) = dev.enum_formats() else {
        return Vec::new();
    };
    formats
        .into_iter()
        .map(|d| {
            let sizes = dev
                .enum_framesizes(d.fourcc)
                .unwrap_or_default()
                .into_iter()
                .map(|fs| match fs.size {
                    FrameSizeEnum::Discrete(s) => SizeRange::Discrete {
                        width: s.width,
                        height: s.height,
                    },
                    FrameSizeEnum::Stepwise(s) => SizeRange::Stepwise {
                        min_width: s.min_width,
                        max_width: s.max_width,
                        step_width: s.step_width,
                        min_height: s.min_height,
                        max_height: s.max_height,
                        step_height: s.step_height,
                    },
                })
                .collect();
            OfferedFormat {
                fourcc: d.fourcc.repr,
                description: d.description,
                sizes,
            }
        })
        .collect()
}

impl Camera {
    /// Opens `path`, checks it is a streaming capture device, negotiates a format and starts
    /// mmap streaming.
    ///
    /// # Errors
    /// Every failure is a [`CameraError`] whose message says what to do.
    pub fn open(path: &Path, req: &CameraRequest) -> Result<Camera, CameraError> {
        use std::os::unix::ffi::OsStrExt;
        if path.as_os_str().as_bytes().contains(&0) {
            // v4l would panic building the C string.
            return Err(CameraError::InvalidPath {
                path: path.to_path_buf(),
            });
        }
        let device = Device::with_path(path).map_err(|e| classify_os_error(path, "open", e))?;
        let caps = device.query_caps().map_err(|e| match e.raw_os_error() {
            Some(libc::ENOTTY | libc::EINVAL) => CameraError::NotV4l2 {
                path: path.to_path_buf(),
                reason: e,
            },
            _ => classify_os_error(path, "VIDIOC_QUERYCAP", e),
        })?;
        let card = caps.card.clone();
        let flags = caps.capabilities;
        if !flags.contains(CapFlags::VIDEO_CAPTURE) || !flags.contains(CapFlags::STREAMING) {
            return Err(CameraError::NotCapture {
                path: path.to_path_buf(),
                card,
                caps: format!("{flags:?}"),
            });
        }
        let offered = enumerate(&device);
        let want = (req.width, req.height);
        let Some((pf, w, h)) = choose_format(&offered, req.format, want) else {
            return Err(CameraError::NoSupportedFormat {
                path: path.to_path_buf(),
                card,
                wanted: req.format,
                offered,
            });
        };
        let asked = v4l::Format::new(w, h, FourCC::new(&pf.fourcc()));
        let got = device
            .set_format(&asked)
            .map_err(|e| classify_os_error(path, "VIDIOC_S_FMT", e))?;
        if got.fourcc.repr != pf.fourcc() {
            return Err(CameraError::FormatRefused {
                path: path.to_path_buf(),
                asked: (pf.fourcc(), w, h),
                got: (got.fourcc.repr, got.width, got.height),
            });
        }
        let format = PixelFormat::from_fourcc(got.fourcc.repr).unwrap_or(pf);
        let mut stream = MmapStream::with_buffers(&device, BufType::VideoCapture, 4)
            .map_err(|e| classify_os_error(path, "VIDIOC_REQBUFS", e))?;
        stream.set_timeout(req.timeout);
        let stride = if got.stride == 0 {
            got.width.saturating_mul(2)
        } else {
            got.stride
        };
        Ok(Camera {
            stream,
            _device: device,
            path: path.to_path_buf(),
            card,
            negotiated: Negotiated {
                format,
                width: got.width,
                height: got.height,
                stride,
                requested: want,
            },
            timeout_ms: u64::try_from(req.timeout.as_millis()).unwrap_or(u64::MAX),
            rgb: Vec::new(),
        })
    }

    /// What was negotiated.
    #[must_use]
    pub fn negotiated(&self) -> Negotiated {
        self.negotiated
    }

    /// The device's card name, e.g. "HD Pro Webcam C920".
    #[must_use]
    pub fn card(&self) -> &str {
        &self.card
    }

    /// Waits for the next frame and drops it unconverted (keeps the queue fresh while nobody
    /// looks).
    ///
    /// # Errors
    /// Timeout or disconnection.
    pub fn skip_frame(&mut self) -> Result<(), CameraError> {
        self.stream.next().map(|_| ()).map_err(|e| {
            if e.kind() == io::ErrorKind::TimedOut {
                CameraError::Timeout {
                    path: self.path.clone(),
                    timeout_ms: self.timeout_ms,
                }
            } else {
                classify_os_error(&self.path, "VIDIOC_DQBUF", e)
            }
        })
    }

    /// Waits for the next frame and returns it as RGB8. A [`CameraError::Frame`] means this
    /// one frame was bad ([`CameraError::is_transient`]); other errors end the stream.
    ///
    /// # Errors
    /// Timeout, disconnection, or a frame that does not convert.
    pub fn next_frame(&mut self) -> Result<RgbFrame<'_>, CameraError> {
        let n = self.negotiated;
        let (buf, meta) = self.stream.next().map_err(|e| {
            if e.kind() == io::ErrorKind::TimedOut {
                CameraError::Timeout {
                    path: self.path.clone(),
                    timeout_ms: self.timeout_ms,
                }
            } else {
                classify_os_error(&self.path, "VIDIOC_DQBUF", e)
            }
        })?;
        let used = usize::try_from(meta.bytesused).unwrap_or(usize::MAX);
        let data = buf.get(..used).unwrap_or(buf);
        let sequence = meta.sequence;
        match n.format {
            PixelFormat::Yuyv => {
                yuyv_to_rgb(data, n.width, n.height, n.stride as usize, &mut self.rgb)?;
            }
            PixelFormat::Mjpeg => {
                let (w, h) = mjpeg_to_rgb(data, &mut self.rgb)?;
                if (w, h) != (n.width, n.height) {
                    return Err(FrameError::MjpegSize {
                        width: w,
                        height: h,
                        expected_width: n.width,
                        expected_height: n.height,
                    }
                    .into());
                }
            }
        }
        Ok(RgbFrame {
            data: &self.rgb,
            width: n.width,
            height: n.height,
            sequence,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bt601_reference_points() {
        // Limited range: Y 16 is black, Y 235 is white, neutral chroma gives grey.
        assert_eq!(ycbcr601_to_rgb(16, 128, 128), [0, 0, 0]);
        assert_eq!(ycbcr601_to_rgb(235, 128, 128), [255, 255, 255]);
        assert_eq!(ycbcr601_to_rgb(126, 128, 128), [128, 128, 128]);
        // Below black and above white clamp.
        assert_eq!(ycbcr601_to_rgb(0, 128, 128), [0, 0, 0]);
        assert_eq!(ycbcr601_to_rgb(255, 128, 128), [255, 255, 255]);
        // BT.601 limited-range primaries (Y, Cb, Cr of 100 % red, green, blue).
        let near = |a: [u8; 3], b: [u8; 3]| a.iter().zip(b).all(|(x, y)| x.abs_diff(y) <= 2);
        assert!(near(ycbcr601_to_rgb(81, 90, 240), [255, 0, 0]));
        assert!(near(ycbcr601_to_rgb(145, 54, 34), [0, 255, 0]));
        assert!(near(ycbcr601_to_rgb(41, 240, 110), [0, 0, 255]));
    }

    #[test]
    fn yuyv_frames_match_the_core_view_pixel_for_pixel() {
        use hrc_core::image::{ImageView, PixelFormat as CorePf};
        let (w, h) = (8u32, 4u32);
        let src: Vec<u8> = (0..w * h * 2).map(|i| (i * 37 % 256) as u8).collect();
        let mut dst = Vec::new();
        yuyv_to_rgb(&src, w, h, w as usize * 2, &mut dst).unwrap();
        let view = ImageView::packed(&src, w, h, CorePf::Yuyv).unwrap();
        for y in 0..h {
            for x in 0..w {
                let i = ((y * w + x) * 3) as usize;
                assert_eq!(&dst[i..i + 3], &view.rgb(x, y), "pixel ({x}, {y})");
            }
        }
    }

    #[test]
    fn yuyv_two_pixels_share_chroma() {
        let src = [16, 128, 235, 128];
        let mut dst = Vec::new();
        yuyv_to_rgb(&src, 2, 1, 4, &mut dst).unwrap();
        assert_eq!(dst, vec![0, 0, 0, 255, 255, 255]);
    }

    #[test]
    fn yuyv_honours_stride_padding() {
        // 2x2 frame with 4 padding bytes per row; the padding must be ignored.
        let src = [
            16, 128, 16, 128, 9, 9, 9, 9, //
            235, 128, 235, 128, 9, 9, 9, 9,
        ];
        let mut dst = Vec::new();
        yuyv_to_rgb(&src, 2, 2, 8, &mut dst).unwrap();
        assert_eq!(dst, [[0u8; 6], [255u8; 6]].concat());
        // The last row may stop right after its pixels.
        yuyv_to_rgb(&src[..12], 2, 2, 8, &mut dst).unwrap();
        assert_eq!(dst, [[0u8; 6], [255u8; 6]].concat());
    }

    #[test]
    fn yuyv_rejects_bad_input() {
        let mut dst = Vec::new();
        assert_eq!(
            yuyv_to_rgb(&[0; 8], 0, 1, 4, &mut dst),
            Err(FrameError::BadSize {
                width: 0,
                height: 1
            })
        );
        assert_eq!(
            yuyv_to_rgb(&[0; 8], 3, 1, 6, &mut dst),
            Err(FrameError::OddWidth { width: 3 })
        );
        assert_eq!(
            yuyv_to_rgb(&[0; 8], 2, 1, 3, &mut dst),
            Err(FrameError::BadStride { stride: 3, min: 4 })
        );
        assert_eq!(
            yuyv_to_rgb(&[0; 7], 2, 2, 4, &mut dst),
            Err(FrameError::Short {
                len: 7,
                expected: 8
            })
        );
    }

    proptest::proptest! {
        #[test]
        fn yuyv_never_panics_and_sizes_output(
            src in proptest::collection::vec(proptest::num::u8::ANY, 0..200),
            w in 0u32..12, h in 0u32..6, pad in 0usize..4,
        ) {
            let mut dst = Vec::new();
            let stride = w as usize * 2 + pad;
            if yuyv_to_rgb(&src, w, h, stride, &mut dst).is_ok() {
                proptest::prop_assert_eq!(dst.len(), (w * h * 3) as usize);
            }
        }

        #[test]
        fn neutral_chroma_is_grey_and_monotone(y in 0u8..255) {
            let a = ycbcr601_to_rgb(y, 128, 128);
            let b = ycbcr601_to_rgb(y + 1, 128, 128);
            proptest::prop_assert!(a[0] == a[1] && a[1] == a[2]);
            proptest::prop_assert!(b[0] >= a[0]);
        }

        #[test]
        fn dht_insertion_never_panics(src in proptest::collection::vec(proptest::num::u8::ANY, 0..64)) {
            let mut with_soi = vec![0xFF, 0xD8];
            with_soi.extend_from_slice(&src);
            let _ = insert_default_dht(&with_soi);
            let _ = insert_default_dht(&src);
        }

        #[test]
        fn mjpeg_garbage_is_an_error_not_a_panic(src in proptest::collection::vec(proptest::num::u8::ANY, 0..256)) {
            let mut with_soi = vec![0xFF, 0xD8];
            with_soi.extend_from_slice(&src);
            let mut dst = Vec::new();
            proptest::prop_assert!(mjpeg_to_rgb(&with_soi, &mut dst).is_err());
        }
    }

    #[test]
    fn standard_dht_has_the_right_length() {
        let seg = standard_dht_segment();
        assert_eq!(seg.len(), 420);
        assert_eq!(&seg[..4], &[0xFF, 0xC4, 0x01, 0xA2]);
        // Each table's value count equals the sum of its bit counts.
        assert_eq!(
            DC_LUMA_BITS.iter().map(|&b| usize::from(b)).sum::<usize>(),
            12
        );
        assert_eq!(
            DC_CHROMA_BITS
                .iter()
                .map(|&b| usize::from(b))
                .sum::<usize>(),
            12
        );
        assert_eq!(
            AC_LUMA_BITS.iter().map(|&b| usize::from(b)).sum::<usize>(),
            162
        );
        assert_eq!(
            AC_CHROMA_BITS
                .iter()
                .map(|&b| usize::from(b))
                .sum::<usize>(),
            162
        );
    }

    #[test]
    fn nearest_size_prefers_exact_then_closest() {
        let offered = [
            SizeRange::Discrete {
                width: 320,
                height: 240,
            },
            SizeRange::Discrete {
                width: 640,
                height: 480,
            },
            SizeRange::Discrete {
                width: 1280,
                height: 720,
            },
        ];
        assert_eq!(nearest_size(&offered, (640, 480)), Some((640, 480)));
        assert_eq!(nearest_size(&offered, (800, 600)), Some((640, 480)));
        assert_eq!(nearest_size(&offered, (100, 100)), Some((320, 240)));
        assert_eq!(nearest_size(&[], (640, 480)), None);
        // Tie (|Δ| 160 both ways): the larger one wins.
        let tie = [
            SizeRange::Discrete {
                width: 480,
                height: 480,
            },
            SizeRange::Discrete {
                width: 800,
                height: 480,
            },
        ];
        assert_eq!(nearest_size(&tie, (640, 480)), Some((800, 480)));
    }

    #[test]
    fn nearest_size_on_stepwise_grids() {
        let grid = [SizeRange::Stepwise {
            min_width: 160,
            max_width: 1920,
            step_width: 16,
            min_height: 120,
            max_height: 1080,
            step_height: 8,
        }];
        assert_eq!(nearest_size(&grid, (640, 480)), Some((640, 480)));
        assert_eq!(nearest_size(&grid, (650, 483)), Some((656, 480)));
        assert_eq!(nearest_size(&grid, (10, 10)), Some((160, 120)));
        assert_eq!(nearest_size(&grid, (4000, 4000)), Some((1920, 1080)));
    }

    fn offered(code: &[u8; 4], sizes: &[(u32, u32)]) -> OfferedFormat {
        OfferedFormat {
            fourcc: *code,
            description: String::from_utf8_lossy(code).into_owned(),
            sizes: sizes
                .iter()
                .map(|&(width, height)| SizeRange::Discrete { width, height })
                .collect(),
        }
    }

    #[test]
    fn choose_format_follows_the_config() {
        let cam = [
            offered(b"YUYV", &[(640, 480), (320, 240)]),
            offered(b"MJPG", &[(1280, 720), (640, 480)]),
        ];
        let want = (640, 480);
        assert_eq!(
            choose_format(&cam, FormatChoice::Auto, want),
            Some((PixelFormat::Yuyv, 640, 480))
        );
        assert_eq!(
            choose_format(&cam, FormatChoice::Mjpeg, want),
            Some((PixelFormat::Mjpeg, 640, 480))
        );
        // Auto takes MJPEG when only it offers the size asked for.
        assert_eq!(
            choose_format(&cam, FormatChoice::Auto, (1280, 720)),
            Some((PixelFormat::Mjpeg, 1280, 720))
        );
        let only_h264 = [offered(b"H264", &[(640, 480)])];
        assert_eq!(choose_format(&only_h264, FormatChoice::Auto, want), None);
        let only_yuyv = [offered(b"YUYV", &[(640, 480)])];
        assert_eq!(choose_format(&only_yuyv, FormatChoice::Mjpeg, want), None);
        // A format without enumerated sizes is tried at the size asked for.
        let no_sizes = [offered(b"YUYV", &[])];
        assert_eq!(
            choose_format(&no_sizes, FormatChoice::Auto, want),
            Some((PixelFormat::Yuyv, 640, 480))
        );
    }

    #[test]
    fn os_errors_map_to_actionable_errors() {
        let p = Path::new("/dev/video0");
        let e = |n| io::Error::from_raw_os_error(n);
        assert!(matches!(
            classify_os_error(p, "open", e(libc::ENOENT)),
            CameraError::NotFound { .. }
        ));
        let denied = classify_os_error(p, "open", e(libc::EACCES));
        assert!(matches!(denied, CameraError::PermissionDenied { .. }));
        assert!(denied.to_string().contains("video group"));
        let busy = classify_os_error(p, "VIDIOC_S_FMT", e(libc::EBUSY));
        assert!(matches!(busy, CameraError::Busy { .. }));
        assert!(busy.to_string().contains("another program"));
        assert!(matches!(
            classify_os_error(p, "VIDIOC_QUERYCAP", e(libc::ENOTTY)),
            CameraError::NotV4l2 { .. }
        ));
        assert!(matches!(
            classify_os_error(p, "VIDIOC_DQBUF", e(libc::ENODEV)),
            CameraError::Disconnected { .. }
        ));
        assert!(matches!(
            classify_os_error(p, "VIDIOC_DQBUF", e(libc::EIO)),
            CameraError::Io { .. }
        ));
    }

    #[test]
    fn no_supported_format_lists_what_is_offered() {
        let err = CameraError::NoSupportedFormat {
            path: PathBuf::from("/dev/video0"),
            card: "Test Cam".to_owned(),
            wanted: FormatChoice::Auto,
            offered: vec![offered(b"H264", &[(1920, 1080)]), offered(b"GREY", &[])],
        };
        let msg = err.to_string();
        assert!(msg.contains("H264"), "{msg}");
        assert!(msg.contains("1920x1080"), "{msg}");
        assert!(msg.contains("GREY"), "{msg}");
    }
}
