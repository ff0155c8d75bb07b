//! `hrc_station`: the native shell of hrc-inspect, as a library so that the binary and the
//! integration tests share every module.
//!
//! The shell does the I/O the core may not: the V4L2 camera ([`camera`]), the durable
//! inspection log ([`inspection_log`]), the station configuration ([`config`]), the
//! operator's skin calibration ([`calibrate`]), the reference frame of the empty scene
//! ([`background`]) and the synthetic operator of the simulation
//! ([`sim`]), the station run loop ([`station`]) and batch classification of image files
//! ([`classify`]), synthetic sample frames ([`samples`]), and the servo bus: serial
//! transport ([`serial`]), driver ([`driver`]), the simulated bus on a pty ([`simbus`]) and
//! `bus scan` ([`bus_cmd`]).

pub mod background;
pub mod bus_cmd;
pub mod calibrate;
pub mod camera;
pub mod classify;
pub mod config;
pub mod driver;
pub mod inspection_log;
pub mod model;
pub mod overlay;
pub mod samples;
pub mod serial;
pub mod serve;
pub mod sim;
pub mod simbus;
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
