//! The operator's skin calibration: `hrc-station calibrate` reads frames until the operator
//! has held an open palm for a number of frames in a row, fits the recogniser's skin model to
//! the pixels of a square in that palm, and saves it; `run` and `sim` load the file named by
//! `--skin-calibration` or `[skin] calibration` in station.toml. The file is the training
//! page's format (`{"version": 1, "model": {...}}`), so either can use the other's.
//!
//! [`calibrate_on_palm`] reads through the station's [`FrameSource`] and [`Clock`], so the
//! camera and wall clock of `calibrate` and the synthetic operator and simulated time of
//! `sim --calibrate` run the same routine.
//!
//! The camera sits above the gripper, and against the empty-scene reference the palm is
//! sampled where the scene changed since it: both hold only with the arm at its present
//! pose, where the reference was taken. `calibrate --move-arm` takes it there itself
//! ([`calibrate_at_present`]), with the sequence of `background --move-arm`
//! ([`at_present`]): the planner's checked move, the palm waited for once the arm is there
//! and still with the servos watched between frames, then home and torque off. A servo
//! alert, a lost bus or Ctrl-C stop the arm where it is with a [`CalibrationError`] that
//! says what to do; a time-out sends it home; either way nothing is written.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use hrc_core::image::skin::{ChromaGaussian, SkinModelError};
use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::planner::{Fault, Target};
use hrc_core::pose::Pose;
use hrc_core::recognizer::{
    decode_calibration, CalibrationFileError, Hand, Observation, Recognizer, SavedCalibration,
};

use crate::background::{arm_stopped, at_present, interrupted, ArmMover, BackgroundError};
use crate::config::StationConfig;
use crate::serial::Port;
use crate::station::{
    make_recognizer, open_arm, open_camera, stop_on_ctrl_c, CameraSource, Clock, FrameSource,
    StationError, WallClock,
};

/// What the operator is asked to do.
pub const INSTRUCTION: &str = "hold your open palm, fingers spread, toward the camera, ~40 cm away";

/// Where `calibrate` writes when neither `--out` nor the config names a file: beside the
/// config, where `[skin] calibration = "skin-calibration.json"` finds it.
pub const DEFAULT_FILE: &str = "skin-calibration.json";

/// Open-palm frames in a row before the palm is sampled: about half a second at 20 fps, so
/// a hand passing through the picture is not taken for the operator's palm.
pub const DEFAULT_FRAMES: u32 = 10;

/// How long the operator has to show the palm, s.
pub const DEFAULT_TIMEOUT_S: u64 = 20;

/// Side of the sampled square in palm radii: it stays inside the palm, off the fingers'
/// gaps and the background.
pub const PALM_SQUARE_SIDE: f32 = 1.2;

/// What to do about a calibration file that cannot be used.
const FIX: &str = "make one with `hrc-station calibrate`, or remove `[skin] calibration` from \
     station.toml (and --skin-calibration) to use the built-in skin model";

/// Why a calibration could not be taken, loaded or saved.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// No open palm was held long enough before the time ran out.
    #[error(
        "no open palm held for {needed} frames in a row within {:.1} s ({frames} frames read, \
         at most {longest} in a row{}): {INSTRUCTION}, in even light, and try again",
        *timeout_ms as f64 / 1000.0,
        advice(*refused, *refused_unbalanced, *against_reference)
    )]
    TimedOut {
        /// Frames in a row that were needed.
        needed: u32,
        /// The time allowed, ms.
        timeout_ms: u64,
        /// Frames read.
        frames: u32,
        /// The longest run of open-palm frames.
        longest: u32,
        /// Times the palm square held too few skin-like pixels.
        refused: u32,
        /// Of those, the times the palm had been seen only with the white balance off.
        refused_unbalanced: u32,
        /// Whether the frames were read against a reference of the empty scene.
        against_reference: bool,
    },
    /// The file could not be read.
    #[error("skin calibration {}: {reason}; {FIX}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        reason: std::io::Error,
    },
    /// The file is not a calibration.
    #[error("skin calibration {} is not a calibration file ({message}); {FIX}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// serde_json's message, with line and column.
        message: String,
    },
    /// The file is of another format version.
    #[error(
        "skin calibration {} has version {found}, this build reads version {expected}; {FIX}",
        path.display()
    )]
    Version {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
        /// [`hrc_core::recognizer::CALIBRATION_VERSION`].
        expected: u32,
    },
    /// The model in the file cannot be used.
    #[error("skin calibration {}: {error}; {FIX}", path.display())]
    BadModel {
        /// The file.
        path: PathBuf,
        /// What is wrong with the model.
        error: SkinModelError,
    },
    /// The file could not be written.
    #[error("writing the skin calibration {}: {reason}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        reason: std::io::Error,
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
    #[error("{}", interrupted(*target, "calibrate"))]
    Interrupted {
        /// Where it was going or holding.
        target: Target,
    },
}

/// The arm's stops during `calibrate --move-arm` as this command's errors, so that the
/// message says to run `calibrate` again; everything else as it is.
fn arm_error(e: StationError) -> StationError {
    match e {
        StationError::Background(BackgroundError::Arm { target, fault }) => {
            CalibrationError::Arm { target, fault }.into()
        }
        StationError::Background(BackgroundError::Interrupted { target }) => {
            CalibrationError::Interrupted { target }.into()
        }
        other => other,
    }
}

/// What the time-out message adds: the refusals, and what a reference would change.
fn advice(refused: u32, unbalanced: u32, against_reference: bool) -> String {
    match (refused, unbalanced) {
        (0, _) if !against_reference => "; without a reference of the empty scene a wall, \
             door or shirt of skin colour can hide the hand: take one with `hrc-station \
             background` and calibrate against it (--background)"
            .to_owned(),
        (0, _) => String::new(),
        (_, 0) => format!("; {refused} times the palm held too few skin-coloured pixels"),
        _ => format!(
            "; {refused} times the palm held too few skin-coloured pixels, {unbalanced} of \
             them seen only with the white balance off (a room of one warm colour turns a \
             pale hand cyan): take a reference of the empty scene first with `hrc-station \
             background`, then calibrate against it (--background), where the palm is \
             sampled whatever its colour"
        ),
    }
}

/// The calibration file as JSON text.
#[must_use]
pub fn to_json(model: &ChromaGaussian) -> String {
    // Five finite floats and an integer always serialise.
    serde_json::to_string_pretty(&SavedCalibration::new(*model)).unwrap_or_default()
}

/// Parses and checks calibration JSON; `path` only names the file in errors.
///
/// # Errors
/// [`CalibrationError::Parse`], [`CalibrationError::Version`] or
/// [`CalibrationError::BadModel`].
pub fn from_json(path: &Path, text: &str) -> Result<ChromaGaussian, CalibrationError> {
    let path = path.to_path_buf();
    decode_calibration(text.as_bytes()).map_err(|e| match e {
        CalibrationFileError::Version { found, expected } => CalibrationError::Version {
            path,
            found,
            expected,
        },
        CalibrationFileError::Model(error) => CalibrationError::BadModel { path, error },
        CalibrationFileError::Malformed(message) => CalibrationError::Parse { path, message },
        other => CalibrationError::Parse {
            path,
            message: other.to_string(),
        },
    })
}

/// Reads and checks a calibration file.
///
/// # Errors
/// [`CalibrationError::Read`], or what [`from_json`] finds.
pub fn load(path: &Path) -> Result<ChromaGaussian, CalibrationError> {
    let text = std::fs::read_to_string(path).map_err(|reason| CalibrationError::Read {
        path: path.to_path_buf(),
        reason,
    })?;
    from_json(path, &text)
}

/// Writes a calibration file (through a temporary file, so an old one is never left half
/// written).
///
/// # Errors
/// [`CalibrationError::Write`].
pub fn save(path: &Path, model: &ChromaGaussian) -> Result<(), CalibrationError> {
    crate::write_replacing(path, (to_json(model) + "\n").as_bytes()).map_err(|reason| {
        CalibrationError::Write {
            path: path.to_path_buf(),
            reason,
        }
    })
}

/// Mean and spread of a model, for people.
#[must_use]
pub fn describe(m: &ChromaGaussian) -> String {
    format!(
        "Cb {:5.1} ± {:4.1}  Cr {:5.1} ± {:4.1}  cov {:6.1}",
        m.mean_cb,
        m.var_cb.max(0.0).sqrt(),
        m.mean_cr,
        m.var_cr.max(0.0).sqrt(),
        m.cov
    )
}

/// Installs the calibration `run` and `sim` use: the file `flag` (`--skin-calibration`)
/// names, else the config's `[skin] calibration`, else none (the population prior); says
/// which on `out`.
///
/// # Errors
/// A named file that is missing or unusable ([`load`]).
pub fn use_skin_calibration(
    recognizer: &mut Recognizer,
    flag: Option<&Path>,
    cfg: &StationConfig,
    out: &mut dyn Write,
) -> Result<(), CalibrationError> {
    let Some(path) = flag.or(cfg.skin.calibration.as_deref()) else {
        recognizer.clear_calibration();
        let _ = writeln!(
            out,
            "skin model: population prior ({}); `hrc-station calibrate` fits it to the operator",
            describe(&recognizer.base_skin_model())
        );
        return Ok(());
    };
    let model = load(path)?;
    recognizer
        .load_calibration(model)
        .map_err(|error| CalibrationError::BadModel {
            path: path.to_path_buf(),
            error,
        })?;
    let _ = writeln!(
        out,
        "skin model: operator calibration {} ({})",
        path.display(),
        describe(&model)
    );
    Ok(())
}

/// How [`calibrate_on_palm`] waits for the palm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PalmOptions {
    /// Open-palm frames in a row before the palm is sampled.
    pub frames: u32,
    /// Give up after this long, ms.
    pub timeout_ms: u64,
}

impl Default for PalmOptions {
    fn default() -> Self {
        PalmOptions {
            frames: DEFAULT_FRAMES,
            timeout_ms: DEFAULT_TIMEOUT_S * 1000,
        }
    }
}

/// A calibration taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PalmCalibration {
    /// The operator's skin model (now the recogniser's calibration).
    pub model: ChromaGaussian,
    /// The population prior it replaces.
    pub prior: ChromaGaussian,
    /// The square sampled, `[xmin, ymin, xmax, ymax]` in frame pixels, inclusive.
    pub region: [u32; 4],
    /// Frames read.
    pub frames: u32,
    /// How long it took, ms.
    pub took_ms: u64,
    /// Whether the palm was found with the white balance off (see [`calibrate_on_palm`]).
    pub found_unbalanced: bool,
}

/// The square of side [`PALM_SQUARE_SIDE`] palm radii around the palm centre, clipped to a
/// `width × height` frame.
#[must_use]
pub fn palm_square(hand: &Hand, width: u32, height: u32) -> [u32; 4] {
    let [cx, cy] = hand.palm_centre;
    let half = 0.5 * PALM_SQUARE_SIDE * hand.palm_radius;
    // `as` saturates (and maps NaN to 0), so the corners always lie in the frame.
    let clip = |v: f32, size: u32| v.clamp(0.0, size.saturating_sub(1) as f32) as u32;
    [
        clip(cx - half, width),
        clip(cy - half, height),
        clip(cx + half, width),
        clip(cy + half, height),
    ]
}

/// Reads frames from `source` until the recogniser has read an open palm (five fingers,
/// [`Pose::M5`]) with a located hand on `opts.frames` frames in a row, then calibrates it on
/// the square around that palm's centre ([`palm_square`]). Starts from the population prior,
/// so a stale calibration cannot hide the palm; on success the recogniser keeps the new one.
///
/// A frame in which no palm is read gets a second look with the white balance off: in a
/// room of one warm colour (a terracotta wall, wood panels) balancing the frame to grey
/// turns a pale hand cyan, where the prior cannot see it. The palm is still sampled as the
/// station reads (balanced), so that calibration takes with a reference of the empty scene
/// (the changed pixels, whatever their colour) and is refused without one, with a message
/// that says to take the reference first.
///
/// # Errors
/// [`CalibrationError::TimedOut`] after `opts.timeout_ms`, or the source's failure.
pub fn calibrate_on_palm<F: FrameSource, C: Clock>(
    source: &mut F,
    clock: &mut C,
    recognizer: &mut Recognizer,
    opts: &PalmOptions,
) -> Result<PalmCalibration, StationError> {
    recognizer.clear_calibration();
    recognizer.reset_tracking();
    let prior = recognizer.base_skin_model();
    let need = opts.frames.max(1);
    let start = clock.now();
    let deadline = start.plus(opts.timeout_ms);
    let (mut frames, mut run, mut longest, mut refused) = (0u32, 0u32, 0u32, 0u32);
    let mut refused_unbalanced = 0u32;
    let mut unbalanced = recognizer.config().white_balance.then(|| {
        let mut second = recognizer.clone();
        second.set_white_balance(false);
        second
    });
    // Whether the palm of the current run was seen only with the white balance off.
    let mut run_unbalanced = false;
    loop {
        let now = clock.now();
        if now >= deadline {
            return Err(CalibrationError::TimedOut {
                needed: need,
                timeout_ms: opts.timeout_ms,
                frames,
                longest,
                refused,
                refused_unbalanced,
                against_reference: recognizer.has_background(),
            }
            .into());
        }
        if let Some(f) = source.next_frame(now, true)? {
            if let Ok(view) = ImageView::packed(f.data, f.width, f.height, PixelFormat::Rgb8) {
                frames += 1;
                let open_palm = |obs: &Observation| match (obs.pose, &obs.hand) {
                    (Some(Pose::M5), Some(hand)) => Some(palm_square(hand, f.width, f.height)),
                    _ => None,
                };
                let mut palm = open_palm(recognizer.process(&view));
                let mut seen_unbalanced = false;
                if let (None, Some(second)) = (palm, unbalanced.as_mut()) {
                    palm = open_palm(second.process(&view));
                    seen_unbalanced = palm.is_some();
                }
                run_unbalanced = match (palm, run) {
                    (None, _) => false,
                    (Some(_), 0) => seen_unbalanced,
                    (Some(_), _) => run_unbalanced || seen_unbalanced,
                };
                run = palm.map_or(0, |_| run + 1);
                longest = longest.max(run);
                if let (Some(region), true) = (palm, run >= need) {
                    if let Some(model) = recognizer.calibrate(&view, region) {
                        return Ok(PalmCalibration {
                            model,
                            prior,
                            region,
                            frames,
                            took_ms: clock.now().since(start),
                            found_unbalanced: run_unbalanced,
                        });
                    }
                    refused += 1;
                    refused_unbalanced += u32::from(run_unbalanced);
                    run = 0;
                }
            }
        }
        // At least 1 ms, so simulated time moves on even for a source with no interval; a
        // camera's frame has already taken longer than that to arrive.
        clock.sleep_until(now.plus(source.frame_interval_ms().max(1)));
    }
}

/// Prints a calibration taken, next to the prior.
pub fn report(out: &mut dyn Write, cal: &PalmCalibration) {
    let _ = writeln!(
        out,
        "skin model calibrated on the palm (square {:?}, after {} frames, {:.1} s):\n  \
         operator  {}\n  prior     {}",
        cal.region,
        cal.frames,
        cal.took_ms as f64 / 1000.0,
        describe(&cal.model),
        describe(&cal.prior)
    );
    if cal.found_unbalanced {
        let _ = writeln!(
            out,
            "  (the palm was found with the white balance off: the room is of one warm \
             colour, and balanced to grey the hand is nearly neutral)"
        );
    }
}

/// Prints the calibration and writes it to `file`.
fn keep(out: &mut dyn Write, cal: &PalmCalibration, file: &Path) -> Result<(), CalibrationError> {
    report(out, cal);
    save(file, &cal.model)?;
    let _ = writeln!(out, "written to {}", file.display());
    Ok(())
}

/// `calibrate --move-arm` on any bus, frame source and clock (the U2D2, camera and wall
/// clock, or the simulated ones): [`at_present`] with the palm waited for and sampled there
/// ([`calibrate_on_palm`], the servos watched between frames) and the calibration written
/// to `file`. A time-out (no open palm) sends the arm home all the same and writes nothing,
/// as does an arm that did not arrive or stopped (it stays where it stopped).
///
/// # Errors
/// [`CalibrationError::Arm`] and [`CalibrationError::Interrupted`] (the arm stopped where
/// it was), [`CalibrationError::TimedOut`], the source's failure, or the file.
pub fn calibrate_at_present<F: FrameSource, P: Port, C: Clock>(
    mover: &mut ArmMover<'_, P>,
    source: &mut F,
    clock: &mut C,
    recognizer: &mut Recognizer,
    opts: &PalmOptions,
    file: &Path,
    out: &mut dyn Write,
) -> Result<PalmCalibration, StationError> {
    at_present(
        mover,
        clock,
        "skin calibration",
        out,
        |mover, clock, out| {
            let _ = writeln!(out, "{}", announce(opts));
            calibrate_on_palm(&mut mover.watch(source, out), clock, recognizer, opts)
        },
        |cal, out| Ok(keep(out, cal, file)?),
    )
    .map_err(arm_error)
}

/// What the operator is asked, and for how long.
fn announce(opts: &PalmOptions) -> String {
    format!(
        "Skin calibration: {INSTRUCTION} (for {} frames in a row; giving up after {} s).",
        opts.frames,
        opts.timeout_ms / 1000
    )
}

/// `hrc-station calibrate`: fit the skin model to the operator's palm.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// V4L2 camera (default: camera.device of the config).
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Station configuration.
    #[arg(long, default_value = "station.toml")]
    config: PathBuf,
    /// Where to write the calibration (default: [skin] calibration of the config, else
    /// skin-calibration.json beside the config).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Open-palm frames in a row before the palm is sampled.
    #[arg(long, default_value_t = DEFAULT_FRAMES)]
    frames: u32,
    /// Give up after this many seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_TIMEOUT_S)]
    timeout: u64,
    /// Reference frame of the empty scene from `hrc-station background` (default:
    /// [camera] background of the config, else none). With it the palm is sampled where
    /// the scene changed, whatever colour white balance gives it.
    #[arg(long, value_name = "FILE")]
    background: Option<PathBuf>,
    /// Bring the arm to the layout's present pose first (on the servo bus of the config, as
    /// `run`), wait for the palm once it is there and still, then take it home and turn its
    /// torque off.
    #[arg(long)]
    move_arm: bool,
    /// Servo bus serial port for --move-arm (default: bus.path of the config; "auto" finds
    /// the U2D2).
    #[arg(long, requires = "move_arm")]
    bus: Option<PathBuf>,
    #[command(flatten)]
    model: crate::model::ModelArgs,
}

/// Runs `hrc-station calibrate`.
///
/// # Errors
/// Config, camera, bus and model failures, the arm stopped, a time-out, or a file that
/// cannot be written.
pub fn cli(args: CalibrateArgs) -> anyhow::Result<ExitCode> {
    let config = StationConfig::load(&args.config)?;
    let file = args
        .out
        .clone()
        .or_else(|| config.skin.calibration.clone())
        .unwrap_or_else(|| args.config.with_file_name(DEFAULT_FILE));
    let mut stdout = std::io::stdout();
    let mut recognizer = make_recognizer(&config, args.model.load()?, &mut stdout)?;
    let reference = crate::background::load_for_run(
        args.background
            .as_deref()
            .or(config.camera.background.as_deref()),
    )?;
    // The bus before the camera, as `run`: nothing moves before both are open.
    let mover = if args.move_arm {
        let arm = open_arm(&config, args.bus.as_deref(), &mut stdout)?;
        let stop = stop_on_ctrl_c(&mut stdout);
        Some(ArmMover::new(&config, arm, Some(stop))?)
    } else {
        None
    };
    let camera = open_camera(&config, args.camera.as_deref(), &mut stdout)?;
    let size = camera.negotiated();
    crate::background::use_background(
        &mut recognizer,
        reference.as_ref(),
        (size.width, size.height),
        &mut stdout,
    )?;
    let opts = PalmOptions {
        frames: args.frames,
        timeout_ms: args.timeout.saturating_mul(1000),
    };
    let mut source = CameraSource::new(camera);
    let mut clock = WallClock::new();
    if let Some(mut mover) = mover {
        println!("Skin calibration: keep clear of the arm, it moves first.");
        calibrate_at_present(
            &mut mover,
            &mut source,
            &mut clock,
            &mut recognizer,
            &opts,
            &file,
            &mut stdout,
        )?;
    } else {
        println!("{}", announce(&opts));
        let cal = calibrate_on_palm(&mut source, &mut clock, &mut recognizer, &opts)?;
        keep(&mut stdout, &cal, &file)?;
    }
    if config.skin.calibration.as_deref() != Some(file.as_path()) {
        // Absolute, as the config resolves a relative path from its own directory.
        let file = std::path::absolute(&file).unwrap_or(file);
        println!(
            "run and sim use it with --skin-calibration {0}, or with\n  [skin]\n  \
             calibration = \"{0}\"\nin {1}",
            file.display(),
            args.config.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::station::{FrameRef, SimClock};
    use hrc_core::image::skin::ycbcr;
    use hrc_core::synth::{render, render_with_mask, Difficulty, Rgb, SceneSpec};
    use hrc_core::time::Millis;

    /// A synthetic camera at 20 fps: `scenes[i % len]` on frame `i`, each with fresh noise;
    /// `None` is the same room with the hand out of view.
    struct Scenes {
        scenes: Vec<Option<SceneSpec>>,
        room: SceneSpec,
        frame: u64,
        buf: Vec<u8>,
    }

    impl Scenes {
        fn new(room: SceneSpec, scenes: Vec<Option<SceneSpec>>) -> Scenes {
            Scenes {
                scenes,
                room,
                frame: 0,
                buf: Vec::new(),
            }
        }
    }

    impl FrameSource for Scenes {
        fn next_frame(
            &mut self,
            _now: Millis,
            _want: bool,
        ) -> Result<Option<FrameRef<'_>>, StationError> {
            let i = (self.frame % self.scenes.len() as u64) as usize;
            let mut spec = self.scenes[i].clone().unwrap_or_else(|| {
                let mut s = self.room.clone();
                s.centre = (-10.0 * s.width as f32, -10.0 * s.height as f32);
                s
            });
            spec.seed = 7_000 + self.frame;
            self.frame += 1;
            render(&spec, &mut self.buf);
            let (width, height) = spec.effective_size();
            Ok(Some(FrameRef {
                data: &self.buf,
                width,
                height,
            }))
        }

        fn frame_interval_ms(&self) -> u64 {
            50
        }
    }

    fn palm(seed: u64, skin: Option<Rgb>) -> SceneSpec {
        let mut s = SceneSpec::sample(seed, Some(Pose::M5), 320, 240, Difficulty::Clean);
        if let Some(c) = skin {
            s.skin = c;
        }
        s
    }

    /// Chroma of the skin as rendered where the calibration samples, white-balanced with
    /// the recogniser's `gains`: the mean colour of the noise-free frame's pixels fully
    /// covered by the hand, inside `region`.
    fn rendered_skin(spec: &SceneSpec, region: [u32; 4], gains: [f32; 3]) -> [f32; 2] {
        let mut clean = spec.clone();
        clean.noise_sigma = 0.0;
        let (mut rgb, mut mask) = (Vec::new(), Vec::new());
        render_with_mask(&clean, &mut rgb, &mut mask);
        let w = clean.effective_size().0 as usize;
        let (mut sum, mut n) = ([0u64; 3], 0u64);
        for y in region[1] as usize..=region[3] as usize {
            for x in region[0] as usize..=region[2] as usize {
                if mask[y * w + x] == 255 {
                    for c in 0..3 {
                        sum[c] += u64::from(rgb[(y * w + x) * 3 + c]);
                    }
                    n += 1;
                }
            }
        }
        assert!(n > 50, "{n} hand pixels in {region:?}");
        let mut rgb = [0u8; 3];
        for c in 0..3 {
            rgb[c] = (sum[c] as f32 / n as f32 * gains[c]).round().min(255.0) as u8;
        }
        let [_, cb, cr] = ycbcr(rgb);
        [f32::from(cb), f32::from(cr)]
    }

    fn distance(m: &ChromaGaussian, [cb, cr]: [f32; 2]) -> f32 {
        ((m.mean_cb - cb).powi(2) + (m.mean_cr - cr).powi(2)).sqrt()
    }

    fn run(
        source: &mut Scenes,
        opts: &PalmOptions,
    ) -> (Result<PalmCalibration, StationError>, Recognizer) {
        let mut r = Recognizer::default();
        let mut clock = SimClock::new(Millis(0));
        (calibrate_on_palm(source, &mut clock, &mut r, opts), r)
    }

    #[test]
    fn an_open_palm_calibrates_to_the_operators_skin() {
        // The synthetic renderer's skin tones, light to dark, and two off its locus.
        let tones = [
            Rgb::new(250, 224, 208),
            Rgb::new(238, 198, 172),
            Rgb::new(226, 174, 140),
            Rgb::new(200, 142, 106),
            Rgb::new(168, 112, 80),
            Rgb::new(128, 82, 56),
            Rgb::new(92, 60, 42),
            Rgb::new(64, 42, 32),
            Rgb::new(236, 196, 186),
            Rgb::new(210, 170, 120),
        ];
        for (seed, tone) in (40..).zip(tones) {
            let spec = palm(seed, Some(tone));
            let mut source = Scenes::new(spec.clone(), vec![Some(spec.clone())]);
            let (result, r) = run(&mut source, &PalmOptions::default());
            let cal = result.unwrap();
            assert_eq!(cal.prior, ChromaGaussian::PRIOR);
            assert_eq!(r.calibration(), Some(cal.model));
            assert!(cal.frames >= DEFAULT_FRAMES, "{}", cal.frames);
            let [x0, y0, x1, y1] = cal.region;
            assert!(
                x0 < x1 && y0 < y1 && x1 < 320 && y1 < 240,
                "{:?}",
                cal.region
            );
            let skin = rendered_skin(&spec, cal.region, r.observation().mask.gains);
            let (d, d_prior) = (distance(&cal.model, skin), distance(&cal.prior, skin));
            let what = format!(
                "seed {seed}, skin {tone:?}: rendered palm Cb/Cr {skin:?}, calibrated {}, \
                 {d:.1} away; prior {d_prior:.1} away",
                describe(&cal.model)
            );
            assert!(d < d_prior && d < 2.0, "{what}");
        }
    }

    #[test]
    fn the_palm_must_be_held_for_the_frames_in_a_row() {
        let spec = palm(40, None);
        let opts = PalmOptions {
            frames: 4,
            timeout_ms: 3000,
        };
        // The palm on every other frame: never four in a row.
        let mut source = Scenes::new(spec.clone(), vec![Some(spec.clone()), None]);
        let (result, r) = run(&mut source, &opts);
        let Err(StationError::Calibration(CalibrationError::TimedOut {
            needed,
            frames,
            longest,
            ..
        })) = result
        else {
            panic!("expected a time-out, got {result:?}");
        };
        assert_eq!((needed, longest), (4, 1));
        // 3 s at 20 fps.
        assert_eq!(frames, 60);
        assert_eq!(r.calibration(), None);
        // Three frames of no hand, then the palm: taken on the fourth palm frame.
        let mut source = Scenes::new(
            spec.clone(),
            vec![
                None,
                None,
                None,
                Some(spec.clone()),
                Some(spec.clone()),
                Some(spec.clone()),
                Some(spec),
            ],
        );
        let cal = run(&mut source, &opts).0.unwrap();
        assert_eq!(cal.frames, 7);
    }

    #[test]
    fn frames_without_a_hand_time_out_with_what_to_do() {
        let room = palm(41, None);
        let mut source = Scenes::new(room, vec![None]);
        let mut r = Recognizer::default();
        r.load_calibration(ChromaGaussian::PRIOR).unwrap();
        let mut clock = SimClock::new(Millis(0));
        let result = calibrate_on_palm(&mut source, &mut clock, &mut r, &PalmOptions::default());
        let Err(e @ StationError::Calibration(CalibrationError::TimedOut { .. })) = result else {
            panic!("expected a time-out, got {result:?}");
        };
        let msg = e.to_string();
        assert!(
            msg.contains("no open palm held for 10 frames in a row"),
            "{msg}"
        );
        assert!(msg.contains(INSTRUCTION), "{msg}");
        assert_eq!(clock.now(), Millis(20_000));
        // The old calibration is gone: the routine starts from the prior.
        assert_eq!(r.calibration(), None);
    }

    /// A pale operator in a terracotta room: balanced to grey, the palm is nearly cyan and
    /// the prior sees no hand. The second look, with the white balance off, finds the palm;
    /// against a reference of the empty room it is sampled as the station reads it.
    #[test]
    fn a_pale_palm_in_a_warm_room_is_found_unbalanced_and_taken_against_a_reference() {
        let (spec, room) = pale_palm_in(Rgb::new(160, 98, 72));
        let room = ImageView::packed(&room, 320, 240, PixelFormat::Rgb8).unwrap();
        let mut buf = Vec::new();
        render(&spec, &mut buf);
        let frame = ImageView::packed(&buf, 320, 240, PixelFormat::Rgb8).unwrap();
        // The balanced reading alone sees no open palm in this room.
        let mut r = Recognizer::default();
        r.set_background(&room);
        assert_ne!(r.process(&frame).pose, Some(Pose::M5));
        let mut source = Scenes::new(spec.clone(), vec![Some(spec.clone())]);
        let mut clock = SimClock::new(Millis(0));
        let cal = calibrate_on_palm(&mut source, &mut clock, &mut r, &PalmOptions::default())
            .expect("the palm is found unbalanced and taken");
        assert!(cal.found_unbalanced);
        assert!(r.config().white_balance, "the station still reads balanced");
        // Balanced, the palm's chroma is below neutral, as the calibration says.
        assert!(cal.model.mean_cr < 128.0, "{}", describe(&cal.model));
        let mut text = Vec::new();
        report(&mut text, &cal);
        let text = String::from_utf8(text).unwrap();
        assert!(text.contains("white balance off"), "{text}");
        // Calibrated, it reads the palm, balanced, against the reference.
        assert_eq!(r.process(&frame).pose, Some(Pose::M5));
        // Without the reference the wall is skin too: a time-out that says to take one.
        let mut r = Recognizer::default();
        let mut clock = SimClock::new(Millis(0));
        let result = calibrate_on_palm(&mut source, &mut clock, &mut r, &PalmOptions::default());
        let Err(e @ StationError::Calibration(CalibrationError::TimedOut { .. })) = result else {
            panic!("expected a time-out, got {result:?}");
        };
        assert!(
            e.to_string()
                .contains("take one with `hrc-station background`"),
            "{e}"
        );
    }

    /// An orange room, not skin even unbalanced: the second look finds the pale palm, but
    /// without a reference its balanced sample holds no skin. Refused, and the message
    /// says why and to take a reference first.
    #[test]
    fn a_palm_seen_only_unbalanced_without_a_reference_is_refused_with_what_to_do() {
        let (spec, _) = pale_palm_in(Rgb::new(230, 120, 20));
        let mut source = Scenes::new(spec.clone(), vec![Some(spec)]);
        let (result, r) = run(&mut source, &PalmOptions::default());
        let Err(
            e @ StationError::Calibration(CalibrationError::TimedOut {
                refused_unbalanced, ..
            }),
        ) = result
        else {
            panic!("expected a time-out, got {result:?}");
        };
        assert!(refused_unbalanced > 0, "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains("seen only with the white balance off"),
            "{msg}"
        );
        assert!(msg.contains("hrc-station background"), "{msg}");
        assert_eq!(r.calibration(), None);
    }

    /// A pale operator's open palm before a plain `wall`, and the empty room.
    fn pale_palm_in(wall: Rgb) -> (SceneSpec, Vec<u8>) {
        use hrc_core::synth::{render_background, Clutter};
        let mut spec = palm(42, Some(Rgb::new(241, 217, 188)));
        spec.clutter = Clutter::plain(wall);
        let mut room = Vec::new();
        render_background(&spec, &mut room);
        (spec, room)
    }

    #[test]
    fn a_calibration_round_trips_through_its_file() {
        let model = ChromaGaussian {
            mean_cb: 103.25,
            mean_cr: 158.5,
            var_cb: 9.75,
            var_cr: 12.0,
            cov: -1.5,
        };
        let json = to_json(&model);
        let saved: SavedCalibration = serde_json::from_str(&json).unwrap();
        assert_eq!(saved.version, hrc_core::recognizer::CALIBRATION_VERSION);
        assert_eq!(from_json(Path::new("x"), &json).unwrap(), model);
        let dir = temp_dir("roundtrip");
        let file = dir.join("skin.json");
        save(&file, &model).unwrap();
        assert_eq!(load(&file).unwrap(), model);
        // The training page's export loads too.
        let page = "{\"version\":1,\"model\":{\"mean_cb\":103.25,\"mean_cr\":158.5,\
                    \"var_cb\":9.75,\"var_cr\":12.0,\"cov\":-1.5}}";
        assert_eq!(from_json(Path::new("page"), page).unwrap(), model);
        let _ = std::fs::remove_dir_all(&dir);
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("hrc-calib-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_missing_or_corrupt_file_says_what_to_do() {
        let dir = temp_dir("bad");
        let missing = dir.join("none.json");
        let e = load(&missing).unwrap_err();
        assert!(matches!(e, CalibrationError::Read { .. }), "{e:?}");
        let file = dir.join("bad.json");
        let mut errors = vec![e];
        let mut bad = |text: &str| {
            std::fs::write(&file, text).unwrap();
            let e = load(&file).unwrap_err();
            let kind = match e {
                CalibrationError::Parse { .. } => "parse",
                CalibrationError::Version {
                    found: 2,
                    expected: 1,
                    ..
                } => "version",
                CalibrationError::BadModel { .. } => "model",
                _ => "other",
            };
            errors.push(e);
            kind
        };
        assert_eq!(bad("{\"version\": 1, \"model\": {\"mean"), "parse");
        assert_eq!(bad("{\"version\": 1}"), "parse");
        assert_eq!(bad("{\"version\": 2, \"model\": 7}"), "version");
        assert_eq!(
            bad("{\"version\":1,\"model\":{\"mean_cb\":100,\"mean_cr\":150,\
                 \"var_cb\":-4,\"var_cr\":9,\"cov\":0}}"),
            "model"
        );
        for e in errors {
            let msg = e.to_string();
            assert!(msg.contains("hrc-station calibrate"), "{msg}");
            assert!(msg.contains("[skin] calibration"), "{msg}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_flag_overrides_the_config_and_a_bad_file_changes_nothing() {
        let dir = temp_dir("choice");
        let good = dir.join("good.json");
        let model = ChromaGaussian {
            mean_cb: 100.0,
            ..ChromaGaussian::PRIOR
        };
        save(&good, &model).unwrap();
        let mut cfg = StationConfig::from_toml(Path::new("t"), "").unwrap();
        let mut r = Recognizer::default();
        let mut out = Vec::new();
        use_skin_calibration(&mut r, None, &cfg, &mut out).unwrap();
        assert_eq!(r.calibration(), None);
        cfg.skin.calibration = Some(dir.join("missing.json"));
        let e = use_skin_calibration(&mut r, None, &cfg, &mut out).unwrap_err();
        assert!(matches!(e, CalibrationError::Read { .. }), "{e:?}");
        assert_eq!(r.calibration(), None);
        use_skin_calibration(&mut r, Some(&good), &cfg, &mut out).unwrap();
        assert_eq!(r.calibration(), Some(model));
        let text = String::from_utf8(out).unwrap();
        assert!(
            text.contains("skin model: population prior (Cb 110.0"),
            "{text}"
        );
        assert!(text.contains("skin model: operator calibration"), "{text}");
        assert!(text.contains("good.json (Cb 100.0"), "{text}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    // --move-arm on the simulated bus of background's tests and a synthetic palm, on
    // simulated time.

    use crate::background::tests::{
        defaults, near, poses, sim_arm, stopped_by_the_overload, tolerance, SharedBus, REST,
    };
    use hrc_core::planner::Mode;

    /// [`Scenes`] that notes where the servos are at its first frame and, from frame
    /// `unplug_at` on, pulls the bus cable.
    struct ArmCamera {
        scenes: Scenes,
        bus: SharedBus,
        frames: u32,
        at_first: Option<Vec<i32>>,
        unplug_at: Option<u32>,
    }

    impl ArmCamera {
        fn new(bus: &SharedBus, scenes: Scenes) -> ArmCamera {
            ArmCamera {
                scenes,
                bus: bus.clone(),
                frames: 0,
                at_first: None,
                unplug_at: None,
            }
        }
    }

    impl FrameSource for ArmCamera {
        fn next_frame(
            &mut self,
            now: Millis,
            want: bool,
        ) -> Result<Option<FrameRef<'_>>, StationError> {
            self.frames += 1;
            if self.at_first.is_none() {
                self.at_first = Some(self.bus.ticks());
            }
            if self.unplug_at == Some(self.frames) {
                self.bus.switches.disconnected.set(true);
            }
            self.scenes.next_frame(now, want)
        }

        fn frame_interval_ms(&self) -> u64 {
            self.scenes.frame_interval_ms()
        }
    }

    /// What [`calibrate_at_present`] did on a fresh simulated arm (at [`REST`]).
    struct Outcome {
        result: Result<PalmCalibration, StationError>,
        recognizer: Recognizer,
        camera: ArmCamera,
        bus: SharedBus,
        mover_mode: Mode,
        file: PathBuf,
        text: String,
    }

    impl Outcome {
        /// The error it ended with.
        fn error(&self) -> &StationError {
            match &self.result {
                Err(e) => e,
                Ok(cal) => panic!("expected an error, got {cal:?}"),
            }
        }
    }

    /// Runs `calibrate --move-arm` on `scenes`, the camera and bus set up by `prepare`,
    /// writing into the temporary directory `name` (removed by the caller).
    fn at_present_on(
        name: &str,
        scenes: Scenes,
        opts: &PalmOptions,
        prepare: impl FnOnce(&mut ArmCamera),
    ) -> Outcome {
        let cfg = defaults();
        let (arm, bus, mut clock) = sim_arm(&cfg);
        assert!(near(&bus.ticks()[..4], REST, 0));
        let mut mover = ArmMover::new(&cfg, arm, None).unwrap();
        let mut camera = ArmCamera::new(&bus, scenes);
        prepare(&mut camera);
        let file = temp_dir(name).join("skin.json");
        let mut recognizer = Recognizer::default();
        let mut out = Vec::new();
        let result = calibrate_at_present(
            &mut mover,
            &mut camera,
            &mut clock,
            &mut recognizer,
            opts,
            &file,
            &mut out,
        );
        Outcome {
            result,
            recognizer,
            camera,
            bus,
            mover_mode: mover.planner().mode(),
            file,
            text: String::from_utf8(out).unwrap(),
        }
    }

    fn palm_scenes() -> Scenes {
        let spec = palm(40, None);
        Scenes::new(spec.clone(), vec![Some(spec)])
    }

    #[test]
    fn move_arm_waits_for_the_palm_at_the_present_pose_and_parks_the_arm_home() {
        let cfg = defaults();
        let (home, present) = poses(&cfg);
        for (a, b) in [(REST, present), (REST, home), (home, present)] {
            assert!(!near(&a.to_ticks(), b, 300), "{a:?} {b:?}");
        }
        let o = at_present_on("move-arm", palm_scenes(), &PalmOptions::default(), |_| {});
        let cal = o.result.unwrap();
        // At the first frame of the palm wait the simulated servos are at the present pose.
        let first = o.camera.at_first.clone().unwrap();
        assert!(
            near(&first[..4], present, tolerance(&cfg)),
            "{first:?} vs {:?}",
            present.to_ticks()
        );
        assert_eq!(cal.frames, DEFAULT_FRAMES);
        assert_eq!(o.camera.frames, DEFAULT_FRAMES);
        assert_eq!(o.recognizer.calibration(), Some(cal.model));
        // Home again, torque off, as `run` leaves the arm; the file loads back.
        let end = o.bus.ticks();
        assert!(near(&end[..4], home, tolerance(&cfg)), "{end:?}");
        assert_eq!(o.bus.torque(), [false; 5]);
        assert_eq!(o.mover_mode, Mode::Stopped);
        assert_eq!(load(&o.file).unwrap(), cal.model);
        for line in [
            "arm: moving to its present pose (layout.present)",
            "arm: at its present pose and still. Skin calibration: hold your open palm",
            "skin model calibrated on the palm",
            "arm: home, torque off",
            "written to",
        ] {
            assert!(o.text.contains(line), "{line}: {}", o.text);
        }
        let _ = std::fs::remove_dir_all(o.file.parent().unwrap());
    }

    #[test]
    fn a_servo_alert_on_the_way_to_the_present_pose_stops_the_arm_and_writes_nothing() {
        let cfg = defaults();
        let (_, present) = poses(&cfg);
        let o = at_present_on("alert", palm_scenes(), &PalmOptions::default(), |cam| {
            cam.bus.alert_on_way_to.set(Some((present.to_ticks(), 12)));
        });
        let e = o.error();
        let StationError::Calibration(CalibrationError::Arm {
            target: Target::Present,
            fault: Fault::ServoAlert { hardware_error, .. },
        }) = e
        else {
            panic!("expected a servo alert on the way to Present, got {e:?}");
        };
        assert_eq!(o.camera.frames, 0, "no frame was read");
        assert!(!o.file.exists());
        assert_eq!(o.recognizer.calibration(), None);
        stopped_by_the_overload(&cfg, &o.bus, hardware_error, &e.to_string());
        assert!(
            o.text.contains("no skin calibration was taken"),
            "{}",
            o.text
        );
        let _ = std::fs::remove_dir_all(o.file.parent().unwrap());
    }

    #[test]
    fn a_lost_bus_during_the_palm_wait_stops_it_and_writes_nothing() {
        let cfg = defaults();
        let (_, present) = poses(&cfg);
        // No palm: only the arm's fault can end the wait before its 20 s.
        let room = Scenes::new(palm(41, None), vec![None]);
        let o = at_present_on("unplug", room, &PalmOptions::default(), |cam| {
            cam.unplug_at = Some(3);
        });
        let e = o.error();
        assert!(
            matches!(
                e,
                StationError::Calibration(CalibrationError::Arm {
                    target: Target::Present,
                    fault: Fault::BusLost
                })
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("U2D2's USB cable"), "{e}");
        // Stopped within a few status polls of the cable pulled, long before the time-out.
        assert!(o.camera.frames < 20, "{}", o.camera.frames);
        assert!(!o.file.exists());
        assert!(near(&o.bus.ticks()[..4], present, tolerance(&cfg)));
        assert!(
            o.text.contains("no skin calibration was written"),
            "{}",
            o.text
        );
        assert!(!o.text.contains("going home"), "{}", o.text);
        let _ = std::fs::remove_dir_all(o.file.parent().unwrap());
    }

    #[test]
    fn a_time_out_at_the_present_pose_parks_the_arm_and_writes_nothing() {
        let cfg = defaults();
        let (home, _) = poses(&cfg);
        let room = Scenes::new(palm(41, None), vec![None]);
        let opts = PalmOptions {
            frames: 4,
            timeout_ms: 2000,
        };
        let o = at_present_on("timeout", room, &opts, |_| {});
        let e = o.error();
        assert!(
            matches!(
                e,
                StationError::Calibration(CalibrationError::TimedOut {
                    needed: 4,
                    timeout_ms: 2000,
                    frames: 40,
                    ..
                })
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains(INSTRUCTION), "{e}");
        assert!(!o.file.exists());
        assert!(near(&o.bus.ticks()[..4], home, tolerance(&cfg)));
        assert_eq!(o.bus.torque(), [false; 5]);
        assert_eq!(o.mover_mode, Mode::Stopped);
        assert!(o.text.contains("arm: home, torque off"), "{}", o.text);
        assert!(!o.text.contains("written to"), "{}", o.text);
        let _ = std::fs::remove_dir_all(o.file.parent().unwrap());
    }

    #[test]
    fn the_arms_stops_name_calibrate() {
        let target = Target::Present;
        let msg = CalibrationError::Interrupted { target }.to_string();
        assert!(msg.contains("hrc-station calibrate --move-arm"), "{msg}");
        assert!(msg.contains("holds where it stopped"), "{msg}");
        let e = arm_error(BackgroundError::Interrupted { target }.into());
        assert!(
            matches!(
                e,
                StationError::Calibration(CalibrationError::Interrupted {
                    target: Target::Present
                })
            ),
            "{e:?}"
        );
        let fault = Fault::StatusTimeout;
        let background = BackgroundError::Arm {
            target,
            fault: fault.clone(),
        }
        .to_string();
        let e = arm_error(
            BackgroundError::Arm {
                target,
                fault: fault.clone(),
            }
            .into(),
        );
        assert!(
            matches!(
                &e,
                StationError::Calibration(CalibrationError::Arm { fault: f, .. }) if *f == fault
            ),
            "{e:?}"
        );
        assert_eq!(e.to_string(), background);
    }
}
