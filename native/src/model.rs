//! Finding and loading the hand landmark model, the recogniser's learned second stage.
//!
//! The model is not in the repository: `scripts/fetch-model.sh` downloads MediaPipe's
//! `@mediapipe/hands` package from the npm registry, checks it and converts it to
//! `models/*.hrcnn`. Every command takes `--model PATH` and `--no-model`; without either
//! it looks in `$HRC_MODEL`, then `models/` under the working directory, then `models/`
//! beside the repository the binary was built in. A missing default model is not an
//! error: the recogniser runs classical-only and says so once on stderr.

use anyhow::{Context, Result};
use hrc_core::recognizer::LandmarkNet;
use std::path::{Path, PathBuf};

/// The model file the commands use by default.
pub const DEFAULT_MODEL: &str = "hand_landmark_full.hrcnn";

/// `--model` / `--no-model`, shared by the commands that recognise hands.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ModelArgs {
    /// Hand landmark model (.hrcnn, made by scripts/fetch-model.sh) for the learned second
    /// stage. Default: $HRC_MODEL, else models/hand_landmark_full.hrcnn.
    #[arg(long, value_name = "PATH")]
    pub model: Option<PathBuf>,
    /// Classical recogniser only: do not load a landmark model.
    #[arg(long, conflicts_with = "model")]
    pub no_model: bool,
}

/// Where the default model would be, first hit wins.
#[must_use]
pub fn default_model_paths() -> Vec<PathBuf> {
    let mut paths = Vec::new();
    if let Some(p) = std::env::var_os("HRC_MODEL") {
        paths.push(PathBuf::from(p));
    }
    paths.push(Path::new("models").join(DEFAULT_MODEL));
    // The repository this binary was built from (target/<profile>/hrc-station).
    paths.push(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../models")
            .join(DEFAULT_MODEL),
    );
    paths
}

/// Reads and checks a model file.
pub fn load(path: &Path) -> Result<LandmarkNet> {
    let bytes = std::fs::read(path).with_context(|| {
        format!(
            "reading the landmark model {} (make it with scripts/fetch-model.sh)",
            path.display()
        )
    })?;
    LandmarkNet::from_bytes(&bytes).with_context(|| {
        format!(
            "{} is not a usable hand landmark model; run scripts/fetch-model.sh again",
            path.display()
        )
    })
}

impl ModelArgs {
    /// The landmark net these arguments ask for: an explicit `--model` must load; the
    /// default is used when present, else `None` with a notice on stderr.
    pub fn load(&self) -> Result<Option<LandmarkNet>> {
        if self.no_model {
            return Ok(None);
        }
        if let Some(p) = &self.model {
            return load(p).map(Some);
        }
        let paths = default_model_paths();
        match paths.iter().find(|p| p.is_file()) {
            Some(p) => load(p).map(Some),
            None => {
                eprintln!(
                    "note: no hand landmark model found ({}); recognising with the classical \
                     stage only. Run scripts/fetch-model.sh for the learned second stage.",
                    paths
                        .iter()
                        .map(|p| p.display().to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                );
                Ok(None)
            }
        }
    }
}
