//! `hrc-station`: the station binary. `main` only parses the command line and dispatches to
//! one module per subcommand; errors become `anyhow` reports here and nowhere deeper.

mod bus_cmd;
// The driver and transports are the station's servo API; the CLI reaches only part of it so
// far (the run loop and tests use the rest).
#[allow(dead_code)]
mod driver;
#[allow(dead_code)]
mod serial;
#[allow(dead_code)]
mod simbus;

use clap::{Parser, Subcommand};

/// The hrc-inspect station.
#[derive(Debug, Parser)]
#[command(name = "hrc-station", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Simulated XM430-W350 servos on a pseudo-terminal.
    SimBus(simbus::SimBusArgs),
    /// Servo bus tools (scan).
    Bus(bus_cmd::BusArgs),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::SimBus(args) => simbus::run(args),
        Command::Bus(args) => bus_cmd::run(args),
    }
}
