//! Setting the station up before a run: the reference frame of the empty scene
//! ([`reference`](mod@reference), saved by [`reference_file`]) and the operator's skin calibration
//! ([`palm`], saved by [`palm_file`]), each taken with the camera where it will be when the
//! operator answers: with the arm at its present pose, brought there by the one arm-moving
//! sequence ([`arm`]).

pub mod arm;
pub mod palm;
pub mod palm_file;
pub mod reference;
pub mod reference_file;

#[cfg(test)]
mod at_present_tests;
#[cfg(test)]
pub(crate) mod testing;
