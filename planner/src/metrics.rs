//! Prediction accuracy (DESIGN step 6; paper, Sec. V-A "Quantitative results"): minADE and
//! minFDE (the best sample's error, as in Social GAN's variety metric the paper cites) and the
//! weight-expected wADE and wFDE, in m, for one forecast against the truth and averaged over
//! cases.
//!
//! For sample k with positions `x_t^(k)` and the truth `y_t` (t = 1..T_f):
//! `ADE_k = (1/T_f) sum_t ||x_t^(k) - y_t||`, `FDE_k = ||x_T_f^(k) - y_T_f||`;
//! `minADE = min_k ADE_k` and `minFDE = min_k FDE_k` (each minimised on its own, as the WOMD and
//! Argoverse toolkits do), `wADE = sum_k w_k ADE_k`, `wFDE = sum_k w_k FDE_k`. All accumulation
//! is f64.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::forecast::{Forecast, JointForecast};
use crate::utility::{check_steps, distance_m};

/// Accuracy of one forecast, or their mean over cases, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Accuracy {
    /// minADE: the smallest mean displacement of a sample, m.
    pub min_ade_m: f64,
    /// minFDE: the smallest final displacement of a sample, m.
    pub min_fde_m: f64,
    /// wADE: the mean displacement expected under the predicted weights, m.
    pub w_ade_m: f64,
    /// wFDE: the final displacement expected under the predicted weights, m.
    pub w_fde_m: f64,
}

/// (ADE, FDE) of one sample against the truth, m; equal lengths, at least one step.
fn displacement_m(sample: &[[f32; 2]], truth: &[[f32; 2]]) -> (f64, f64) {
    let total: f64 = sample
        .iter()
        .zip(truth)
        .map(|(&p, &q)| distance_m(p, q))
        .sum();
    let last = sample.len() - 1;
    (
        total / sample.len() as f64,
        distance_m(sample[last], truth[last]),
    )
}

fn check_truth(truth_xy_m: &[[f32; 2]], steps: usize) -> Result<()> {
    check_steps("truth vs forecast samples", steps, truth_xy_m.len())?;
    match truth_xy_m
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        Some(step) => Err(Error::NonFinitePosition {
            what: "truth",
            sample: 0,
            step,
        }),
        None => Ok(()),
    }
}

/// Combines per-sample (ADE, FDE) pairs with their weights.
fn combine(weights: &[f32], errors: impl Iterator<Item = (f64, f64)>) -> Accuracy {
    let mut acc = Accuracy {
        min_ade_m: f64::INFINITY,
        min_fde_m: f64::INFINITY,
        w_ade_m: 0.0,
        w_fde_m: 0.0,
    };
    for (&w, (ade, fde)) in weights.iter().zip(errors) {
        acc.min_ade_m = acc.min_ade_m.min(ade);
        acc.min_fde_m = acc.min_fde_m.min(fde);
        acc.w_ade_m += f64::from(w) * ade;
        acc.w_fde_m += f64::from(w) * fde;
    }
    acc
}

/// minADE, minFDE, wADE and wFDE of `forecast` against the true future `truth_xy_m` (T_f
/// points, m). Errors when the truth's length differs from the samples' or it is not finite.
pub fn accuracy(forecast: &Forecast, truth_xy_m: &[[f32; 2]]) -> Result<Accuracy> {
    check_truth(truth_xy_m, forecast.steps())?;
    Ok(combine(
        forecast.weights(),
        forecast
            .samples()
            .iter()
            .map(|s| displacement_m(s, truth_xy_m)),
    ))
}

/// The accuracy of a joint forecast against the true futures of its agents, m: `truths` holds
/// the ego's, the object's and each other agent's, in the forecast's order. A joint sample's
/// ADE and FDE are the means over its agents (WOMD's joint metrics score a joint sample as a
/// whole), then min and weighted as for [`accuracy`].
pub fn joint_accuracy(forecast: &JointForecast, truths: &[&[[f32; 2]]]) -> Result<Accuracy> {
    if truths.len() != forecast.agents() {
        return Err(Error::AgentCount {
            forecast: forecast.agents(),
            truths: truths.len(),
        });
    }
    for t in truths {
        check_truth(t, forecast.steps())?;
    }
    let agents = truths.len() as f64;
    Ok(combine(
        forecast.weights(),
        (0..forecast.num_samples()).map(|k| {
            let samples =
                std::iter::once(forecast.ego()[k].as_slice()).chain(forecast.objects_of(k));
            let (ade, fde) = samples
                .zip(truths)
                .map(|(s, t)| displacement_m(s, t))
                .fold((0.0, 0.0), |(a, f), (da, df)| (a + da, f + df));
            (ade / agents, fde / agents)
        }),
    ))
}

/// A running mean of [`Accuracy`] values over cases (f64 sums). Partial means over chunks of
/// cases combine with [`AccuracyMean::merge`]; summing in a fixed chunk order keeps results
/// independent of the thread count.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AccuracyMean {
    sums: [f64; 4],
    count: usize,
}

impl AccuracyMean {
    /// Adds one case.
    pub fn push(&mut self, a: &Accuracy) {
        for (s, v) in self
            .sums
            .iter_mut()
            .zip([a.min_ade_m, a.min_fde_m, a.w_ade_m, a.w_fde_m])
        {
            *s += v;
        }
        self.count += 1;
    }

    /// Adds another running mean's cases.
    pub fn merge(&mut self, other: &AccuracyMean) {
        for (s, v) in self.sums.iter_mut().zip(other.sums) {
            *s += v;
        }
        self.count += other.count;
    }

    /// Number of cases added.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The mean over the cases added; errors when there are none.
    pub fn mean(&self) -> Result<Accuracy> {
        if self.count == 0 {
            return Err(Error::NothingToAverage { what: "accuracies" });
        }
        let n = self.count as f64;
        let [a, b, c, d] = self.sums.map(|s| s / n);
        Ok(Accuracy {
            min_ade_m: a,
            min_fde_m: b,
            w_ade_m: c,
            w_fde_m: d,
        })
    }
}

/// The mean of per-case accuracies, m; errors when `items` is empty.
pub fn mean_accuracy(items: &[Accuracy]) -> Result<Accuracy> {
    let mut mean = AccuracyMean::default();
    for a in items {
        mean.push(a);
    }
    mean.mean()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn hand_calculated_accuracy() {
        // Truth along y = 0 at x = 1, 2, 3, 4.
        // Sample 0 (w 0.25): 1 m to the side at every step: ADE 1, FDE 1.
        // Sample 1 (w 0.75): exact for three steps, then 2 m off at the end (x = 6):
        //   ADE (0 + 0 + 0 + 2) / 4 = 0.5, FDE 2.
        // minADE = 0.5, minFDE = 1 (from different samples), wADE = 0.25 + 0.375 = 0.625,
        // wFDE = 0.25 + 1.5 = 1.75.
        let truth = [[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]];
        let f = Forecast::new(
            vec![
                truth.iter().map(|p| [p[0], 1.0]).collect(),
                vec![[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [6.0, 0.0]],
            ],
            vec![0.25, 0.75],
        )
        .unwrap();
        let a = accuracy(&f, &truth).unwrap();
        assert!(close(a.min_ade_m, 0.5) && close(a.min_fde_m, 1.0), "{a:?}");
        assert!(close(a.w_ade_m, 0.625) && close(a.w_fde_m, 1.75), "{a:?}");
        // The truth itself, certain: all zero.
        let exact = accuracy(&Forecast::certain(truth.to_vec()).unwrap(), &truth).unwrap();
        assert_eq!(exact.min_ade_m + exact.w_fde_m, 0.0);
        assert!(accuracy(&f, &truth[..3]).is_err());
        let mut bad = truth;
        bad[2][0] = f32::INFINITY;
        assert!(matches!(
            accuracy(&f, &bad),
            Err(Error::NonFinitePosition {
                what: "truth",
                step: 2,
                ..
            })
        ));
    }

    #[test]
    fn joint_accuracy_averages_the_agents() {
        // Ego sample 1 m off (ADE 1, FDE 1), object sample 3 m off (ADE 3, FDE 3): mean 2, 2.
        let ego = vec![[0.0, 0.0], [1.0, 0.0]];
        let obj = vec![[0.0, 5.0], [1.0, 5.0]];
        let f = JointForecast::new(
            vec![ego.iter().map(|p| [p[0], 1.0]).collect()],
            vec![obj.iter().map(|p| [p[0], 8.0]).collect()],
            vec![1.0],
        )
        .unwrap();
        let a = joint_accuracy(&f, &[&ego, &obj]).unwrap();
        assert!(close(a.min_ade_m, 2.0) && close(a.w_fde_m, 2.0), "{a:?}");
        // A third agent 6 m off: mean (1 + 3 + 6) / 3 = 10 / 3.
        let third = vec![[0.0, -5.0], [1.0, -5.0]];
        let f3 = f
            .with_others(vec![vec![third.iter().map(|p| [p[0], 1.0]).collect()]])
            .unwrap();
        let a = joint_accuracy(&f3, &[&ego, &obj, &third]).unwrap();
        assert!(close(a.min_fde_m, 10.0 / 3.0), "{a:?}");
        assert!(matches!(
            joint_accuracy(&f3, &[&ego, &obj]),
            Err(Error::AgentCount {
                forecast: 3,
                truths: 2
            })
        ));
    }

    #[test]
    fn means_over_cases() {
        let a = Accuracy {
            min_ade_m: 1.0,
            min_fde_m: 2.0,
            w_ade_m: 3.0,
            w_fde_m: 4.0,
        };
        let b = Accuracy {
            min_ade_m: 3.0,
            min_fde_m: 4.0,
            w_ade_m: 5.0,
            w_fde_m: 6.0,
        };
        let m = mean_accuracy(&[a, b]).unwrap();
        assert_eq!(
            (m.min_ade_m, m.min_fde_m, m.w_ade_m, m.w_fde_m),
            (2.0, 3.0, 4.0, 5.0)
        );
        let (mut x, mut y) = (AccuracyMean::default(), AccuracyMean::default());
        x.push(&a);
        y.push(&b);
        x.merge(&y);
        assert_eq!((x.count(), x.mean().unwrap()), (2, m));
        assert_eq!(
            mean_accuracy(&[]),
            Err(Error::NothingToAverage { what: "accuracies" })
        );
    }
}
