//! Import of GPUDrive's JSON conversion of WOMD scenarios into the model.
//!
//! GPUDrive's JSON keeps what a driving simulator needs and drops the rest, so the import fills
//! what the format lacks in a documented way:
//! - timestamps are not stored: step `i` is at `0.1 i` s (WOMD's 10 Hz), and the current step
//!   is WOMD's index 10, so the file must hold at least 11 steps;
//! - lanes carry no connectivity, boundaries, neighbours or speed limit (left empty or 0);
//! - stop signs carry no controlled lanes;
//! - a state is valid when `valid` says so and its position is not GPUDrive's -10000 marker.
//!   Invalid states become the default state (zeros, `valid == false`), never a position.
//!
//! Map element ids follow GPUDrive/Waymax's `MapElementIds`: lanes 0-3 (the WOMD lane type),
//! road lines 5-13 (5 + WOMD line type), road edges 14-16 (14 + WOMD edge type), stop sign 17,
//! crosswalk 18, speed bump 19, driveway 20.

use serde::Deserialize;

use crate::model::{
    Difficulty, LaneCenter, LaneType, MapFeature, MapFeatureKind, ObjectState, ObjectType, Point3,
    RequiredPrediction, RoadEdgeType, RoadLineType, RoadMap, Scenario, Track,
};

/// Position GPUDrive writes for a missing state, m.
pub const INVALID_POSITION_M: f64 = -10_000.0;
/// Step period assumed for GPUDrive files (WOMD's 10 Hz), s.
pub const STEP_S: f64 = 0.1;
/// Current step assumed for GPUDrive files (WOMD's), index.
pub const CURRENT_TIME_INDEX: usize = 10;

/// Why a JSON document is not a GPUDrive scenario.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JsonProblem {
    /// Not JSON, or a key or value of the wrong shape (a missing key among them).
    #[error("at {path}: {message} (line {line}, column {column}, byte {offset})")]
    Syntax {
        /// Where in the document, e.g. `objects[3]`.
        path: String,
        /// serde_json's description.
        message: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Byte offset of that line and column.
        offset: u64,
    },
    /// The document is well formed but a value makes no sense.
    #[error("at {path}: {message}")]
    Value {
        /// Where in the document, e.g. `objects[3].heading`.
        path: String,
        /// What is wrong.
        message: String,
    },
}

fn value_problem(path: impl Into<String>, message: impl Into<String>) -> JsonProblem {
    JsonProblem::Value {
        path: path.into(),
        message: message.into(),
    }
}

#[derive(Deserialize)]
struct Xyz {
    x: f64,
    y: f64,
    #[serde(default)]
    z: f64,
}

#[derive(Deserialize)]
struct Xy {
    x: f64,
    y: f64,
}

#[derive(Deserialize)]
struct JsonObject {
    position: Vec<Xyz>,
    width: f64,
    length: f64,
    height: f64,
    heading: Vec<f64>,
    velocity: Vec<Xy>,
    valid: Vec<bool>,
    #[serde(rename = "type")]
    object_type: String,
    id: i64,
}

#[derive(Deserialize)]
struct JsonRoad {
    geometry: Vec<Xyz>,
    #[serde(rename = "type")]
    road_type: String,
    map_element_id: i64,
    id: i64,
}

#[derive(Deserialize)]
struct JsonRequired {
    track_index: i64,
    #[serde(default)]
    difficulty: i64,
}

#[derive(Deserialize)]
struct JsonMetadata {
    sdc_track_index: i64,
    #[serde(default)]
    objects_of_interest: Vec<i64>,
    #[serde(default)]
    tracks_to_predict: Vec<JsonRequired>,
}

#[derive(Deserialize)]
struct JsonScenario {
    scenario_id: String,
    objects: Vec<JsonObject>,
    roads: Vec<JsonRoad>,
    #[serde(default)]
    tl_states: serde_json::Map<String, serde_json::Value>,
    metadata: JsonMetadata,
}

/// The `scenario_id` of a GPUDrive JSON document, read without building the rest (serde passes
/// over the other keys); `None` when the document is not JSON with a string id, which
/// [`parse_scenario`] then explains.
pub fn scenario_id(text: &[u8]) -> Option<String> {
    #[derive(Deserialize)]
    struct JustTheId {
        scenario_id: String,
    }
    serde_json::from_slice::<JustTheId>(text)
        .ok()
        .map(|j| j.scenario_id)
}

/// Byte offset of a 1-based line and column in `text`.
fn byte_offset(text: &[u8], line: usize, column: usize) -> u64 {
    let line_start = if line <= 1 {
        0
    } else {
        text.iter()
            .enumerate()
            .filter(|(_, b)| **b == b'\n')
            .nth(line - 2)
            .map_or(text.len(), |(i, _)| i + 1)
    };
    (line_start + column.saturating_sub(1)) as u64
}

fn syntax_problem(text: &[u8], path: String, error: serde_json::Error) -> JsonProblem {
    let (line, column) = (error.line(), error.column());
    let message = error.to_string();
    let message = message
        .rsplit_once(" at line ")
        .map_or(message.as_str(), |(m, _)| m)
        .to_string();
    JsonProblem::Syntax {
        path,
        message,
        line,
        column,
        offset: byte_offset(text, line, column),
    }
}

/// Parses a GPUDrive JSON document. The scenario is not validated here; the caller does that.
pub fn parse_scenario(text: &[u8]) -> Result<Scenario, JsonProblem> {
    let mut de = serde_json::Deserializer::from_slice(text);
    let json: JsonScenario = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        syntax_problem(text, path, e.into_inner())
    })?;
    de.end().map_err(|e| syntax_problem(text, ".".into(), e))?;
    convert(json)
}

fn object_type(name: &str, path: &str) -> Result<ObjectType, JsonProblem> {
    Ok(match name {
        "vehicle" => ObjectType::Vehicle,
        "pedestrian" => ObjectType::Pedestrian,
        "cyclist" => ObjectType::Cyclist,
        "other" => ObjectType::Other,
        "unset" => ObjectType::Unset,
        other => {
            return Err(value_problem(
                path,
                format!("unknown object type {other:?}"),
            ));
        }
    })
}

fn track(index: usize, o: &JsonObject) -> Result<Track, JsonProblem> {
    let at = format!("objects[{index}]");
    let steps = o.position.len();
    for (name, len) in [
        ("heading", o.heading.len()),
        ("velocity", o.velocity.len()),
        ("valid", o.valid.len()),
    ] {
        if len != steps {
            return Err(value_problem(
                format!("{at}.{name}"),
                format!("{len} entries, but position has {steps}"),
            ));
        }
    }
    let id = i32::try_from(o.id)
        .map_err(|_| value_problem(format!("{at}.id"), format!("{} is not an int32", o.id)))?;
    let states = (0..steps)
        .map(|t| {
            let p = &o.position[t];
            let marked_invalid = p.x == INVALID_POSITION_M && p.y == INVALID_POSITION_M;
            if !o.valid[t] || marked_invalid {
                return ObjectState::default();
            }
            ObjectState {
                center_m: [p.x, p.y, p.z],
                length_m: o.length as f32,
                width_m: o.width as f32,
                height_m: o.height as f32,
                heading_rad: o.heading[t] as f32,
                velocity_mps: [o.velocity[t].x as f32, o.velocity[t].y as f32],
                valid: true,
            }
        })
        .collect();
    Ok(Track {
        id,
        object_type: object_type(&o.object_type, &format!("{at}.type"))?,
        states,
    })
}

fn polyline(g: &[Xyz]) -> Vec<Point3> {
    g.iter().map(|p| [p.x, p.y, p.z]).collect()
}

fn feature(index: usize, r: &JsonRoad) -> Result<MapFeature, JsonProblem> {
    let at = format!("roads[{index}]");
    let code = r.map_element_id;
    let bad_code = || {
        value_problem(
            format!("{at}.map_element_id"),
            format!("{code} does not fit type {:?}", r.road_type),
        )
    };
    let sub = |base: i64| i32::try_from(code - base).map_err(|_| bad_code());
    let kind = match r.road_type.as_str() {
        "lane" => MapFeatureKind::Lane(LaneCenter {
            lane_type: LaneType::from_code(sub(0)?).ok_or_else(bad_code)?,
            polyline_m: polyline(&r.geometry),
            ..LaneCenter::default()
        }),
        "road_line" => MapFeatureKind::RoadLine {
            line_type: RoadLineType::from_code(sub(5)?).ok_or_else(bad_code)?,
            polyline_m: polyline(&r.geometry),
        },
        "road_edge" => MapFeatureKind::RoadEdge {
            edge_type: RoadEdgeType::from_code(sub(14)?).ok_or_else(bad_code)?,
            polyline_m: polyline(&r.geometry),
        },
        "stop_sign" => MapFeatureKind::StopSign {
            lanes: Vec::new(),
            position_m: polyline(&r.geometry).first().copied().ok_or_else(|| {
                value_problem(format!("{at}.geometry"), "stop sign without a position")
            })?,
        },
        "crosswalk" => MapFeatureKind::Crosswalk {
            polygon_m: polyline(&r.geometry),
        },
        "speed_bump" => MapFeatureKind::SpeedBump {
            polygon_m: polyline(&r.geometry),
        },
        "driveway" => MapFeatureKind::Driveway {
            polygon_m: polyline(&r.geometry),
        },
        other => {
            return Err(value_problem(
                format!("{at}.type"),
                format!("unknown road type {other:?}"),
            ));
        }
    };
    Ok(MapFeature { id: r.id, kind })
}

fn index_field(path: &str, value: i64) -> Result<usize, JsonProblem> {
    usize::try_from(value).map_err(|_| value_problem(path, format!("{value} is not an index")))
}

fn convert(json: JsonScenario) -> Result<Scenario, JsonProblem> {
    if !json.tl_states.is_empty() {
        return Err(value_problem(
            "tl_states",
            "traffic-signal states in GPUDrive JSON are not supported (the known files have none)",
        ));
    }
    let tracks = json
        .objects
        .iter()
        .enumerate()
        .map(|(i, o)| track(i, o))
        .collect::<Result<Vec<_>, _>>()?;
    let steps = tracks.first().map_or(0, |t| t.states.len());
    if steps <= CURRENT_TIME_INDEX {
        return Err(value_problem(
            "objects[0].position",
            format!(
                "{steps} steps; GPUDrive files need more than {CURRENT_TIME_INDEX} (WOMD's current step)"
            ),
        ));
    }
    let features = json
        .roads
        .iter()
        .enumerate()
        .map(|(i, r)| feature(i, r))
        .collect::<Result<Vec<_>, _>>()?;
    let meta = &json.metadata;
    let objects_of_interest = meta
        .objects_of_interest
        .iter()
        .enumerate()
        .map(|(i, &id)| {
            i32::try_from(id).map_err(|_| {
                value_problem(format!("metadata.objects_of_interest[{i}]"), "not an int32")
            })
        })
        .collect::<Result<_, _>>()?;
    let tracks_to_predict = meta
        .tracks_to_predict
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let at = format!("metadata.tracks_to_predict[{i}]");
            let difficulty = i32::try_from(r.difficulty)
                .ok()
                .and_then(Difficulty::from_code)
                .ok_or_else(|| {
                    value_problem(
                        format!("{at}.difficulty"),
                        format!("{} is not a level", r.difficulty),
                    )
                })?;
            Ok(RequiredPrediction {
                track_index: index_field(&format!("{at}.track_index"), r.track_index)?,
                difficulty,
            })
        })
        .collect::<Result<_, _>>()?;
    Ok(Scenario {
        id: json.scenario_id,
        timestamps_s: (0..steps).map(|i| i as f64 * STEP_S).collect(),
        current_time_index: CURRENT_TIME_INDEX,
        tracks,
        dynamic_map_states: Vec::new(),
        map: RoadMap { features },
        sdc_track_index: index_field("metadata.sdc_track_index", meta.sdc_track_index)?,
        objects_of_interest,
        tracks_to_predict,
        sensors: Default::default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_offset_counts_lines() {
        let text = b"ab\ncde\nf";
        assert_eq!(byte_offset(text, 1, 2), 1);
        assert_eq!(byte_offset(text, 2, 1), 3);
        assert_eq!(byte_offset(text, 3, 1), 7);
    }
}
