//! The fitted parameters of the assembly classifier: one small versioned JSON file that
//! `assembly fit` writes and `understand`, `motion` and the training page load.
//!
//! Two hand models, because their lengths are in different units: `tracks` for image point
//! tracks (pixels, reference axis the camera's), `joints` for hand joints in the base
//! plate's frame (millimetres, reference axis the plate's normal). `parts` holds the
//! visibility likelihoods, `temporal` the filter and segmenter.

use alloc::string::{String, ToString};
use alloc::vec::Vec;
use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::fusion::{argmax, softmax, ClassLikelihoods, Gaussian};
use super::motion::{motion_histogram, MotionConfig, MotionError};
use super::temporal::TemporalConfig;
use super::understand::TrackedPoint;
use super::Action;

/// The file format's version: a file of another version is refused with a message.
pub const PARAMS_VERSION: u32 = 1;

/// Variance floor of fitted likelihoods: keeps a bin that never varied in the fitting data
/// from vetoing a class by itself.
pub const VAR_FLOOR: f32 = 0.01;

/// The design's flat Other reference for the motion histogram (every bin 0.5).
pub const FLAT_OTHER: f32 = 0.5;

/// A hand-motion model: how the histogram is taken and its likelihood per class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandModel {
    /// The histogram's shape.
    pub motion: MotionConfig,
    /// Which point of the hand is tracked (for joints; image tracks are one point already).
    #[serde(default)]
    pub point: TrackedPoint,
    /// p(y | c).
    pub likelihoods: ClassLikelihoods,
}

impl HandModel {
    /// log p(y | c) of a track's window (the last `motion.window` positions are used).
    ///
    /// # Errors
    /// The track is too short or not finite, or the reference has no direction.
    pub fn log_likelihoods(
        &self,
        track: &[Vec3],
        reference: Vec3,
    ) -> Result<[f32; 3], MotionError> {
        let start = track.len().saturating_sub(self.motion.window);
        let h = motion_histogram(&track[start..], reference, &self.motion)?;
        self.likelihoods
            .log_likelihoods(&h)
            .ok_or(MotionError::BadConfig(
                "the histogram does not fit the fitted likelihoods",
            ))
    }

    /// p(c | y) with a uniform prior, and the winning class.
    ///
    /// # Errors
    /// As [`HandModel::log_likelihoods`].
    pub fn classify(
        &self,
        track: &[Vec3],
        reference: Vec3,
    ) -> Result<([f32; 3], Action), MotionError> {
        let p = softmax(self.log_likelihoods(track, reference)?);
        Ok((p, argmax(&p)))
    }

    /// Fits the likelihoods from labelled tracks, choosing `still_extent` among
    /// `still_candidates` (ascending) by accuracy on the same tracks: the candidate whose
    /// worst accuracy over itself and its neighbours is highest (ties: the first), since a
    /// threshold at the edge of a cliff does not carry over to new data. Other keeps the
    /// design's flat reference. Tracks too short for the window are skipped. Returns the
    /// model and its accuracy on the tracks.
    ///
    /// # Errors
    /// [`FitError`] when the base config is bad or a class has no usable track.
    pub fn fit(
        tracks: &[(Action, Vec<Vec3>)],
        reference: Vec3,
        base: MotionConfig,
        still_candidates: &[f32],
    ) -> Result<(HandModel, f32), FitError> {
        base.validate().map_err(FitError::Motion)?;
        let candidates: Vec<f32> = if still_candidates.is_empty() {
            alloc::vec![base.still_extent]
        } else {
            still_candidates.to_vec()
        };
        let mut fitted: Vec<(HandModel, f32)> = Vec::with_capacity(candidates.len());
        for still in candidates {
            let motion = MotionConfig {
                still_extent: still,
                ..base
            };
            motion.validate().map_err(FitError::Motion)?;
            fitted.push(HandModel::fit_with(tracks, reference, motion)?);
        }
        let worst_near = |k: usize| {
            let lo = k.saturating_sub(1);
            let hi = (k + 1).min(fitted.len() - 1);
            fitted[lo..=hi]
                .iter()
                .map(|(_, a)| *a)
                .fold(f32::INFINITY, f32::min)
        };
        let mut best = 0;
        for k in 1..fitted.len() {
            if worst_near(k) > worst_near(best) {
                best = k;
            }
        }
        Ok(fitted.swap_remove(best))
    }

    /// Fits the likelihoods for one motion config; returns the model and its accuracy on
    /// the tracks.
    ///
    /// # Errors
    /// [`FitError::MissingClass`] when a class has no usable track.
    pub fn fit_with(
        tracks: &[(Action, Vec<Vec3>)],
        reference: Vec3,
        motion: MotionConfig,
    ) -> Result<(HandModel, f32), FitError> {
        let samples: Vec<(Action, Vec<f32>)> = tracks
            .iter()
            .filter_map(|(c, t)| {
                let start = t.len().saturating_sub(motion.window);
                motion_histogram(&t[start..], reference, &motion)
                    .ok()
                    .map(|h| (*c, h))
            })
            .collect();
        let likelihoods = ClassLikelihoods::fit(&samples, VAR_FLOOR, Some(FLAT_OTHER))
            .ok_or(FitError::MissingClass)?;
        let right = samples
            .iter()
            .filter(|(c, h)| {
                likelihoods
                    .log_likelihoods(h)
                    .is_some_and(|l| argmax(&l) == *c)
            })
            .count();
        let accuracy = right as f32 / samples.len().max(1) as f32;
        Ok((
            HandModel {
                motion,
                point: TrackedPoint::default(),
                likelihoods,
            },
            accuracy,
        ))
    }

    fn check(&self, which: &'static str) -> Result<(), ParamsError> {
        self.motion
            .validate()
            .map_err(|e| ParamsError::Invalid(which, e.to_string()))?;
        match self.likelihoods.dims() {
            Some(d) if d == self.motion.bins() => Ok(()),
            _ => Err(ParamsError::Invalid(
                which,
                alloc::format!(
                    "every class needs {} finite means and positive variances (θ bins + parallel + still)",
                    self.motion.bins()
                ),
            )),
        }
    }
}

/// The parts-state model: p(x | c) of the visibility vector, one entry per part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartsModel {
    /// The parts in the order of x's entries.
    pub parts: Vec<String>,
    /// p(x | c).
    pub likelihoods: ClassLikelihoods,
}

impl PartsModel {
    /// The design's hand-set model (Table I): Screw (gear 1, shaft 0, base 0), Insert
    /// (0, 0, 0), Other (1, 1, 1), each with variance 0.1.
    #[must_use]
    pub fn design() -> PartsModel {
        let g = |m: [f32; 3]| Gaussian {
            mean: m.to_vec(),
            var: alloc::vec![0.1; 3],
        };
        PartsModel {
            parts: ["gear", "shaft", "base"].map(String::from).to_vec(),
            likelihoods: ClassLikelihoods {
                screw: g([1.0, 0.0, 0.0]),
                insert: g([0.0, 0.0, 0.0]),
                other: g([1.0, 1.0, 1.0]),
            },
        }
    }

    /// Fits the likelihoods from labelled visibility vectors.
    ///
    /// # Errors
    /// [`FitError::MissingClass`] when a class has no sample or lengths differ.
    pub fn fit(parts: Vec<String>, samples: &[(Action, Vec<f32>)]) -> Result<PartsModel, FitError> {
        let likelihoods =
            ClassLikelihoods::fit(samples, VAR_FLOOR, None).ok_or(FitError::MissingClass)?;
        if likelihoods.dims() != Some(parts.len()) {
            return Err(FitError::MissingClass);
        }
        Ok(PartsModel { parts, likelihoods })
    }

    fn check(&self) -> Result<(), ParamsError> {
        match self.likelihoods.dims() {
            Some(d) if d == self.parts.len() => Ok(()),
            _ => Err(ParamsError::Invalid(
                "parts",
                alloc::format!(
                    "every class needs one finite mean and positive variance per part ({} parts)",
                    self.parts.len()
                ),
            )),
        }
    }
}

/// Everything the classifier needs, as stored in the parameter file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AssemblyParams {
    /// [`PARAMS_VERSION`].
    pub version: u32,
    /// Where the figures came from, for people reading the file.
    #[serde(default)]
    pub fitted_on: String,
    /// The hand model of image point tracks (pixels).
    #[serde(default)]
    pub tracks: Option<HandModel>,
    /// The hand model of hand joints in the base plate's frame (millimetres).
    #[serde(default)]
    pub joints: Option<HandModel>,
    /// The parts-state model.
    #[serde(default)]
    pub parts: Option<PartsModel>,
    /// The temporal filter and segmenter.
    #[serde(default)]
    pub temporal: TemporalConfig,
}

/// Why a parameter file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    /// Not JSON of this shape.
    #[error("the assembly parameter file is not valid: {0}; write a new one with `hrc-station assembly fit`")]
    Parse(String),
    /// Another format version.
    #[error("the assembly parameter file is version {found}, this build reads version {PARAMS_VERSION}; refit it with `hrc-station assembly fit`")]
    Version {
        /// The file's version.
        found: u32,
    },
    /// A section is inconsistent.
    #[error("the assembly parameter file's `{0}` section is invalid: {1}; refit it with `hrc-station assembly fit`")]
    Invalid(&'static str, String),
}

/// Why a fit failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// A class has no usable sample.
    #[error("every class (screw, insert, other) needs at least one labelled sample long enough for the motion window")]
    MissingClass,
    /// The motion config is bad.
    #[error("{0}")]
    Motion(MotionError),
}

/// The parameter file shipped with this build (`core/assets/assembly-params.json`, written
/// by `scripts/fit-assembly.sh`).
pub const SHIPPED_PARAMS: &str = include_str!("../../assets/assembly-params.json");

impl AssemblyParams {
    /// The shipped parameters.
    ///
    /// # Errors
    /// Only if the shipped file were broken (a test guards it).
    pub fn shipped() -> Result<AssemblyParams, ParamsError> {
        AssemblyParams::from_json(SHIPPED_PARAMS)
    }

    /// Parses and checks a parameter file.
    ///
    /// # Errors
    /// [`ParamsError`] saying what to do.
    pub fn from_json(text: &str) -> Result<AssemblyParams, ParamsError> {
        #[derive(Deserialize)]
        struct Versioned {
            version: u32,
        }
        let v: Versioned =
            serde_json::from_str(text).map_err(|e| ParamsError::Parse(alloc::format!("{e}")))?;
        if v.version != PARAMS_VERSION {
            return Err(ParamsError::Version { found: v.version });
        }
        let p: AssemblyParams =
            serde_json::from_str(text).map_err(|e| ParamsError::Parse(alloc::format!("{e}")))?;
        p.check()?;
        Ok(p)
    }

    /// The file's text, pretty-printed.
    #[must_use]
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks every section.
    ///
    /// # Errors
    /// [`ParamsError::Invalid`] naming the section.
    pub fn check(&self) -> Result<(), ParamsError> {
        if let Some(t) = &self.tracks {
            t.check("tracks")?;
        }
        if let Some(j) = &self.joints {
            j.check("joints")?;
        }
        if let Some(p) = &self.parts {
            p.check()?;
        }
        self.temporal
            .validate()
            .map_err(|e| ParamsError::Invalid("temporal", String::from(e)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::TAU;

    fn circle(phase: f32, r: f32) -> Vec<Vec3> {
        (0..16)
            .map(|k| {
                let a = phase + TAU * 0.8 * k as f32 / 16.0;
                Vec3::new(r * libm::cosf(a), r * libm::sinf(a), 0.0)
            })
            .collect()
    }

    fn line(dir: f32, speed: f32) -> Vec<Vec3> {
        (0..16)
            .map(|k| Vec3::new(libm::cosf(dir), libm::sinf(dir), 0.0) * speed * k as f32)
            .collect()
    }

    fn still(seed: u32) -> Vec<Vec3> {
        (0..16)
            .map(|k| {
                Vec3::new(
                    ((k * 7 + seed) % 3) as f32,
                    ((k * 5 + seed) % 2) as f32,
                    0.0,
                )
            })
            .collect()
    }

    fn labelled() -> Vec<(Action, Vec<Vec3>)> {
        let mut v = Vec::new();
        for k in 0..6 {
            v.push((Action::Screw, circle(k as f32, 30.0 + 5.0 * k as f32)));
            v.push((Action::Insert, line(k as f32, 4.0 + k as f32)));
            v.push((Action::Other, still(k)));
        }
        v
    }

    #[test]
    fn a_fitted_hand_model_separates_circles_lines_and_stillness() {
        let (model, accuracy) = HandModel::fit(
            &labelled(),
            Vec3::Z,
            MotionConfig::default(),
            &[1.0, 3.0, 6.0],
        )
        .unwrap();
        assert_eq!(accuracy, 1.0);
        assert_eq!(
            model.classify(&circle(2.5, 33.0), Vec3::Z).unwrap().1,
            Action::Screw
        );
        assert_eq!(
            model.classify(&line(0.3, 6.0), Vec3::Z).unwrap().1,
            Action::Insert
        );
        assert_eq!(model.classify(&still(9), Vec3::Z).unwrap().1, Action::Other);
    }

    #[test]
    fn the_shipped_file_loads_and_has_a_tracks_model() {
        let p = AssemblyParams::shipped().unwrap();
        assert!(p.tracks.is_some());
        assert_eq!(AssemblyParams::from_json(&p.to_json()).unwrap(), p);
    }

    #[test]
    fn a_fit_without_a_class_is_refused() {
        let only_screw: Vec<_> = labelled()
            .into_iter()
            .filter(|(c, _)| *c == Action::Screw)
            .collect();
        assert_eq!(
            HandModel::fit(&only_screw, Vec3::Z, MotionConfig::default(), &[]).unwrap_err(),
            FitError::MissingClass
        );
    }

    #[test]
    fn the_file_round_trips_and_bad_files_are_refused_with_a_reason() {
        let (model, _) =
            HandModel::fit(&labelled(), Vec3::Z, MotionConfig::default(), &[]).unwrap();
        let params = AssemblyParams {
            version: PARAMS_VERSION,
            fitted_on: String::from("unit test"),
            tracks: Some(model),
            joints: None,
            parts: Some(PartsModel::design()),
            temporal: TemporalConfig::default(),
        };
        let text = params.to_json();
        assert_eq!(AssemblyParams::from_json(&text).unwrap(), params);

        assert!(matches!(
            AssemblyParams::from_json("{"),
            Err(ParamsError::Parse(_))
        ));
        let v2 = text.replacen("\"version\": 1", "\"version\": 2", 1);
        assert_eq!(
            AssemblyParams::from_json(&v2),
            Err(ParamsError::Version { found: 2 })
        );
        let mut bad = params.clone();
        if let Some(t) = &mut bad.tracks {
            t.likelihoods.insert.var[0] = 0.0;
        }
        assert!(matches!(
            AssemblyParams::from_json(&bad.to_json()),
            Err(ParamsError::Invalid("tracks", _))
        ));
        let mut bad = params;
        if let Some(p) = &mut bad.parts {
            p.parts.pop();
        }
        assert!(matches!(
            AssemblyParams::from_json(&bad.to_json()),
            Err(ParamsError::Invalid("parts", _))
        ));
    }
}
