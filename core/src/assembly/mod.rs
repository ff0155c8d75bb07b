//! Assembly understanding: what a person demonstrating the gear unit is doing, frame by
//! frame (Screw / Insert / Other), from the hand's motion and the parts' state.
//!
//! * [`pca`] — the first principal axis of a chunk of 3-D points (symmetric eigen solver).
//! * [`motion`] — the motion histogram of a track: chunk axes, their normals, θ to the
//!   base's axis.
//! * [`demo`] — synthetic demonstration videos: a scripted take of the assembly, rendered
//!   with its truth (class, part poses, the working hand's joints).
//! * [`hand`] — the hand's 21 landmarks: MediaPipe's net found and tracked over the frame,
//!   lifted to the table frame; the net's measured error for synthetic joints.
//! * [`fusion`] — the per-class Gaussian likelihoods and their naive-Bayes fusion.
//! * [`params`] — the fitted likelihood parameters, a small versioned JSON file.
//! * [`temporal`] — the HMM forward filter over per-frame posteriors, and the segmenter.
//! * [`tracks`] — point-track files (`hand-tracks/tracks.csv` and its like).
//! * [`observe`] — one frame's parts matches and hand as an observation (every shell's
//!   path).
//! * [`understand`] — the streaming classifier: observations in, per-frame results and
//!   task segments out.
use serde::{Deserialize, Serialize};

/// What the demonstrating person is doing at one moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Action {
    /// The shaft turned into the base plate.
    Screw,
    /// The gear pushed onto the shaft.
    Insert,
    /// Reaching, holding, resting: anything else.
    Other,
}

impl Action {
    /// The three classes in a fixed order (the order of every per-class array).
    pub const ALL: [Action; 3] = [Action::Screw, Action::Insert, Action::Other];

    /// Lower-case name, as in JSON and on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Action::Screw => "screw",
            Action::Insert => "insert",
            Action::Other => "other",
        }
    }

    /// Parses a lower-case name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Action> {
        Action::ALL.into_iter().find(|a| a.name() == name)
    }

    /// Position in [`Action::ALL`].
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }
}

pub mod demo;
pub mod fusion;
pub mod hand;
pub mod motion;
pub mod observe;
pub mod params;
pub mod pca;
pub mod temporal;
pub mod tracks;
pub mod understand;
