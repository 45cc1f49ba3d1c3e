//! Rolling cases out: one case with one forecaster ([`rollout_case`]), and every case of a set
//! with every forecaster in parallel ([`run_closed_loop`]), keeping the rollouts of the cases
//! a recording shows in the same pass ([`run_closed_loop_detailed`]). A case that cannot be
//! rolled out is skipped and counted by reason, never an error: a parked ego, a route too
//! short for the horizon, missing states.

use planner::{TaskUtility, is_parked, plan_candidates};
use rayon::prelude::*;
use reactors::{Idm, Reactor, ReactorError};
use scenarios::case::{Case, SkipReason};
use scenarios::case_map::MapBudget;
use std::collections::BTreeMap;

use super::advance::{Action, advance};
use super::forecaster::Forecaster;
use super::history::RolloutHistory;
use super::metrics::RolloutMetrics;
use super::policy::forecasts::intent_of;
use super::policy::{Candidate, PolicyMemory, act, paper, pdm};
use super::results::{ClosedLoopResults, Rollout, RolloutRecord};
use super::score::at_fault_collision;
use super::settings::{OthersMode, PlannerKind, RolloutSettings};
use super::state::{OtherAgent, SimState, World};
use crate::engine::dataset::CaseSet;
use crate::engine::evaluate::skipped_names;
use crate::engine::results::reason_name;
use crate::engine::seeds::{Stream, case_seed};
use crate::{Error, Result};

/// A case's rollout, or why it has none.
pub type CaseRollout = std::result::Result<Rollout, SkipReason>;

/// The state at the start of `world`'s rollout: the object driven by `reactor`, the others as
/// the settings say. Missing states of the object are a skip reason; a reactor with no
/// step-by-step form is an error.
fn start_state(
    world: &World,
    settings: &RolloutSettings,
    reactor: &dyn Reactor,
) -> Result<std::result::Result<SimState, SkipReason>> {
    let case = world.case;
    let driver = match reactor.driver(case, case_seed(settings.seed(), &case.id, Stream::Reactor)) {
        Ok(d) => d,
        Err(
            ReactorError::Layout { .. }
            | ReactorError::InvalidStep { .. }
            | ReactorError::NonFinite { .. },
        ) => return Ok(Err(SkipReason::MissingStates)),
        Err(e) => return Err(Error::reactor(case)(e)),
    };
    let others = match world.others {
        OthersMode::Log => vec![OtherAgent::Log; case.others.len()],
        OthersMode::Idm => {
            let idm = Idm::bark();
            (0..case.others.len())
                .map(|i| match idm.other_driver(case, i) {
                    Some(d) => OtherAgent::Idm(Box::new(d)),
                    None => OtherAgent::Log,
                })
                .collect()
        }
    };
    Ok(Ok(SimState::start(world, driver, others)))
}

/// The world and its start state for `case`, or why it cannot be rolled out.
pub(crate) fn prepare<'a>(
    case: &'a Case,
    settings: &RolloutSettings,
    utility: &'a dyn TaskUtility,
    reactor: &dyn Reactor,
    budget: Option<&MapBudget>,
) -> Result<std::result::Result<(World<'a>, SimState), SkipReason>> {
    let world = match World::new(case, settings, utility, budget) {
        Ok(w) => w,
        Err(reason) => return Ok(Err(reason)),
    };
    let plans = plan_candidates(case).map_err(Error::planner(case))?;
    if is_parked(&plans) {
        return Ok(Err(SkipReason::ParkedEgo));
    }
    Ok(start_state(&world, settings, reactor)?.map(|start| (world, start)))
}

/// The history of `world` from `state` with the ego holding `candidate` to the end.
fn held(world: &World, start: &SimState, candidate: &Candidate) -> RolloutHistory {
    let mut state = start.clone();
    let mut history = RolloutHistory::start(world, &state);
    for (k, &next) in candidate.poses.iter().enumerate() {
        let intent = (k == 0).then(|| intent_of(start, candidate));
        state = advance(world, state, &Action { next, intent });
        history.push(world, &state, None);
    }
    history
}

/// Whether every fixed candidate of the planner, held from the start to the end, collides at
/// fault (nuPlan's rule): the collision could not have been avoided by any trajectory the
/// planner offers at the start.
fn unavoidable(world: &World, start: &SimState) -> Result<bool> {
    let candidates = match world.planner {
        PlannerKind::Paper => paper::candidates(world, start)?.candidates,
        PlannerKind::Pdm => pdm::proposals(world, start),
    };
    Ok(candidates
        .iter()
        .all(|c| at_fault_collision(world, &held(world, start, c))))
}

/// The rollout of `world` from `start` with `forecaster`.
fn roll(world: &World, forecaster: &Forecaster, start: SimState) -> Result<Rollout> {
    let mut state = start;
    let mut memory = PolicyMemory::default();
    let mut history = RolloutHistory::start(world, &state);
    while !state.done(world) {
        let (action, replan) = act(world, forecaster, &state, &mut memory)?;
        state = advance(world, state, &action);
        history.push(world, &state, replan);
    }
    let mut metrics = RolloutMetrics::of(world, &history).map_err(Error::planner(world.case))?;
    metrics.others_on_log = state
        .others
        .iter()
        .filter(|o| matches!(o, OtherAgent::Log))
        .count();
    Ok(Rollout { history, metrics })
}

/// The rollout of one case with one forecaster, or why it was skipped. `utility` and `reactor`
/// are the settings' (made once per run: [`RolloutSettings::utility`],
/// [`reactors::ReactorKind::reactor`]); the case's map is read within the settings' budget.
pub fn rollout_case(
    case: &Case,
    settings: &RolloutSettings,
    utility: &dyn TaskUtility,
    reactor: &dyn Reactor,
    forecaster: &Forecaster,
) -> Result<CaseRollout> {
    let budget = settings.map_budget();
    let (world, start) = match prepare(case, settings, utility, reactor, Some(&budget))? {
        Ok(ws) => ws,
        Err(reason) => return Ok(Err(reason)),
    };
    let unavoidable = unavoidable(&world, &start)?;
    let mut rollout = roll(&world, forecaster, start)?;
    rollout.metrics.unavoidable = unavoidable;
    Ok(Ok(rollout))
}

/// One recorded case: its index in the set and each forecaster's rollout of it (by name).
pub struct RecordedRollouts {
    /// Index of the case in the set.
    pub index: usize,
    /// (forecaster name, its rollout), in the run's forecaster order.
    pub rollouts: Vec<(String, Rollout)>,
}

/// Rolls every case of `set` out with every forecaster, cases in parallel; the results are in
/// case order and do not depend on the number of threads.
pub fn run_closed_loop(
    set: &CaseSet,
    settings: &RolloutSettings,
    forecasters: &[Forecaster],
) -> Result<ClosedLoopResults> {
    run_closed_loop_detailed(set, settings, forecasters, &[]).map(|(results, _)| results)
}

/// One case's rollouts: each forecaster's record, with the rollouts kept when the case is
/// recorded; or why the case was skipped.
type CaseRollouts = std::result::Result<(Vec<RolloutRecord>, Option<RecordedRollouts>), SkipReason>;

/// The cases of a set rolled out, in case order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RolledOut {
    /// Each rolled-out case's index in its set (a shard's: in the whole set) and its record
    /// per forecaster, by ascending index.
    pub cases: Vec<(usize, Vec<RolloutRecord>)>,
    /// The cases the loop skipped (a parked ego, a route too short, missing states): index
    /// and reason, by ascending index.
    pub skipped: Vec<(usize, SkipReason)>,
}

impl RolledOut {
    /// The results of these rollouts by the forecasters `names`, of a run with `settings` on
    /// cases from `source` that skipped `skipped` (by reason name) before the loop: the
    /// single run and `sim merge` of its shards both end here.
    pub fn results(
        self,
        settings: &RolloutSettings,
        source: &str,
        mut skipped: BTreeMap<String, usize>,
        names: Vec<String>,
    ) -> ClosedLoopResults {
        let mut runs: Vec<Vec<RolloutRecord>> = names.iter().map(|_| Vec::new()).collect();
        for (_, records) in self.cases {
            for (run, r) in runs.iter_mut().zip(records) {
                run.push(r);
            }
        }
        for (_, reason) in self.skipped {
            *skipped.entry(reason_name(reason)).or_default() += 1;
        }
        ClosedLoopResults::new(
            settings,
            source,
            skipped,
            names.into_iter().zip(runs).collect(),
        )
    }
}

/// [`run_closed_loop`], also returning the rollouts (histories and metrics) of the cases at
/// `recorded` (indices into `set.cases`, ascending), in case order; skipped cases, which have
/// no rollout, give none. The other cases' histories are dropped as soon as they are scored.
pub fn run_closed_loop_detailed(
    set: &CaseSet,
    settings: &RolloutSettings,
    forecasters: &[Forecaster],
    recorded: &[usize],
) -> Result<(ClosedLoopResults, Vec<RecordedRollouts>)> {
    let (rolled, details) = roll_out(set, settings, forecasters, recorded)?;
    let results = rolled.results(
        settings,
        &set.source,
        skipped_names(&set.skipped),
        forecasters.iter().map(Forecaster::name).collect(),
    );
    Ok((results, details))
}

/// Every case of `set` rolled out with every forecaster, cases in parallel (the result is in
/// case order and does not depend on the number of threads), with the rollouts of the cases
/// at `recorded` ([`run_closed_loop_detailed`]). Each case's world, start and
/// [`RolloutMetrics::unavoidable`] are made once, for all the forecasters.
pub fn roll_out(
    set: &CaseSet,
    settings: &RolloutSettings,
    forecasters: &[Forecaster],
    recorded: &[usize],
) -> Result<(RolledOut, Vec<RecordedRollouts>)> {
    let utility = settings.utility();
    let reactor = settings.reactor().reactor();
    let budget = settings.map_budget();
    let per_case: Vec<CaseRollouts> = set
        .cases
        .par_iter()
        .enumerate()
        .map(|(index, case)| {
            let (world, start) = match prepare(
                case,
                settings,
                utility.as_ref(),
                reactor.as_ref(),
                Some(&budget),
            )? {
                Ok(ws) => ws,
                Err(reason) => return Ok(Err(reason)),
            };
            let unavoidable = unavoidable(&world, &start)?;
            let keep = recorded.binary_search(&index).is_ok();
            let mut records = Vec::with_capacity(forecasters.len());
            let mut kept = Vec::new();
            for f in forecasters {
                let mut r = roll(&world, f, start.clone())?;
                r.metrics.unavoidable = unavoidable;
                records.push(RolloutRecord::new(&case.id, &r));
                if keep {
                    kept.push((f.name(), r));
                }
            }
            let detail = keep.then_some(RecordedRollouts {
                index,
                rollouts: kept,
            });
            Ok(Ok((records, detail)))
        })
        .collect::<Result<_>>()?;
    let mut rolled = RolledOut::default();
    let mut details = Vec::new();
    for (index, item) in per_case.into_iter().enumerate() {
        match item {
            Ok((records, detail)) => {
                rolled.cases.push((index, records));
                details.extend(detail);
            }
            Err(reason) => rolled.skipped.push((index, reason)),
        }
    }
    Ok((rolled, details))
}

#[cfg(test)]
mod tests {
    use planner::Task;
    use reactors::ReactorKind;

    use super::*;
    use crate::engine::dataset::default_case_set;
    use crate::engine::rollout::score::rollout_score;

    #[test]
    fn the_unavoidable_test_reads_the_at_fault_collision_the_rollout_score_gives() {
        // Every PDM proposal held from the start over the first 40 default cases with their
        // maps (IDM object): at_fault_collision alone against the whole rollout score, and
        // some of them collide at fault, so both answers are exercised.
        let settings = RolloutSettings::new(Task::Planning, ReactorKind::Idm, 0, 1.0)
            .unwrap()
            .with(PlannerKind::Pdm, OthersMode::Log);
        let budget = settings.map_budget();
        let set = default_case_set(40, 0).unwrap().with_maps(&budget).unwrap();
        let (utility, reactor) = (settings.utility(), settings.reactor().reactor());
        let mut at_fault = [0usize; 2];
        for case in &set.cases {
            let Ok((world, start)) = prepare(
                case,
                &settings,
                utility.as_ref(),
                reactor.as_ref(),
                Some(&budget),
            )
            .unwrap() else {
                continue;
            };
            let speed0 = f64::from(case.ego.current_speed_mps(case.current, case.step_s));
            for c in pdm::proposals(&world, &start) {
                let history = held(&world, &start, &c);
                let whole = rollout_score(&world, &history, speed0, 0.0).at_fault_collision;
                assert_eq!(
                    at_fault_collision(&world, &history),
                    whole,
                    "{} {}",
                    case.id,
                    c.label
                );
                at_fault[usize::from(whole)] += 1;
            }
        }
        assert!(at_fault[0] > 0 && at_fault[1] > 0, "{at_fault:?}");
    }
}
