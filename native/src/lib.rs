//! `hrc_station`: the native shell of hrc-inspect, as a library so that the binary and the
//! integration tests share every module.
//!
//! The shell does the I/O the core may not: the V4L2 camera ([`camera`]), the durable
//! inspection log ([`log`]), the station configuration ([`config`]), the set-up before a
//! run (the reference of the empty scene and the skin calibration: [`setup`]), the
//! simulation ([`sim`]), the station run loop ([`station`]), the subcommands ([`cli`]),
//! batch classification of image files ([`classify`]), synthetic sample frames
//! ([`samples`]), the servo bus ([`bus`]), the training page's server ([`serve`]) and
//! y4m video files ([`video`]).

pub mod assembly;
pub mod bus;
pub mod camera;
pub mod classify;
pub mod cli;
pub mod config;
pub mod error;
pub mod log;
pub mod model;
pub mod overlay;
pub mod parts;
pub mod samples;
pub mod serve;
pub mod setup;
pub mod sim;
pub mod startup;
pub mod station;
pub mod video;

/// Writes `bytes` to `path` through `path` + `.tmp` and a rename, so a file the station
/// reads at start (a skin calibration, a reference of the empty scene) is never left half
/// written.
///
/// # Errors
/// The OS error of the write or the rename.
pub fn write_replacing(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}
