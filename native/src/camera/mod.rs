//! The V4L2 camera: opening `/dev/videoN`, negotiating YUYV or MJPEG at the size closest to
//! the one asked for, mmap streaming, and turning each frame into packed RGB8.
//!
//! The pixel conversions ([`decode`]) and the negotiation choices ([`negotiate`]) are pure
//! functions so they can be tested without a camera; [`Camera`] is the thin shell around
//! the `v4l` crate.
//!
//! MJPEG is decoded with `zune-jpeg`: pure safe Rust (no C library to install beside
//! libclang for `v4l`), SIMD-accelerated baseline decoding fast enough for 640×480 at 30 fps
//! on one core, and it decodes straight into a caller-owned buffer, so the station reuses one
//! RGB buffer for every frame. (`jpeg-decoder` is in maintenance mode and is slower.)

pub mod decode;
pub mod negotiate;
use crate::camera::decode::{mjpeg_to_rgb, yuyv_to_rgb, FrameError};
use crate::camera::negotiate::{choose_format, OfferedFormat, SizeRange};
use negotiate::list_offered;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Duration;
use std::{fmt, io};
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
}
