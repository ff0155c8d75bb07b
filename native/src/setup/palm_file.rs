//! The skin calibration as a file: the training page's format (`{"version": 1, "model":
//! {...}}`), so either can use the other's; written by `hrc-station calibrate`, read by `run`
//! and `sim` (`--skin-calibration`, `[skin] calibration`).

use crate::error::CalibrationError;
use hrc_core::image::skin::ChromaGaussian;
use hrc_core::recognizer::{decode_calibration, CalibrationFileError, SavedCalibration};
use std::path::Path;

/// Where `calibrate` writes when neither `--out` nor the config names a file: beside the
/// config, where `[skin] calibration = "skin-calibration.json"` finds it.
pub const DEFAULT_CALIBRATION_FILE: &str = "skin-calibration.json";

/// The calibration file as JSON text.
#[must_use]
pub fn to_json(model: &ChromaGaussian) -> String {
    // Five finite floats and an integer always serialise.
    serde_json::to_string_pretty(&SavedCalibration::new(*model)).unwrap_or_default()
}

/// Parses and checks calibration JSON; `path` only names the file in errors.
///
/// # Errors
/// [`CalibrationError::Parse`], [`CalibrationError::Version`] or
/// [`CalibrationError::BadModel`].
pub fn from_json(path: &Path, text: &str) -> Result<ChromaGaussian, CalibrationError> {
    let path = path.to_path_buf();
    decode_calibration(text.as_bytes()).map_err(|e| match e {
        CalibrationFileError::Version { found, expected } => CalibrationError::Version {
            path,
            found,
            expected,
        },
        CalibrationFileError::Model(error) => CalibrationError::BadModel { path, error },
        CalibrationFileError::Malformed(message) => CalibrationError::Parse { path, message },
        other => CalibrationError::Parse {
            path,
            message: other.to_string(),
        },
    })
}

/// Reads and checks a calibration file.
///
/// # Errors
/// [`CalibrationError::Read`], or what [`from_json`] finds.
pub fn load_calibration(path: &Path) -> Result<ChromaGaussian, CalibrationError> {
    let text = std::fs::read_to_string(path).map_err(|reason| CalibrationError::Read {
        path: path.to_path_buf(),
        reason,
    })?;
    from_json(path, &text)
}

/// Writes a calibration file (through a temporary file, so an old one is never left half
/// written).
///
/// # Errors
/// [`CalibrationError::Write`].
pub fn save_calibration(path: &Path, model: &ChromaGaussian) -> Result<(), CalibrationError> {
    crate::write_replacing(path, (to_json(model) + "\n").as_bytes()).map_err(|reason| {
        CalibrationError::Write {
            path: path.to_path_buf(),
            reason,
        }
    })
}

/// Mean and spread of a model, for people.
#[must_use]
pub fn describe(m: &ChromaGaussian) -> String {
    format!(
        "Cb {:5.1} ± {:4.1}  Cr {:5.1} ± {:4.1}  cov {:6.1}",
        m.mean_cb,
        m.var_cb.max(0.0).sqrt(),
        m.mean_cr,
        m.var_cr.max(0.0).sqrt(),
        m.cov
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::StationConfig;
    use crate::startup::use_skin_calibration;
    use hrc_core::recognizer::Recognizer;
    use std::path::PathBuf;

    #[test]
    fn a_calibration_round_trips_through_its_file() {
        let model = ChromaGaussian {
            mean_cb: 103.25,
            mean_cr: 158.5,
            var_cb: 9.75,
            var_cr: 12.0,
            cov: -1.5,
        };
        let json = to_json(&model);
        let saved: SavedCalibration = serde_json::from_str(&json).unwrap();
        assert_eq!(saved.version, hrc_core::recognizer::CALIBRATION_VERSION);
        assert_eq!(from_json(Path::new("x"), &json).unwrap(), model);
        let dir = temp_dir("roundtrip");
        let file = dir.join("skin.json");
        save_calibration(&file, &model).unwrap();
        assert_eq!(load_calibration(&file).unwrap(), model);
        // The training page's export loads too.
        let page = "{\"version\":1,\"model\":{\"mean_cb\":103.25,\"mean_cr\":158.5,\
                    \"var_cb\":9.75,\"var_cr\":12.0,\"cov\":-1.5}}";
        assert_eq!(from_json(Path::new("page"), page).unwrap(), model);
        let _ = std::fs::remove_dir_all(&dir);
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("hrc-calib-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_missing_or_corrupt_file_says_what_to_do() {
        let dir = temp_dir("bad");
        let missing = dir.join("none.json");
        let e = load_calibration(&missing).unwrap_err();
        assert!(matches!(e, CalibrationError::Read { .. }), "{e:?}");
        let file = dir.join("bad.json");
        let mut errors = vec![e];
        let mut bad = |text: &str| {
            std::fs::write(&file, text).unwrap();
            let e = load_calibration(&file).unwrap_err();
            let kind = match e {
                CalibrationError::Parse { .. } => "parse",
                CalibrationError::Version {
                    found: 2,
                    expected: 1,
                    ..
                } => "version",
                CalibrationError::BadModel { .. } => "model",
                _ => "other",
            };
            errors.push(e);
            kind
        };
        assert_eq!(bad("{\"version\": 1, \"model\": {\"mean"), "parse");
        assert_eq!(bad("{\"version\": 1}"), "parse");
        assert_eq!(bad("{\"version\": 2, \"model\": 7}"), "version");
        assert_eq!(
            bad("{\"version\":1,\"model\":{\"mean_cb\":100,\"mean_cr\":150,\
                 \"var_cb\":-4,\"var_cr\":9,\"cov\":0}}"),
            "model"
        );
        for e in errors {
            let msg = e.to_string();
            assert!(msg.contains("hrc-station calibrate"), "{msg}");
            assert!(msg.contains("[skin] calibration"), "{msg}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_flag_overrides_the_config_and_a_bad_file_changes_nothing() {
        let dir = temp_dir("choice");
        let good = dir.join("good.json");
        let model = ChromaGaussian {
            mean_cb: 100.0,
            ..ChromaGaussian::PRIOR
        };
        save_calibration(&good, &model).unwrap();
        let mut cfg = StationConfig::from_toml(Path::new("t"), "").unwrap();
        let mut r = Recognizer::default();
        let mut out = Vec::new();
        use_skin_calibration(&mut r, None, &cfg, &mut out).unwrap();
        assert_eq!(r.calibration(), None);
        cfg.skin.calibration = Some(dir.join("missing.json"));
        let e = use_skin_calibration(&mut r, None, &cfg, &mut out).unwrap_err();
        assert!(matches!(e, CalibrationError::Read { .. }), "{e:?}");
        assert_eq!(r.calibration(), None);
        use_skin_calibration(&mut r, Some(&good), &cfg, &mut out).unwrap();
        assert_eq!(r.calibration(), Some(model));
        let text = String::from_utf8(out).unwrap();
        assert!(
            text.contains("skin model: population prior (Cb 110.0"),
            "{text}"
        );
        assert!(text.contains("skin model: operator calibration"), "{text}");
        assert!(text.contains("good.json (Cb 100.0"), "{text}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    // --move-arm on the simulated bus of background's tests and a synthetic palm, on
    // simulated time.
}
