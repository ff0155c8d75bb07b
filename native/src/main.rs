//! `hrc-station`: the station binary. One module per subcommand; this file only dispatches.

mod classify;
mod overlay;
mod samples;

use clap::{Parser, Subcommand};

/// The hrc-inspect station.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Recognise the hand pose in image files (PNG/JPEG) or directories of them.
    Classify(classify::Args),
    /// Write synthetic frames of the 14 poses with a labels CSV.
    Samples(samples::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Classify(args) => classify::run(args),
        Command::Samples(args) => samples::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
