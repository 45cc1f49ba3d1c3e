//! The warning task's utility (paper, Sec. IV "Example task 2", Eq. for r^(k)):
//! `r_k = [min_{t=1..T_f} ||x_ego,t^(k) - x_obj,t^(k)|| < d_warn]`,
//! `u_W(warn) = sum_k w_k r_k`, `u_W(not warn) = 1 - u_W(warn)`. For training, DESIGN step 4
//! smooths the indicator: `r_k = sigmoid(d_warn - min_t ||x_ego,t^(k) - x_obj,t^(k)||)`.
//!
//! The warning task scores the two actions against a joint forecast of ego and object; there
//! is no plan, so it does not implement [`crate::TaskUtility`].

use crate::error::{Error, Result};
use crate::forecast::JointForecast;
use crate::utility::{D_WARN_M, closest_approach, closest_approach_unchecked};

/// The warning utility u_W with its threshold d_warn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WarningUtility {
    d_warn_m: f64,
}

impl WarningUtility {
    /// u_W with near-collision threshold `d_warn_m` (m, finite, > 0). The [`Default`] is
    /// [`D_WARN_M`].
    pub fn new(d_warn_m: f64) -> Result<Self> {
        if !(d_warn_m.is_finite() && d_warn_m > 0.0) {
            return Err(Error::BadParameter {
                name: "d_warn_m",
                value: d_warn_m,
                expected: "finite and > 0",
            });
        }
        Ok(Self { d_warn_m })
    }

    /// The near-collision threshold d_warn, m.
    pub fn d_warn_m(&self) -> f64 {
        self.d_warn_m
    }

    /// Whether two futures come closer than d_warn (strictly) at some future step: the
    /// ground-truth label of the warning task (1 = warn). Errors when the lengths differ or
    /// the trajectories are empty.
    pub fn near_collision(&self, ego_xy_m: &[[f32; 2]], object_xy_m: &[[f32; 2]]) -> Result<bool> {
        self.near_collision_any(ego_xy_m, &[object_xy_m])
    }

    /// Whether any of the objects' futures comes closer to the ego's than d_warn (strictly) at
    /// some future step: the label with several object agents (the paper's appendix: "the
    /// warning signal is triggered if any of the object agents is getting too close").
    pub fn near_collision_any(
        &self,
        ego_xy_m: &[[f32; 2]],
        objects: &[&[[f32; 2]]],
    ) -> Result<bool> {
        for object in objects {
            if closest_approach(ego_xy_m, object)?.1 < self.d_warn_m {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// Closest approach of joint sample `k`'s ego to any of its objects, m.
    fn sample_min_distance(forecast: &JointForecast, k: usize) -> f64 {
        let ego = &forecast.ego()[k];
        forecast
            .objects_of(k)
            .map(|o| closest_approach_unchecked(ego, o).1)
            .fold(f64::INFINITY, f64::min)
    }

    /// u_W(warn) = `sum_k w_k [min_j min_t ||x_ego,t^(k) - x_j,t^(k)|| < d_warn]`, in [0, 1],
    /// over the object agents j (the object alone for a pair).
    pub fn warn_utility(&self, forecast: &JointForecast) -> f64 {
        forecast
            .weights()
            .iter()
            .enumerate()
            .map(|(k, &w)| {
                let near = Self::sample_min_distance(forecast, k) < self.d_warn_m;
                if near { f64::from(w) } else { 0.0 }
            })
            .sum()
    }

    /// u_W(not warn) = `1 - u_W(warn)`.
    pub fn not_warn_utility(&self, forecast: &JointForecast) -> f64 {
        1.0 - self.warn_utility(forecast)
    }

    /// The smooth u_W(warn) used for training: `sum_k w_k sigmoid(d_warn - min_j min_t
    /// ||x_ego,t^(k) - x_j,t^(k)||)` with `sigmoid(z) = 1 / (1 + exp(-z))`, distances in m.
    pub fn smooth_warn_utility(&self, forecast: &JointForecast) -> f64 {
        forecast
            .weights()
            .iter()
            .enumerate()
            .map(|(k, &w)| {
                let z = self.d_warn_m - Self::sample_min_distance(forecast, k);
                f64::from(w) / (1.0 + (-z).exp())
            })
            .sum()
    }
}

impl Default for WarningUtility {
    /// d_warn = 3.64 m (DESIGN step 4).
    fn default() -> Self {
        Self { d_warn_m: D_WARN_M }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_calculated_warning_utility() {
        // Ego along y = 0 at x = 0, 1, 2. Sample 0 (w 0.2): object 3 m away at every step
        // (3 < 3.64: near). Sample 1 (w 0.3): 4 m away (far). Sample 2 (w 0.5): 10 m (far).
        let ego = vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        let at = |y: f32| vec![[0.0, y], [1.0, y], [2.0, y]];
        let f = JointForecast::new(
            vec![ego.clone(), ego.clone(), ego.clone()],
            vec![at(3.0), at(4.0), at(10.0)],
            vec![0.2, 0.3, 0.5],
        )
        .unwrap();
        let u = WarningUtility::default();
        // Near only for sample 0: u_W(warn) = 0.2 (the f32 weight 0.2 in f64).
        assert_eq!(u.warn_utility(&f), f64::from(0.2f32));
        assert!((u.not_warn_utility(&f) - 0.8).abs() < 1e-7);
        // Smooth: 0.2 sigmoid(0.64) + 0.3 sigmoid(-0.36) + 0.5 sigmoid(-6.36)
        //   = 0.2 * 0.65475346 + 0.3 * 0.41095957 + 0.5 * 0.00172638 = 0.25510176, from
        // python3 -c "import math, numpy as np; s=lambda z: 1/(1+math.exp(-z));
        //   w=np.float32([0.2,0.3,0.5]).astype(float);
        //   print(w[0]*s(0.64)+w[1]*s(-0.36)+w[2]*s(-6.36))"   (the f32 weights, widened)
        // where 0.64, -0.36 and -6.36 are 3.64 - 3, 3.64 - 4 and 3.64 - 10.
        let s = u.smooth_warn_utility(&f);
        assert!((s - 0.255_101_76).abs() < 1e-7, "{s}");
        // Labels: the truth comes within 3 m (near) or stays 4 m away (not near).
        assert!(u.near_collision(&ego, &at(3.0)).unwrap());
        assert!(!u.near_collision(&ego, &at(4.0)).unwrap());
        assert!(u.near_collision(&ego, &at(3.0)[..2]).is_err());
        // Strictly below: at exactly d_warn = 3 m the pair is not near.
        let three = WarningUtility::new(3.0).unwrap();
        assert!(!three.near_collision(&ego, &at(3.0)).unwrap());
        assert!(WarningUtility::new(-1.0).is_err());
        // A third agent at y = 2 in the last sample only: that sample warns too (0.2 + 0.5),
        // and its smooth score uses the nearer agent: 0.2 s(0.64) + 0.3 s(-0.36) + 0.5 s(1.64).
        let far = at(50.0);
        let f3 = f
            .clone()
            .with_others(vec![vec![far.clone(), far.clone(), at(2.0)]])
            .unwrap();
        assert!((u.warn_utility(&f3) - f64::from(0.2f32) - f64::from(0.5f32)).abs() < 1e-12);
        let sig = |z: f64| 1.0 / (1.0 + (-z).exp());
        let want = f64::from(0.2f32) * sig(0.64)
            + f64::from(0.3f32) * sig(-0.36)
            + f64::from(0.5f32) * sig(1.64);
        assert!((u.smooth_warn_utility(&f3) - want).abs() < 1e-6);
        assert!(u.near_collision_any(&ego, &[&far, &at(3.0)]).unwrap());
        assert!(!u.near_collision_any(&ego, &[&far, &at(4.0)]).unwrap());
    }
}
