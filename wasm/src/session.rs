//! The JSON face of the core that both the C ABI and the wasm-bindgen API wrap: frame
//! processing, the two-pose protocol driven by JSON inputs, and the error objects returned
//! for bad input. Everything here is plain Rust, so the parity tests can build the same
//! values natively.

use hrc_core::image::{ImageView, PixelFormat, ViewError};
use hrc_core::protocol::{prompt_text, Event, Phase, ProtocolConfig, Reading, TwoPose};
use hrc_core::recognizer::{Observation, Recognizer};
use hrc_core::time::Millis;
use serde::{Deserialize, Serialize};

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
    let format = format_from_code(format).ok_or(CallError::UnknownFormat { code: format })?;
    let view = ImageView::packed(data, width, height, format).map_err(CallError::View)?;
    Ok(recognizer.process(&view))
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

/// The protocol reading of an observation: its pose, a fist, or no hand.
#[must_use]
pub fn reading_of(obs: &Observation) -> Reading {
    match obs.pose {
        Some(p) => Reading::Pose(p),
        None if obs.is_fist() => Reading::Fist,
        None => Reading::NoHand,
    }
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
                last.map_or((Reading::NoHand, 0.0), |o| (reading_of(o), o.confidence));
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

/// The state behind the C ABI: one recogniser, one protocol and the output buffer.
#[derive(Debug)]
pub struct Session {
    recognizer: Recognizer,
    processed: bool,
    protocol: TwoPose,
    out: Vec<u8>,
}

impl Default for Session {
    fn default() -> Self {
        Session {
            recognizer: Recognizer::default(),
            processed: false,
            protocol: TwoPose::new(ProtocolConfig::default()),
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

#[cfg(test)]
mod tests {
    use super::*;
    use hrc_core::pose::Pose;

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
    fn observed_without_a_frame_is_no_hand() {
        let mut p = TwoPose::new(ProtocolConfig::default());
        protocol_step(&mut p, ProtocolInput::Start { now: Millis(0) }, None);
        let out = protocol_step(&mut p, ProtocolInput::Observed { now: Millis(10) }, None);
        assert!(out.events.is_empty());
        assert_eq!(out.phase, Some(Phase::Rank));
    }
}
