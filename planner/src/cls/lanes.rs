//! Where the ego is on the road, from a case's map ([`CaseMap`]): on the drivable area or off
//! it, in one lane or across several, with the traffic or against it; and nuPlan's multipliers
//! built on that (`drivable_area_compliance`, `driving_direction_compliance`).
//!
//! WOMD maps give lane centres, not lane polygons, so a lane is the band within
//! [`LANE_HALF_WIDTH_M`] of its centre line; the drivable area is the union of the bands, with
//! nuPlan's 0.3 m tolerance. A case's map keeps only the elements nearest the pair within a
//! budget, so a pose is judged only where that budget is complete: within the map's coverage
//! (the distance of the farthest element kept when the budget is full, its radius otherwise)
//! of the pair's starting positions, less the reach of a lane band. Elsewhere, and without a
//! map or lanes, nothing is judged (every test passes), which is what "where the map has
//! lanes" means in the results.

use std::cell::RefCell;

use scenarios::case_map::{CaseMap, MapBudget};
use scenarios::geometry::{OrientedBox, PreparedSegment, dist, dist_cmp, dot};

/// Half a lane's width, m: US lanes are 12 ft (3.66 m) wide on freeways and arterials (FHWA,
/// "Lane Width", Mitigation Strategies for Design Exceptions); the synthetic maps' lanes are
/// 3.0 to 4.0 m wide.
pub const LANE_HALF_WIDTH_M: f32 = 1.83;
/// How far outside the drivable area a corner may be, m (`max_violation_threshold: 0.3`,
/// `drivable_area_compliance_statistics.yaml`).
pub const DRIVABLE_TOLERANCE_M: f32 = 0.3;
/// Driving against traffic for less than this is compliant, m
/// (`driving_direction_compliance_threshold: 2`).
pub const DIRECTION_COMPLIANCE_M: f64 = 2.0;
/// Against traffic for this or more gives 0, in between 0.5, m
/// (`driving_direction_violation_threshold: 6`).
pub const DIRECTION_VIOLATION_M: f64 = 6.0;
/// The window over which progress against traffic adds up, s (`time_horizon: 1`).
pub const DIRECTION_WINDOW_S: f64 = 1.0;

/// Side of a grid cell of the segment index, m.
const CELL_M: f32 = 2.0;
/// Cells of the fine grid per side of a cell (0.5 m cells), where a point is first looked up.
const FINE: usize = 4;
/// How far inside a band a fine cell must lie to answer for its points, m: far above the
/// float rounding of the cell's corners and the distances (some 1e-5 m at 100 m).
const FINE_MARGIN_M: f32 = 0.01;
/// A fine cell's state: judged (else nothing is known yet) ...
const FINE_JUDGED: u32 = 1 << 31;
/// ... inside one band widened by the tolerance: every point of it is on the drivable area.
const FINE_DRIVABLE: u32 = 1 << 30;
/// ... and the rest: 1 + the item whose band holds the whole cell (0: none).
const FINE_LANE: u32 = FINE_DRIVABLE - 1;

/// Most lanes one corner is looked up in (more are ignored: junctions hold a handful).
const MAX_HOLDING: usize = 8;

/// Where a footprint is on the road at one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EgoArea {
    /// The map covers it (the other flags are judged; all false otherwise).
    pub covered: bool,
    /// A corner lies more than [`DRIVABLE_TOLERANCE_M`] outside every lane band.
    pub off_road: bool,
    /// Its corners lie in more than one lane and no lane holds them all (PDM-Closed's
    /// `MULTIPLE_LANES`, `pdm_scorer.py`).
    pub multiple_lanes: bool,
    /// Its centre lies in no lane band that runs its way (within 90 degrees of its heading):
    /// against traffic, or off every lane (PDM-Closed's `ONCOMING_TRAFFIC`).
    pub oncoming: bool,
}

impl EgoArea {
    /// In several lanes or off the road: where nuPlan holds a side collision against the ego.
    pub fn off_lane(&self) -> bool {
        self.multiple_lanes || self.off_road
    }
}

/// Where a footprint is on the road at one step, but for the lanes its corners touch: the
/// flags [`EgoArea`] shares, judged by [`LaneArea::road`] at a fraction of the cost (a proposal
/// scorer reads them at every step, and whether it is in several lanes only at a collision).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Road {
    /// The map covers it (the other flags are judged; all false otherwise).
    pub covered: bool,
    /// [`EgoArea::off_road`].
    pub off_road: bool,
    /// [`EgoArea::oncoming`].
    pub oncoming: bool,
}

/// One lane segment.
#[derive(Debug, Clone, Copy)]
struct LaneSegment {
    a: [f32; 2],
    b: [f32; 2],
    /// The map feature it belongs to.
    feature: usize,
}

/// A lane segment as a cell holds it: prepared for distance queries, with its feature.
#[derive(Debug, Clone, Copy)]
struct CellSegment {
    segment: PreparedSegment<f32>,
    feature: usize,
}

/// The lanes of a case's map, indexed for point queries (see the module docs).
#[derive(Debug, Clone)]
pub struct LaneArea {
    /// Where each cell's segments start in `items` (row-major from `origin_m`; one more
    /// entry than cells).
    cell_start: Vec<u32>,
    /// The segments of every cell, cell after cell (a segment is copied into each cell its
    /// band reaches: the queries read memory in order).
    items: Vec<CellSegment>,
    origin_m: [f32; 2],
    columns: usize,
    rows: usize,
    /// What is known of each fine cell ([`FINE`] per side, row-major over the whole grid),
    /// judged the first time a point falls in it: whether one band widened by the tolerance
    /// holds all of it, and which band does ([`FINE_JUDGED`]).
    fine: RefCell<Vec<u32>>,
    /// The pair's starting positions, case frame, m.
    anchors_m: Vec<[f32; 2]>,
    /// The map is complete within this distance of an anchor, m.
    coverage_m: f32,
}

impl LaneArea {
    /// The lanes of `map`, kept within `budget` around `anchors_m` (the pair's positions the
    /// map was taken around, in the frame of `map`); `None` when it has no lane.
    pub fn new(map: &CaseMap, budget: &MapBudget, anchors_m: &[[f32; 2]]) -> Option<Self> {
        let segments: Vec<LaneSegment> = map
            .lanes()
            .flat_map(|e| {
                e.xy_m.windows(2).map(|w| LaneSegment {
                    a: w[0],
                    b: w[1],
                    feature: e.feature,
                })
            })
            .filter(|s| dist(s.a, s.b) > 0.0)
            .collect();
        if segments.is_empty() {
            return None;
        }
        let coverage_m = if map.elements.len() >= budget.elements {
            map.elements.last().map_or(0.0, |e| e.distance_m)
        } else {
            budget.radius_m
        };
        let reach = LANE_HALF_WIDTH_M + DRIVABLE_TOLERANCE_M;
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for s in &segments {
            for p in [s.a, s.b] {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k] - reach);
                    hi[k] = hi[k].max(p[k] + reach);
                }
            }
        }
        let columns = (((hi[0] - lo[0]) / CELL_M).ceil() as usize).max(1);
        let rows = (((hi[1] - lo[1]) / CELL_M).ceil() as usize).max(1);
        // The cells each segment's band reaches, in the segments' order.
        let reached = |s: &LaneSegment| {
            let c0 = ((s.a[0].min(s.b[0]) - reach - lo[0]) / CELL_M)
                .floor()
                .max(0.0) as usize;
            let c1 = ((s.a[0].max(s.b[0]) + reach - lo[0]) / CELL_M).floor() as usize;
            let r0 = ((s.a[1].min(s.b[1]) - reach - lo[1]) / CELL_M)
                .floor()
                .max(0.0) as usize;
            let r1 = ((s.a[1].max(s.b[1]) + reach - lo[1]) / CELL_M).floor() as usize;
            (r0..=r1.min(rows - 1))
                .flat_map(move |r| (c0..=c1.min(columns - 1)).map(move |c| r * columns + c))
        };
        // A counting sort: each cell's segments in the segments' order, without a vector per
        // cell.
        let mut cell_start = vec![0u32; columns * rows + 1];
        for s in &segments {
            for cell in reached(s) {
                cell_start[cell + 1] += 1;
            }
        }
        for i in 0..columns * rows {
            cell_start[i + 1] += cell_start[i];
        }
        let mut filled: Vec<u32> = cell_start[..columns * rows].to_vec();
        let placeholder = CellSegment {
            segment: PreparedSegment::new(segments[0].a, segments[0].b),
            feature: segments[0].feature,
        };
        let mut items = vec![placeholder; cell_start[columns * rows] as usize];
        for s in &segments {
            let prepared = CellSegment {
                segment: PreparedSegment::new(s.a, s.b),
                feature: s.feature,
            };
            for cell in reached(s) {
                items[filled[cell] as usize] = prepared;
                filled[cell] += 1;
            }
        }
        Some(Self {
            cell_start,
            items,
            origin_m: lo,
            columns,
            rows,
            fine: RefCell::new(vec![0; columns * rows * FINE * FINE]),
            anchors_m: anchors_m.to_vec(),
            coverage_m,
        })
    }

    /// The segments near `p` (those whose band, widened by the tolerance, may hold it).
    fn near(&self, p: [f32; 2]) -> &[CellSegment] {
        self.located(p).map_or(&[], |(i, _)| self.cell_items(i))
    }

    /// The segments of cell `i`.
    fn cell_items(&self, i: usize) -> &[CellSegment] {
        &self.items[self.cell_start[i] as usize..self.cell_start[i + 1] as usize]
    }

    /// The cell and fine cell of `p` (`None` off the grid). The fine index scales the same
    /// offset by a power of two, exactly, so the fine cell lies in the cell.
    fn located(&self, p: [f32; 2]) -> Option<(usize, usize)> {
        let x = p[0] - self.origin_m[0];
        let y = p[1] - self.origin_m[1];
        if x < 0.0 || y < 0.0 {
            return None;
        }
        // Not below 0, a cast is the floor (NaN casts to 0, as its floor does); the cell is
        // the fine cell's floor divided by FINE, exactly (floor(floor(z) / n) = floor(z / n)).
        let fine_m = CELL_M / FINE as f32;
        let (fc, fr) = ((x / fine_m) as usize, (y / fine_m) as usize);
        let (c, r) = (fc / FINE, fr / FINE);
        if c >= self.columns || r >= self.rows {
            return None;
        }
        Some((r * self.columns + c, fr * self.columns * FINE + fc))
    }

    /// What is known of fine cell `f` of cell `i` ([`FINE_JUDGED`]), judged now if it is not
    /// yet: a band holds the whole cell when it holds its four corners (a band of one segment
    /// is convex), [`FINE_MARGIN_M`] inside.
    fn fine_cell(&self, i: usize, f: usize) -> u32 {
        let known = self.fine.borrow()[f];
        if known & FINE_JUDGED != 0 {
            return known;
        }
        let fine_m = CELL_M / FINE as f32;
        let width = self.columns * FINE;
        let (x0, y0) = ((f % width) as f32 * fine_m, (f / width) as f32 * fine_m);
        let corners = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]].map(|[u, v]| {
            [
                self.origin_m[0] + x0 + u * fine_m,
                self.origin_m[1] + y0 + v * fine_m,
            ]
        });
        let holds = |s: &CellSegment, r: f32| {
            let r2 = (r - FINE_MARGIN_M).powi(2);
            corners.iter().all(|&p| s.segment.distance2(p) <= r2)
        };
        let items = self.cell_items(i);
        let drivable = items
            .iter()
            .any(|s| holds(s, LANE_HALF_WIDTH_M + DRIVABLE_TOLERANCE_M));
        let lane = items
            .iter()
            .position(|s| holds(s, LANE_HALF_WIDTH_M))
            .and_then(|k| u32::try_from(k + 1).ok())
            .filter(|&k| k <= FINE_LANE)
            .unwrap_or(0);
        let state = FINE_JUDGED | if drivable { FINE_DRIVABLE } else { 0 } | lane;
        self.fine.borrow_mut()[f] = state;
        state
    }

    /// Whether the map covers a footprint of bounding radius `radius_m` centred at `p`.
    pub fn covers(&self, p: [f32; 2], radius_m: f32) -> bool {
        let margin = LANE_HALF_WIDTH_M + DRIVABLE_TOLERANCE_M + radius_m;
        let reach = self.coverage_m - margin;
        self.anchors_m.iter().any(|&a| {
            matches!(
                dist_cmp(a, p, reach),
                Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
            )
        })
    }

    /// Whether a corner at `p` lies within [`DRIVABLE_TOLERANCE_M`] of some lane band: at once
    /// where its fine cell lies in one, else from the cell's segments.
    fn drivable_at(&self, p: [f32; 2]) -> bool {
        let Some((i, f)) = self.located(p) else {
            return false;
        };
        if self.fine_cell(i, f) & FINE_DRIVABLE != 0 {
            return true;
        }
        let drivable2 = (LANE_HALF_WIDTH_M + DRIVABLE_TOLERANCE_M).powi(2);
        self.cell_items(i)
            .iter()
            .any(|s| s.segment.distance2(p) <= drivable2)
    }

    /// Whether `body`'s centre lies in a lane band that runs its way (`heading`: its heading's
    /// cosine and sine): at once where the band that holds its fine cell does, else from the
    /// cell's segments.
    fn with_traffic(&self, body: &OrientedBox<f32>, heading: [f32; 2]) -> bool {
        let Some((i, f)) = self.located(body.centre_m) else {
            return false;
        };
        let half2 = LANE_HALF_WIDTH_M * LANE_HALF_WIDTH_M;
        let items = self.cell_items(i);
        let lane = self.fine_cell(i, f) & FINE_LANE;
        if lane > 0 && dot(items[lane as usize - 1].segment.direction(), heading) > 0.0 {
            return true;
        }
        items.iter().any(|s| {
            s.segment.distance2(body.centre_m) <= half2 && dot(s.segment.direction(), heading) > 0.0
        })
    }

    /// Whether the corners lie in more than one lane and no lane holds them all
    /// ([`EgoArea::multiple_lanes`]).
    fn multiple_lanes(&self, corners: &[[f32; 2]; 4]) -> bool {
        let half2 = LANE_HALF_WIDTH_M * LANE_HALF_WIDTH_M;
        // Per corner: the features whose band holds it.
        let mut holding = [[0usize; MAX_HOLDING]; 4];
        let mut held = [0usize; 4];
        for (k, &p) in corners.iter().enumerate() {
            for s in self.near(p) {
                let h = &mut holding[k][..held[k]];
                if s.segment.distance2(p) <= half2
                    && !h.contains(&s.feature)
                    && held[k] < MAX_HOLDING
                {
                    holding[k][held[k]] = s.feature;
                    held[k] += 1;
                }
            }
        }
        let holds = |k: usize, f: usize| holding[k][..held[k]].contains(&f);
        let mut touched = [0usize; 4 * MAX_HOLDING];
        let mut n = 0;
        for k in 0..4 {
            for &f in &holding[k][..held[k]] {
                if !touched[..n].contains(&f) {
                    touched[n] = f;
                    n += 1;
                }
            }
        }
        let all_in_one = touched[..n].iter().any(|&f| (0..4).all(|k| holds(k, f)));
        n > 1 && !all_in_one
    }

    /// Where `body` is, but for the lanes its corners touch ([`Road`]): what a scorer reads at
    /// every step, each test stopping at the first lane that answers it.
    pub fn road(&self, body: &OrientedBox<f32>) -> Road {
        let heading = [body.heading_rad.cos(), body.heading_rad.sin()];
        self.road_along(body, heading, body.radius_m())
    }

    /// [`LaneArea::road`] from what a caller already has: `heading`, the body's heading's
    /// cosine and sine, and `radius_m`, its [`OrientedBox::radius_m`].
    pub fn road_along(&self, body: &OrientedBox<f32>, heading: [f32; 2], radius_m: f32) -> Road {
        if !self.covers(body.centre_m, radius_m) {
            return Road::default();
        }
        Road {
            covered: true,
            off_road: !body
                .corners_along(heading)
                .iter()
                .all(|&p| self.drivable_at(p)),
            oncoming: !self.with_traffic(body, heading),
        }
    }

    /// [`EgoArea::off_lane`] of `body`, the lanes its corners touch looked up only when it is
    /// on the road.
    pub fn off_lane(&self, body: &OrientedBox<f32>) -> bool {
        if !self.covers(body.centre_m, body.radius_m()) {
            return false;
        }
        let corners = body.corners_m();
        !corners.iter().all(|&p| self.drivable_at(p)) || self.multiple_lanes(&corners)
    }

    /// Where `body` is (see [`EgoArea`]).
    pub fn area(&self, body: &OrientedBox<f32>) -> EgoArea {
        let road = self.road(body);
        EgoArea {
            covered: road.covered,
            off_road: road.off_road,
            multiple_lanes: road.covered && self.multiple_lanes(&body.corners_m()),
            oncoming: road.oncoming,
        }
    }
}

/// `driving_direction_compliance` of a rollout or proposal: the largest progress against
/// traffic (`oncoming_m`: each step's distance driven where the ego was
/// [`EgoArea::oncoming`], 0 elsewhere) over any `window_steps` consecutive steps
/// ([`DIRECTION_WINDOW_S`]): under 2 m gives 1, under 6 m 0.5, otherwise 0.
pub fn driving_direction(oncoming_m: &[f64], window_steps: usize) -> f64 {
    let w = window_steps.max(1);
    let worst = if oncoming_m.len() <= w {
        oncoming_m.iter().sum::<f64>()
    } else {
        oncoming_m
            .windows(w)
            .map(|x| x.iter().sum::<f64>())
            .fold(0.0, f64::max)
    };
    if worst < DIRECTION_COMPLIANCE_M {
        1.0
    } else if worst < DIRECTION_VIOLATION_M {
        0.5
    } else {
        0.0
    }
}

/// `drivable_area_compliance`: 0 when the ego was off the road at any step, else 1.
pub fn drivable_area(areas: &[EgoArea]) -> f64 {
    if areas.iter().any(|a| a.off_road) {
        0.0
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenarios::case_map::{MapElement, MapElementKind};

    /// Two lanes along x, centres at y = 0 (eastbound) and y = 3.66 (westbound), 100 m long,
    /// one element each (the budget's 64 elements are not reached: coverage is its 80 m).
    fn two_lanes() -> LaneArea {
        LaneArea::new(&two_lane_map(), &MapBudget::default(), &[[0.0, 0.0]]).unwrap()
    }

    fn two_lane_map() -> CaseMap {
        let lane = |feature: usize, y: f32, east: bool| MapElement {
            kind: MapElementKind::Lane,
            feature,
            xy_m: (0..=100)
                .map(|i| {
                    let x = if east {
                        i as f32 - 50.0
                    } else {
                        50.0 - i as f32
                    };
                    [x, y]
                })
                .collect(),
            distance_m: 0.0,
        };
        CaseMap {
            elements: vec![lane(0, 0.0, true), lane(1, 3.66, false)],
            map_lanes: 2,
        }
    }

    /// [`LaneArea::area`] of a covered `body` by brute force: every segment of `map`, no grid.
    fn brute_area(map: &CaseMap, body: &OrientedBox<f32>) -> EgoArea {
        let segments: Vec<(PreparedSegment<f32>, usize)> = map
            .lanes()
            .flat_map(|e| {
                e.xy_m
                    .windows(2)
                    .map(|w| (PreparedSegment::new(w[0], w[1]), e.feature))
            })
            .collect();
        let half2 = LANE_HALF_WIDTH_M * LANE_HALF_WIDTH_M;
        let drivable2 = (LANE_HALF_WIDTH_M + DRIVABLE_TOLERANCE_M).powi(2);
        let corners = body.corners_m();
        let holding: Vec<Vec<usize>> = corners
            .iter()
            .map(|&p| {
                let mut h: Vec<usize> = segments
                    .iter()
                    .filter(|(s, _)| s.distance2(p) <= half2)
                    .map(|&(_, f)| f)
                    .collect();
                h.dedup();
                h
            })
            .collect();
        let mut touched: Vec<usize> = holding.iter().flatten().copied().collect();
        touched.sort_unstable();
        touched.dedup();
        let all_in_one = touched
            .iter()
            .any(|f| holding.iter().all(|h| h.contains(f)));
        let heading = [body.heading_rad.cos(), body.heading_rad.sin()];
        EgoArea {
            covered: true,
            off_road: corners
                .iter()
                .any(|&p| segments.iter().all(|(s, _)| s.distance2(p) > drivable2)),
            multiple_lanes: touched.len() > 1 && !all_in_one,
            oncoming: !segments.iter().any(|(s, _)| {
                s.distance2(body.centre_m) <= half2 && dot(s.direction(), heading) > 0.0
            }),
        }
    }

    fn car(centre_m: [f32; 2], heading_rad: f32) -> OrientedBox<f32> {
        OrientedBox {
            centre_m,
            heading_rad,
            half_m: [2.25, 1.0],
        }
    }

    #[test]
    fn areas_by_hand() {
        let lanes = two_lanes();
        // Centred in the eastbound lane, heading east: in one lane, with traffic.
        let a = lanes.area(&car([0.0, 0.0], 0.0));
        assert_eq!(
            a,
            EgoArea {
                covered: true,
                ..EgoArea::default()
            }
        );
        // Heading west in the eastbound lane: against traffic.
        assert!(lanes.area(&car([0.0, 0.0], std::f32::consts::PI)).oncoming);
        // 1 m left of the eastbound centre: the left corners (y = 2) are 1.66 m from the
        // westbound centre, inside its band, and 2 m from the eastbound one, outside it, so
        // two lanes hold its corners and none holds all four.
        let a = lanes.area(&car([0.0, 1.0], 0.0));
        assert!(a.multiple_lanes && !a.off_road && !a.oncoming, "{a:?}");
        // 1 m to the right: the right corners (y = -2) are 2 m from the eastbound centre,
        // within its band plus the 0.3 m tolerance (2.13 m): on the road, one lane touched.
        let a = lanes.area(&car([0.0, -1.0], 0.0));
        assert!(!a.off_road && !a.multiple_lanes, "{a:?}");
        // 1.5 m to the right: the corners at y = -2.5 are beyond 2.13 m: off the road.
        assert!(lanes.area(&car([0.0, -1.5], 0.0)).off_road);
        // 78 m out the map's 80 m coverage no longer reaches (margin 1.83 + 0.3 + 2.46 m).
        assert!(!lanes.area(&car([78.0, 0.0], 0.0)).covered);
    }

    #[test]
    fn the_indexed_and_cheap_flags_are_a_brute_force_scan() {
        // The ego's box over a grid across both lanes and past their ends and the coverage,
        // in eight headings, twice (the second pass reads the fine cells judged by the
        // first): area is what a scan of every segment finds, and road and off_lane say what
        // area says. The grid's 0.37 m steps put corners on every side of the bands' edges.
        let (map, lanes) = (two_lane_map(), two_lanes());
        for pass in 0..2 {
            for i in 0..=60 {
                for j in 0..=30 {
                    for k in 0..8 {
                        let centre = [-55.0 + 0.37 * i as f32 * 5.0, -4.0 + 0.37 * j as f32];
                        let body = car(centre, k as f32 * std::f32::consts::FRAC_PI_4);
                        let a = lanes.area(&body);
                        if a.covered {
                            assert_eq!(a, brute_area(&map, &body), "{pass} {body:?}");
                        }
                        let road = lanes.road(&body);
                        let flags = (a.covered, a.off_road, a.oncoming);
                        assert_eq!((road.covered, road.off_road, road.oncoming), flags);
                        assert_eq!(lanes.off_lane(&body), a.off_lane(), "{pass} {body:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn direction_and_drivable_multipliers() {
        // 10 steps of 0.1 s: 1.5 m against traffic in a 1 s window is compliant, 3 m half, 7 m
        // none.
        let window = 10;
        let mut d = vec![0.0; 40];
        d[5..20].iter_mut().for_each(|x| *x = 0.1);
        assert_eq!(driving_direction(&d, window), 1.0);
        d[5..20].iter_mut().for_each(|x| *x = 0.3);
        assert_eq!(driving_direction(&d, window), 0.5);
        d[5..20].iter_mut().for_each(|x| *x = 0.7);
        assert_eq!(driving_direction(&d, window), 0.0);
        let on = EgoArea::default();
        let off = EgoArea {
            off_road: true,
            ..on
        };
        assert_eq!(drivable_area(&[on, on]), 1.0);
        assert_eq!(drivable_area(&[on, off]), 0.0);
    }
}
