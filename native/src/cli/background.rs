//! `hrc-station background`: its arguments and its call.

use crate::config::StationConfig;
use crate::error::EMPTY_SCENE_INSTRUCTION;
use crate::setup::arm::ArmMover;
use crate::setup::reference::{
    capture_at_present, capture_reference, keep_capture, CaptureOptions,
    DEFAULT_MAX_MOVING_PERCENT, DEFAULT_REFERENCE_FILE, DEFAULT_REFERENCE_FRAMES,
    DEFAULT_SETTLE_MS,
};
use crate::startup::{open_arm, open_camera, stop_on_ctrl_c};
use crate::station::{CameraSource, WallClock};
use std::path::PathBuf;
use std::process::ExitCode;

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
    #[arg(long, default_value_t = DEFAULT_REFERENCE_FRAMES)]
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
pub fn run(args: BackgroundArgs) -> anyhow::Result<ExitCode> {
    let config = StationConfig::load(&args.config)?;
    let file = args
        .out
        .clone()
        .or_else(|| config.camera.background.clone())
        .unwrap_or_else(|| args.config.with_file_name(DEFAULT_REFERENCE_FILE));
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
            "Reference of the empty scene: {EMPTY_SCENE_INSTRUCTION}. Taking {} frames in {:.1} s.",
            opts.frames,
            settle as f64 / 1000.0
        );
        let cap = capture_reference(&mut source, &mut clock, &opts)?;
        keep_capture(&mut stdout, &cap, &file)?;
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
