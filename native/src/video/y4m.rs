//! YUV4MPEG2 (y4m) video files: a writer of RGB frames as 4:2:0 (`C420jpeg`, BT.601 full
//! range, chroma the mean of each 2 × 2 block, odd sizes rounded up), and a streaming
//! reader back to RGB.
//!
//! The reader takes 4:2:0 in any of its sitings (`C420jpeg`, `C420paldv`, `C420mpeg2`,
//! `C420`: read alike, the siting only shifts chroma by a fraction of a pixel), `C444` and
//! `Cmono`, progressive only, 1–8192 pixels a side. A frame's buffer grows only as its
//! bytes arrive, so a header that claims a huge frame over a short file costs nothing;
//! every malformed input is a [`Y4mError`] saying what to do, never a panic.
//!
//! (The training page's fake-camera videos, `serve::video`, are limited-range 4:2:0 for
//! Chromium; this module is the full-range, JPEG-matrix file of the demonstrations.)

use hrc_core::image::ycbcr::{planes_to_rgb_into, rgb_to_420_into, ChromaPlanes};
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;

/// The largest width or height read or written.
pub const MAX_SIDE: u32 = 8192;
/// The longest stream or frame header line accepted, bytes.
const MAX_HEADER: usize = 4096;

/// An RGB8 frame, row-major, 3 bytes a pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbFrame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width × height × 3` bytes.
    pub rgb: Vec<u8>,
}

/// The sample layout of a y4m stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Chroma {
    /// 4:2:0: chroma planes of ⌈W/2⌉ × ⌈H/2⌉ (any siting).
    C420,
    /// 4:4:4: full-size chroma planes.
    C444,
    /// Luma only.
    Mono,
}

/// Why a y4m stream could not be read or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Y4mError {
    /// The file could not be opened or read.
    #[error("reading {what}: {source}")]
    Io {
        /// The file or stream.
        what: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The stream does not start with the y4m signature.
    #[error("not a y4m file: it does not start with \"YUV4MPEG2 \"; convert the video first, e.g. `ffmpeg -i in.mp4 -pix_fmt yuv420p out.y4m`")]
    NotY4m,
    /// The stream header is malformed.
    #[error("the y4m header is malformed: {reason}; write it as `YUV4MPEG2 W640 H480 F30:1 Ip C420jpeg`")]
    BadHeader {
        /// What is wrong.
        reason: String,
    },
    /// A colour space this reader does not take.
    #[error("unsupported y4m colour space C{0}: convert to 8-bit 4:2:0 (`ffmpeg -i in.y4m -pix_fmt yuv420p out.y4m`); C420jpeg, C420paldv, C420mpeg2, C420, C444 and Cmono are read")]
    UnsupportedColour(String),
    /// Width or height out of range.
    #[error("the frame size {width}×{height} is outside 1–{MAX_SIDE} pixels a side; scale the video first (`ffmpeg -vf scale=640:480`)")]
    BadSize {
        /// Width.
        width: u64,
        /// Height.
        height: u64,
    },
    /// Interlaced video.
    #[error("interlaced y4m (I{0}) is not supported: deinterlace it first (`ffmpeg -i in.y4m -vf yadif out.y4m`)")]
    Interlaced(char),
    /// A frame does not start with `FRAME`.
    #[error("frame {frame} does not start with a FRAME marker: the file is damaged or its header's size or colour space is wrong")]
    MissingFrameMarker {
        /// Index of the frame, from 0.
        frame: usize,
    },
    /// A frame ends early.
    #[error("frame {frame} is truncated: {got} of {expected} bytes; the file was cut short (re-copy or re-export it)")]
    Truncated {
        /// Index of the frame, from 0.
        frame: usize,
        /// Bytes read.
        got: usize,
        /// Bytes the header's size and colour space need.
        expected: usize,
    },
    /// The RGB buffer handed to the writer has the wrong length.
    #[error("an RGB frame of {width}×{height} needs {expected} bytes, got {got}")]
    FrameLength {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// Bytes needed.
        expected: usize,
        /// Bytes given.
        got: usize,
    },
}

impl Y4mError {
    fn io(what: &str, source: std::io::Error) -> Y4mError {
        Y4mError::Io {
            what: what.to_string(),
            source,
        }
    }
}

fn check_size(width: u64, height: u64) -> Result<(u32, u32), Y4mError> {
    let ok = |v: u64| (1..=u64::from(MAX_SIDE)).contains(&v);
    if ok(width) && ok(height) {
        // Both are at most MAX_SIDE: the casts are exact.
        Ok((width as u32, height as u32))
    } else {
        Err(Y4mError::BadSize { width, height })
    }
}

/// Writes RGB frames as a `C420jpeg` y4m stream.
#[derive(Debug)]
pub struct Y4mWriter<W: Write> {
    out: W,
    width: u32,
    height: u32,
    planes: Vec<u8>,
}

impl<W: Write> Y4mWriter<W> {
    /// Writes the stream header `YUV4MPEG2 W.. H.. F<fps>:1 Ip A1:1 C420jpeg`.
    ///
    /// # Errors
    /// [`Y4mError::BadSize`] outside 1–8192 a side (or fps 0), [`Y4mError::Io`].
    pub fn new(mut out: W, width: u32, height: u32, fps: u32) -> Result<Self, Y4mError> {
        check_size(u64::from(width), u64::from(height))?;
        if fps == 0 {
            return Err(Y4mError::BadHeader {
                reason: "the frame rate is 0".into(),
            });
        }
        let header = format!("YUV4MPEG2 W{width} H{height} F{fps}:1 Ip A1:1 C420jpeg\n");
        out.write_all(header.as_bytes())
            .map_err(|e| Y4mError::io("the y4m stream", e))?;
        Ok(Y4mWriter {
            out,
            width,
            height,
            planes: Vec::new(),
        })
    }

    /// Appends one frame of packed RGB8.
    ///
    /// # Errors
    /// [`Y4mError::FrameLength`] for a buffer of the wrong size, [`Y4mError::Io`].
    pub fn write_frame(&mut self, rgb: &[u8]) -> Result<(), Y4mError> {
        rgb_to_420(
            rgb,
            self.width,
            self.height,
            YuvRange::Full,
            &mut self.planes,
        )?;
        self.out
            .write_all(b"FRAME\n")
            .and_then(|()| self.out.write_all(&self.planes))
            .map_err(|e| Y4mError::io("the y4m stream", e))
    }

    /// Flushes and returns the sink.
    ///
    /// # Errors
    /// [`Y4mError::Io`] from the flush.
    pub fn finish(mut self) -> Result<W, Y4mError> {
        self.out
            .flush()
            .map_err(|e| Y4mError::io("the y4m stream", e))?;
        Ok(self.out)
    }
}

pub use hrc_core::image::ycbcr::YuvRange;

/// Packed RGB8 to planar 4:2:0 (Y, Cb, Cr) in `range` into `out`; chroma planes
/// ⌈w/2⌉ × ⌈h/2⌉, each the mean of the pixels of its block inside the frame.
///
/// # Errors
/// [`Y4mError::FrameLength`] when `rgb` is not `width × height × 3` bytes.
pub fn rgb_to_420(
    rgb: &[u8],
    width: u32,
    height: u32,
    range: YuvRange,
    out: &mut Vec<u8>,
) -> Result<(), Y4mError> {
    let (w, h) = (width as usize, height as usize);
    let expected = w * h * 3;
    if rgb.len() != expected {
        return Err(Y4mError::FrameLength {
            width,
            height,
            expected,
            got: rgb.len(),
        });
    }
    rgb_to_420_into(rgb, w, h, range, out);
    Ok(())
}

/// Reads a y4m stream frame by frame.
#[derive(Debug)]
pub struct Y4mReader<R: Read> {
    input: BufReader<R>,
    width: u32,
    height: u32,
    fps: (u32, u32),
    chroma: Chroma,
    frame: usize,
    planes: Vec<u8>,
}

impl Y4mReader<File> {
    /// Opens a y4m file and reads its header.
    ///
    /// # Errors
    /// [`Y4mError::Io`] naming the file, or the header's error.
    pub fn open(path: &Path) -> Result<Y4mReader<File>, Y4mError> {
        let file = File::open(path).map_err(|e| Y4mError::io(&path.display().to_string(), e))?;
        Y4mReader::from_reader(file)
    }
}

/// Reads up to `\n` (not kept), at most [`MAX_HEADER`] bytes; `None` at a clean end.
fn read_line<R: Read>(input: &mut BufReader<R>, what: &str) -> Result<Option<Vec<u8>>, Y4mError> {
    let mut line = Vec::new();
    let n = input
        .by_ref()
        .take(MAX_HEADER as u64 + 1)
        .read_until(b'\n', &mut line)
        .map_err(|e| Y4mError::io(what, e))?;
    if n == 0 {
        return Ok(None);
    }
    if line.last() == Some(&b'\n') {
        line.pop();
        Ok(Some(line))
    } else {
        Err(Y4mError::BadHeader {
            reason: format!("{what} is not a line of at most {MAX_HEADER} bytes"),
        })
    }
}

impl<R: Read> Y4mReader<R> {
    /// Reads the stream header from `inner`.
    ///
    /// # Errors
    /// [`Y4mError::NotY4m`], [`Y4mError::BadHeader`], [`Y4mError::UnsupportedColour`],
    /// [`Y4mError::BadSize`], [`Y4mError::Interlaced`], [`Y4mError::Io`].
    pub fn from_reader(inner: R) -> Result<Y4mReader<R>, Y4mError> {
        let mut input = BufReader::new(inner);
        let mut magic = Vec::new();
        input
            .by_ref()
            .take(10)
            .read_to_end(&mut magic)
            .map_err(|e| Y4mError::io("the y4m header", e))?;
        if magic != b"YUV4MPEG2 " {
            return Err(Y4mError::NotY4m);
        }
        let line = read_line(&mut input, "the y4m header")?.ok_or(Y4mError::BadHeader {
            reason: "it ends before its line does".into(),
        })?;
        let text = String::from_utf8_lossy(&line);
        let (mut width, mut height, mut fps) = (None, None, (30, 1));
        let mut chroma = Chroma::C420;
        for token in text.split(' ').filter(|t| !t.is_empty()) {
            let mut chars = token.chars();
            let tag = chars.next().unwrap_or(' ');
            let value = chars.as_str();
            let number = |what: &str| {
                value.parse::<u64>().map_err(|_| Y4mError::BadHeader {
                    reason: format!("{what} {value:?} is not a number"),
                })
            };
            match tag {
                'W' => width = Some(number("the width")?),
                'H' => height = Some(number("the height")?),
                'F' => {
                    let parsed = value
                        .split_once(':')
                        .and_then(|(n, d)| Some((n.parse::<u32>().ok()?, d.parse::<u32>().ok()?)));
                    match parsed {
                        Some((n, d)) if n > 0 && d > 0 => fps = (n, d),
                        _ => {
                            return Err(Y4mError::BadHeader {
                                reason: format!("the frame rate F{value} is not N:D"),
                            })
                        }
                    }
                }
                'I' => match value {
                    "p" | "?" => {}
                    other => return Err(Y4mError::Interlaced(other.chars().next().unwrap_or('?'))),
                },
                'C' => {
                    chroma = match value {
                        "420jpeg" | "420paldv" | "420mpeg2" | "420" => Chroma::C420,
                        "444" => Chroma::C444,
                        "mono" => Chroma::Mono,
                        other => return Err(Y4mError::UnsupportedColour(other.to_string())),
                    }
                }
                // Aspect ratio and extensions do not change the samples.
                _ => {}
            }
        }
        let (Some(w), Some(h)) = (width, height) else {
            return Err(Y4mError::BadHeader {
                reason: "it has no W (width) or no H (height)".into(),
            });
        };
        let (width, height) = check_size(w, h)?;
        Ok(Y4mReader {
            input,
            width,
            height,
            fps,
            chroma,
            frame: 0,
            planes: Vec::new(),
        })
    }

    /// Frame width, pixels.
    #[must_use]
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Frame height, pixels.
    #[must_use]
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Frame rate as numerator and denominator.
    #[must_use]
    pub fn fps(&self) -> (u32, u32) {
        self.fps
    }

    /// The sample layout.
    #[must_use]
    pub fn chroma(&self) -> Chroma {
        self.chroma
    }

    /// Bytes of one frame's planes.
    fn frame_bytes(&self) -> usize {
        let (w, h) = (self.width as usize, self.height as usize);
        match self.chroma {
            Chroma::C420 => w * h + 2 * w.div_ceil(2) * h.div_ceil(2),
            Chroma::C444 => 3 * w * h,
            Chroma::Mono => w * h,
        }
    }

    /// The next frame as RGB, `None` at the end of the stream.
    ///
    /// # Errors
    /// [`Y4mError::MissingFrameMarker`], [`Y4mError::Truncated`], [`Y4mError::Io`].
    pub fn next_frame(&mut self) -> Result<Option<RgbFrame>, Y4mError> {
        let frame = self.frame;
        let marker = match read_line(&mut self.input, "a y4m frame header") {
            Ok(None) => return Ok(None),
            Ok(Some(line)) => line,
            // A frame header cut short or far too long: not a frame.
            Err(Y4mError::BadHeader { .. }) => return Err(Y4mError::MissingFrameMarker { frame }),
            Err(e) => return Err(e),
        };
        if !(marker == b"FRAME" || marker.starts_with(b"FRAME ")) {
            return Err(Y4mError::MissingFrameMarker { frame });
        }
        let expected = self.frame_bytes();
        self.planes.clear();
        // Grows with the bytes that arrive, never to more than the header's frame size.
        let got = self
            .input
            .by_ref()
            .take(expected as u64)
            .read_to_end(&mut self.planes)
            .map_err(|e| Y4mError::io("a y4m frame", e))?;
        if got < expected {
            return Err(Y4mError::Truncated {
                frame,
                got,
                expected,
            });
        }
        self.frame += 1;
        Ok(Some(RgbFrame {
            width: self.width,
            height: self.height,
            rgb: planes_to_rgb(&self.planes, self.width, self.height, self.chroma),
        }))
    }
}

/// Planar Y, Cb, Cr (or Y alone) to packed RGB8, BT.601 full range (by the core, optimised
/// in every build).
fn planes_to_rgb(planes: &[u8], width: u32, height: u32, chroma: Chroma) -> Vec<u8> {
    let layout = match chroma {
        Chroma::C420 => ChromaPlanes::Half,
        Chroma::C444 => ChromaPlanes::Full,
        Chroma::Mono => ChromaPlanes::None,
    };
    let mut out = Vec::new();
    planes_to_rgb_into(
        planes,
        width as usize,
        height as usize,
        layout,
        YuvRange::Full,
        &mut out,
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn write(frames: &[Vec<u8>], w: u32, h: u32) -> Vec<u8> {
        let mut wr = Y4mWriter::new(Vec::new(), w, h, 30).unwrap();
        for f in frames {
            wr.write_frame(f).unwrap();
        }
        wr.finish().unwrap()
    }

    fn read_all(bytes: &[u8]) -> Result<Vec<RgbFrame>, Y4mError> {
        let mut r = Y4mReader::from_reader(bytes)?;
        let mut out = Vec::new();
        while let Some(f) = r.next_frame()? {
            out.push(f);
        }
        Ok(out)
    }

    /// A smooth image: each channel a plane of gentle slope.
    fn smooth(w: u32, h: u32, p: [f32; 9]) -> Vec<u8> {
        let mut rgb = Vec::new();
        for y in 0..h {
            for x in 0..w {
                for k in 0..3 {
                    let v = p[3 * k] + p[3 * k + 1] * x as f32 + p[3 * k + 2] * y as f32;
                    rgb.push(v.clamp(0.0, 255.0) as u8);
                }
            }
        }
        rgb
    }

    proptest! {
        #[test]
        fn smooth_frames_round_trip_within_two(
            w in 1u32..40, h in 1u32..40,
            base in proptest::array::uniform3(0.0f32..255.0),
            slopes in proptest::array::uniform6(-0.3f32..0.3),
        ) {
            let p = [base[0], slopes[0], slopes[1], base[1], slopes[2], slopes[3],
                base[2], slopes[4], slopes[5]];
            let rgb = smooth(w, h, p);
            let back = read_all(&write(&[rgb.clone(), rgb.clone()], w, h)).unwrap();
            prop_assert_eq!(back.len(), 2);
            for f in &back {
                prop_assert_eq!((f.width, f.height), (w, h));
                for (a, b) in rgb.iter().zip(&f.rgb) {
                    prop_assert!((i16::from(*a) - i16::from(*b)).abs() <= 2, "{} vs {}", a, b);
                }
            }
        }
    }

    #[test]
    fn the_header_is_the_one_players_expect() {
        let bytes = write(&[vec![0; 5 * 3 * 3]], 5, 3);
        let header = b"YUV4MPEG2 W5 H3 F30:1 Ip A1:1 C420jpeg\nFRAME\n";
        assert_eq!(&bytes[..header.len()], header);
        // Odd sizes: chroma planes of 3 × 2.
        assert_eq!(bytes.len(), header.len() + 15 + 2 * 6);
    }

    #[test]
    fn other_layouts_are_read() {
        let mut mono = b"YUV4MPEG2 W2 H1 F25:1 Cmono\nFRAME\n".to_vec();
        mono.extend([0, 255]);
        let f = read_all(&mono).unwrap();
        assert_eq!(f[0].rgb, [0, 0, 0, 255, 255, 255]);
        let mut c444 = b"YUV4MPEG2 W1 H1 C444 XYSCSS=444\nFRAME Ixyz\n".to_vec();
        c444.extend([128, 128, 255]);
        let f = read_all(&c444).unwrap();
        assert_eq!(f[0].rgb[0], 255, "Cr up is red: {:?}", f[0].rgb);
        for siting in ["420paldv", "420mpeg2", "420"] {
            let mut s = format!("YUV4MPEG2 W2 H2 C{siting}\nFRAME\n").into_bytes();
            s.extend([90; 6]);
            assert_eq!(read_all(&s).unwrap().len(), 1);
        }
    }

    #[test]
    fn bad_streams_say_what_is_wrong() {
        let err = |b: &[u8]| read_all(b).unwrap_err();
        assert!(matches!(err(b"RIFF....WAVE"), Y4mError::NotY4m));
        assert!(matches!(err(b""), Y4mError::NotY4m));
        assert!(matches!(
            err(b"YUV4MPEG2 W4 H4 C420p10\n"),
            Y4mError::UnsupportedColour(c) if c == "420p10"
        ));
        assert!(matches!(
            err(b"YUV4MPEG2 W0 H4\n"),
            Y4mError::BadSize { .. }
        ));
        assert!(matches!(
            err(b"YUV4MPEG2 W8193 H4\n"),
            Y4mError::BadSize { .. }
        ));
        assert!(matches!(
            err(b"YUV4MPEG2 W4 H4 It\n"),
            Y4mError::Interlaced('t')
        ));
        assert!(matches!(err(b"YUV4MPEG2 W4\n"), Y4mError::BadHeader { .. }));
        assert!(matches!(
            err(b"YUV4MPEG2 Wx H4\n"),
            Y4mError::BadHeader { .. }
        ));
        assert!(matches!(
            err(b"YUV4MPEG2 W2 H2\nFRAMX\n"),
            Y4mError::MissingFrameMarker { frame: 0 }
        ));
        assert!(matches!(
            err(b"YUV4MPEG2 W2 H2\nFRAME\n\x01\x02"),
            Y4mError::Truncated {
                frame: 0,
                got: 2,
                expected: 6
            }
        ));
        let huge = b"YUV4MPEG2 W8192 H8192 C444\nFRAME\nabc";
        assert!(matches!(err(huge), Y4mError::Truncated { got: 3, .. }));
        let msg = err(b"YUV4MPEG2 W4 H4 Ib\n").to_string();
        assert!(msg.contains("deinterlace"), "{msg}");
        let mut w = Y4mWriter::new(Vec::new(), 2, 2, 30).unwrap();
        assert!(matches!(
            w.write_frame(&[0; 5]),
            Err(Y4mError::FrameLength { .. })
        ));
        assert!(Y4mWriter::new(Vec::new(), 0, 2, 30).is_err());
    }
}
