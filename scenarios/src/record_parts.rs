//! A `Scenario` record's parts as read off the wire, the meeting point of the two decoders
//! (`crate::decode` by hand, the prost path in `crate::womd`) and the one conversion into the
//! model (`crate::womd::scenario_from_parts`).

use crate::model::{DynamicMapState, MapFeature, ObjectState};
use crate::proto;
use crate::validate::{Checked, ScenarioProblem};

/// A `Scenario` record as read off the wire, before its indices and track and prediction
/// enums are checked: what both decoders ([`crate::womd::scenario_from_proto`] from prost's
/// messages, [`crate::decode`] by hand) hand to [`crate::womd::scenario_from_parts`], so that
/// the model and its errors come from one place.
#[derive(Debug, Default)]
pub(crate) struct ScenarioParts {
    pub scenario_id: Option<String>,
    pub timestamps_seconds: Vec<f64>,
    pub current_time_index: Option<i32>,
    pub tracks: Vec<TrackParts>,
    pub dynamic_map_states: Vec<DynamicMapState>,
    pub map_features: Vec<MapFeature>,
    /// The first problem of the dynamic map states, else of the map features (an enum code
    /// the schema lacks, a feature without data), which [`crate::womd::scenario_from_parts`] reports after
    /// those of the indices.
    pub map_problem: Option<ScenarioProblem>,
    pub sdc_track_index: Option<i32>,
    pub objects_of_interest: Vec<i32>,
    pub tracks_to_predict: Vec<proto::RequiredPrediction>,
    pub compressed_frame_laser_data: Vec<Vec<u8>>,
    pub frame_camera_tokens: Vec<Vec<u8>>,
    /// The validation checks made while reading (none from prost's messages).
    pub checked: Checked,
}

/// A track as read off the wire: its id, its object type's code and its states.
#[derive(Debug, Default)]
pub(crate) struct TrackParts {
    pub id: Option<i32>,
    pub object_type: Option<i32>,
    pub states: Vec<ObjectState>,
}
