//! `Scenario` records decoded by one hand-written pass over the wire straight into the model:
//! tracks and their states, the map (polylines, polygons, lanes with their boundaries and
//! neighbours, stop signs) and the signal states, with no prost message on the way, and
//! validation's finiteness checks made on each value as it is read ([`Checked`]). Enum codes
//! are checked as they are read too; a record with one the schema lacks (or a map feature
//! without data) is left to the prost path, which names the problem with its precedence.
//! Indices and the track and prediction enums are checked by [`crate::womd::scenario_from_parts`], the one
//! conversion the prost path uses too, so both give the same scenarios and the same problems.
//!
//! prost's reading rules are kept: fields in any order, unknown fields (groups too) skipped,
//! repeated scalars packed or not, the last value of a repeated optional scalar, two occurrences
//! of a message field merged (a feature's data of the same kind twice, a stop sign's position),
//! another kind of feature data replacing the first.

use crate::model::{
    BoundarySegment, DynamicMapState, LaneCenter, LaneNeighbor, LaneType, MapFeature,
    MapFeatureKind, ObjectState, Point3, RoadEdgeType, RoadLineType, SignalState,
    TrafficSignalLaneState,
};
use crate::proto;
use crate::record_parts::{ScenarioParts, TrackParts};
use crate::validate::{Checked, finite, non_finite_field};
use crate::wire::{Wire, WireProblem, WireResult, WireType};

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

/// One `BoundarySegment` (fields 1-4), in the model.
fn boundary(mut w: Wire<'_>, found: &mut Findings) -> WireResult<BoundarySegment> {
    let mut b = BoundarySegment::default();
    let mut type_code = None;
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => b.lane_start_index = varint(&mut w, number, kind)? as i32,
            2 => b.lane_end_index = varint(&mut w, number, kind)? as i32,
            3 => b.boundary_feature_id = varint(&mut w, number, kind)? as i64,
            4 => type_code = Some(varint(&mut w, number, kind)? as i32),
            _ => w.skip(number, kind)?,
        }
    }
    b.boundary_type = found.code(type_code, RoadLineType::from_code);
    Ok(b)
}

/// One `LaneNeighbor` (fields 1-6), in the model.
fn neighbor(mut w: Wire<'_>, found: &mut Findings) -> WireResult<LaneNeighbor> {
    let mut n = LaneNeighbor::default();
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => n.feature_id = varint(&mut w, number, kind)? as i64,
            2 => n.self_start_index = varint(&mut w, number, kind)? as i32,
            3 => n.self_end_index = varint(&mut w, number, kind)? as i32,
            4 => n.neighbor_start_index = varint(&mut w, number, kind)? as i32,
            5 => n.neighbor_end_index = varint(&mut w, number, kind)? as i32,
            6 => n
                .boundaries
                .push(boundary(sub(&mut w, number, kind)?, found)?),
            _ => w.skip(number, kind)?,
        }
    }
    Ok(n)
}

/// One `TrafficSignalLaneState` (fields 1-3; a stop point twice merges, as prost merges a
/// message field), in the model.
fn lane_state(mut w: Wire<'_>, found: &mut Findings) -> WireResult<TrafficSignalLaneState> {
    let mut l = TrafficSignalLaneState::default();
    let mut state_code = None;
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => l.lane = varint(&mut w, number, kind)? as i64,
            2 => state_code = Some(varint(&mut w, number, kind)? as i32),
            3 => point_into(
                sub(&mut w, number, kind)?,
                l.stop_point_m.get_or_insert_default(),
            )?,
            _ => w.skip(number, kind)?,
        }
    }
    l.state = found.code(state_code, SignalState::from_code);
    Ok(l)
}

/// One `DynamicMapState` (field 1), in the model.
fn dynamic_state(mut w: Wire<'_>, found: &mut Findings) -> WireResult<DynamicMapState> {
    let mut d = DynamicMapState::default();
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => d
                .lane_states
                .push(lane_state(sub(&mut w, number, kind)?, found)?),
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
    let double =
        |field: usize| f64::from_le_bytes(*bytes[at[field] + 1..].first_chunk().expect("8 bytes"));
    let float =
        |field: usize| f32::from_le_bytes(*bytes[at[field] + 1..].first_chunk().expect("4 bytes"));
    s.center_m = [double(0), double(1), double(2)];
    s.length_m = float(3);
    s.width_m = float(4);
    s.height_m = float(5);
    s.heading_rad = float(6);
    s.velocity_mps = [float(7), float(8)];
    s.valid = bytes[at[9] + 1] != 0;
    true
}

/// A state of the centre's z and the valid flag only (11 bytes, in either order), as WOMD
/// writes an invalid one, read into `s`; false (and `s` untouched) when it is not one.
#[inline(always)]
fn short_state(bytes: &[u8], s: &mut ObjectState) -> bool {
    let (z, valid) = match bytes {
        [0x21, z @ .., 0x58, valid] | [0x58, valid, 0x21, z @ ..] if z.len() == 8 => (z, *valid),
        _ => return false,
    };
    if valid >= 0x80 {
        return false;
    }
    s.center_m[2] = f64::from_le_bytes(z.try_into().expect("8 bytes"));
    s.valid = valid != 0;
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
    if short_state(w.rest(), s) {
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
/// each valid state's values are finite is checked here, for validation.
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

/// What a pass finds besides the values: the validation checks it made, and whether the
/// record holds a problem that it leaves to the prost path to name.
struct Findings {
    /// The checks made, for [`Scenario::validate`](crate::model::Scenario).
    checked: Checked,
    /// An enum code the schema lacks, or a map feature without data: rare (a damaged or newer
    /// record), so the prost path finds it again and names it, with its precedence.
    needs_reference: bool,
}

impl Findings {
    /// The enum value of `code` (absent: 0, as prost reads it), or the default when the
    /// schema has none: then the record's problem is left to the prost path.
    fn code<T: Default>(&mut self, code: Option<i32>, from_code: fn(i32) -> Option<T>) -> T {
        from_code(code.unwrap_or(0)).unwrap_or_else(|| {
            self.needs_reference = true;
            T::default()
        })
    }
}

/// A feature's data as read so far: the model's kind (its points and enum codes apart, put
/// in when it is complete), as two occurrences of the same kind merge into it.
struct FeatureData {
    /// The `MapFeature` field number of the data (3 lane, 4 road line, 5 road edge, 7 stop
    /// sign, 8 crosswalk, 9 speed bump, 10 driveway).
    number: u32,
    /// The data, without points and with default enum values.
    kind: MapFeatureKind,
    /// The code of its type (a lane's, road line's or road edge's), the last one read.
    type_code: Option<i32>,
    /// Its polyline or polygon.
    points: Vec<Point3>,
    /// Whether every point so far is finite (validation's check, made here).
    points_finite: bool,
}

impl FeatureData {
    /// Empty data of the kind of field `number`.
    fn empty(number: u32) -> Self {
        let kind = match number {
            3 => MapFeatureKind::Lane(LaneCenter::default()),
            4 => MapFeatureKind::RoadLine {
                line_type: RoadLineType::default(),
                polyline_m: Vec::new(),
            },
            5 => MapFeatureKind::RoadEdge {
                edge_type: RoadEdgeType::default(),
                polyline_m: Vec::new(),
            },
            7 => MapFeatureKind::StopSign {
                lanes: Vec::new(),
                position_m: [0.0; 3],
            },
            8 => MapFeatureKind::Crosswalk {
                polygon_m: Vec::new(),
            },
            9 => MapFeatureKind::SpeedBump {
                polygon_m: Vec::new(),
            },
            _ => MapFeatureKind::Driveway {
                polygon_m: Vec::new(),
            },
        };
        Self {
            number,
            kind,
            type_code: None,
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
    fn merge(&mut self, mut w: Wire<'_>, found: &mut Findings) -> WireResult<()> {
        let points_key = match self.number {
            3 => 0x42,     // LaneCenter.polyline, field 8
            4 | 5 => 0x12, // RoadLine and RoadEdge.polyline, field 2
            _ => 0x0a,     // Crosswalk, SpeedBump and Driveway.polygon, field 1
        };
        while !w.done() {
            let bytes_left = w.remaining();
            if self.number != 7
                && let Some(p) = full_point_field(&mut w, points_key)
            {
                self.push_point(p, bytes_left);
                continue;
            }
            let (number, kind) = w.key()?;
            match &mut self.kind {
                MapFeatureKind::Lane(lane) => match number {
                    1 => lane.speed_limit_mph = double(&mut w, number, kind)?,
                    2 => self.type_code = Some(varint(&mut w, number, kind)? as i32),
                    3 => lane.interpolating = varint(&mut w, number, kind)? != 0,
                    8 => self.push_point(point(sub(&mut w, number, kind)?)?, bytes_left),
                    9 => {
                        repeated_varint(&mut w, number, kind, &mut lane.entry_lanes, |v| v as i64)?
                    }
                    10 => {
                        repeated_varint(&mut w, number, kind, &mut lane.exit_lanes, |v| v as i64)?
                    }
                    11 => lane
                        .left_neighbors
                        .push(neighbor(sub(&mut w, number, kind)?, found)?),
                    12 => lane
                        .right_neighbors
                        .push(neighbor(sub(&mut w, number, kind)?, found)?),
                    13 => lane
                        .left_boundaries
                        .push(boundary(sub(&mut w, number, kind)?, found)?),
                    14 => lane
                        .right_boundaries
                        .push(boundary(sub(&mut w, number, kind)?, found)?),
                    _ => w.skip(number, kind)?,
                },
                MapFeatureKind::RoadLine { .. } | MapFeatureKind::RoadEdge { .. } => match number {
                    1 => self.type_code = Some(varint(&mut w, number, kind)? as i32),
                    2 => self.push_point(point(sub(&mut w, number, kind)?)?, bytes_left),
                    _ => w.skip(number, kind)?,
                },
                MapFeatureKind::StopSign { lanes, position_m } => match number {
                    1 => repeated_varint(&mut w, number, kind, lanes, |v| v as i64)?,
                    // A position twice merges, as prost merges a message field.
                    2 => point_into(sub(&mut w, number, kind)?, position_m)?,
                    _ => w.skip(number, kind)?,
                },
                MapFeatureKind::Crosswalk { .. }
                | MapFeatureKind::SpeedBump { .. }
                | MapFeatureKind::Driveway { .. } => match number {
                    1 => self.push_point(point(sub(&mut w, number, kind)?)?, bytes_left),
                    _ => w.skip(number, kind)?,
                },
            }
        }
        Ok(())
    }

    /// The complete data: its points and its type in place.
    fn finish(self, found: &mut Findings) -> MapFeatureKind {
        let Self {
            mut kind,
            type_code,
            points,
            points_finite,
            ..
        } = self;
        found.checked.polylines_finite &= points_finite;
        match &mut kind {
            MapFeatureKind::Lane(lane) => {
                lane.lane_type = found.code(type_code, LaneType::from_code);
                lane.polyline_m = points;
            }
            MapFeatureKind::RoadLine {
                line_type,
                polyline_m,
            } => {
                *line_type = found.code(type_code, RoadLineType::from_code);
                *polyline_m = points;
            }
            MapFeatureKind::RoadEdge {
                edge_type,
                polyline_m,
            } => {
                *edge_type = found.code(type_code, RoadEdgeType::from_code);
                *polyline_m = points;
            }
            MapFeatureKind::StopSign { .. } => {}
            MapFeatureKind::Crosswalk { polygon_m }
            | MapFeatureKind::SpeedBump { polygon_m }
            | MapFeatureKind::Driveway { polygon_m } => *polygon_m = points,
        }
        kind
    }
}

/// One `MapFeature`, in the model; `None` (and the problem left to the prost path) when it
/// holds no data of a known kind.
fn feature(mut w: Wire<'_>, found: &mut Findings) -> WireResult<Option<MapFeature>> {
    let mut id = 0;
    let mut data: Option<FeatureData> = None;
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => id = varint(&mut w, number, kind)? as i64,
            3..=5 | 7..=10 => {
                let bytes = sub(&mut w, number, kind)?;
                // The same kind again merges; another kind replaces (prost's oneof).
                let slot = match &mut data {
                    Some(d) if d.number == number => d,
                    _ => data.insert(FeatureData::empty(number)),
                };
                slot.merge(bytes, found)?;
            }
            _ => w.skip(number, kind)?,
        }
    }
    let Some(data) = data else {
        found.needs_reference = true;
        return Ok(None);
    };
    let kind = data.finish(found);
    Ok(Some(MapFeature { id, kind }))
}

/// A record's parts, read in one pass; `None` when it holds a problem left to the prost path
/// ([`Findings::needs_reference`]).
pub(crate) fn scenario_parts(record: &[u8]) -> WireResult<Option<ScenarioParts>> {
    let mut w = Wire::new(record);
    let mut s = ScenarioParts::default();
    let mut found = Findings {
        checked: Checked {
            valid_states_finite: true,
            polylines_finite: true,
        },
        needs_reference: false,
    };
    while !w.done() {
        let (number, kind) = w.key()?;
        match number {
            1 => repeated_double(&mut w, number, kind, &mut s.timestamps_seconds)?,
            2 => {
                let steps = s.timestamps_seconds.len();
                let bytes = sub(&mut w, number, kind)?;
                s.tracks.push(track(bytes, steps, &mut found.checked)?)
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
                .push(dynamic_state(sub(&mut w, number, kind)?, &mut found)?),
            8 => s
                .map_features
                .extend(feature(sub(&mut w, number, kind)?, &mut found)?),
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
    s.checked = found.checked;
    Ok((!found.needs_reference).then_some(s))
}
