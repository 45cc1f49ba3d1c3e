//! Training examples for the `pdm` planner: each case at its start as the closed loop sees it
//! (the same world, start state, proposals and oracle as `sim run --closed-loop --planner
//! pdm`), its proposals, the object's true future under each (the oracle runs the world, the
//! reactor answering each proposal), what the scorer knows of each, and the proposal the
//! planner picks with the oracle: the best under the true futures.

use std::path::Path;

use predictor::{Backbone, ProposalExample, Scene, VectorConfig};
use rayon::prelude::*;

use crate::engine::dataset::CaseSet;
use crate::engine::rollout::policy::pdm;
use crate::engine::rollout::run::prepare;
use crate::engine::rollout::{Forecaster, RolloutSettings};
use crate::{Error, Result};

/// The proposal examples of `set` under `settings` (cases the closed loop skips are dropped)
/// for a model of `backbone` trained into `model` (which errors name); built in parallel, in
/// case order. The set carries its maps (the proposals' lanes, the vector backbone's scene).
pub fn build_proposal_examples(
    set: &CaseSet,
    settings: &RolloutSettings,
    backbone: Backbone,
    model: &Path,
) -> Result<Vec<ProposalExample>> {
    let utility = settings.utility();
    let reactor = settings.reactor().reactor();
    let budget = settings.map_budget();
    let examples: Vec<Option<ProposalExample>> = set
        .cases
        .par_iter()
        .map(|case| -> Result<Option<ProposalExample>> {
            let (world, start) = match prepare(
                case,
                settings,
                utility.as_ref(),
                reactor.as_ref(),
                Some(&budget),
            )? {
                Ok(ws) => ws,
                Err(_) => return Ok(None),
            };
            let candidates = pdm::proposals(&world, &start);
            let geometry = pdm::geometries(&world, &start, &candidates);
            let decision = pdm::decide(&world, &Forecaster::Oracle, &start)?;
            let truths = decision
                .replan
                .forecasts
                .as_ref()
                .map(|fs| fs.iter().map(|f| f.samples()[0].clone()).collect())
                .unwrap_or_default();
            let plans = candidates.into_iter().map(|c| c.plan.xy_m).collect();
            let example =
                ProposalExample::new(case, plans, geometry, truths, decision.replan.chosen)
                    .and_then(|e| match backbone {
                        Backbone::Paper => Ok(e),
                        Backbone::Vector => {
                            Ok(e.with_scene(Scene::of_case(case, &VectorConfig::default())?))
                        }
                    })
                    .map_err(Error::training(model))?;
            Ok(Some(example))
        })
        .collect::<Result<_>>()?;
    Ok(examples.into_iter().flatten().collect())
}
