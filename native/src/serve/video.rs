//! `hrc-station video`: renders a pose sequence with `hrc_core::synth` into a YUV4MPEG2
//! (y4m, 4:2:0) file, the format Chromium's fake camera plays
//! (`--use-file-for-fake-video-capture`). One scene is sampled for the first pose; each later
//! pose is the same room and operator re-posed ([`SceneSpec::with_pose`]). Between two poses
//! the hand leaves the frame for a gap, so the two-pose protocol sees the reading change.
//!
//! Colour: BT.601 limited ("studio") range, the matrix browsers assume for untagged I420
//! camera frames; chroma is the mean of each 2 × 2 block (centred siting, hence `C420jpeg`).

use crate::video::y4m::{rgb_to_420, YuvRange};
use anyhow::{bail, Context, Result};
use hrc_core::image::ycbcr::{planes_to_rgb_into, ChromaPlanes};
use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::pose::Pose;
use hrc_core::recognizer::Recognizer;
use hrc_core::synth::{render, SceneSpec};
use std::io::Write;

/// A pose label as given on the command line: "RA" … "RE", "1" … "9" or "M1" … "M9".
pub fn parse_pose(label: &str) -> Result<Pose> {
    let l = label.trim();
    let l = l.strip_prefix('M').unwrap_or(l);
    Pose::from_label(l)
        .with_context(|| format!("unknown pose {label:?}: use RA … RE, 1 … 9 or M1 … M9"))
}

/// The y4m stream header for `width` × `height` at `fps`.
#[must_use]
pub fn y4m_header(width: u32, height: u32, fps: u32) -> String {
    format!("YUV4MPEG2 W{width} H{height} F{fps}:1 Ip A1:1 C420jpeg\n")
}

/// Converts packed RGB8 (`width` × `height`, both even) to planar I420: Y plane, then U (Cb)
/// and V (Cr) planes of (width/2) × (height/2). BT.601 limited range.
pub fn rgb_to_i420(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>> {
    let (w, h) = (width as usize, height as usize);
    if w % 2 != 0 || h % 2 != 0 || w == 0 || h == 0 {
        bail!("4:2:0 needs an even, non-zero width and height; got {width} × {height}");
    }
    let mut out = Vec::new();
    rgb_to_420(rgb, width, height, YuvRange::Limited, &mut out)?;
    Ok(out)
}

/// The inverse of [`rgb_to_i420`] (what a browser shows of the frame), packed RGB8; all
/// black when `yuv` is shorter than an I420 frame of `width × height` (both even).
#[must_use]
pub fn i420_to_rgb(yuv: &[u8], width: u32, height: u32) -> Vec<u8> {
    let (w, h) = (width as usize, height as usize);
    let mut out = vec![0u8; w * h * 3];
    if yuv.len() < w * h + 2 * (w / 2) * (h / 2) {
        return out;
    }
    planes_to_rgb_into(yuv, w, h, ChromaPlanes::Half, YuvRange::Limited, &mut out);
    out
}

/// One stretch of the video: a pose (or no hand) for a number of frames.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// The pose shown; `None` = the hand is out of the frame.
    pub pose: Option<Pose>,
    /// How many frames.
    pub frames: u32,
    /// The scene drawn.
    pub spec: SceneSpec,
}

/// The segments of a sequence: a gap before each pose and after the last. `d` is the
/// difficulty the first scene is sampled at.
#[allow(clippy::too_many_arguments)] // mirrors the command line
pub fn plan(
    poses: &[Pose],
    width: u32,
    height: u32,
    fps: u32,
    seconds_per_pose: f32,
    gap_seconds: f32,
    seed: u64,
    d: hrc_core::synth::Difficulty,
) -> Vec<Segment> {
    let frames = |s: f32| (s * fps as f32).round().max(0.0) as u32;
    let mut out = Vec::new();
    let Some(first) = poses.first() else {
        return out;
    };
    let base = SceneSpec::sample(seed, Some(*first), width, height, d);
    // A zero-length hand draws nothing: the room without the operator's hand.
    let mut empty = base.clone();
    empty.hand_len_px = 0.0;
    for (k, &p) in poses.iter().enumerate() {
        if gap_seconds > 0.0 {
            out.push(Segment {
                pose: None,
                frames: frames(gap_seconds).max(1),
                spec: empty.clone(),
            });
        }
        let spec = if k == 0 {
            base.clone()
        } else {
            base.with_pose(Some(p), seed.wrapping_add(7919 * k as u64))
        };
        out.push(Segment {
            pose: Some(p),
            frames: frames(seconds_per_pose).max(1),
            spec,
        });
    }
    if gap_seconds > 0.0 {
        out.push(Segment {
            pose: None,
            frames: frames(gap_seconds).max(1),
            spec: empty,
        });
    }
    out
}

/// Renders `segments` as a y4m stream into `w`. With `check`, each pose segment's frame is
/// recognised after the 4:2:0 round trip and the readings are returned (pose shown, pose read).
pub fn write_y4m<W: Write>(
    w: &mut W,
    segments: &[Segment],
    width: u32,
    height: u32,
    fps: u32,
    check: bool,
) -> Result<Vec<(Pose, Option<Pose>)>> {
    if fps == 0 {
        bail!("fps must be at least 1");
    }
    w.write_all(y4m_header(width, height, fps).as_bytes())?;
    let mut rgb = Vec::new();
    let mut recognizer = Recognizer::default();
    let mut readings = Vec::new();
    for seg in segments {
        render(&seg.spec, &mut rgb);
        let (ew, eh) = seg.spec.effective_size();
        if (ew, eh) != (width, height) {
            bail!("frame size {width} × {height} is over the renderer's limit ({ew} × {eh})");
        }
        // Same spec, same bytes: one render per segment.
        let yuv = rgb_to_i420(&rgb, width, height)?;
        if let (true, Some(p)) = (check, seg.pose) {
            let back = i420_to_rgb(&yuv, width, height);
            let view = ImageView::packed(&back, width, height, PixelFormat::Rgb8)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            readings.push((p, recognizer.process(&view).pose));
        }
        for _ in 0..seg.frames {
            w.write_all(b"FRAME\n")?;
            w.write_all(&yuv)?;
        }
    }
    w.flush()?;
    Ok(readings)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hrc_core::synth::{render_with_mask, Difficulty};

    #[test]
    fn grey_round_trips_and_planes_have_420_sizes() {
        let rgb = vec![128u8; 4 * 2 * 3];
        let yuv = rgb_to_i420(&rgb, 4, 2).unwrap();
        assert_eq!(yuv.len(), 8 + 2 + 2);
        assert_eq!(&yuv[8..], &[128, 128, 128, 128]);
        let back = i420_to_rgb(&yuv, 4, 2);
        assert!(back.iter().all(|&v| v.abs_diff(128) <= 1), "{back:?}");
        assert!(rgb_to_i420(&rgb, 3, 2).is_err());
        assert!(rgb_to_i420(&rgb[1..], 4, 2).is_err());
    }

    #[test]
    fn limited_range_extremes() {
        let yuv = rgb_to_i420(&[0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0], 2, 2).unwrap();
        assert_eq!(yuv, [16, 16, 16, 16, 128, 128]);
        let yuv = rgb_to_i420(&[255; 12], 2, 2).unwrap();
        assert_eq!(yuv, [235, 235, 235, 235, 128, 128]);
    }

    #[test]
    fn plan_has_gaps_without_a_hand() {
        let segs = plan(
            &[Pose::RB, Pose::M3],
            160,
            120,
            10,
            2.0,
            0.5,
            3,
            Difficulty::Clean,
        );
        let shown: Vec<_> = segs.iter().map(|s| s.pose).collect();
        assert_eq!(shown, [None, Some(Pose::RB), None, Some(Pose::M3), None]);
        assert_eq!(segs[1].frames, 20);
        assert_eq!(segs[0].frames, 5);
        let mut rgb = Vec::new();
        let mut mask = Vec::new();
        render_with_mask(&segs[0].spec, &mut rgb, &mut mask);
        assert!(mask.iter().all(|&m| m == 0), "the gap frame shows a hand");
        render_with_mask(&segs[3].spec, &mut rgb, &mut mask);
        assert!(mask.iter().filter(|&&m| m > 128).count() > 200);
        assert_eq!(segs[3].spec.pose, Some(Pose::M3));
    }

    #[test]
    fn y4m_stream_layout() {
        let segs = plan(&[Pose::RA], 64, 48, 5, 1.0, 0.2, 1, Difficulty::Clean);
        let mut buf = Vec::new();
        write_y4m(&mut buf, &segs, 64, 48, 5, false).unwrap();
        let header = y4m_header(64, 48, 5);
        assert!(buf.starts_with(header.as_bytes()));
        let frames: u32 = segs.iter().map(|s| s.frames).sum();
        assert_eq!(frames, 1 + 5 + 1);
        let per = 6 + 64 * 48 * 3 / 2;
        assert_eq!(buf.len(), header.len() + frames as usize * per);
        assert_eq!(&buf[header.len()..header.len() + 6], b"FRAME\n");
    }

    #[test]
    fn labels_parse() {
        assert_eq!(parse_pose("M3").unwrap(), Pose::M3);
        assert_eq!(parse_pose("3").unwrap(), Pose::M3);
        assert_eq!(parse_pose(" RE ").unwrap(), Pose::RE);
        assert!(parse_pose("RF").is_err());
    }
}
