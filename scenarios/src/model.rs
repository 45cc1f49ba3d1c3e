//! The data model of a WOMD scenario: tracks of object states, the road map, traffic signals.
//!
//! It mirrors WOMD's `Scenario` proto field for field, in SI units with the unit in each name,
//! so that decode -> encode -> decode is lossless. World coordinates are f64 as WOMD stores them.

use serde::Serialize;

/// Defines a wire enum: a Rust enum with its WOMD proto number, and the conversion both ways.
macro_rules! wire_enum {
    ($(#[$meta:meta])* $name:ident { $($(#[$vmeta:meta])* $variant:ident = $code:literal),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize)]
        #[serde(rename_all = "snake_case")]
        pub enum $name {
            $($(#[$vmeta])* $variant),+
        }

        impl $name {
            /// Every value, in proto number order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The value's number in the WOMD proto.
            pub fn code(self) -> i32 {
                match self { $($name::$variant => $code),+ }
            }

            /// The value with this proto number, if the schema has one.
            pub fn from_code(code: i32) -> Option<Self> {
                match code { $($code => Some($name::$variant),)+ _ => None }
            }
        }
    };
}

wire_enum! {
    /// What kind of road user a track follows (`Track.ObjectType`).
    ObjectType {
        /// Not set: WOMD calls this an error state.
        #[default]
        Unset = 0,
        /// A car, truck or bus.
        Vehicle = 1,
        /// A person on foot.
        Pedestrian = 2,
        /// A person on a bicycle.
        Cyclist = 3,
        /// Anything else.
        Other = 4,
    }
}

wire_enum! {
    /// Difficulty of a required prediction (`RequiredPrediction.DifficultyLevel`).
    Difficulty {
        /// No level given.
        #[default]
        None = 0,
        /// Level 1.
        Level1 = 1,
        /// Level 2 (harder).
        Level2 = 2,
    }
}

wire_enum! {
    /// Kind of lane (`LaneCenter.LaneType`).
    LaneType {
        /// Not given.
        #[default]
        Undefined = 0,
        /// A freeway lane.
        Freeway = 1,
        /// A surface-street lane.
        SurfaceStreet = 2,
        /// A bike lane.
        BikeLane = 3,
    }
}

wire_enum! {
    /// Paint of a road line (`RoadLine.RoadLineType`).
    RoadLineType {
        /// Not known (also the boundary type of a road edge).
        #[default]
        Unknown = 0,
        /// Broken single white.
        BrokenSingleWhite = 1,
        /// Solid single white.
        SolidSingleWhite = 2,
        /// Solid double white.
        SolidDoubleWhite = 3,
        /// Broken single yellow.
        BrokenSingleYellow = 4,
        /// Broken double yellow.
        BrokenDoubleYellow = 5,
        /// Solid single yellow.
        SolidSingleYellow = 6,
        /// Solid double yellow.
        SolidDoubleYellow = 7,
        /// Passing double yellow.
        PassingDoubleYellow = 8,
    }
}

wire_enum! {
    /// Kind of road edge (`RoadEdge.RoadEdgeType`).
    RoadEdgeType {
        /// Not known.
        #[default]
        Unknown = 0,
        /// A physical boundary with no traffic beyond it (curb).
        Boundary = 1,
        /// A physical boundary with traffic beyond it (median, island).
        Median = 2,
    }
}

wire_enum! {
    /// A traffic signal's state for one lane (`TrafficSignalLaneState.State`).
    SignalState {
        /// Unknown.
        #[default]
        Unknown = 0,
        /// Red arrow.
        ArrowStop = 1,
        /// Yellow arrow.
        ArrowCaution = 2,
        /// Green arrow.
        ArrowGo = 3,
        /// Red.
        Stop = 4,
        /// Yellow.
        Caution = 5,
        /// Green.
        Go = 6,
        /// Flashing red.
        FlashingStop = 7,
        /// Flashing yellow.
        FlashingCaution = 8,
    }
}

/// A point in world coordinates, m: x, y, z.
pub type Point3 = [f64; 3];

/// One object's box and velocity at one time step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ObjectState {
    /// Box centre, world frame, m.
    pub center_m: Point3,
    /// Box length along the heading, m.
    pub length_m: f32,
    /// Box width, m.
    pub width_m: f32,
    /// Box height, m.
    pub height_m: f32,
    /// Yaw of the box's forward direction, counter-clockwise from +x, rad. Real files hold
    /// values outside [-pi, pi) (up to about 10.2 rad): normalise before comparing angles.
    pub heading_rad: f32,
    /// Velocity, world frame, m/s.
    pub velocity_mps: [f32; 2],
    /// False when the state is missing; its other fields then mean nothing.
    pub valid: bool,
}

impl ObjectState {
    /// Planar position of the box centre, m.
    pub fn xy_m(&self) -> [f64; 2] {
        [self.center_m[0], self.center_m[1]]
    }
}

/// One object through the scenario: one state per timestamp.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Track {
    /// WOMD object id (unique within the scenario, non-negative).
    pub id: i32,
    /// What kind of road user it is.
    pub object_type: ObjectType,
    /// One state per entry of `Scenario::timestamps_s`.
    pub states: Vec<ObjectState>,
}

impl Track {
    /// The state at `step`, if the track has one there and it is valid.
    pub fn valid_state(&self, step: usize) -> Option<&ObjectState> {
        self.states.get(step).filter(|s| s.valid)
    }
}

/// A track the dataset asks to be predicted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RequiredPrediction {
    /// Index into `Scenario::tracks`.
    pub track_index: usize,
    /// How hard WOMD rates it.
    pub difficulty: Difficulty,
}

/// A stretch of a lane with one adjacent boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BoundarySegment {
    /// Index into the lane's polyline where the boundary starts.
    pub lane_start_index: i32,
    /// Index into the lane's polyline where the boundary ends.
    pub lane_end_index: i32,
    /// Id of the road-line or road-edge feature that bounds the lane there.
    pub boundary_feature_id: i64,
    /// Paint of the boundary (`Unknown` for a road edge).
    pub boundary_type: RoadLineType,
}

/// An adjacent lane in the same direction, and where a lane change into it is possible.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct LaneNeighbor {
    /// Id of the neighbouring lane feature.
    pub feature_id: i64,
    /// First index of this lane's polyline that neighbours it.
    pub self_start_index: i32,
    /// Last index of this lane's polyline that neighbours it.
    pub self_end_index: i32,
    /// First index of the neighbour's polyline that neighbours this lane.
    pub neighbor_start_index: i32,
    /// Last index of the neighbour's polyline that neighbours this lane.
    pub neighbor_end_index: i32,
    /// Boundaries between the two lanes along the shared stretch.
    pub boundaries: Vec<BoundarySegment>,
}

/// A lane centre line with its connectivity.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LaneCenter {
    /// Speed limit, mph (as WOMD stores it; 0 when unknown).
    pub speed_limit_mph: f64,
    /// Kind of lane.
    pub lane_type: LaneType,
    /// True when the lane interpolates between two others (e.g. inside an intersection).
    pub interpolating: bool,
    /// Centre line, world frame, m.
    pub polyline_m: Vec<Point3>,
    /// Ids of lanes this lane can be entered from.
    pub entry_lanes: Vec<i64>,
    /// Ids of lanes this lane exits to.
    pub exit_lanes: Vec<i64>,
    /// Boundaries on the left.
    pub left_boundaries: Vec<BoundarySegment>,
    /// Boundaries on the right.
    pub right_boundaries: Vec<BoundarySegment>,
    /// Same-direction neighbours on the left.
    pub left_neighbors: Vec<LaneNeighbor>,
    /// Same-direction neighbours on the right.
    pub right_neighbors: Vec<LaneNeighbor>,
}

/// What a map feature is, with its geometry.
#[derive(Debug, Clone, PartialEq)]
pub enum MapFeatureKind {
    /// A lane centre.
    Lane(LaneCenter),
    /// Painted line.
    RoadLine {
        /// Paint.
        line_type: RoadLineType,
        /// Line, world frame, m.
        polyline_m: Vec<Point3>,
    },
    /// Road boundary.
    RoadEdge {
        /// Kind of edge.
        edge_type: RoadEdgeType,
        /// Line, world frame, m.
        polyline_m: Vec<Point3>,
    },
    /// A stop sign and the lanes it controls.
    StopSign {
        /// Ids of the controlled lanes.
        lanes: Vec<i64>,
        /// Where the sign stands, world frame, m.
        position_m: Point3,
    },
    /// Crosswalk outline (closed polygon, last point joins the first).
    Crosswalk {
        /// Outline, world frame, m.
        polygon_m: Vec<Point3>,
    },
    /// Speed-bump outline (closed polygon).
    SpeedBump {
        /// Outline, world frame, m.
        polygon_m: Vec<Point3>,
    },
    /// Driveway outline (closed polygon).
    Driveway {
        /// Outline, world frame, m.
        polygon_m: Vec<Point3>,
    },
}

impl MapFeatureKind {
    /// The feature's points (polyline, polygon, or the stop sign's position).
    pub fn points_m(&self) -> &[Point3] {
        match self {
            MapFeatureKind::Lane(lane) => &lane.polyline_m,
            MapFeatureKind::RoadLine { polyline_m, .. }
            | MapFeatureKind::RoadEdge { polyline_m, .. } => polyline_m,
            MapFeatureKind::StopSign { position_m, .. } => std::slice::from_ref(position_m),
            MapFeatureKind::Crosswalk { polygon_m }
            | MapFeatureKind::SpeedBump { polygon_m }
            | MapFeatureKind::Driveway { polygon_m } => polygon_m,
        }
    }

    /// Short snake-case name of the kind, as used in summaries.
    pub fn name(&self) -> &'static str {
        match self {
            MapFeatureKind::Lane(_) => "lane",
            MapFeatureKind::RoadLine { .. } => "road_line",
            MapFeatureKind::RoadEdge { .. } => "road_edge",
            MapFeatureKind::StopSign { .. } => "stop_sign",
            MapFeatureKind::Crosswalk { .. } => "crosswalk",
            MapFeatureKind::SpeedBump { .. } => "speed_bump",
            MapFeatureKind::Driveway { .. } => "driveway",
        }
    }
}

/// One static map feature.
#[derive(Debug, Clone, PartialEq)]
pub struct MapFeature {
    /// Feature id, unique within the scenario's map.
    pub id: i64,
    /// What it is.
    pub kind: MapFeatureKind,
}

/// The static road map: features in file order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RoadMap {
    /// Every feature, in the order the file gives them.
    pub features: Vec<MapFeature>,
}

impl RoadMap {
    /// Lane centres with their feature ids, in file order.
    pub fn lanes(&self) -> impl Iterator<Item = (i64, &LaneCenter)> {
        self.features.iter().filter_map(|f| match &f.kind {
            MapFeatureKind::Lane(lane) => Some((f.id, lane)),
            _ => None,
        })
    }
}

/// A traffic signal's state for one controlled lane at one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrafficSignalLaneState {
    /// Id of the controlled lane feature.
    pub lane: i64,
    /// Signal state.
    pub state: SignalState,
    /// Where objects in that lane must stop, world frame, m (absent in some records).
    pub stop_point_m: Option<Point3>,
}

/// The dynamic map at one step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DynamicMapState {
    /// Every observed signal's state at this step.
    pub lane_states: Vec<TrafficSignalLaneState>,
}

/// Sensor payloads some WOMD releases carry. They are kept as the encoded sub-messages, byte
/// for byte, so that re-encoding a scenario loses nothing; tipsim does not interpret them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SensorPayloads {
    /// `compressed_frame_laser_data`, one encoded `CompressedFrameLaserData` per step.
    pub compressed_frame_laser_data: Vec<Vec<u8>>,
    /// `frame_camera_tokens`, one encoded `FrameCameraTokens` per step.
    pub frame_camera_tokens: Vec<Vec<u8>>,
}

/// One WOMD scenario: a 9.1 s log (91 steps at 10 Hz in WOMD) of every tracked object and the map.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scenario {
    /// Unique id (WOMD: 16 hex digits; mined and synthetic scenarios say where they came from).
    pub id: String,
    /// Time of each step, s. Real files are not exact multiples of 0.1 s.
    pub timestamps_s: Vec<f64>,
    /// Index of the current step: steps after it are the future to predict.
    pub current_time_index: usize,
    /// Every object, one state per timestamp.
    pub tracks: Vec<Track>,
    /// Traffic signals per step (as many as timestamps, or none).
    pub dynamic_map_states: Vec<DynamicMapState>,
    /// Static map.
    pub map: RoadMap,
    /// Index into `tracks` of the self-driving car that recorded the log.
    pub sdc_track_index: usize,
    /// Track ids that form WOMD's interactive group (empty outside the interactive split).
    pub objects_of_interest: Vec<i32>,
    /// Tracks the dataset asks to be predicted.
    pub tracks_to_predict: Vec<RequiredPrediction>,
    /// Opaque sensor data carried through unchanged.
    pub sensors: SensorPayloads,
}

impl Scenario {
    /// Index of the track with this id, if any.
    pub fn track_index(&self, id: i32) -> Option<usize> {
        self.tracks.iter().position(|t| t.id == id)
    }

    /// Number of tracks valid at the current step.
    pub fn valid_at_current(&self) -> usize {
        self.tracks
            .iter()
            .filter(|t| t.valid_state(self.current_time_index).is_some())
            .count()
    }
}
