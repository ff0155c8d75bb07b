//! `hrc-station`: the station binary. `main` only parses the command line and dispatches to
//! one module per subcommand; errors become `anyhow` reports here and nowhere deeper.

mod bus_cmd;
mod classify;
// The driver and transports are the station's servo API; the CLI reaches only part of it so
// far (the run loop and tests use the rest).
#[allow(dead_code)]
mod driver;
mod overlay;
mod samples;
#[allow(dead_code)]
mod serial;
#[allow(dead_code)]
mod simbus;

use clap::{Parser, Subcommand};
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
    /// Recognise the hand pose in image files (PNG/JPEG) or directories of them.
    Classify(classify::Args),
    /// Write synthetic frames of the 14 poses with a labels CSV.
    Samples(samples::Args),
    /// Simulated XM430-W350 servos on a pseudo-terminal.
    SimBus(simbus::SimBusArgs),
    /// Servo bus tools (scan).
    Bus(bus_cmd::BusArgs),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Classify(args) => classify::run(args),
        Command::Samples(args) => samples::run(args),
        Command::SimBus(args) => simbus::run(args).map(|()| ExitCode::SUCCESS),
        Command::Bus(args) => bus_cmd::run(args).map(|()| ExitCode::SUCCESS),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
