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
use hrc_core::synth::rng::SplitMix64;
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
/// run is repeatable): Box–Muller on the core's SplitMix64, unbounded tails like the net's
/// measured error (the core's `gauss` is bounded to ±3.46).
#[derive(Debug, Clone)]
pub struct NormalDraws {
    rng: SplitMix64,
    spare: Option<f32>,
}

impl NormalDraws {
    /// Draws from `seed`.
    #[must_use]
    pub fn new(seed: u64) -> NormalDraws {
        NormalDraws {
            rng: SplitMix64::new(seed ^ 0x9E37_79B9_7F4A_7C15),
            spare: None,
        }
    }

    /// Uniform in (0, 1): the midpoint of the core's 24-bit cell, never 0 (Box–Muller takes
    /// its logarithm).
    fn uniform(&mut self) -> f32 {
        self.rng.unit() + 0.5 / 16_777_216.0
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_draws_are_standard_repeatable_and_finite() {
        let draw = |seed| {
            let mut d = NormalDraws::new(seed);
            (0..20_000).map(|_| d.next_normal()).collect::<Vec<f32>>()
        };
        let a = draw(7);
        assert_eq!(a, draw(7), "the same seed gives the same draws");
        assert_ne!(a, draw(8));
        assert!(a.iter().all(|v| v.is_finite()));
        let n = a.len() as f64;
        let mean = a.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let var = a
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / n;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
        // Unbounded tails: beyond ±3.5 about 9 in 20 000 draws (bounded noise has none).
        assert!(a.iter().any(|v| v.abs() > 3.5));
    }
}
