//! Synthetic interactive pairs on procedural and real road geometry.
//!
//! Each scenario is a WOMD-shaped log (91 steps at 10 Hz, current step 10) of two road users
//! whose routes cross or merge: agent 0 is a vehicle (the SDC), agent 1 a vehicle (76%), a
//! cyclist or a pedestrian (12% each). Both drive the IDM along their routes with randomised
//! human parameters and settle by gap acceptance who passes the conflict point first (the
//! `encounter` module's docs give the rules). Their free-flow arrival times at the conflict
//! point are drawn close together and symmetric for two vehicles, so "agent 0 first" and
//! "agent 1 first" are about equally common and tight, slow encounters at intersections are
//! frequent; pedestrians tend to arrive just after the car and wait at the kerb while it
//! passes, which gives the close calls under 2 m that WOMD's pairs show.
//!
//! Maps are procedural (four-way and T intersections with turn connectors, bike lanes and
//! crosswalks; on-ramps, cut-ins and ending bike lanes on straight or curved roads) or the lane
//! graphs of real WOMD maps, cropped to the features within 80 m of the pair's routes.
//! Optional background vehicles drive lanes clear of the pair's routes.
//!
//! Generation is pure: scenario `index` of a [`Generator`] draws everything from a ChaCha8
//! stream seeded by (`seed`, `index`), so scenarios can be made in parallel in any order. A
//! draw that fails a check (boxes overlapping at step 0, agent 0 not moving after the current
//! step, agent 0's route too short for the 1.2x plan) is replaced by the next draw from the
//! same stream.

mod background;
mod curve;
mod driver;
mod encounter;
mod layout;
mod procedural;
mod real;
mod route;
mod tracks;

#[cfg(test)]
mod tests;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geometry::OrientedBox;
use crate::model::{Difficulty, ObjectType, RequiredPrediction, RoadMap, Scenario, Track};

use driver::{DT_S, Driver};
use encounter::{Agent, Encounter, STEPS, Zone, free_arrival_s, start_for_arrival};
use layout::Layout;
use procedural::{Kind, Needs};
use real::RealMaps;
use route::ConflictKind;

/// Where a generator's road geometry comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapSource {
    /// Procedural intersections, ramps and multi-lane roads.
    Procedural,
    /// The lane graphs of the real maps given to [`Generator::new`].
    Real,
    /// Each scenario picks procedural or real by a fair coin.
    Mixed,
}

impl std::str::FromStr for MapSource {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "procedural" => Ok(Self::Procedural),
            "real" => Ok(Self::Real),
            "mixed" => Ok(Self::Mixed),
            other => Err(format!(
                "unknown map source {other:?} (procedural, real or mixed)"
            )),
        }
    }
}

/// How to generate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GenerateConfig {
    /// Seed of every random choice.
    pub seed: u64,
    /// Where road geometry comes from.
    pub maps: MapSource,
    /// Extra vehicles on lanes clear of the pair's routes (fewer when a map has no room).
    pub background_agents: usize,
}

/// Version of what [`Generator::scenario`] makes: bump it with any change that alters a
/// generated scenario, so that caches of generated sets (`sim`'s case cache) are not reused.
pub const GENERATOR_VERSION: u32 = 1;

/// Most background agents a config may ask for.
pub const MAX_BACKGROUND_AGENTS: usize = 64;

/// Why a generator cannot be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SynthError {
    /// Real geometry was asked for without real maps.
    #[error("map source {requested:?} needs real maps, but none were given")]
    NoRealMaps {
        /// The map source asked for.
        requested: MapSource,
    },
    /// No real map yields a pair of vehicle routes that meet.
    #[error(
        "none of the {maps} real maps yields a pair of vehicle routes that cross or merge: {reasons}"
    )]
    NoRoutePairs {
        /// Maps given.
        maps: usize,
        /// Per map, its id and why.
        reasons: String,
    },
    /// Too many background agents.
    #[error("{requested} background agents asked for; at most {MAX_BACKGROUND_AGENTS}")]
    TooManyBackgroundAgents {
        /// The number asked for.
        requested: usize,
    },
}

/// What the generator knows about a scenario's interaction (ground truth for tests and mining).
#[derive(Debug, Clone, PartialEq)]
pub struct SynthTruth {
    /// Procedural kind (`four_way`, `t_junction`, `on_ramp`, `cut_in`, `bike_merge`, with
    /// `_curved` for curved roads) or the real map's id.
    pub layout: String,
    /// Whether the map is a real one.
    pub real_map: bool,
    /// What agent 1 is.
    pub other_type: ObjectType,
    /// True when the routes merge (share the lane after the conflict point), false when they
    /// cross.
    pub merge: bool,
    /// The conflict point, world frame, m.
    pub conflict_point_m: [f64; 2],
    /// Distance each agent still has to go along its route to the conflict point at each step,
    /// m (negative once past it).
    pub to_conflict_m: [[f64; 91]; 2],
    /// First step at which each agent is within 1 m of the conflict point along its route
    /// (`None`: not within the log).
    pub arrival_step: [Option<usize>; 2],
    /// Whether each agent was yielding to the other at some step.
    pub yielded: [bool; 2],
    /// Road left on agent 0's route past its last logged position, m (the ego plans stretch
    /// its progress by up to 1.2, so this exceeds a quarter of its travel after the current
    /// step).
    pub ego_route_left_m: f64,
    /// Draws it took (each draw that fails a check starts over with the next random numbers).
    pub attempts: usize,
}

impl SynthTruth {
    /// The agent (0 or 1) that reaches the conflict point first; `None` when neither does or
    /// both at the same step.
    pub fn first_to_conflict(&self) -> Option<usize> {
        match self.arrival_step {
            [Some(a), Some(b)] if a == b => None,
            [Some(a), Some(b)] => Some(usize::from(b < a)),
            [Some(_), None] => Some(0),
            [None, Some(_)] => Some(1),
            [None, None] => None,
        }
    }
}

/// Makes synthetic interactive pairs.
pub struct Generator {
    config: GenerateConfig,
    real: Option<RealMaps>,
}

/// Draws per scenario before the last complete one is returned as it is.
const MAX_ATTEMPTS: usize = 16;
/// Share of pairs with a cyclist (the design asks for about 10%).
const CYCLIST_SHARE: f64 = 0.12;
/// Share of pairs with a pedestrian (the design asks for about 10%).
const PEDESTRIAN_SHARE: f64 = 0.12;
/// Range of free-flow arrival times at the conflict point, s (the current step is at 1 s).
const ARRIVAL_S: (f64, f64) = (2.0, 7.5);
/// Largest difference of two vehicles' free-flow arrival times, s, either way round:
/// interactive pairs are mined for encounters, so their arrivals are close.
const ARRIVAL_SPREAD_S: f64 = 2.5;
/// Largest difference of a car's and a cyclist's free-flow arrival times, s: they meet at
/// cycling pace, so their encounters are tighter in time.
const CYCLIST_SPREAD_S: f64 = 1.5;
/// Range of a pedestrian's free-flow arrival after the car's, s: walkers tend to reach the kerb
/// just after the car, so that they wait there while it passes more often than the car waits
/// for them.
const PEDESTRIAN_LAG_S: (f64, f64) = (-0.5, 1.5);
/// Share of agents that start standing (waiting at a junction, say).
const STANDING_SHARE: f64 = 0.25;
/// Vehicle desired speeds on real maps, m/s (urban WOMD scenes).
const REAL_SPEED_MPS: (f64, f64) = (3.0, 11.0);
/// The ego plans scale progress by up to 1.2: agent 0's route must go on past its last logged
/// position by this share of its logged future travel, plus [`EGO_ROOM_M`].
const EGO_ROOM_SHARE: f64 = 0.25;
/// Road agent 0's route keeps beyond the 1.2x plan's end, m.
const EGO_ROOM_M: f64 = 5.0;
/// Least travel of agent 0 after the current step, m.
const EGO_MIN_TRAVEL_M: f64 = 2.0;
/// Room kept between the pair's boxes at step 0, m (covers the position noise).
const START_ROOM_M: f64 = 0.3;
/// The WOMD current step.
const CURRENT_STEP: usize = 10;

impl Generator {
    /// A generator for `config`. `real_maps`: scenarios whose lane graphs serve as real road
    /// geometry (may be empty when `config.maps` is procedural; an error otherwise).
    pub fn new(config: GenerateConfig, real_maps: &[Scenario]) -> Result<Self, SynthError> {
        if config.background_agents > MAX_BACKGROUND_AGENTS {
            return Err(SynthError::TooManyBackgroundAgents {
                requested: config.background_agents,
            });
        }
        let real = match config.maps {
            MapSource::Procedural => None,
            requested if real_maps.is_empty() => return Err(SynthError::NoRealMaps { requested }),
            _ => Some(RealMaps::new(real_maps)?),
        };
        Ok(Self { config, real })
    }

    /// The configuration.
    pub fn config(&self) -> &GenerateConfig {
        &self.config
    }

    /// Pairs of vehicle routes found on the real maps (0 for procedural generators).
    pub fn real_route_pairs(&self) -> usize {
        self.real.as_ref().map_or(0, RealMaps::vehicle_pairs)
    }

    /// Scenario `index`. Pure: the same (config, index) always gives the same scenario.
    pub fn scenario(&self, index: u64) -> Scenario {
        self.scenario_with_truth(index).0
    }

    /// Scenario `index` with what the generator knows about its interaction.
    pub fn scenario_with_truth(&self, index: u64) -> (Scenario, SynthTruth) {
        let mut rng = ChaCha8Rng::seed_from_u64(self.config.seed);
        rng.set_stream(index);
        let real = match self.config.maps {
            MapSource::Procedural => false,
            MapSource::Real => true,
            MapSource::Mixed => rng.random_bool(0.5),
        } && self.real.is_some();
        let other = match rng.random::<f64>() {
            r if r < CYCLIST_SHARE => ObjectType::Cyclist,
            r if r < CYCLIST_SHARE + PEDESTRIAN_SHARE => ObjectType::Pedestrian,
            _ => ObjectType::Vehicle,
        };
        let mut last = None;
        for attempt in 1..=MAX_ATTEMPTS {
            if let Some((scenario, mut truth, ok)) =
                self.attempt(&mut rng, index, real, other, None)
            {
                truth.attempts = attempt;
                if ok {
                    return (scenario, truth);
                }
                last = Some((scenario, truth));
            }
        }
        last.unwrap_or_else(|| self.fallback(&mut rng, index))
    }

    /// A vehicle pair at a four-way junction, for when no draw gave a layout at all (which
    /// the junction builder's exhaustive search rules out short of a bug).
    fn fallback(&self, rng: &mut ChaCha8Rng, index: u64) -> (Scenario, SynthTruth) {
        let (scenario, mut truth, _) = (0..MAX_ATTEMPTS)
            .find_map(|_| self.attempt(rng, index, false, ObjectType::Vehicle, Some(Kind::FourWay)))
            .expect("a four-way junction always has crossing manoeuvres");
        truth.attempts = MAX_ATTEMPTS + 1;
        (scenario, truth)
    }

    /// One draw: the scenario, its truth and whether it passes the checks; `None` when the
    /// drawn layout has no meeting routes.
    fn attempt(
        &self,
        rng: &mut ChaCha8Rng,
        index: u64,
        real: bool,
        other: ObjectType,
        forced: Option<Kind>,
    ) -> Option<(Scenario, SynthTruth, bool)> {
        let kind = forced.or_else(|| (!real).then(|| Kind::sample(other, rng)));
        let speed = kind.map_or(REAL_SPEED_MPS, Kind::vehicle_speed_mps);
        let mut drivers = [
            Driver::sample(ObjectType::Vehicle, speed, rng),
            Driver::sample(other, speed, rng),
        ];
        let needs = needs(&drivers, other, self.config.background_agents > 0);
        let layout = match (kind, &self.real) {
            (Some(kind), _) => procedural::build(kind, &needs, rng)?,
            (None, Some(maps)) => maps.layout(other, self.config.background_agents, rng)?,
            (None, None) => return None,
        };
        if layout.other != other {
            drivers[1] = Driver::sample(layout.other, speed, rng);
        }
        let room = (layout.routes[0].len_m - EGO_ROOM_M * 2.0) / ((1.0 + EGO_ROOM_SHARE) * 9.0);
        drivers[0].desired_speed_mps = drivers[0].desired_speed_mps.min(room.max(2.0));
        let sizes = [
            tracks::sample_size(ObjectType::Vehicle, rng),
            tracks::sample_size(layout.other, rng),
        ];
        Some(self.simulate(layout, drivers, sizes, rng, index, real))
    }

    /// Runs the encounter on `layout`, checks it, adds background traffic and assembles the
    /// scenario.
    fn simulate(
        &self,
        layout: Layout,
        drivers: [Driver; 2],
        sizes: [[f64; 3]; 2],
        rng: &mut ChaCha8Rng,
        index: u64,
        real: bool,
    ) -> (Scenario, SynthTruth, bool) {
        let kinds = [ObjectType::Vehicle, layout.other];
        let agents: [Agent; 2] = std::array::from_fn(|i| {
            let size = [sizes[i][0], sizes[i][1]];
            Agent::new(&layout.routes[i], drivers[i], kinds[i], size)
        });
        let zone = Zone::new(&agents, &layout.conflict);
        let starts = draw_starts(&agents, &zone, rng);
        let encounter = encounter::simulate_pair(&agents, &zone, starts);
        let mut taken: Vec<_> = (0..2)
            .map(|i| {
                let size = [agents[i].length_m, agents[i].width_m];
                background::box_at(agents[i].route, starts[i].0, size, 0.0)
            })
            .collect();
        let apart = !grown(taken[0]).overlaps(&grown(taken[1]));
        let ok = apart && ego_ok(&agents[0], &encounter);
        let mut tracks: Vec<Track> = (0..2)
            .map(|i| {
                let profile = &encounter.profiles[i];
                tracks::track(
                    i as i32 + 1,
                    kinds[i],
                    agents[i].route,
                    profile,
                    sizes[i],
                    rng,
                )
            })
            .collect();
        let count = self.config.background_agents;
        let placed = background::place(count, &layout.background, &mut taken, rng);
        tracks.extend(background_tracks(&placed, rng));
        let truth = truth(&layout, &zone, &encounter, real);
        let id = format!("synth-{}-{}-{}", self.config.seed, index, layout.name);
        (assemble(id, tracks, layout.features), truth, ok)
    }
}

/// The WOMD scenario of the pair (tracks 0 and 1, ids 1 and 2) and its background.
fn assemble(id: String, tracks: Vec<Track>, features: Vec<crate::model::MapFeature>) -> Scenario {
    Scenario {
        id,
        timestamps_s: (0..STEPS).map(|k| k as f64 * DT_S).collect(),
        current_time_index: CURRENT_STEP,
        tracks,
        dynamic_map_states: Vec::new(),
        map: RoadMap { features },
        sdc_track_index: 0,
        objects_of_interest: vec![1, 2],
        tracks_to_predict: (0..2)
            .map(|track_index| RequiredPrediction {
                track_index,
                difficulty: Difficulty::Level1,
            })
            .collect(),
        sensors: Default::default(),
    }
}

/// Road the pair may need: any start up to the latest arrival at the highest desired speed,
/// and agent 0's travel over the whole log with room for the 1.2x plan.
fn needs(drivers: &[Driver; 2], other: ObjectType, background: bool) -> Needs {
    let fastest = drivers[0]
        .desired_speed_mps
        .max(drivers[1].desired_speed_mps);
    Needs {
        approach_m: fastest * ARRIVAL_S.1 + 20.0,
        exit_m: drivers[0].desired_speed_mps * 9.0 * (1.0 + EGO_ROOM_SHARE) + 20.0,
        speed_mps: fastest,
        other,
        background,
    }
}

/// `b` grown by [`START_ROOM_M`] in all (half of it on each side).
fn grown(mut b: OrientedBox<f64>) -> OrientedBox<f64> {
    b.half_m[0] += 0.5 * START_ROOM_M;
    b.half_m[1] += 0.5 * START_ROOM_M;
    b
}

/// Starts from which each agent alone would reach the conflict point at the times of
/// [`draw_arrivals`] (capped by the shorter approach), standing or at 50-100% of its speed cap,
/// where it can still stop short of the other's path.
fn draw_starts(agents: &[Agent; 2], zone: &Zone, rng: &mut ChaCha8Rng) -> [(f64, f64); 2] {
    let fracs: [f64; 2] = std::array::from_fn(|_| {
        if rng.random_bool(STANDING_SHARE) {
            0.0
        } else {
            driver::uniform(rng, 0.5, 1.0)
        }
    });
    let latest = (0..2)
        .map(|i| {
            let v = fracs[i] * driver::cap_at(&agents[i].caps, 0.0);
            free_arrival_s(&agents[i], 0.0, v, zone.c_m[i], ARRIVAL_S.1).unwrap_or(ARRIVAL_S.1)
        })
        .fold(ARRIVAL_S.1, f64::min)
        .max(ARRIVAL_S.0);
    let lag = match agents[1].kind {
        ObjectType::Pedestrian => PEDESTRIAN_LAG_S,
        ObjectType::Cyclist => (-CYCLIST_SPREAD_S, CYCLIST_SPREAD_S),
        _ => (-ARRIVAL_SPREAD_S, ARRIVAL_SPREAD_S),
    };
    let arrivals = draw_arrivals(rng, latest, lag);
    std::array::from_fn(|i| {
        let t = arrivals[i];
        // Far enough back to stop comfortably short of the other's path.
        let d = &agents[i].driver;
        let braking = (fracs[i] * d.desired_speed_mps).powi(2) / (2.0 * d.comfort_decel_mps2);
        let hi = (zone.c_m[i] - 1.0).min(zone.stop_m[i] - braking).max(0.0);
        start_for_arrival(&agents[i], zone.c_m[i], t, fracs[i], (0.0, hi))
    })
}

/// Free-flow arrival times of the two agents, s: agent 1 arrives a lag drawn from `lag_s`
/// after agent 0, and agent 0 at a time uniform over the part of [earliest, `latest`] where
/// both fit.
fn draw_arrivals(rng: &mut ChaCha8Rng, latest: f64, lag_s: (f64, f64)) -> [f64; 2] {
    let lag = driver::uniform(rng, lag_s.0, lag_s.1);
    let lo = ARRIVAL_S.0 + (-lag).max(0.0);
    let hi = latest - lag.max(0.0);
    let first = if hi > lo {
        driver::uniform(rng, lo, hi)
    } else {
        0.5 * (ARRIVAL_S.0 + latest - lag)
    };
    [first, first + lag]
}

/// Agent 0 moves after the current step and its route goes on well past where it ends.
fn ego_ok(ego: &Agent, encounter: &Encounter) -> bool {
    let s = &encounter.profiles[0].s_m;
    let travel = s[STEPS - 1] - s[CURRENT_STEP];
    travel > EGO_MIN_TRAVEL_M
        && ego.route.len_m - s[STEPS - 1] >= EGO_ROOM_SHARE * travel + EGO_ROOM_M
}

/// The tracks of the placed background vehicles, ids from 3.
fn background_tracks(placed: &[background::Placed], rng: &mut ChaCha8Rng) -> Vec<Track> {
    let agents: Vec<&Agent> = placed.iter().map(|p| &p.agent).collect();
    let starts: Vec<(f64, f64)> = placed.iter().map(|p| p.start).collect();
    let profiles = encounter::simulate_background(&agents, &starts);
    placed
        .iter()
        .zip(profiles)
        .enumerate()
        .map(|(k, (p, profile))| {
            let a = &p.agent;
            let size_m = [a.length_m, a.width_m, p.height_m];
            tracks::track(
                3 + k as i32,
                ObjectType::Vehicle,
                a.route,
                &profile,
                size_m,
                rng,
            )
        })
        .collect()
}

fn truth(layout: &Layout, zone: &Zone, encounter: &Encounter, real: bool) -> SynthTruth {
    let to_conflict_m: [[f64; STEPS]; 2] = std::array::from_fn(|i| {
        std::array::from_fn(|t| zone.c_m[i] - encounter.profiles[i].s_m[t])
    });
    let arrival_step = to_conflict_m.map(|d| d.iter().position(|&d| d <= 1.0));
    SynthTruth {
        layout: layout.name.clone(),
        real_map: real,
        other_type: layout.other,
        merge: zone.kind == ConflictKind::Merge,
        conflict_point_m: layout.conflict.point_m,
        to_conflict_m,
        arrival_step,
        yielded: encounter.yielded,
        ego_route_left_m: layout.routes[0].len_m - encounter.profiles[0].s_m[STEPS - 1],
        attempts: 0,
    }
}
