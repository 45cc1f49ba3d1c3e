//! The road map around a case, in the case frame and in a fixed budget: the pieces of lane
//! centres, road lines, road edges and crosswalks nearest the pair, each resampled at a fixed
//! spacing into at most a fixed number of points (VectorNet's vectorised map, Gao et al. 2020).
//! A learned model gets a bounded input from it; a planner, the lanes it may drive.
//!
//! Cases do not carry it unless asked for ([`crate::case::Case::map`]): the full maps of a
//! 50,000-case set take about 800 MB, the budget below about 10 KB per case.

use crate::geometry::{add, dist};
use crate::model::{LaneType, MapFeatureKind, Point3, RoadMap};
use crate::path::Polyline;

/// What a map element is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum MapElementKind {
    /// A lane centre that vehicles drive (freeway, surface street or of unknown type).
    Lane,
    /// A bike lane's centre.
    BikeLane,
    /// A painted line (lane or edge marking).
    RoadLine,
    /// A road boundary (curb, median): the edge of the drivable area.
    RoadEdge,
    /// A crosswalk's outline.
    Crosswalk,
}

impl MapElementKind {
    /// Every kind, in declaration order (a model's one-hot order).
    pub const ALL: [MapElementKind; 5] = [
        MapElementKind::Lane,
        MapElementKind::BikeLane,
        MapElementKind::RoadLine,
        MapElementKind::RoadEdge,
        MapElementKind::Crosswalk,
    ];
}

/// One piece of a map feature, case frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MapElement {
    /// What it is.
    pub kind: MapElementKind,
    /// Index of the feature it comes from in [`RoadMap::features`].
    pub feature: usize,
    /// Points along it, in the feature's direction (a lane's direction of travel), spaced
    /// [`MapBudget::spacing_m`] apart (the last piece of a feature may be shorter), m.
    pub xy_m: Vec<[f32; 2]>,
    /// Closest distance of its points to the case's anchors (the pair's current positions), m.
    pub distance_m: f32,
}

/// How much of the map a case keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapBudget {
    /// Most elements kept, nearest first.
    pub elements: usize,
    /// Most points per element (a feature longer than that is cut into several elements).
    pub points: usize,
    /// Spacing of the points along each feature, m.
    pub spacing_m: f32,
    /// Elements whose closest point is farther than this from every anchor are dropped, m.
    pub radius_m: f32,
}

impl Default for MapBudget {
    /// 64 elements of 20 points 1 m apart (19 m pieces), within 80 m of the pair: about the
    /// map budgets of VectorNet and MTR, and 8 s of travel at 10 m/s.
    fn default() -> Self {
        Self {
            elements: 64,
            points: 20,
            spacing_m: 1.0,
            radius_m: 80.0,
        }
    }
}

/// The map around one case.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CaseMap {
    /// The kept elements, nearest first (ties: feature order, then along the feature).
    pub elements: Vec<MapElement>,
    /// Vehicle-lane features in the whole road map the elements were cut from, in range or not
    /// (0: a map without lanes, which a model can tell from one whose lanes are out of range).
    pub map_lanes: usize,
}

impl CaseMap {
    /// The elements of `map` nearest to `anchors_m` (case frame, m) within `budget`; the case
    /// frame's origin is `origin_m` in the world. Features with fewer than two distinct points
    /// (a stop sign, a degenerate line) are left out.
    pub fn near(
        map: &RoadMap,
        origin_m: [f64; 2],
        anchors_m: &[[f32; 2]],
        budget: &MapBudget,
    ) -> Self {
        let mut elements = Vec::new();
        let mut map_lanes = 0;
        for (feature, f) in map.features.iter().enumerate() {
            let Some((kind, points, closed)) = element_geometry(&f.kind) else {
                continue;
            };
            map_lanes += usize::from(kind == MapElementKind::Lane);
            let to_case = |p: &Point3| [(p[0] - origin_m[0]) as f32, (p[1] - origin_m[1]) as f32];
            let mut local: Vec<[f32; 2]> = points.iter().map(to_case).collect();
            if closed {
                local.extend(points.first().map(to_case));
            }
            pieces(kind, feature, &local, anchors_m, budget, &mut elements);
        }
        elements.sort_by(|a, b| {
            a.distance_m
                .total_cmp(&b.distance_m)
                .then(a.feature.cmp(&b.feature))
        });
        elements.truncate(budget.elements);
        Self {
            elements,
            map_lanes,
        }
    }

    /// The same map in a frame whose origin moved by `-shift_m`: every point plus `shift_m`
    /// (a view re-centred on the pair, as the closed loop's views are; distances to the
    /// anchors are kept as they were measured).
    pub fn shifted(&self, shift_m: [f32; 2]) -> Self {
        Self {
            elements: self
                .elements
                .iter()
                .map(|e| MapElement {
                    xy_m: e.xy_m.iter().map(|&p| add(p, shift_m)).collect(),
                    ..e.clone()
                })
                .collect(),
            map_lanes: self.map_lanes,
        }
    }

    /// The lane elements (vehicle lanes only).
    pub fn lanes(&self) -> impl Iterator<Item = &MapElement> {
        self.elements
            .iter()
            .filter(|e| e.kind == MapElementKind::Lane)
    }
}

/// The kind, points and closedness of a feature that becomes elements; `None` for the others.
fn element_geometry(kind: &MapFeatureKind) -> Option<(MapElementKind, &[Point3], bool)> {
    Some(match kind {
        MapFeatureKind::Lane(lane) => {
            let kind = match lane.lane_type {
                LaneType::BikeLane => MapElementKind::BikeLane,
                _ => MapElementKind::Lane,
            };
            (kind, lane.polyline_m.as_slice(), false)
        }
        MapFeatureKind::RoadLine { polyline_m, .. } => {
            (MapElementKind::RoadLine, polyline_m.as_slice(), false)
        }
        MapFeatureKind::RoadEdge { polyline_m, .. } => {
            (MapElementKind::RoadEdge, polyline_m.as_slice(), false)
        }
        MapFeatureKind::Crosswalk { polygon_m } => {
            (MapElementKind::Crosswalk, polygon_m.as_slice(), true)
        }
        MapFeatureKind::StopSign { .. }
        | MapFeatureKind::SpeedBump { .. }
        | MapFeatureKind::Driveway { .. } => return None,
    })
}

/// Cuts a feature's polyline (case frame) into elements of at most `budget.points` points
/// spaced `budget.spacing_m` apart (consecutive pieces share their end point), keeping those
/// within `budget.radius_m` of an anchor.
fn pieces(
    kind: MapElementKind,
    feature: usize,
    points: &[[f32; 2]],
    anchors_m: &[[f32; 2]],
    budget: &MapBudget,
    out: &mut Vec<MapElement>,
) {
    let Some(line) = Polyline::new(points.iter().copied()) else {
        return;
    };
    let length_m = line.length_m();
    let positive = |v: f32| v.is_finite() && v > 0.0;
    if !positive(length_m) || budget.points < 2 || !positive(budget.spacing_m) {
        return;
    }
    let steps = (length_m / budget.spacing_m).ceil() as usize;
    let arcs: Vec<f32> = (0..=steps)
        .map(|i| (i as f32 * budget.spacing_m).min(length_m))
        .collect();
    let resampled = line.points_along(&arcs);
    let stride = budget.points - 1;
    let mut start = 0;
    while start + 1 < resampled.len() {
        let end = (start + budget.points).min(resampled.len());
        let xy_m = resampled[start..end].to_vec();
        let distance_m = xy_m
            .iter()
            .flat_map(|p| anchors_m.iter().map(move |a| dist(*p, *a)))
            .fold(f32::INFINITY, f32::min);
        if distance_m <= budget.radius_m {
            out.push(MapElement {
                kind,
                feature,
                xy_m,
                distance_m,
            });
        }
        start += stride;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{LaneCenter, MapFeature};

    fn point(x_m: f64, y_m: f64) -> Point3 {
        [x_m, y_m, 0.0]
    }

    fn lane(id: i64, points: &[(f64, f64)]) -> MapFeature {
        MapFeature {
            id,
            kind: MapFeatureKind::Lane(LaneCenter {
                polyline_m: points.iter().map(|&(x, y)| point(x, y)).collect(),
                ..LaneCenter::default()
            }),
        }
    }

    #[test]
    fn features_are_cut_into_pieces_and_kept_nearest_first() {
        // A 50 m lane along y = 0 from x = 100 (world), a 10 m lane along y = 30, and a stop
        // sign. The case frame's origin is (100, 0) and the anchor its origin.
        let map = RoadMap {
            features: vec![
                lane(1, &[(100.0, 0.0), (150.0, 0.0)]),
                lane(2, &[(100.0, 30.0), (110.0, 30.0)]),
                MapFeature {
                    id: 3,
                    kind: MapFeatureKind::StopSign {
                        lanes: vec![1],
                        position_m: point(100.0, 2.0),
                    },
                },
            ],
        };
        let budget = MapBudget {
            elements: 3,
            points: 20,
            spacing_m: 1.0,
            radius_m: 40.0,
        };
        let m = CaseMap::near(&map, [100.0, 0.0], &[[0.0, 0.0]], &budget);
        // Lane 1: 51 points 1 m apart, cut every 19 m: x 0..=19, 19..=38, 38..=50 (13
        // points), at 0, 19 and 38 m from the anchor; lane 2 is 30 m away. The budget of 3
        // keeps lane 1's two nearest pieces and lane 2; the stop sign is no element.
        let got: Vec<(usize, usize, f32)> = m
            .elements
            .iter()
            .map(|e| (e.feature, e.xy_m.len(), e.distance_m))
            .collect();
        assert_eq!(got, [(0, 20, 0.0), (0, 20, 19.0), (1, 11, 30.0)]);
        assert_eq!(m.elements[1].xy_m[0], [19.0, 0.0]);
        assert_eq!(m.elements[1].xy_m[19], [38.0, 0.0]);
        assert_eq!(m.lanes().count(), 3);
        assert_eq!(m.map_lanes, 2, "two lane features, whatever was kept");
        // A radius of 25 m drops lane 2 and the far piece.
        let near = CaseMap::near(
            &map,
            [100.0, 0.0],
            &[[0.0, 0.0]],
            &MapBudget {
                radius_m: 25.0,
                elements: 64,
                ..budget
            },
        );
        assert_eq!(near.elements.len(), 2);
    }

    #[test]
    fn crosswalks_are_closed_and_degenerate_lines_dropped() {
        let map = RoadMap {
            features: vec![
                MapFeature {
                    id: 1,
                    kind: MapFeatureKind::Crosswalk {
                        polygon_m: vec![
                            point(0.0, 0.0),
                            point(4.0, 0.0),
                            point(4.0, 3.0),
                            point(0.0, 3.0),
                        ],
                    },
                },
                lane(2, &[(5.0, 5.0), (5.0, 5.0)]),
            ],
        };
        let m = CaseMap::near(&map, [0.0, 0.0], &[[0.0, 0.0]], &MapBudget::default());
        // The outline 4 + 3 + 4 + 3 = 14 m, closed: 15 points 1 m apart, back at the start.
        assert_eq!(m.elements.len(), 1);
        let e = &m.elements[0];
        assert_eq!(e.kind, MapElementKind::Crosswalk);
        // The degenerate lane is still a lane of the map, though no element.
        assert_eq!((m.lanes().count(), m.map_lanes), (0, 1));
        assert_eq!(e.xy_m.len(), 15);
        assert_eq!(e.xy_m[14], [0.0, 0.0]);
    }
}
