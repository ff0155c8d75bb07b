//! `hrc-station sim`: its arguments and its call.

use crate::config::StationConfig;
use crate::sim::{parse_fault, run_sim, CameraSim, SimBackground, SimFault, SimOptions};
use hrc_core::synth::Difficulty;
use std::path::PathBuf;

/// `hrc-station sim`: the whole station cycle with no hardware.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// Number of inspection cycles.
    #[arg(long, default_value_t = 20)]
    cycles: u32,
    /// Seed of the synthetic operator (answers, misreads, scenes): same seed, same run.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Inspection log to append to.
    #[arg(long, default_value = "inspection-sim.jsonl")]
    log: PathBuf,
    /// Station configuration (layout, protocol, recogniser); built-in defaults without it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Synthetic camera frame rate.
    #[arg(long, default_value_t = 20)]
    fps: u32,
    /// Synthetic camera width.
    #[arg(long, default_value_t = 320)]
    width: u32,
    /// Synthetic camera height.
    #[arg(long, default_value_t = 240)]
    height: u32,
    /// Scene difficulty: clean, typical or hard.
    #[arg(long, default_value = "clean", value_parser = parse_difficulty)]
    difficulty: Difficulty,
    /// Inject a fault: estop:CYCLE, disconnect:CYCLE or alert@ID:CYCLE, 600 ms into the first
    /// material prompt from that cycle on; append :place for 600 ms into the move to a place.
    #[arg(long, value_parser = parse_fault)]
    fault: Option<SimFault>,
    /// Print every planner event and every change of reading, with its simulated time.
    #[arg(long, short)]
    verbose: bool,
    /// Drive real servos on this serial port, on the wall clock, with the synthetic operator
    /// (a dry run of the arm, or against `hrc-station sim-bus --pty`). Injected faults other
    /// than the e-stop need the in-process bus.
    #[arg(long)]
    bus: Option<PathBuf>,
    /// Skin calibration from `hrc-station calibrate` (default: [skin] calibration of the
    /// config, else the population skin prior).
    #[arg(long, value_name = "FILE", conflicts_with = "calibrate")]
    skin_calibration: Option<PathBuf>,
    /// Before the first cycle, calibrate the skin model on the synthetic operator's open
    /// palm with the routine of `hrc-station calibrate`.
    #[arg(long)]
    calibrate: bool,
    /// Read frames against a reference of the empty room: FILE (a PNG of the simulated
    /// camera's size), or with no FILE one taken before the first cycle from the simulated
    /// room, emptied, with the routine of `hrc-station background`.
    #[arg(long, value_name = "FILE", num_args = 0..=1)]
    background: Option<Option<PathBuf>>,
    /// At this simulated time the room's light dims (to see a reference go stale).
    #[arg(long, value_name = "SECONDS")]
    light_change: Option<u64>,
}

fn parse_difficulty(s: &str) -> Result<Difficulty, String> {
    match s {
        "clean" => Ok(Difficulty::Clean),
        "typical" => Ok(Difficulty::Typical),
        "hard" => Ok(Difficulty::Hard),
        _ => Err(format!("{s:?}: expected clean, typical or hard")),
    }
}

/// Runs `hrc-station sim` and prints each cycle and the summary.
///
/// # Errors
/// Start-up failures (config, layout, log).
pub fn run(args: SimArgs) -> anyhow::Result<std::process::ExitCode> {
    use anyhow::Context;
    let config = match &args.config {
        Some(p) => StationConfig::load(p)?,
        None => StationConfig::from_toml(std::path::Path::new("(defaults)"), "")?,
    };
    let opts = SimOptions {
        cycles: args.cycles,
        seed: args.seed,
        log: args.log.clone(),
        config,
        camera: CameraSim {
            width: args.width,
            height: args.height,
            fps: args.fps,
            difficulty: args.difficulty,
        },
        fault: args.fault,
        verbose: args.verbose,
        bus: args.bus.clone(),
        skin_calibration: args.skin_calibration.clone(),
        calibrate: args.calibrate,
        background: match &args.background {
            None => SimBackground::None,
            Some(None) => SimBackground::Capture,
            Some(Some(p)) => SimBackground::File(p.clone()),
        },
        light_change_ms: args.light_change.map(|s| s.saturating_mul(1000)),
    };
    let started = std::time::Instant::now();
    let mut stdout = std::io::stdout();
    let report = run_sim(&opts, &mut stdout).context("simulation")?;
    println!("{}", report.summary);
    println!(
        "simulated {:.1} s in {:.1} s; log: {}",
        report.sim_ms as f64 / 1000.0,
        started.elapsed().as_secs_f64(),
        args.log.display()
    );
    let ok = report.summary.fault.is_none()
        && report.summary.mismatches() == 0
        && report.summary.cycles.len() == opts.cycles as usize;
    Ok(if ok {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::FAILURE
    })
}
