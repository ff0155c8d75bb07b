//! `hrc-station`: the station binary. `main` only parses the command line and dispatches to
//! one module per subcommand (all in the `hrc_station` library); errors become `anyhow`
//! reports here and nowhere deeper.

use clap::{Parser, Subcommand};
use hrc_station::{bus, classify, cli, samples, serve, station};
use std::process::ExitCode;

/// The hrc-inspect station.
#[derive(Debug, Parser)]
#[command(name = "hrc-station", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The station: V4L2 camera, servos on the U2D2, durable inspection log.
    Run(station::RunArgs),
    /// Fit the skin model to the operator's open palm on the V4L2 camera; writes a file
    /// `run` and `sim` load.
    Calibrate(cli::calibrate::CalibrateArgs),
    /// Take the reference frame of the empty scene on the V4L2 camera (arm at its present
    /// pose, nothing in view); writes a PNG `run` and `sim` load.
    Background(cli::background::BackgroundArgs),
    /// The whole inspection cycle with no hardware: simulated servos, synthetic operator.
    Sim(cli::sim::SimArgs),
    /// Recognise the hand pose in image files (PNG/JPEG) or directories of them.
    Classify(classify::Args),
    /// Write synthetic frames of the 14 poses with a labels CSV.
    Samples(samples::Args),
    /// Simulated XM430-W350 servos on a pseudo-terminal.
    SimBus(bus::sim_pty::SimBusArgs),
    /// Servo bus tools (scan).
    Bus(bus::scan::BusArgs),
    /// Serve the training page (www/) on 127.0.0.1.
    Serve(serve::Args),
    /// Render a pose sequence as a y4m video (Chromium's fake camera).
    Video(serve::video::Args),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Run(args) => station::cli_run(args),
        Command::Calibrate(args) => cli::calibrate::run(args),
        Command::Background(args) => cli::background::run(args),
        Command::Sim(args) => cli::sim::run(args),
        Command::Classify(args) => classify::run(args),
        Command::Samples(args) => samples::run(args),
        Command::SimBus(args) => bus::sim_pty::run(args).map(|()| ExitCode::SUCCESS),
        Command::Bus(args) => bus::scan::run(args).map(|()| ExitCode::SUCCESS),
        Command::Serve(args) => serve::run(args).map(|()| ExitCode::SUCCESS),
        Command::Video(args) => serve::video::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
