//! The JSON face of the core that both the C ABI and the wasm-bindgen API wrap: frame
//! processing, the two-pose protocol driven by JSON inputs, the servo packets of arm
//! commands, and the error objects returned for bad input. Everything here is plain Rust, so
//! the parity tests can build the same values natively.

use hrc_core::arm::{
    command_writes, hold_position_write, ArmIds, ArmLimits, CommandRefused, CommandWrites,
};
use hrc_core::assembly::understand::UnderstandError;
use hrc_core::image::skin::SkinModelError;
use hrc_core::image::{ImageView, PixelFormat, ViewError};
use hrc_core::parts::camera::CalibrationError;
use hrc_core::parts::detect::{BuiltInError, Detection, DetectorConfig, PartDetector, PartLibrary};
use hrc_core::parts::scene::PartMeshes;
use hrc_core::planner::ArmCommand;
use hrc_core::pose::{DecisionThresholds, Pose};
use hrc_core::protocol::{prompt_text, Event, Phase, ProtocolConfig, Reading, TwoPose};
use hrc_core::recognizer::{
    decode_calibration, CalibrationFileError, LandmarkNet, LandmarkNetError, Observation,
    Recognizer,
};
pub use hrc_core::recognizer::{SavedCalibration, CALIBRATION_VERSION};
use hrc_core::servo::EncodeError;
use hrc_core::time::Millis;
use hrc_core::training::{PoseScore, Progress, TrainingError, TrainingSession};
use serde::{Deserialize, Serialize};

use crate::assembly::AssemblySession;
use crate::parts::{detect_parts, library_summary, load_library, scene_bytes, PartsLoadInput};

/// Format code of [`PixelFormat::Rgb8`] in the C ABI.
pub const FORMAT_RGB8: u32 = 0;
/// Format code of [`PixelFormat::Rgba8`] in the C ABI.
pub const FORMAT_RGBA8: u32 = 1;
/// Format code of [`PixelFormat::Bgra8`] in the C ABI.
pub const FORMAT_BGRA8: u32 = 2;
/// Format code of [`PixelFormat::Yuyv`] in the C ABI.
pub const FORMAT_YUYV: u32 = 3;

/// The pixel format for a C ABI format code, if the code is known.
#[must_use]
pub fn format_from_code(code: u32) -> Option<PixelFormat> {
    match code {
        FORMAT_RGB8 => Some(PixelFormat::Rgb8),
        FORMAT_RGBA8 => Some(PixelFormat::Rgba8),
        FORMAT_BGRA8 => Some(PixelFormat::Bgra8),
        FORMAT_YUYV => Some(PixelFormat::Yuyv),
        _ => None,
    }
}

/// Why a call could not run; serialised as [`ErrorReport`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum CallError {
    /// The format code is not one of the `FORMAT_*` constants.
    UnknownFormat {
        /// The code given.
        code: u32,
    },
    /// The frame's sizes do not fit its buffer.
    View(ViewError),
    /// The input bytes are not a valid JSON input.
    BadJson(String),
    /// The input pointer was null while its length was not zero.
    NullInput {
        /// The length given.
        len: u32,
    },
    /// The host re-entered the module while a call was running.
    Busy,
    /// A saved calibration is of another format version.
    CalibrationVersion {
        /// The version in the data.
        found: u32,
        /// [`CALIBRATION_VERSION`].
        expected: u32,
    },
    /// A saved calibration holds a model that cannot be used.
    BadCalibration(SkinModelError),
    /// Saved training scores could not be loaded.
    Training(TrainingError),
    /// Not one of the 14 pose labels.
    UnknownPose(String),
    /// The bytes are not a hand landmark model (`hand_landmark_*.hrcnn`).
    Model(LandmarkNetError),
    /// The core refuses to turn an arm command into servo writes.
    ArmRefused(CommandRefused),
    /// An arm command's packet cannot be encoded (a servo ID outside 0..=252).
    Encode(EncodeError),
    /// Not the name of a built-in part.
    UnknownPart(String),
    /// A template spec outside what the module renders (see [`crate::parts::PartsLoadInput`]).
    BadSpec(String),
    /// The built-in parts gave no library.
    Library(BuiltInError),
    /// `hrc_parts_detect` before a library was loaded with `hrc_parts_load`.
    NoLibrary,
    /// A camera calibration that fails its checks.
    BadCamera(CalibrationError),
    /// An assembly parameter file that does not parse or fails its checks.
    BadParams(String),
    /// Not `hand`, `parts` or `both`.
    UnknownFeatures(String),
    /// The parameters lack a model the features need.
    Understand(UnderstandError),
    /// The features need the hand, and no landmark model is loaded.
    NoHandModel,
    /// An assembly call before `hrc_assembly_new`.
    NoAssembly,
    /// A synthetic scene size outside what the module renders.
    BadSize {
        /// The width asked for.
        width: u32,
        /// The height asked for.
        height: u32,
    },
}

impl CallError {
    /// A short machine-readable kind.
    #[must_use]
    pub fn kind(&self) -> &'static str {
        match self {
            CallError::UnknownFormat { .. } => "unknown_format",
            CallError::View(_) => "bad_frame",
            CallError::BadJson(_) => "bad_json",
            CallError::NullInput { .. } => "null_input",
            CallError::Busy => "busy",
            CallError::CalibrationVersion { .. } => "calibration_version",
            CallError::BadCalibration(_) => "bad_calibration",
            CallError::Training(_) => "bad_training_state",
            CallError::UnknownPose(_) => "unknown_pose",
            CallError::Model(_) => "bad_model",
            CallError::ArmRefused(_) => "refused",
            CallError::Encode(_) => "encode",
            CallError::UnknownPart(_) => "unknown_part",
            CallError::BadSpec(_) => "bad_spec",
            CallError::Library(_) => "empty_library",
            CallError::NoLibrary => "no_library",
            CallError::BadCamera(_) => "bad_camera",
            CallError::BadSize { .. } => "bad_size",
            CallError::BadParams(_) => "bad_params",
            CallError::UnknownFeatures(_) => "unknown_features",
            CallError::Understand(_) => "missing_model",
            CallError::NoHandModel => "no_hand_model",
            CallError::NoAssembly => "no_assembly",
        }
    }

    /// A sentence for a person.
    #[must_use]
    pub fn message(&self) -> String {
        match self {
            CallError::UnknownFormat { code } => format!(
                "unknown pixel format code {code}; expected {FORMAT_RGB8} (RGB), {FORMAT_RGBA8} (RGBA), \
                 {FORMAT_BGRA8} (BGRA) or {FORMAT_YUYV} (YUYV)"
            ),
            CallError::View(e) => e.to_string(),
            CallError::BadJson(e) => format!("input is not a valid JSON input: {e}"),
            CallError::NullInput { len } => {
                format!("input pointer is null but its length is {len}")
            }
            CallError::Busy => String::from("the module is already running a call"),
            CallError::CalibrationVersion { found, expected } => format!(
                "the saved calibration has version {found}; this build reads version {expected}"
            ),
            CallError::BadCalibration(e) => format!("the saved calibration is unusable: {e}"),
            CallError::Training(e) => e.to_string(),
            CallError::UnknownPose(l) => {
                format!("{l:?} is not a pose label; expected RA … RE or 1 … 9")
            }
            CallError::Model(e) => e.to_string(),
            CallError::ArmRefused(e) => e.to_string(),
            CallError::Encode(e) => format!("cannot encode the servo packet: {e}; check the IDs"),
            CallError::UnknownPart(name) => format!(
                "unknown part {name:?}; the built-in parts are gear, shaft, base"
            ),
            CallError::BadSpec(why) => format!("the template spec is refused: {why}"),
            CallError::Library(e) => e.to_string(),
            CallError::NoLibrary => {
                String::from("no parts library is loaded; call hrc_parts_load first")
            }
            CallError::BadCamera(e) => e.to_string(),
            CallError::BadParams(why) => format!("the assembly parameters are refused: {why}"),
            CallError::UnknownFeatures(name) => {
                format!("unknown features {name:?}; expected hand, parts or both")
            }
            CallError::Understand(e) => e.to_string(),
            CallError::NoHandModel => String::from(
                "the features use the hand, and no hand landmark model is loaded; load one \
                 or use the features \"parts\"",
            ),
            CallError::NoAssembly => {
                String::from("no assembly session; call hrc_assembly_new first")
            }
            CallError::BadSize { width, height } => format!(
                "a synthetic table scene of {width}×{height} is refused; width and height \
                 must be 16 … {max} with at most {px} pixels",
                max = crate::parts::MAX_SCENE_SIDE,
                px = crate::parts::MAX_SCENE_PIXELS
            ),
        }
    }

    /// The JSON error object the C ABI returns.
    #[must_use]
    pub fn report(&self) -> ErrorReport {
        ErrorReport {
            error: ErrorBody {
                kind: String::from(self.kind()),
                message: self.message(),
            },
        }
    }
}

impl core::fmt::Display for CallError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.message())
    }
}

impl std::error::Error for CallError {}

/// `{"error": {"kind": ..., "message": ...}}`: what the C ABI returns instead of a result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorReport {
    /// The error.
    pub error: ErrorBody,
}

/// The body of an [`ErrorReport`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorBody {
    /// See [`CallError::kind`].
    pub kind: String,
    /// See [`CallError::message`].
    pub message: String,
}

/// Runs `recognizer` on a packed frame (stride = width × bytes per pixel).
pub fn process_frame<'r>(
    recognizer: &'r mut Recognizer,
    data: &[u8],
    width: u32,
    height: u32,
    format: u32,
) -> Result<&'r Observation, CallError> {
    Ok(recognizer.process(&packed_view(data, width, height, format)?))
}

/// A packed frame (stride = width × bytes per pixel) of format code `format` as a view.
pub(crate) fn packed_view(
    data: &[u8],
    width: u32,
    height: u32,
    format: u32,
) -> Result<ImageView<'_>, CallError> {
    let format = format_from_code(format).ok_or(CallError::UnknownFormat { code: format })?;
    ImageView::packed(data, width, height, format).map_err(CallError::View)
}

/// Takes a packed frame (same formats and checks as [`process_frame`]) as `recognizer`'s
/// reference of the empty scene (see [`Recognizer::set_background`]). A bad frame leaves
/// the reference as it was (set or not) and says why.
pub fn set_background_frame(
    recognizer: &mut Recognizer,
    data: &[u8],
    width: u32,
    height: u32,
    format: u32,
) -> Result<(), CallError> {
    recognizer.set_background(&packed_view(data, width, height, format)?);
    Ok(())
}

/// Installs the landmark model `bytes` (a `hand_landmark_*.hrcnn` file) as `recognizer`'s
/// learned second stage; bad bytes leave the recogniser as it was and say why.
pub fn load_landmark_model(recognizer: &mut Recognizer, bytes: &[u8]) -> Result<(), CallError> {
    let net = LandmarkNet::from_bytes(bytes).map_err(CallError::Model)?;
    recognizer.set_landmark_net(Some(net));
    Ok(())
}

/// The recogniser's calibration as [`SavedCalibration`] JSON, `None` when not calibrated.
#[must_use]
pub fn export_calibration(recognizer: &Recognizer) -> Option<String> {
    serde_json::to_string(&SavedCalibration::new(recognizer.calibration()?)).ok()
}

/// Loads a calibration written by [`export_calibration`]; bad data leaves the recogniser's
/// calibration unchanged and says why.
pub fn load_calibration(recognizer: &mut Recognizer, json: &[u8]) -> Result<(), CallError> {
    let model = decode_calibration(json).map_err(|e| match e {
        CalibrationFileError::Version { found, expected } => {
            CallError::CalibrationVersion { found, expected }
        }
        CalibrationFileError::Model(e) => CallError::BadCalibration(e),
        CalibrationFileError::Malformed(m) => CallError::BadJson(m),
        other => CallError::BadJson(other.to_string()),
    })?;
    recognizer
        .load_calibration(model)
        .map_err(CallError::BadCalibration)
}

/// One row of the decision table: a segment count and thumb flag, and the pose each side
/// of its θmax threshold (the same pose both sides when the row has no threshold).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecisionRow {
    /// Finger segments.
    pub segments: usize,
    /// Whether one of them is the thumb.
    pub thumb: bool,
    /// The θmax threshold, degrees, when the row has one.
    pub threshold_deg: Option<f32>,
    /// The pose for θmax above the threshold.
    pub above: Pose,
    /// The pose for θmax at or below it.
    pub at_or_below: Pose,
}

/// The decision table the page explains readings with: the thresholds and, derived from
/// [`DecisionThresholds::decide`] itself, every row that gives a pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecisionTable {
    /// The recogniser's thresholds.
    pub thresholds: DecisionThresholds,
    /// Rows for 1 … 5 segments, without and with the thumb.
    pub rows: Vec<DecisionRow>,
}

/// [`DecisionTable`] of `thresholds`: each row probed at θmax −∞ and +∞, so the table
/// cannot drift from the decision the recogniser makes.
#[must_use]
pub fn decision_table(thresholds: &DecisionThresholds) -> DecisionTable {
    let mut rows = Vec::new();
    for segments in 1..=5 {
        for thumb in [false, true] {
            let low = thresholds.decide(segments, thumb, f32::NEG_INFINITY);
            let high = thresholds.decide(segments, thumb, f32::INFINITY);
            if let (Some(at_or_below), Some(above)) = (low.pose, high.pose) {
                rows.push(DecisionRow {
                    segments,
                    thumb,
                    threshold_deg: low.threshold_deg,
                    above,
                    at_or_below,
                });
            }
        }
    }
    DecisionTable {
        thresholds: *thresholds,
        rows,
    }
}

/// One pose's practice score as the page shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreRow {
    /// The pose.
    pub pose: Pose,
    /// Finished attempts.
    pub attempts: u32,
    /// Confirmed attempts.
    pub correct: u32,
    /// Best time-to-correct, ms.
    pub best_ms: Option<u64>,
    /// Mean time-to-correct, ms.
    pub mean_ms: Option<u64>,
}

/// The scores of all 14 poses, in table order.
#[must_use]
pub fn score_rows(training: &TrainingSession) -> Vec<ScoreRow> {
    Pose::ALL
        .iter()
        .zip(training.scores().iter())
        .map(|(&pose, s): (&Pose, &PoseScore)| ScoreRow {
            pose,
            attempts: s.attempts,
            correct: s.correct,
            best_ms: s.best_ms,
            mean_ms: s.mean_ms(),
        })
        .collect()
}

/// The pose with `label`.
pub fn pose_of(label: &str) -> Result<Pose, CallError> {
    Pose::from_label(label).ok_or_else(|| CallError::UnknownPose(String::from(label)))
}

/// One input to the two-pose protocol, as JSON: `{"op": "start", "now": 0}`,
/// `{"op": "frame", "now": 40, "reading": {"Pose": "RA"}, "confidence": 0.9}`,
/// `{"op": "observed", "now": 80}`, `{"op": "timeout", "now": 15000}`, `{"op": "reset"}`,
/// `{"op": "configure", "config": {...}}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
#[non_exhaustive]
pub enum ProtocolInput {
    /// Replace the protocol with a fresh one using `config` (idle until `start`).
    Configure {
        /// The new configuration; missing fields take their defaults.
        config: ProtocolConfig,
    },
    /// Begin (or restart) an answer.
    Start {
        /// Host time.
        now: Millis,
    },
    /// One camera frame's reading.
    Frame {
        /// Host time.
        now: Millis,
        /// What the recogniser saw.
        reading: Reading,
        /// The recogniser's confidence, 0 … 1.
        confidence: f32,
    },
    /// One camera frame: the reading and confidence of the last processed frame.
    Observed {
        /// Host time.
        now: Millis,
    },
    /// Time passes with no frame.
    Timeout {
        /// Host time.
        now: Millis,
    },
    /// Abandon the answer in progress.
    Reset,
}

/// What one protocol step produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProtocolOutput {
    /// The events emitted by this step, in order.
    pub events: Vec<Event>,
    /// [`prompt_text`] of each event, for display.
    pub texts: Vec<String>,
    /// The phase being asked after this step.
    pub phase: Option<Phase>,
    /// When to send a `timeout` input next, if an answer is in progress.
    pub next_timeout: Option<Millis>,
    /// Whether the answer ended (result or unresolved).
    pub done: bool,
}

/// Input of the arm-packet call, as JSON: `{"commands": ["TorqueOn", {"MoveJoints": {"goal":
/// [0.0, -1.0, 0.7, 0.3], "profile_velocity": [..], "profile_acceleration": [..],
/// "duration_ms": 1300}}, {"Gripper": {"opening_mm": 60.0, "ticks": 2559}}, "HoldPosition",
/// "TorqueOff"]}` (the planner's own [`ArmCommand`] serde form), with optional `ids` (default
/// 11–14 and 15), `limits` (default [`ArmLimits`]) and `present_ticks`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmInput {
    /// The arm's servo IDs.
    #[serde(default)]
    pub ids: ArmIds,
    /// The joint limits goals are checked against.
    #[serde(default)]
    pub limits: ArmLimits,
    /// Present Position of the five servos (joints first), as the read a `HoldPosition`
    /// makes would return; without it a hold gives only its read request.
    #[serde(default)]
    pub present_ticks: Option<[i32; 5]>,
    /// The commands, in order.
    pub commands: Vec<ArmCommand>,
}

/// What one arm command puts on the bus.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmPackets {
    /// Instruction packets in sending order, as hex (`"FF FF FD 00 …"`); for a `HoldPosition`
    /// the Present Position read comes first.
    pub packets: Vec<String>,
    /// Why nothing is sent (kind `refused` or `encode`); `packets` is then empty.
    pub error: Option<ErrorBody>,
}

/// The packets of every command of an [`ArmInput`], in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmOutput {
    /// One entry per command.
    pub commands: Vec<ArmPackets>,
}

/// The instruction packets the station sends for each command of `input` (the core's
/// [`command_writes`], encoded).
#[must_use]
pub fn arm_packets(input: &ArmInput) -> ArmOutput {
    let commands = input
        .commands
        .iter()
        .map(|cmd| match command_packets(cmd, input) {
            Ok(packets) => ArmPackets {
                packets: packets.iter().map(|p| hex(p)).collect(),
                error: None,
            },
            Err(e) => ArmPackets {
                packets: Vec::new(),
                error: Some(e.report().error),
            },
        })
        .collect();
    ArmOutput { commands }
}

fn command_packets(cmd: &ArmCommand, input: &ArmInput) -> Result<Vec<Vec<u8>>, CallError> {
    let plan = command_writes(cmd, input.ids, &input.limits).map_err(CallError::ArmRefused)?;
    let mut packets = Vec::new();
    let writes = match plan {
        CommandWrites::Write(writes) => writes,
        CommandWrites::ReadThenHold(read) => {
            packets.push(read.to_packet().map_err(CallError::Encode)?);
            input
                .present_ticks
                .map(|t| hold_position_write(input.ids, t))
                .into_iter()
                .collect()
        }
    };
    for w in &writes {
        packets.push(w.to_packet().map_err(CallError::Encode)?);
    }
    Ok(packets)
}

/// `bytes` as upper-case hex pairs separated by spaces, as robot.md prints packets.
fn hex(bytes: &[u8]) -> String {
    use core::fmt::Write as _;
    let mut s = String::with_capacity(bytes.len() * 3);
    for (i, b) in bytes.iter().enumerate() {
        let sep = if i == 0 { "" } else { " " };
        // Writing into a String cannot fail.
        let _ = write!(s, "{sep}{b:02X}");
    }
    s
}

/// Applies one input to `protocol` and drains its events. `last` is the observation an
/// `observed` input reads (none processed yet counts as no hand).
pub fn protocol_step(
    protocol: &mut TwoPose,
    input: ProtocolInput,
    last: Option<&Observation>,
) -> ProtocolOutput {
    match input {
        ProtocolInput::Configure { config } => *protocol = TwoPose::new(config),
        ProtocolInput::Start { now } => protocol.start(now),
        ProtocolInput::Frame {
            now,
            reading,
            confidence,
        } => protocol.handle_frame(now, reading, confidence),
        ProtocolInput::Observed { now } => {
            let (reading, confidence) =
                last.map_or((Reading::NoHand, 0.0), |o| (o.reading(), o.confidence));
            protocol.handle_frame(now, reading, confidence);
        }
        ProtocolInput::Timeout { now } => protocol.handle_timeout(now),
        ProtocolInput::Reset => protocol.reset(),
    }
    let mut events = Vec::new();
    while let Some(e) = protocol.poll_event() {
        events.push(e);
    }
    ProtocolOutput {
        texts: events.iter().map(prompt_text).collect(),
        events,
        phase: protocol.phase(),
        next_timeout: protocol.poll_timeout(),
        done: protocol.is_done(),
    }
}

/// One input to a practice session, as JSON: `{"op": "begin", "pose": "RB", "now": 0}`,
/// `{"op": "frame", "now": 40, "reading": {"Pose": "RB"}, "confidence": 0.9}`,
/// `{"op": "observed", "now": 80}`, `{"op": "skip"}`, `{"op": "next", "counter": 3}`,
/// `{"op": "reset"}`, `{"op": "load", "state": "<saved JSON>"}`,
/// `{"op": "configure", "config": {...}}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
#[non_exhaustive]
pub enum TrainingInput {
    /// Replace the session with an empty one using the hold rules of `config`.
    Configure {
        /// The protocol configuration whose hold time, gap and confidence floor apply.
        config: ProtocolConfig,
    },
    /// Start an attempt at `pose`.
    Begin {
        /// The target.
        pose: Pose,
        /// Host time.
        now: Millis,
    },
    /// One camera frame's reading.
    Frame {
        /// Host time.
        now: Millis,
        /// What the recogniser saw.
        reading: Reading,
        /// The recogniser's confidence, 0 … 1.
        confidence: f32,
    },
    /// One camera frame: the reading and confidence of the last processed frame.
    Observed {
        /// Host time.
        now: Millis,
    },
    /// Score the open attempt as a miss.
    Skip,
    /// Ask for the next target.
    Next {
        /// Picks among equally weak poses.
        counter: u64,
    },
    /// Clear the scores.
    Reset,
    /// Replace the scores with a saved state (the `state` of an earlier output).
    Load {
        /// The saved JSON.
        state: String,
    },
}

/// What one practice step produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingOutput {
    /// Where the attempt stands, for `frame` and `observed` inputs.
    pub progress: Option<Progress>,
    /// The target a `skip` scored as a miss.
    pub skipped: Option<Pose>,
    /// The pose a `next` input chose.
    pub next: Option<Pose>,
    /// The open attempt's target after the step.
    pub target: Option<Pose>,
    /// The saved state after the step (what the page stores).
    pub state: String,
}

/// The practice session with the configuration its hold rules came from.
#[derive(Debug, Clone)]
pub struct Practice {
    /// Whose `hold_ms`, `max_gap_ms` and `min_confidence` the session uses.
    pub config: ProtocolConfig,
    /// The session.
    pub session: TrainingSession,
}

impl Default for Practice {
    fn default() -> Self {
        let config = ProtocolConfig::default();
        Practice {
            session: TrainingSession::new(&config),
            config,
        }
    }
}

/// Applies one input to `practice`. `last` is the observation an `observed` input reads
/// (none processed yet counts as no hand). A `load` of bad data leaves the scores as they
/// were and says why.
pub fn training_step(
    practice: &mut Practice,
    input: TrainingInput,
    last: Option<&Observation>,
) -> Result<TrainingOutput, CallError> {
    let (mut progress, mut skipped, mut next) = (None, None, None);
    let s = &mut practice.session;
    match input {
        TrainingInput::Configure { config } => {
            *s = TrainingSession::new(&config);
            practice.config = config;
        }
        TrainingInput::Begin { pose, now } => s.begin(pose, now),
        TrainingInput::Frame {
            now,
            reading,
            confidence,
        } => progress = Some(s.observe(now, reading, confidence)),
        TrainingInput::Observed { now } => {
            let (reading, confidence) =
                last.map_or((Reading::NoHand, 0.0), |o| (o.reading(), o.confidence));
            progress = Some(s.observe(now, reading, confidence));
        }
        TrainingInput::Skip => skipped = s.skip(),
        TrainingInput::Next { counter } => next = Some(s.next_target(counter)),
        TrainingInput::Reset => s.reset(),
        TrainingInput::Load { state } => {
            *s = TrainingSession::load_json(&practice.config, state.as_bytes())
                .map_err(CallError::Training)?;
        }
    }
    let s = &practice.session;
    Ok(TrainingOutput {
        progress,
        skipped,
        next,
        target: s.target(),
        state: s.save_json(),
    })
}

/// The state behind the C ABI: one recogniser, one protocol, one practice session, one
/// parts library and detector, one assembly session, and the output buffer.
#[derive(Debug)]
pub struct Session {
    recognizer: Recognizer,
    processed: bool,
    protocol: TwoPose,
    practice: Practice,
    parts: Option<PartLibrary>,
    part_detector: PartDetector,
    part_meshes: Option<PartMeshes>,
    found: Vec<Detection>,
    assembly: Option<AssemblySession>,
    out: Vec<u8>,
}

impl Default for Session {
    fn default() -> Self {
        Session {
            recognizer: Recognizer::default(),
            processed: false,
            protocol: TwoPose::new(ProtocolConfig::default()),
            practice: Practice::default(),
            parts: None,
            part_detector: PartDetector::new(DetectorConfig::default()),
            part_meshes: None,
            found: Vec::new(),
            assembly: None,
            out: Vec::new(),
        }
    }
}

impl Session {
    /// The JSON of the last call.
    #[must_use]
    pub fn output(&self) -> &[u8] {
        &self.out
    }

    /// The recogniser.
    #[must_use]
    pub fn recognizer(&self) -> &Recognizer {
        &self.recognizer
    }

    /// Installs a landmark model (see [`load_landmark_model`]). `Ok` leaves the output as it
    /// was; an error sets it to the [`ErrorReport`] and gives its length.
    pub fn load_model(&mut self, bytes: &[u8]) -> Result<(), usize> {
        load_landmark_model(&mut self.recognizer, bytes).map_err(|e| self.fail(&e))
    }

    /// Forgets the tracked hand (see [`Recognizer::reset_tracking`]).
    pub fn reset_tracking(&mut self) {
        self.recognizer.reset_tracking();
    }

    /// Takes a packed frame as the reference of the empty scene (see
    /// [`set_background_frame`]). `Ok` leaves the output as it was; a bad frame sets it to
    /// the [`ErrorReport`], gives its length and leaves the reference as it was.
    pub fn set_background(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        format: u32,
    ) -> Result<(), usize> {
        set_background_frame(&mut self.recognizer, data, width, height, format)
            .map_err(|e| self.fail(&e))
    }

    /// Forgets the reference of the empty scene (see [`Recognizer::clear_background`]).
    pub fn clear_background(&mut self) {
        self.recognizer.clear_background();
    }

    /// Processes a packed frame; the output becomes the observation's JSON or an
    /// [`ErrorReport`]. Returns the output's length.
    pub fn process(&mut self, data: &[u8], width: u32, height: u32, format: u32) -> usize {
        let result = process_frame(&mut self.recognizer, data, width, height, format);
        self.out.clear();
        let written = match result {
            Ok(obs) => {
                self.processed = true;
                serde_json::to_writer(&mut self.out, obs)
            }
            Err(e) => serde_json::to_writer(&mut self.out, &e.report()),
        };
        self.finish(written)
    }

    /// Applies one JSON [`ProtocolInput`]; the output becomes the [`ProtocolOutput`]'s JSON
    /// or an [`ErrorReport`]. Returns the output's length.
    pub fn protocol_step(&mut self, input: &[u8]) -> usize {
        self.out.clear();
        let written = match serde_json::from_slice::<ProtocolInput>(input) {
            Ok(input) => {
                let last = self.processed.then(|| self.recognizer.observation());
                let out = protocol_step(&mut self.protocol, input, last);
                serde_json::to_writer(&mut self.out, &out)
            }
            Err(e) => {
                serde_json::to_writer(&mut self.out, &CallError::BadJson(e.to_string()).report())
            }
        };
        self.finish(written)
    }

    /// Applies one JSON [`TrainingInput`]; the output becomes the [`TrainingOutput`]'s JSON
    /// or an [`ErrorReport`]. Returns the output's length.
    pub fn training_step(&mut self, input: &[u8]) -> usize {
        self.out.clear();
        let result = serde_json::from_slice::<TrainingInput>(input)
            .map_err(|e| CallError::BadJson(e.to_string()))
            .and_then(|input| {
                let last = self.processed.then(|| self.recognizer.observation());
                training_step(&mut self.practice, input, last)
            });
        let written = match result {
            Ok(out) => serde_json::to_writer(&mut self.out, &out),
            Err(e) => serde_json::to_writer(&mut self.out, &e.report()),
        };
        self.finish(written)
    }

    /// Turns one JSON [`ArmInput`] into its [`ArmOutput`]'s JSON, or an [`ErrorReport`] for
    /// bad JSON. Returns the output's length.
    pub fn arm_packets(&mut self, input: &[u8]) -> usize {
        self.out.clear();
        let written = match serde_json::from_slice::<ArmInput>(input) {
            Ok(input) => serde_json::to_writer(&mut self.out, &arm_packets(&input)),
            Err(e) => {
                serde_json::to_writer(&mut self.out, &CallError::BadJson(e.to_string()).report())
            }
        };
        self.finish(written)
    }

    /// Builds the parts library of one JSON [`PartsLoadInput`] (see
    /// [`crate::parts::load_library`]); the output becomes the [`crate::parts::LibrarySummary`]'s JSON or
    /// an [`ErrorReport`], which leaves the library as it was. Returns the output's length.
    pub fn parts_load(&mut self, input: &[u8]) -> usize {
        let result = serde_json::from_slice::<PartsLoadInput>(input)
            .map_err(|e| CallError::BadJson(e.to_string()))
            .and_then(|i| load_library(&i, &self.part_detector.config().linemod));
        self.out.clear();
        let written = match result {
            Ok(library) => {
                let w = serde_json::to_writer(&mut self.out, &library_summary(&library));
                self.parts = Some(library);
                w
            }
            Err(e) => serde_json::to_writer(&mut self.out, &e.report()),
        };
        self.finish(written)
    }

    /// The parts of the loaded library in a packed frame, `camera` a calibration's JSON or
    /// empty (see [`crate::parts::detect_parts`]); the output becomes the
    /// [`crate::parts::PartsOutput`]'s JSON or an [`ErrorReport`]. Returns the output's length.
    pub fn parts_detect(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        format: u32,
        camera: &[u8],
    ) -> usize {
        let result = detect_parts(
            &mut self.part_detector,
            self.parts.as_ref(),
            &mut self.found,
            data,
            width,
            height,
            format,
            camera,
        );
        self.out.clear();
        let written = match result {
            Ok(found) => serde_json::to_writer(&mut self.out, &found),
            Err(e) => serde_json::to_writer(&mut self.out, &e.report()),
        };
        self.finish(written)
    }

    /// Renders a synthetic table scene (see [`crate::parts::scene_bytes`]) as the output,
    /// or an [`ErrorReport`]. Returns the output's length.
    pub fn parts_scene(&mut self, seed: u64, width: u32, height: u32) -> usize {
        if self.part_meshes.is_none() {
            self.part_meshes = PartMeshes::built_in();
        }
        let result = match &self.part_meshes {
            Some(m) => scene_bytes(m, seed, width, height, &mut self.out),
            None => Err(CallError::Library(BuiltInError::NoTemplates)),
        };
        match result {
            Ok(()) => self.out.len(),
            Err(e) => self.fail(&e),
        }
    }

    /// Starts an assembly session (see [`AssemblySession::new`]); the output becomes its
    /// [`crate::assembly::AssemblyInfo`] JSON, or an [`ErrorReport`], which keeps the
    /// session there was. Returns the output's length.
    pub fn assembly_new(&mut self, params: &[u8], features: &[u8], camera: &[u8]) -> usize {
        let result = core::str::from_utf8(features)
            .map_err(|_| CallError::UnknownFeatures(String::from_utf8_lossy(features).into()))
            .and_then(|f| AssemblySession::new_reusing(params, f, camera, self.assembly.as_mut()));
        match result {
            Ok(a) => {
                self.out.clear();
                let written = serde_json::to_writer(&mut self.out, &a.info());
                self.assembly = Some(a);
                self.finish(written)
            }
            Err(e) => self.fail(&e),
        }
    }

    /// Installs the hand landmark model in the assembly session. `Ok` leaves the output as
    /// it was; an error sets it to the [`ErrorReport`] and gives its length.
    pub fn assembly_load_model(&mut self, bytes: &[u8]) -> Result<(), usize> {
        let result = match &mut self.assembly {
            Some(a) => a.load_landmark_model(bytes),
            None => Err(CallError::NoAssembly),
        };
        result.map_err(|e| self.fail(&e))
    }

    /// Pushes a packed frame to the assembly session; the output becomes the
    /// [`crate::assembly::PushOutput`] JSON or an [`ErrorReport`]. Returns its length.
    pub fn assembly_push(&mut self, data: &[u8], width: u32, height: u32, format: u32) -> usize {
        let result = match &mut self.assembly {
            Some(a) => a.push(data, width, height, format),
            None => Err(CallError::NoAssembly),
        };
        match result {
            Ok(out) => {
                self.out.clear();
                let written = serde_json::to_writer(&mut self.out, &out);
                self.finish(written)
            }
            Err(e) => self.fail(&e),
        }
    }

    /// Ends the assembly session's take; the output becomes the
    /// [`crate::assembly::FinishOutput`] JSON or an [`ErrorReport`]. Returns its length.
    pub fn assembly_finish(&mut self) -> usize {
        match self.assembly.as_mut().map(AssemblySession::finish) {
            Some(out) => {
                self.out.clear();
                let written = serde_json::to_writer(&mut self.out, &out);
                self.finish(written)
            }
            None => self.fail(&CallError::NoAssembly),
        }
    }

    /// Sets the output to the report of `e`. Returns its length.
    pub fn fail(&mut self, e: &CallError) -> usize {
        self.out.clear();
        let written = serde_json::to_writer(&mut self.out, &e.report());
        self.finish(written)
    }

    fn finish(&mut self, written: serde_json::Result<()>) -> usize {
        if written.is_err() {
            // Writing into a Vec only fails on a Serialize impl error, which these plain
            // data types do not have; keep the output well-formed all the same.
            self.out.clear();
            self.out.extend_from_slice(
                br#"{"error":{"kind":"internal","message":"serialisation failed"}}"#,
            );
        }
        self.out.len()
    }
}

/// The `kind` of the error report in the first `n` output bytes (tests of every module).
#[cfg(test)]
pub(crate) fn error_kind(s: &Session, n: usize) -> String {
    let r: ErrorReport = serde_json::from_slice(&s.output()[..n]).expect("an error report");
    r.error.kind
}

#[cfg(test)]
mod tests {
    use super::*;
    use hrc_core::pose::Pose;

    /// The converted lite model, when `scripts/fetch-model.sh` has made it.
    fn lite_model() -> Option<Vec<u8>> {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../models/hand_landmark_lite.hrcnn");
        let b = std::fs::read(&p).ok();
        if b.is_none() {
            println!(
                "NOTICE: {} absent (scripts/fetch-model.sh); skipped",
                p.display()
            );
        }
        b
    }

    #[test]
    fn a_landmark_model_loads_and_bad_bytes_are_refused() {
        let mut s = Session::default();
        let n = s.load_model(b"HRCNN but not really").unwrap_err();
        let report: ErrorReport = serde_json::from_slice(&s.output()[..n]).unwrap();
        assert_eq!(report.error.kind, "bad_model");
        assert!(!s.recognizer().uses_landmarks());
        let Some(bytes) = lite_model() else {
            return;
        };
        s.load_model(&bytes).unwrap();
        assert!(s.recognizer().uses_landmarks());
        // A truncated model is refused and the installed one kept.
        assert!(s.load_model(&bytes[..bytes.len() / 2]).is_err());
        assert!(s.recognizer().uses_landmarks());
        let spec = hrc_core::synth::SceneSpec::sample(
            3,
            Some(Pose::M5),
            320,
            240,
            hrc_core::synth::Difficulty::Clean,
        );
        let mut rgb = Vec::new();
        hrc_core::synth::render(&spec, &mut rgb);
        let (w, h) = spec.effective_size();
        let n = s.process(&rgb, w, h, FORMAT_RGB8);
        let obs: Observation = serde_json::from_slice(&s.output()[..n]).unwrap();
        // The net looked at the frame's candidates: each carries its presence score.
        assert!(!obs.candidates.is_empty());
        assert!(
            obs.candidates.iter().any(|c| c.presence.is_some()),
            "{obs:?}"
        );
    }

    #[test]
    fn bad_sizes_give_error_objects() {
        let mut s = Session::default();
        let n = s.process(&[0u8; 10], 4, 4, FORMAT_RGB8);
        let v: ErrorReport = serde_json::from_slice(&s.output()[..n]).unwrap();
        assert_eq!(v.error.kind, "bad_frame");
        assert!(v.error.message.contains("48"), "{}", v.error.message);
        s.process(&[], 0, 0, FORMAT_RGBA8);
        let v: ErrorReport = serde_json::from_slice(s.output()).unwrap();
        assert_eq!(v.error.kind, "bad_frame");
        s.process(&[0u8; 48], 4, 4, 9);
        let v: ErrorReport = serde_json::from_slice(s.output()).unwrap();
        assert_eq!(v.error.kind, "unknown_format");
        s.process(&[0u8; 64], u32::MAX, u32::MAX, FORMAT_RGBA8);
        let v: ErrorReport = serde_json::from_slice(s.output()).unwrap();
        assert_eq!(v.error.kind, "bad_frame");
    }

    #[test]
    fn a_background_frame_is_set_refused_and_cleared() {
        use hrc_core::recognizer::BackgroundUse;
        use hrc_core::synth::{render, render_background, Difficulty, SceneSpec};
        let spec = SceneSpec::sample(5, Some(Pose::RC), 320, 240, Difficulty::Typical);
        let (mut rgb, mut room) = (Vec::new(), Vec::new());
        render(&spec, &mut rgb);
        render_background(&spec, &mut room);
        let (w, h) = spec.effective_size();
        let mut s = Session::default();
        let read = |s: &mut Session| -> Observation {
            let n = s.process(&rgb, w, h, FORMAT_RGB8);
            serde_json::from_slice(&s.output()[..n]).unwrap()
        };
        assert_eq!(read(&mut s).mask.background, BackgroundUse::None);
        s.set_background(&room, w, h, FORMAT_RGB8).unwrap();
        assert!(s.recognizer().has_background());
        let obs = read(&mut s);
        assert_eq!(obs.mask.background, BackgroundUse::Used);
        assert!(obs.mask.changed_fraction > 0.0 && obs.mask.changed_fraction < 0.6);
        // The same checks as a frame to process; a refused frame keeps the reference.
        let n = s.set_background(&room[1..], w, h, FORMAT_RGB8).unwrap_err();
        let e: ErrorReport = serde_json::from_slice(&s.output()[..n]).unwrap();
        assert_eq!(e.error.kind, "bad_frame");
        let n = s.set_background(&room, w, h, 11).unwrap_err();
        let e: ErrorReport = serde_json::from_slice(&s.output()[..n]).unwrap();
        assert_eq!(e.error.kind, "unknown_format");
        assert_eq!(read(&mut s), obs);
        s.clear_background();
        assert!(!s.recognizer().has_background());
        assert_eq!(read(&mut s).mask.background, BackgroundUse::None);
    }

    #[test]
    fn a_frame_gives_an_observation() {
        let mut s = Session::default();
        let frame = vec![30u8; 64 * 48 * 4];
        s.process(&frame, 64, 48, FORMAT_RGBA8);
        let obs: Observation = serde_json::from_slice(s.output()).unwrap();
        assert_eq!((obs.width, obs.height), (64, 48));
        assert_eq!(&obs, s.recognizer().observation());
    }

    #[test]
    fn protocol_inputs_round_trip_and_drive_the_protocol() {
        let mut s = Session::default();
        s.protocol_step(br#"{"op":"configure","config":{"hold_ms":100}}"#);
        let out: ProtocolOutput = serde_json::from_slice(s.output()).unwrap();
        assert!(out.events.is_empty() && out.phase.is_none());
        s.protocol_step(br#"{"op":"start","now":0}"#);
        let out: ProtocolOutput = serde_json::from_slice(s.output()).unwrap();
        assert_eq!(out.phase, Some(Phase::Rank));
        assert_eq!(out.texts.len(), out.events.len());
        let mut accepted = false;
        for t in (0..=200).step_by(20) {
            let input = ProtocolInput::Frame {
                now: Millis(t),
                reading: Reading::Pose(Pose::RB),
                confidence: 1.0,
            };
            s.protocol_step(&serde_json::to_vec(&input).unwrap());
            let out: ProtocolOutput = serde_json::from_slice(s.output()).unwrap();
            accepted |= out.events.contains(&Event::Accepted {
                phase: Phase::Rank,
                pose: Pose::RB,
            });
        }
        assert!(accepted);
        s.protocol_step(b"{\"op\":\"fly\"}");
        let v: ErrorReport = serde_json::from_slice(s.output()).unwrap();
        assert_eq!(v.error.kind, "bad_json");
    }

    #[test]
    fn calibration_exports_and_loads_back() {
        use hrc_core::synth::{render, Difficulty, SceneSpec};
        let mut r = Recognizer::default();
        assert_eq!(export_calibration(&r), None);
        let spec = SceneSpec::sample(3, Some(Pose::M5), 320, 240, Difficulty::Clean);
        let mut rgb = Vec::new();
        render(&spec, &mut rgb);
        let (w, h) = spec.effective_size();
        let view = ImageView::packed(&rgb, w, h, PixelFormat::Rgb8).unwrap();
        let hand = r
            .process(&view)
            .hand
            .clone()
            .expect("a clean open palm is found");
        let [cx, cy] = hand.palm_centre.map(|v| v as u32);
        let rad = (hand.palm_radius * 0.6) as u32;
        let model = r
            .calibrate(&view, [cx - rad, cy - rad, cx + rad, cy + rad])
            .expect("the palm holds enough skin pixels");
        let json = export_calibration(&r).unwrap();
        assert!(json.starts_with("{\"version\":1,\"model\":{"), "{json}");

        let mut fresh = Recognizer::default();
        load_calibration(&mut fresh, json.as_bytes()).unwrap();
        assert_eq!(fresh.calibration(), Some(model));
        // The restored recogniser reads the frame exactly as the calibrated one.
        assert_eq!(fresh.process(&view), r.process(&view));

        let bad = |j: &str| {
            let mut x = Recognizer::default();
            let e = load_calibration(&mut x, j.as_bytes()).unwrap_err();
            assert_eq!(x.calibration(), None, "{j}");
            e
        };
        assert_eq!(bad("{nope").kind(), "bad_json");
        assert_eq!(bad("{\"model\":{}}").kind(), "bad_json");
        assert_eq!(
            bad("{\"version\":2,\"model\":7}"),
            CallError::CalibrationVersion {
                found: 2,
                expected: 1
            }
        );
        let degenerate = json.replace("\"var_cb\":", "\"var_cb\":-");
        assert_eq!(bad(&degenerate).kind(), "bad_calibration");
        assert!(bad(&degenerate).message().contains("var_cb"));
    }

    #[test]
    fn decision_table_matches_decide() {
        let th = DecisionThresholds::default();
        let t = decision_table(&th);
        assert_eq!(t.rows.len(), 10);
        for r in &t.rows {
            match r.threshold_deg {
                Some(d) => {
                    assert_eq!(th.decide(r.segments, r.thumb, d).pose, Some(r.at_or_below));
                    assert_eq!(th.decide(r.segments, r.thumb, d + 0.5).pose, Some(r.above));
                    assert_ne!(r.above, r.at_or_below);
                }
                None => assert_eq!(r.above, r.at_or_below),
            }
        }
        // Every pose has a row; an angle-separated one exactly one (5 fingers is 5 with
        // or without the thumb flag).
        for p in Pose::ALL {
            let rows: Vec<_> = t
                .rows
                .iter()
                .filter(|r| r.above == p || r.at_or_below == p)
                .collect();
            assert!(!rows.is_empty(), "{p:?}");
            if rows.iter().any(|r| r.threshold_deg.is_some()) {
                assert_eq!(rows.len(), 1, "{p:?}");
            }
        }
        let rb = t.rows.iter().find(|r| r.above == Pose::RB).unwrap();
        assert_eq!(
            (rb.segments, rb.thumb, rb.threshold_deg),
            (3, true, Some(100.0))
        );
    }

    #[test]
    fn score_rows_cover_every_pose() {
        let mut t = TrainingSession::new(&ProtocolConfig::default());
        t.begin(Pose::M9, Millis(0));
        t.skip();
        let rows = score_rows(&t);
        assert_eq!(rows.len(), 14);
        assert_eq!(rows[13].attempts, 1);
        assert_eq!(pose_of("9"), Ok(Pose::M9));
        assert_eq!(pose_of("R9").unwrap_err().kind(), "unknown_pose");
    }

    #[test]
    fn training_inputs_drive_the_practice_session() {
        let mut s = Session::default();
        let step = |s: &mut Session, j: &str| -> serde_json::Value {
            let n = s.training_step(j.as_bytes());
            serde_json::from_slice(&s.output()[..n]).unwrap()
        };
        step(&mut s, r#"{"op":"configure","config":{"hold_ms":100}}"#);
        assert_eq!(step(&mut s, r#"{"op":"next","counter":1}"#)["next"], "RB");
        step(&mut s, r#"{"op":"begin","pose":"7","now":0}"#);
        let mut last = serde_json::Value::Null;
        for t in (0..=100).step_by(20) {
            let j =
                format!(r#"{{"op":"frame","now":{t},"reading":{{"Pose":"7"}},"confidence":1}}"#);
            last = step(&mut s, &j);
        }
        assert_eq!(last["progress"]["Confirmed"]["time_to_correct_ms"], 100);
        let state = last["state"].as_str().unwrap().to_string();
        assert!(state.contains("\"correct\":1"), "{state}");
        step(&mut s, r#"{"op":"reset"}"#);
        let load = serde_json::json!({"op": "load", "state": state});
        let out = step(&mut s, &load.to_string());
        assert_eq!(out["state"], state.as_str());
        let bad = step(&mut s, r#"{"op":"load","state":"{\"version\":3}"}"#);
        assert_eq!(bad["error"]["kind"], "bad_training_state");
        // The failed load left the scores alone.
        assert_eq!(step(&mut s, r#"{"op":"skip"}"#)["state"], state.as_str());
        assert_eq!(step(&mut s, "{}")["error"]["kind"], "bad_json");
    }

    #[test]
    fn arm_commands_give_packets_or_a_refusal() {
        let mut s = Session::default();
        let input = br#"{"present_ticks": [2048, 2048, 2048, 2048, 2048], "commands": ["TorqueOn",
            {"MoveJoints": {"goal": [0.0, 2.5, 0.0, 0.0], "profile_velocity": [0, 0, 0, 0],
             "profile_acceleration": [0, 0, 0, 0], "duration_ms": 0}}, "HoldPosition"]}"#;
        let n = s.arm_packets(input);
        let out: ArmOutput = serde_json::from_slice(&s.output()[..n]).unwrap();
        assert_eq!(
            out.commands[0].packets,
            ["FF FF FD 00 FE 11 00 83 40 00 01 00 0B 01 0C 01 0D 01 0E 01 0F 01 00 1C"]
        );
        let refused = out.commands[1].error.as_ref().unwrap();
        assert_eq!(refused.kind, "refused");
        assert!(
            refused.message.starts_with("joint 2 goal 2.5 rad"),
            "{}",
            refused.message
        );
        assert!(out.commands[1].packets.is_empty());
        // robot.md §1.7: the Sync Read 132/4 of IDs 11–15, then Goal Position = 2048 on all.
        assert_eq!(
            out.commands[2].packets,
            [
                "FF FF FD 00 FE 0C 00 82 84 00 04 00 0B 0C 0D 0E 0F 32 16",
                "FF FF FD 00 FE 20 00 83 74 00 04 00 0B 00 08 00 00 0C 00 08 00 00 0D 00 08 00 00 0E 00 08 00 00 0F 00 08 00 00 DC F6"
            ]
        );
        let n = s.arm_packets(
            br#"{"ids": {"joints": [11, 12, 13, 14], "gripper": 253}, "commands": ["TorqueOff"]}"#,
        );
        let out: ArmOutput = serde_json::from_slice(&s.output()[..n]).unwrap();
        assert_eq!(out.commands[0].error.as_ref().unwrap().kind, "encode");
        let n = s.arm_packets(b"{\"commands\": [\"Wave\"]}");
        assert!(String::from_utf8_lossy(&s.output()[..n]).contains("\"bad_json\""));
    }

    #[test]
    fn observed_without_a_frame_is_no_hand() {
        let mut p = TwoPose::new(ProtocolConfig::default());
        protocol_step(&mut p, ProtocolInput::Start { now: Millis(0) }, None);
        let out = protocol_step(&mut p, ProtocolInput::Observed { now: Millis(10) }, None);
        assert!(out.events.is_empty());
        assert_eq!(out.phase, Some(Phase::Rank));
    }
}
