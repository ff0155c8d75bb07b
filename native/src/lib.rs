//! `hrc_station`: the native shell of hrc-inspect, as a library so that the binary and the
//! integration tests share every module.
//!
//! The shell does the I/O the core may not: the V4L2 camera ([`camera`]), the durable
//! inspection log ([`inspection_log`]), the station configuration ([`config`]) and the
//! synthetic operator of the simulation ([`sim`]), the station run loop ([`station`]) and batch
//! classification of image files ([`classify`]). The servo driver, its transports and the
//! bus tools are [`driver`], [`serial`], [`simbus`] and [`bus_cmd`]; [`samples`] writes
//! synthetic frames.

pub mod bus_cmd;
pub mod camera;
pub mod classify;
pub mod config;
// The driver and transports are the station's servo API; not every part is used yet.
#[allow(dead_code)]
pub mod driver;
pub mod inspection_log;
pub mod overlay;
pub mod samples;
#[allow(dead_code)]
pub mod serial;
pub mod sim;
#[allow(dead_code)]
pub mod simbus;
pub mod station;
