//! Oriented boxes (an agent's footprint): overlap, distance and time to collision, through
//! parry2d.

use parry2d::math::{Pose, Vector};
use parry2d::query::{ShapeCastOptions, cast_shapes, contact, distance, intersection_test};
use parry2d::shape::{Cuboid, Segment};

use super::float::Real;
use super::vector::{Vec2, dist, squares_cmp, sub};

/// A rectangle turned by its heading: an agent's footprint, m and rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientedBox<F> {
    /// Centre, m.
    pub centre_m: Vec2<F>,
    /// Heading of the long side, rad.
    pub heading_rad: F,
    /// Half length (along the heading) and half width, m.
    pub half_m: [F; 2],
}

impl<F: Real> OrientedBox<F> {
    /// Radius of the bounding circle, m.
    pub fn radius_m(&self) -> F {
        self.half_m[0].hypot(self.half_m[1])
    }

    /// Distance between the centres, m.
    pub fn centre_distance_m(&self, other: &Self) -> F {
        dist(self.centre_m, other.centre_m)
    }

    /// The box as parry2d sees it, around `origin_m` (see [`Real::parry_origin`]).
    fn parry(&self, origin_m: Vec2<F>) -> (Pose, Cuboid) {
        let c = sub(self.centre_m, origin_m);
        (
            Pose::new(
                Vector::new(c[0].to_f32(), c[1].to_f32()),
                self.heading_rad.to_f32(),
            ),
            Cuboid::new(Vector::new(
                self.half_m[0].to_f32(),
                self.half_m[1].to_f32(),
            )),
        )
    }

    /// Both boxes as parry2d sees them, around the origin that `F` asks for.
    fn parry_pair(&self, other: &Self) -> ((Pose, Cuboid), (Pose, Cuboid)) {
        let origin_m = F::parry_origin(self.centre_m);
        (self.parry(origin_m), other.parry(origin_m))
    }

    /// Whether the bounding circles are apart, `centre_distance_m > radius_m + radius_m`: the
    /// same answer, from the squares and square roots where they decide it
    /// ([`super::vector::squares_cmp`]; `hypot` costs more than the test saves otherwise).
    fn circles_apart(&self, other: &Self) -> bool {
        let root = |h: [F; 2]| (h[0] * h[0] + h[1] * h[1]).sqrt();
        let d = sub(self.centre_m, other.centre_m);
        let radii = root(self.half_m) + root(other.half_m);
        match squares_cmp(d[0] * d[0] + d[1] * d[1], radii) {
            Some(order) => order == std::cmp::Ordering::Greater,
            None => self.centre_distance_m(other) > self.radius_m() + other.radius_m(),
        }
    }

    /// Whether the two boxes overlap (touching counts): bounding circles first (most pairs are
    /// far apart), then parry2d's intersection test.
    pub fn overlaps(&self, other: &Self) -> bool {
        if self.circles_apart(other) {
            return false;
        }
        let ((pa, sa), (pb, sb)) = self.parry_pair(other);
        intersection_test(&pa, &sa, &pb, &sb).is_ok_and(|r| r.intersecting)
    }

    /// The distance between the two boxes, m (0 when they overlap).
    pub fn distance_m(&self, other: &Self) -> F {
        let ((pa, sa), (pb, sb)) = self.parry_pair(other);
        F::from_f32(distance(&pa, &sa, &pb, &sb).map_or(0.0, |d| d.distance.max(0.0)))
    }

    /// The signed distance between the two boxes, m: the gap between them when they are apart,
    /// minus the depth of their penetration when they overlap (0 when they just touch), so it
    /// is `<= 0` exactly when [`OrientedBox::overlaps`] holds (a gap that parry2d rounds to 0
    /// without an overlap is reported as the smallest positive f32).
    pub fn signed_distance_m(&self, other: &Self) -> F {
        if !self.overlaps(other) {
            let d = self.distance_m(other).to_f32();
            return F::from_f32(if d > 0.0 { d } else { f32::MIN_POSITIVE });
        }
        let ((pa, sa), (pb, sb)) = self.parry_pair(other);
        let depth = contact(&pa, &sa, &pb, &sb, 0.0)
            .ok()
            .flatten()
            .map_or(0.0, |c| c.dist.min(0.0));
        F::from_f32(depth)
    }

    /// The corners, counter-clockwise from the front left (front left, rear left, rear right,
    /// front right), m.
    pub fn corners_m(&self) -> [Vec2<F>; 4] {
        self.corners_along([self.heading_rad.cos(), self.heading_rad.sin()])
    }

    /// [`OrientedBox::corners_m`] from `direction_m`, the heading's cosine and sine (for a
    /// caller that needs them too).
    pub fn corners_along(&self, direction_m: Vec2<F>) -> [Vec2<F>; 4] {
        let [hl, hw] = self.half_m;
        let [c, s] = direction_m;
        [[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]].map(|[a, b]| {
            [
                self.centre_m[0] + c * a - s * b,
                self.centre_m[1] + s * a + c * b,
            ]
        })
    }

    /// Whether the segment from `a_m` to `b_m` touches the box (crosses an edge or lies
    /// inside it): nuPlan's test of an ego's front bumper against another footprint.
    pub fn touches_segment(&self, a_m: Vec2<F>, b_m: Vec2<F>) -> bool {
        let origin_m = F::parry_origin(self.centre_m);
        let point = |p: Vec2<F>| {
            let q = sub(p, origin_m);
            Vector::new(q[0].to_f32(), q[1].to_f32())
        };
        let (pb, sb) = self.parry(origin_m);
        let segment = Segment::new(point(a_m), point(b_m));
        intersection_test(&Pose::IDENTITY, &segment, &pb, &sb).is_ok_and(|r| r.intersecting)
    }

    /// When the two boxes, moving at constant velocities `vel_mps` and `other_vel_mps` (headings
    /// kept), first touch, s: 0 when they overlap now, `None` when not within `horizon_s`.
    pub fn time_to_collision_s(
        &self,
        vel_mps: Vec2<F>,
        other: &Self,
        other_vel_mps: Vec2<F>,
        horizon_s: F,
    ) -> Option<F> {
        if self.overlaps(other) {
            // parry2d's cast finds no impact for boxes already overlapping without relative
            // motion.
            return Some(F::ZERO);
        }
        let ((pa, sa), (pb, sb)) = self.parry_pair(other);
        let options = ShapeCastOptions {
            max_time_of_impact: horizon_s.to_f32(),
            stop_at_penetration: true,
            ..ShapeCastOptions::default()
        };
        let velocity = |v: Vec2<F>| Vector::new(v[0].to_f32(), v[1].to_f32());
        let (va, vb) = (velocity(vel_mps), velocity(other_vel_mps));
        cast_shapes(&pa, va, &sa, &pb, vb, &sb, options)
            .ok()
            .flatten()
            .map(|hit| F::from_f32(hit.time_of_impact))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car(centre_m: [f32; 2], heading_rad: f32) -> OrientedBox<f32> {
        // A 4 m x 2 m box.
        OrientedBox {
            centre_m,
            heading_rad,
            half_m: [2.0, 1.0],
        }
    }

    #[test]
    fn box_overlap_and_distance_by_hand() {
        let a = car([0.0, 0.0], 0.0);
        // Side by side, 2.5 m apart centre to centre: the widths (1 + 1) leave 0.5 m.
        let b = car([0.0, 2.5], 0.0);
        assert!(!a.overlaps(&b));
        assert!((a.distance_m(&b) - 0.5).abs() < 1e-5);
        // Nose to tail 3.9 m apart: the lengths (2 + 2) overlap by 0.1 m.
        let c = car([3.9, 0.0], 0.0);
        assert!(a.overlaps(&c));
        assert_eq!(a.distance_m(&c), 0.0);
        // Turned 90 degrees, 3.2 m ahead: its half width along x is 1, so 3.2 - 2 - 1 = 0.2 m.
        let d = car([3.2, 0.0], std::f32::consts::FRAC_PI_2);
        assert!(!a.overlaps(&d));
        assert!((a.distance_m(&d) - 0.2).abs() < 1e-5);
        // Turned 45 degrees, 4 m ahead: its corner reaches back 2 cos45 + 1 sin45 = 2.1213 m,
        // past the first box's front at 2 m: 4 - 2.1213 = 1.879 < 2.
        let e = car([4.0, 0.0], std::f32::consts::FRAC_PI_4);
        assert!(a.overlaps(&e));
        // The bounding circles: sqrt(2^2 + 1^2) = 2.2361 m, centres 2.5 m apart.
        assert!((a.radius_m() - 5f32.sqrt()).abs() < 1e-6);
        assert_eq!(a.centre_distance_m(&b), 2.5);
    }

    #[test]
    fn boxes_overlap_by_corner_but_not_apart() {
        // The two-car corner case of a right-angle crossing, 3 m from the conflict point each
        // (4.5 m x 2 m): the corners (-0.75, 1) and (1, -0.75) reach into each other.
        let a = OrientedBox {
            centre_m: [-3.0f64, 0.0],
            heading_rad: 0.0,
            half_m: [2.25, 1.0],
        };
        let b = OrientedBox {
            centre_m: [0.0, -3.0],
            heading_rad: std::f64::consts::FRAC_PI_2,
            ..a
        };
        assert!(a.overlaps(&b));
        let far = OrientedBox {
            centre_m: [0.0, -4.0],
            ..b
        };
        assert!(!a.overlaps(&far));
        // Its near end is at y = -4 + 2.25 = -1.75, 0.75 m below a's side at y = -1.
        assert!((a.distance_m(&far) - 0.75).abs() < 1e-6);
    }

    #[test]
    fn world_coordinates_keep_their_precision() {
        // Two cars 3 km out, 0.1 mm apart side by side. In f32 there, positions are 0.24 mm
        // apart (2^-12 m between 2048 and 4096), so -2998 + 0.0001 would round onto -2998 and
        // the boxes would touch; f64 boxes are compared around the first one, where f32 keeps
        // the 0.1 mm.
        let at = |y: f64| OrientedBox {
            centre_m: [3000.0, -3000.0 + y],
            heading_rad: 0.0,
            half_m: [2.0, 1.0],
        };
        let (a, b) = (at(0.0), at(2.0001));
        assert_eq!((-3000.0f32 + 2.0001) as f64, -2998.0);
        assert!(!a.overlaps(&b));
        assert!(
            (a.distance_m(&b) - 1e-4).abs() < 1e-5,
            "{}",
            a.distance_m(&b)
        );
        assert!(a.overlaps(&at(1.9999)));
    }

    #[test]
    fn time_to_collision_by_hand() {
        // Head-on on one axis, centres 14 m apart: gap 14 - 2 - 2 = 10 m, closing at
        // 3 + 2 = 5 m/s: 2 s.
        let a = car([0.0, 0.0], 0.0);
        let b = car([14.0, 0.0], std::f32::consts::PI);
        let t = a
            .time_to_collision_s([3.0, 0.0], &b, [-2.0, 0.0], 10.0)
            .unwrap();
        assert!((t - 2.0).abs() < 1e-3, "{t}");
        // Moving apart: none; beyond the horizon: none.
        assert_eq!(
            a.time_to_collision_s([-3.0, 0.0], &b, [2.0, 0.0], 10.0),
            None
        );
        assert_eq!(
            a.time_to_collision_s([0.5, 0.0], &b, [0.0, 0.0], 10.0),
            None
        );
        // Already overlapping: 0.
        let c = car([3.0, 0.0], 0.0);
        assert_eq!(
            a.time_to_collision_s([0.0, 0.0], &c, [0.0, 0.0], 10.0),
            Some(0.0)
        );
        // Crossing: b comes down x = 10 towards the lane y = 0 from y = 12 at 4 m/s, its
        // front (half length 2 along -y) reaching a's top side (y = 1) after (12 - 2 - 1) / 4
        // = 2.25 s, while a (from x = 0 at 4 m/s) has its front at 2 + 9 = 11 m, past b's left
        // side at x = 9: they touch at 2.25 s.
        let b = car([10.0, 12.0], -std::f32::consts::FRAC_PI_2);
        let t = a
            .time_to_collision_s([4.0, 0.0], &b, [0.0, -4.0], 10.0)
            .unwrap();
        assert!((t - 2.25).abs() < 1e-3, "{t}");
    }

    #[test]
    fn signed_distance_is_the_gap_or_minus_the_penetration() {
        let a = car([0.0, 0.0], 0.0);
        // Side by side 2.5 m apart: a 0.5 m gap (widths 1 + 1).
        assert!((a.signed_distance_m(&car([0.0, 2.5], 0.0)) - 0.5).abs() < 1e-5);
        // Nose to tail 3.9 m apart: the lengths (2 + 2) overlap by 0.1 m.
        let d = a.signed_distance_m(&car([3.9, 0.0], 0.0));
        assert!((d + 0.1).abs() < 1e-5, "{d}");
        // Side by side 1.5 m apart: 0.5 m deep across the widths.
        let d = a.signed_distance_m(&car([0.0, 1.5], 0.0));
        assert!((d + 0.5).abs() < 1e-5, "{d}");
        // Exactly touching (4 m nose to tail) overlaps and is at 0.
        let touching = car([4.0, 0.0], 0.0);
        assert!(a.overlaps(&touching));
        assert!(a.signed_distance_m(&touching) <= 0.0);
    }

    #[test]
    fn corners_and_segments_by_hand() {
        // Heading +y: the front left corner is at (-1, 2), the front right at (1, 2).
        let a = car([0.0, 0.0], std::f32::consts::FRAC_PI_2);
        let c = a.corners_m();
        let expected = [[-1.0, 2.0], [-1.0, -2.0], [1.0, -2.0], [1.0, 2.0]];
        for (p, q) in c.iter().zip(expected) {
            assert!(dist(*p, q) < 1e-6, "{p:?} vs {q:?}");
        }
        // A segment across the box, one inside it, and one beside it.
        assert!(a.touches_segment([-3.0, 0.0], [3.0, 0.0]));
        assert!(a.touches_segment([0.0, 0.0], [0.5, 0.5]));
        assert!(!a.touches_segment([1.5, -3.0], [1.5, 3.0]));
    }
}
