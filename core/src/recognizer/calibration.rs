//! The skin calibration as the training page and the station save it:
//! `{"version": 1, "model": {...}}` JSON. Reading checks the version first (so data of
//! another version is reported as such, not as malformed) and validates the model.

use crate::image::skin::{ChromaGaussian, SkinModelError};
use alloc::string::ToString;
use serde::{Deserialize, Serialize};

/// The [`SavedCalibration::version`] this build writes and reads.
pub const CALIBRATION_VERSION: u32 = 1;

/// A skin calibration as saved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedCalibration {
    /// Format version, [`CALIBRATION_VERSION`].
    pub version: u32,
    /// The operator's chroma model.
    pub model: ChromaGaussian,
}

impl SavedCalibration {
    /// `model` in this build's format version.
    #[must_use]
    pub fn new(model: ChromaGaussian) -> SavedCalibration {
        SavedCalibration {
            version: CALIBRATION_VERSION,
            model,
        }
    }
}

/// Only the version, read first.
#[derive(Deserialize)]
struct VersionProbe {
    version: u32,
}

/// Why saved calibration data cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationFileError {
    /// Not JSON of the calibration's shape.
    #[error("not a saved calibration: {0}")]
    Malformed(alloc::string::String),
    /// Another format version.
    #[error("calibration format version {found}, this build reads version {expected}")]
    Version {
        /// The version in the data.
        found: u32,
        /// [`CALIBRATION_VERSION`].
        expected: u32,
    },
    /// The model is unusable (not finite, out of range, not positive definite).
    #[error(transparent)]
    Model(#[from] SkinModelError),
}

/// Reads saved calibration JSON and returns its validated model.
///
/// # Errors
/// [`CalibrationFileError`]: malformed data, another version, or an unusable model.
pub fn decode_calibration(json: &[u8]) -> Result<ChromaGaussian, CalibrationFileError> {
    let malformed = |e: serde_json::Error| CalibrationFileError::Malformed(e.to_string());
    let probe: VersionProbe = serde_json::from_slice(json).map_err(malformed)?;
    if probe.version != CALIBRATION_VERSION {
        return Err(CalibrationFileError::Version {
            found: probe.version,
            expected: CALIBRATION_VERSION,
        });
    }
    let saved: SavedCalibration = serde_json::from_slice(json).map_err(malformed)?;
    saved.model.validate()?;
    Ok(saved.model)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_rejects_what_it_cannot_use() {
        let model = ChromaGaussian::PRIOR;
        let json = serde_json::to_vec(&SavedCalibration::new(model)).unwrap();
        assert_eq!(decode_calibration(&json), Ok(model));
        assert!(matches!(
            decode_calibration(b"{\"version\": 1"),
            Err(CalibrationFileError::Malformed(_))
        ));
        assert!(matches!(
            decode_calibration(b"[]"),
            Err(CalibrationFileError::Malformed(_))
        ));
        // Another version is reported as such, whatever else the data holds.
        assert_eq!(
            decode_calibration(b"{\"version\": 2, \"model\": 5}"),
            Err(CalibrationFileError::Version {
                found: 2,
                expected: CALIBRATION_VERSION
            })
        );
        let mut bad = serde_json::to_value(SavedCalibration::new(model)).unwrap();
        bad["model"]["var_cb"] = serde_json::json!(-4.0);
        let bad = serde_json::to_vec(&bad).unwrap();
        assert!(matches!(
            decode_calibration(&bad),
            Err(CalibrationFileError::Model(_))
        ));
    }
}
