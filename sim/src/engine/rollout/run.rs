//! Rolling cases out: one case with one forecaster ([`rollout_case`]), and every case of a set
//! with every forecaster in parallel ([`run_closed_loop`]), keeping the histories of the cases
//! a recording shows in the same pass ([`run_closed_loop_detailed`]).

use planner::{TaskUtility, is_parked, plan_candidates};
use rayon::prelude::*;
use reactors::Reactor;
use std::collections::BTreeMap;

use scenarios::case::{Case, SkipReason};

use super::forecaster::Forecaster;
use super::history::RolloutHistory;
use super::metrics::RolloutMetrics;
use super::results::{ClosedLoopResults, Rollout, RolloutRecord};
use super::settings::RolloutSettings;
use super::state::{SimState, World};
use super::step::step;
use crate::engine::dataset::CaseSet;
use crate::engine::evaluate::skipped_names;
use crate::engine::results::reason_name;
use crate::engine::seeds::{Stream, case_seed};
use crate::{Error, Result};

/// The rollout of one case; `Ok(None)` for a parked ego (its plans at the start end less than
/// 1 m apart, skipped as in the open loop). `utility` and `reactor` are the settings' (made
/// once per run: [`RolloutSettings::utility`], [`reactors::ReactorKind::reactor`]).
pub fn rollout_case(
    case: &Case,
    settings: &RolloutSettings,
    utility: &dyn TaskUtility,
    reactor: &dyn Reactor,
    forecaster: &Forecaster,
) -> Result<Option<Rollout>> {
    let world = World::new(case, settings, utility)?;
    let plans = plan_candidates(case).map_err(Error::planner(case))?;
    if is_parked(&plans) {
        return Ok(None);
    }
    let driver = reactor
        .driver(case, case_seed(settings.seed(), &case.id, Stream::Reactor))
        .map_err(Error::reactor(case))?;
    let mut state = SimState::start(&world, driver);
    let mut history = RolloutHistory::start(&world, &state);
    while !state.done(&world) {
        let (next, replan) = step(&world, forecaster, state)?;
        history.push(&world, &next, replan);
        state = next;
    }
    let metrics = RolloutMetrics::of(&world, &history).map_err(Error::planner(case))?;
    Ok(Some(Rollout { history, metrics }))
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
/// recorded; `None` for a parked ego.
type CaseRollouts = Option<(Vec<RolloutRecord>, Option<RecordedRollouts>)>;

/// The cases of a set rolled out, in case order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RolledOut {
    /// Each rolled-out case's index in its set (a shard's: in the whole set) and its record
    /// per forecaster, by ascending index.
    pub cases: Vec<(usize, Vec<RolloutRecord>)>,
    /// Indices of the cases skipped for a parked ego, ascending.
    pub parked: Vec<usize>,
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
        if !self.parked.is_empty() {
            *skipped
                .entry(reason_name(SkipReason::ParkedEgo))
                .or_default() += self.parked.len();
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
/// `recorded` (indices into `set.cases`, ascending), in case order; parked egos, which have no
/// rollout, give none. The other cases' histories are dropped as soon as they are scored.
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
/// at `recorded` ([`run_closed_loop_detailed`]).
pub fn roll_out(
    set: &CaseSet,
    settings: &RolloutSettings,
    forecasters: &[Forecaster],
    recorded: &[usize],
) -> Result<(RolledOut, Vec<RecordedRollouts>)> {
    let utility = settings.utility();
    let reactor = settings.reactor().reactor();
    let per_case: Vec<CaseRollouts> = set
        .cases
        .par_iter()
        .enumerate()
        .map(|(index, case)| {
            let keep = recorded.binary_search(&index).is_ok();
            let mut records = Vec::with_capacity(forecasters.len());
            let mut kept = Vec::new();
            for f in forecasters {
                match rollout_case(case, settings, utility.as_ref(), reactor.as_ref(), f)? {
                    Some(r) => {
                        records.push(RolloutRecord::new(&case.id, &r));
                        if keep {
                            kept.push((f.name(), r));
                        }
                    }
                    None => return Ok(None),
                }
            }
            let detail = keep.then_some(RecordedRollouts {
                index,
                rollouts: kept,
            });
            Ok(Some((records, detail)))
        })
        .collect::<Result<_>>()?;
    let mut rolled = RolledOut::default();
    let mut details = Vec::new();
    for (index, item) in per_case.into_iter().enumerate() {
        match item {
            Some((records, detail)) => {
                rolled.cases.push((index, records));
                details.extend(detail);
            }
            None => rolled.parked.push(index),
        }
    }
    Ok((rolled, details))
}
