//! Background traffic: extra vehicles on lanes that stay clear of the pair's routes, placed
//! where they overlap nobody at step 0, driving with the IDM behind each other.

use rand::Rng;

use crate::model::ObjectType;

use super::driver::{Driver, cap_at, uniform};
use super::encounter::Agent;
use super::geometry::{OrientedBox, boxes_overlap, polylines_apart, xy};
use super::route::Route;
use super::tracks::sample_size;

/// Least distance between a background route and the pair's routes, m: two 2.2 m wide cars on
/// lanes this far apart keep 0.6 m between them.
const CLEAR_M: f64 = 2.8;

/// Room kept around every box when placing a background vehicle, m.
const PLACE_ROOM_M: f64 = 1.0;

/// Tries to place each background vehicle.
const PLACE_TRIES: usize = 20;

/// Desired speeds of background vehicles, m/s.
const SPEED_MPS: (f64, f64) = (5.0, 13.0);

/// True when `route` shares no lane with the pair's routes and stays [`CLEAR_M`] from them.
pub(crate) fn clear_of(route: &Route, pair: &[Route; 2]) -> bool {
    pair.iter().all(|r| {
        r.lane_ids().all(|id| route.lane_ids().all(|own| own != id))
            && polylines_apart(&route.points, &r.points, CLEAR_M)
    })
}

/// One placed background vehicle.
#[derive(Debug, Clone)]
pub(crate) struct Placed<'a> {
    /// The vehicle on its route.
    pub(crate) agent: Agent<'a>,
    /// Box height, m.
    pub(crate) height_m: f64,
    /// Start arc length and speed, m and m/s.
    pub(crate) start: (f64, f64),
}

/// The box of an agent of `size_m` at arc length `s_m` on `route`, grown by `room_m`.
pub(crate) fn box_at(route: &Route, s_m: f64, size_m: [f64; 2], room_m: f64) -> OrientedBox {
    OrientedBox {
        center_m: xy(&route.position(s_m)),
        heading_rad: route.heading(s_m),
        half_length_m: 0.5 * size_m[0] + room_m,
        half_width_m: 0.5 * size_m[1] + room_m,
    }
}

/// Places up to `count` vehicles on `routes` so that their boxes (and `taken`) keep
/// [`PLACE_ROOM_M`] apart at step 0; fewer when the map has no room.
pub(crate) fn place<'a>(
    count: usize,
    routes: &'a [Route],
    taken: &mut Vec<OrientedBox>,
    rng: &mut impl Rng,
) -> Vec<Placed<'a>> {
    let mut placed = Vec::with_capacity(count);
    if routes.is_empty() {
        return placed;
    }
    for _ in 0..count {
        let driver = Driver::sample(ObjectType::Vehicle, SPEED_MPS, rng);
        let size_m = sample_size(ObjectType::Vehicle, rng);
        for _ in 0..PLACE_TRIES {
            let route = &routes[rng.random_range(0..routes.len())];
            let (lo, hi) = (0.5 * size_m[0] + 1.0, route.len_m - 0.5 * size_m[0] - 5.0);
            if hi <= lo {
                continue;
            }
            let s = uniform(rng, lo, hi);
            let b = box_at(route, s, [size_m[0], size_m[1]], PLACE_ROOM_M);
            if taken.iter().any(|t| boxes_overlap(t, &b)) {
                continue;
            }
            taken.push(b);
            let agent = Agent::new(route, driver, ObjectType::Vehicle, [size_m[0], size_m[1]]);
            let v = uniform(rng, 0.0, 1.0) * cap_at(&agent.caps, s);
            placed.push(Placed {
                agent,
                height_m: size_m[2],
                start: (s, v),
            });
            break;
        }
    }
    placed
}
