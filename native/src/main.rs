//! `hrc-station`: the station binary. `main` only parses the command line and dispatches to
//! one module per subcommand (`hrc_station::cli`); errors become `anyhow` reports here and
//! nowhere deeper.

use clap::{Parser, Subcommand};
use hrc_station::cli;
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
    Run(cli::run::RunArgs),
    /// Fit the skin model to the operator's open palm on the V4L2 camera; writes a file
    /// `run` and `sim` load.
    Calibrate(cli::calibrate::CalibrateArgs),
    /// Take the reference frame of the empty scene on the V4L2 camera (arm at its present
    /// pose, nothing in view); writes a PNG `run` and `sim` load.
    Background(cli::background::BackgroundArgs),
    /// The whole inspection cycle with no hardware: simulated servos, synthetic operator.
    Sim(cli::sim::SimArgs),
    /// Recognise the hand pose in image files (PNG/JPEG) or directories of them.
    Classify(cli::classify::Args),
    /// Time one forward pass of a landmark model (.hrcnn) on a fixed input.
    NnBench(cli::nn_bench::Args),
    /// Write synthetic frames of the 14 poses with a labels CSV.
    Samples(cli::samples::Args),
    /// Simulated XM430-W350 servos on a pseudo-terminal.
    SimBus(cli::sim_bus::SimBusArgs),
    /// Servo bus tools (scan).
    Bus(cli::bus::BusArgs),
    /// Serve the training page (www/) on 127.0.0.1.
    Serve(cli::serve::Args),
    /// Render a pose sequence as a y4m video (Chromium's fake camera).
    Video(cli::video::Args),
    /// Assembly parts: render templates (`templates`), find parts in images (`detect`).
    Parts(cli::parts::Args),
    /// Assembly understanding: synthetic table scenes (`render`).
    Assembly(cli::assembly::Args),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Run(args) => cli::run::run(args),
        Command::Calibrate(args) => cli::calibrate::run(args),
        Command::Background(args) => cli::background::run(args),
        Command::Sim(args) => cli::sim::run(args),
        Command::Classify(args) => cli::classify::run(args),
        Command::NnBench(args) => cli::nn_bench::run(args),
        Command::Samples(args) => cli::samples::run(args),
        Command::SimBus(args) => cli::sim_bus::run(args).map(|()| ExitCode::SUCCESS),
        Command::Bus(args) => cli::bus::run(args).map(|()| ExitCode::SUCCESS),
        Command::Serve(args) => cli::serve::run(args).map(|()| ExitCode::SUCCESS),
        Command::Video(args) => cli::video::run(args),
        Command::Assembly(args) => cli::assembly::run(args),
        Command::Parts(args) => cli::parts::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
