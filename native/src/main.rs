//! `hrc-station`: the station binary. One module per subcommand; this file only dispatches.

use clap::{Parser, Subcommand};
use hrc_station::classify;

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
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Classify(args) => classify::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
