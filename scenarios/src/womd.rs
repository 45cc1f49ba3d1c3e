//! WOMD `Scenario` protobuf decoding and encoding, to and from the model.

use prost::Message;

use crate::model::{
    BoundarySegment, Difficulty, DynamicMapState, LaneCenter, LaneNeighbor, LaneType, MapFeature,
    MapFeatureKind, ObjectState, ObjectType, Point3, RequiredPrediction, RoadEdgeType,
    RoadLineType, RoadMap, Scenario, SensorPayloads, SignalState, Track, TrafficSignalLaneState,
};
use crate::proto;
use crate::record_parts::{ScenarioParts, TrackParts};
use crate::validate::{Checked, ScenarioProblem};

/// Why a record's bytes are not a usable scenario.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecodeProblem {
    /// The bytes are not a well-formed `Scenario` protobuf.
    #[error("not a Scenario proto: {0}")]
    Proto(#[from] prost::DecodeError),
    /// The bytes are not well-formed protobuf ([`decode_scenario`]'s own reader): what, and
    /// where.
    #[error("not a Scenario proto: {problem} at byte {offset} of the record")]
    Wire {
        /// What is wrong.
        problem: String,
        /// Bytes from the record's start.
        offset: usize,
    },
    /// The proto is well formed but the scenario it holds is not consistent.
    #[error("invalid scenario: {0}")]
    Invalid(#[from] ScenarioProblem),
}

/// Decodes one `Scenario` record and validates it: one hand-written pass over the wire into
/// the model ([`crate::decode`]).
pub fn decode_scenario(bytes: &[u8]) -> Result<Scenario, DecodeProblem> {
    let parts = crate::decode::scenario_parts(bytes).map_err(|e| DecodeProblem::Wire {
        problem: e.problem.to_string(),
        offset: e.offset,
    })?;
    let Some(parts) = parts else {
        // A problem the hand decoder leaves to prost's path, to name it alike.
        return decode_scenario_with_prost(bytes);
    };
    let checked = parts.checked;
    let scenario = scenario_from_parts(parts)?;
    scenario.validate_after(checked)?;
    Ok(scenario)
}

/// [`decode_scenario`] through prost's messages: the reference the hand-written reader is
/// tested and benched against (the same scenarios, and an error where it has one).
pub fn decode_scenario_with_prost(bytes: &[u8]) -> Result<Scenario, DecodeProblem> {
    let wire = proto::Scenario::decode(bytes)?;
    let scenario = scenario_from_proto(wire)?;
    scenario.validate()?;
    Ok(scenario)
}

/// Encodes a scenario as a `Scenario` record. Every field is written explicitly.
pub fn encode_scenario(scenario: &Scenario) -> Vec<u8> {
    scenario_to_proto(scenario).encode_to_vec()
}

fn enum_value<T>(
    field: impl FnOnce() -> String,
    code: Option<i32>,
    from_code: fn(i32) -> Option<T>,
) -> Result<T, ScenarioProblem> {
    let value = code.unwrap_or(0);
    from_code(value).ok_or_else(|| ScenarioProblem::UnknownEnumValue {
        field: field(),
        value,
    })
}

fn index(field: &'static str, value: Option<i32>, len: usize) -> Result<usize, ScenarioProblem> {
    let value = value.unwrap_or(0);
    usize::try_from(value)
        .ok()
        .filter(|&v| v < len)
        .ok_or(ScenarioProblem::IndexOutOfRange {
            field,
            value: value.into(),
            len,
        })
}

fn point(p: &proto::MapPoint) -> Point3 {
    [p.x.unwrap_or(0.0), p.y.unwrap_or(0.0), p.z.unwrap_or(0.0)]
}

fn points(ps: &[proto::MapPoint]) -> Vec<Point3> {
    ps.iter().map(point).collect()
}

fn state_from_proto(s: &proto::ObjectState) -> ObjectState {
    ObjectState {
        center_m: [
            s.center_x.unwrap_or(0.0),
            s.center_y.unwrap_or(0.0),
            s.center_z.unwrap_or(0.0),
        ],
        length_m: s.length.unwrap_or(0.0),
        width_m: s.width.unwrap_or(0.0),
        height_m: s.height.unwrap_or(0.0),
        heading_rad: s.heading.unwrap_or(0.0),
        velocity_mps: [s.velocity_x.unwrap_or(0.0), s.velocity_y.unwrap_or(0.0)],
        valid: s.valid.unwrap_or(false),
    }
}

/// A field's name in an error, built only when there is an error (a record has thousands of
/// fields that could be named, and formatting each name up front costs more than the rest).
trait FieldName: Fn() -> String + Copy {}

impl<F: Fn() -> String + Copy> FieldName for F {}

fn boundary_from_proto(
    b: &proto::BoundarySegment,
    field: impl FnOnce() -> String,
) -> Result<BoundarySegment, ScenarioProblem> {
    Ok(BoundarySegment {
        lane_start_index: b.lane_start_index.unwrap_or(0),
        lane_end_index: b.lane_end_index.unwrap_or(0),
        boundary_feature_id: b.boundary_feature_id.unwrap_or(0),
        boundary_type: enum_value(field, b.boundary_type, RoadLineType::from_code)?,
    })
}

fn boundaries_from_proto(
    bs: &[proto::BoundarySegment],
    field: impl FieldName,
) -> Result<Vec<BoundarySegment>, ScenarioProblem> {
    bs.iter()
        .enumerate()
        .map(|(i, b)| boundary_from_proto(b, || format!("{}[{i}].boundary_type", field())))
        .collect()
}

fn neighbors_from_proto(
    ns: &[proto::LaneNeighbor],
    field: impl FieldName,
) -> Result<Vec<LaneNeighbor>, ScenarioProblem> {
    ns.iter()
        .enumerate()
        .map(|(i, n)| {
            Ok(LaneNeighbor {
                feature_id: n.feature_id.unwrap_or(0),
                self_start_index: n.self_start_index.unwrap_or(0),
                self_end_index: n.self_end_index.unwrap_or(0),
                neighbor_start_index: n.neighbor_start_index.unwrap_or(0),
                neighbor_end_index: n.neighbor_end_index.unwrap_or(0),
                boundaries: boundaries_from_proto(&n.boundaries, || {
                    format!("{}[{i}].boundaries", field())
                })?,
            })
        })
        .collect()
}

fn lane_from_proto(
    l: proto::LaneCenter,
    at: impl FieldName,
) -> Result<LaneCenter, ScenarioProblem> {
    Ok(LaneCenter {
        speed_limit_mph: l.speed_limit_mph.unwrap_or(0.0),
        lane_type: enum_value(
            || format!("{}.lane.type", at()),
            l.r#type,
            LaneType::from_code,
        )?,
        interpolating: l.interpolating.unwrap_or(false),
        polyline_m: points(&l.polyline),
        left_boundaries: boundaries_from_proto(&l.left_boundaries, || {
            format!("{}.lane.left_boundaries", at())
        })?,
        right_boundaries: boundaries_from_proto(&l.right_boundaries, || {
            format!("{}.lane.right_boundaries", at())
        })?,
        left_neighbors: neighbors_from_proto(&l.left_neighbors, || {
            format!("{}.lane.left_neighbors", at())
        })?,
        right_neighbors: neighbors_from_proto(&l.right_neighbors, || {
            format!("{}.lane.right_neighbors", at())
        })?,
        entry_lanes: l.entry_lanes,
        exit_lanes: l.exit_lanes,
    })
}

fn feature_from_proto(index: usize, f: proto::MapFeature) -> Result<MapFeature, ScenarioProblem> {
    let id = f.id.unwrap_or(0);
    let at = || format!("map_features[{index}]");
    let kind = match f.feature_data {
        None => return Err(ScenarioProblem::EmptyMapFeature { feature: index, id }),
        Some(proto::FeatureData::Lane(l)) => MapFeatureKind::Lane(lane_from_proto(l, at)?),
        Some(proto::FeatureData::RoadLine(l)) => MapFeatureKind::RoadLine {
            line_type: enum_value(
                || format!("{}.road_line.type", at()),
                l.r#type,
                RoadLineType::from_code,
            )?,
            polyline_m: points(&l.polyline),
        },
        Some(proto::FeatureData::RoadEdge(e)) => MapFeatureKind::RoadEdge {
            edge_type: enum_value(
                || format!("{}.road_edge.type", at()),
                e.r#type,
                RoadEdgeType::from_code,
            )?,
            polyline_m: points(&e.polyline),
        },
        Some(proto::FeatureData::StopSign(s)) => MapFeatureKind::StopSign {
            lanes: s.lane,
            position_m: s.position.as_ref().map(point).unwrap_or_default(),
        },
        Some(proto::FeatureData::Crosswalk(p)) => MapFeatureKind::Crosswalk {
            polygon_m: points(&p.polygon),
        },
        Some(proto::FeatureData::SpeedBump(p)) => MapFeatureKind::SpeedBump {
            polygon_m: points(&p.polygon),
        },
        Some(proto::FeatureData::Driveway(p)) => MapFeatureKind::Driveway {
            polygon_m: points(&p.polygon),
        },
    };
    Ok(MapFeature { id, kind })
}

fn dynamic_from_proto(
    step: usize,
    d: &proto::DynamicMapState,
) -> Result<DynamicMapState, ScenarioProblem> {
    let lane_states = d
        .lane_states
        .iter()
        .enumerate()
        .map(|(i, s)| {
            Ok(TrafficSignalLaneState {
                lane: s.lane.unwrap_or(0),
                state: enum_value(
                    || format!("dynamic_map_states[{step}].lane_states[{i}].state"),
                    s.state,
                    SignalState::from_code,
                )?,
                stop_point_m: s.stop_point.as_ref().map(point),
            })
        })
        .collect::<Result<_, ScenarioProblem>>()?;
    Ok(DynamicMapState { lane_states })
}

/// The values of `items` up to the first problem, and that problem.
fn until_problem<T>(
    items: impl IntoIterator<Item = Result<T, ScenarioProblem>>,
) -> (Vec<T>, Option<ScenarioProblem>) {
    let mut values = Vec::new();
    for item in items {
        match item {
            Ok(value) => values.push(value),
            Err(problem) => return (values, Some(problem)),
        }
    }
    (values, None)
}

/// Converts the wire form into the model, checking enum values and indices.
pub fn scenario_from_proto(wire: proto::Scenario) -> Result<Scenario, ScenarioProblem> {
    let (dynamic_map_states, dynamic_problem) = until_problem(
        wire.dynamic_map_states
            .iter()
            .enumerate()
            .map(|(step, d)| dynamic_from_proto(step, d)),
    );
    let (map_features, feature_problem) = until_problem(
        wire.map_features
            .into_iter()
            .enumerate()
            .map(|(i, f)| feature_from_proto(i, f)),
    );
    scenario_from_parts(ScenarioParts {
        scenario_id: wire.scenario_id,
        timestamps_seconds: wire.timestamps_seconds,
        current_time_index: wire.current_time_index,
        tracks: wire
            .tracks
            .iter()
            .map(|t| TrackParts {
                id: t.id,
                object_type: t.object_type,
                states: t.states.iter().map(state_from_proto).collect(),
            })
            .collect(),
        dynamic_map_states,
        map_features,
        map_problem: dynamic_problem.or(feature_problem),
        sdc_track_index: wire.sdc_track_index,
        objects_of_interest: wire.objects_of_interest,
        tracks_to_predict: wire.tracks_to_predict,
        compressed_frame_laser_data: wire.compressed_frame_laser_data,
        frame_camera_tokens: wire.frame_camera_tokens,
        checked: Checked::default(),
    })
}

/// The model of a record's parts, checking enum values and indices (tracks first, then the
/// required predictions, the current step, the SDC, then the dynamic states' and the map's
/// problem).
pub(crate) fn scenario_from_parts(wire: ScenarioParts) -> Result<Scenario, ScenarioProblem> {
    let steps = wire.timestamps_seconds.len();
    let tracks = wire
        .tracks
        .into_iter()
        .enumerate()
        .map(|(i, t)| {
            Ok(Track {
                id: t.id.unwrap_or(0),
                object_type: enum_value(
                    || format!("tracks[{i}].object_type"),
                    t.object_type,
                    ObjectType::from_code,
                )?,
                states: t.states,
            })
        })
        .collect::<Result<Vec<_>, ScenarioProblem>>()?;
    let tracks_to_predict = wire
        .tracks_to_predict
        .iter()
        .enumerate()
        .map(|(i, r)| {
            Ok(RequiredPrediction {
                track_index: index("tracks_to_predict.track_index", r.track_index, tracks.len())?,
                difficulty: enum_value(
                    || format!("tracks_to_predict[{i}].difficulty"),
                    r.difficulty,
                    Difficulty::from_code,
                )?,
            })
        })
        .collect::<Result<_, ScenarioProblem>>()?;
    let current_time_index = index("current_time_index", wire.current_time_index, steps.max(1))?;
    let sdc_track_index = index("sdc_track_index", wire.sdc_track_index, tracks.len().max(1))?;
    if let Some(problem) = wire.map_problem {
        return Err(problem);
    }
    Ok(Scenario {
        id: wire.scenario_id.unwrap_or_default(),
        current_time_index,
        sdc_track_index,
        timestamps_s: wire.timestamps_seconds,
        dynamic_map_states: wire.dynamic_map_states,
        map: RoadMap {
            features: wire.map_features,
        },
        tracks,
        objects_of_interest: wire.objects_of_interest,
        tracks_to_predict,
        sensors: SensorPayloads {
            compressed_frame_laser_data: wire.compressed_frame_laser_data,
            frame_camera_tokens: wire.frame_camera_tokens,
        },
    })
}

fn point_to_proto(p: &Point3) -> proto::MapPoint {
    proto::MapPoint {
        x: Some(p[0]),
        y: Some(p[1]),
        z: Some(p[2]),
    }
}

fn points_to_proto(ps: &[Point3]) -> Vec<proto::MapPoint> {
    ps.iter().map(point_to_proto).collect()
}

fn boundaries_to_proto(bs: &[BoundarySegment]) -> Vec<proto::BoundarySegment> {
    bs.iter()
        .map(|b| proto::BoundarySegment {
            lane_start_index: Some(b.lane_start_index),
            lane_end_index: Some(b.lane_end_index),
            boundary_feature_id: Some(b.boundary_feature_id),
            boundary_type: Some(b.boundary_type.code()),
        })
        .collect()
}

fn neighbors_to_proto(ns: &[LaneNeighbor]) -> Vec<proto::LaneNeighbor> {
    ns.iter()
        .map(|n| proto::LaneNeighbor {
            feature_id: Some(n.feature_id),
            self_start_index: Some(n.self_start_index),
            self_end_index: Some(n.self_end_index),
            neighbor_start_index: Some(n.neighbor_start_index),
            neighbor_end_index: Some(n.neighbor_end_index),
            boundaries: boundaries_to_proto(&n.boundaries),
        })
        .collect()
}

fn feature_to_proto(f: &MapFeature) -> proto::MapFeature {
    let data = match &f.kind {
        MapFeatureKind::Lane(l) => proto::FeatureData::Lane(proto::LaneCenter {
            speed_limit_mph: Some(l.speed_limit_mph),
            r#type: Some(l.lane_type.code()),
            interpolating: Some(l.interpolating),
            polyline: points_to_proto(&l.polyline_m),
            entry_lanes: l.entry_lanes.clone(),
            exit_lanes: l.exit_lanes.clone(),
            left_boundaries: boundaries_to_proto(&l.left_boundaries),
            right_boundaries: boundaries_to_proto(&l.right_boundaries),
            left_neighbors: neighbors_to_proto(&l.left_neighbors),
            right_neighbors: neighbors_to_proto(&l.right_neighbors),
        }),
        MapFeatureKind::RoadLine {
            line_type,
            polyline_m,
        } => proto::FeatureData::RoadLine(proto::RoadLine {
            r#type: Some(line_type.code()),
            polyline: points_to_proto(polyline_m),
        }),
        MapFeatureKind::RoadEdge {
            edge_type,
            polyline_m,
        } => proto::FeatureData::RoadEdge(proto::RoadEdge {
            r#type: Some(edge_type.code()),
            polyline: points_to_proto(polyline_m),
        }),
        MapFeatureKind::StopSign { lanes, position_m } => {
            proto::FeatureData::StopSign(proto::StopSign {
                lane: lanes.clone(),
                position: Some(point_to_proto(position_m)),
            })
        }
        MapFeatureKind::Crosswalk { polygon_m } => proto::FeatureData::Crosswalk(proto::Polygon {
            polygon: points_to_proto(polygon_m),
        }),
        MapFeatureKind::SpeedBump { polygon_m } => proto::FeatureData::SpeedBump(proto::Polygon {
            polygon: points_to_proto(polygon_m),
        }),
        MapFeatureKind::Driveway { polygon_m } => proto::FeatureData::Driveway(proto::Polygon {
            polygon: points_to_proto(polygon_m),
        }),
    };
    proto::MapFeature {
        id: Some(f.id),
        feature_data: Some(data),
    }
}

/// Converts the model into the wire form.
pub fn scenario_to_proto(s: &Scenario) -> proto::Scenario {
    let tracks = s
        .tracks
        .iter()
        .map(|t| proto::Track {
            id: Some(t.id),
            object_type: Some(t.object_type.code()),
            states: t
                .states
                .iter()
                .map(|st| proto::ObjectState {
                    center_x: Some(st.center_m[0]),
                    center_y: Some(st.center_m[1]),
                    center_z: Some(st.center_m[2]),
                    length: Some(st.length_m),
                    width: Some(st.width_m),
                    height: Some(st.height_m),
                    heading: Some(st.heading_rad),
                    velocity_x: Some(st.velocity_mps[0]),
                    velocity_y: Some(st.velocity_mps[1]),
                    valid: Some(st.valid),
                })
                .collect(),
        })
        .collect();
    let dynamic_map_states = s
        .dynamic_map_states
        .iter()
        .map(|d| proto::DynamicMapState {
            lane_states: d
                .lane_states
                .iter()
                .map(|l| proto::TrafficSignalLaneState {
                    lane: Some(l.lane),
                    state: Some(l.state.code()),
                    stop_point: l.stop_point_m.as_ref().map(point_to_proto),
                })
                .collect(),
        })
        .collect();
    proto::Scenario {
        scenario_id: Some(s.id.clone()),
        timestamps_seconds: s.timestamps_s.clone(),
        current_time_index: Some(to_i32(s.current_time_index)),
        tracks,
        dynamic_map_states,
        map_features: s.map.features.iter().map(feature_to_proto).collect(),
        sdc_track_index: Some(to_i32(s.sdc_track_index)),
        objects_of_interest: s.objects_of_interest.clone(),
        tracks_to_predict: s
            .tracks_to_predict
            .iter()
            .map(|r| proto::RequiredPrediction {
                track_index: Some(to_i32(r.track_index)),
                difficulty: Some(r.difficulty.code()),
            })
            .collect(),
        compressed_frame_laser_data: s.sensors.compressed_frame_laser_data.clone(),
        frame_camera_tokens: s.sensors.frame_camera_tokens.clone(),
    }
}

/// Indices in the model came from `int32` fields or from vectors far below 2^31 entries.
fn to_i32(value: usize) -> i32 {
    i32::try_from(value).unwrap_or(i32::MAX)
}
