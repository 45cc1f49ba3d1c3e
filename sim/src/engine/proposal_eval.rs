//! The open loop of the `pdm` planner (issue 16's open-loop table): at each case's start, as
//! the closed loop sees it, every forecaster's scores of the planner's proposals (the planner's
//! own scorer against its forecasts) beside the true scores (the same scorer against the
//! oracle's run of the world under each proposal), the proposal each would choose, and:
//! - `auc_roc`: the binary AUC-ROC of "is a best proposal" (a true score equal to the best)
//!   scored by the forecaster's score among one case's proposals ([`planner::binary_auc`]; ties
//!   count 1/2), the mean over the cases that have both a best and a worse proposal (the
//!   planner ranks within a case, so cases are not pooled: the oracle scores 1);
//! - `mean_regret`: the mean over cases of the best true score minus the true score of the
//!   forecaster's choice (the planner's argmax, before any emergency brake), in score units;
//! - `wrong_choices`: the share of cases whose choice is not a best proposal.
//!
//! Cases the closed loop skips are skipped here too. Cases run in parallel, results in case
//! order, so nothing depends on the thread count.

use rayon::prelude::*;
use serde::Serialize;

use crate::Result;
use crate::engine::dataset::CaseSet;
use crate::engine::rollout::policy::pdm;
use crate::engine::rollout::run::prepare;
use crate::engine::rollout::{Forecaster, RolloutSettings};

/// Within this of the best true score a proposal counts as a best one.
pub const BEST_TOLERANCE: f64 = 1e-9;

/// One forecaster's open-loop row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProposalRow {
    /// The forecaster's name.
    pub predictor: String,
    /// Cases scored.
    pub cases: usize,
    /// Cases with both a best and a worse proposal (those the AUC-ROC averages).
    pub ranked_cases: usize,
    /// Mean per-case AUC-ROC of "is a best proposal" (`None` without a ranked case).
    pub auc_roc: Option<f64>,
    /// Mean regret of its choice, score units in [0, 1].
    pub mean_regret: f64,
    /// Share of cases whose choice is not a best proposal.
    pub wrong_choices: f64,
}

/// One case: the true scores, and per forecaster its scores and choice.
struct CaseScores {
    truth: Vec<f64>,
    by: Vec<(Vec<f64>, usize)>,
}

/// The open-loop rows of `forecasters` (see the module docs) on `set` (with its maps) under
/// `settings` (its planner must be `pdm`).
pub fn proposal_open_loop(
    set: &CaseSet,
    settings: &RolloutSettings,
    forecasters: &[Forecaster],
) -> Result<Vec<ProposalRow>> {
    let utility = settings.utility();
    let reactor = settings.reactor().reactor();
    let budget = settings.map_budget();
    let cases: Vec<Option<CaseScores>> = set
        .cases
        .par_iter()
        .map(|case| -> Result<Option<CaseScores>> {
            let Ok((world, start)) = prepare(
                case,
                settings,
                utility.as_ref(),
                reactor.as_ref(),
                Some(&budget),
            )?
            else {
                return Ok(None);
            };
            let truth = pdm::decide(&world, &Forecaster::Oracle, &start)?
                .replan
                .utilities;
            let by = forecasters
                .iter()
                .map(|f| {
                    pdm::decide(&world, f, &start).map(|d| (d.replan.utilities, d.replan.chosen))
                })
                .collect::<Result<_>>()?;
            Ok(Some(CaseScores { truth, by }))
        })
        .collect::<Result<_>>()?;
    let cases: Vec<CaseScores> = cases.into_iter().flatten().collect();
    Ok(forecasters
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let (mut auc_sum, mut ranked) = (0.0, 0usize);
            let (mut regret, mut wrong) = (0.0, 0usize);
            for c in &cases {
                let best = c.truth.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let (s, chosen) = &c.by[i];
                let labels: Vec<bool> = c
                    .truth
                    .iter()
                    .map(|t| *t >= best - BEST_TOLERANCE)
                    .collect();
                if let Ok(auc) = planner::binary_auc(&labels, s) {
                    auc_sum += auc;
                    ranked += 1;
                }
                regret += best - c.truth[*chosen];
                wrong += usize::from(c.truth[*chosen] < best - BEST_TOLERANCE);
            }
            let n = cases.len().max(1) as f64;
            ProposalRow {
                predictor: f.name(),
                cases: cases.len(),
                ranked_cases: ranked,
                auc_roc: (ranked > 0).then(|| auc_sum / ranked as f64),
                mean_regret: regret / n,
                wrong_choices: wrong as f64 / n,
            }
        })
        .collect())
}
