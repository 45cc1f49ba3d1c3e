//! Decision metrics of the planning tasks: what a forecast's decision costs in true utility,
//! beside the AUC-ROC (which ranks class scores and depends on the class shares).
//!
//! For one case with true utilities `u` and predicted utilities `û` over the plans (class
//! order, m), the planner chooses `c = argmax û` (ties: the lowest index, [`argmax`]) and
//! - the **regret** is `max u - u[c]` (m): 0 exactly when the chosen plan is as good as the
//!   best one, whatever the tie rule labelled the case (CAPO's "control variation"; Nakamura
//!   et al. 2024);
//! - the decision is **wrong** when its regret is above 0;
//! - the **plan KL** is `KL(softmax(u / tau) || softmax(û / tau))` over the plans (a PKL-style
//!   divergence of the whole preference, Philion et al. 2020), here with tau = 1 as the class
//!   scores use.
//!
//! Over a set of cases: the mean regret, its upper tail CVaR (the mean of the worst
//! `ceil(10%)` regrets), the share of wrong decisions and the mean plan KL.
//!
//! A case is **contested** ([`is_contested`]) when its decision depends on the object: the
//! object-blind choice (the argmax of the blind utilities, [`crate::TaskUtility::blind_utility`])
//! has a regret above 0, or the true utilities are not ordered by the plans' progress (some
//! plan that travels less is truly better than one that travels more). In every other case a
//! planner that ranks plans by their own progress decides, and ranks, as well as any forecast.

use serde::Serialize;

use crate::decision::argmax;

/// Share of the worst regrets that [`DecisionMetrics::regret_cvar10_m`] averages.
pub const CVAR_FRACTION: f64 = 0.1;

/// The true utility lost by choosing the plan with the highest predicted utility, m (>= 0).
pub fn regret_m<const N: usize>(true_utilities: &[f64; N], predicted_utilities: &[f64; N]) -> f64 {
    let best = true_utilities
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    best - true_utilities[argmax(*predicted_utilities)]
}

/// `log softmax(values / temperature)`, stable for utilities of hundreds of metres.
fn log_softmax<const N: usize>(values: &[f64; N], temperature: f64) -> [f64; N] {
    let scaled = values.map(|v| v / temperature);
    let max = scaled.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let log_sum = scaled.iter().map(|v| (v - max).exp()).sum::<f64>().ln();
    scaled.map(|v| v - max - log_sum)
}

/// `KL(softmax(u / tau) || softmax(û / tau))` in nats, with `u` the true and `û` the predicted
/// utilities; classes of zero true probability add nothing.
pub fn plan_kl<const N: usize>(
    true_utilities: &[f64; N],
    predicted_utilities: &[f64; N],
    temperature: f64,
) -> f64 {
    let log_p = log_softmax(true_utilities, temperature);
    let log_q = log_softmax(predicted_utilities, temperature);
    log_p
        .iter()
        .zip(&log_q)
        .map(|(lp, lq)| {
            let p = lp.exp();
            if p > 0.0 { p * (lp - lq) } else { 0.0 }
        })
        .sum()
}

/// The mean of the worst `ceil(fraction n)` values (at least one), `None` for no values.
pub fn upper_tail_mean(values: &[f64], fraction: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let n = ((fraction * values.len() as f64).ceil() as usize).clamp(1, values.len());
    Some(sorted[..n].iter().sum::<f64>() / n as f64)
}

/// Whether a case's decision depends on the object: the blind choice (argmax of
/// `blind_utilities`, ties to the lowest index) loses true utility, or there are plans a and b
/// with `progress_m[a] < progress_m[b]` and `true_utilities[a] > true_utilities[b]` (exact
/// comparisons; equal utilities are not an inversion).
pub fn is_contested<const N: usize>(
    true_utilities: &[f64; N],
    blind_utilities: &[f64; N],
    progress_m: &[f64; N],
) -> bool {
    if regret_m(true_utilities, blind_utilities) > 0.0 {
        return true;
    }
    (0..N).any(|a| {
        (0..N).any(|b| progress_m[a] < progress_m[b] && true_utilities[a] > true_utilities[b])
    })
}

/// The decision metrics of a set of planning cases.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DecisionMetrics {
    /// Mean regret over the cases, m.
    pub regret_mean_m: f64,
    /// Mean of the worst `ceil(10%)` regrets (the upper CVaR at 10%), m.
    pub regret_cvar10_m: f64,
    /// Share of cases whose decision has a regret above 0.
    pub wrong_decision_share: f64,
    /// Mean over cases of the plan KL at temperature 1, nats.
    pub plan_kl: f64,
}

impl DecisionMetrics {
    /// The metrics of cases given as (true utilities, predicted utilities); `None` without
    /// cases.
    pub fn of<'a, const N: usize>(
        cases: impl IntoIterator<Item = (&'a [f64; N], &'a [f64; N])>,
    ) -> Option<Self> {
        let (mut regrets, mut kl_sum) = (Vec::new(), 0.0);
        for (truth, predicted) in cases {
            regrets.push(regret_m(truth, predicted));
            kl_sum += plan_kl(truth, predicted, 1.0);
        }
        let n = regrets.len() as f64;
        Some(Self {
            regret_cvar10_m: upper_tail_mean(&regrets, CVAR_FRACTION)?,
            regret_mean_m: regrets.iter().sum::<f64>() / n,
            wrong_decision_share: regrets.iter().filter(|&&r| r > 0.0).count() as f64 / n,
            plan_kl: kl_sum / n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regret_is_what_the_chosen_plan_loses() {
        // Predicted argmax is plan 2 (true 8), the best is plan 1 (true 10): regret 2.
        assert_eq!(regret_m(&[5.0, 10.0, 8.0], &[1.0, 2.0, 3.0]), 2.0);
        // Choosing a plan tied with the best costs nothing.
        assert_eq!(regret_m(&[10.0, 10.0, 8.0], &[0.0, 1.0, 0.0]), 0.0);
        // Tied predictions choose the lowest index: plan 0, true 5 against 10.
        assert_eq!(regret_m(&[5.0, 10.0, 8.0], &[4.0, 4.0, 4.0]), 5.0);
    }

    #[test]
    fn plan_kl_by_hand() {
        // p = softmax([0, ln 3]) = [1/4, 3/4], q = softmax([0, 0]) = [1/2, 1/2]:
        // KL = 1/4 ln(1/2) + 3/4 ln(3/2) = 0.130812...
        let kl = plan_kl(&[0.0, 3f64.ln()], &[0.0, 0.0], 1.0);
        let by_hand = 0.25 * 0.5f64.ln() + 0.75 * 1.5f64.ln();
        assert!((kl - by_hand).abs() < 1e-12, "{kl} vs {by_hand}");
        assert_eq!(plan_kl(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0], 1.0), 0.0);
        // Utilities of hundreds of metres stay finite.
        assert!(plan_kl(&[900.0, 0.0, 0.0], &[0.0, 0.0, 900.0], 1.0).is_finite());
    }

    #[test]
    fn the_tail_mean_takes_the_ceiling_of_the_share() {
        // 11 values: ceil(1.1) = 2 worst, 10 and 9.
        let v: Vec<f64> = (0..11).map(f64::from).collect();
        assert_eq!(upper_tail_mean(&v, 0.1), Some(9.5));
        assert_eq!(upper_tail_mean(&[3.0], 0.1), Some(3.0));
        assert_eq!(upper_tail_mean(&[], 0.1), None);
    }

    #[test]
    fn contested_cases_are_those_where_the_object_matters() {
        let progress = [8.0, 10.0, 12.0];
        // u_P-like: blind follows progress (+18.2), so it picks plan 2.
        let blind = progress.map(|p| p + 18.2);
        // The fastest plan is truly best and the order follows progress: not contested.
        assert!(!is_contested(&[20.0, 25.0, 30.0], &blind, &progress));
        // Ties among the truths are no inversion.
        assert!(!is_contested(&[25.0, 25.0, 30.0], &blind, &progress));
        // The fastest plan is best, but the slowest beats the normal one: an inversion.
        assert!(is_contested(&[26.0, 25.0, 30.0], &blind, &progress));
        // The normal plan is best: blind's choice (2) loses 5 m.
        assert!(is_contested(&[20.0, 30.0, 25.0], &blind, &progress));
        // u_Pa-like: blind ties everywhere and picks plan 0; it is wrong when plan 0 is not
        // (one of) the best.
        let flat = [18.2; 3];
        assert!(!is_contested(&[30.0, 30.0, 30.0], &flat, &progress));
        assert!(is_contested(&[20.0, 25.0, 30.0], &flat, &progress));
    }

    #[test]
    fn metrics_of_a_set() {
        let cases = [
            ([5.0, 10.0, 8.0], [1.0, 2.0, 3.0]), // regret 2
            ([5.0, 10.0, 8.0], [1.0, 3.0, 2.0]), // regret 0
        ];
        let m = DecisionMetrics::of(cases.iter().map(|(t, p)| (t, p))).unwrap();
        assert_eq!(m.regret_mean_m, 1.0);
        assert_eq!(m.regret_cvar10_m, 2.0);
        assert_eq!(m.wrong_decision_share, 0.5);
        assert!(DecisionMetrics::of::<3>([]).is_none());
    }
}
