//! What the model reads: [`ModelInput`] (the observed steps, the plans, the origins of the
//! offsets) and, for the vector backbone, [`SceneInput`], whose feature layout is fixed here
//! ([`crate::scene`] fills it from the cases).
//!
//! The vector backbone's frame: each example's object at the origin heading +x (rotated by the
//! object's current heading), lengths divided by [`POS_SCALE_M`], speeds by
//! [`SPEED_SCALE_MPS`], box sides by [`BOX_SCALE_M`], times in s; the decoder's offsets are in
//! units of [`OUTPUT_SCALE_M`] in that frame, turned back into the case frame in m by the model.
//!
//! Features of one agent point (one valid observed step), [`AGENT_FEATURES`] columns:
//! `x, y` (position), `vx, vy` (velocity: the displacement from the step before over the step
//! period; 0 when that step is invalid), `velocity known` (1 or 0), `cos, sin` (heading
//! relative to the object's current heading), `t` (s, from -1 at the first observed step of
//! WOMD's 11 to 0 now), `length, width`, the type one-hot (vehicle, pedestrian, cyclist,
//! other) and the role one-hot (ego, object, other).
//!
//! Features of one map point, [`MAP_FEATURES`] columns: `x, y`, `dx, dy` (the unit direction
//! along the element, towards the next point; the last point keeps the one before it) and the
//! kind one-hot in [`scenarios::case_map::MapElementKind::ALL`] order.

use std::sync::Arc;

use candle_core::Tensor;

use crate::nn::attention::AttentionMask;
use crate::nn::segment::Segments;

/// Positions and plans are divided by this in the vector backbone's frame, m.
pub const POS_SCALE_M: f32 = 10.0;
/// Speeds are divided by this, m/s.
pub const SPEED_SCALE_MPS: f32 = 10.0;
/// Box lengths and widths are divided by this, m.
pub const BOX_SCALE_M: f32 = 5.0;
/// The decoder's offsets are in units of this, m (8 s at 15 m/s is 12 units).
pub const OUTPUT_SCALE_M: f32 = 10.0;
/// Columns of an agent point.
pub const AGENT_FEATURES: usize = 17;
/// Columns of a map point.
pub const MAP_FEATURES: usize = 9;

/// The model's input, as tensors (see [`crate::batch`] for how examples become these).
#[derive(Debug, Clone)]
pub struct ModelInput {
    /// Observed positions [B, N (ego, object, others), T_p, 2], m (N = 2 for planning).
    pub observed_xy: Tensor,
    /// Observed validity [B, N, T_p], 1 or 0 (f32).
    pub observed_valid: Tensor,
    /// Plans [B, P, T_f, 2], m (planning model); `None` for the joint model.
    pub plans: Option<Tensor>,
    /// Current positions of the predicted agents [B, A, 2], m: the origin of the offsets.
    pub start_xy: Tensor,
    /// What the vector backbone reads (`None` for the paper backbone, which ignores it).
    pub scene: Option<SceneInput>,
}

/// The scenes of a batch in the vector backbone's frame: every valid agent point and map point,
/// packed (only real points; [`Segments`] say whose they are), the plans, and each example's
/// rotation back to the case frame. Slot `b A + a` is agent a of example b, slot `b M + e` its
/// map element e, with A and M the most any example of the batch has (at most the backbone's
/// [`crate::model::VectorConfig`] sizes): padding slots are masked, so how many there are
/// changes no real token.
#[derive(Debug, Clone)]
pub struct SceneInput {
    /// Agent slots per example, A.
    pub agents: usize,
    /// Map-element slots per example, M.
    pub map_elements: usize,
    /// Agent points [N_a, [`AGENT_FEATURES`]].
    pub agent_points: Tensor,
    /// Which agent slot each run of agent points belongs to (B A slots).
    pub agent_segments: Arc<Segments>,
    /// Map points [N_m, [`MAP_FEATURES`]].
    pub map_points: Tensor,
    /// Which map slot each run of map points belongs to (B M slots).
    pub map_segments: Arc<Segments>,
    /// Which tokens attention may look at and which agents it computes: keys [B, A + M]
    /// row-major (per example its agents, then its map elements), queries the agents [B, A].
    pub mask: AttentionMask,
    /// The plans in the frame [B, P, T_f 2] (planning model; `None` for the joint model).
    pub plans: Option<Tensor>,
    /// Each example's (cos, sin) of the object's heading: the rotation from the frame back to
    /// the case frame.
    pub rotations: Arc<Vec<[f32; 2]>>,
}
