//! Planar geometry for the generator: vectors, cubic Bezier curves, polyline resampling,
//! polyline crossings and oriented-box overlap. Coordinates are metres, angles radians.

use crate::model::Point3;

/// A planar point or vector, m.
pub(crate) type Vec2 = [f64; 2];

pub(crate) fn add(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] + b[0], a[1] + b[1]]
}

pub(crate) fn sub(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] - b[0], a[1] - b[1]]
}

pub(crate) fn scale(a: Vec2, k: f64) -> Vec2 {
    [a[0] * k, a[1] * k]
}

pub(crate) fn dot(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

pub(crate) fn cross(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

pub(crate) fn norm(a: Vec2) -> f64 {
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}

pub(crate) fn dist(a: Vec2, b: Vec2) -> f64 {
    norm(sub(a, b))
}

/// The unit vector at angle `angle_rad` from +x.
pub(crate) fn unit(angle_rad: f64) -> Vec2 {
    [angle_rad.cos(), angle_rad.sin()]
}

/// `a` turned by +90 degrees (its left normal when `a` is a direction).
pub(crate) fn left(a: Vec2) -> Vec2 {
    [-a[1], a[0]]
}

pub(crate) fn xy(p: &Point3) -> Vec2 {
    [p[0], p[1]]
}

/// Wraps an angle to [-pi, pi), rad.
pub(crate) fn wrap_angle(angle_rad: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    (angle_rad + std::f64::consts::PI).rem_euclid(tau) - std::f64::consts::PI
}

/// Points of the cubic Bezier curve with control points `c`, `n + 1` of them, end points
/// included (parameter-uniform, to be resampled by arc length).
pub(crate) fn bezier(c: [Vec2; 4], n: usize, out: &mut Vec<Vec2>) {
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let u = 1.0 - t;
        let (b0, b1, b2, b3) = (u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t);
        out.push([
            b0 * c[0][0] + b1 * c[1][0] + b2 * c[2][0] + b3 * c[3][0],
            b0 * c[0][1] + b1 * c[1][1] + b2 * c[2][1] + b3 * c[3][1],
        ]);
    }
}

/// A cubic Bezier from `p0` leaving along unit `d0` to `p3` arriving along unit `d3`: the
/// usual smooth connector of two lanes. Handles are 0.4 of the chord (0.39 approximates a
/// circular quarter arc; the tangents make straight connectors straight).
pub(crate) fn connector(p0: Vec2, d0: Vec2, p3: Vec2, d3: Vec2) -> [Vec2; 4] {
    let k = 0.4 * dist(p0, p3);
    [p0, add(p0, scale(d0, k)), sub(p3, scale(d3, k)), p3]
}

/// Resamples a polyline every `ds_m` of arc length (the last point exactly at the end), so lanes
/// have WOMD-like even spacing. Pushes onto `out` as 3-D points at height 0.
pub(crate) fn resample(points: &[Vec2], ds_m: f64, out: &mut Vec<Point3>) {
    let Some(first) = points.first() else {
        return;
    };
    out.push([first[0], first[1], 0.0]);
    let mut next_s = ds_m;
    let mut s = 0.0;
    for w in points.windows(2) {
        let seg = dist(w[0], w[1]);
        while seg > 0.0 && next_s <= s + seg {
            let t = (next_s - s) / seg;
            let p = add(w[0], scale(sub(w[1], w[0]), t));
            out.push([p[0], p[1], 0.0]);
            next_s += ds_m;
        }
        s += seg;
    }
    if let (Some(last), Some(end)) = (out.last(), points.last())
        && dist(xy(last), *end) > 0.05 * ds_m
    {
        out.push([end[0], end[1], 0.0]);
    }
}

/// Where segments `a0-a1` and `b0-b1` cross: the parameters along each, in [0, 1].
pub(crate) fn segment_crossing(a0: Vec2, a1: Vec2, b0: Vec2, b1: Vec2) -> Option<(f64, f64)> {
    let r = sub(a1, a0);
    let q = sub(b1, b0);
    let denom = cross(r, q);
    if denom.abs() < 1e-12 {
        return None;
    }
    let w = sub(b0, a0);
    let t = cross(w, q) / denom;
    let u = cross(w, r) / denom;
    ((0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)).then_some((t, u))
}

/// An axis-aligned box, m: min x, min y, max x, max y.
pub(crate) type Aabb = [f64; 4];

pub(crate) fn aabb<'a>(points: impl IntoIterator<Item = &'a Point3>) -> Aabb {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in points {
        b = [
            b[0].min(p[0]),
            b[1].min(p[1]),
            b[2].max(p[0]),
            b[3].max(p[1]),
        ];
    }
    b
}

/// Distance between two boxes, m (0 when they overlap).
pub(crate) fn aabb_gap(a: &Aabb, b: &Aabb) -> f64 {
    let dx = (b[0] - a[2]).max(a[0] - b[2]).max(0.0);
    let dy = (b[1] - a[3]).max(a[1] - b[3]).max(0.0);
    (dx * dx + dy * dy).sqrt()
}

/// Distance from a point to a box, m.
pub(crate) fn aabb_point_gap(a: &Aabb, p: Vec2) -> f64 {
    aabb_gap(a, &[p[0], p[1], p[0], p[1]])
}

/// Points per chunk when searching crossings: boxes of chunks prune most segment pairs.
const CHUNK: usize = 16;

/// The first crossing of polyline `a` with polyline `b` by arc length along `a`: the vertex
/// index and fraction on each. Chunk boxes keep the search near-linear for long polylines.
pub(crate) fn first_crossing(a: &[Point3], b: &[Point3]) -> Option<((usize, f64), (usize, f64))> {
    let (ba, bb) = (chunk_boxes(a, CHUNK), chunk_boxes(b, CHUNK));
    for &(ia, box_a) in &ba {
        let mut best: Option<((usize, f64), (usize, f64))> = None;
        for &(ib, box_b) in &bb {
            if aabb_gap(&box_a, &box_b) > 0.0 {
                continue;
            }
            if let Some(hit) = chunk_crossing(a, ia, b, ib)
                && best.is_none_or(|h| (hit.0.0, hit.0.1) < (h.0.0, h.0.1))
            {
                best = Some(hit);
            }
        }
        if best.is_some() {
            return best;
        }
    }
    None
}

fn chunk_crossing(
    a: &[Point3],
    ia: usize,
    b: &[Point3],
    ib: usize,
) -> Option<((usize, f64), (usize, f64))> {
    let end_a = (ia + CHUNK).min(a.len() - 1);
    let end_b = (ib + CHUNK).min(b.len() - 1);
    for i in ia..end_a {
        for j in ib..end_b {
            if let Some((t, u)) =
                segment_crossing(xy(&a[i]), xy(&a[i + 1]), xy(&b[j]), xy(&b[j + 1]))
            {
                return Some(((i, t), (j, u)));
            }
        }
    }
    None
}

/// True when every point of polyline `a` is at least `d_m` from polyline `b` and no segments
/// cross (chunk boxes prune far pairs).
pub(crate) fn polylines_apart(a: &[Point3], b: &[Point3], d_m: f64) -> bool {
    if first_crossing(a, b).is_some() {
        return false;
    }
    let (ca, cb) = (chunk_boxes(a, NEAR_CHUNK), chunk_boxes(b, NEAR_CHUNK));
    let d2 = d_m * d_m;
    for &(ia, box_a) in &ca {
        for &(ib, box_b) in &cb {
            if aabb_gap(&box_a, &box_b) >= d_m {
                continue;
            }
            let end_b = (ib + NEAR_CHUNK).min(b.len() - 1);
            for p in &a[ia..(ia + NEAR_CHUNK + 1).min(a.len())] {
                let q = xy(p);
                if aabb_point_gap(&box_b, q) >= d_m {
                    continue;
                }
                if (ib..end_b).any(|j| point_segment_distance2(q, xy(&b[j]), xy(&b[j + 1])) < d2) {
                    return false;
                }
            }
        }
    }
    true
}

/// Points per chunk of the distance check: small boxes prune well on turned maps.
const NEAR_CHUNK: usize = 4;

/// The boxes of consecutive chunks of `size` segments, with each chunk's first index.
fn chunk_boxes(p: &[Point3], size: usize) -> Vec<(usize, Aabb)> {
    (0..p.len().saturating_sub(1))
        .step_by(size)
        .map(|i| (i, aabb(&p[i..(i + size + 1).min(p.len())])))
        .collect()
}

/// Squared distance from point `p` to segment `a-b`, m^2.
fn point_segment_distance2(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    let t = if len2 > 0.0 {
        (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let d = sub(p, add(a, scale(ab, t)));
    dot(d, d)
}

/// An oriented box: centre, heading, half length and half width, m and rad.
#[derive(Debug, Clone, Copy)]
pub(crate) struct OrientedBox {
    pub(crate) center_m: Vec2,
    pub(crate) heading_rad: f64,
    pub(crate) half_length_m: f64,
    pub(crate) half_width_m: f64,
}

impl OrientedBox {
    fn axes(&self) -> [Vec2; 2] {
        let u = unit(self.heading_rad);
        [u, left(u)]
    }

    /// Half of the box's extent along unit `axis`, m.
    fn radius_along(&self, axis: Vec2) -> f64 {
        let [u, v] = self.axes();
        self.half_length_m * dot(u, axis).abs() + self.half_width_m * dot(v, axis).abs()
    }
}

/// True when two oriented boxes overlap (separating-axis test on the four box axes).
pub(crate) fn boxes_overlap(a: &OrientedBox, b: &OrientedBox) -> bool {
    let d = sub(b.center_m, a.center_m);
    a.axes()
        .into_iter()
        .chain(b.axes())
        .all(|axis| dot(d, axis).abs() <= a.radius_along(axis) + b.radius_along(axis))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perpendicular_segments_cross_in_the_middle() {
        let hit = segment_crossing([-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]);
        assert_eq!(hit, Some((0.5, 0.5)));
    }

    #[test]
    fn resample_keeps_spacing_and_end() {
        let mut out = Vec::new();
        resample(&[[0.0, 0.0], [10.5, 0.0]], 1.0, &mut out);
        assert_eq!(out.len(), 12);
        assert!((out[11][0] - 10.5).abs() < 1e-12);
        assert!((out[3][0] - 3.0).abs() < 1e-12);
    }

    #[test]
    fn straight_connector_is_straight() {
        let mut pts = Vec::new();
        bezier(
            connector([0.0, 0.0], [1.0, 0.0], [10.0, 0.0], [1.0, 0.0]),
            8,
            &mut pts,
        );
        assert!(pts.iter().all(|p| p[1].abs() < 1e-12));
    }

    #[test]
    fn boxes_overlap_by_corner_but_not_apart() {
        // The two-car corner case of a right-angle crossing, 3 m from the conflict point each.
        let a = OrientedBox {
            center_m: [-3.0, 0.0],
            heading_rad: 0.0,
            half_length_m: 2.25,
            half_width_m: 1.0,
        };
        let b = OrientedBox {
            center_m: [0.0, -3.0],
            heading_rad: std::f64::consts::FRAC_PI_2,
            ..a
        };
        assert!(boxes_overlap(&a, &b));
        let far = OrientedBox {
            center_m: [0.0, -4.0],
            ..b
        };
        assert!(!boxes_overlap(&a, &far));
    }
}
