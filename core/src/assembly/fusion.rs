//! Per-class likelihoods and their naive-Bayes fusion.
//!
//! Each feature (the hand's motion histogram y, the parts' visibility vector x) has one
//! diagonal Gaussian per class, p(f | c) = N(f | μc, Σc). The posterior under a uniform
//! prior is p(c | x, y) ∝ p(x | c) · p(y | c): the features are independent given the class.
//! A feature that is missing in a frame (no hand seen) simply drops out of the product.

use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

use super::Action;

/// log(2π).
const LN_TAU: f32 = 1.837_877;

/// A diagonal Gaussian.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gaussian {
    /// The mean, one entry per dimension.
    pub mean: Vec<f32>,
    /// The variance per dimension (> 0).
    pub var: Vec<f32>,
}

impl Gaussian {
    /// The maximum-likelihood diagonal Gaussian of `samples` about their mean, each variance
    /// at least `var_floor`; `None` without samples or with samples of unequal length.
    #[must_use]
    pub fn fit<'a>(
        samples: impl IntoIterator<Item = &'a [f32]> + Clone,
        var_floor: f32,
    ) -> Option<Gaussian> {
        let mean = mean_of(samples.clone())?;
        Gaussian::fit_about(samples, mean, var_floor)
    }

    /// Like [`Gaussian::fit`], with the mean given: the variance is the mean squared
    /// deviation from it (how the design's flat Other reference is fitted).
    #[must_use]
    pub fn fit_about<'a>(
        samples: impl IntoIterator<Item = &'a [f32]>,
        mean: Vec<f32>,
        var_floor: f32,
    ) -> Option<Gaussian> {
        let mut var = alloc::vec![0.0f32; mean.len()];
        let mut n = 0usize;
        for s in samples {
            if s.len() != mean.len() {
                return None;
            }
            for ((v, x), m) in var.iter_mut().zip(s).zip(&mean) {
                *v += (x - m) * (x - m);
            }
            n += 1;
        }
        if n == 0 {
            return None;
        }
        for v in &mut var {
            *v = (*v / n as f32).max(var_floor);
        }
        Some(Gaussian { mean, var })
    }

    /// Dimensions.
    #[must_use]
    pub fn dims(&self) -> usize {
        self.mean.len()
    }

    /// Whether mean and variance have the same, non-zero length, every mean is finite and
    /// every variance finite and positive.
    #[must_use]
    pub fn is_valid(&self) -> bool {
        !self.mean.is_empty()
            && self.mean.len() == self.var.len()
            && self.mean.iter().all(|m| m.is_finite())
            && self.var.iter().all(|v| v.is_finite() && *v > 0.0)
    }

    /// log N(x | μ, Σ); `None` when `x` has another length or a non-finite entry.
    #[must_use]
    pub fn log_density(&self, x: &[f32]) -> Option<f32> {
        if x.len() != self.mean.len() || x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut l = 0.0f32;
        for ((x, m), v) in x.iter().zip(&self.mean).zip(&self.var) {
            l -= 0.5 * ((x - m) * (x - m) / v + libm::logf(*v) + LN_TAU);
        }
        Some(l)
    }
}

fn mean_of<'a>(samples: impl IntoIterator<Item = &'a [f32]>) -> Option<Vec<f32>> {
    let mut it = samples.into_iter();
    let first = it.next()?;
    let mut sum: Vec<f32> = first.to_vec();
    let mut n = 1usize;
    for s in it {
        if s.len() != sum.len() {
            return None;
        }
        for (a, x) in sum.iter_mut().zip(s) {
            *a += x;
        }
        n += 1;
    }
    for a in &mut sum {
        *a /= n as f32;
    }
    Some(sum)
}

/// One Gaussian per class for one feature, in [`Action::ALL`] order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassLikelihoods {
    /// p(f | Screw).
    pub screw: Gaussian,
    /// p(f | Insert).
    pub insert: Gaussian,
    /// p(f | Other).
    pub other: Gaussian,
}

impl ClassLikelihoods {
    /// The Gaussian of `class`.
    #[must_use]
    pub fn of(&self, class: Action) -> &Gaussian {
        match class {
            Action::Screw => &self.screw,
            Action::Insert => &self.insert,
            Action::Other => &self.other,
        }
    }

    /// The dimension all three share; `None` when they differ or one is invalid.
    #[must_use]
    pub fn dims(&self) -> Option<usize> {
        let d = self.screw.dims();
        Action::ALL
            .iter()
            .all(|c| self.of(*c).is_valid() && self.of(*c).dims() == d)
            .then_some(d)
    }

    /// log p(f | c) for the three classes; `None` when `f` does not fit.
    #[must_use]
    pub fn log_likelihoods(&self, f: &[f32]) -> Option<[f32; 3]> {
        Some([
            self.screw.log_density(f)?,
            self.insert.log_density(f)?,
            self.other.log_density(f)?,
        ])
    }

    /// Fits one Gaussian per class from labelled samples. `flat_other`: the Other class
    /// keeps the design's flat reference (every entry this value) and only its variance is
    /// fitted. `None` when a class has no sample or the samples' lengths differ.
    #[must_use]
    pub fn fit(
        samples: &[(Action, Vec<f32>)],
        var_floor: f32,
        flat_other: Option<f32>,
    ) -> Option<ClassLikelihoods> {
        let of = |c: Action| {
            samples
                .iter()
                .filter(move |(a, _)| *a == c)
                .map(|(_, f)| f.as_slice())
        };
        let screw = Gaussian::fit(of(Action::Screw), var_floor)?;
        let insert = Gaussian::fit(of(Action::Insert), var_floor)?;
        let other = match flat_other {
            Some(v) => {
                Gaussian::fit_about(of(Action::Other), alloc::vec![v; screw.dims()], var_floor)?
            }
            None => Gaussian::fit(of(Action::Other), var_floor)?,
        };
        let fitted = ClassLikelihoods {
            screw,
            insert,
            other,
        };
        fitted.dims().map(|_| fitted)
    }
}

/// The posterior over the classes from per-feature log-likelihoods, uniform prior: the
/// normalised product of the likelihoods. Without any feature it is uniform.
#[must_use]
pub fn posterior(log_likelihoods: &[[f32; 3]]) -> [f32; 3] {
    let mut sum = [0.0f32; 3];
    for l in log_likelihoods {
        for (s, v) in sum.iter_mut().zip(l) {
            *s += v;
        }
    }
    softmax(sum)
}

/// exp(l) normalised to sum 1, stable for any finite logs.
#[must_use]
pub fn softmax(l: [f32; 3]) -> [f32; 3] {
    let m = l.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    if !m.is_finite() {
        return [1.0 / 3.0; 3];
    }
    let e = l.map(|v| libm::expf(v - m));
    let s: f32 = e.iter().sum();
    e.map(|v| v / s)
}

/// The class with the highest probability (ties: the first in [`Action::ALL`]).
#[must_use]
pub fn argmax(p: &[f32; 3]) -> Action {
    let mut best = 0;
    for k in 1..3 {
        if p[k] > p[best] {
            best = k;
        }
    }
    Action::ALL[best]
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;

    fn g(mean: &[f32], var: &[f32]) -> Gaussian {
        Gaussian {
            mean: mean.to_vec(),
            var: var.to_vec(),
        }
    }

    #[test]
    fn log_density_is_the_normal_density() {
        let n = g(&[1.0], &[4.0]);
        // N(3 | 1, 4) = exp(-0.5) / sqrt(2π·4)
        let expected = libm::logf(libm::expf(-0.5) / libm::sqrtf(core::f32::consts::TAU * 4.0));
        assert!((n.log_density(&[3.0]).unwrap() - expected).abs() < 1e-5);
        assert_eq!(n.log_density(&[1.0, 2.0]), None);
        assert_eq!(n.log_density(&[f32::NAN]), None);
    }

    #[test]
    fn fit_recovers_mean_and_variance_with_a_floor() {
        let s = [vec![1.0, 5.0], vec![3.0, 5.0]];
        let fitted = Gaussian::fit(s.iter().map(|v| v.as_slice()), 0.01).unwrap();
        assert_eq!(fitted.mean, vec![2.0, 5.0]);
        assert_eq!(fitted.var, vec![1.0, 0.01]);
        let flat =
            Gaussian::fit_about(s.iter().map(|v| v.as_slice()), vec![0.5, 0.5], 0.0).unwrap();
        assert_eq!(flat.var, vec![(0.25 + 6.25) / 2.0, 20.25]);
        assert!(Gaussian::fit(core::iter::empty(), 0.1).is_none());
        let ragged = [vec![1.0], vec![1.0, 2.0]];
        assert!(Gaussian::fit(ragged.iter().map(|v| v.as_slice()), 0.1).is_none());
    }

    #[test]
    fn fusion_lets_a_confident_feature_overrule_an_unsure_one() {
        // Hand unsure between screw and insert, parts sure it is screw.
        let hand = [-1.0, -1.1, -5.0];
        let parts = [-0.5, -6.0, -6.0];
        let p = posterior(&[hand, parts]);
        assert_eq!(argmax(&p), Action::Screw);
        assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        assert_eq!(posterior(&[]), [1.0 / 3.0; 3]);
        // Huge logs do not overflow.
        let p = posterior(&[[-1e30, -2e30, -3e30]]);
        assert!(p.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn class_fit_needs_every_class() {
        let samples = vec![(Action::Screw, vec![1.0]), (Action::Insert, vec![0.0])];
        assert!(ClassLikelihoods::fit(&samples, 0.01, Some(0.5)).is_none());
        let mut samples = samples;
        samples.push((Action::Other, vec![0.2]));
        let fitted = ClassLikelihoods::fit(&samples, 0.01, Some(0.5)).unwrap();
        assert_eq!(fitted.other.mean, vec![0.5]);
        assert!((fitted.other.var[0] - 0.09).abs() < 1e-6);
        assert_eq!(fitted.dims(), Some(1));
    }
}
