//! A smooth surrogate of the PDM planner's proposal score (`sim`'s `rollout::policy::pdm::score`,
//! after PDM-Closed's `pdm_scorer.py`) as a tensor expression, so that L_task for the `pdm`
//! planner can be back-propagated into the object's predicted samples and weights.
//!
//! Per proposal p, sample k (weight w_k), over the scored steps t = 0..=H (0: now):
//! - no collision `n_pk = sigmoid(min_t sd(ego_pt, x_obj,t^(k)) / w)`, t >= 1, where `sd` is the
//!   signed distance of the object's centre from the ego's box grown by the object's half
//!   extents (the Minkowski sum of the two boxes with the object's box taken parallel to the
//!   ego's: exact for parallel boxes, the common case of a lane), negative inside, m; and `w`
//!   the sigmoid's width ([`PDM_SIGMOID_WIDTH_M`]). As `w -> 0`, `n` becomes the planner's
//!   multiplier: 0 when the boxes overlap at some step, 1 otherwise;
//! - time to collision `ttc_pk = sigmoid(min sd(projected ego_pt, x_obj,t+a^(k)) / w)` over the
//!   steps where the ego moves (speed >= 5e-3 m/s) and the projections a = 0, 3, 6, 9 steps
//!   along its heading at its speed (the planner's);
//! - progress `prog_p = m_p progress_p E_k[n_pk] / max_q (m_q progress_q E_k[n_qk])` (1 when
//!   the best is under 0.1 m), with `m_p` the map's multipliers (drivable area, driving
//!   direction) and `progress_p` the route progress, both computed by the planner's own
//!   functions and given as data, as is comfort;
//! - `score_p = sum_k w_k m_p n_pk (5 prog_p + 5 ttc_pk + 2 comfort_p) / 12`.
//!
//! Departures from the exact scorer, all of which vanish in the tests' geometry (an object
//! ahead in the ego's lane): every overlap counts as at fault (the scorer classifies the
//! collision type), a time-to-collision overlap counts wherever the object is (the scorer asks
//! it to be ahead), an object hit counts 0 whatever its class (the scorer gives static objects
//! 0.5), and the other agents are not in the surrogate (the predictor forecasts the object
//! only). An object overlapping the ego now is passed over as the scorer does: such an example
//! carries no collision or TTC checks.
//!
//! Shapes: B examples, P proposals, K samples, T future steps, C checks.

use candle_core::{D, Device, Result, Tensor};
use scenarios::geometry::OrientedBox;

/// Steps scored of each proposal (the planner's `SCORE_HORIZON_STEPS`: 4 s at 0.1 s).
pub const PDM_HORIZON_STEPS: usize = 40;
/// The time-to-collision projections, steps ahead (the planner's `TTC_PROJECTION_STEPS`).
pub const PDM_TTC_STEPS: [usize; 4] = [0, 3, 6, 9];
/// Below this speed the ego has no time-to-collision check, m/s (the planner's).
pub const PDM_STOPPED_SPEED_MPS: f32 = 5e-3;
/// Best progress under this normalises to 1, m (the planner's).
pub const PDM_PROGRESS_THRESHOLD_M: f64 = 0.1;
/// Width of the no-collision and TTC sigmoids, m: a sample 0.25 m clear of the ego's box
/// counts 0.73 of a clear one, 1 m clear 0.98; a quarter of a car's half width, so that a
/// forecast near a touch is penalised smoothly and one a lane away is not.
pub const PDM_SIGMOID_WIDTH_M: f64 = 0.25;
/// Temperature of L_task's softmax over the proposals' scores, in score units: the score lives
/// in [0, 1], where one comfort flip moves it by 2/12 and a TTC violation by 5/12, so 1/12
/// makes one comfort flip a factor e^2 between two proposals' probabilities (the paper's tau =
/// 1 is for utilities in metres).
pub const PDM_TEMPERATURE: f64 = 1.0 / 12.0;
/// Progress, TTC and comfort weights of the score (nuPlan's 5, 5, 2).
const WEIGHTS: [f64; 3] = [5.0, 5.0, 2.0];
/// A masked check's distance, m (far beyond any sigmoid's width).
const FAR_M: f64 = 1e3;
/// Added under the square root so that the gradient is finite at a corner, m^2.
const EPS_M2: f64 = 1e-12;

/// What the scorer knows of one proposal apart from the forecast: the ego's poses and speeds at
/// the scored steps and the terms that do not depend on the others (the planner's).
#[derive(Debug, Clone, PartialEq)]
pub struct ProposalGeometry {
    /// The ego's centre at steps 0..=H (0: now), m.
    pub xy_m: Vec<[f32; 2]>,
    /// The ego's heading at those steps, rad.
    pub heading_rad: Vec<f32>,
    /// The ego's speed at those steps, m/s.
    pub speed_mps: Vec<f32>,
    /// Drivable-area times driving-direction multiplier, in [0, 1].
    pub multiplier: f64,
    /// Route progress over the horizon, m.
    pub progress_m: f64,
    /// Comfort, 0 or 1.
    pub comfort: f64,
}

/// The sample step read by each check: the H collision checks (steps 1..=H), then the
/// 4 (H + 1) TTC checks (step t + a for t = 0..=H, a in [`PDM_TTC_STEPS`]); step s is sample
/// index s - 1 (a check of step 0 is masked). Every example shares it.
pub fn check_steps() -> Vec<usize> {
    let h = PDM_HORIZON_STEPS;
    (1..=h)
        .chain((0..=h).flat_map(|t| PDM_TTC_STEPS.iter().map(move |a| t + a)))
        .collect()
}

/// The checks of one proposal, in [`check_steps`] order.
#[derive(Debug, Clone, PartialEq)]
pub struct ProposalChecks {
    /// The ego box's centre (after the projection) minus the samples' origin, m.
    pub centres: Vec<[f32; 2]>,
    /// Its heading's cosine and sine.
    pub rot: Vec<[f32; 2]>,
    /// 1 where the check counts, else 0.
    pub mask: Vec<f32>,
}

/// The checks of one proposal (see [`ProposalChecks`]) for samples relative to `origin`, m.
/// `passed`: the object overlaps the ego now (the scorer passes it over: nothing counts).
pub fn proposal_checks(
    g: &ProposalGeometry,
    origin: [f32; 2],
    dt_s: f32,
    passed: bool,
) -> ProposalChecks {
    let h = PDM_HORIZON_STEPS;
    let at = |t: usize, ahead: usize| {
        let (c, s) = (g.heading_rad[t].cos(), g.heading_rad[t].sin());
        let d = g.speed_mps[t] * ahead as f32 * dt_s;
        (
            [
                g.xy_m[t][0] + c * d - origin[0],
                g.xy_m[t][1] + s * d - origin[1],
            ],
            [c, s],
        )
    };
    let mut centres = Vec::with_capacity(5 * h + 4);
    let mut rot = Vec::with_capacity(5 * h + 4);
    let mut mask = Vec::with_capacity(5 * h + 4);
    let counts = |ok: bool| if ok && !passed { 1.0 } else { 0.0 };
    for t in 1..=h {
        let (c, r) = at(t, 0);
        centres.push(c);
        rot.push(r);
        mask.push(counts(true));
    }
    for t in 0..=h {
        for a in PDM_TTC_STEPS {
            let (c, r) = at(t, a);
            centres.push(c);
            rot.push(r);
            mask.push(counts(t + a > 0 && g.speed_mps[t] >= PDM_STOPPED_SPEED_MPS));
        }
    }
    ProposalChecks { centres, rot, mask }
}

/// Whether the object's box at `object_xy_m` (parallel to the ego's, half extents
/// `object_half_m`) overlaps the ego's box now.
pub fn overlaps_now(
    g: &ProposalGeometry,
    ego_half_m: [f32; 2],
    object_xy_m: [f32; 2],
    object_half_m: [f32; 2],
) -> bool {
    let ego = OrientedBox {
        centre_m: g.xy_m[0],
        heading_rad: g.heading_rad[0],
        half_m: ego_half_m,
    };
    let object = OrientedBox {
        centre_m: object_xy_m,
        heading_rad: g.heading_rad[0],
        half_m: object_half_m,
    };
    ego.overlaps(&object)
}

/// The checks of a batch as tensors (see [`soft_pdm_scores`]).
#[derive(Debug, Clone)]
pub struct PdmChecks {
    /// Ego box centres [B, P, C, 2], m, in the samples' frame.
    pub centres: Tensor,
    /// Their headings' cosine and sine [B, P, C, 2].
    pub rot: Tensor,
    /// 1 where a check counts [B, P, C].
    pub mask: Tensor,
    /// The sample index each check reads \[C\], u32.
    pub sample_index: Tensor,
    /// Half extents of the boxes' Minkowski sum [B, 2], m (ego's plus object's).
    pub half_sum: Tensor,
    /// The map's multipliers [B, P] (0 for a padded proposal).
    pub multiplier: Tensor,
    /// Route progress [B, P], m (0 for a padded proposal).
    pub progress_m: Tensor,
    /// Comfort [B, P].
    pub comfort: Tensor,
}

impl PdmChecks {
    /// The checks of B examples of P proposals each, C = [`check_steps`]`.len()`: per example
    /// and proposal its [`ProposalChecks`] and its (multiplier, progress, comfort);
    /// `half_sum` per example.
    pub fn new(
        per_proposal: &[Vec<(ProposalChecks, [f64; 3])>],
        half_sum: &[[f32; 2]],
    ) -> Result<Self> {
        let steps = check_steps();
        let c = steps.len();
        let b = per_proposal.len();
        let p = per_proposal.first().map_or(0, Vec::len);
        let (mut centres, mut rot, mut mask, mut fixed): (
            Vec<f32>,
            Vec<f32>,
            Vec<f32>,
            Vec<[f32; 3]>,
        ) = (vec![], vec![], vec![], vec![]);
        for example in per_proposal {
            if example.len() != p {
                candle_core::bail!("{} proposals in a batch of {p}", example.len());
            }
            for (checks, f) in example {
                let ProposalChecks {
                    centres: cs,
                    rot: rs,
                    mask: ms,
                } = checks;
                if cs.len() != c || rs.len() != c || ms.len() != c {
                    candle_core::bail!("{} checks where the scorer has {c}", cs.len());
                }
                centres.extend(cs.iter().flatten());
                rot.extend(rs.iter().flatten());
                mask.extend_from_slice(ms);
                fixed.push(f.map(|v| v as f32));
            }
        }
        let dev = Device::Cpu;
        let column =
            |i: usize| Tensor::from_vec(fixed.iter().map(|f| f[i]).collect(), (b, p), &dev);
        let index: Vec<u32> = steps.iter().map(|&s| s.saturating_sub(1) as u32).collect();
        Ok(Self {
            centres: Tensor::from_vec(centres, (b, p, c, 2), &dev)?,
            rot: Tensor::from_vec(rot, (b, p, c, 2), &dev)?,
            mask: Tensor::from_vec(mask, (b, p, c), &dev)?,
            sample_index: Tensor::from_vec(index, c, &dev)?,
            half_sum: Tensor::from_vec(
                half_sum.iter().flatten().copied().collect::<Vec<f32>>(),
                (b, 2),
                &dev,
            )?,
            multiplier: column(0)?,
            progress_m: column(1)?,
            comfort: column(2)?,
        })
    }
}

fn sigmoid(x: &Tensor) -> Result<Tensor> {
    (x.neg()?.exp()? + 1.0)?.recip()
}

/// The surrogate scores [B, P] of the proposals under the samples [B, P, K, T, 2] (or
/// [B, P, K, T, 1, 2]; in the frame of the checks' centres) with weights [B, P, K], for a
/// sigmoid of `width_m` (see the module docs).
pub fn soft_pdm_scores(
    checks: &PdmChecks,
    samples: &Tensor,
    weights: &Tensor,
    width_m: f64,
) -> Result<Tensor> {
    let (b, p, k) = weights.dims3()?;
    let t = samples.elem_count() / (b * p * k * 2);
    let c = checks.sample_index.dim(0)?;
    let collisions = PDM_HORIZON_STEPS;
    let samples = samples.reshape((b, p, k, t, 2))?;
    let object = samples.index_select(&checks.sample_index, 3)?; // [B, P, K, C, 2]
    let rel = object.broadcast_sub(&checks.centres.unsqueeze(2)?)?;
    let (rx, ry) = (rel.narrow(4, 0, 1)?, rel.narrow(4, 1, 1)?);
    let rot = checks.rot.unsqueeze(2)?;
    let (cos, sin) = (rot.narrow(4, 0, 1)?, rot.narrow(4, 1, 1)?);
    let lx = (rx.broadcast_mul(&cos)? + ry.broadcast_mul(&sin)?)?;
    let ly = (ry.broadcast_mul(&cos)? - rx.broadcast_mul(&sin)?)?;
    let half = checks.half_sum.reshape((b, 1, 1, 1, 2))?;
    let q = Tensor::cat(&[lx, ly], 4)?.abs()?.broadcast_sub(&half)?; // [B, P, K, C, 2]
    let outside = (q.relu()?.sqr()?.sum(4)? + EPS_M2)?.sqrt()?;
    let inside = q.max(4)?.minimum(0.0)?;
    let far = ((checks.mask.unsqueeze(2)? - 1.0)? * (-FAR_M))?;
    let sd = (outside + inside)?.broadcast_add(&far)?; // [B, P, K, C]
    let clear = sigmoid(&(sd.narrow(3, 0, collisions)?.min(3)? / width_m)?)?;
    let ttc = sigmoid(&(sd.narrow(3, collisions, c - collisions)?.min(3)? / width_m)?)?;
    let expected_clear = (&clear * weights)?.sum(D::Minus1)?; // [B, P]
    let raw = ((&checks.progress_m * &checks.multiplier)? * &expected_clear)?;
    let best = raw.max_keepdim(D::Minus1)?;
    let normalises: Vec<f32> = best
        .flatten_all()?
        .to_vec1::<f32>()?
        .iter()
        .map(|&v| {
            if f64::from(v) > PDM_PROGRESS_THRESHOLD_M {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    let normalises = Tensor::from_vec(normalises, (b, 1), samples.device())?;
    let progress = (raw
        .broadcast_div(&best.maximum(PDM_PROGRESS_THRESHOLD_M)?)?
        .broadcast_mul(&normalises)?
        + (normalises.neg()? + 1.0)?.broadcast_as((b, p))?)?;
    let total: f64 = WEIGHTS.iter().sum();
    let fixed = ((progress * WEIGHTS[0])? + (&checks.comfort * WEIGHTS[2])?)?; // [B, P]
    let per_sample = (fixed.unsqueeze(2)?.broadcast_as((b, p, k))? + (ttc * WEIGHTS[1])?)?;
    let expected = ((clear * per_sample)? * weights)?.sum(D::Minus1)?;
    (expected * &checks.multiplier)? / total
}

/// [`soft_pdm_scores`] of one example (checks of B = 1) from host data: per proposal its
/// samples (each T points, in the checks' frame) and their weights.
pub fn soft_pdm_scores_of(
    checks: &PdmChecks,
    samples: &[Vec<Vec<[f32; 2]>>],
    weights: &[Vec<f32>],
    width_m: f64,
) -> Result<Vec<f64>> {
    let p = samples.len();
    let k = samples.first().map_or(0, Vec::len);
    let t = samples.first().and_then(|s| s.first()).map_or(0, Vec::len);
    let flat: Vec<f32> = samples
        .iter()
        .flatten()
        .flatten()
        .flatten()
        .copied()
        .collect();
    let w: Vec<f32> = weights.iter().flatten().copied().collect();
    if flat.len() != p * k * t * 2 || w.len() != p * k {
        candle_core::bail!("samples of {p} proposals are not all {k} x {t} points with weights");
    }
    let dev = Device::Cpu;
    let s = soft_pdm_scores(
        checks,
        &Tensor::from_vec(flat, (1, p, k, t, 2), &dev)?,
        &Tensor::from_vec(w, (1, p, k), &dev)?,
        width_m,
    )?;
    Ok(s.flatten_all()?
        .to_vec1::<f32>()?
        .into_iter()
        .map(f64::from)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Var;

    /// A straight proposal along +x at `speed` from x = 0, 0.1 s steps, all terms fixed to 1.
    fn straight(speed: f32, progress_m: f64) -> ProposalGeometry {
        let h = PDM_HORIZON_STEPS;
        ProposalGeometry {
            xy_m: (0..=h).map(|t| [speed * 0.1 * t as f32, 0.0]).collect(),
            heading_rad: vec![0.0; h + 1],
            speed_mps: vec![speed; h + 1],
            multiplier: 1.0,
            progress_m,
            comfort: 1.0,
        }
    }

    fn checks_of(gs: &[ProposalGeometry], origin: [f32; 2]) -> PdmChecks {
        let per: Vec<_> = gs
            .iter()
            .map(|g| {
                (
                    proposal_checks(g, origin, 0.1, false),
                    [g.multiplier, g.progress_m, g.comfort],
                )
            })
            .collect();
        PdmChecks::new(&[per], &[[4.5, 2.0]]).unwrap()
    }

    #[test]
    fn a_clear_road_scores_the_weights_and_a_stopped_car_ahead_zeroes_the_fast_proposal() {
        // Proposals at 0 and 10 m/s (progress 0 and 40 m over 4 s); the object stopped 30 m
        // ahead (origin: its position), half extents summing to 4.5 x 2 m. The slow one: no
        // overlap, no TTC (it never moves), progress 0 of the best's 40 m (the fast one's
        // clear share is 0 as it hits the car at t = 2.6 s) ... once the fast one is hit, the
        // best progress is the slow one's 0, under 0.1 m: progress 1, score (5 + 5 + 2) / 12.
        let gs = [straight(0.0, 0.0), straight(10.0, 40.0)];
        let checks = checks_of(&gs, [30.0, 0.0]);
        let samples =
            Tensor::zeros((1, 2, 1, 80, 2), candle_core::DType::F32, &Device::Cpu).unwrap();
        let w = Tensor::ones((1, 2, 1), candle_core::DType::F32, &Device::Cpu).unwrap();
        let s: Vec<f32> = soft_pdm_scores(&checks, &samples, &w, 1e-3)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap();
        assert!((s[0] - 1.0).abs() < 1e-5 && s[1].abs() < 1e-5, "{s:?}");
        // The object 200 m away: both clear; the fast one has progress 1, TTC 1: score 1; the
        // slow one progress 0: (5 + 2) / 12.
        let checks = checks_of(&gs, [230.0, 0.0]);
        let s: Vec<f32> = soft_pdm_scores(&checks, &samples, &w, 1e-3)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap();
        assert!(
            (s[0] - 7.0 / 12.0).abs() < 1e-5 && (s[1] - 1.0).abs() < 1e-5,
            "{s:?}"
        );
    }

    #[test]
    fn the_surrogate_has_finite_gradients_in_samples_and_weights() {
        let gs = [
            straight(0.0, 0.0),
            straight(5.0, 20.0),
            straight(10.0, 40.0),
        ];
        let checks = checks_of(&gs, [25.0, 0.5]);
        // Samples drifting towards the ego, 2 per proposal, some through the ego's path.
        let v: Vec<f32> = (0..3 * 2 * 80)
            .flat_map(|i| [-0.2 * (i % 80) as f32, 0.01 * (i % 7) as f32])
            .collect();
        let samples = Var::from_vec(v, (1, 3, 2, 80, 2), &Device::Cpu).unwrap();
        let w = Var::from_vec(
            vec![0.3f32, 0.7, 0.5, 0.5, 0.9, 0.1],
            (1, 3, 2),
            &Device::Cpu,
        )
        .unwrap();
        let s = soft_pdm_scores(
            &checks,
            samples.as_tensor(),
            w.as_tensor(),
            PDM_SIGMOID_WIDTH_M,
        )
        .unwrap();
        let grads = s.sum_all().unwrap().backward().unwrap();
        for var in [&samples, &w] {
            let g: Vec<f32> = grads
                .get(var.as_tensor())
                .expect("a gradient")
                .flatten_all()
                .unwrap()
                .to_vec1()
                .unwrap();
            assert!(g.iter().all(|x| x.is_finite()), "non-finite gradient");
            assert!(g.iter().any(|x| *x != 0.0), "no gradient reaches the input");
        }
    }
}
