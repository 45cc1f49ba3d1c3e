//! The driver model: the Intelligent Driver Model (Treiber, Hennecke and Helbing 2000) along a
//! route's arc length, with randomised human parameters, a curve speed limit and gap acceptance.
//!
//! IDM: `a = a_max [1 - (v / v0)^4 - (s* / s)^2]`, `s* = s0 + v T + v dv / (2 sqrt(a_max b))`,
//! with `s` the gap to the leader and `dv` the closing speed. The result is clipped to
//! `[-max_decel, a_max]`, so these bounds hold for every logged step.

use rand::Rng;

use crate::model::ObjectType;

use super::route::{DS_M, Route};

/// Time step, s (WOMD's 10 Hz).
pub(crate) const DT_S: f64 = 0.1;

/// Largest acceleration any driver may have, m/s^2 (below the design's 2.87 m/s^2 plan bound).
pub(crate) const MAX_ACCEL_MPS2: f64 = 2.5;

/// Largest braking any driver may apply, m/s^2 (an emergency stop on dry asphalt is about 8).
pub(crate) const MAX_DECEL_MPS2: f64 = 6.0;

/// The IDM acceleration exponent (the usual 4).
const DELTA: i32 = 4;

/// One road user's randomised driving style.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Driver {
    /// Speed it wants on a straight, free road, m/s.
    pub(crate) desired_speed_mps: f64,
    /// Time gap it keeps to a leader, s.
    pub(crate) time_headway_s: f64,
    /// Gap it keeps at standstill, m.
    pub(crate) min_gap_m: f64,
    /// Maximum acceleration, m/s^2.
    pub(crate) max_accel_mps2: f64,
    /// Comfortable braking, m/s^2.
    pub(crate) comfort_decel_mps2: f64,
    /// Hardest braking it applies, m/s^2.
    pub(crate) max_decel_mps2: f64,
    /// Perception delay, steps of [`DT_S`].
    pub(crate) reaction_steps: usize,
    /// Smallest time gap it accepts to pass a conflict point before or after another road
    /// user, s.
    pub(crate) critical_gap_s: f64,
    /// Lateral acceleration it accepts in curves, m/s^2.
    pub(crate) lateral_accel_mps2: f64,
    /// Extra room it leaves when it stops to yield, m.
    pub(crate) stop_margin_m: f64,
    /// Extra room it waits for behind a road user that passes first, m.
    pub(crate) release_margin_m: f64,
    /// Lead it wants before it passes first, s: a walker or cyclist lets a car go first that
    /// would arrive up to this long after it.
    pub(crate) lead_s: f64,
}

/// Uniform draw in `[lo, hi)`.
pub(crate) fn uniform(rng: &mut impl Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

impl Driver {
    /// A random driver of `kind` whose desired speed lies in `speed_mps` (for vehicles; cyclists
    /// and pedestrians have their own ranges). Ranges: IDM literature for cars (Treiber &
    /// Kesting, "Traffic Flow Dynamics", table 11.2: T 1-2 s, a 1-2.5, b 1.5-3), about 1.2-1.8
    /// m/s walking and 3-7 m/s urban cycling.
    pub(crate) fn sample(kind: ObjectType, speed_mps: (f64, f64), rng: &mut impl Rng) -> Self {
        match kind {
            ObjectType::Pedestrian => Self {
                desired_speed_mps: uniform(rng, 1.0, 1.8),
                time_headway_s: uniform(rng, 0.8, 1.2),
                min_gap_m: uniform(rng, 0.5, 1.0),
                max_accel_mps2: uniform(rng, 0.6, 1.2),
                comfort_decel_mps2: uniform(rng, 0.8, 1.5),
                max_decel_mps2: uniform(rng, 2.0, 3.0),
                reaction_steps: rng.random_range(2..=8),
                critical_gap_s: uniform(rng, 1.0, 3.5),
                lateral_accel_mps2: 2.0,
                stop_margin_m: uniform(rng, 0.0, 0.3),
                release_margin_m: uniform(rng, 0.0, 1.0),
                lead_s: uniform(rng, 0.25, 1.75),
            },
            ObjectType::Cyclist => Self {
                desired_speed_mps: uniform(rng, 3.0, 7.0),
                time_headway_s: uniform(rng, 1.0, 2.0),
                min_gap_m: uniform(rng, 1.0, 2.0),
                max_accel_mps2: uniform(rng, 0.8, 1.5),
                comfort_decel_mps2: uniform(rng, 1.0, 2.0),
                max_decel_mps2: uniform(rng, 3.0, 4.5),
                reaction_steps: rng.random_range(3..=9),
                critical_gap_s: uniform(rng, 1.0, 3.0),
                lateral_accel_mps2: uniform(rng, 1.5, 2.5),
                stop_margin_m: uniform(rng, 0.0, 0.6),
                release_margin_m: uniform(rng, 0.0, 1.5),
                lead_s: uniform(rng, 0.0, 1.0),
            },
            _ => Self {
                desired_speed_mps: uniform(rng, speed_mps.0, speed_mps.1),
                time_headway_s: uniform(rng, 0.8, 2.0),
                min_gap_m: uniform(rng, 1.5, 3.0),
                max_accel_mps2: uniform(rng, 1.0, MAX_ACCEL_MPS2),
                comfort_decel_mps2: uniform(rng, 1.5, 3.0),
                max_decel_mps2: uniform(rng, 4.0, MAX_DECEL_MPS2),
                reaction_steps: rng.random_range(3..=10),
                critical_gap_s: uniform(rng, 1.0, 3.5),
                lateral_accel_mps2: uniform(rng, 1.5, 3.0),
                stop_margin_m: uniform(rng, 0.0, 2.5),
                release_margin_m: uniform(rng, 0.0, 2.5),
                lead_s: 0.0,
            },
        }
    }

    /// IDM acceleration at speed `v_mps` with local desired speed `v0_mps` and the tightest of
    /// the given constraints `(gap_m, closing_speed_mps)`, clipped to this driver's bounds.
    pub(crate) fn accel(&self, v_mps: f64, v0_mps: f64, constraints: &[(f64, f64)]) -> f64 {
        let free = 1.0 - (v_mps / v0_mps.max(0.1)).powi(DELTA);
        let root = 2.0 * (self.max_accel_mps2 * self.comfort_decel_mps2).sqrt();
        let interaction = constraints
            .iter()
            .map(|&(gap_m, dv_mps)| {
                let desired =
                    self.min_gap_m + (v_mps * self.time_headway_s + v_mps * dv_mps / root).max(0.0);
                (desired / gap_m.max(0.05)).powi(2)
            })
            .fold(0.0, f64::max);
        (self.max_accel_mps2 * (free - interaction))
            .clamp(-self.max_decel_mps2, self.max_accel_mps2)
    }

    /// The speed this driver allows at each point of `route`, m/s: its desired speed, lowered
    /// in curves to `sqrt(a_lat / curvature)` and before them so that it brakes comfortably.
    pub(crate) fn speed_caps(&self, route: &Route) -> Vec<f64> {
        let mut caps: Vec<f64> = route
            .curvatures()
            .map(|k| {
                let curve = (self.lateral_accel_mps2 / k.max(1e-6)).sqrt();
                self.desired_speed_mps
                    .min(curve)
                    .max(1.0f64.min(self.desired_speed_mps))
            })
            .collect();
        for k in (0..caps.len().saturating_sub(1)).rev() {
            let reach = (caps[k + 1].powi(2) + 2.0 * self.comfort_decel_mps2 * DS_M).sqrt();
            caps[k] = caps[k].min(reach);
        }
        caps
    }
}

/// The cap of `caps` at arc length `s_m`, m/s.
pub(crate) fn cap_at(caps: &[f64], s_m: f64) -> f64 {
    let k = ((s_m / DS_M).max(0.0) as usize).min(caps.len() - 1);
    caps[k]
}

/// Time to cover `d_m` from speed `v_mps`, accelerating at `a_mps2` up to `v_max_mps`, s: the
/// gap-acceptance estimate of when a road user reaches the conflict point.
pub(crate) fn time_to_cover(d_m: f64, v_mps: f64, a_mps2: f64, v_max_mps: f64) -> f64 {
    if d_m <= 0.0 {
        return 0.0;
    }
    let v_max = v_max_mps.max(v_mps).max(0.1);
    let t_full = (v_max - v_mps) / a_mps2;
    let d_full = 0.5 * (v_mps + v_max) * t_full;
    if d_full >= d_m {
        (-v_mps + (v_mps * v_mps + 2.0 * a_mps2 * d_m).sqrt()) / a_mps2
    } else {
        t_full + (d_m - d_full) / v_max
    }
}

/// Speed a road user of `kind` is assumed to reach when another estimates its arrival, m/s.
pub(crate) fn nominal_speed_mps(kind: ObjectType) -> f64 {
    match kind {
        ObjectType::Pedestrian => 1.4,
        ObjectType::Cyclist => 5.0,
        _ => 9.0,
    }
}

/// Acceleration a road user is assumed to have when another estimates its arrival, m/s^2.
pub(crate) const NOMINAL_ACCEL_MPS2: f64 = 1.0;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn free_road_accelerates_and_stopped_leader_brakes() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let d = Driver::sample(ObjectType::Vehicle, (8.0, 12.0), &mut rng);
        assert!((d.accel(0.0, 10.0, &[]) - d.max_accel_mps2).abs() < 1e-12);
        assert!(d.accel(10.0, 10.0, &[]).abs() < 1e-12);
        assert_eq!(d.accel(10.0, 10.0, &[(1.0, 10.0)]), -d.max_decel_mps2);
    }

    #[test]
    fn time_to_cover_matches_kinematics() {
        // From rest at 1 m/s^2 with no speed limit: d = t^2 / 2, so 8 m takes 4 s.
        assert!((time_to_cover(8.0, 0.0, 1.0, 100.0) - 4.0).abs() < 1e-12);
        // Already at the limit: d / v.
        assert!((time_to_cover(30.0, 10.0, 1.0, 10.0) - 3.0).abs() < 1e-12);
    }
}
