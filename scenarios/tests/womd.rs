//! Integration tests of the `scenarios` crate on the real WOMD fixtures in `../shared/womd/`:
//! the facts its README lists, lossless round trips, and bad input.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use scenarios::tfrecord::{FramingProblem, RecordWriter};
use scenarios::{
    Difficulty, Error, MapFeatureKind, ObjectType, RecordProblem, Scenario, ScenarioProblem,
    ScenarioReader, decode_scenario, encode_scenario,
};

/// The fixture `name` in the fixtures folder `dir` ([`fixtures::womd`]: `../shared/womd`
/// beside the repository, or `$TIPSIM_WOMD_DIR`; tests without it are skipped, or fail in CI).
fn fixture(dir: &Path, name: &str) -> PathBuf {
    let tf = dir.join("scenario").join(name);
    if tf.exists() {
        tf
    } else {
        dir.join("gpudrive-json").join(name)
    }
}

fn read_one(path: &Path) -> Scenario {
    let mut items: Vec<_> = ScenarioReader::open(path).unwrap().collect();
    assert_eq!(items.len(), 1, "{}", path.display());
    items.pop().unwrap().unwrap().value
}

fn count_type(s: &Scenario, t: ObjectType) -> usize {
    s.tracks.iter().filter(|tr| tr.object_type == t).count()
}

const TFRECORDS: [&str; 2] = [
    "motion_data_one_scenario.tfrecord",
    "womd_scenario_input.tfrecord",
];
const JSONS: [&str; 5] = [
    "tests_pytest_data_test.json",
    "tfrecord-00000-of-01000_4.json",
    "tfrecord-00000-of-01000_325.json",
    "tfrecord-00000-of-01000_402.json",
    "tfrecord-00002-of-01000_407.json",
];

#[test]
fn motion_data_one_scenario_matches_waymo_tests() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    // Facts from ../shared/womd/README.md (what Waymo's own tests assert).
    let s = read_one(&fixture(&womd, "motion_data_one_scenario.tfrecord"));
    assert_eq!(s.id, "637f20cafde22ff8");
    assert_eq!(s.timestamps_s.len(), 91);
    assert_eq!(s.current_time_index, 10);
    assert_eq!(s.tracks.len(), 83);
    assert_eq!(
        [s.tracks[0].id, s.tracks[6].id, s.tracks[64].id],
        [1580, 1603, 1707]
    );
    assert!(s.tracks[0].states[10].valid);
    assert!(!s.tracks[64].states[10].valid);
    assert_eq!(s.valid_at_current(), 50);
    let ttp: Vec<(usize, Difficulty)> = s
        .tracks_to_predict
        .iter()
        .map(|r| (r.track_index, r.difficulty))
        .collect();
    assert_eq!(
        ttp,
        [
            (72, Difficulty::Level1),
            (43, Difficulty::Level1),
            (42, Difficulty::Level2)
        ]
    );
    assert_eq!(count_type(&s, ObjectType::Vehicle), 70);
    assert_eq!(count_type(&s, ObjectType::Pedestrian), 10);
    assert_eq!(count_type(&s, ObjectType::Cyclist), 3);
    let lanes: Vec<_> = s.map.lanes().collect();
    assert_eq!(lanes.len(), 199);
    assert_eq!(
        lanes.iter().map(|(_, l)| l.polyline_m.len()).sum::<usize>(),
        10_135
    );
    assert_eq!(s.map.features.len(), 301);
    assert_eq!(
        (s.sdc_track_index, s.tracks[s.sdc_track_index].id),
        (82, 2406)
    );
    assert!(s.objects_of_interest.is_empty());
    // Real timestamps are not exact multiples of 0.1 s; the last is 9.00004 or 9.022.
    assert!((s.timestamps_s[90] - 9.0).abs() < 0.03);
}

#[test]
fn womd_scenario_input_matches_readme() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let s = read_one(&fixture(&womd, "womd_scenario_input.tfrecord"));
    assert_eq!(s.id, "ee519cf571686d19");
    assert_eq!(s.tracks.len(), 257);
    assert_eq!(
        (s.sdc_track_index, s.tracks[s.sdc_track_index].id),
        (256, 2893)
    );
    assert_eq!(s.objects_of_interest, [625, 2694]);
    assert_eq!(s.map.features.len(), 215);
    // Lane connectivity survives decoding: some lane names entry and exit lanes.
    assert!(
        s.map
            .lanes()
            .any(|(_, l)| !l.entry_lanes.is_empty() && !l.exit_lanes.is_empty())
    );
}

#[test]
fn gpudrive_json_files_match_readme() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    // (file, scenario_id, objects, roads, sdc_track_index, objects_of_interest), from the README.
    type Row = (
        &'static str,
        &'static str,
        usize,
        usize,
        usize,
        &'static [i32],
    );
    let table: [Row; 5] = [
        (
            "tests_pytest_data_test.json",
            "1c365f15b70ebdbf",
            25,
            118,
            24,
            &[1847, 1415],
        ),
        (
            "tfrecord-00000-of-01000_4.json",
            "db4edc9bd0c9d18c",
            81,
            102,
            80,
            &[18, 284],
        ),
        (
            "tfrecord-00000-of-01000_325.json",
            "ef3a8f65142f41ac",
            62,
            157,
            61,
            &[],
        ),
        (
            "tfrecord-00000-of-01000_402.json",
            "68d5053e5693f4ca",
            91,
            225,
            90,
            &[],
        ),
        (
            "tfrecord-00002-of-01000_407.json",
            "bada21415c031740",
            15,
            177,
            14,
            &[],
        ),
    ];
    for (file, id, objects, roads, sdc, ooi) in table {
        let s = read_one(&fixture(&womd, file));
        assert_eq!(s.id, id, "{file}");
        assert_eq!(s.tracks.len(), objects, "{file}");
        assert_eq!(s.map.features.len(), roads, "{file}");
        assert_eq!(s.sdc_track_index, sdc, "{file}");
        assert_eq!(s.objects_of_interest, ooi, "{file}");
        assert_eq!(
            (s.timestamps_s.len(), s.current_time_index),
            (91, 10),
            "{file}"
        );
        // -10000 marks a missing state: it must be invalid and never a position.
        for t in &s.tracks {
            for st in &t.states {
                if st.valid {
                    assert!(
                        st.center_m[0] > -9_999.0 && st.center_m[1] > -9_999.0,
                        "{file}"
                    );
                } else {
                    assert_eq!(st.center_m, [0.0; 3], "{file}");
                }
            }
        }
    }
}

#[test]
fn gpudrive_invalid_positions_become_invalid_states() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    // tests_pytest_data_test.json has 16 objects valid at step 10 (counted with Python's json
    // module over `valid[10]`); every one of its -10000 positions sits where valid is false.
    let s = read_one(&fixture(&womd, "tests_pytest_data_test.json"));
    assert_eq!(s.valid_at_current(), 16);
    // The pedestrian and vehicle types come through.
    assert_eq!(
        (
            count_type(&s, ObjectType::Vehicle),
            count_type(&s, ObjectType::Pedestrian)
        ),
        (23, 2)
    );
    let kinds: Vec<&str> = s.map.features.iter().map(|f| f.kind.name()).collect();
    assert_eq!(kinds.iter().filter(|k| **k == "lane").count(), 39);
    assert!(
        s.map
            .features
            .iter()
            .any(|f| matches!(f.kind, MapFeatureKind::SpeedBump { .. }))
    );
}

#[test]
fn real_fixtures_round_trip_losslessly() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    for name in TFRECORDS.iter().chain(JSONS.iter()) {
        let original = read_one(&fixture(&womd, name));
        let bytes = encode_scenario(&original);
        let again = decode_scenario(&bytes).unwrap();
        assert_eq!(again, original, "{name}");
        // Encoding is a function of the model: the second encoding is byte-identical.
        assert_eq!(encode_scenario(&again), bytes, "{name}");
    }
}

#[test]
fn written_tfrecord_reads_back_through_the_same_reader() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("all.tfrecord");
    let originals: Vec<Scenario> = TFRECORDS
        .iter()
        .chain(JSONS.iter())
        .map(|n| read_one(&fixture(&womd, n)))
        .collect();
    assert_eq!(scenarios::write_tfrecord(&path, &originals).unwrap(), 7);
    let back: Vec<Scenario> = ScenarioReader::open(&path)
        .unwrap()
        .map(|r| r.unwrap().value)
        .collect();
    assert_eq!(back, originals);
    // No temporary file is left beside the output.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

// ---------------------------------------------------------------------------------------------
// Bad input: each case gets an error that names the file, the record and the byte offset.

fn framed(payloads: &[Vec<u8>]) -> Vec<u8> {
    let mut w = RecordWriter::new(Vec::new());
    for p in payloads {
        w.write_record(p).unwrap();
    }
    w.into_inner().unwrap()
}

fn small_scenario(womd: &Path, id: &str) -> Vec<u8> {
    let mut s = read_one(&fixture(womd, "tfrecord-00002-of-01000_407.json"));
    s.id = id.into();
    encode_scenario(&s)
}

/// Writes `bytes` to a file named `name` and reads every item.
fn read_bytes(
    dir: &Path,
    name: &str,
    bytes: &[u8],
) -> (
    PathBuf,
    Vec<scenarios::Result<scenarios::Located<Scenario>>>,
) {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    let items = match ScenarioReader::open(&path) {
        Ok(reader) => reader.collect(),
        Err(e) => vec![Err(e)],
    };
    (path, items)
}

fn record_error(
    item: &scenarios::Result<scenarios::Located<Scenario>>,
) -> (u64, u64, &RecordProblem, String) {
    match item {
        Err(
            e @ Error::Record {
                index,
                offset,
                problem,
                ..
            },
        ) => (*index, *offset, problem, e.to_string()),
        other => panic!("expected a record error, got {other:?}"),
    }
}

#[test]
fn empty_file_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let (path, items) = read_bytes(dir.path(), "empty.tfrecord", b"");
    let message = items[0].as_ref().unwrap_err().to_string();
    assert!(
        message.contains("empty") && message.ends_with(&path.display().to_string()),
        "{message}"
    );
}

#[test]
fn truncated_record_names_record_and_offset() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let bytes = framed(&[small_scenario(&womd, "a"), small_scenario(&womd, "b")]);
    let second = (bytes.len() / 2) as u64;
    let (path, items) = read_bytes(dir.path(), "cut.tfrecord", &bytes[..bytes.len() - 100]);
    assert_eq!(items.len(), 2);
    assert_eq!(items[0].as_ref().unwrap().value.id, "a");
    let (index, offset, problem, message) = record_error(&items[1]);
    assert_eq!((index, offset), (1, second));
    assert!(matches!(
        problem,
        RecordProblem::Framing(FramingProblem::Truncated { part: "data", .. })
    ));
    assert!(
        message.contains(&format!("record 1 at byte {second}")),
        "{message}"
    );
    assert!(message.ends_with(&path.display().to_string()), "{message}");
}

#[test]
fn flipped_length_byte_is_a_length_crc_error_and_reading_resyncs() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = framed(&[
        small_scenario(&womd, "a"),
        small_scenario(&womd, "b"),
        small_scenario(&womd, "c"),
    ]);
    let record_len = bytes.len() / 3;
    bytes[record_len + 2] ^= 0x10;
    let (_, items) = read_bytes(dir.path(), "len.tfrecord", &bytes);
    let (index, offset, problem, message) = record_error(&items[1]);
    assert_eq!((index, offset), (1, record_len as u64));
    assert!(
        matches!(
            problem,
            RecordProblem::Framing(FramingProblem::LengthCrc { .. })
        ),
        "{message}"
    );
    // Skipping on finds record "c" at its true offset.
    let last = items.last().unwrap().as_ref().unwrap();
    assert_eq!(
        (last.value.id.as_str(), last.offset),
        ("c", 2 * record_len as u64)
    );
    assert_eq!(items.len(), 3);
}

#[test]
fn flipped_data_byte_is_a_data_crc_error() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = framed(&[small_scenario(&womd, "a"), small_scenario(&womd, "b")]);
    let record_len = bytes.len() / 2;
    bytes[record_len + 500] ^= 0x01;
    let (_, items) = read_bytes(dir.path(), "data.tfrecord", &bytes);
    let (index, offset, problem, message) = record_error(&items[1]);
    assert_eq!((index, offset), (1, record_len as u64));
    assert!(
        matches!(
            problem,
            RecordProblem::Framing(FramingProblem::DataCrc { .. })
        ),
        "{message}"
    );
    assert!(message.contains("data CRC mismatch"), "{message}");
}

#[test]
fn bytes_that_are_not_a_scenario_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    // A well-framed record holding text, and one holding a valid proto of the wrong message.
    let not_proto = b"this is certainly not a protobuf message".to_vec();
    let bytes = framed(&[not_proto]);
    let (_, items) = read_bytes(dir.path(), "text.tfrecord", &bytes);
    let (index, offset, problem, message) = record_error(&items[0]);
    assert_eq!((index, offset), (0, 0));
    assert!(matches!(problem, RecordProblem::Decode(_)), "{message}");
    // A MapPoint (x = 1.0) decodes as a Scenario with unknown fields and nothing else: invalid.
    let point = scenarios::proto::MapPoint {
        x: Some(1.0),
        y: None,
        z: None,
    };
    let bytes = framed(&[prost::Message::encode_to_vec(&point)]);
    let (_, items) = read_bytes(dir.path(), "point.tfrecord", &bytes);
    let (_, _, problem, message) = record_error(&items[0]);
    assert!(matches!(problem, RecordProblem::Decode(_)), "{message}");
    assert!(message.contains("invalid scenario"), "{message}");
}

#[test]
fn track_with_wrong_state_count_is_rejected() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut s = read_one(&fixture(&womd, "tfrecord-00002-of-01000_407.json"));
    s.tracks[3].states.pop();
    let bytes = framed(&[encode_scenario(&s)]);
    let (_, items) = read_bytes(dir.path(), "states.tfrecord", &bytes);
    let (_, _, problem, message) = record_error(&items[0]);
    let want = ScenarioProblem::StateCount {
        track: 3,
        id: s.tracks[3].id,
        states: 90,
        timestamps: 91,
    };
    assert_eq!(problem, &RecordProblem::Decode(want.into()));
    assert!(
        message.contains("track 3") && message.contains("90 states"),
        "{message}"
    );
}

#[test]
fn json_with_missing_key_names_the_place() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fixture(&womd, "tfrecord-00002-of-01000_407.json")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["objects"][2].as_object_mut().unwrap().remove("valid");
    let (path, items) = read_bytes(
        dir.path(),
        "missing.json",
        &serde_json::to_vec_pretty(&json).unwrap(),
    );
    let message = items[0].as_ref().unwrap_err().to_string();
    assert!(
        message.contains("objects[2]") && message.contains("missing field `valid`"),
        "{message}"
    );
    assert!(
        message.contains("line ") && message.contains("byte "),
        "{message}"
    );
    assert!(message.ends_with(&path.display().to_string()), "{message}");
}

#[test]
fn json_with_mismatched_array_lengths_is_rejected() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fixture(&womd, "tfrecord-00002-of-01000_407.json")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["objects"][1]["heading"].as_array_mut().unwrap().pop();
    let (_, items) = read_bytes(
        dir.path(),
        "short.json",
        &serde_json::to_vec(&json).unwrap(),
    );
    let message = items[0].as_ref().unwrap_err().to_string();
    assert!(
        message.contains("objects[1].heading: 90 entries, but position has 91"),
        "{message}"
    );
}

#[test]
fn not_json_nor_tfrecord_is_an_unknown_format() {
    let dir = tempfile::tempdir().unwrap();
    let (_, items) = read_bytes(dir.path(), "notes.txt", b"hello world, not a scenario");
    assert!(matches!(items[0], Err(Error::UnknownFormat { .. })));
}

#[test]
fn format_is_told_by_content_not_name() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let json = std::fs::read(fixture(&womd, "tfrecord-00002-of-01000_407.json")).unwrap();
    let (_, items) = read_bytes(dir.path(), "scenario.data", &json);
    assert_eq!(items[0].as_ref().unwrap().value.id, "bada21415c031740");
    let tf = std::fs::read(fixture(&womd, "motion_data_one_scenario.tfrecord")).unwrap();
    let (_, items) = read_bytes(dir.path(), "shard-00000-of-00001", &tf);
    assert_eq!(items[0].as_ref().unwrap().value.id, "637f20cafde22ff8");
}

/// A seeded xorshift64 stream (Marsaglia 2003: shifts 13, 7, 17).
fn xorshift(mut state: u64) -> impl FnMut() -> u64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    }
}

#[test]
fn random_corruptions_never_panic_nor_pass_unnoticed() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    // A seeded xorshift flips bytes and cuts the real fixture; every outcome must be an error
    // or a scenario that still validates (a flip in a float can leave a valid scenario).
    let original = std::fs::read(fixture(&womd, "womd_scenario_input.tfrecord")).unwrap();
    let mut next = xorshift(0x9e37_79b9_7f4a_7c15);
    for _ in 0..200 {
        let mut bytes = original.clone();
        for _ in 0..(next() % 4 + 1) {
            let at = (next() % bytes.len() as u64) as usize;
            bytes[at] ^= 1 << (next() % 8);
        }
        if next().is_multiple_of(4) {
            bytes.truncate((next() % bytes.len() as u64) as usize);
        }
        for item in scenarios::tfrecord::RecordReader::new(&bytes[..]).take(4) {
            if let Ok(record) = item
                && let Ok(s) = decode_scenario(&record.data)
            {
                assert!(s.validate().is_ok());
            }
        }
        // Payload-level damage that the CRC would catch: decode the damaged payload directly.
        let payload_end = bytes.len().min(original.len() - 4).max(12);
        if let Ok(s) = decode_scenario(&bytes[12.min(payload_end)..payload_end]) {
            assert!(s.validate().is_ok());
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Property: any valid scenario survives encode -> decode unchanged.

mod strategies {
    use super::*;
    use proptest::collection::vec;
    use scenarios::*;

    fn point() -> impl Strategy<Value = Point3> {
        prop::array::uniform3(-1.0e5f64..1.0e5)
    }

    fn points() -> impl Strategy<Value = Vec<Point3>> {
        vec(point(), 0..6)
    }

    fn state() -> impl Strategy<Value = ObjectState> {
        (
            point(),
            prop::array::uniform3(0.0f32..20.0),
            -11.0f32..11.0,
            prop::array::uniform2(-40.0f32..40.0),
            any::<bool>(),
        )
            .prop_map(
                |(center_m, size, heading_rad, velocity_mps, valid)| ObjectState {
                    center_m,
                    length_m: size[0],
                    width_m: size[1],
                    height_m: size[2],
                    heading_rad,
                    velocity_mps,
                    valid,
                },
            )
    }

    fn pick<T: Copy + std::fmt::Debug + 'static>(all: &'static [T]) -> impl Strategy<Value = T> {
        prop::sample::select(all)
    }

    fn boundary() -> impl Strategy<Value = BoundarySegment> {
        (
            any::<i32>(),
            any::<i32>(),
            any::<i64>(),
            pick(RoadLineType::ALL),
        )
            .prop_map(|(a, b, id, t)| BoundarySegment {
                lane_start_index: a,
                lane_end_index: b,
                boundary_feature_id: id,
                boundary_type: t,
            })
    }

    fn neighbor() -> impl Strategy<Value = LaneNeighbor> {
        (
            any::<i64>(),
            prop::array::uniform4(any::<i32>()),
            vec(boundary(), 0..3),
        )
            .prop_map(|(id, ix, boundaries)| LaneNeighbor {
                feature_id: id,
                self_start_index: ix[0],
                self_end_index: ix[1],
                neighbor_start_index: ix[2],
                neighbor_end_index: ix[3],
                boundaries,
            })
    }

    fn lane() -> impl Strategy<Value = LaneCenter> {
        (
            (0.0f64..80.0, pick(LaneType::ALL), any::<bool>(), points()),
            (vec(any::<i64>(), 0..4), vec(any::<i64>(), 0..4)),
            (
                vec(boundary(), 0..3),
                vec(boundary(), 0..3),
                vec(neighbor(), 0..2),
                vec(neighbor(), 0..2),
            ),
        )
            .prop_map(
                |(
                    (speed, lane_type, interpolating, polyline_m),
                    (entry, exit),
                    (lb, rb, ln, rn),
                )| LaneCenter {
                    speed_limit_mph: speed,
                    lane_type,
                    interpolating,
                    polyline_m,
                    entry_lanes: entry,
                    exit_lanes: exit,
                    left_boundaries: lb,
                    right_boundaries: rb,
                    left_neighbors: ln,
                    right_neighbors: rn,
                },
            )
    }

    fn feature() -> impl Strategy<Value = MapFeature> {
        let kind = prop_oneof![
            lane().prop_map(MapFeatureKind::Lane),
            (pick(RoadLineType::ALL), points()).prop_map(|(line_type, polyline_m)| {
                MapFeatureKind::RoadLine {
                    line_type,
                    polyline_m,
                }
            }),
            (pick(RoadEdgeType::ALL), points()).prop_map(|(edge_type, polyline_m)| {
                MapFeatureKind::RoadEdge {
                    edge_type,
                    polyline_m,
                }
            }),
            (vec(any::<i64>(), 0..3), point())
                .prop_map(|(lanes, position_m)| MapFeatureKind::StopSign { lanes, position_m }),
            points().prop_map(|polygon_m| MapFeatureKind::Crosswalk { polygon_m }),
            points().prop_map(|polygon_m| MapFeatureKind::SpeedBump { polygon_m }),
            points().prop_map(|polygon_m| MapFeatureKind::Driveway { polygon_m }),
        ];
        (any::<i64>(), kind).prop_map(|(id, kind)| MapFeature { id, kind })
    }

    fn signal() -> impl Strategy<Value = TrafficSignalLaneState> {
        (
            any::<i64>(),
            pick(SignalState::ALL),
            prop::option::of(point()),
        )
            .prop_map(|(lane, state, stop_point_m)| TrafficSignalLaneState {
                lane,
                state,
                stop_point_m,
            })
    }

    pub fn scenario() -> impl Strategy<Value = Scenario> {
        (1usize..14, 1usize..6).prop_flat_map(|(steps, n_tracks)| {
            let tracks = vec((pick(ObjectType::ALL), vec(state(), steps)), n_tracks);
            let dynamic = prop_oneof![Just(Vec::new()), vec(vec(signal(), 0..3), steps)];
            (
                ("[0-9a-f]{16}", 0..steps, 0..n_tracks, 0.05f64..0.2),
                tracks,
                vec(feature(), 0..8),
                dynamic,
                (
                    vec(0..n_tracks, 0..3),
                    vec((0..n_tracks, pick(Difficulty::ALL)), 0..3),
                ),
                (
                    vec(vec(any::<u8>(), 0..8), 0..2),
                    vec(vec(any::<u8>(), 0..8), 0..2),
                ),
            )
                .prop_map(
                    move |(
                        (id, current, sdc, dt),
                        tracks,
                        features,
                        dynamic,
                        (ooi, ttp),
                        (lidar, camera),
                    )| {
                        let tracks: Vec<Track> = tracks
                            .into_iter()
                            .enumerate()
                            .map(|(i, (object_type, states))| Track {
                                id: 100 + 3 * i as i32,
                                object_type,
                                states,
                            })
                            .collect();
                        Scenario {
                            id,
                            timestamps_s: (0..steps).map(|i| i as f64 * dt).collect(),
                            current_time_index: current,
                            objects_of_interest: ooi.iter().map(|&i| tracks[i].id).collect(),
                            tracks,
                            dynamic_map_states: dynamic
                                .into_iter()
                                .map(|lane_states| DynamicMapState { lane_states })
                                .collect(),
                            map: RoadMap { features },
                            sdc_track_index: sdc,
                            tracks_to_predict: ttp
                                .into_iter()
                                .map(|(track_index, difficulty)| RequiredPrediction {
                                    track_index,
                                    difficulty,
                                })
                                .collect(),
                            sensors: SensorPayloads {
                                compressed_frame_laser_data: lidar,
                                frame_camera_tokens: camera,
                            },
                        }
                    },
                )
        })
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn random_scenarios_round_trip(s in strategies::scenario()) {
        prop_assert_eq!(s.validate(), Ok(()));
        let decoded = decode_scenario(&encode_scenario(&s)).unwrap();
        prop_assert_eq!(decoded, s);
    }

    #[test]
    fn random_scenarios_round_trip_through_tfrecord_framing(batch in proptest::collection::vec(strategies::scenario(), 1..4)) {
        let bytes = framed(&batch.iter().map(encode_scenario).collect::<Vec<_>>());
        let back: Vec<Scenario> = scenarios::tfrecord::RecordReader::new(&bytes[..])
            .map(|r| decode_scenario(&r.unwrap().data).unwrap())
            .collect();
        prop_assert_eq!(back, batch);
    }
}

// ---------------------------------------------------------------------------------------------
// Mining: the pairs the seven real fixtures contain, pinned (see the mining issue's note).

#[test]
fn mining_the_real_fixtures_finds_their_pairs() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    use scenarios::interaction::{ConflictKind, Relation};
    use scenarios::mining::{PairSource, mine_pairs, pair_scenario};
    type Pin = (
        &'static str,
        &'static [(PairSource, [i32; 2], Relation, ConflictKind)],
    );
    const OOI: PairSource = PairSource::ObjectsOfInterest;
    const MINED: PairSource = PairSource::Mined;
    let table: [Pin; 7] = [
        (
            "tests_pytest_data_test.json",
            &[(
                OOI,
                [1847, 1415],
                Relation::SecondPassesFirst,
                ConflictKind::Merging,
            )],
        ),
        (
            "tfrecord-00000-of-01000_4.json",
            &[(OOI, [18, 284], Relation::Following, ConflictKind::Following)],
        ),
        ("tfrecord-00000-of-01000_325.json", &[]),
        ("tfrecord-00000-of-01000_402.json", &[]),
        ("tfrecord-00002-of-01000_407.json", &[]),
        ("motion_data_one_scenario.tfrecord", &[]),
        (
            "womd_scenario_input.tfrecord",
            &[
                (
                    OOI,
                    [625, 2694],
                    Relation::SecondPassesFirst,
                    ConflictKind::Crossing,
                ),
                (
                    MINED,
                    [2694, 2893],
                    Relation::SecondPassesFirst,
                    ConflictKind::Crossing,
                ),
            ],
        ),
    ];
    for (file, want) in table {
        let s = read_one(&fixture(&womd, file));
        let pairs = mine_pairs(&s);
        let got: Vec<_> = pairs
            .iter()
            .map(|p| {
                (
                    p.source,
                    p.tracks.map(|i| s.tracks[i].id),
                    p.analysis.relation,
                    p.analysis.conflict.unwrap().kind,
                )
            })
            .collect();
        assert_eq!(got.len(), want.len(), "{file}: {got:?}");
        for (g, w) in got.iter().zip(want) {
            assert_eq!((g.0, g.2, g.3), (w.0, w.2, w.3), "{file}: {got:?}");
            assert_eq!(g.1, w.1, "{file}");
        }
        for pair in &pairs {
            let out = pair_scenario(&s, pair);
            assert_eq!(out.validate(), Ok(()));
            assert!(
                out.id
                    .starts_with(&format!("{}/{}/", s.id, pair.source.tag())),
                "{}",
                out.id
            );
            // Mined pairs are fully valid, move, include a vehicle and come within 10 m.
            if pair.source == MINED {
                let tracks = pair.tracks.map(|i| &s.tracks[i]);
                assert!(tracks.iter().all(|t| t.states.iter().all(|st| st.valid)));
                assert!(tracks.iter().any(|t| t.object_type == ObjectType::Vehicle));
                assert!(
                    pair.analysis.closest_approach_m <= scenarios::mining::MAX_CLOSEST_APPROACH_M
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Cases: every reason a scenario gives no case, on a real pair.

#[test]
fn cases_are_built_or_skipped_with_a_reason() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    use rand::SeedableRng;
    use scenarios::case::{ObjectRelation, SkipReason, build_case};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    // tests_pytest_data_test.json: objects of interest 1847 (track 24) and 1415 (track 7), both
    // vehicles; the second passes the merge point first (pinned by the mining test).
    let s = read_one(&fixture(&womd, "tests_pytest_data_test.json"));
    let case = build_case(&s, &mut rng).unwrap();
    assert_eq!(case.ego.object_type, ObjectType::Vehicle);
    let relation = if case.ego.track_id == 1847 {
        ObjectRelation::ObjectLeads
    } else {
        ObjectRelation::ObjectYields
    };
    assert_eq!(case.relation, relation);
    // The frame's origin is the centre of the pair's current positions.
    let (e, o) = (case.ego.xy_m[10], case.object.xy_m[10]);
    assert!((e[0] + o[0]).abs() < 1e-3 && (e[1] + o[1]).abs() < 1e-3);
    // Both vehicles: the seeded coin picks either as the ego.
    let egos: std::collections::BTreeSet<i32> = (0..32)
        .map(|seed| {
            build_case(&s, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed))
                .unwrap()
                .ego
                .track_id
        })
        .collect();
    assert_eq!(egos.into_iter().collect::<Vec<_>>(), [1415, 1847]);
    // Every other track valid at the current step is carried, nearest to the ego first.
    let valid_now = s.tracks.iter().filter(|t| t.states[10].valid).count();
    assert_eq!(case.others.len(), valid_now - 2);
    let distance = |a: &scenarios::case::CaseAgent| {
        let (p, e) = (a.xy_m[10], case.ego.xy_m[10]);
        (p[0] - e[0]).hypot(p[1] - e[1])
    };
    assert!(
        case.others
            .windows(2)
            .all(|w| distance(&w[0]) <= distance(&w[1]))
    );
    assert!(
        case.others
            .iter()
            .all(|a| ![1415, 1847].contains(&a.track_id))
    );
    // A joint task of 4 agents keeps the 2 nearest others valid from now to the end.
    let throughout: Vec<i32> = case
        .others
        .iter()
        .filter(|a| a.valid[10..].iter().all(|&v| v))
        .map(|a| a.track_id)
        .collect();
    let four = case.clone().with_others(2).unwrap();
    assert_eq!(
        four.others.iter().map(|a| a.track_id).collect::<Vec<_>>(),
        throughout[..2]
    );
    assert_eq!(four.others_futures().unwrap()[0].len(), 80);
    assert_eq!(
        case.clone().with_others(throughout.len() + 1),
        Err(SkipReason::TooFewAgents)
    );
    assert!(case.clone().with_others(0).unwrap().others.is_empty());

    let skip = |s: &Scenario| build_case(s, &mut rng.clone()).unwrap_err();
    let mut none = s.clone();
    none.objects_of_interest.clear();
    assert_eq!(skip(&none), SkipReason::NoInteractivePair);
    let mut walkers = s.clone();
    for i in [7, 24] {
        walkers.tracks[i].object_type = ObjectType::Pedestrian;
    }
    assert_eq!(skip(&walkers), SkipReason::NoVehicle);
    let mut short = s.clone();
    short.timestamps_s.pop();
    short.tracks.iter_mut().for_each(|t| {
        t.states.pop();
    });
    assert_eq!(skip(&short), SkipReason::WrongLayout);
    let mut unobserved = s.clone();
    unobserved.tracks[7].states[..10]
        .iter_mut()
        .for_each(|st| st.valid = false);
    assert_eq!(skip(&unobserved), SkipReason::TooFewObservedSteps);
    let mut gap = s.clone();
    gap.tracks[24].states[50].valid = false;
    assert_eq!(skip(&gap), SkipReason::IncompleteFuture);
}

// ---------------------------------------------------------------------------------------------
// The hand-written decoder against prost's.

/// Whether the two decoders give the same outcome on `record`: the same scenario, written back
/// to the same bytes (which compares floats bit for bit, NaN included), or both an error.
fn decoders_agree(record: &[u8]) -> Result<bool, String> {
    match (
        decode_scenario(record),
        scenarios::decode_scenario_with_prost(record),
    ) {
        (Ok(a), Ok(b)) => {
            if encode_scenario(&a) != encode_scenario(&b) {
                return Err(format!("different scenarios {} and {}", a.id, b.id));
            }
            Ok(true)
        }
        (Err(_), Err(_)) => Ok(false),
        (a, b) => Err(format!(
            "one decodes, the other not: hand {:?}, prost {:?}",
            a.map(|s| s.id),
            b.map(|s| s.id)
        )),
    }
}

#[test]
fn the_hand_written_decoder_gives_what_prost_gives() {
    let Some(womd) = fixtures::womd() else {
        return;
    };
    // The real records (one writes its fields in descending order, packs some repeated
    // scalars and not others, has an unknown field), and records that encode_scenario writes:
    // the real JSON scenarios and generated pairs on procedural and real maps with background
    // traffic, which between them hold every kind of map feature.
    let mut records: Vec<Vec<u8>> = Vec::new();
    for name in TFRECORDS {
        let bytes = std::fs::read(fixture(&womd, name)).unwrap();
        for record in scenarios::tfrecord::RecordReader::new(&bytes[..]) {
            records.push(record.unwrap().data);
        }
    }
    let real: Vec<Scenario> = TFRECORDS
        .iter()
        .map(|n| read_one(&fixture(&womd, n)))
        .collect();
    for name in JSONS {
        records.push(encode_scenario(&read_one(&fixture(&womd, name))));
    }
    let config = scenarios::synth::GenerateConfig {
        seed: 3,
        maps: scenarios::synth::MapSource::Mixed,
        background_agents: 3,
    };
    let generator = scenarios::synth::Generator::new(config, &real).unwrap();
    for index in 0..24 {
        records.push(encode_scenario(&generator.scenario(index)));
    }
    let mut kinds = std::collections::BTreeSet::new();
    for (i, record) in records.iter().enumerate() {
        let hand = decode_scenario(record).unwrap_or_else(|e| panic!("record {i}: {e}"));
        let prost = scenarios::decode_scenario_with_prost(record).unwrap();
        assert_eq!(hand, prost, "record {i}");
        kinds.extend(hand.map.features.iter().map(|f| f.kind.name()));
    }
    assert!(kinds.len() >= 6, "feature kinds covered: {kinds:?}");

    // prost's merge rules: a record twice over (every repeated field doubled, every scalar
    // and the id the second's), a record then another, a feature of one kind then another.
    let small = encode_scenario(&generator.scenario(1));
    let other = encode_scenario(&generator.scenario(2));
    let twice = [small.clone(), small.clone()].concat();
    let pair = [small.clone(), other.clone()].concat();
    for record in [&twice, &pair] {
        decoders_agree(record).unwrap();
    }

    // Damage: flipped bits, cuts, and runs of random bytes, on a real record and a generated
    // one; a seeded xorshift picks them. Both decoders fail, or both give the same scenario.
    let mut next = xorshift(0x2545_f491_4f6c_dd1d);
    let (mut decoded, mut failed) = (0, 0);
    for round in 0..600 {
        let source = if round % 2 == 0 { &records[1] } else { &small };
        let mut bytes = source.clone();
        match next() % 3 {
            0 => {
                for _ in 0..(next() % 3 + 1) {
                    let at = (next() % bytes.len() as u64) as usize;
                    bytes[at] ^= 1 << (next() % 8);
                }
            }
            1 => bytes.truncate((next() % bytes.len() as u64) as usize),
            _ => {
                let at = (next() % bytes.len() as u64) as usize;
                for b in bytes.iter_mut().skip(at).take(8) {
                    *b = next() as u8;
                }
            }
        }
        match decoders_agree(&bytes) {
            Ok(true) => decoded += 1,
            Ok(false) => failed += 1,
            Err(e) => panic!("round {round}: {e}"),
        }
    }
    // Both outcomes occur (a flip in a float leaves a valid scenario; a cut rarely does).
    assert!(
        decoded > 0 && failed > 0,
        "{decoded} decoded, {failed} failed"
    );
}
