//! The station: the run loop ([`run_loop()`]) and what it plugs together, a clock
//! ([`clock`]), a frame source ([`source`]) and the arm on a servo port ([`arm`], driven by
//! the planner through [`drive`]). `hrc-station run` plugs in the wall clock, the V4L2
//! camera and the U2D2 serial port ([`crate::startup`]); `hrc-station sim` plugs in simulated
//! time, the synthetic operator's frames and the simulated servo bus ([`crate::sim`]).
//! Everything else is the same code.

pub mod arm;
pub mod clock;
pub mod drive;
pub mod report;
pub mod run_loop;
pub mod source;
pub mod stale;

pub use crate::error::StationError;
pub use arm::{DriverArm, LinkError, BUS_ATTEMPTS};
pub use clock::{Clock, SimClock, WallClock};
pub use drive::PlannerDriver;
pub use report::{CycleReport, Summary};
pub use run_loop::{run_loop, LoopSetup};
pub use source::{CameraSource, FrameRef, FrameSource};
