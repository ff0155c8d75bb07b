//! The station: the run loop ([`run_loop()`]) and what it plugs together, a clock
//! ([`clock`]), a frame source ([`source`]) and the arm on a servo port ([`arm`], driven by
//! the planner through [`drive`]). `hrc-station run` plugs in the wall clock, the V4L2
//! camera and the U2D2 serial port ([`assemble`]); `hrc-station sim` plugs in simulated
//! time, the synthetic operator's frames and the simulated servo bus ([`crate::sim`]).
//! Everything else is the same code.

pub mod arm;
pub mod assemble;
pub mod clock;
pub mod drive;
pub mod report;
pub mod run_loop;
pub mod source;
pub mod stale;

use crate::camera::CameraError;
use crate::config::ConfigError;
use crate::log::LogError;
use crate::setup::errors::{BackgroundError, CalibrationError};
pub use arm::{ArmIds, DriverArm, LinkError, BUS_ATTEMPTS};
pub use assemble::{
    make_recognizer, open_arm, open_camera, run_station, stop_on_ctrl_c, RunOptions,
};
pub use clock::{Clock, SimClock, WallClock};
pub use drive::PlannerDriver;
use hrc_core::planner::LayoutError;
pub use report::{CycleReport, Summary};
pub use run_loop::{run_loop, LoopSetup};
pub use source::{CameraSource, FrameRef, FrameSource};

/// Why the station stopped or could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StationError {
    /// The camera failed.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// The inspection log failed.
    #[error(transparent)]
    Log(#[from] LogError),
    /// The configuration is unusable.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The recogniser's settings are out of range.
    #[error("recognizer.{0}")]
    Recognizer(#[from] hrc_core::recognizer::ConfigError),
    /// The layout does not fit the arm.
    #[error("layout: {0}")]
    Layout(#[from] LayoutError),
    /// The servo bus could not be found or opened.
    #[error("servo bus: {0}")]
    Bus(String),
    /// Servos missing or silent at start-up.
    #[error("{0}")]
    Servos(String),
    /// A frame source other than the camera failed.
    #[error("frame source: {0}")]
    Source(String),
    /// The skin calibration could not be taken or loaded.
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    /// The reference frame of the empty scene could not be taken, loaded or used.
    #[error(transparent)]
    Background(#[from] BackgroundError),
}
