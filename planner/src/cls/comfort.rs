//! Comfort (nuPlan's `ego_is_comfortable`): the ego's longitudinal and lateral acceleration,
//! jerk, longitudinal jerk, yaw rate and yaw acceleration all within bounds at every step.
//! Derivatives are Savitzky-Golay filters, as nuPlan takes them (`state_extractors.py`:
//! `savgol_filter` for accelerations, window 8, order 2; `approximate_derivatives` for jerk and
//! yaw rate, window 15, order 2, and yaw acceleration, order 3). [`savgol`] reproduces scipy's
//! `savgol_filter` in its default `interp` mode, even windows included.
//!
//! nuPlan reads speeds and accelerations off the simulated ego state; a rollout here records
//! poses, so the speed is each step's displacement over the step and the longitudinal
//! acceleration its Savitzky-Golay derivative (window 8, order 2); the lateral acceleration is
//! the speed times the yaw rate.

/// Longitudinal acceleration bounds, m/s^2 (`min_lon_accel: -4.05`, `max_lon_accel: 2.40`,
/// `ego_lon_acceleration_statistics.yaml`).
pub const LON_ACCEL_MPS2: [f64; 2] = [-4.05, 2.40];
/// Lateral acceleration bound, m/s^2 (`max_abs_lat_accel: 4.89`).
pub const MAX_ABS_LAT_ACCEL_MPS2: f64 = 4.89;
/// Jerk bound (of the acceleration's magnitude), m/s^3 (`max_abs_mag_jerk: 8.37`).
pub const MAX_ABS_JERK_MPS3: f64 = 8.37;
/// Longitudinal jerk bound, m/s^3 (`max_abs_lon_jerk: 4.13`).
pub const MAX_ABS_LON_JERK_MPS3: f64 = 4.13;
/// Yaw rate bound, rad/s (`max_abs_yaw_rate: 0.95`).
pub const MAX_ABS_YAW_RATE_RADPS: f64 = 0.95;
/// Yaw acceleration bound, rad/s^2 (`max_abs_yaw_accel: 1.93`).
pub const MAX_ABS_YAW_ACCEL_RADPS2: f64 = 1.93;

/// Window and order of the acceleration filter (`extract_ego_acceleration`).
const ACCEL_WINDOW: usize = 8;
/// Window of the jerk and yaw filters (`extract_ego_jerk`, `extract_ego_yaw_rate`).
const DERIVATIVE_WINDOW: usize = 15;

/// Solves the small symmetric system `a x = b` (Gaussian elimination with partial pivoting).
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap_or(col);
        a.swap(col, pivot);
        b.swap(col, pivot);
        let pivot_row = a[col].clone();
        for row in col + 1..n {
            let f = a[row][col] / pivot_row[col];
            for (x, p) in a[row].iter_mut().zip(&pivot_row).skip(col) {
                *x -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let s: f64 = (row + 1..n).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    x
}

/// Weights `w` such that `sum_j w_j y_j` is the `deriv`-th derivative, at position `at`, of
/// the least-squares polynomial of order `order` through `y_0 .. y_{window-1}` at positions
/// `0 .. window - 1` (unit spacing).
fn fit_weights(window: usize, order: usize, deriv: usize, at: f64) -> Vec<f64> {
    // Positions relative to `at`: the derivative there is deriv! times coefficient `deriv`.
    let t: Vec<f64> = (0..window).map(|j| j as f64 - at).collect();
    let m = order + 1;
    let gram: Vec<Vec<f64>> = (0..m)
        .map(|r| {
            (0..m)
                .map(|c| t.iter().map(|x| x.powi((r + c) as i32)).sum())
                .collect()
        })
        .collect();
    let factorial: f64 = (1..=deriv).map(|k| k as f64).product();
    let mut e = vec![0.0; m];
    e[deriv] = factorial;
    // w_j = e^T (G^-1) (t_j^0 .. t_j^order): one solve with the symmetric Gram matrix.
    let g_inv_e = solve(gram, e);
    t.iter()
        .map(|x| (0..m).map(|k| g_inv_e[k] * x.powi(k as i32)).sum())
        .collect()
}

/// The weights of [`savgol`] for a signal of `n` points (unit spacing): the first and last
/// `window / 2` outputs each have their own (from the polynomial of the first or last window),
/// the interior outputs share one window placed `lead` steps before each.
struct Plan {
    window: usize,
    /// Per edge output: its index, where its window starts, its weights.
    edges: Vec<(usize, usize, Vec<f64>)>,
    /// The interior outputs, `interior.start..interior.end`.
    interior: std::ops::Range<usize>,
    /// How far before its output an interior window starts.
    lead: usize,
    /// The interior window's weights.
    weights: Vec<f64>,
}

impl Plan {
    fn new(n: usize, window: usize, order: usize, deriv: usize) -> Self {
        let half = window / 2;
        // Interior: the window starts `half` before (odd) or `half - 1` before (even), centred
        // on the output or half a step before it, as scipy's convolution is.
        let (lead, centre) = if window % 2 == 1 {
            (half, half as f64)
        } else {
            (half - 1, half as f64 - 0.5)
        };
        let last = n - window;
        let edges = (0..half)
            .map(|i| (i, 0, fit_weights(window, order, deriv, i as f64)))
            .chain((n - half..n).map(|i| {
                let at = (i - last) as f64;
                (i, last, fit_weights(window, order, deriv, at))
            }))
            .collect();
        Self {
            window,
            edges,
            interior: half..n - half,
            lead,
            weights: fit_weights(window, order, deriv, centre),
        }
    }

    /// The filtered `y` into `out`, each output divided by `scale`. Each output is its
    /// products summed in the window's order, the interior ones computed side by side (the
    /// same sums, in the same order: `sum` starts at -0.0, which the first product replaces
    /// exactly).
    fn apply(&self, y: &[f64], scale: f64, out: &mut [f64]) {
        let window = self.window;
        for (i, start, w) in &self.edges {
            out[*i] = w
                .iter()
                .zip(&y[*start..*start + window])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / scale;
        }
        let range = self.interior.clone();
        if range.is_empty() {
            return;
        }
        let first = range.start - self.lead;
        let acc = &mut out[range.clone()];
        let w = &self.weights;
        let ys = &y[first..first + acc.len()];
        for (a, yk) in acc.iter_mut().zip(ys) {
            *a = w[0] * yk;
        }
        for (j, wj) in w.iter().enumerate().skip(1) {
            let ys = &y[first + j..first + j + acc.len()];
            for (a, yk) in acc.iter_mut().zip(ys) {
                *a += wj * yk;
            }
        }
        for a in acc.iter_mut() {
            *a /= scale;
        }
    }
}

/// [`savgol`]'s weights for a signal of `n` points (`window <= n`, `order < window`): every
/// rollout and proposal has one of a few lengths, so they are computed once per thread.
fn savgol_plan(n: usize, window: usize, order: usize, deriv: usize) -> std::rc::Rc<Plan> {
    use std::cell::RefCell;
    use std::rc::Rc;
    type Key = (usize, usize, usize, usize);
    thread_local! {
        static PLANS: RefCell<Vec<(Key, Rc<Plan>)>> = const { RefCell::new(Vec::new()) };
    }
    let key = (n, window, order, deriv);
    if let Some(p) = PLANS.with(|c| {
        c.borrow()
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, p)| p.clone())
    }) {
        return p;
    }
    let plan = Rc::new(Plan::new(n, window, order, deriv));
    PLANS.with(|c| c.borrow_mut().push((key, plan.clone())));
    plan
}

/// scipy's `savgol_filter(y, window, order, deriv, delta)` in `interp` mode: the `deriv`-th
/// derivative (per `delta_s` of spacing) of the least-squares polynomial of order `order` over
/// a sliding window. Interior outputs come from the window around them (an even window is
/// centred half a step after the output, as scipy's is); the first and last `window / 2` from
/// the polynomial of the first and last window. The window shrinks to the signal's length (as
/// nuPlan's callers do); a signal no longer than `order` gives zeros.
pub fn savgol(y: &[f64], window: usize, order: usize, deriv: usize, delta_s: f64) -> Vec<f64> {
    let n = y.len();
    let window = window.min(n);
    let mut out = vec![0.0; n];
    if n == 0 || window <= order || deriv > order {
        return out;
    }
    let scale = delta_s.powi(deriv as i32);
    savgol_plan(n, window, order, deriv).apply(y, scale, &mut out);
    out
}

/// Headings made continuous: each step's difference brought into [-pi, pi] (nuPlan's
/// `phase_unwrap`), rad.
pub fn unwrap_rad(heading_rad: &[f64]) -> Vec<f64> {
    let tau = std::f64::consts::TAU;
    let mut out = Vec::with_capacity(heading_rad.len());
    let mut shift = 0.0;
    for (i, &h) in heading_rad.iter().enumerate() {
        if i > 0 {
            shift += ((heading_rad[i] - heading_rad[i - 1]) / tau).round();
        }
        out.push(h - tau * shift);
    }
    out
}

/// Whether every value lies strictly inside `(lo, hi)` (nuPlan's `_within_bound`).
fn within(values: &[f64], lo: f64, hi: f64) -> bool {
    values.iter().all(|&v| v > lo && v < hi)
}

/// `ego_is_comfortable` of an ego that moved `speed_mps` (one per pose, the first its speed at
/// the start) with `heading_rad` (one per pose) at poses `dt_s` apart. Each bound is tested as
/// soon as its signal is filtered, and the first one broken answers.
pub fn is_comfortable(speed_mps: &[f64], heading_rad: &[f64], dt_s: f64) -> bool {
    let lon = savgol(speed_mps, ACCEL_WINDOW, 2, 1, dt_s);
    if !within(&lon, LON_ACCEL_MPS2[0], LON_ACCEL_MPS2[1]) {
        return false;
    }
    let yaw = unwrap_rad(heading_rad);
    let yaw_rate = savgol(&yaw, DERIVATIVE_WINDOW, 2, 1, dt_s);
    if !within(&yaw_rate, -MAX_ABS_YAW_RATE_RADPS, MAX_ABS_YAW_RATE_RADPS) {
        return false;
    }
    let lat: Vec<f64> = speed_mps
        .iter()
        .zip(&yaw_rate)
        .map(|(v, w)| v * w)
        .collect();
    if !within(&lat, -MAX_ABS_LAT_ACCEL_MPS2, MAX_ABS_LAT_ACCEL_MPS2) {
        return false;
    }
    let lon_jerk = savgol(&lon, DERIVATIVE_WINDOW, 2, 1, dt_s);
    if !within(&lon_jerk, -MAX_ABS_LON_JERK_MPS3, MAX_ABS_LON_JERK_MPS3) {
        return false;
    }
    let yaw_accel = savgol(&yaw, DERIVATIVE_WINDOW, 3, 2, dt_s);
    if !within(
        &yaw_accel,
        -MAX_ABS_YAW_ACCEL_RADPS2,
        MAX_ABS_YAW_ACCEL_RADPS2,
    ) {
        return false;
    }
    let magnitude: Vec<f64> = lon.iter().zip(&lat).map(|(a, b)| a.hypot(*b)).collect();
    let jerk = savgol(&magnitude, DERIVATIVE_WINDOW, 2, 1, dt_s);
    within(&jerk, -MAX_ABS_JERK_MPS3, MAX_ABS_JERK_MPS3)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f64], b: &[f64]) {
        assert_eq!(a.len(), b.len());
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() < 1e-9, "{i}: {x} vs {y} ({a:?})");
        }
    }

    #[test]
    fn savgol_is_scipys() {
        // scipy 1.17.1: savgol_filter([2, 2, 5, 2, 1, 0, 1, 4, 9], 5, 2) (its docstring's
        // example) and with deriv=1, delta=0.1, printed to 12 digits.
        let x = [2.0, 2.0, 5.0, 2.0, 1.0, 0.0, 1.0, 4.0, 9.0];
        close(
            &savgol(&x, 5, 2, 0, 1.0),
            &[
                1.657142857143,
                3.171428571429,
                3.542857142857,
                2.857142857143,
                0.657142857143,
                0.171428571429,
                1.0,
                4.0,
                9.0,
            ],
        );
        close(
            &savgol(&x, 5, 2, 1, 0.1),
            &[
                20.857142857143,
                9.428571428571,
                -2.0,
                -8.0,
                -10.0,
                4.0,
                20.0,
                40.0,
                60.0,
            ],
        );
        // An even window on y = t^2 (scipy: savgol_filter(y, 8, 2)): the edges are exact, the
        // interior is the parabola half a step later, (t + 0.5)^2.
        let y: Vec<f64> = (0..12).map(|t| (t * t) as f64).collect();
        close(
            &savgol(&y, 8, 2, 0, 1.0),
            &[
                0.0, 1.0, 4.0, 9.0, 20.25, 30.25, 42.25, 56.25, 64.0, 81.0, 100.0, 121.0,
            ],
        );
        // A third-order second derivative of t^3 at unit spacing is 6 t exactly.
        let c: Vec<f64> = (0..20).map(|t| (t * t * t) as f64).collect();
        let d2 = savgol(&c, 15, 3, 2, 1.0);
        close(&d2, &(0..20).map(|t| 6.0 * t as f64).collect::<Vec<_>>());
    }

    /// [`savgol`] one output at a time: each window's weights from [`fit_weights`] at the
    /// output's position, their products summed in order (the filter before its interior was
    /// computed side by side).
    fn savgol_per_output(
        y: &[f64],
        window: usize,
        order: usize,
        deriv: usize,
        dt: f64,
    ) -> Vec<f64> {
        let n = y.len();
        let half = window / 2;
        let (lead, centre) = if window % 2 == 1 {
            (half, half as f64)
        } else {
            (half - 1, half as f64 - 0.5)
        };
        let last = n - window;
        (0..n)
            .map(|i| {
                let (start, w) = if i < half {
                    (0, fit_weights(window, order, deriv, i as f64))
                } else if i >= n - half {
                    (last, fit_weights(window, order, deriv, (i - last) as f64))
                } else {
                    (i - lead, fit_weights(window, order, deriv, centre))
                };
                w.iter()
                    .zip(&y[start..start + window])
                    .map(|(a, b)| a * b)
                    .sum::<f64>()
                    / dt.powi(deriv as i32)
            })
            .collect()
    }

    #[test]
    fn savgol_side_by_side_is_the_per_output_sum_bit_for_bit() {
        // A speed-like signal with noise from a fixed xorshift, and zeros (whose signs the
        // side-by-side sums must keep too: `sum` starts at -0.0), at the comfort filters' windows and orders and
        // the lengths a proposal (41) and a rollout (81) have, and a window of the signal.
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut noise = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in [8, 15, 16, 41, 81] {
            let y: Vec<f64> = (0..n)
                .map(|k| {
                    if k % 7 == 3 {
                        -0.0
                    } else {
                        10.0 + 0.3 * k as f64 + noise()
                    }
                })
                .collect();
            for (window, order, deriv) in [(8, 2, 1), (15, 2, 1), (15, 3, 2), (5, 2, 0)] {
                let window = window.min(n);
                let fast = savgol(&y, window, order, deriv, 0.1);
                let slow = savgol_per_output(&y, window, order, deriv, 0.1);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&fast),
                    bits(&slow),
                    "n {n} window {window} order {order}"
                );
            }
        }
    }

    #[test]
    fn headings_unwrap_across_pi() {
        let h = [3.1, -3.1, -2.9];
        let u = unwrap_rad(&h);
        let tau = std::f64::consts::TAU;
        close(&u, &[3.1, -3.1 + tau, -2.9 + tau]);
    }

    #[test]
    fn comfort_by_hand() {
        // 10 m/s straight on: comfortable.
        let v = vec![10.0; 41];
        let h = vec![0.0; 41];
        assert!(is_comfortable(&v, &h, 0.1));
        // Braking at 3 m/s^2 from 10 m/s (0.3 m/s a step, linear): the derivative is -3, within
        // [-4.05, 2.40], and the jerk 0.
        let braking: Vec<f64> = (0..30).map(|k| 10.0 - 0.3 * k as f64).collect();
        assert!(is_comfortable(&braking, &h[..30], 0.1));
        // Braking at 5 m/s^2 is not.
        let hard: Vec<f64> = (0..20).map(|k| 10.0 - 0.5 * k as f64).collect();
        assert!(!is_comfortable(&hard, &h[..20], 0.1));
        // Turning at 0.5 rad/s at 10 m/s is a lateral 5 m/s^2: over 4.89.
        let turn: Vec<f64> = (0..41).map(|k| 0.05 * k as f64).collect();
        assert!(!is_comfortable(&v, &turn, 0.1));
        // At 5 m/s the same turn is 2.5 m/s^2 and 0.5 rad/s: comfortable.
        assert!(is_comfortable(&vec![5.0; 41], &turn, 0.1));
    }
}
