//! `hrc-station calibrate`: its arguments and its call.

use crate::config::StationConfig;
use crate::setup::arm::ArmMover;
use crate::setup::palm::{
    announce, calibrate_at_present, calibrate_on_palm, keep_calibration, PalmOptions,
    DEFAULT_PALM_FRAMES, DEFAULT_TIMEOUT_S,
};
use crate::setup::palm_file::DEFAULT_CALIBRATION_FILE;
use crate::startup::{
    make_recognizer, open_arm, open_camera, reference_for, stop_on_ctrl_c, use_background,
};
use crate::station::{CameraSource, WallClock};
use std::path::PathBuf;
use std::process::ExitCode;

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
    #[arg(long, default_value_t = DEFAULT_PALM_FRAMES)]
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
pub fn run(args: CalibrateArgs) -> anyhow::Result<ExitCode> {
    let config = StationConfig::load(&args.config)?;
    let file = args
        .out
        .clone()
        .or_else(|| config.skin.calibration.clone())
        .unwrap_or_else(|| args.config.with_file_name(DEFAULT_CALIBRATION_FILE));
    let mut stdout = std::io::stdout();
    let mut recognizer = make_recognizer(&config, args.model.load()?, &mut stdout)?;
    let reference = reference_for(&config, args.background.as_deref())?;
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
    use_background(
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
        keep_calibration(&mut stdout, &cal, &file)?;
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
