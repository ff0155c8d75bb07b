//! `hrc_station`: the native shell of hrc-inspect, as a library so that the binary and the
//! integration tests share every module.
//!
//! The shell does the I/O the core may not: the V4L2 camera ([`camera`]), the durable
//! inspection log ([`inspection_log`]) and the station configuration ([`config`]).

pub mod camera;
pub mod config;
pub mod inspection_log;
