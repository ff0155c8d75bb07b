//! The assembly understanding for the page and the C ABI: frames in, per-frame class
//! probabilities and task segments out. Each frame becomes an
//! [`hrc_core::assembly::understand::Observation`] through the core's
//! [`hrc_core::assembly::observe`] step, the one the native `assembly understand` takes,
//! so the results are those of `understand --json`.
//!
//! Every float a caller could compare is written so that equal bytes mean equal bits
//! ([`Exact`]); the probabilities are rounded to 3 decimals as `understand --json` prints
//! them.

use crate::parts::{read_camera, Exact};
use crate::session::{packed_view, CallError};
use hrc_core::assembly::hand::{HandTracker, HandTrackerConfig};
use hrc_core::assembly::observe::{hand_on_table, sightings_from, FrameLine, PART_ORDER};
use hrc_core::assembly::params::AssemblyParams;
use hrc_core::assembly::understand::{Features, Observation, Understanding};
use hrc_core::parts::camera::CameraCalibration;
use hrc_core::parts::detect::{Detection, DetectorConfig, PartDetector, PartLibrary};
use hrc_core::parts::templates::TemplateSpec;
use hrc_core::recognizer::LandmarkNet;
use serde::Serialize;

/// The features named `name` (`hand`, `parts` or `both`).
///
/// # Errors
/// [`CallError::UnknownFeatures`].
pub fn features_of(name: &str) -> Result<Features, CallError> {
    match name.trim() {
        "hand" => Ok(Features::Hand),
        "parts" => Ok(Features::Parts),
        "both" => Ok(Features::Both),
        other => Err(CallError::UnknownFeatures(String::from(other))),
    }
}

/// What creating an [`AssemblySession`] reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AssemblyInfo {
    /// The features in use.
    pub features: Features,
    /// Frames between a frame going in and its result coming out.
    pub delay: usize,
    /// The parts, in the order of every `parts` list.
    pub parts: Vec<&'static str>,
}

/// One part found in the frame just pushed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartSeen {
    /// The part's name.
    pub part: String,
    /// Visibility in [0, 1].
    pub visibility: Exact,
    /// Visibility ≥ ½.
    pub visible: bool,
    /// The best template's box `[x0, y0, x1, y1)`, pixels.
    #[serde(rename = "box")]
    pub box_px: [i32; 4],
}

/// What pushing one frame gives.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PushOutput {
    /// The result of the frame [`AssemblyInfo::delay`] frames back, as `understand --json`
    /// prints it; `None` while the first window fills.
    pub result: Option<FrameLine>,
    /// The parts in this frame (empty when the parts are not used).
    pub parts: Vec<PartSeen>,
    /// The hand's 21 landmarks in this frame, pixels; `None` without a hand.
    pub landmarks: Option<Vec<[Exact; 2]>>,
}

/// What finishing a take gives: the results held back, and the task segments as
/// `understand --json` prints them (`{"segment": …}`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FinishOutput {
    /// The last frames' results.
    pub results: Vec<FrameLine>,
    /// `{"segment": TaskSegment}` per segment, in order.
    pub segments: Vec<serde_json::Value>,
}

/// The streaming understanding of one camera: the parts detector, the hand tracker (with
/// a landmark model) and the classifier.
#[derive(Debug)]
pub struct AssemblySession {
    params: AssemblyParams,
    features: Features,
    understanding: Understanding,
    library: Option<PartLibrary>,
    detector: PartDetector,
    found: Vec<Detection>,
    camera: Option<CameraCalibration>,
    tracker: Option<HandTracker>,
}

impl AssemblySession {
    /// A session with `params` (the [`AssemblyParams`] JSON; empty: the shipped file),
    /// `features` (`hand`, `parts` or `both`) and `camera` (a [`CameraCalibration`] JSON;
    /// empty: the default table camera scaled to each frame, as the demonstrations use).
    /// The parts' templates are rendered here when the parts are used.
    ///
    /// # Errors
    /// [`CallError::BadParams`], [`CallError::UnknownFeatures`], [`CallError::BadJson`],
    /// [`CallError::BadCamera`], [`CallError::Understand`], [`CallError::Library`].
    pub fn new(params: &[u8], features: &str, camera: &[u8]) -> Result<Self, CallError> {
        Self::new_reusing(params, features, camera, None)
    }

    /// As [`AssemblySession::new`], but the parts' templates are taken from `previous`
    /// when it has them, so a new take does not render them again. `previous` is left
    /// untouched when the new session is refused.
    ///
    /// # Errors
    /// As [`AssemblySession::new`].
    pub fn new_reusing(
        params: &[u8],
        features: &str,
        camera: &[u8],
        previous: Option<&mut AssemblySession>,
    ) -> Result<Self, CallError> {
        let features = features_of(features)?;
        let params = if params.is_empty() {
            AssemblyParams::shipped()
        } else {
            let text = core::str::from_utf8(params)
                .map_err(|e| CallError::BadParams(format!("not UTF-8: {e}")))?;
            AssemblyParams::from_json(text)
        }
        .map_err(|e| CallError::BadParams(e.to_string()))?;
        let understanding = Understanding::new(&params, features).map_err(CallError::Understand)?;
        let camera = read_camera(camera)?;
        let config = DetectorConfig::default();
        // Every check is done: only now may the previous session's templates be taken.
        let library = match features {
            Features::Hand => None,
            _ => match previous.and_then(|p| p.library.take()) {
                Some(built) => Some(built),
                None => Some(
                    PartLibrary::built_in(
                        &PART_ORDER,
                        |_, mesh| TemplateSpec::for_mesh(mesh),
                        &config.linemod,
                    )
                    .map_err(CallError::Library)?,
                ),
            },
        };
        Ok(AssemblySession {
            params,
            features,
            understanding,
            library,
            detector: PartDetector::new(config),
            found: Vec::new(),
            camera,
            tracker: None,
        })
    }

    /// What the session runs.
    #[must_use]
    pub fn info(&self) -> AssemblyInfo {
        AssemblyInfo {
            features: self.features,
            delay: self.understanding.delay(),
            parts: PART_ORDER.iter().map(|k| k.name()).collect(),
        }
    }

    /// Installs the hand landmark model (a `hand_landmark_*.hrcnn` file's bytes); the
    /// hand is searched afresh. Bad bytes keep the model the session had.
    ///
    /// # Errors
    /// [`CallError::Model`].
    pub fn load_landmark_model(&mut self, bytes: &[u8]) -> Result<(), CallError> {
        let net = LandmarkNet::from_bytes(bytes).map_err(CallError::Model)?;
        self.tracker = Some(HandTracker::new(net, HandTrackerConfig::default()));
        Ok(())
    }

    /// Observes and classifies one packed frame (`format` as `hrc_process` takes it).
    ///
    /// # Errors
    /// A bad frame or format; [`CallError::NoHandModel`] when the features need the hand
    /// and no model is loaded.
    pub fn push(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        format: u32,
    ) -> Result<PushOutput, CallError> {
        let view = packed_view(data, width, height, format)?;
        if self.features != Features::Parts && self.tracker.is_none() {
            return Err(CallError::NoHandModel);
        }
        let camera = match &self.camera {
            Some(c) => *c,
            None => CameraCalibration::table_camera_for(width, height),
        };
        let mut obs = Observation::default();
        let mut parts = Vec::new();
        if let Some(library) = &self.library {
            self.detector
                .detect(view, library, Some(&camera), &mut self.found);
            obs.parts = Some(sightings_from(library, &self.found));
            parts = self
                .found
                .iter()
                .map(|d| PartSeen {
                    part: library.name_of(d.part).to_owned(),
                    visibility: Exact(d.visibility),
                    visible: d.visible,
                    box_px: d.box_px,
                })
                .collect();
        }
        let mut landmarks = None;
        if self.features != Features::Parts {
            if let Some(hand) = self.tracker.as_mut().and_then(|t| t.track(view)) {
                obs.joints = hand_on_table(&hand.points_px, &camera, None);
                landmarks = Some(
                    hand.points_px
                        .iter()
                        .map(|p| [Exact(p[0]), Exact(p[1])])
                        .collect(),
                );
            }
        }
        let result = self.understanding.push(&obs).map(|r| FrameLine::of(&r));
        Ok(PushOutput {
            result,
            parts,
            landmarks,
        })
    }

    /// The segments of the frames whose results came out so far, as `understand --json`
    /// prints them (`{"segment": …}`); the last may still grow.
    #[must_use]
    pub fn segments(&self) -> Vec<serde_json::Value> {
        let names: Vec<&str> = PART_ORDER.iter().map(|k| k.name()).collect();
        self.understanding
            .segments(&names)
            .into_iter()
            .map(|t| serde_json::json!({ "segment": t }))
            .collect()
    }

    /// Ends the take: the results held back and the segments. The session then starts a
    /// new take (frame 0, the hand searched afresh).
    pub fn finish(&mut self) -> FinishOutput {
        let results = self
            .understanding
            .flush()
            .iter()
            .map(FrameLine::of)
            .collect();
        let segments = self.segments();
        if let Ok(fresh) = Understanding::new(&self.params, self.features) {
            self.understanding = fresh;
        }
        if let Some(t) = &mut self.tracker {
            t.reset();
        }
        FinishOutput { results, segments }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::{Session, FORMAT_RGB8};

    use crate::session::error_kind as kind;

    #[test]
    fn bad_inputs_give_error_objects() {
        let mut s = Session::default();
        let n = s.assembly_push(&[0; 12], 2, 2, FORMAT_RGB8);
        assert_eq!(kind(&s, n), "no_assembly");
        let n = s.assembly_finish();
        assert_eq!(kind(&s, n), "no_assembly");
        assert!(s.assembly_load_model(b"x").is_err());
        for (params, features, camera, expected) in [
            (&b""[..], &b"elbow"[..], &b""[..], "unknown_features"),
            (&b""[..], &[0xff][..], &b""[..], "unknown_features"),
            (&b"{"[..], &b"hand"[..], &b""[..], "bad_params"),
            (&[0xff][..], &b"hand"[..], &b""[..], "bad_params"),
            (&b""[..], &b"hand"[..], &b"{\"x\":1}"[..], "bad_json"),
        ] {
            let n = s.assembly_new(params, features, camera);
            assert_eq!(kind(&s, n), expected, "{features:?}");
        }
        let n = s.assembly_new(b"", b"hand", b"");
        let info: serde_json::Value = serde_json::from_slice(&s.output()[..n]).unwrap();
        assert_eq!(info["features"], "hand", "{info}");
        let n = s.assembly_push(&[0; 12], 2, 2, FORMAT_RGB8);
        assert_eq!(kind(&s, n), "no_hand_model");
        let n = s.assembly_push(&[0; 11], 2, 2, FORMAT_RGB8);
        assert_eq!(kind(&s, n), "bad_frame");
        let n = s.assembly_push(&[0; 12], 2, 2, 9);
        assert_eq!(kind(&s, n), "unknown_format");
        let n = s.assembly_load_model(b"not a model").unwrap_err();
        assert_eq!(kind(&s, n), "bad_model");
        let n = s.assembly_finish();
        let out: serde_json::Value = serde_json::from_slice(&s.output()[..n]).unwrap();
        assert_eq!(out["results"].as_array().map(Vec::len), Some(0), "{out}");
    }

    #[test]
    fn frame_lines_print_as_understand_does() {
        use hrc_core::assembly::understand::FrameResult;
        use hrc_core::assembly::Action;
        let r = FrameResult {
            frame: 3,
            p: [0.12345, 0.5, 0.37655],
            instant: [0.0; 3],
            class: Action::Insert,
            hand_used: false,
            parts_used: true,
        };
        let line = serde_json::to_string(&FrameLine::of(&r)).unwrap();
        assert_eq!(
            line,
            r#"{"class":"insert","frame":3,"p":{"insert":0.5,"other":0.377,"screw":0.123}}"#
        );
    }
}
