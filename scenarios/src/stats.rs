//! Distributions a researcher compares between a synthetic and a real set of interactive pairs:
//! speeds, accelerations, the pair's closest approach, relations and conflict kinds.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::interaction::{ConflictKind, Relation};
use crate::mining::objects_of_interest_pair;
use crate::model::{ObjectType, Scenario, Track};

/// Summary of a sample: count, mean and percentiles.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Distribution {
    /// Number of values.
    pub count: usize,
    /// Mean.
    pub mean: f64,
    /// 10th percentile.
    pub p10: f64,
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// Largest value.
    pub max: f64,
}

/// Percentile `q` in [0, 100] of sorted values, interpolated linearly between closest ranks
/// (numpy's default, so the numbers compare with `numpy.percentile`).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = q / 100.0 * (sorted.len() - 1) as f64;
    let (lo, hi) = (rank.floor() as usize, rank.ceil() as usize);
    sorted[lo] + (rank - lo as f64) * (sorted[hi] - sorted[lo])
}

impl Distribution {
    /// Summarises values (NaNs must not be among them).
    pub fn of(mut values: Vec<f64>) -> Self {
        values.sort_by(f64::total_cmp);
        if values.is_empty() {
            return Self::default();
        }
        Self {
            count: values.len(),
            mean: values.iter().sum::<f64>() / values.len() as f64,
            p10: percentile(&values, 10.0),
            p50: percentile(&values, 50.0),
            p90: percentile(&values, 90.0),
            max: values[values.len() - 1],
        }
    }
}

/// Statistics of a set of scenarios' interactive pairs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetStats {
    /// Scenarios read.
    pub scenarios: usize,
    /// Scenarios with an analysable `objects_of_interest` pair.
    pub pairs: usize,
    /// Speed of the pair's agents at every valid step, m/s.
    pub speed_mps: Distribution,
    /// Longitudinal acceleration magnitude between consecutive valid steps, m/s^2.
    pub abs_accel_mps2: Distribution,
    /// Closest centre distance of the pair over the future, m.
    pub closest_approach_m: Distribution,
    /// Pairs per relation.
    pub relations: BTreeMap<Relation, usize>,
    /// Pairs per conflict kind (`none` when the paths do not meet).
    pub conflicts: BTreeMap<String, usize>,
    /// Pairs per agent types, e.g. `vehicle-pedestrian`.
    pub pair_types: BTreeMap<String, usize>,
}

/// Accumulates scenarios one at a time (so a large set streams) into [`SetStats`].
#[derive(Debug, Default)]
pub struct StatsBuilder {
    scenarios: usize,
    speeds: Vec<f64>,
    accels: Vec<f64>,
    closest: Vec<f64>,
    relations: BTreeMap<Relation, usize>,
    conflicts: BTreeMap<String, usize>,
    pair_types: BTreeMap<String, usize>,
}

fn type_name(t: ObjectType) -> String {
    format!("{t:?}").to_lowercase()
}

fn conflict_name(kind: Option<ConflictKind>) -> String {
    kind.map_or("none".into(), |k| format!("{k:?}").to_lowercase())
}

impl StatsBuilder {
    /// Adds one scenario; only its `objects_of_interest` pair is measured.
    pub fn add(&mut self, s: &Scenario) {
        self.scenarios += 1;
        let Some(pair) = objects_of_interest_pair(s) else {
            return;
        };
        for &i in &pair.tracks {
            self.add_motion(&s.tracks[i], &s.timestamps_s);
        }
        let a = &pair.analysis;
        self.closest.push(a.closest_approach_m);
        *self.relations.entry(a.relation).or_default() += 1;
        *self
            .conflicts
            .entry(conflict_name(a.conflict.map(|c| c.kind)))
            .or_default() += 1;
        let mut types = pair.tracks.map(|i| s.tracks[i].object_type);
        types.sort();
        *self
            .pair_types
            .entry(format!("{}-{}", type_name(types[0]), type_name(types[1])))
            .or_default() += 1;
    }

    fn add_motion(&mut self, track: &Track, timestamps_s: &[f64]) {
        let mut previous: Option<(f64, f64)> = None;
        for (state, &t) in track.states.iter().zip(timestamps_s) {
            if !state.valid {
                previous = None;
                continue;
            }
            let speed = f64::from(state.velocity_mps[0]).hypot(f64::from(state.velocity_mps[1]));
            self.speeds.push(speed);
            if let Some((t0, v0)) = previous {
                self.accels.push(((speed - v0) / (t - t0)).abs());
            }
            previous = Some((t, speed));
        }
    }

    /// The statistics of everything added.
    pub fn finish(self) -> SetStats {
        SetStats {
            scenarios: self.scenarios,
            pairs: self.closest.len(),
            speed_mps: Distribution::of(self.speeds),
            abs_accel_mps2: Distribution::of(self.accels),
            closest_approach_m: Distribution::of(self.closest),
            relations: self.relations,
            conflicts: self.conflicts,
            pair_types: self.pair_types,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_matches_numpy() {
        // By hand, rank = q/100 (n - 1): q 10 -> rank 0.4 -> 1 + 0.4 (2 - 1) = 1.4;
        // q 50 -> rank 2 -> 3; q 90 -> rank 3.6 -> 4 + 0.6 (10 - 4) = 7.6.
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        for (q, want) in [(10.0, 1.4), (50.0, 3.0), (90.0, 7.6)] {
            assert!((percentile(&v, q) - want).abs() < 1e-12, "{q}");
        }
    }
}
