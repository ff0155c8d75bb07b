//! The reference frame of the empty scene, taken: a settle delay (auto-exposure, the arm
//! coming to rest), then a few frames averaged per pixel (less sensor noise than one frame),
//! refused if the scene moved between them. [`capture_reference`] reads through the
//! station's [`FrameSource`] and [`Clock`], so the camera and wall clock of
//! `hrc-station background` and the simulated room of `sim --background` run the same
//! routine; [`capture_at_present`] runs it at the arm's present pose
//! ([`super::arm::at_present`]). With the reference, skin-coloured doors, wood and walls that
//! look as they did can no longer merge with the operator's hand.

use crate::bus::serial::Port;
use crate::error::{BackgroundError, EMPTY_SCENE_INSTRUCTION};
use crate::setup::arm::{at_present, ArmMover};
use crate::setup::reference_file::save_reference;
use crate::station::{Clock, FrameSource, StationError};
use hrc_core::image::{ImageView, PixelFormat};
use std::io::Write;
use std::path::Path;

/// Where `background` writes when neither `--out` nor the config names a file: beside the
/// config, where `[camera] background = "background.png"` finds it.
pub const DEFAULT_REFERENCE_FILE: &str = "background.png";

/// Frames averaged: sensor noise falls by √8 ≈ 2.8, and at 20–30 fps they take under half
/// a second, short enough for the scene to stay still.
pub const DEFAULT_REFERENCE_FRAMES: u32 = 8;

/// Wait before the first frame, ms: the camera's auto-exposure and white balance settle and
/// whoever started the command steps out of view.
pub const DEFAULT_SETTLE_MS: u64 = 3000;

/// Give up when the frames have not come within this long after the settle delay, ms.
pub const DEFAULT_TIMEOUT_MS: u64 = 10_000;

/// Side of the square blocks the stillness check compares, pixels: averaging 16 pixels
/// takes the sensor noise (σ up to ≈ 10 levels on a dim webcam) well below the threshold,
/// while a person or hand moving through changes whole blocks.
pub const STILL_BLOCK: u32 = 4;

/// The largest share of blocks, %, in which one frame may differ from the average (by the
/// recogniser's own "changed" threshold) before the scene counts as having moved.
pub const DEFAULT_MAX_MOVING_PERCENT: f32 = 1.0;

/// What counts as a change in a block's mean in the stillness check, |ΔR| + |ΔG| + |ΔB|.
/// Its own figure, not the recogniser's `background.min_difference` (10 on each pixel's 3×3
/// average, where the mask's majority filter and the skin test follow): a person or hand
/// moving through changes a block's mean by far more than 20, while at 10 the noisiest
/// synthetic rooms (sensor noise σ ≈ 10) failed the check with nothing moving.
pub const STILL_MIN_DIFFERENCE: u16 = 20;

/// A reference frame of the empty scene: packed RGB8.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reference {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 3` bytes, row-major.
    pub rgb: Vec<u8>,
}

impl Reference {
    /// The frame as the recogniser's view.
    ///
    /// # Errors
    /// A buffer that does not hold `width × height` RGB pixels (never for one made here).
    pub fn view(&self) -> Result<ImageView<'_>, hrc_core::image::ViewError> {
        ImageView::packed(&self.rgb, self.width, self.height, PixelFormat::Rgb8)
    }
}

/// How [`capture_reference`] takes the frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaptureOptions {
    /// Frames averaged.
    pub frames: u32,
    /// Wait before the first, ms.
    pub settle_ms: u64,
    /// Give up when the frames have not come within this long after the settle, ms.
    pub timeout_ms: u64,
    /// The largest share of blocks, %, in which a frame may differ from the average (by
    /// [`STILL_MIN_DIFFERENCE`]).
    pub max_moving_percent: f32,
}

impl Default for CaptureOptions {
    fn default() -> Self {
        CaptureOptions {
            frames: DEFAULT_REFERENCE_FRAMES,
            settle_ms: DEFAULT_SETTLE_MS,
            timeout_ms: DEFAULT_TIMEOUT_MS,
            max_moving_percent: DEFAULT_MAX_MOVING_PERCENT,
        }
    }
}

/// A reference taken.
#[derive(Debug, Clone, PartialEq)]
pub struct Capture {
    /// The average of the frames.
    pub reference: Reference,
    /// Frames averaged.
    pub frames: u32,
    /// The largest share of blocks, %, in which one frame differed from the average.
    pub moving_percent: f32,
    /// From the start (settle delay included) to the last frame, ms.
    pub took_ms: u64,
}

/// Per-pixel mean of `frames` (all of one size), rounded to the nearest level.
fn average(frames: &[Vec<u8>]) -> Vec<u8> {
    let n = frames.len().max(1) as u32;
    let len = frames.first().map_or(0, Vec::len);
    let mut sum = vec![0u32; len];
    for f in frames {
        for (s, &v) in sum.iter_mut().zip(f) {
            *s += u32::from(v);
        }
    }
    // n ≤ u32::MAX frames of ≤ 255: the quotient fits a byte.
    sum.iter()
        .map(|&s| u8::try_from((s + n / 2) / n).unwrap_or(u8::MAX))
        .collect()
}

/// Per-channel sums of each `STILL_BLOCK`² block of a `w × h` RGB frame (blocks cut by the
/// right or bottom edge are left out).
fn block_sums(rgb: &[u8], w: u32, h: u32) -> Vec<[u32; 3]> {
    let (w, b) = (w as usize, STILL_BLOCK as usize);
    let (bw, bh) = (w / b, h as usize / b);
    let mut out = vec![[0u32; 3]; bw * bh];
    for (y, row) in rgb.chunks_exact(w * 3).enumerate().take(bh * b) {
        let line = (y / b) * bw;
        for (x, px) in row.chunks_exact(3).enumerate().take(bw * b) {
            if let Some(cell) = out.get_mut(line + x / b) {
                for (c, &v) in cell.iter_mut().zip(px) {
                    *c += u32::from(v);
                }
            }
        }
    }
    out
}

/// Share of blocks, %, in which each of `frames` differs from `mean` by at least
/// [`STILL_MIN_DIFFERENCE`] (|ΔR| + |ΔG| + |ΔB| of the block means).
fn moving_percent(frames: &[Vec<u8>], mean: &[[u32; 3]], (w, h): (u32, u32)) -> Vec<f32> {
    let px = STILL_BLOCK * STILL_BLOCK;
    let min = u32::from(STILL_MIN_DIFFERENCE) * px;
    frames
        .iter()
        .map(|f| {
            let blocks = block_sums(f, w, h);
            let changed = blocks
                .iter()
                .zip(mean)
                .filter(|(a, b)| (0..3).map(|c| a[c].abs_diff(b[c])).sum::<u32>() >= min)
                .count();
            100.0 * changed as f32 / blocks.len().max(1) as f32
        })
        .collect()
}

/// Waits `opts.settle_ms` (draining the source), reads `opts.frames` frames, checks that
/// none differs from their average in more than `opts.max_moving_percent` % of the picture,
/// and returns the average.
///
/// # Errors
/// [`BackgroundError::NoFrames`], [`BackgroundError::SizeChanged`],
/// [`BackgroundError::Moving`], or the source's failure.
pub fn capture_reference<F: FrameSource, C: Clock>(
    source: &mut F,
    clock: &mut C,
    opts: &CaptureOptions,
) -> Result<Capture, StationError> {
    let start = clock.now();
    let settled = start.plus(opts.settle_ms);
    // At least 1 ms per step, so simulated time moves on for a source with no interval.
    let step = source.frame_interval_ms().max(1);
    while clock.now() < settled {
        let now = clock.now();
        source.next_frame(now, false)?;
        clock.sleep_until(now.plus(step).min(settled));
    }
    let need = opts.frames.max(1);
    let deadline = clock.now().plus(opts.timeout_ms);
    let mut frames: Vec<Vec<u8>> = Vec::new();
    let mut size = None;
    while frames.len() < need as usize {
        let now = clock.now();
        if now >= deadline {
            return Err(BackgroundError::NoFrames {
                needed: need,
                got: frames.len() as u32,
                timeout_ms: opts.timeout_ms,
            }
            .into());
        }
        if let Some(f) = source.next_frame(now, true)? {
            let whole = (f.width as usize) * (f.height as usize) * 3 == f.data.len();
            if whole && f.width > 0 && f.height > 0 {
                let first = *size.get_or_insert((f.width, f.height));
                if first != (f.width, f.height) {
                    return Err(BackgroundError::SizeChanged {
                        first,
                        now: (f.width, f.height),
                    }
                    .into());
                }
                frames.push(f.data.to_vec());
            }
        }
        clock.sleep_until(now.plus(step));
    }
    let (width, height) = size.unwrap_or((0, 0));
    let rgb = average(&frames);
    let mean = block_sums(&rgb, width, height);
    let moving = moving_percent(&frames, &mean, (width, height));
    let (worst, percent) = moving
        .iter()
        .copied()
        .enumerate()
        .fold(
            (0, 0.0f32),
            |best, (i, p)| if p > best.1 { (i, p) } else { best },
        );
    if percent > opts.max_moving_percent {
        return Err(BackgroundError::Moving {
            frame: worst as u32 + 1,
            frames: need,
            changed_percent: percent,
            max_percent: opts.max_moving_percent,
        }
        .into());
    }
    Ok(Capture {
        reference: Reference { width, height, rgb },
        frames: need,
        moving_percent: percent,
        took_ms: clock.now().since(start),
    })
}

/// Prints a capture taken.
pub fn report_capture(out: &mut dyn Write, cap: &Capture) {
    let _ = writeln!(
        out,
        "reference of the empty scene: {}×{}, the average of {} frames ({:.1} s with the \
         settle delay; at most {:.2} % of the picture differed between them)",
        cap.reference.width,
        cap.reference.height,
        cap.frames,
        cap.took_ms as f64 / 1000.0,
        cap.moving_percent
    );
}

/// Prints the capture and writes it to `file`.
pub(crate) fn keep_capture(
    out: &mut dyn Write,
    cap: &Capture,
    file: &Path,
) -> Result<(), BackgroundError> {
    report_capture(out, cap);
    save_reference(file, &cap.reference)?;
    let _ = writeln!(out, "written to {}", file.display());
    Ok(())
}

/// `background --move-arm` on any bus, frame source and clock (the U2D2, camera and wall
/// clock, or the simulated ones): [`at_present`] with the reference taken there
/// ([`capture_reference`]) and written to `file`. A capture refused (the scene moved, no
/// frames) sends the arm home all the same; an arm that did not arrive or stopped writes
/// nothing.
///
/// # Errors
/// [`BackgroundError::Arm`] and [`BackgroundError::Interrupted`] (the arm stopped where it
/// was), what [`capture_reference`] refuses, or the file.
pub fn capture_at_present<F: FrameSource, P: Port, C: Clock>(
    mover: &mut ArmMover<'_, P>,
    source: &mut F,
    clock: &mut C,
    opts: &CaptureOptions,
    file: &Path,
    out: &mut dyn Write,
) -> Result<Capture, StationError> {
    at_present(
        mover,
        clock,
        "reference",
        out,
        |mover, clock, out| {
            let _ = writeln!(
                out,
                "Taking {} frames in {:.1} s: {EMPTY_SCENE_INSTRUCTION}",
                opts.frames,
                opts.settle_ms as f64 / 1000.0
            );
            capture_reference(&mut mover.watch(source, out), clock, opts)
        },
        |cap, out| Ok(keep_capture(out, cap, file)?),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::setup::reference_file::load_reference;
    use crate::station::{FrameRef, SimClock};
    use hrc_core::pose::Pose;
    use hrc_core::synth::{render, render_background, Difficulty, SceneSpec};
    use hrc_core::time::Millis;
    use std::path::PathBuf;

    /// A camera at 20 fps whose frame `i` is `frames(i)`.
    struct Frames<G: FnMut(u64) -> Option<(Vec<u8>, u32, u32)>> {
        make: G,
        frame: u64,
        /// Frames asked for with `want == true`.
        wanted: Vec<Millis>,
        buf: Vec<u8>,
        size: (u32, u32),
    }

    fn frames<G: FnMut(u64) -> Option<(Vec<u8>, u32, u32)>>(make: G) -> Frames<G> {
        Frames {
            make,
            frame: 0,
            wanted: Vec::new(),
            buf: Vec::new(),
            size: (0, 0),
        }
    }

    impl<G: FnMut(u64) -> Option<(Vec<u8>, u32, u32)>> FrameSource for Frames<G> {
        fn next_frame(
            &mut self,
            now: Millis,
            want: bool,
        ) -> Result<Option<FrameRef<'_>>, StationError> {
            let i = self.frame;
            self.frame += 1;
            if !want {
                return Ok(None);
            }
            self.wanted.push(now);
            let Some((data, w, h)) = (self.make)(i) else {
                return Ok(None);
            };
            self.buf = data;
            self.size = (w, h);
            Ok(Some(FrameRef {
                data: &self.buf,
                width: w,
                height: h,
            }))
        }

        fn frame_interval_ms(&self) -> u64 {
            50
        }
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("hrc-bg-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn capture<F: FrameSource>(source: &mut F) -> Result<Capture, StationError> {
        capture_reference(
            source,
            &mut SimClock::new(Millis(0)),
            &CaptureOptions::default(),
        )
    }

    #[test]
    fn capture_averages_the_frames_after_the_settle_delay_and_the_png_loads_back_identical() {
        let (w, h) = (37u32, 23u32);
        // Pixel p of frame i is p % 200 + i % 4: the rounded mean of 8 frames adds 1.5 → 2.
        let mut source = frames(|i| {
            let data = (0..w * h * 3)
                .map(|p| (p % 200 + (i % 4) as u32) as u8)
                .collect();
            Some((data, w, h))
        });
        let cap = capture(&mut source).unwrap();
        assert_eq!(cap.frames, DEFAULT_REFERENCE_FRAMES);
        assert_eq!(source.wanted.len(), DEFAULT_REFERENCE_FRAMES as usize);
        assert!(source.wanted.iter().all(|t| t.0 >= DEFAULT_SETTLE_MS));
        assert_eq!((cap.reference.width, cap.reference.height), (w, h));
        let expected: Vec<u8> = (0..w * h * 3).map(|p| (p % 200 + 2) as u8).collect();
        assert_eq!(cap.reference.rgb, expected);
        assert!(cap.moving_percent < 0.5, "{}", cap.moving_percent);
        let dir = temp_dir("roundtrip");
        let file = dir.join("empty.png");
        save_reference(&file, &cap.reference).unwrap();
        let bytes = std::fs::read(&file).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert_eq!(load_reference(&file).unwrap(), cap.reference);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn averaging_takes_the_noise_out_of_a_still_room() {
        // Rooms with the strongest sensor noise the renderer draws pass the stillness check,
        // and the average is nearer the noise-free room than one frame is.
        for seed in 0..6 {
            let room = SceneSpec::sample(900 + seed, Some(Pose::M5), 320, 240, Difficulty::Hard);
            let mut source = frames(|i| {
                let mut s = room.clone();
                s.seed = 50 + i;
                let mut buf = Vec::new();
                render_background(&s, &mut buf);
                Some((buf, 320, 240))
            });
            let cap = capture(&mut source).unwrap();
            let mut clean = room.clone();
            clean.noise_sigma = 0.0;
            let (mut truth, mut one) = (Vec::new(), Vec::new());
            render_background(&clean, &mut truth);
            render_background(&room, &mut one);
            let err = |a: &[u8]| -> f64 {
                a.iter()
                    .zip(&truth)
                    .map(|(&x, &y)| (f64::from(x) - f64::from(y)).abs())
                    .sum::<f64>()
                    / a.len() as f64
            };
            let (avg, single) = (err(&cap.reference.rgb), err(&one));
            assert!(
                avg < 0.6 * single,
                "seed {seed}: noise σ {}: average {avg:.2} from the clean room, one frame \
                 {single:.2}",
                room.noise_sigma
            );
        }
    }

    #[test]
    fn a_hand_or_person_passing_through_is_refused_with_what_to_do() {
        let room = SceneSpec::sample(77, Some(Pose::M5), 320, 240, Difficulty::Typical);
        // Frame 5 of 8 (after the settle delay's 60 skipped) has the operator's hand in it.
        let mut source = frames(|i| {
            let mut s = room.clone();
            s.seed = i;
            let mut buf = Vec::new();
            if i == 60 + 4 {
                render(&s, &mut buf);
            } else {
                render_background(&s, &mut buf);
            }
            Some((buf, 320, 240))
        });
        let e = capture(&mut source).unwrap_err();
        let StationError::Background(BackgroundError::Moving {
            frame,
            frames,
            changed_percent,
            ..
        }) = &e
        else {
            panic!("expected Moving, got {e:?}");
        };
        assert_eq!((*frame, *frames), (5, 8));
        assert!(*changed_percent > 2.0, "{changed_percent}");
        let msg = e.to_string();
        assert!(msg.contains("keep hands and people out"), "{msg}");
        assert!(msg.contains("try again"), "{msg}");
    }

    #[test]
    fn no_frames_or_frames_of_two_sizes_are_errors() {
        let mut source = frames(|_| None);
        let e = capture(&mut source).unwrap_err();
        assert!(
            matches!(
                e,
                StationError::Background(BackgroundError::NoFrames {
                    needed: 8,
                    got: 0,
                    timeout_ms: DEFAULT_TIMEOUT_MS
                })
            ),
            "{e:?}"
        );
        let mut source = frames(|i| {
            let w = if i % 2 == 0 { 8 } else { 12 };
            Some((vec![9; w as usize * 8 * 3], w, 8))
        });
        let e = capture(&mut source).unwrap_err();
        assert!(
            matches!(
                e,
                StationError::Background(BackgroundError::SizeChanged { .. })
            ),
            "{e:?}"
        );
    }
}
