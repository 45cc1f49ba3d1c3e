//! nuPlan's collision types and at-fault rule (`no_ego_at_fault_collisions.py`,
//! `_get_collision_type` and `classify_at_fault_collisions`; `collision_utils.py`), and the
//! multiplier they give.
//!
//! A collision is the first overlap of the ego's box with a track's; later overlaps with the
//! same track are the same collision. It is the ego's fault when the ego's front bumper hits
//! (active front), when it hits a stopped track, or when it hits sideways (active lateral)
//! while it is in several lanes at once or off the drivable area. Being hit while stopped, or
//! from behind, is not its fault.

use scenarios::ObjectType;
use scenarios::geometry::{OrientedBox, dot, norm, sub};
use serde::{Deserialize, Serialize};

/// Speeds at or below this are standing still, m/s (nuPlan's `stopped_speed_threshold = 5e-02`,
/// the noise floor of a speed).
pub const STOPPED_SPEED_MPS: f32 = 0.05;
/// A track whose centre is within this angle of the ego's heading is ahead, degrees
/// (`is_agent_ahead`'s `angle_tolerance = 30`, nuplan `simulation/observation/idm/utils.py`).
pub const AHEAD_DEG: f32 = 30.0;
/// A track whose centre is more than this angle off the ego's heading is behind, degrees
/// (`is_agent_behind`'s `angle_tolerance = 150`).
pub const BEHIND_DEG: f32 = 150.0;

/// A footprint and its speed at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mover {
    /// The box.
    pub body: OrientedBox<f32>,
    /// Speed, m/s.
    pub speed_mps: f32,
}

/// nuPlan's kinds of collision (`CollisionType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CollisionType {
    /// The ego stood still (not its fault).
    StoppedEgo,
    /// The track stood still (the ego's fault).
    StoppedTrack,
    /// Both moved, the ego's front bumper hit (the ego's fault).
    ActiveFront,
    /// Both moved, the track is behind the ego (not its fault).
    ActiveRear,
    /// Both moved, a side hit (the ego's fault only in several lanes or off the road).
    ActiveLateral,
}

/// The angle between the heading of `from` and the direction from its centre to `to_m`, rad
/// (nuPlan's `get_agent_relative_angle`, from the box centre where nuPlan uses the rear axle;
/// 0 when the points coincide).
pub fn relative_angle_rad(from: &OrientedBox<f32>, to_m: [f32; 2]) -> f32 {
    let d = sub(to_m, from.centre_m);
    let n = norm(d);
    if n == 0.0 {
        return 0.0;
    }
    let h = [from.heading_rad.cos(), from.heading_rad.sin()];
    (dot(h, d) / n).clamp(-1.0, 1.0).acos()
}

/// Whether a track centred at `to_m` is ahead of `from` ([`AHEAD_DEG`]).
pub fn is_ahead(from: &OrientedBox<f32>, to_m: [f32; 2]) -> bool {
    relative_angle_rad(from, to_m) < AHEAD_DEG.to_radians()
}

/// Whether a track centred at `to_m` is behind `from` ([`BEHIND_DEG`]).
pub fn is_behind(from: &OrientedBox<f32>, to_m: [f32; 2]) -> bool {
    relative_angle_rad(from, to_m) > BEHIND_DEG.to_radians()
}

/// The kind of a collision of the ego with a track, in nuPlan's order of tests: the ego
/// standing, the track standing, the track behind, the ego's front edge on the track's box,
/// otherwise a side hit.
pub fn collision_type(ego: &Mover, track: &Mover) -> CollisionType {
    if ego.speed_mps <= STOPPED_SPEED_MPS {
        CollisionType::StoppedEgo
    } else if track.speed_mps <= STOPPED_SPEED_MPS {
        CollisionType::StoppedTrack
    } else if is_behind(&ego.body, track.body.centre_m) {
        CollisionType::ActiveRear
    } else {
        let [front_left, _, _, front_right] = ego.body.corners_m();
        if track.body.touches_segment(front_left, front_right) {
            CollisionType::ActiveFront
        } else {
            CollisionType::ActiveLateral
        }
    }
}

/// Whether a collision of `kind` is the ego's fault; `ego_off_lane`: the ego is in several
/// lanes at once or off the drivable area at that step.
pub fn is_at_fault(kind: CollisionType, ego_off_lane: bool) -> bool {
    match kind {
        CollisionType::ActiveFront | CollisionType::StoppedTrack => true,
        CollisionType::ActiveLateral => ego_off_lane,
        CollisionType::StoppedEgo | CollisionType::ActiveRear => false,
    }
}

/// nuPlan's classes of tracks for the at-fault multiplier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackClass {
    /// Pedestrians and cyclists (vulnerable road users).
    Vru,
    /// Vehicles.
    Vehicle,
    /// Anything else (nuPlan: cones, barriers, signs, generic objects).
    Object,
}

impl TrackClass {
    /// The class of a WOMD object type (unset and other types are objects).
    pub fn of(object_type: ObjectType) -> Self {
        match object_type {
            ObjectType::Pedestrian | ObjectType::Cyclist => TrackClass::Vru,
            ObjectType::Vehicle => TrackClass::Vehicle,
            _ => TrackClass::Object,
        }
    }

    /// At-fault collisions of this class tolerated before the multiplier reaches 0
    /// (`max_violation_threshold_vru: 0`, `_vehicle: 0`, `_object: 1`).
    pub fn max_violations(self) -> usize {
        match self {
            TrackClass::Vru | TrackClass::Vehicle => 0,
            TrackClass::Object => 1,
        }
    }
}

/// `no_ego_at_fault_collisions`: the product over the classes of
/// `max(0, 1 - n / (threshold + 1))` for the at-fault collisions' classes (1 without any), so
/// one at-fault hit of a vehicle or a VRU gives 0 and one of an object 0.5.
pub fn no_at_fault_collisions(at_fault: impl IntoIterator<Item = TrackClass>) -> f64 {
    let mut counts = [0usize; 3];
    for class in at_fault {
        counts[class as usize] += 1;
    }
    [TrackClass::Vru, TrackClass::Vehicle, TrackClass::Object]
        .into_iter()
        .map(|c| {
            let n = counts[c as usize] as f64;
            (1.0 - n / (c.max_violations() as f64 + 1.0)).max(0.0)
        })
        .product()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car(centre_m: [f32; 2], heading_rad: f32, speed_mps: f32) -> Mover {
        Mover {
            body: OrientedBox {
                centre_m,
                heading_rad,
                half_m: [2.25, 1.0],
            },
            speed_mps,
        }
    }

    #[test]
    fn collision_types_by_hand() {
        let ego = car([0.0, 0.0], 0.0, 10.0);
        // Nose into a car 4 m ahead (front edge at x = 2.25, its rear at 1.75): active front.
        let ahead = car([4.0, 0.0], 0.0, 5.0);
        assert_eq!(collision_type(&ego, &ahead), CollisionType::ActiveFront);
        // The same car standing: a stopped track, whatever the geometry.
        let standing = car([4.0, 0.0], 0.0, 0.0);
        assert_eq!(collision_type(&ego, &standing), CollisionType::StoppedTrack);
        // The ego standing: not its fault, even with the other standing too.
        let ego_stands = car([0.0, 0.0], 0.0, 0.04);
        assert_eq!(
            collision_type(&ego_stands, &standing),
            CollisionType::StoppedEgo
        );
        // Hit from behind: the track's centre 4 m back is 180 degrees off the heading.
        let behind = car([-4.0, 0.0], 0.0, 12.0);
        assert_eq!(collision_type(&ego, &behind), CollisionType::ActiveRear);
        // A car alongside, 1.9 m to the left and 1 m back: its centre is 117.8 degrees off
        // (atan2(1.9, -1)), not behind, and the ego's front edge (x = 2.25) misses its box
        // (x from -3.25 to 1.25): a side hit.
        let side = car([-1.0, 1.9], 0.0, 10.0);
        assert_eq!(collision_type(&ego, &side), CollisionType::ActiveLateral);
        assert!(!is_at_fault(CollisionType::ActiveLateral, false));
        assert!(is_at_fault(CollisionType::ActiveLateral, true));
        assert!(is_at_fault(CollisionType::ActiveFront, false));
        assert!(!is_at_fault(CollisionType::ActiveRear, true));
    }

    #[test]
    fn angles_by_hand() {
        let ego = car([0.0, 0.0], std::f32::consts::FRAC_PI_2, 1.0).body;
        // Heading +y: a point at (1, 1) is 45 degrees off, (0, 5) dead ahead, (0, -5) behind.
        let a = relative_angle_rad(&ego, [1.0, 1.0]);
        assert!((a - std::f32::consts::FRAC_PI_4).abs() < 1e-6, "{a}");
        assert!(is_ahead(&ego, [0.0, 5.0]) && !is_ahead(&ego, [1.0, 1.0]));
        assert!(is_behind(&ego, [0.0, -5.0]) && !is_behind(&ego, [1.0, 1.0]));
    }

    #[test]
    fn the_multiplier_per_class() {
        assert_eq!(no_at_fault_collisions([]), 1.0);
        assert_eq!(no_at_fault_collisions([TrackClass::Vehicle]), 0.0);
        assert_eq!(no_at_fault_collisions([TrackClass::Vru]), 0.0);
        // One object: 1 - 1/2; two objects: 0.
        assert_eq!(no_at_fault_collisions([TrackClass::Object]), 0.5);
        assert_eq!(no_at_fault_collisions([TrackClass::Object; 2]), 0.0);
        assert_eq!(TrackClass::of(ObjectType::Cyclist), TrackClass::Vru);
        assert_eq!(TrackClass::of(ObjectType::Other), TrackClass::Object);
    }
}
