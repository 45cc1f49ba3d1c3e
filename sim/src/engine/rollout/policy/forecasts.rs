//! What the ego expects of the others under each candidate trajectory: the object's forecast
//! (a predictor on the view, or the oracle: the world itself run forward under the candidate),
//! and the other agents' futures (the oracle's own run; for a predictor, constant velocity).

use planner::cls::collision::TrackClass;
use planner::{Forecast, Plan};
use predictor::forecasts_for;
use reactors::ego::heading_towards;
use scenarios::case::{Case, CaseAgent};

use super::Candidate;
use crate::engine::rollout::advance::{Action, advance};
use crate::engine::rollout::forecaster::Forecaster;
use crate::engine::rollout::pose::Pose;
use crate::engine::rollout::state::{SimState, World};
use crate::engine::rollout::view::{shift_forecast, shift_plan, view_case};
use crate::{Error, Result};

/// An agent's future as the scorer reads it: its class, its box, its pose at each step from
/// now (index 0) on, case frame (`None` where it is absent).
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// nuPlan's class of it.
    pub class: TrackClass,
    /// Half length and half width, m.
    pub half_m: [f32; 2],
    /// Poses, now first.
    pub poses: Vec<Option<Pose>>,
}

impl Track {
    /// The track of `agent` through `xy_m` (now first), headed along its motion from
    /// `heading_rad` now (kept while it stands).
    pub fn along(agent: &CaseAgent, xy_m: &[[f32; 2]], heading_rad: f32) -> Self {
        let mut h = heading_rad;
        let poses = xy_m
            .iter()
            .enumerate()
            .map(|(k, &p)| {
                if k > 0 {
                    h = heading_towards(xy_m[k - 1], p, h);
                }
                Some(Pose {
                    xy_m: p,
                    heading_rad: h,
                })
            })
            .collect();
        Self {
            class: TrackClass::of(agent.object_type),
            half_m: [0.5 * agent.length_m, 0.5 * agent.width_m],
            poses,
        }
    }
}

/// The world under one candidate, as the oracle runs it: the object's positions at every
/// step after now, its track, and every other agent's track.
pub struct OracleRun {
    /// The object's positions, one per step of the candidate, m.
    pub object_m: Vec<[f32; 2]>,
    /// The object's track (now first): its simulated poses, headings included.
    pub object: Track,
    /// The other agents' tracks (now first), in the case's order.
    pub others: Vec<Track>,
}

/// The world run forward from `state` with the ego driving `candidate` to its end (its first
/// step carries the intent): the same [`advance`] as the rollout's, so the oracle is exact.
pub fn oracle_run(world: &World, state: &SimState, candidate: &Candidate) -> OracleRun {
    let case = world.case;
    let mut sim = state.clone();
    let mut others: Vec<Track> = case
        .others
        .iter()
        .enumerate()
        .map(|(i, a)| Track {
            class: TrackClass::of(a.object_type),
            half_m: [0.5 * a.length_m, 0.5 * a.width_m],
            poses: vec![sim.other_pose(world, i, 0)],
        })
        .collect();
    let o = &case.object;
    let mut object = Track {
        class: TrackClass::of(o.object_type),
        half_m: [0.5 * o.length_m, 0.5 * o.width_m],
        poses: vec![Some(sim.object_pose())],
    };
    let mut object_m = Vec::with_capacity(candidate.poses.len());
    for (k, &next) in candidate.poses.iter().enumerate() {
        let intent = (k == 0).then(|| intent_of(state, candidate));
        sim = advance(world, sim, &Action { next, intent });
        object_m.push(sim.object.position_m());
        object.poses.push(Some(sim.object_pose()));
        for (i, t) in others.iter_mut().enumerate() {
            t.poses.push(sim.other_pose(world, i, 0));
        }
    }
    OracleRun {
        object_m,
        object,
        others,
    }
}

/// The path the ego is about to drive under `candidate`: where it is now, then the candidate's
/// points (what the object reads as its intent).
pub fn intent_of(state: &SimState, candidate: &Candidate) -> Vec<[f32; 2]> {
    let mut intent = Vec::with_capacity(candidate.poses.len() + 1);
    intent.push(state.ego.xy_m);
    intent.extend(candidate.poses.iter().map(|p| p.xy_m));
    intent
}

/// The other agents at constant velocity from now (what a predictor's planner assumes of
/// them): `steps` steps after now, each present agent at its velocity, its heading kept.
pub fn constant_velocity_others(world: &World, state: &SimState, steps: usize) -> Vec<Track> {
    let case = world.case;
    let dt = case.step_s;
    (0..case.others.len())
        .map(|i| {
            let a = &case.others[i];
            let poses = match state.other_pose(world, i, 0) {
                None => vec![None; steps + 1],
                Some(now) => {
                    let v = state.other_velocity_mps(world, i);
                    (0..=steps)
                        .map(|k| {
                            let t = k as f32 * dt;
                            Some(Pose {
                                xy_m: [now.xy_m[0] + v[0] * t, now.xy_m[1] + v[1] * t],
                                heading_rad: now.heading_rad,
                            })
                        })
                        .collect()
                }
            };
            Track {
                class: TrackClass::of(a.object_type),
                half_m: [0.5 * a.length_m, 0.5 * a.width_m],
                poses,
            }
        })
        .collect()
}

/// What the ego asks the forecaster about at a replan.
pub struct Asked {
    /// The candidates, case frame.
    pub candidates: Vec<Candidate>,
    /// Their plans in the view's frame (what a predictor reads), in the same order.
    pub view_plans: Vec<Plan>,
    /// The predictor's view ([`view_case`]).
    pub view: Case,
    /// The shift from the case frame into the view, m.
    pub shift_m: [f32; 2],
}

impl Asked {
    /// `candidates` at `state` with the view of it and their plans moved into the view.
    pub fn new(world: &World, state: &SimState, candidates: Vec<Candidate>) -> Self {
        let (view, shift_m) = view_case(world, state);
        let view_plans = candidates
            .iter()
            .map(|c| shift_plan(&c.plan, shift_m))
            .collect();
        Self {
            candidates,
            view_plans,
            view,
            shift_m,
        }
    }
}

/// The object's forecast under each of `asked`'s candidates, in the view's frame, and the other
/// agents' futures under each (case frame; one set per candidate for the oracle, one shared set
/// of constant-velocity tracks for a predictor when `with_others`), from `forecaster`: `None`
/// for a forecaster that forecasts nothing (the blind baseline, the always-aggressive policy).
/// A predictor is asked once for a plan-free model, once with every plan for a
/// plan-conditioned one ([`forecasts_for`]).
pub fn forecasts(
    world: &World,
    forecaster: &Forecaster,
    state: &SimState,
    asked: &Asked,
    with_others: bool,
) -> Result<Option<Futures>> {
    let Asked {
        candidates,
        view_plans,
        view,
        shift_m,
    } = asked;
    let shift_m = *shift_m;
    let case = world.case;
    match forecaster {
        Forecaster::Oracle => {
            let mut object_in_view = Vec::with_capacity(candidates.len());
            let mut objects = Vec::with_capacity(candidates.len());
            let mut others = Vec::with_capacity(candidates.len());
            for c in candidates {
                let run = oracle_run(world, state, c);
                let f = Forecast::certain(run.object_m).map_err(Error::planner(case))?;
                object_in_view.push(shift_forecast(&f, shift_m).map_err(Error::planner(case))?);
                objects.push(run.object);
                others.push(run.others);
            }
            Ok(Some(Futures {
                object_in_view,
                exact_object: Some(objects),
                others: OthersFutures::PerCandidate(others),
            }))
        }
        Forecaster::Model(p) => {
            let object_in_view = forecasts_for(p.as_ref(), view, view_plans)
                .map_err(Error::predictor(case, p.as_ref()))?;
            let others = if with_others {
                constant_velocity_others(world, state, world.steps)
            } else {
                Vec::new()
            };
            Ok(Some(Futures {
                object_in_view,
                exact_object: None,
                others: OthersFutures::Shared(others),
            }))
        }
        Forecaster::Blind | Forecaster::Aggressive => Ok(None),
    }
}

/// What a forecaster expects under the candidates.
pub struct Futures {
    /// The object's forecast under each candidate, in the view's frame.
    pub object_in_view: Vec<Forecast>,
    /// The oracle's: the object's exact track under each candidate (headings and all, which a
    /// forecast of positions leaves to be guessed from the motion).
    pub exact_object: Option<Vec<Track>>,
    /// The other agents' futures.
    pub others: OthersFutures,
}

/// The other agents' futures under the candidates.
pub enum OthersFutures {
    /// One set per candidate (the oracle runs the world under each).
    PerCandidate(Vec<Vec<Track>>),
    /// One set for every candidate (constant velocity does not depend on the ego).
    Shared(Vec<Track>),
}

impl Futures {
    /// The object's forecast under each candidate in the case frame: the view's, shifted back
    /// by `shift_m` (the shift from the case frame into the view).
    pub fn object_in_case(&self, case: &Case, shift_m: [f32; 2]) -> Result<Vec<Forecast>> {
        let back = [-shift_m[0], -shift_m[1]];
        self.object_in_view
            .iter()
            .map(|f| shift_forecast(f, back).map_err(Error::planner(case)))
            .collect()
    }
}

impl OthersFutures {
    /// The other agents' tracks under candidate `i`.
    pub fn under(&self, i: usize) -> &[Track] {
        match self {
            OthersFutures::PerCandidate(v) => &v[i],
            OthersFutures::Shared(v) => v,
        }
    }
}
