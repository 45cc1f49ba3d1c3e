//! Time to collision within bound (nuPlan's `time_to_collision_within_bound.py`): at each step
//! the ego and the tracks that matter are projected forward at constant velocity along their
//! headings, 0.1 s at a time up to 3 s, and the first overlap is the time to collision. The
//! metric is 1 when the smallest of them stays at or above 0.95 s.

use scenarios::geometry::{OrientedBox, add, scale};

use super::collision::{Mover, STOPPED_SPEED_MPS, is_ahead, is_behind};

/// The bound on the smallest time to collision, s (`least_min_ttc: 0.95`,
/// `time_to_collision_within_bound_statistics.yaml`).
pub const LEAST_MIN_TTC_S: f32 = 0.95;
/// How far ahead the projection looks, s (`time_horizon: 3.0`).
pub const TTC_HORIZON_S: f32 = 3.0;
/// Its step, s (`time_step_size: 0.1`).
pub const TTC_STEP_S: f32 = 0.1;

/// Whether a track centred at `track_m` counts for the ego's time to collision: it is ahead of
/// the ego, or the ego is in several lanes or off the road (`ego_off_lane`) and the track is
/// not behind it (`extract_tracks_info_excluding_collided_tracks`; nuPlan also counts the
/// second case inside intersections, which the case maps do not mark).
pub fn is_relevant(ego: &OrientedBox<f32>, track_m: [f32; 2], ego_off_lane: bool) -> bool {
    is_ahead(ego, track_m) || (ego_off_lane && !is_behind(ego, track_m))
}

/// The box moved along its heading at `speed_mps` for `t_s`.
fn projected(m: &Mover, t_s: f32) -> OrientedBox<f32> {
    let dir = [m.body.heading_rad.cos(), m.body.heading_rad.sin()];
    OrientedBox {
        centre_m: add(m.body.centre_m, scale(dir, m.speed_mps * t_s)),
        ..m.body
    }
}

/// The ego's time to collision with `tracks` (already the relevant ones), s: the first of
/// 0.1, 0.2, ... 2.9 s at which the projected boxes overlap (nuPlan's
/// `np.arange(time_step_size, time_horizon, time_step_size)`), `None` when none does or the ego
/// stands still.
pub fn time_to_collision_s(ego: &Mover, tracks: &[Mover]) -> Option<f32> {
    if ego.speed_mps <= STOPPED_SPEED_MPS || tracks.is_empty() {
        return None;
    }
    let steps = (TTC_HORIZON_S / TTC_STEP_S).round() as usize;
    (1..steps).find_map(|k| {
        let t_s = k as f32 * TTC_STEP_S;
        let e = projected(ego, t_s);
        tracks
            .iter()
            .any(|m| e.overlaps(&projected(m, t_s)))
            .then_some(t_s)
    })
}

/// `time_to_collision_within_bound`: 1 when the smallest time to collision of a rollout (or a
/// proposal) is at least [`LEAST_MIN_TTC_S`] or there is none, else 0.
pub fn ttc_within_bound(min_ttc_s: Option<f32>) -> f64 {
    match min_ttc_s {
        Some(t) if t < LEAST_MIN_TTC_S => 0.0,
        _ => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car(x_m: f32, heading_rad: f32, speed_mps: f32) -> Mover {
        Mover {
            body: OrientedBox {
                centre_m: [x_m, 0.0],
                heading_rad,
                half_m: [2.0, 1.0],
            },
            speed_mps,
        }
    }

    #[test]
    fn time_to_collision_by_hand() {
        // 10 m/s towards a car standing 14 m ahead: a gap of 14 - 4 = 10 m closes at 1.0 s,
        // when the boxes touch (touching overlaps).
        let ego = car(0.0, 0.0, 10.0);
        let t = time_to_collision_s(&ego, &[car(14.0, 0.0, 0.0)]).unwrap();
        assert!((t - 1.0).abs() < 1e-6, "{t}");
        assert_eq!(ttc_within_bound(Some(t)), 1.0);
        // 12 m ahead: the 8 m gap closes at 0.8 s, under the 0.95 s bound.
        let t = time_to_collision_s(&ego, &[car(12.0, 0.0, 0.0)]).unwrap();
        assert!((t - 0.8).abs() < 1e-6, "{t}");
        assert_eq!(ttc_within_bound(Some(t)), 0.0);
        // 40 m ahead: beyond 3 s; a standing ego: no time to collision.
        assert_eq!(time_to_collision_s(&ego, &[car(40.0, 0.0, 0.0)]), None);
        assert_eq!(
            time_to_collision_s(&car(0.0, 0.0, 0.0), &[car(12.0, 0.0, 0.0)]),
            None
        );
        assert_eq!(ttc_within_bound(None), 1.0);
    }

    #[test]
    fn which_tracks_count() {
        let ego = car(0.0, 0.0, 10.0).body;
        // Ahead counts; beside counts only off the lane; behind never.
        assert!(is_relevant(&ego, [10.0, 1.0], false));
        assert!(!is_relevant(&ego, [0.0, 3.0], false));
        assert!(is_relevant(&ego, [0.0, 3.0], true));
        assert!(!is_relevant(&ego, [-10.0, 0.0], true));
    }
}
