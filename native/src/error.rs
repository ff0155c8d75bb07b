//! What can go wrong, each with what to do about it: the station's own errors
//! ([`StationError`]) and those of the set-up before a run ([`BackgroundError`] for the
//! reference of the empty scene, [`CalibrationError`] for the skin calibration, both for the
//! arm's move to its present pose), with the words the station asks the user with.

use crate::bus::driver::DriverError;
use crate::bus::serial::PortError;
use crate::camera::CameraError;
use crate::config::StationConfigError;
use crate::log::LogError;
use hrc_core::image::skin::SkinModelError;
use hrc_core::planner::{Fault, LayoutError, Mode, Target};
use hrc_core::servo::control_table::xm430;
use hrc_core::servo::HardwareError;
use std::path::PathBuf;

/// What the integrator is asked to do while the reference is taken.
pub const EMPTY_SCENE_INSTRUCTION: &str =
    "keep hands and people out of the camera's view and nothing \
     moving in it, with the arm at its present pose and the light as it will be";

/// What to do about a reference that cannot be used.
pub(crate) const REFERENCE_FIX: &str =
    "take a new one with `hrc-station background` (arm at its present pose, \
     nothing in view), or remove `[camera] background` from station.toml (and --background) \
     to read frames without a reference";

/// What the operator is asked to do.
pub const PALM_INSTRUCTION: &str =
    "hold your open palm, fingers spread, toward the camera, ~40 cm away";

/// What to do about a calibration file that cannot be used.
pub(crate) const CALIBRATION_FIX: &str =
    "make one with `hrc-station calibrate`, or remove `[skin] calibration` from \
     station.toml (and --skin-calibration) to use the built-in skin model";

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
    Config(#[from] StationConfigError),
    /// The recogniser's settings are out of range.
    #[error("recognizer.{0}")]
    Recognizer(#[from] hrc_core::recognizer::ConfigError),
    /// The layout does not fit the arm.
    #[error("layout: {0}")]
    Layout(#[from] LayoutError),
    /// The servo bus could not be found or opened.
    #[error("servo bus: {0}")]
    Bus(#[from] PortError),
    /// Servos missing, silent or of another model at start-up.
    #[error(transparent)]
    Servos(#[from] ServoSetupError),
    /// The skin calibration could not be taken or loaded.
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    /// The reference frame of the empty scene could not be taken, loaded or used.
    #[error(transparent)]
    Background(#[from] BackgroundError),
}

/// Why the arm could not be connected at start-up, with what to check.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ServoSetupError {
    /// No servo answered at all.
    #[error(
        "no servo answered on {port}: is the 12 V supply on (the U2D2 does not power the \
         servos), the bus cable plugged in, and the baud rate right?"
    )]
    NoneAnswered {
        /// The port's name.
        port: String,
    },
    /// Some servos did not answer.
    #[error(
        "servos not answering on {port}: {}; answering: {}. Check each servo's cable and ID",
        missing.join(", "),
        if answering.is_empty() { "none".to_owned() } else { answering.join(", ") }
    )]
    Missing {
        /// The port's name.
        port: String,
        /// Each silent servo: its ID and what the bus said.
        missing: Vec<String>,
        /// Each servo that answered: its ID and firmware.
        answering: Vec<String>,
    },
    /// A servo of another model answered.
    #[error("{}; the station drives XM430-W350 servos (model {})", wrong.join(", "), xm430::MODEL)]
    WrongModel {
        /// Each such servo: its ID and model number.
        wrong: Vec<String>,
    },
    /// A mode could not be read or set.
    #[error("servo setup failed: {0}")]
    Setup(DriverError),
}

/// Why a reference could not be taken, loaded, saved or used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BackgroundError {
    /// The frames did not come in time.
    #[error(
        "only {got} of {needed} frames came within {:.1} s of the settle delay: is the \
         camera streaming? Try again",
        *timeout_ms as f64 / 1000.0
    )]
    NoFrames {
        /// Frames wanted.
        needed: u32,
        /// Frames read.
        got: u32,
        /// The time allowed, ms.
        timeout_ms: u64,
    },
    /// The frames changed size during the capture.
    #[error(
        "the camera's frames changed size during the capture ({}×{} then {}×{}); try again",
        first.0, first.1, now.0, now.1
    )]
    SizeChanged {
        /// The first frame's size.
        first: (u32, u32),
        /// The size of a later one.
        now: (u32, u32),
    },
    /// Something moved in the picture while the frames were taken.
    #[error(
        "the scene moved while the reference was taken: frame {frame} of {frames} differs \
         from the average in {:.1} % of the picture (at most {:.1} % allowed); {EMPTY_SCENE_INSTRUCTION}, \
         and try again",
        changed_percent,
        max_percent
    )]
    Moving {
        /// The frame (1-based) that differed most.
        frame: u32,
        /// Frames taken.
        frames: u32,
        /// Its share of changed blocks, %.
        changed_percent: f32,
        /// The share allowed, %.
        max_percent: f32,
    },
    /// The file could not be read.
    #[error("reference of the empty scene {}: {reason}; {REFERENCE_FIX}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        reason: std::io::Error,
    },
    /// The file is not a PNG the station can read.
    #[error(
        "reference of the empty scene {} is not a readable PNG image ({message}); {REFERENCE_FIX}",
        path.display()
    )]
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// The reference was taken at another frame size than the camera gives.
    #[error(
        "reference of the empty scene {} is {}×{}, the camera's frames are {}×{}; {REFERENCE_FIX} \
         (at the camera size station.toml asks for)",
        path.display(), found.0, found.1, expected.0, expected.1
    )]
    WrongSize {
        /// The file.
        path: PathBuf,
        /// Its size.
        found: (u32, u32),
        /// The camera's frame size.
        expected: (u32, u32),
    },
    /// The file could not be written.
    #[error("writing the reference of the empty scene {}: {reason}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        reason: std::io::Error,
    },
    /// The image could not be encoded.
    #[error("encoding the reference of the empty scene {} as PNG: {message}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// `--move-arm`: the planner stopped the arm on its way to `target` or while it held
    /// there (Hold Position: it stays where it stopped, torque on).
    #[error("{}", arm_stopped(*target, fault))]
    Arm {
        /// Where it was going or holding.
        target: Target,
        /// Why the planner stopped it.
        fault: Fault,
    },
    /// `--move-arm`: Ctrl-C stopped the arm (Hold Position, as in a run).
    #[error("{}", interrupted(*target, "background"))]
    Interrupted {
        /// Where it was going or holding.
        target: Target,
    },
    /// `--move-arm`: the planner did not take the move (it was stopped or faulted before).
    #[error("the planner did not take the move to {} (it is {mode:?})", place(*target))]
    NotTaken {
        /// Where to.
        target: Target,
        /// The planner's state.
        mode: Mode,
    },
}

/// Why the planner stopped the arm on its way to `target` or while it held there, and what
/// to do: the message of `--move-arm`'s arm faults, whichever command moved it.
pub(crate) fn arm_stopped(target: Target, fault: &Fault) -> String {
    format!(
        "the arm stopped going to or holding at {}: {}; it holds where it stopped (torque \
         on). {}",
        place(target),
        fault_text(fault),
        fault_fix(fault)
    )
}

/// Ctrl-C stopped the arm of `hrc-station {command} --move-arm`.
pub(crate) fn interrupted(target: Target, command: &str) -> String {
    format!(
        "interrupted (Ctrl-C) with the arm going to or holding at {}: it holds where it \
         stopped (torque on); run `hrc-station {command} --move-arm` again",
        place(target)
    )
}

/// A target as the integrator knows it from station.toml.
pub(crate) fn place(target: Target) -> String {
    match target {
        Target::Present => "its present pose (layout.present)".to_owned(),
        Target::Home => "home (layout.home)".to_owned(),
        other => format!("{other:?}"),
    }
}

/// What stopped the arm.
pub(crate) fn fault_text(fault: &Fault) -> String {
    match fault {
        Fault::ServoAlert {
            hardware_error,
            alert,
        } => {
            let servos: Vec<String> = hardware_error
                .iter()
                .enumerate()
                .filter(|(_, e)| **e != 0)
                .map(|(i, e)| {
                    let name = if i < 4 {
                        format!("joint {}", i + 1)
                    } else {
                        "the gripper".to_owned()
                    };
                    format!("{name}: hardware error {}", HardwareError(*e))
                })
                .collect();
            if servos.is_empty() {
                format!("servo alert (alert bit {alert})")
            } else {
                format!("servo alert, {}", servos.join(", "))
            }
        }
        Fault::BusLost => "the servo bus stopped answering".to_owned(),
        Fault::StatusTimeout => "no servo status came in time".to_owned(),
        Fault::MotionTimeout { target } => format!(
            "it had not arrived at {} (still, within the arrive tolerance) by the end of \
             the planned move and its margin",
            place(*target)
        ),
        Fault::Plan { target, error } => {
            format!("the move to {} cannot be planned: {error}", place(*target))
        }
        Fault::EStop => "a command was refused or the e-stop pressed".to_owned(),
        other => format!("{other:?}"),
    }
}

/// What to do about it.
pub(crate) fn fault_fix(fault: &Fault) -> &'static str {
    match fault {
        Fault::ServoAlert { .. } => {
            "Find and remove the cause (something blocking the arm, a load too heavy, a hot \
             servo, the supply voltage), switch the 12 V supply off and on to clear the \
             alert, and run again"
        }
        Fault::BusLost | Fault::StatusTimeout => {
            "Check the U2D2's USB cable, the servo bus cable and the 12 V supply, and run \
             again"
        }
        Fault::MotionTimeout { .. } => {
            "Check that nothing blocks the arm and that the servos are not overloaded, and \
             run again"
        }
        Fault::Plan { .. } => "Check layout.present and layout.home in station.toml",
        _ => "See the message above, and run again",
    }
}

/// Why a calibration could not be taken, loaded or saved.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// No open palm was held long enough before the time ran out.
    #[error(
        "no open palm held for {needed} frames in a row within {:.1} s ({frames} frames read, \
         at most {longest} in a row{}): {PALM_INSTRUCTION}, in even light, and try again",
        *timeout_ms as f64 / 1000.0,
        advice(*refused, *refused_unbalanced, *against_reference)
    )]
    TimedOut {
        /// Frames in a row that were needed.
        needed: u32,
        /// The time allowed, ms.
        timeout_ms: u64,
        /// Frames read.
        frames: u32,
        /// The longest run of open-palm frames.
        longest: u32,
        /// Times the palm square held too few skin-like pixels.
        refused: u32,
        /// Of those, the times the palm had been seen only with the white balance off.
        refused_unbalanced: u32,
        /// Whether the frames were read against a reference of the empty scene.
        against_reference: bool,
    },
    /// The file could not be read.
    #[error("skin calibration {}: {reason}; {CALIBRATION_FIX}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        reason: std::io::Error,
    },
    /// The file is not a calibration.
    #[error("skin calibration {} is not a calibration file ({message}); {CALIBRATION_FIX}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// serde_json's message, with line and column.
        message: String,
    },
    /// The file is of another format version.
    #[error(
        "skin calibration {} has version {found}, this build reads version {expected}; {CALIBRATION_FIX}",
        path.display()
    )]
    Version {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
        /// [`hrc_core::recognizer::CALIBRATION_VERSION`].
        expected: u32,
    },
    /// The model in the file cannot be used.
    #[error("skin calibration {}: {error}; {CALIBRATION_FIX}", path.display())]
    BadModel {
        /// The file.
        path: PathBuf,
        /// What is wrong with the model.
        error: SkinModelError,
    },
    /// The file could not be written.
    #[error("writing the skin calibration {}: {reason}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        reason: std::io::Error,
    },
    /// `--move-arm`: the planner stopped the arm on its way to `target` or while it held
    /// there (Hold Position: it stays where it stopped, torque on).
    #[error("{}", arm_stopped(*target, fault))]
    Arm {
        /// Where it was going or holding.
        target: Target,
        /// Why the planner stopped it.
        fault: Fault,
    },
    /// `--move-arm`: Ctrl-C stopped the arm (Hold Position, as in a run).
    #[error("{}", interrupted(*target, "calibrate"))]
    Interrupted {
        /// Where it was going or holding.
        target: Target,
    },
}

/// The arm's stops during `calibrate --move-arm` as this command's errors, so that the
/// message says to run `calibrate` again; everything else as it is.
pub(crate) fn arm_error(e: StationError) -> StationError {
    match e {
        StationError::Background(BackgroundError::Arm { target, fault }) => {
            CalibrationError::Arm { target, fault }.into()
        }
        StationError::Background(BackgroundError::Interrupted { target }) => {
            CalibrationError::Interrupted { target }.into()
        }
        other => other,
    }
}

/// What the time-out message adds: the refusals, and what a reference would change.
pub(crate) fn advice(refused: u32, unbalanced: u32, against_reference: bool) -> String {
    match (refused, unbalanced) {
        (0, _) if !against_reference => "; without a reference of the empty scene a wall, \
             door or shirt of skin colour can hide the hand: take one with `hrc-station \
             background` and calibrate against it (--background)"
            .to_owned(),
        (0, _) => String::new(),
        (_, 0) => format!("; {refused} times the palm held too few skin-coloured pixels"),
        _ => format!(
            "; {refused} times the palm held too few skin-coloured pixels, {unbalanced} of \
             them seen only with the white balance off (a room of one warm colour turns a \
             pale hand cyan): take a reference of the empty scene first with `hrc-station \
             background`, then calibrate against it (--background), where the palm is \
             sampled whatever its colour"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_fault_says_what_to_do() {
        let target = Target::Present;
        for fault in [
            Fault::MotionTimeout { target },
            Fault::StatusTimeout,
            Fault::EStop,
            Fault::ServoAlert {
                hardware_error: [0, 0, 0, 0, 0x04],
                alert: true,
            },
        ] {
            let msg = BackgroundError::Arm {
                target,
                fault: fault.clone(),
            }
            .to_string();
            assert!(msg.contains("layout.present"), "{msg}");
            assert!(msg.contains("run again"), "{msg}");
            assert!(msg.contains("holds where it stopped"), "{msg}");
        }
        let msg = BackgroundError::Arm {
            target,
            fault: Fault::MotionTimeout { target },
        }
        .to_string();
        assert!(msg.contains("had not arrived"), "{msg}");
        let msg = BackgroundError::Arm {
            target,
            fault: Fault::ServoAlert {
                hardware_error: [0, 0, 0, 0, 0x04],
                alert: true,
            },
        }
        .to_string();
        assert!(
            msg.contains("the gripper: hardware error 0x04 (overheating)"),
            "{msg}"
        );
    }
}
