//! Per-frame observations for the classifier: the parts from the LINEMOD detector, the
//! hand's joints from the demonstration's truth (with the net's measured noise) or from
//! the landmark net.

use super::read_text;
use crate::parts::library;
use anyhow::{bail, Context, Result};
use hrc_core::assembly::observe::sightings_from;
use hrc_core::assembly::understand::PartSighting;
use hrc_core::assembly::Action;
use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::parts::camera::CameraCalibration;
use hrc_core::parts::detect::{Detection, DetectorConfig, PartDetector, PartLibrary};
use hrc_core::recognizer::landmarks::LANDMARKS;
use std::path::Path;

pub use hrc_core::assembly::observe::PART_ORDER;

/// The parts half: the built-in parts found in each frame.
#[derive(Debug)]
pub struct PartsObserver {
    library: PartLibrary,
    detector: PartDetector,
    calibration: Option<CameraCalibration>,
    found: Vec<Detection>,
}

impl PartsObserver {
    /// The built-in parts' templates (rendered in memory) and the table calibration that
    /// turns matches into table poses.
    ///
    /// # Errors
    /// The templates could not be built.
    pub fn built_in(calibration: Option<CameraCalibration>) -> Result<PartsObserver> {
        let config = DetectorConfig::default();
        let library = library::built_in(&PART_ORDER, &config.linemod)?;
        Ok(PartsObserver {
            library,
            detector: PartDetector::new(config),
            calibration,
            found: Vec::new(),
        })
    }

    /// The parts in `rgb` (`width × height` RGB8), in [`PART_ORDER`].
    ///
    /// # Errors
    /// The buffer does not match the size.
    pub fn observe(&mut self, rgb: &[u8], width: u32, height: u32) -> Result<Vec<PartSighting>> {
        let view = ImageView::packed(rgb, width, height, PixelFormat::Rgb8)
            .map_err(|e| anyhow::anyhow!("frame {width}×{height}: {e}"))?;
        self.detector.detect(
            view,
            &self.library,
            self.calibration.as_ref(),
            &mut self.found,
        );
        Ok(sightings_from(&self.library, &self.found))
    }
}

/// One line of a demonstration's `truth.jsonl`.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthFrame {
    /// The labelled class.
    pub class: Action,
    /// The working hand's joints, table frame, millimetres.
    pub joints: Option<[[f32; 3]; LANDMARKS]>,
}

/// Reads `truth.jsonl` as `assembly render --demo` writes it.
///
/// # Errors
/// The file cannot be read, or a line is not a truth line (the message names the line).
pub fn read_truth(path: &Path) -> Result<Vec<TruthFrame>> {
    let text = read_text(path)?;
    let mut out = Vec::new();
    for (i, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let at = || format!("{} line {}", path.display(), i + 1);
        let v: serde_json::Value = serde_json::from_str(line).with_context(at)?;
        let class = v["class"]
            .as_str()
            .and_then(Action::from_name)
            .with_context(|| format!("{}: no \"class\" of screw, insert or other", at()))?;
        let joints = match v.get("joints") {
            None | Some(serde_json::Value::Null) => None,
            Some(j) => {
                let rows: Vec<[f32; 3]> = serde_json::from_value(j.clone())
                    .with_context(|| format!("{}: \"joints\" is not a list of [x, y, z]", at()))?;
                let joints: [[f32; 3]; LANDMARKS] = rows.try_into().map_err(|r: Vec<_>| {
                    anyhow::anyhow!("{}: {} joints, expected {LANDMARKS}", at(), r.len())
                })?;
                if joints.iter().flatten().any(|v| !v.is_finite()) {
                    bail!("{}: a joint is not finite", at());
                }
                Some(joints)
            }
        };
        out.push(TruthFrame { class, joints });
    }
    Ok(out)
}

/// Standard normal draws for the synthetic joint noise (the shell's randomness, seeded so a
/// run is repeatable).
#[derive(Debug, Clone)]
pub struct NormalDraws {
    state: u64,
    spare: Option<f32>,
}

impl NormalDraws {
    /// Draws from `seed`.
    #[must_use]
    pub fn new(seed: u64) -> NormalDraws {
        NormalDraws {
            state: seed ^ 0x9E37_79B9_7F4A_7C15,
            spare: None,
        }
    }

    fn uniform(&mut self) -> f32 {
        // SplitMix64.
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 40) as f32 + 0.5) / (1u64 << 24) as f32
    }

    /// The next standard normal draw (Box–Muller).
    pub fn next_normal(&mut self) -> f32 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u, v) = (self.uniform(), self.uniform());
        let r = (-2.0 * u.ln()).sqrt();
        let a = std::f32::consts::TAU * v;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }
}
