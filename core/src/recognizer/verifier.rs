//! The learned second stage: MediaPipe's hand landmark net checks the classical
//! candidates and reads the fingers of the one that is a hand.
//!
//! Why: on cluttered webcam frames colour and shape alone pick the face or a warm wall
//! about a third of the time, and a finger count from the contour alone tops out near 85 %
//! on close-ups (figures in ARCHITECTURE.md). The net answers the two questions the
//! classical stage cannot: *is this a hand?* (its presence score) and *which fingers are
//! out?* (21 landmarks). The classical stage stays first: it proposes where to look, and
//! its contour and mask remain what the page draws.
//!
//! The net runs on the deterministic engine of [`crate::nn`], so the station, the
//! browser and the parity tests read the same bits. The model bytes are a value the shell
//! loads (`scripts/fetch-model.sh` makes them); with no model the recogniser is the
//! classical pipeline alone.

use super::landmarks::{sample_roi, LandmarkRules, Roi, LANDMARKS};
use crate::image::ImageView;
use crate::nn::{Model, NnError, Workspace};
use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

/// Output names of the MediaPipe hand landmark models.
const OUT_LANDMARKS: &str = "Identity";
const OUT_PRESENCE: &str = "Identity_1";
const OUT_HANDEDNESS: &str = "Identity_2";

/// How the second stage searches and decides. Part of [`super::RecognizerConfig`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct VerifierConfig {
    /// Use the landmark stage when a model is loaded.
    pub enabled: bool,
    /// The classical stage's working size while the landmark stage is on (it replaces
    /// `work_width`/`work_height`): the candidates need less detail than a classical
    /// finger count.
    #[serde(alias = "max_work_width")]
    pub work_width: u32,
    /// … and height.
    #[serde(alias = "max_work_height")]
    pub work_height: u32,
    /// How many classical candidates (best score first) the net looks at.
    pub max_candidates: usize,
    /// Crop side = this × the candidate box's longer side.
    pub box_margin: f32,
    /// How many of the best crops are looked at once more, turned upright around the
    /// landmarks found (MediaPipe's tracking crop).
    pub refine: usize,
    /// Refined crop side = this × the landmarks' extent.
    pub refine_scale: f32,
    /// Refined crops stay upright (around the landmarks' box) instead of turning with the
    /// hand.
    pub refine_upright: bool,
    /// Times the winning crop is turned upright around its own landmarks and read again
    /// (what tracking does over video frames, done at once for a still).
    pub polish: usize,
    /// Extra crop margins tried around each candidate besides `box_margin` (0 = unused):
    /// a larger one catches a hand whose skin the classical stage only partly found.
    pub extra_margin: f32,
    /// A crop is a hand when the net's presence score reaches this.
    pub min_presence: f32,
    /// A candidate crop this present is clearly the hand: the candidates after it are not
    /// looked at (fewer net runs on a still). Above 1: every candidate is looked at.
    pub stop_presence: f32,
    /// Look at the whole frame too when no candidate is a hand (close-ups whose skin the
    /// classical stage missed).
    pub whole_frame_fallback: bool,
    /// When the candidates and the whole frame hold no hand, look through this many
    /// columns of windows (rows to match the frame's shape; 0 = off)…
    pub fallback_grid: usize,
    /// …each this fraction of the frame's shorter side.
    pub fallback_window: f32,
    /// Start each frame from the last frame's hand (one net run instead of a search).
    /// Right for video; wrong for unrelated stills, where `classify` turns it off.
    pub track: bool,
    /// The finger rules.
    pub rules: LandmarkRules,
}

impl Default for VerifierConfig {
    fn default() -> Self {
        VerifierConfig {
            enabled: true,
            work_width: 160,
            work_height: 120,
            max_candidates: 6,
            box_margin: 1.5,
            refine: 2,
            refine_scale: 1.3,
            refine_upright: true,
            polish: 0,
            extra_margin: 0.0,
            min_presence: 0.5,
            stop_presence: 0.8,
            whole_frame_fallback: true,
            fallback_grid: 3,
            fallback_window: 0.6,
            track: true,
            rules: LandmarkRules::default(),
        }
    }
}

/// Why a model cannot serve as the landmark net.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LandmarkNetError {
    /// The bytes are not a valid model.
    #[error("the landmark model could not be read: {0}")]
    Model(#[from] NnError),
    /// The input is not a square RGB image.
    #[error("the landmark model takes input {actual:?}, expected [side, side, 3]")]
    InputShape {
        /// The model's input shape.
        actual: [usize; 3],
    },
    /// A required output is missing.
    #[error("the landmark model has no output {name:?} (is it hand_landmark_*.hrcnn?)")]
    MissingOutput {
        /// The output's name.
        name: &'static str,
    },
}

/// One net run: where it looked and what it saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct NetRun {
    pub(crate) roi: Roi,
    pub(crate) presence: f32,
    pub(crate) handedness: f32,
    pub(crate) points: [[f32; 3]; LANDMARKS],
    /// The candidate this crop came from, if any.
    pub(crate) candidate: Option<usize>,
}

/// The landmark net with its buffers.
pub struct LandmarkNet {
    model: Model,
    ws: Workspace,
    input: Vec<f32>,
    side: usize,
    outputs: [usize; 3],
}

impl core::fmt::Debug for LandmarkNet {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LandmarkNet")
            .field("side", &self.side)
            .field("macs", &self.model.macs())
            .finish_non_exhaustive()
    }
}

impl Clone for LandmarkNet {
    fn clone(&self) -> Self {
        LandmarkNet {
            model: self.model.clone(),
            ws: Workspace::new(&self.model),
            input: self.input.clone(),
            side: self.side,
            outputs: self.outputs,
        }
    }
}

impl LandmarkNet {
    /// Checks that `model` is a hand landmark net and allocates its buffers.
    pub fn new(model: Model) -> Result<LandmarkNet, LandmarkNetError> {
        let shape = model.input_shape();
        if shape[0] != shape[1] || shape[2] != 3 || shape[0] == 0 {
            return Err(LandmarkNetError::InputShape { actual: shape });
        }
        let find = |name: &'static str| {
            model
                .output_index(name)
                .ok_or(LandmarkNetError::MissingOutput { name })
        };
        let outputs = [
            find(OUT_LANDMARKS)?,
            find(OUT_PRESENCE)?,
            find(OUT_HANDEDNESS)?,
        ];
        let ws = Workspace::new(&model);
        Ok(LandmarkNet {
            input: alloc::vec![0.0; shape[0] * shape[1] * 3],
            side: shape[0],
            ws,
            model,
            outputs,
        })
    }

    /// Reads a `.hrcnn` model (see [`crate::nn`]) and checks it.
    pub fn from_bytes(bytes: &[u8]) -> Result<LandmarkNet, LandmarkNetError> {
        LandmarkNet::new(Model::from_bytes(bytes)?)
    }

    /// Multiply-adds per run, for reports.
    #[must_use]
    pub fn macs(&self) -> u64 {
        self.model.macs()
    }

    /// Runs the net once on `roi` of `frame`: the 21 landmarks in frame pixels (`z`
    /// relative to the wrist, scaled to pixels like `x` and `y`; larger is farther from the
    /// camera) and the hand-presence score. `None` when the ROI is unusable
    /// ([`Roi::is_sane`]) or the net's output is not finite. The same run the recogniser
    /// makes, for callers outside it (the assembly hand tracker).
    pub fn landmarks(
        &mut self,
        frame: &ImageView<'_>,
        roi: Roi,
    ) -> Option<([[f32; 3]; LANDMARKS], f32)> {
        self.run(frame, roi, None).map(|r| (r.points, r.presence))
    }

    /// Runs the net on `roi` of `frame`; `None` when the ROI is unusable.
    pub(crate) fn run(
        &mut self,
        frame: &ImageView<'_>,
        roi: Roi,
        candidate: Option<usize>,
    ) -> Option<NetRun> {
        if !roi.is_sane(frame.width(), frame.height()) {
            return None;
        }
        sample_roi(frame, &roi, self.side, &mut self.input);
        self.model.run(&self.input, &mut self.ws).ok()?;
        let lm = self.ws.output(self.outputs[0]);
        let presence = *self.ws.output(self.outputs[1]).first()?;
        let handedness = *self.ws.output(self.outputs[2]).first()?;
        if lm.len() < LANDMARKS * 3 || !presence.is_finite() {
            return None;
        }
        let side = self.side as f32;
        let k = roi.size / side;
        let mut points = [[0.0f32; 3]; LANDMARKS];
        for (p, xyz) in points.iter_mut().zip(lm.chunks_exact(3)) {
            let [x, y] = roi.to_frame(xyz[0], xyz[1], side);
            *p = [x, y, xyz[2] * k];
        }
        if points.iter().flatten().any(|v| !v.is_finite()) {
            return None;
        }
        Some(NetRun {
            roi,
            presence,
            handedness,
            points,
            candidate,
        })
    }
}
