//! A scenario at a glance: what `sim scenarios inspect` prints.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::model::{Difficulty, ObjectType, Scenario};

/// A track named by index, id and type.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TrackRef {
    /// Index into the scenario's tracks.
    pub index: usize,
    /// Track id.
    pub id: i32,
    /// Object type.
    pub object_type: ObjectType,
}

/// A track to predict.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct PredictionRef {
    /// The track.
    #[serde(flatten)]
    pub track: TrackRef,
    /// Its difficulty.
    pub difficulty: Difficulty,
}

/// Features and points of one kind of map feature.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct FeatureCount {
    /// Number of features.
    pub features: usize,
    /// Number of points over those features.
    pub points: usize,
}

/// Counts that describe a scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioSummary {
    /// Scenario id.
    pub scenario_id: String,
    /// Number of steps (timestamps).
    pub steps: usize,
    /// Index of the current step.
    pub current_time_index: usize,
    /// Tracks in all.
    pub tracks: usize,
    /// Tracks per object type (types with none left out).
    pub tracks_by_type: BTreeMap<ObjectType, usize>,
    /// Tracks valid at the current step.
    pub valid_at_current: usize,
    /// The self-driving car.
    pub sdc: TrackRef,
    /// WOMD's interactive group (ids that name no track are left out; validation rejects them).
    pub objects_of_interest: Vec<TrackRef>,
    /// Tracks to predict.
    pub tracks_to_predict: Vec<PredictionRef>,
    /// Map features and points per kind (`lane`, `road_line`, ...).
    pub map: BTreeMap<&'static str, FeatureCount>,
    /// Map features in all.
    pub map_features: usize,
    /// Map points in all.
    pub map_points: usize,
    /// Traffic-signal lane states, summed over steps.
    pub signal_states: usize,
}

impl ScenarioSummary {
    /// Summarises a validated scenario.
    pub fn of(s: &Scenario) -> Self {
        let track_ref = |index: usize| TrackRef {
            index,
            id: s.tracks[index].id,
            object_type: s.tracks[index].object_type,
        };
        let mut tracks_by_type = BTreeMap::new();
        for t in &s.tracks {
            *tracks_by_type.entry(t.object_type).or_insert(0) += 1;
        }
        let mut map: BTreeMap<&'static str, FeatureCount> = BTreeMap::new();
        for f in &s.map.features {
            let count = map.entry(f.kind.name()).or_default();
            count.features += 1;
            count.points += f.kind.points_m().len();
        }
        Self {
            scenario_id: s.id.clone(),
            steps: s.timestamps_s.len(),
            current_time_index: s.current_time_index,
            tracks: s.tracks.len(),
            tracks_by_type,
            valid_at_current: s.valid_at_current(),
            sdc: track_ref(s.sdc_track_index),
            objects_of_interest: s
                .objects_of_interest
                .iter()
                .filter_map(|&id| s.track_index(id))
                .map(track_ref)
                .collect(),
            tracks_to_predict: s
                .tracks_to_predict
                .iter()
                .map(|r| PredictionRef {
                    track: track_ref(r.track_index),
                    difficulty: r.difficulty,
                })
                .collect(),
            map_features: s.map.features.len(),
            map_points: map.values().map(|c| c.points).sum(),
            map,
            signal_states: s
                .dynamic_map_states
                .iter()
                .map(|d| d.lane_states.len())
                .sum(),
        }
    }
}
