//! Forecasts: weighted sets of future trajectory samples, validated once on construction.
//!
//! A [`Forecast`] is `S = {(w_k, x_object^(k))}` of the paper's planning tasks: K samples of the
//! object's future (T_f points each, steps `current + 1 ..= end`, case frame, m) with weights
//! that sum to 1. A [`JointForecast`] is the warning task's `S = {(w_k, x_ego^(k),
//! x_object^(k))}`: ego and object samples drawn together, sharing one weight per sample.
//! Ground truth is a forecast too: one certain sample ([`Forecast::certain`]).

use serde::Serialize;

use crate::error::{Error, Result};

/// Largest allowed distance of the weights' sum from 1. The predictor's weights are an f32
/// softmax over K logits, whose sum is 1 to a few f32 ulps; 1e-4 leaves room for that and
/// catches unnormalised weights.
pub const WEIGHT_SUM_TOLERANCE: f64 = 1e-4;

/// Weighted samples of the object's future.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Forecast {
    samples: Vec<Vec<[f32; 2]>>,
    weights: Vec<f32>,
}

impl Forecast {
    /// A forecast of `samples` (K x T_f positions, m) weighted by `weights` (K values, >= 0,
    /// summing to 1 within [`WEIGHT_SUM_TOLERANCE`]; used as given, not renormalised).
    /// Errors when there are no samples, a sample has no steps, lengths differ, a coordinate
    /// or weight is not finite, a weight is negative, or the weights do not sum to 1.
    pub fn new(samples: Vec<Vec<[f32; 2]>>, weights: Vec<f32>) -> Result<Self> {
        check_samples("object", &samples)?;
        check_weights(samples.len(), &weights)?;
        Ok(Self { samples, weights })
    }

    /// A single certain trajectory (weight 1): the ground truth, or a deterministic
    /// prediction. Errors when it is empty or not finite.
    pub fn certain(xy_m: Vec<[f32; 2]>) -> Result<Self> {
        Self::new(vec![xy_m], vec![1.0])
    }

    /// [`Forecast::certain`] of each trajectory (the truths under a case's plans).
    pub fn certain_each<const N: usize>(xy_m: [&[[f32; 2]]; N]) -> Result<[Self; N]> {
        let mut each = Vec::with_capacity(N);
        for xy in xy_m {
            each.push(Self::certain(xy.to_vec())?);
        }
        Ok(each.try_into().expect("one forecast per trajectory"))
    }

    /// The samples, K x T_f positions, m.
    pub fn samples(&self) -> &[Vec<[f32; 2]>] {
        &self.samples
    }

    /// The weights, K values summing to 1.
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// Number of samples K (at least 1).
    pub fn num_samples(&self) -> usize {
        self.samples.len()
    }

    /// Number of future steps T_f of every sample (at least 1).
    pub fn steps(&self) -> usize {
        self.samples[0].len()
    }

    /// Samples paired with their weights.
    pub fn iter(&self) -> impl Iterator<Item = (f32, &[[f32; 2]])> {
        self.weights
            .iter()
            .copied()
            .zip(self.samples.iter().map(Vec::as_slice))
    }

    /// The samples and weights, taken apart.
    pub fn into_parts(self) -> (Vec<Vec<[f32; 2]>>, Vec<f32>) {
        (self.samples, self.weights)
    }
}

/// Weighted joint samples of the ego's and the object's futures (the warning task), and of
/// any further object agents (the paper's appendix: the ego and the 3 closest objects).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointForecast {
    ego: Vec<Vec<[f32; 2]>>,
    object: Vec<Vec<[f32; 2]>>,
    /// Further object agents, each K x T_f positions (empty for the pair alone).
    others: Vec<Vec<Vec<[f32; 2]>>>,
    weights: Vec<f32>,
}

impl JointForecast {
    /// A joint forecast: sample k is the pair (`ego[k]`, `object[k]`) with weight
    /// `weights[k]`. Both sets are K x T_f positions, m, with one T_f for all; the weights
    /// follow [`Forecast::new`]'s rules.
    pub fn new(
        ego: Vec<Vec<[f32; 2]>>,
        object: Vec<Vec<[f32; 2]>>,
        weights: Vec<f32>,
    ) -> Result<Self> {
        check_samples("ego", &ego)?;
        check_samples("object", &object)?;
        if ego.len() != object.len() {
            return Err(Error::JointSampleCount {
                ego: ego.len(),
                object: object.len(),
            });
        }
        if object[0].len() != ego[0].len() {
            return Err(Error::StepMismatch {
                what: "joint forecast object samples vs ego samples",
                expected: ego[0].len(),
                found: object[0].len(),
            });
        }
        check_weights(ego.len(), &weights)?;
        Ok(Self {
            ego,
            object,
            others: Vec::new(),
            weights,
        })
    }

    /// The forecast with further object agents, each K x T_f positions (sample k of each
    /// belongs to joint sample k). Errors as [`JointForecast::new`] when one does not match.
    pub fn with_others(mut self, others: Vec<Vec<Vec<[f32; 2]>>>) -> Result<Self> {
        for agent in &others {
            check_samples("other agent", agent)?;
            if agent.len() != self.ego.len() {
                return Err(Error::JointSampleCount {
                    ego: self.ego.len(),
                    object: agent.len(),
                });
            }
            if agent[0].len() != self.steps() {
                return Err(Error::StepMismatch {
                    what: "joint forecast other-agent samples vs ego samples",
                    expected: self.steps(),
                    found: agent[0].len(),
                });
            }
        }
        self.others = others;
        Ok(self)
    }

    /// One certain pair of futures (weight 1): the ground truth.
    pub fn certain(ego_xy_m: Vec<[f32; 2]>, object_xy_m: Vec<[f32; 2]>) -> Result<Self> {
        Self::new(vec![ego_xy_m], vec![object_xy_m], vec![1.0])
    }

    /// The ego samples, K x T_f positions, m.
    pub fn ego(&self) -> &[Vec<[f32; 2]>] {
        &self.ego
    }

    /// The object samples, K x T_f positions, m.
    pub fn object(&self) -> &[Vec<[f32; 2]>] {
        &self.object
    }

    /// The further object agents' samples, each K x T_f positions, m.
    pub fn others(&self) -> &[Vec<Vec<[f32; 2]>>] {
        &self.others
    }

    /// Number of agents: the ego, the object and the others.
    pub fn agents(&self) -> usize {
        2 + self.others.len()
    }

    /// Sample `k` of every object agent (the object first, then the others).
    pub fn objects_of(&self, k: usize) -> impl Iterator<Item = &[[f32; 2]]> {
        std::iter::once(self.object[k].as_slice())
            .chain(self.others.iter().map(move |a| a[k].as_slice()))
    }

    /// The weights, K values summing to 1.
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// Number of samples K (at least 1).
    pub fn num_samples(&self) -> usize {
        self.weights.len()
    }

    /// Number of future steps T_f (at least 1).
    pub fn steps(&self) -> usize {
        self.ego[0].len()
    }

    /// Samples as (weight, ego trajectory, object trajectory); see
    /// [`JointForecast::objects_of`] for the other agents.
    pub fn iter(&self) -> impl Iterator<Item = (f32, &[[f32; 2]], &[[f32; 2]])> {
        self.weights
            .iter()
            .zip(self.ego.iter().zip(&self.object))
            .map(|(&w, (e, o))| (w, e.as_slice(), o.as_slice()))
    }

    /// The object's marginal: its samples with the joint weights.
    pub fn object_forecast(&self) -> Forecast {
        Forecast {
            samples: self.object.clone(),
            weights: self.weights.clone(),
        }
    }

    /// The ego's marginal: its samples with the joint weights.
    pub fn ego_forecast(&self) -> Forecast {
        Forecast {
            samples: self.ego.clone(),
            weights: self.weights.clone(),
        }
    }
}

/// At least one sample, all non-empty, of one length, finite.
fn check_samples(what: &'static str, samples: &[Vec<[f32; 2]>]) -> Result<()> {
    let first = samples.first().ok_or(Error::NoSamples)?;
    let expected = first.len();
    for (sample, xy) in samples.iter().enumerate() {
        if xy.is_empty() {
            return Err(Error::EmptySample { sample });
        }
        if xy.len() != expected {
            return Err(Error::SampleLength {
                sample,
                expected,
                found: xy.len(),
            });
        }
        if let Some(step) = xy
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(Error::NonFinitePosition { what, sample, step });
        }
    }
    Ok(())
}

/// One finite weight >= 0 per sample, summing (in f64) to 1 within the tolerance.
fn check_weights(samples: usize, weights: &[f32]) -> Result<()> {
    if weights.len() != samples {
        return Err(Error::WeightCount {
            samples,
            weights: weights.len(),
        });
    }
    if let Some((sample, &weight)) = weights
        .iter()
        .enumerate()
        .find(|(_, w)| !(w.is_finite() && **w >= 0.0))
    {
        return Err(Error::BadWeight { sample, weight });
    }
    let sum: f64 = weights.iter().map(|&w| f64::from(w)).sum();
    if (sum - 1.0).abs() > WEIGHT_SUM_TOLERANCE {
        return Err(Error::WeightSum { sum });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn valid_forecasts_are_accepted() {
        let f = Forecast::new(
            vec![vec![[0.0, 0.0], [1.0, 0.0]], vec![[0.0, 1.0], [1.0, 1.0]]],
            vec![0.25, 0.75],
        )
        .unwrap();
        assert_eq!((f.num_samples(), f.steps()), (2, 2));
        assert_eq!(f.iter().map(|(w, _)| w).collect::<Vec<_>>(), [0.25, 0.75]);
        let truth = Forecast::certain(vec![[1.0, 2.0]]).unwrap();
        assert_eq!(truth.weights(), [1.0]);
        // Three f32 thirds sum to 1 within f32 rounding, well inside the tolerance.
        assert!(Forecast::new(vec![vec![[0.0; 2]]; 3], vec![1.0 / 3.0; 3]).is_ok());
    }

    #[test]
    fn bad_forecasts_are_typed_errors() {
        let s = |n: usize| vec![[0.0f32, 0.0]; n];
        assert_eq!(Forecast::new(vec![], vec![]), Err(Error::NoSamples));
        assert_eq!(
            Forecast::new(vec![s(0)], vec![1.0]),
            Err(Error::EmptySample { sample: 0 })
        );
        assert_eq!(
            Forecast::new(vec![s(3), s(2)], vec![0.5, 0.5]),
            Err(Error::SampleLength {
                sample: 1,
                expected: 3,
                found: 2
            })
        );
        assert_eq!(
            Forecast::new(vec![vec![[0.0, 0.0], [f32::NAN, 0.0]]], vec![1.0]),
            Err(Error::NonFinitePosition {
                what: "object",
                sample: 0,
                step: 1
            })
        );
        assert_eq!(
            Forecast::new(vec![s(1), s(1)], vec![1.0]),
            Err(Error::WeightCount {
                samples: 2,
                weights: 1
            })
        );
        assert_eq!(
            Forecast::new(vec![s(1), s(1)], vec![1.5, -0.5]),
            Err(Error::BadWeight {
                sample: 1,
                weight: -0.5
            })
        );
        assert!(matches!(
            Forecast::new(vec![s(1), s(1)], vec![0.5, f32::NAN]),
            Err(Error::BadWeight { sample: 1, .. })
        ));
        assert!(matches!(
            Forecast::new(vec![s(1), s(1)], vec![0.5, 0.4]),
            Err(Error::WeightSum { .. })
        ));
    }

    #[test]
    fn joint_forecasts_are_checked_together() {
        let s = |n: usize| vec![[0.0f32, 0.0]; n];
        let j = JointForecast::new(vec![s(2), s(2)], vec![s(2), s(2)], vec![0.5, 0.5]).unwrap();
        assert_eq!((j.num_samples(), j.steps()), (2, 2));
        assert_eq!(j.object_forecast().weights(), [0.5, 0.5]);
        assert_eq!(j.ego_forecast().num_samples(), 2);
        assert_eq!(
            JointForecast::new(vec![s(2)], vec![s(2), s(2)], vec![1.0]),
            Err(Error::JointSampleCount { ego: 1, object: 2 })
        );
        assert!(matches!(
            JointForecast::new(vec![s(2)], vec![s(3)], vec![1.0]),
            Err(Error::StepMismatch {
                expected: 2,
                found: 3,
                ..
            })
        ));
        assert!(JointForecast::certain(s(4), s(4)).is_ok());
        let three = j.clone().with_others(vec![vec![s(2), s(2)]]).unwrap();
        assert_eq!(three.agents(), 3);
        assert_eq!(three.objects_of(1).count(), 2);
        assert!(matches!(
            j.clone().with_others(vec![vec![s(2)]]),
            Err(Error::JointSampleCount { ego: 2, object: 1 })
        ));
        assert!(matches!(
            j.with_others(vec![vec![s(3), s(3)]]),
            Err(Error::StepMismatch { found: 3, .. })
        ));
    }
}
