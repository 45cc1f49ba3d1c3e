//! Decisions from utilities (DESIGN steps 4 and 5): the planner takes the plan with the highest
//! predicted utility, its class scores are the softmax over the three predicted utilities, and
//! the ground-truth optimal plan is the argmax of the true utilities, each computed with
//! `S = {(1, the reactor's object future under that plan)}`. The warning task warns when
//! u_W(warn) >= u_W(not warn); its score is u_W(warn) and its label
//! [`WarningUtility::near_collision`] of the true futures.

use scenarios::case::PlanKind;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::forecast::{Forecast, JointForecast};
use crate::plan::Plan;
use crate::utility::TaskUtility;
use crate::warning::WarningUtility;

/// The class index of the largest value; ties go to the lowest index (so, among plans, to the
/// more conservative one). NaN never wins; all NaN gives index 0.
pub fn argmax<const N: usize>(values: [f64; N]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate().skip(1) {
        if v > values[best] || (values[best].is_nan() && !v.is_nan()) {
            best = i;
        }
    }
    best
}

/// The softmax `exp(v_i - max v) / sum_j exp(v_j - max v)`: numerically stable (no overflow
/// for utilities of hundreds of metres), sums to 1.
pub fn softmax<const N: usize>(values: [f64; N]) -> [f64; N] {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let exp = values.map(|v| (v - max).exp());
    let sum: f64 = exp.iter().sum();
    exp.map(|e| e / sum)
}

/// The softmax of `values / temperature` (a documented extension; the paper's class scores
/// use temperature 1, [`softmax`]). Errors unless the temperature is finite and > 0.
pub fn softmax_with_temperature<const N: usize>(
    values: [f64; N],
    temperature: f64,
) -> Result<[f64; N]> {
    if !(temperature.is_finite() && temperature > 0.0) {
        return Err(Error::BadParameter {
            name: "temperature",
            value: temperature,
            expected: "finite and > 0",
        });
    }
    Ok(softmax(values.map(|v| v / temperature)))
}

/// Checks that the plans are in class order, [`PlanKind::ALL`] (as [`crate::plan_candidates`]
/// returns them), so that position i is class i.
fn check_plan_order(plans: &[Plan; 3]) -> Result<()> {
    for (index, (plan, kind)) in plans.iter().zip(PlanKind::ALL).enumerate() {
        if plan.kind != kind {
            return Err(Error::PlanOrder {
                index,
                found: plan.kind,
            });
        }
    }
    Ok(())
}

/// The utility of each plan given the forecast conditioned on it (`forecasts[i]` under
/// `plans[i]`), in class order, m. Errors when the plans are not in class order or a forecast's
/// step count differs from its plan's.
pub fn plan_utilities(
    task: &dyn TaskUtility,
    plans: &[Plan; 3],
    object_start_xy_m: [f32; 2],
    forecasts: &[Forecast; 3],
) -> Result<[f64; 3]> {
    check_plan_order(plans)?;
    let mut out = [0.0; 3];
    for ((u, plan), forecast) in out.iter_mut().zip(plans).zip(forecasts) {
        *u = task.utility(plan, object_start_xy_m, forecast)?;
    }
    Ok(out)
}

/// The planner's decision from predicted utilities.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlanDecision {
    /// Predicted utility of each plan, class order, m.
    pub utilities: [f64; 3],
    /// Class scores: [`softmax`] of the utilities (the AUC's score rows).
    pub scores: [f64; 3],
    /// The plan with the highest predicted utility (ties: the lowest class index).
    pub chosen: PlanKind,
}

impl PlanDecision {
    /// The decision for predicted utilities in class order.
    pub fn from_utilities(utilities: [f64; 3]) -> Self {
        Self {
            utilities,
            scores: softmax(utilities),
            chosen: PlanKind::ALL[argmax(utilities)],
        }
    }
}

/// The planner's decision: predicted utilities of the plans under the predicted forecasts
/// ([`plan_utilities`]), their softmax and argmax.
pub fn decide_plan(
    task: &dyn TaskUtility,
    plans: &[Plan; 3],
    object_start_xy_m: [f32; 2],
    forecasts: &[Forecast; 3],
) -> Result<PlanDecision> {
    plan_utilities(task, plans, object_start_xy_m, forecasts).map(PlanDecision::from_utilities)
}

/// The ground truth of a planning case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OptimalPlan {
    /// True utility of each plan, class order, m.
    pub utilities: [f64; 3],
    /// The plan with the highest true utility (ties: the lowest class index): the case's label.
    pub kind: PlanKind,
}

impl OptimalPlan {
    /// Whether another plan's true utility equals the best one exactly: the label is then the
    /// tie rule's choice, not a preference (see [`top_is_tied`]).
    pub fn is_tied(&self) -> bool {
        top_is_tied(&self.utilities)
    }
}

/// Whether two or more of `utilities` equal their maximum exactly. Such a case has no single
/// best plan: the argmax labels it with the lowest index, which the one-vs-one AUC would then
/// score as if it were a preference (under the heuristic reactor and u_Pa, 42% of cases tie,
/// because the object moves the same under two plans and the safety term is capped).
pub fn top_is_tied(utilities: &[f64; 3]) -> bool {
    let best = utilities.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    utilities.iter().filter(|&&u| u == best).count() > 1
}

/// The ground-truth optimal plan: true utilities with `S = {(1, truths[i])}`, `truths[i]`
/// being the reactor's object future (T_f points, m) under `plans[i]`, then their argmax (ties:
/// the lowest class index). Errors as [`plan_utilities`], or when a truth is empty or not
/// finite.
pub fn optimal_plan(
    task: &dyn TaskUtility,
    plans: &[Plan; 3],
    object_start_xy_m: [f32; 2],
    truths: [&[[f32; 2]]; 3],
) -> Result<OptimalPlan> {
    let forecasts = Forecast::certain_each(truths)?;
    let utilities = plan_utilities(task, plans, object_start_xy_m, &forecasts)?;
    Ok(OptimalPlan {
        utilities,
        kind: PlanKind::ALL[argmax(utilities)],
    })
}

/// The warning system's decision.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WarningDecision {
    /// u_W(warn) under the predicted joint forecast, in [0, 1]: the binary AUC's score.
    pub warn_score: f64,
    /// Whether to warn: u_W(warn) >= u_W(not warn), i.e. `warn_score >= 0.5` (a tie warns,
    /// `warn` being the first action of the paper's `I_W = {warn, not warn}`).
    pub warn: bool,
}

impl WarningDecision {
    /// The decision with nothing known of the object: no sample comes near, so u_W(warn) = 0
    /// and it does not warn (the object-blind baseline).
    pub fn blind() -> Self {
        Self {
            warn_score: 0.0,
            warn: false,
        }
    }
}

/// The warning decision under a predicted joint forecast.
pub fn decide_warning(utility: &WarningUtility, forecast: &JointForecast) -> WarningDecision {
    let warn_score = utility.warn_utility(forecast);
    WarningDecision {
        warn_score,
        warn: warn_score >= 1.0 - warn_score,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::PlanningUtility;

    #[test]
    fn ties_at_the_top_are_told_apart_from_ties_below() {
        assert!(top_is_tied(&[1.0, 3.0, 3.0]));
        assert!(!top_is_tied(&[3.0, 1.0, 1.0]));
        assert!(!top_is_tied(&[1.0, 2.0, 3.0]));
        assert!(top_is_tied(&[0.0, 0.0, 0.0]));
    }

    #[test]
    fn argmax_breaks_ties_to_the_lowest_index() {
        assert_eq!(argmax([1.0, 3.0, 3.0]), 1);
        assert_eq!(argmax([2.0, 2.0, 2.0]), 0);
        assert_eq!(argmax([f64::NAN, 1.0, 0.0]), 1);
        assert_eq!(argmax([0.0, f64::NAN, 1.0]), 2);
    }

    #[test]
    fn softmax_is_stable() {
        // exp(0) / (exp(0) + exp(ln 3)) = 1/4 and 3/4, shifted by 1000 m without overflow.
        let s = softmax([1000.0, 1000.0 + 3f64.ln()]);
        assert!((s[0] - 0.25).abs() < 1e-12 && (s[1] - 0.75).abs() < 1e-12);
        let t = softmax_with_temperature([0.0, 2.0 * 3f64.ln()], 2.0).unwrap();
        assert!((t[1] - 0.75).abs() < 1e-12);
        assert!(softmax_with_temperature([0.0, 1.0], 0.0).is_err());
    }

    /// Straight plans along y = 0 from x = 0 at 1, 1.25 and 1.5 m a step for 4 steps (4, 5
    /// and 6 m of progress, the 0.8 / 1.0 / 1.2 pattern).
    fn plans() -> [Plan; 3] {
        PlanKind::ALL.map(|kind| {
            let step = 1.25 * kind.scale();
            Plan {
                kind,
                start_xy_m: [0.0, 0.0],
                xy_m: (1..=4).map(|t| [step * t as f32, 0.0]).collect(),
            }
        })
    }

    #[test]
    fn the_optimal_plan_trades_progress_for_safety() {
        let plans = plans();
        let u = PlanningUtility::default();
        // The object waits at (6, 1) under every plan. Closest distances: conservative ends
        // at (4, 0): sqrt(4 + 1) = 2.236068 m; normal at (5, 0): sqrt(2) = 1.414214 m;
        // aggressive at (6, 0): 1 m. u_P = 4 + 5 sqrt(5) = 15.180340, 5 + 5 sqrt(2) =
        // 12.071068, 6 + 5 = 11: conservative wins.
        let wait: Vec<[f32; 2]> = vec![[6.0, 1.0]; 4];
        let truth = optimal_plan(&u, &plans, [6.0, 1.0], [&wait, &wait, &wait]).unwrap();
        let expected = [4.0 + 5.0 * 5f64.sqrt(), 5.0 + 5.0 * 2f64.sqrt(), 11.0];
        for (a, b) in truth.utilities.iter().zip(expected) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
        assert_eq!(truth.kind, PlanKind::Conservative);
        // Far away (100 m), safety is capped at 3.64 for all: progress decides, aggressive.
        let far: Vec<[f32; 2]> = vec![[0.0, 100.0]; 4];
        let truth = optimal_plan(&u, &plans, [0.0, 100.0], [&far, &far, &far]).unwrap();
        assert_eq!(truth.kind, PlanKind::Aggressive);
        // Predicted forecasts give the same utilities, so the same choice, and softmax scores.
        let forecasts = [&far, &far, &far].map(|t| Forecast::certain(t.clone()).unwrap());
        let d = decide_plan(&u, &plans, [0.0, 100.0], &forecasts).unwrap();
        assert_eq!(d.chosen, PlanKind::Aggressive);
        assert_eq!(d.utilities, truth.utilities);
        // Utilities 4 + 18.2, 5 + 18.2, 6 + 18.2: softmax of (0, 1, 2) = (0.090031, 0.244728,
        // 0.665241).
        let s = softmax([0.0, 1.0, 2.0]);
        for (a, b) in d.scores.iter().zip(s) {
            assert!((a - b).abs() < 1e-6);
        }
        assert!((d.scores[2] - 0.665_240_955_774_821_6).abs() < 1e-6);
    }

    #[test]
    fn equal_true_utilities_pick_the_conservative_plan() {
        // All three plans identical: equal utilities, label 0 (the lowest index).
        let mut plans = plans();
        let same = plans[1].xy_m.clone();
        for p in &mut plans {
            p.xy_m = same.clone();
        }
        let obj: Vec<[f32; 2]> = vec![[0.0, 2.0]; 4];
        let truth = optimal_plan(&PlanningUtility::default(), &plans, [0.0, 2.0], [&obj; 3]);
        assert_eq!(truth.unwrap().kind, PlanKind::Conservative);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let mut plans = plans();
        let obj: Vec<[f32; 2]> = vec![[0.0, 2.0]; 4];
        let short: Vec<[f32; 2]> = vec![[0.0, 2.0]; 3];
        let u = PlanningUtility::default();
        assert!(matches!(
            optimal_plan(&u, &plans, [0.0; 2], [&obj, &short, &obj]),
            Err(Error::StepMismatch { .. })
        ));
        assert!(matches!(
            optimal_plan(&u, &plans, [0.0; 2], [&obj, &[], &obj]),
            Err(Error::EmptySample { .. })
        ));
        plans.swap(0, 2);
        assert_eq!(
            optimal_plan(&u, &plans, [0.0; 2], [&obj, &obj, &obj]),
            Err(Error::PlanOrder {
                index: 0,
                found: PlanKind::Aggressive
            })
        );
    }

    #[test]
    fn warning_decisions_follow_the_warn_utility() {
        let ego = vec![[0.0f32, 0.0]; 2];
        let near = vec![[1.0f32, 0.0]; 2];
        let far = vec![[10.0f32, 0.0]; 2];
        let u = WarningUtility::default();
        // Weight 0.5 on the near sample: u_W(warn) = 0.5 = u_W(not warn), a tie: warn.
        let f = JointForecast::new(
            vec![ego.clone(), ego.clone()],
            vec![near.clone(), far.clone()],
            vec![0.5, 0.5],
        )
        .unwrap();
        assert_eq!(
            decide_warning(&u, &f),
            WarningDecision {
                warn_score: 0.5,
                warn: true
            }
        );
        let f = JointForecast::new(vec![ego.clone(), ego], vec![near, far], vec![0.25, 0.75]);
        let d = decide_warning(&u, &f.unwrap());
        assert_eq!((d.warn_score, d.warn), (0.25, false));
    }
}
