//! `hrc-station run`: its arguments and its call.

use crate::config::StationConfig;
use crate::startup::{run_station, RunOptions};
use std::path::PathBuf;

/// `hrc-station run`: the real station.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// V4L2 camera (default: camera.device of the config).
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Servo bus serial port (default: bus.path of the config; "auto" finds the U2D2).
    #[arg(long)]
    bus: Option<PathBuf>,
    /// Station configuration.
    #[arg(long, default_value = "station.toml")]
    config: PathBuf,
    /// Inspection log to append to.
    #[arg(long, default_value = "inspection.jsonl")]
    log: PathBuf,
    /// Stop after this many cycles (default: until Ctrl-C).
    #[arg(long)]
    cycles: Option<u32>,
    /// Print every planner event and every change of reading.
    #[arg(long, short)]
    verbose: bool,
    /// Skin calibration from `hrc-station calibrate` (default: [skin] calibration of the
    /// config, else the population skin prior).
    #[arg(long, value_name = "FILE")]
    skin_calibration: Option<PathBuf>,
    /// Reference frame of the empty scene from `hrc-station background` (default:
    /// [camera] background of the config, else none).
    #[arg(long, value_name = "FILE")]
    background: Option<PathBuf>,
    #[command(flatten)]
    model: crate::model::ModelArgs,
}

/// Runs `hrc-station run` and prints each cycle and the summary.
///
/// # Errors
/// Start-up and camera failures, with what to check.
pub fn run(args: RunArgs) -> anyhow::Result<std::process::ExitCode> {
    let config = StationConfig::load(&args.config)?;
    let opts = RunOptions {
        config,
        camera: args.camera,
        bus: args.bus,
        log: args.log,
        cycles: args.cycles,
        verbose: args.verbose,
        landmark_net: args.model.load()?,
        skin_calibration: args.skin_calibration,
        background: args.background,
    };
    let mut stdout = std::io::stdout();
    let summary = run_station(&opts, &mut stdout)?;
    println!("{summary}");
    Ok(if summary.fault.is_none() {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::FAILURE
    })
}
