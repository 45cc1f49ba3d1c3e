//! `Scenario` records decoded by one hand-written pass over the wire: the hot messages (tracks
//! and their states, the map's polylines and polygons) straight into the model's vectors, with
//! no prost message per state or point, and the finiteness checks of validation made on each
//! value as it is read ([`Checked`]); the cold ones (boundaries, neighbours, signal states,
//! required predictions) into their prost structs, read by hand too, and a stop sign through
//! prost's own merge. Enums and indices are checked by [`scenario_from_parts`], the one
//! conversion the prost path uses too, so both give the same scenarios and the same problems.
//!
//! prost's reading rules are kept: fields in any order, unknown fields (groups too) skipped,
//! repeated scalars packed or not, the last value of a repeated optional scalar, two occurrences
//! of a message field merged (a feature's data of the same kind twice, a stop sign's position),
//! another kind of feature data replacing the first.

use prost::Message;

use crate::model::{ObjectState, Point3};
use crate::proto;
use crate::validate::{Checked, finite, non_finite_field};
use crate::wire::{Wire, WireProblem, WireResult, WireType};
use crate::womd::{ScenarioParts, TrackParts};

/// Reads field `number`'s value of wire type `kind` as a varint, or fails.
#[inline]
fn varint(w: &mut Wire<'_>, number: u32, kind: WireType) -> WireResult<u64> {
    if kind != WireType::Varint {
        return Err(w.wrong(number));
    }
    w.varint()
}

#[inline]
fn double(w: &mut Wire<'_>, number: u32, kind: WireType) -> WireResult<f64> {
    if kind != WireType::Fixed64 {
        return Err(w.wrong(number));
    }
    w.double()
}

#[inline]
fn float(w: &mut Wire<'_>, number: u32, kind: WireType) -> WireResult<f32> {
    if kind != WireType::Fixed32 {
        return Err(w.wrong(number));
    }
    w.float()
}

#[inline]
fn sub<'a>(w: &mut Wire<'a>, number: u32, kind: WireType) -> WireResult<Wire<'a>> {
    if kind != WireType::Len {
        return Err(w.wrong(number));
    }
    w.sub()
}

/// A repeated varint field, packed or not, appended to `out` through `map`.
fn repeated_varint<T>(
    w: &mut Wire<'_>,
    number: u32,
    kind: WireType,
    out: &mut Vec<T>,
    map: fn(u64) -> T,
) -> WireResult<()> {
    match kind {
        WireType::Varint => out.push(map(w.varint()?)),
        WireType::Len => {
            let mut packed = w.sub()?;
            // Each varint ends in the one byte of it below 0x80.
            out.reserve(packed.rest().iter().filter(|&&b| b < 0x80).count());
            while !packed.done() {
                out.push(map(packed.varint()?));
            }
        }
        _ => return Err(w.wrong(number)),
    }
    Ok(())
}

/// A repeated double field, packed or not, appended to `out`.
fn repeated_double(
    w: &mut Wire<'_>,
    number: u32,
    kind: WireType,
    out: &mut Vec<f64>,
) -> WireResult<()> {
    match kind {
        WireType::Fixed64 => out.push(w.double()?),
        WireType::Len => {
            let packed = w.sub()?;
            let values = packed.rest().chunks_exact(8);
            if !values.remainder().is_empty() {
                return Err(packed.error(WireProblem::Packed));
            }
            out.reserve(values.len());
            out.extend(values.map(|v| f64::from_le_bytes(v.try_into().expect("8 bytes"))));
        }
        _ => return Err(w.wrong(number)),
    }
    Ok(())
}

/// The length of a `MapPoint` that holds x, y and z once each (a one-byte key and 8 bytes
/// apiece), as WOMD writes every point, ascending or descending.
const FULL_POINT_BYTES: usize = 27;

/// The index into a point of the double whose one-byte key is `key` (fields 1-3: 0x09, 0x11,
/// 0x19), if it is one.
#[inline(always)]
fn coordinate(key: u8) -> Option<usize> {
    match key {
        0x09 => Some(0),
        0x11 => Some(1),
        0x19 => Some(2),
        _ => None,
    }
}

/// A point of [`FULL_POINT_BYTES`] whose keys, at bytes 0, 9 and 18, each name a coordinate
/// (in any order; a coordinate twice keeps the last, one left out is 0, as prost reads it).
#[inline(always)]
fn full_point(bytes: &[u8; FULL_POINT_BYTES]) -> Option<Point3> {
    let mut p = [0.0; 3];
    for chunk in bytes.as_chunks::<9>().0 {
        let [key, value @ ..] = chunk;
        p[coordinate(*key)?] = f64::from_le_bytes(*value);
    }
    Some(p)
}

/// One `MapPoint`: x, y, z (fields 1-3; 0 when absent).
#[inline]
fn point(w: Wire<'_>) -> WireResult<Point3> {
    if let Ok(bytes) = <&[u8; FULL_POINT_BYTES]>::try_from(w.rest())
        && let Some(p) = full_point(bytes)
    {
        return Ok(p);
    }
    let mut p = [0.0; 3];
    point_into(w, &mut p)?;
    Ok(p)
}

/// A `MapPoint`'s fields read over `p`: those it has replace `p`'s (prost's merge).
fn point_into(mut w: Wire<'_>, p: &mut Point3) -> WireResult<()> {
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1..=3 => p[number as usize - 1] = double(&mut w, number, kind)?,
            _ => w.skip(number, kind)?,
        }
    }
    Ok(())
}

/// A polyline's or polygon's points field (`key`: its one-byte key) at the start of `w`,
/// when it is a full point ([`full_point`]): read past and given.
#[inline(always)]
fn full_point_field(w: &mut Wire<'_>, key: u8) -> Option<Point3> {
    let (&[field, len], rest) = w.rest().split_first_chunk::<2>()?;
    if field != key || usize::from(len) != FULL_POINT_BYTES {
        return None;
    }
    let p = full_point(rest.first_chunk()?)?;
    w.advance(FULL_POINT_BYTES + 2);
    Some(p)
}

/// One `BoundarySegment` (fields 1-4).
fn boundary(mut w: Wire<'_>) -> WireResult<proto::BoundarySegment> {
    let mut b = proto::BoundarySegment::default();
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => b.lane_start_index = Some(varint(&mut w, number, kind)? as i32),
            2 => b.lane_end_index = Some(varint(&mut w, number, kind)? as i32),
            3 => b.boundary_feature_id = Some(varint(&mut w, number, kind)? as i64),
            4 => b.boundary_type = Some(varint(&mut w, number, kind)? as i32),
            _ => w.skip(number, kind)?,
        }
    }
    Ok(b)
}

/// One `LaneNeighbor` (fields 1-6).
fn neighbor(mut w: Wire<'_>) -> WireResult<proto::LaneNeighbor> {
    let mut n = proto::LaneNeighbor::default();
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => n.feature_id = Some(varint(&mut w, number, kind)? as i64),
            2 => n.self_start_index = Some(varint(&mut w, number, kind)? as i32),
            3 => n.self_end_index = Some(varint(&mut w, number, kind)? as i32),
            4 => n.neighbor_start_index = Some(varint(&mut w, number, kind)? as i32),
            5 => n.neighbor_end_index = Some(varint(&mut w, number, kind)? as i32),
            6 => n.boundaries.push(boundary(sub(&mut w, number, kind)?)?),
            _ => w.skip(number, kind)?,
        }
    }
    Ok(n)
}

/// One `TrafficSignalLaneState` (fields 1-3; a stop point twice merges, as prost merges it).
fn lane_state(mut w: Wire<'_>) -> WireResult<proto::TrafficSignalLaneState> {
    let mut l = proto::TrafficSignalLaneState::default();
    let mut stop: Option<Point3> = None;
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => l.lane = Some(varint(&mut w, number, kind)? as i64),
            2 => l.state = Some(varint(&mut w, number, kind)? as i32),
            3 => point_into(sub(&mut w, number, kind)?, stop.get_or_insert_default())?,
            _ => w.skip(number, kind)?,
        }
    }
    l.stop_point = stop.map(|[x, y, z]| proto::MapPoint {
        x: Some(x),
        y: Some(y),
        z: Some(z),
    });
    Ok(l)
}

/// One `DynamicMapState` (field 1).
fn dynamic_state(mut w: Wire<'_>) -> WireResult<proto::DynamicMapState> {
    let mut d = proto::DynamicMapState::default();
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => d.lane_states.push(lane_state(sub(&mut w, number, kind)?)?),
            _ => w.skip(number, kind)?,
        }
    }
    Ok(d)
}

/// One `RequiredPrediction` (fields 1-2).
fn required_prediction(mut w: Wire<'_>) -> WireResult<proto::RequiredPrediction> {
    let mut r = proto::RequiredPrediction::default();
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => r.track_index = Some(varint(&mut w, number, kind)? as i32),
            2 => r.difficulty = Some(varint(&mut w, number, kind)? as i32),
            _ => w.skip(number, kind)?,
        }
    }
    Ok(r)
}

/// The one-byte keys of `ObjectState`'s fields 2-11: centre x, y, z (doubles); length, width,
/// height, heading, velocity x, y (floats); valid (a bool).
const STATE_KEYS: [u8; 10] = [0x11, 0x19, 0x21, 0x2d, 0x35, 0x3d, 0x45, 0x4d, 0x55, 0x58];

/// Each of those fields' bytes, key included.
const STATE_FIELD_BYTES: [usize; 10] = [9, 9, 9, 5, 5, 5, 5, 5, 5, 2];

/// The length of a state that holds every field once: what WOMD writes for a valid state.
const FULL_STATE_BYTES: usize = 59;

/// Where each field's key sits in a full state written in ascending or descending field order
/// (WOMD's files hold both).
const FULL_STATE_LAYOUTS: [[usize; 10]; 2] = [state_layout(false), state_layout(true)];

const fn state_layout(descending: bool) -> [usize; 10] {
    let mut at = [0; 10];
    let (mut i, mut offset) = (0, 0);
    while i < 10 {
        let field = if descending { 9 - i } else { i };
        at[field] = offset;
        offset += STATE_FIELD_BYTES[field];
        i += 1;
    }
    at
}

/// A full state laid out as `at` says ([`FULL_STATE_LAYOUTS`]), its valid flag one byte,
/// read into `s` with no test per field; false (and `s` untouched) when it is not one.
#[inline(always)]
fn full_state(bytes: &[u8; FULL_STATE_BYTES], at: &[usize; 10], s: &mut ObjectState) -> bool {
    if !(0..10).all(|field| bytes[at[field]] == STATE_KEYS[field]) || bytes[at[9] + 1] >= 0x80 {
        return false;
    }
    let double = |field: usize| f64::from_le_bytes(*bytes[at[field] + 1..].first_chunk().expect("8 bytes"));
    let float = |field: usize| f32::from_le_bytes(*bytes[at[field] + 1..].first_chunk().expect("4 bytes"));
    s.center_m = [double(0), double(1), double(2)];
    s.length_m = float(3);
    s.width_m = float(4);
    s.height_m = float(5);
    s.heading_rad = float(6);
    s.velocity_mps = [float(7), float(8)];
    s.valid = bytes[at[9] + 1] != 0;
    true
}

/// One `ObjectState` (fields 2-11) read into `s`, which holds the model's defaults for absent
/// fields. `s` is the state's slot in its track: written in place, not built apart and moved
/// (a copy through the stack that stalls on the fields' partial writes).
#[inline]
fn state(mut w: Wire<'_>, s: &mut ObjectState) -> WireResult<()> {
    if let Ok(bytes) = <&[u8; FULL_STATE_BYTES]>::try_from(w.rest())
        && (full_state(bytes, &FULL_STATE_LAYOUTS[0], s)
            || full_state(bytes, &FULL_STATE_LAYOUTS[1], s))
    {
        return Ok(());
    }
    while !w.done() {
        // Every field's key is one byte: the doubles 2-4 (0x11, 0x19, 0x21), the floats 5-10
        // (0x2d ... 0x55) and the bool 11 (0x58) are read straight; anything else (another
        // wire type, an unknown field, a value past the end) goes the general way.
        match w.rest() {
            [key @ (0x11 | 0x19 | 0x21), value @ ..] if value.len() >= 8 => {
                let bytes = value.first_chunk::<8>().expect("8 bytes");
                s.center_m[usize::from(key >> 3) - 2] = f64::from_le_bytes(*bytes);
                w.advance(9);
                continue;
            }
            [key @ (0x2d | 0x35 | 0x3d | 0x45 | 0x4d | 0x55), value @ ..] if value.len() >= 4 => {
                let x = f32::from_le_bytes(*value.first_chunk::<4>().expect("4 bytes"));
                match key >> 3 {
                    5 => s.length_m = x,
                    6 => s.width_m = x,
                    7 => s.height_m = x,
                    8 => s.heading_rad = x,
                    n => s.velocity_mps[usize::from(n) - 9] = x,
                }
                w.advance(5);
                continue;
            }
            [0x58, value, ..] if *value < 0x80 => {
                s.valid = *value != 0;
                w.advance(2);
                continue;
            }
            _ => {}
        }
        let (number, kind) = w.key()?;
        match number {
            2..=4 => s.center_m[number as usize - 2] = double(&mut w, number, kind)?,
            5 => s.length_m = float(&mut w, number, kind)?,
            6 => s.width_m = float(&mut w, number, kind)?,
            7 => s.height_m = float(&mut w, number, kind)?,
            8 => s.heading_rad = float(&mut w, number, kind)?,
            9 | 10 => s.velocity_mps[number as usize - 9] = float(&mut w, number, kind)?,
            11 => s.valid = varint(&mut w, number, kind)? != 0,
            _ => w.skip(number, kind)?,
        }
    }
    Ok(())
}

/// One `Track`: id, object type code, states. `steps`: the timestamps read so far, the
/// number of states a valid track holds (room for them is made at its first state). Whether
/// each valid state's values are finite is checked here, for validation (`checked`).
fn track(mut w: Wire<'_>, steps: usize, checked: &mut Checked) -> WireResult<TrackParts> {
    let mut t = TrackParts::default();
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => t.id = Some(varint(&mut w, number, kind)? as i32),
            2 => t.object_type = Some(varint(&mut w, number, kind)? as i32),
            3 => {
                let bytes = sub(&mut w, number, kind)?;
                if t.states.capacity() == 0 {
                    t.states.reserve_exact(steps);
                }
                t.states.push(ObjectState::default());
                let s = t.states.last_mut().expect("just pushed");
                state(bytes, s)?;
                checked.valid_states_finite &= !s.valid || non_finite_field(s).is_none();
            }
            _ => w.skip(number, kind)?,
        }
    }
    Ok(t)
}

/// A feature's data as read so far: its prost message (points left out) and its points.
struct FeatureData {
    /// The `MapFeature` field number of the data (3 lane, 4 road line, 5 road edge, 7 stop
    /// sign, 8 crosswalk, 9 speed bump, 10 driveway).
    number: u32,
    /// The data's message, without points.
    message: proto::FeatureData,
    /// Its polyline or polygon.
    points: Vec<Point3>,
    /// Whether every point so far is finite (validation's check, made here).
    points_finite: bool,
}

impl FeatureData {
    /// Empty data of the kind of field `number`.
    fn empty(number: u32) -> Self {
        let message = match number {
            3 => proto::FeatureData::Lane(Default::default()),
            4 => proto::FeatureData::RoadLine(Default::default()),
            5 => proto::FeatureData::RoadEdge(Default::default()),
            7 => proto::FeatureData::StopSign(Default::default()),
            8 => proto::FeatureData::Crosswalk(Default::default()),
            9 => proto::FeatureData::SpeedBump(Default::default()),
            _ => proto::FeatureData::Driveway(Default::default()),
        };
        Self {
            number,
            message,
            points: Vec::new(),
            points_finite: true,
        }
    }

    /// Appends a point that starts the last `bytes_left` bytes of the data.
    #[inline(always)]
    fn push_point(&mut self, p: Point3, bytes_left: usize) {
        if self.points.capacity() == 0 {
            // Most of a feature's bytes are its points: room for as many as fit.
            self.points.reserve(bytes_left / (FULL_POINT_BYTES + 2));
        }
        self.points_finite &= finite(&p);
        self.points.push(p);
    }

    /// One occurrence of the data's bytes, merged in.
    fn merge(&mut self, mut w: Wire<'_>) -> WireResult<()> {
        if let proto::FeatureData::StopSign(stop) = &mut self.message {
            // Cold, and its position merges over occurrences: prost's own merge.
            return stop
                .merge(w.rest())
                .map_err(|_| w.error(WireProblem::Message(self.number)));
        }
        let points_key = match self.number {
            3 => 0x42,     // LaneCenter.polyline, field 8
            4 | 5 => 0x12, // RoadLine and RoadEdge.polyline, field 2
            _ => 0x0a,     // Crosswalk, SpeedBump and Driveway.polygon, field 1
        };
        while !w.done() {
            let bytes_left = w.remaining();
            if let Some(p) = full_point_field(&mut w, points_key) {
                self.push_point(p, bytes_left);
                continue;
            }
            let (number, kind) = w.key()?;
            match &mut self.message {
                proto::FeatureData::Lane(lane) => match number {
                    1 => lane.speed_limit_mph = Some(double(&mut w, number, kind)?),
                    2 => lane.r#type = Some(varint(&mut w, number, kind)? as i32),
                    3 => lane.interpolating = Some(varint(&mut w, number, kind)? != 0),
                    8 => self.push_point(point(sub(&mut w, number, kind)?)?, bytes_left),
                    9 => {
                        repeated_varint(&mut w, number, kind, &mut lane.entry_lanes, |v| v as i64)?
                    }
                    10 => {
                        repeated_varint(&mut w, number, kind, &mut lane.exit_lanes, |v| v as i64)?
                    }
                    11 => lane
                        .left_neighbors
                        .push(neighbor(sub(&mut w, number, kind)?)?),
                    12 => lane
                        .right_neighbors
                        .push(neighbor(sub(&mut w, number, kind)?)?),
                    13 => lane
                        .left_boundaries
                        .push(boundary(sub(&mut w, number, kind)?)?),
                    14 => lane
                        .right_boundaries
                        .push(boundary(sub(&mut w, number, kind)?)?),
                    _ => w.skip(number, kind)?,
                },
                proto::FeatureData::RoadLine(proto::RoadLine { r#type, .. })
                | proto::FeatureData::RoadEdge(proto::RoadEdge { r#type, .. }) => match number {
                    1 => *r#type = Some(varint(&mut w, number, kind)? as i32),
                    2 => self.push_point(point(sub(&mut w, number, kind)?)?, bytes_left),
                    _ => w.skip(number, kind)?,
                },
                proto::FeatureData::Crosswalk(_)
                | proto::FeatureData::SpeedBump(_)
                | proto::FeatureData::Driveway(_) => match number {
                    1 => self.push_point(point(sub(&mut w, number, kind)?)?, bytes_left),
                    _ => w.skip(number, kind)?,
                },
                proto::FeatureData::StopSign(_) => unreachable!("merged above"),
            }
        }
        Ok(())
    }
}

/// One `MapFeature`: its message (points left out) and, but for a stop sign, its points.
/// Whether they are finite is noted in `checked`, for validation.
fn feature(
    mut w: Wire<'_>,
    checked: &mut Checked,
) -> WireResult<(proto::MapFeature, Option<Vec<Point3>>)> {
    let mut id = None;
    let mut data: Option<FeatureData> = None;
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => id = Some(varint(&mut w, number, kind)? as i64),
            3..=5 | 7..=10 => {
                let bytes = sub(&mut w, number, kind)?;
                // The same kind again merges; another kind replaces (prost's oneof).
                let slot = match &mut data {
                    Some(d) if d.number == number => d,
                    _ => data.insert(FeatureData::empty(number)),
                };
                slot.merge(bytes)?;
            }
            _ => w.skip(number, kind)?,
        }
    }
    let (feature_data, points) = match data {
        Some(d) => {
            checked.polylines_finite &= d.points_finite;
            let points = (d.number != 7).then_some(d.points);
            (Some(d.message), points)
        }
        None => (None, None),
    };
    Ok((proto::MapFeature { id, feature_data }, points))
}

/// A record's parts, read in one pass.
pub(crate) fn scenario_parts(record: &[u8]) -> WireResult<ScenarioParts> {
    let mut w = Wire::new(record);
    let mut s = ScenarioParts::default();
    let mut checked = Checked {
        valid_states_finite: true,
        polylines_finite: true,
    };
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => repeated_double(&mut w, number, kind, &mut s.timestamps_seconds)?,
            2 => {
                let steps = s.timestamps_seconds.len();
                s.tracks
                    .push(track(sub(&mut w, number, kind)?, steps, &mut checked)?)
            }
            4 => repeated_varint(&mut w, number, kind, &mut s.objects_of_interest, |v| {
                v as i32
            })?,
            5 => {
                let id = sub(&mut w, number, kind)?;
                let text =
                    std::str::from_utf8(id.rest()).map_err(|_| id.error(WireProblem::Utf8))?;
                s.scenario_id = Some(text.to_owned());
            }
            6 => s.sdc_track_index = Some(varint(&mut w, number, kind)? as i32),
            7 => s
                .dynamic_map_states
                .push(dynamic_state(sub(&mut w, number, kind)?)?),
            8 => s
                .map_features
                .push(feature(sub(&mut w, number, kind)?, &mut checked)?),
            10 => s.current_time_index = Some(varint(&mut w, number, kind)? as i32),
            11 => s
                .tracks_to_predict
                .push(required_prediction(sub(&mut w, number, kind)?)?),
            12 => s
                .compressed_frame_laser_data
                .push(sub(&mut w, number, kind)?.rest().to_vec()),
            13 => s
                .frame_camera_tokens
                .push(sub(&mut w, number, kind)?.rest().to_vec()),
            _ => w.skip(number, kind)?,
        }
    }
    s.checked = checked;
    Ok(s)
}
