//! The reference frame of the empty scene: `hrc-station background` takes it with the
//! camera where it will be when the operator answers (the arm at its present pose), keeping
//! hands and people out of view, and saves it as a PNG; `run` and `sim` load the file named
//! by `--background` or `[camera] background` in station.toml and give it to the recogniser
//! ([`Recognizer::set_background`]), so that skin-coloured doors, wood and walls that look
//! as they did in the reference can no longer merge with the operator's hand.
//!
//! [`capture_reference`] reads through the station's [`FrameSource`] and [`Clock`], so the
//! camera and wall clock of `background` and the simulated room of `sim --background` run
//! the same routine: a settle delay (auto-exposure, the arm coming to rest), then a few
//! frames averaged per pixel (less sensor noise than one frame), refused if the scene moved
//! between them. During a run [`StaleWatch`] says once when the reference no longer matches
//! the scene (the light changed or the camera moved).
//!
//! The camera sits above the gripper, so it sees the scene of the present pose only with the
//! arm there. `background --move-arm` takes it there itself ([`capture_at_present`]): on
//! the servo bus of station.toml, through the run's [`DriverArm`] and the planner's
//! [`Input::MoveTo`] ([`ArmMover`]), so every goal is the layout's checked joint solution,
//! planned and checked against the joint limits as in a run. The picture is taken once the
//! arm has arrived and is still, with the servos watched throughout; then the arm goes home
//! and its torque is turned off, as `run` leaves it. A servo alert, a lost bus, a move that
//! does not arrive or Ctrl-C stop the arm where it is, as the run loop does, with a
//! [`BackgroundError`] that says what to do, and nothing is written. Without `--move-arm`
//! the command does not touch the bus, and the integrator brings the arm to its present pose
//! first. A reference taken from a pose far off reads as stale (and the run says so); one a
//! little off is used, but marks the edges of the walls and furniture as changed, where they
//! can again merge with the hand.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::planner::{Fault, Input, Mode, Output, Planner, PlannerEvent, Target, NO_DEADLINE};
use hrc_core::recognizer::{BackgroundUse, Recognizer};
use hrc_core::servo::HardwareError;
use hrc_core::time::Millis;

use crate::config::StationConfig;
use crate::serial::Port;
use crate::station::{
    open_arm, open_camera, send_command, status_input, stop_on_ctrl_c, CameraSource, Clock,
    DriverArm, FrameRef, FrameSource, StationError, WallClock,
};

/// What the integrator is asked to do while the reference is taken.
pub const INSTRUCTION: &str = "keep hands and people out of the camera's view and nothing \
     moving in it, with the arm at its present pose and the light as it will be";

/// Where `background` writes when neither `--out` nor the config names a file: beside the
/// config, where `[camera] background = "background.png"` finds it.
pub const DEFAULT_FILE: &str = "background.png";

/// Frames averaged: sensor noise falls by √8 ≈ 2.8, and at 20–30 fps they take under half
/// a second, short enough for the scene to stay still.
pub const DEFAULT_FRAMES: u32 = 8;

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

/// Frames in a row that read as stale before [`StaleWatch`] warns, and how long they must
/// span, ms: a hand close to the lens can cover most of a frame for a moment.
pub const STALE_WARN_MS: u64 = 3000;

/// Frames in a row that must read as stale before [`StaleWatch`] warns.
pub const STALE_WARN_FRAMES: u32 = 10;

/// Largest reference side accepted, pixels (as `camera.width`/`height` in station.toml).
pub const MAX_SIDE: u32 = 4096;

/// What to do about a reference that cannot be used.
const FIX: &str = "take a new one with `hrc-station background` (arm at its present pose, \
     nothing in view), or remove `[camera] background` from station.toml (and --background) \
     to read frames without a reference";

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

/// Why a reference could not be taken, loaded, saved or used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BackgroundError {
    /// The frames did not come in time.
    #[error(
        "only {got} of {needed} frames came within {:.1} s of the settle delay: is the \
         camera streaming? Try again",
        *timeout_ms as f64 / 1000.0
    )]
    NoFrames {
        /// Frames wanted.
        needed: u32,
        /// Frames read.
        got: u32,
        /// The time allowed, ms.
        timeout_ms: u64,
    },
    /// The frames changed size during the capture.
    #[error(
        "the camera's frames changed size during the capture ({}×{} then {}×{}); try again",
        first.0, first.1, now.0, now.1
    )]
    SizeChanged {
        /// The first frame's size.
        first: (u32, u32),
        /// The size of a later one.
        now: (u32, u32),
    },
    /// Something moved in the picture while the frames were taken.
    #[error(
        "the scene moved while the reference was taken: frame {frame} of {frames} differs \
         from the average in {:.1} % of the picture (at most {:.1} % allowed); {INSTRUCTION}, \
         and try again",
        changed_percent,
        max_percent
    )]
    Moving {
        /// The frame (1-based) that differed most.
        frame: u32,
        /// Frames taken.
        frames: u32,
        /// Its share of changed blocks, %.
        changed_percent: f32,
        /// The share allowed, %.
        max_percent: f32,
    },
    /// The file could not be read.
    #[error("reference of the empty scene {}: {reason}; {FIX}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        reason: std::io::Error,
    },
    /// The file is not a PNG the station can read.
    #[error(
        "reference of the empty scene {} is not a readable PNG image ({message}); {FIX}",
        path.display()
    )]
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// The reference was taken at another frame size than the camera gives.
    #[error(
        "reference of the empty scene {} is {}×{}, the camera's frames are {}×{}; {FIX} \
         (at the camera size station.toml asks for)",
        path.display(), found.0, found.1, expected.0, expected.1
    )]
    WrongSize {
        /// The file.
        path: PathBuf,
        /// Its size.
        found: (u32, u32),
        /// The camera's frame size.
        expected: (u32, u32),
    },
    /// The file could not be written.
    #[error("writing the reference of the empty scene {}: {reason}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        reason: std::io::Error,
    },
    /// The image could not be encoded.
    #[error("encoding the reference of the empty scene {} as PNG: {message}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// `--move-arm`: the planner stopped the arm on its way to `target` or while it held
    /// there (Hold Position: it stays where it stopped, torque on).
    #[error("{}", arm_stopped(*target, fault))]
    Arm {
        /// Where it was going or holding.
        target: Target,
        /// Why the planner stopped it.
        fault: Fault,
    },
    /// `--move-arm`: Ctrl-C stopped the arm (Hold Position, as in a run).
    #[error("{}", interrupted(*target, "background"))]
    Interrupted {
        /// Where it was going or holding.
        target: Target,
    },
    /// `--move-arm`: the planner did not take the move (it was stopped or faulted before).
    #[error("the planner did not take the move to {} (it is {mode:?})", place(*target))]
    NotTaken {
        /// Where to.
        target: Target,
        /// The planner's state.
        mode: Mode,
    },
}

/// Why the planner stopped the arm on its way to `target` or while it held there, and what
/// to do: the message of `--move-arm`'s arm faults, whichever command moved it.
pub(crate) fn arm_stopped(target: Target, fault: &Fault) -> String {
    format!(
        "the arm stopped going to or holding at {}: {}; it holds where it stopped (torque \
         on). {}",
        place(target),
        fault_text(fault),
        fault_fix(fault)
    )
}

/// Ctrl-C stopped the arm of `hrc-station {command} --move-arm`.
pub(crate) fn interrupted(target: Target, command: &str) -> String {
    format!(
        "interrupted (Ctrl-C) with the arm going to or holding at {}: it holds where it \
         stopped (torque on); run `hrc-station {command} --move-arm` again",
        place(target)
    )
}

/// A target as the integrator knows it from station.toml.
fn place(target: Target) -> String {
    match target {
        Target::Present => "its present pose (layout.present)".to_owned(),
        Target::Home => "home (layout.home)".to_owned(),
        other => format!("{other:?}"),
    }
}

/// What stopped the arm.
fn fault_text(fault: &Fault) -> String {
    match fault {
        Fault::ServoAlert {
            hardware_error,
            alert,
        } => {
            let servos: Vec<String> = hardware_error
                .iter()
                .enumerate()
                .filter(|(_, e)| **e != 0)
                .map(|(i, e)| {
                    let name = if i < 4 {
                        format!("joint {}", i + 1)
                    } else {
                        "the gripper".to_owned()
                    };
                    format!("{name}: hardware error {}", HardwareError(*e))
                })
                .collect();
            if servos.is_empty() {
                format!("servo alert (alert bit {alert})")
            } else {
                format!("servo alert, {}", servos.join(", "))
            }
        }
        Fault::BusLost => "the servo bus stopped answering".to_owned(),
        Fault::StatusTimeout => "no servo status came in time".to_owned(),
        Fault::MotionTimeout { target } => format!(
            "it had not arrived at {} (still, within the arrive tolerance) by the end of \
             the planned move and its margin",
            place(*target)
        ),
        Fault::Plan { target, error } => {
            format!("the move to {} cannot be planned: {error}", place(*target))
        }
        Fault::EStop => "a command was refused or the e-stop pressed".to_owned(),
        other => format!("{other:?}"),
    }
}

/// What to do about it.
fn fault_fix(fault: &Fault) -> &'static str {
    match fault {
        Fault::ServoAlert { .. } => {
            "Find and remove the cause (something blocking the arm, a load too heavy, a hot \
             servo, the supply voltage), switch the 12 V supply off and on to clear the \
             alert, and run again"
        }
        Fault::BusLost | Fault::StatusTimeout => {
            "Check the U2D2's USB cable, the servo bus cable and the 12 V supply, and run \
             again"
        }
        Fault::MotionTimeout { .. } => {
            "Check that nothing blocks the arm and that the servos are not overloaded, and \
             run again"
        }
        Fault::Plan { .. } => "Check layout.present and layout.home in station.toml",
        _ => "See the message above, and run again",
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
            frames: DEFAULT_FRAMES,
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
pub fn save(path: &Path, reference: &Reference) -> Result<(), BackgroundError> {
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
pub fn load(path: &Path) -> Result<Reference, BackgroundError> {
    let bytes = std::fs::read(path).map_err(|reason| BackgroundError::Read {
        path: path.to_path_buf(),
        reason,
    })?;
    decode_png(path, &bytes)
}

/// A reference loaded for a run: the file it came from (`None`: taken in this run).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoadedReference {
    /// The file, if it came from one.
    pub path: Option<PathBuf>,
    /// The frame.
    pub reference: Reference,
}

/// Loads the reference `run` and `sim` use from `path` (the flag, else the config's
/// `[camera] background`), before any hardware is touched; `None` when no file is named.
///
/// # Errors
/// A named file that is missing or not a readable PNG ([`load`]).
pub fn load_for_run(path: Option<&Path>) -> Result<Option<LoadedReference>, BackgroundError> {
    path.map(|p| {
        load(p).map(|reference| LoadedReference {
            path: Some(p.to_path_buf()),
            reference,
        })
    })
    .transpose()
}

/// Gives the recogniser the reference (or, with `None`, reads frames without one) for
/// frames of `frame` size, and says which on `out`: the one path of `run` and `sim`.
///
/// # Errors
/// [`BackgroundError::WrongSize`] when the reference is of another size than the frames.
pub fn use_background(
    recognizer: &mut Recognizer,
    loaded: Option<&LoadedReference>,
    frame: (u32, u32),
    out: &mut dyn Write,
) -> Result<(), BackgroundError> {
    let Some(loaded) = loaded else {
        recognizer.clear_background();
        let _ = writeln!(
            out,
            "reference of the empty scene: none (`hrc-station background` takes one; it keeps \
             skin-coloured walls and wood apart from the hand)"
        );
        return Ok(());
    };
    let r = &loaded.reference;
    let name = loaded.path.as_ref().map_or_else(
        || "(taken in this run)".to_owned(),
        |p| p.display().to_string(),
    );
    if (r.width, r.height) != frame {
        return Err(BackgroundError::WrongSize {
            path: loaded.path.clone().unwrap_or_else(|| PathBuf::from(name)),
            found: (r.width, r.height),
            expected: frame,
        });
    }
    let view = r.view().map_err(|e| BackgroundError::Decode {
        path: PathBuf::from(&name),
        message: e.to_string(),
    })?;
    recognizer.set_background(&view);
    let _ = writeln!(
        out,
        "reference of the empty scene: {name} ({}×{}); only what changed since it can be skin",
        r.width, r.height
    );
    Ok(())
}

/// Watches each frame's [`BackgroundUse`] during a run and says, once, when the reference
/// has stopped matching the scene: frames read as [`BackgroundUse::Stale`] for
/// [`STALE_WARN_MS`] and [`STALE_WARN_FRAMES`] in a row. It warns again only after the
/// reference has matched for as long again (the reference retaken, the light back), so a
/// flickering light does not fill the screen.
#[derive(Debug, Clone, Default)]
pub struct StaleWatch {
    stale: Option<(Millis, u32)>,
    used: Option<Millis>,
    warned_stale: bool,
    warned_size: bool,
}

impl StaleWatch {
    /// A watch that has seen nothing.
    #[must_use]
    pub fn new() -> StaleWatch {
        StaleWatch::default()
    }

    /// One frame read at `now` with `use_`: the warning to print, if it is due.
    pub fn observe(&mut self, now: Millis, use_: BackgroundUse) -> Option<String> {
        match use_ {
            BackgroundUse::Stale => {
                self.used = None;
                let (since, n) = self.stale.get_or_insert((now, 0));
                *n += 1;
                if !self.warned_stale
                    && now.since(*since) >= STALE_WARN_MS
                    && *n >= STALE_WARN_FRAMES
                {
                    self.warned_stale = true;
                    return Some(format!(
                        "the reference of the empty scene no longer matches the scene (most of \
                         the picture has changed for {:.0} s: the light changed or the camera \
                         moved); frames are read without it. Run `hrc-station background` \
                         again",
                        now.since(*since) as f64 / 1000.0
                    ));
                }
            }
            BackgroundUse::Used => {
                self.stale = None;
                let since = *self.used.get_or_insert(now);
                if now.since(since) >= STALE_WARN_MS {
                    self.warned_stale = false;
                }
            }
            BackgroundUse::OtherSize if !self.warned_size => {
                self.warned_size = true;
                return Some(
                    "the camera's frames are no longer the size of the reference of the empty \
                     scene; frames are read without it. Run `hrc-station background` again"
                        .to_owned(),
                );
            }
            _ => {}
        }
        None
    }
}

/// Prints a capture taken.
pub fn report(out: &mut dyn Write, cap: &Capture) {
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

/// The arm moved for the picture: [`Input::MoveTo`] through the planner and the run's
/// [`DriverArm`] ([`send_command`], [`status_input`]), so every goal is the layout's checked
/// joint solution and every fault is handled as in the run loop: the planner holds the arm
/// where it is (torque on) and nothing more moves.
pub struct ArmMover<'a, P: Port> {
    planner: Planner,
    arm: DriverArm<P>,
    status_period_ms: u64,
    stop: Option<&'a AtomicBool>,
    /// The planner's next deadline.
    deadline: Millis,
    next_status: Millis,
    /// Where the arm is going or holding.
    target: Target,
    arrived: bool,
    fault: Option<Fault>,
    interrupted: bool,
}

impl<'a, P: Port> ArmMover<'a, P> {
    /// A planner for the config's layout and limits, driving `arm` (connected, torque as it
    /// was); `stop` is the Ctrl-C flag.
    ///
    /// # Errors
    /// [`StationError::Layout`] when the layout does not fit the joint limits (its present
    /// pose out of reach, …): refused before anything is sent to the arm.
    pub fn new(
        cfg: &StationConfig,
        arm: DriverArm<P>,
        stop: Option<&'a AtomicBool>,
    ) -> Result<ArmMover<'a, P>, StationError> {
        let planner = Planner::new(cfg.planner_config(), cfg.layout.clone())?;
        Ok(ArmMover {
            planner,
            arm,
            status_period_ms: cfg.timings.servo_poll_ms.max(1),
            stop,
            deadline: NO_DEADLINE,
            next_status: Millis(0),
            target: Target::Home,
            arrived: false,
            fault: None,
            interrupted: false,
        })
    }

    /// The arm (the simulation and tests look at its bus).
    pub fn arm_mut(&mut self) -> &mut DriverArm<P> {
        &mut self.arm
    }

    /// The planner.
    #[must_use]
    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// Whether a fault or Ctrl-C stopped the arm.
    #[must_use]
    pub fn halted(&self) -> bool {
        self.interrupted || self.fault.is_some()
    }

    /// Feeds one input and acts on every output, as the run loop does.
    fn feed(&mut self, input: Input, out: &mut dyn Write) {
        let now = input.now();
        self.planner.handle_input(input);
        loop {
            match self.planner.poll_output() {
                Output::Timeout(t) => {
                    self.deadline = t;
                    return;
                }
                Output::Command(cmd) => {
                    send_command(&mut self.planner, &mut self.arm, &cmd, now, out);
                }
                Output::Event(PlannerEvent::Arrived { target }) => {
                    self.arrived |= target == self.target;
                }
                Output::Event(PlannerEvent::Fault { fault, .. }) => {
                    let _ = writeln!(out, "FAULT: {fault:?}; the arm holds its position");
                    self.fault = Some(fault);
                }
                Output::Event(_) => {}
                other => {
                    let _ = writeln!(out, "(unhandled planner output {other:?})");
                }
            }
        }
    }

    /// What the run loop does between frames: Ctrl-C, the planner's deadline, the status
    /// poll; then whether the arm was stopped.
    fn service(&mut self, now: Millis, out: &mut dyn Write) -> Result<(), BackgroundError> {
        if !self.halted() {
            if self.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                self.interrupted = true;
                let _ = writeln!(out, "Ctrl-C: stopping the arm");
                self.feed(Input::Stop { now }, out);
            } else {
                if now >= self.deadline {
                    self.feed(Input::Timeout { now }, out);
                }
                if now >= self.next_status && !self.halted() {
                    self.next_status = now.plus(self.status_period_ms);
                    let input = status_input(&mut self.arm, now, out);
                    self.feed(input, out);
                }
            }
        }
        self.failure()
    }

    fn failure(&self) -> Result<(), BackgroundError> {
        let target = self.target;
        if self.interrupted {
            return Err(BackgroundError::Interrupted { target });
        }
        match &self.fault {
            Some(fault) => Err(BackgroundError::Arm {
                target,
                fault: fault.clone(),
            }),
            None => Ok(()),
        }
    }

    /// Moves the arm to `target` and returns once it has arrived and is still (no joint
    /// moving, each within the planner's arrive tolerance); it then holds there, watched by
    /// [`ArmMover::watch`], until the next move.
    ///
    /// # Errors
    /// [`BackgroundError::Arm`] (a servo alert, a lost bus, not arrived in time, …) or
    /// [`BackgroundError::Interrupted`], with the arm stopped where it was;
    /// [`BackgroundError::NotTaken`] after either.
    pub fn move_to<C: Clock>(
        &mut self,
        target: Target,
        clock: &mut C,
        out: &mut dyn Write,
    ) -> Result<(), BackgroundError> {
        self.failure()?;
        self.target = target;
        self.arrived = false;
        self.feed(
            Input::MoveTo {
                now: clock.now(),
                target,
            },
            out,
        );
        self.failure()?;
        let mode = self.planner.mode();
        if mode != Mode::Running && !self.arrived {
            return Err(BackgroundError::NotTaken { target, mode });
        }
        // Bounded: while it runs the planner always has a deadline (watchdog, motion timer).
        while !self.arrived {
            self.service(clock.now(), out)?;
            if !self.arrived {
                clock.sleep_until(self.deadline.min(self.next_status));
            }
        }
        Ok(())
    }

    /// `source` with the arm watched between frames (the status poll, the planner's
    /// deadlines, Ctrl-C): a fault ends the reading with its error.
    pub fn watch<'s, F: FrameSource>(
        &'s mut self,
        source: &'s mut F,
        out: &'s mut dyn Write,
    ) -> Watched<'s, 'a, F, P> {
        Watched {
            mover: self,
            source,
            out,
        }
    }

    /// Home, then parked as `run` leaves the arm: [`Input::Stop`] at home turns the torque
    /// off.
    ///
    /// # Errors
    /// As [`ArmMover::move_to`].
    pub fn park<C: Clock>(
        &mut self,
        clock: &mut C,
        out: &mut dyn Write,
    ) -> Result<(), BackgroundError> {
        self.move_to(Target::Home, clock, out)?;
        self.feed(Input::Stop { now: clock.now() }, out);
        Ok(())
    }
}

/// A frame source read while [`ArmMover`] watches the arm ([`ArmMover::watch`]).
pub struct Watched<'s, 'a, F, P: Port> {
    mover: &'s mut ArmMover<'a, P>,
    source: &'s mut F,
    out: &'s mut dyn Write,
}

impl<F: FrameSource, P: Port> FrameSource for Watched<'_, '_, F, P> {
    fn next_frame(
        &mut self,
        now: Millis,
        want: bool,
    ) -> Result<Option<FrameRef<'_>>, StationError> {
        self.mover.service(now, self.out)?;
        self.source.next_frame(now, want)
    }

    fn frame_interval_ms(&self) -> u64 {
        self.source.frame_interval_ms()
    }
}

/// Prints the capture and writes it to `file`.
fn keep(out: &mut dyn Write, cap: &Capture, file: &Path) -> Result<(), BackgroundError> {
    report(out, cap);
    save(file, &cap.reference)?;
    let _ = writeln!(out, "written to {}", file.display());
    Ok(())
}

/// The sequence `--move-arm` runs, for `background` and `calibrate` alike, on any bus and
/// clock: the arm to the layout's present pose; `work` once it is there and still (it reads
/// its frames through [`ArmMover::watch`], so a fault or Ctrl-C ends it); unless the arm was
/// stopped, home and its torque off as `run` leaves it; then `keep` (print and write) what
/// `work` took. `what` names it in the messages ("no {what} was taken"). `work` starts on
/// the line "arm: at its present pose and still. ", which it ends.
///
/// What `work` refuses (no frames, a time-out) sends the arm home all the same and keeps
/// nothing; an arm that did not arrive or stopped keeps nothing and stays where it stopped;
/// a fault on the way home keeps what was taken at the present pose, then gives the fault.
///
/// # Errors
/// [`BackgroundError::Arm`] and [`BackgroundError::Interrupted`] (the arm stopped where it
/// was), what `work` or `keep` gives.
pub fn at_present<'a, P: Port, C: Clock, T>(
    mover: &mut ArmMover<'a, P>,
    clock: &mut C,
    what: &str,
    out: &mut dyn Write,
    work: impl FnOnce(&mut ArmMover<'a, P>, &mut C, &mut dyn Write) -> Result<T, StationError>,
    keep: impl FnOnce(&T, &mut dyn Write) -> Result<(), StationError>,
) -> Result<T, StationError> {
    let _ = writeln!(out, "arm: moving to {} …", place(Target::Present));
    if let Err(e) = mover.move_to(Target::Present, clock, out) {
        let _ = writeln!(out, "no {what} was taken");
        return Err(e.into());
    }
    let _ = write!(out, "arm: at its present pose and still. ");
    let taken = work(mover, clock, out);
    if mover.halted() {
        let _ = writeln!(out, "no {what} was written");
        return taken;
    }
    let _ = writeln!(out, "arm: going home …");
    let parked = mover.park(clock, out);
    if parked.is_ok() {
        let _ = writeln!(out, "arm: home, torque off");
    }
    let taken = match taken {
        Ok(taken) => taken,
        Err(e) => {
            if let Err(p) = parked {
                let _ = writeln!(out, "{p}");
            }
            return Err(e);
        }
    };
    // Taken at the present pose, still: kept even when the way home fails.
    keep(&taken, out)?;
    parked?;
    Ok(taken)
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
                "Taking {} frames in {:.1} s: {INSTRUCTION}",
                opts.frames,
                opts.settle_ms as f64 / 1000.0
            );
            capture_reference(&mut mover.watch(source, out), clock, opts)
        },
        |cap, out| Ok(keep(out, cap, file)?),
    )
}

/// `hrc-station background`: take the reference of the empty scene.
#[derive(Debug, clap::Args)]
pub struct BackgroundArgs {
    /// V4L2 camera (default: camera.device of the config).
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Station configuration.
    #[arg(long, default_value = "station.toml")]
    config: PathBuf,
    /// Where to write the PNG (default: [camera] background of the config, else
    /// background.png beside the config).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Frames averaged.
    #[arg(long, default_value_t = DEFAULT_FRAMES)]
    frames: u32,
    /// Seconds to wait before the first frame (step out of view; auto-exposure settles).
    #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_SETTLE_MS as f64 / 1000.0)]
    settle: f64,
    /// The largest share of the picture, %, in which one frame may differ from the others.
    #[arg(long, value_name = "PERCENT", default_value_t = DEFAULT_MAX_MOVING_PERCENT)]
    max_moving: f32,
    /// Bring the arm to the layout's present pose first (on the servo bus of the config, as
    /// `run`), take the picture once it is there and still, then take it home and turn its
    /// torque off.
    #[arg(long)]
    move_arm: bool,
    /// Servo bus serial port for --move-arm (default: bus.path of the config; "auto" finds
    /// the U2D2).
    #[arg(long, requires = "move_arm")]
    bus: Option<PathBuf>,
}

/// Runs `hrc-station background`.
///
/// # Errors
/// Config and camera failures, a scene that moved, or a file that cannot be written.
pub fn cli(args: BackgroundArgs) -> anyhow::Result<ExitCode> {
    let config = StationConfig::load(&args.config)?;
    let file = args
        .out
        .clone()
        .or_else(|| config.camera.background.clone())
        .unwrap_or_else(|| args.config.with_file_name(DEFAULT_FILE));
    let mut stdout = std::io::stdout();
    // The bus before the camera, as `run`: nothing moves before both are open.
    let mover = if args.move_arm {
        let arm = open_arm(&config, args.bus.as_deref(), &mut stdout)?;
        let stop = stop_on_ctrl_c(&mut stdout);
        Some(ArmMover::new(&config, arm, Some(stop))?)
    } else {
        None
    };
    let camera = open_camera(&config, args.camera.as_deref(), &mut stdout)?;
    let settle = if args.settle.is_finite() && args.settle > 0.0 {
        (args.settle * 1000.0).min(600_000.0) as u64
    } else {
        0
    };
    let opts = CaptureOptions {
        frames: args.frames,
        settle_ms: settle,
        max_moving_percent: args.max_moving,
        ..CaptureOptions::default()
    };
    let mut source = CameraSource::new(camera);
    let mut clock = WallClock::new();
    if let Some(mut mover) = mover {
        println!("Reference of the empty scene: keep clear of the arm, it moves first.");
        capture_at_present(
            &mut mover,
            &mut source,
            &mut clock,
            &opts,
            &file,
            &mut stdout,
        )?;
    } else {
        println!(
            "Reference of the empty scene: {INSTRUCTION}. Taking {} frames in {:.1} s.",
            opts.frames,
            settle as f64 / 1000.0
        );
        let cap = capture_reference(&mut source, &mut clock, &opts)?;
        keep(&mut stdout, &cap, &file)?;
    }
    if config.camera.background.as_deref() != Some(file.as_path()) {
        // Absolute, as the config resolves a relative path from its own directory.
        let file = std::path::absolute(&file).unwrap_or(file);
        println!(
            "run and sim use it with --background {0}, or with\n  [camera]\n  \
             background = \"{0}\"\nin {1}",
            file.display(),
            args.config.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::station::{FrameRef, SimClock};
    use hrc_core::pose::Pose;
    use hrc_core::synth::{render, render_background, Difficulty, SceneSpec};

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
        assert_eq!(cap.frames, DEFAULT_FRAMES);
        assert_eq!(source.wanted.len(), DEFAULT_FRAMES as usize);
        assert!(source.wanted.iter().all(|t| t.0 >= DEFAULT_SETTLE_MS));
        assert_eq!((cap.reference.width, cap.reference.height), (w, h));
        let expected: Vec<u8> = (0..w * h * 3).map(|p| (p % 200 + 2) as u8).collect();
        assert_eq!(cap.reference.rgb, expected);
        assert!(cap.moving_percent < 0.5, "{}", cap.moving_percent);
        let dir = temp_dir("roundtrip");
        let file = dir.join("empty.png");
        save(&file, &cap.reference).unwrap();
        let bytes = std::fs::read(&file).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert_eq!(load(&file).unwrap(), cap.reference);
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

    fn checked(e: &BackgroundError) {
        let msg = e.to_string();
        assert!(msg.contains("hrc-station background"), "{msg}");
        assert!(msg.contains("[camera] background"), "{msg}");
    }

    #[test]
    fn a_missing_corrupt_or_wrong_size_file_says_what_to_do() {
        let dir = temp_dir("bad");
        let e = load(&dir.join("none.png")).unwrap_err();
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
            let e = load(&file).unwrap_err();
            assert!(matches!(e, BackgroundError::Decode { .. }), "{e:?}");
            assert!(e.to_string().contains("bad.png"), "{e}");
            checked(&e);
        }
        // A good file of another size than the camera's frames.
        save(&file, &reference).unwrap();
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

    #[test]
    fn the_stale_warning_comes_once_after_seconds_of_stale_frames() {
        let mut w = (StaleWatch::new(), 0u64);
        let mut warnings: Vec<(u64, String)> = Vec::new();
        // 20 fps for `ms`.
        fn feed(
            (w, t): &mut (StaleWatch, u64),
            ms: u64,
            use_: BackgroundUse,
            warnings: &mut Vec<(u64, String)>,
        ) {
            let end = *t + ms;
            while *t < end {
                if let Some(m) = w.observe(Millis(*t), use_) {
                    warnings.push((*t, m));
                }
                *t += 50;
            }
        }
        feed(&mut w, 5000, BackgroundUse::Used, &mut warnings);
        // A hand close to the lens for two seconds: no warning.
        feed(&mut w, 2000, BackgroundUse::Stale, &mut warnings);
        feed(&mut w, 500, BackgroundUse::Used, &mut warnings);
        assert!(warnings.is_empty());
        // The light changes for good: one warning, 3 s in.
        feed(&mut w, 60_000, BackgroundUse::Stale, &mut warnings);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert_eq!(warnings[0].0, 7500 + STALE_WARN_MS);
        assert!(warnings[0].1.contains("hrc-station background"));
        assert!(warnings[0].1.contains("light changed or the camera moved"));
        // Flickering back for a moment does not warn again; matching for a while does.
        feed(&mut w, 1000, BackgroundUse::Used, &mut warnings);
        feed(&mut w, 10_000, BackgroundUse::Stale, &mut warnings);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        feed(
            &mut w,
            STALE_WARN_MS + 100,
            BackgroundUse::Used,
            &mut warnings,
        );
        feed(&mut w, 10_000, BackgroundUse::Stale, &mut warnings);
        assert_eq!(warnings.len(), 2, "{warnings:?}");
        // No reference, no warnings; another size once.
        feed(&mut w, 10_000, BackgroundUse::None, &mut warnings);
        feed(&mut w, 10_000, BackgroundUse::OtherSize, &mut warnings);
        assert_eq!(warnings.len(), 3, "{warnings:?}");
        assert!(warnings[2].1.contains("size"));
    }

    // --move-arm on the simulated bus and a synthetic empty room, on simulated time.

    use crate::driver::Driver;
    use crate::serial::PortError;
    use crate::sim::{FaultSwitches, SimTimePort};
    use crate::station::{ArmIds, DriverArm};
    use hrc_core::arm::JointAngles;
    use hrc_core::planner::LayoutError;
    use hrc_core::servo::control_table::xm430;
    use hrc_core::servo::sim::{SimBus, SimConfig};
    use std::cell::{Cell, RefCell};
    use std::rc::Rc;

    /// Goal ticks of joints 1–4, and the servo to overload on the way there.
    pub(crate) type AlertOnWay = ([i32; 4], u8);

    /// The simulated bus, shared with the test's camera (which looks at the servos), able to
    /// raise an overload on a servo once the joints are on their way to a goal.
    #[derive(Clone)]
    pub(crate) struct SharedBus {
        port: Rc<RefCell<SimTimePort>>,
        pub(crate) switches: FaultSwitches,
        /// (goal ticks of joints 1–4, servo): overload that servo at the first write while
        /// the joints are on their way to that goal, 50–200 ticks short of it.
        pub(crate) alert_on_way_to: Rc<Cell<Option<AlertOnWay>>>,
    }

    impl SharedBus {
        pub(crate) fn items(&self, item: &hrc_core::servo::control_table::Item) -> Vec<i32> {
            let port = self.port.borrow();
            port.bus().servos().iter().map(|s| s.get(item)).collect()
        }

        pub(crate) fn ticks(&self) -> Vec<i32> {
            self.items(&xm430::PRESENT_POSITION)
        }

        pub(crate) fn torque(&self) -> Vec<bool> {
            let port = self.port.borrow();
            port.bus()
                .servos()
                .iter()
                .map(|s| s.torque_enabled())
                .collect()
        }

        pub(crate) fn instructions(&self) -> u64 {
            self.port.borrow().bus().stats().instructions
        }
    }

    impl Port for SharedBus {
        fn write_all(&mut self, bytes: &[u8]) -> Result<(), PortError> {
            if let Some((goal, id)) = self.alert_on_way_to.get() {
                let (goals, now) = (self.items(&xm430::GOAL_POSITION), self.ticks());
                // Mid-move: well on the way (the moves here are 300 ticks and more), not there.
                let left = (0..4).map(|j| (now[j] - goal[j]).abs()).max().unwrap_or(0);
                if goals[..4] == goal && (50..=200).contains(&left) {
                    self.switches.alert.set(Some(id));
                    self.alert_on_way_to.set(None);
                }
            }
            self.port.borrow_mut().write_all(bytes)
        }

        fn read(
            &mut self,
            buf: &mut [u8],
            deadline: std::time::Instant,
        ) -> Result<usize, PortError> {
            self.port.borrow_mut().read(buf, deadline)
        }

        fn discard_input(&mut self) -> Result<(), PortError> {
            self.port.borrow_mut().discard_input()
        }

        fn baud(&self) -> u32 {
            self.port.borrow().baud()
        }

        fn latency_margin(&self) -> std::time::Duration {
            self.port.borrow().latency_margin()
        }

        fn name(&self) -> String {
            self.port.borrow().name()
        }
    }

    /// Where the simulated arm rests before the command: away from home and the present
    /// pose.
    pub(crate) const REST: JointAngles = JointAngles([0.5, -1.2, 0.6, 0.6]);

    /// The arm of `cfg` connected on a simulated bus at [`REST`] (torque off), as
    /// `background --move-arm` connects the real one.
    pub(crate) fn sim_arm(cfg: &StationConfig) -> (DriverArm<SharedBus>, SharedBus, SimClock) {
        let clock = SimClock::new(Millis(0));
        let ids = ArmIds {
            joints: cfg.bus.joint_ids,
            gripper: cfg.bus.gripper_id,
        };
        let switches = FaultSwitches::default();
        let mut sim = SimConfig::with_ids(&ids.all());
        for (servo, t) in sim.servos.iter_mut().zip(REST.to_ticks()) {
            servo.start_position = t;
        }
        let port = SimTimePort::new(
            SimBus::new_at(sim, Millis(0)),
            clock.clone(),
            switches.clone(),
        );
        let bus = SharedBus {
            port: Rc::new(RefCell::new(port)),
            switches,
            alert_on_way_to: Rc::new(Cell::new(None)),
        };
        let (arm, _) = DriverArm::connect(
            Driver::new(bus.clone()),
            ids,
            cfg.planner.limits.clone(),
            cfg.planner.drive_profile,
        )
        .unwrap();
        (arm, bus, clock)
    }

    /// A 20 fps camera on the empty synthetic room that notes where the servos are at the
    /// first frame it is asked for; frame `hand_at` (of those asked for) has a hand in it,
    /// and from frame `stop_at` on it pulls the bus cable or presses Ctrl-C.
    struct RoomCamera<'a> {
        room: SceneSpec,
        bus: SharedBus,
        frame: u64,
        wanted: u32,
        at_first: Option<Vec<i32>>,
        hand_at: Option<u32>,
        unplug_at: Option<u32>,
        ctrl_c: Option<(u32, &'a AtomicBool)>,
        /// At this frame, arm the bus's alert for the way to a goal.
        alert_after: Option<(u32, AlertOnWay)>,
        buf: Vec<u8>,
    }

    fn room_camera<'a>(bus: &SharedBus) -> RoomCamera<'a> {
        RoomCamera {
            room: SceneSpec::sample(31, Some(Pose::M5), 160, 120, Difficulty::Typical),
            bus: bus.clone(),
            frame: 0,
            wanted: 0,
            at_first: None,
            hand_at: None,
            unplug_at: None,
            ctrl_c: None,
            alert_after: None,
            buf: Vec::new(),
        }
    }

    impl FrameSource for RoomCamera<'_> {
        fn next_frame(
            &mut self,
            _now: Millis,
            want: bool,
        ) -> Result<Option<FrameRef<'_>>, StationError> {
            self.frame += 1;
            if !want {
                return Ok(None);
            }
            self.wanted += 1;
            if self.at_first.is_none() {
                self.at_first = Some(self.bus.ticks());
            }
            if self.unplug_at == Some(self.wanted) {
                self.bus.switches.disconnected.set(true);
            }
            if let Some((at, alert)) = self.alert_after {
                if at == self.wanted {
                    self.bus.alert_on_way_to.set(Some(alert));
                }
            }
            if let Some((at, flag)) = self.ctrl_c {
                if at == self.wanted {
                    flag.store(true, Ordering::SeqCst);
                }
            }
            let mut spec = self.room.clone();
            spec.seed = 1000 + self.frame;
            if self.hand_at == Some(self.wanted) {
                render(&spec, &mut self.buf);
            } else {
                render_background(&spec, &mut self.buf);
            }
            Ok(Some(FrameRef {
                data: &self.buf,
                width: 160,
                height: 120,
            }))
        }

        fn frame_interval_ms(&self) -> u64 {
            50
        }
    }

    pub(crate) fn near(ticks: &[i32], goal: JointAngles, within: i32) -> bool {
        ticks
            .iter()
            .zip(goal.to_ticks())
            .all(|(t, g)| (t - g).abs() <= within)
    }

    pub(crate) fn defaults() -> StationConfig {
        StationConfig::from_toml(Path::new("(defaults)"), "").unwrap()
    }

    /// The layout's home and present joints.
    pub(crate) fn poses(cfg: &StationConfig) -> (JointAngles, JointAngles) {
        let r = cfg.layout.resolve(&cfg.planner.limits).unwrap();
        (r.home, r.present)
    }

    /// The arrive tolerance in ticks (0.03 rad ≈ 19.6).
    pub(crate) fn tolerance(cfg: &StationConfig) -> i32 {
        (cfg.planner.arrive_tolerance_rad / (std::f32::consts::TAU / 4096.0)).ceil() as i32
    }

    #[test]
    fn move_arm_takes_the_picture_at_the_present_pose_and_parks_the_arm_home() {
        let cfg = defaults();
        let (home, present) = poses(&cfg);
        let (arm, bus, mut clock) = sim_arm(&cfg);
        // Where the arm starts, home and present are far apart: the checks below mean it.
        let start = bus.ticks();
        assert!(near(&start[..4], REST, 0), "{start:?}");
        for (a, b) in [(REST, present), (REST, home), (home, present)] {
            assert!(!near(&a.to_ticks(), b, 300), "{a:?} {b:?}");
        }
        let mut mover = ArmMover::new(&cfg, arm, None).unwrap();
        let mut camera = room_camera(&bus);
        let dir = temp_dir("move-arm");
        let file = dir.join("empty.png");
        let mut out = Vec::new();
        let opts = CaptureOptions::default();
        let cap = capture_at_present(&mut mover, &mut camera, &mut clock, &opts, &file, &mut out)
            .unwrap();
        let text = String::from_utf8(out).unwrap();
        // At the first frame of the capture (the settle delay's frames are not asked for),
        // the simulated servos themselves are at the present pose.
        let first = camera.at_first.clone().unwrap();
        assert!(
            near(&first[..4], present, tolerance(&cfg)),
            "{first:?} vs {:?}",
            present.to_ticks()
        );
        assert_eq!(camera.wanted, DEFAULT_FRAMES);
        // Home again, torque off, as `run` leaves the arm.
        let end = bus.ticks();
        assert!(near(&end[..4], home, tolerance(&cfg)), "{end:?}");
        assert_eq!(bus.torque(), [false; 5]);
        assert_eq!(mover.planner().mode(), Mode::Stopped);
        assert_eq!(load(&file).unwrap(), cap.reference);
        assert!(
            text.contains("arm: at its present pose and still"),
            "{text}"
        );
        assert!(text.contains("arm: home, torque off"), "{text}");
        // Stopped: no more moves.
        let e = mover
            .move_to(Target::Present, &mut clock, &mut Vec::new())
            .unwrap_err();
        assert!(
            matches!(
                e,
                BackgroundError::NotTaken {
                    mode: Mode::Stopped,
                    ..
                }
            ),
            "{e:?}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Runs `capture_at_present` on a fresh simulated arm set up by `prepare`; returns the
    /// error, the bus, what was printed, and the frames asked for. The file must not exist.
    fn failing<'a>(
        name: &str,
        prepare: impl FnOnce(&SharedBus, &mut RoomCamera<'a>),
        stop: Option<&'a AtomicBool>,
    ) -> (StationError, SharedBus, String, u32) {
        let cfg = defaults();
        let (arm, bus, mut clock) = sim_arm(&cfg);
        let mut mover = ArmMover::new(&cfg, arm, stop).unwrap();
        let mut camera = room_camera(&bus);
        prepare(&bus, &mut camera);
        let dir = temp_dir(name);
        let file = dir.join("empty.png");
        let mut out = Vec::new();
        let opts = CaptureOptions::default();
        let e = capture_at_present(&mut mover, &mut camera, &mut clock, &opts, &file, &mut out)
            .unwrap_err();
        assert!(!file.exists(), "{name}: a file was written");
        let _ = std::fs::remove_dir_all(&dir);
        (e, bus, String::from_utf8(out).unwrap(), camera.wanted)
    }

    #[test]
    fn a_servo_alert_on_the_way_to_the_present_pose_stops_the_arm_and_writes_nothing() {
        let cfg = defaults();
        let (_, present) = poses(&cfg);
        let (e, bus, text, wanted) = failing(
            "alert",
            |bus, _| bus.alert_on_way_to.set(Some((present.to_ticks(), 12))),
            None,
        );
        let StationError::Background(BackgroundError::Arm {
            target: Target::Present,
            fault: Fault::ServoAlert { hardware_error, .. },
        }) = &e
        else {
            panic!("expected a servo alert on the way to Present, got {e:?}");
        };
        assert_eq!(wanted, 0, "no frame was taken");
        stopped_by_the_overload(&cfg, &bus, hardware_error, &e.to_string());
        assert!(text.contains("no reference was taken"), "{text}");
    }

    /// After the overload of joint 2 (servo 12) on the way to the present pose: the fault's
    /// `hardware_error` names it, the arm stopped between where it was and the pose, the
    /// joints without the alert keep their torque, and `msg` says what to do.
    pub(crate) fn stopped_by_the_overload(
        cfg: &StationConfig,
        bus: &SharedBus,
        hardware_error: &[u8; 5],
        msg: &str,
    ) {
        assert_eq!(hardware_error[1], 0x20, "{hardware_error:?}");
        assert!(bus.alert_on_way_to.get().is_none(), "the alert was raised");
        let (home, present) = poses(cfg);
        let end = bus.ticks();
        assert!(!near(&end[..4], present, tolerance(cfg)), "{end:?}");
        assert!(!near(&end[..4], home, tolerance(cfg)), "{end:?}");
        let torque = bus.torque();
        assert!(torque[0] && torque[2] && torque[3], "{torque:?}");
        assert!(
            msg.contains("joint 2: hardware error 0x20 (overload)"),
            "{msg}"
        );
        assert!(msg.contains("12 V supply off and on"), "{msg}");
    }

    #[test]
    fn a_lost_bus_or_ctrl_c_during_the_capture_stops_the_arm_and_writes_nothing() {
        let cfg = defaults();
        let (_, present) = poses(&cfg);
        let (e, _, text, wanted) = failing("unplug", |_, cam| cam.unplug_at = Some(3), None);
        assert!(
            matches!(
                e,
                StationError::Background(BackgroundError::Arm {
                    target: Target::Present,
                    fault: Fault::BusLost
                })
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("U2D2's USB cable"), "{e}");
        assert!(wanted < DEFAULT_FRAMES, "{wanted}");
        assert!(text.contains("no reference was written"), "{text}");
        let stop = AtomicBool::new(false);
        let (e, bus, _, wanted) = failing(
            "ctrl-c",
            |_, cam| cam.ctrl_c = Some((4, &stop)),
            Some(&stop),
        );
        assert!(
            matches!(
                e,
                StationError::Background(BackgroundError::Interrupted {
                    target: Target::Present
                })
            ),
            "{e:?}"
        );
        assert_eq!(wanted, 4);
        // Held where it was (at the present pose), torque on: not dropped, not sent home.
        assert!(near(&bus.ticks()[..4], present, tolerance(&cfg)));
        assert_eq!(bus.torque(), [true; 5]);
    }

    #[test]
    fn a_fault_on_the_way_home_after_the_capture_keeps_the_picture_and_says_so() {
        let cfg = defaults();
        let (home, present) = poses(&cfg);
        let (arm, bus, mut clock) = sim_arm(&cfg);
        let mut mover = ArmMover::new(&cfg, arm, None).unwrap();
        let mut camera = room_camera(&bus);
        camera.alert_after = Some((DEFAULT_FRAMES, (home.to_ticks(), 13)));
        let dir = temp_dir("way-home");
        let file = dir.join("empty.png");
        let mut out = Vec::new();
        let opts = CaptureOptions::default();
        let e = capture_at_present(&mut mover, &mut camera, &mut clock, &opts, &file, &mut out)
            .unwrap_err();
        assert!(
            matches!(
                e,
                StationError::Background(BackgroundError::Arm {
                    target: Target::Home,
                    fault: Fault::ServoAlert { .. }
                })
            ),
            "{e:?}"
        );
        // Stopped between the present pose and home; the picture (taken at the present
        // pose, the arm still) is written.
        let end = bus.ticks();
        assert!(!near(&end[..4], home, tolerance(&cfg)), "{end:?}");
        assert!(!near(&end[..4], present, tolerance(&cfg)), "{end:?}");
        assert!(load(&file).is_ok());
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains("written to"), "{text}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_refused_capture_still_takes_the_arm_home_and_writes_nothing() {
        let cfg = defaults();
        let (home, _) = poses(&cfg);
        let (e, bus, text, _) = failing("hand", |_, cam| cam.hand_at = Some(5), None);
        assert!(
            matches!(
                e,
                StationError::Background(BackgroundError::Moving { frame: 5, .. })
            ),
            "{e:?}"
        );
        assert!(near(&bus.ticks()[..4], home, tolerance(&cfg)));
        assert_eq!(bus.torque(), [false; 5]);
        assert!(text.contains("arm: home, torque off"), "{text}");
    }

    #[test]
    fn a_present_pose_outside_the_limits_is_refused_before_anything_is_sent_to_the_arm() {
        let mut cfg = defaults();
        cfg.layout.present.x_mm = 600.0;
        let (arm, bus, _) = sim_arm(&cfg);
        let before = (
            bus.instructions(),
            bus.ticks(),
            bus.items(&xm430::GOAL_POSITION),
        );
        let e = ArmMover::new(&cfg, arm, None).err().unwrap();
        assert!(
            matches!(
                e,
                StationError::Layout(LayoutError::Unreachable {
                    entry: Target::Present,
                    ..
                })
            ),
            "{e:?}"
        );
        let after = (
            bus.instructions(),
            bus.ticks(),
            bus.items(&xm430::GOAL_POSITION),
        );
        assert_eq!(after, before);
        assert_eq!(bus.torque(), [false; 5]);
        // A station.toml with it is refused when it is read, before any hardware.
        let text = "[layout.present]\nx_mm = 600.0\ny_mm = 0.0\nz_mm = 200.0\npitch_deg = 0.0\n";
        let e = StationConfig::from_toml(Path::new("station.toml"), text).unwrap_err();
        assert!(e.to_string().contains("layout.present"), "{e}");
    }

    #[test]
    fn every_fault_says_what_to_do() {
        let target = Target::Present;
        for fault in [
            Fault::MotionTimeout { target },
            Fault::StatusTimeout,
            Fault::EStop,
            Fault::ServoAlert {
                hardware_error: [0, 0, 0, 0, 0x04],
                alert: true,
            },
        ] {
            let msg = BackgroundError::Arm {
                target,
                fault: fault.clone(),
            }
            .to_string();
            assert!(msg.contains("layout.present"), "{msg}");
            assert!(msg.contains("run again"), "{msg}");
            assert!(msg.contains("holds where it stopped"), "{msg}");
        }
        let msg = BackgroundError::Arm {
            target,
            fault: Fault::MotionTimeout { target },
        }
        .to_string();
        assert!(msg.contains("had not arrived"), "{msg}");
        let msg = BackgroundError::Arm {
            target,
            fault: Fault::ServoAlert {
                hardware_error: [0, 0, 0, 0, 0x04],
                alert: true,
            },
        }
        .to_string();
        assert!(
            msg.contains("the gripper: hardware error 0x04 (overheating)"),
            "{msg}"
        );
    }
}
