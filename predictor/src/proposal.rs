//! Training examples for the `pdm` planner: a case with the planner's proposals at its start,
//! the object's true future under each (the reactor's answer, as the planner's oracle runs the
//! world), what the scorer knows of each proposal ([`ProposalGeometry`]) and the best proposal
//! under the true futures. Their batches are [`crate::batch::ProposalBatch`], their loss terms
//! [`crate::loss::proposal_terms`].

use scenarios::case::Case;

use crate::error::PredictorError;
use crate::example::Observed;
use crate::pdm_score::{ProposalGeometry, overlaps_now};
use crate::scene::Scene;

/// One example for the `pdm` planner (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct ProposalExample {
    /// Case id.
    pub case_id: String,
    /// The observed steps.
    pub observed: Observed,
    /// The proposals, T_f points each (case frame), m.
    pub proposals: Vec<Vec<[f32; 2]>>,
    /// What the scorer knows of each proposal.
    pub geometry: Vec<ProposalGeometry>,
    /// The object's position at the current step, m.
    pub object_start_xy_m: [f32; 2],
    /// The object's true future under each proposal, T_f points each, m.
    pub truths: Vec<Vec<[f32; 2]>>,
    /// Half extents of the ego's and the object's boxes, summed, m.
    pub half_sum_m: [f32; 2],
    /// Whether the object overlaps the ego now (the scorer passes it over).
    pub passed: bool,
    /// The step, s.
    pub step_s: f32,
    /// The best proposal under the true futures (the planner's choice with the oracle).
    pub best: usize,
    /// What the vector backbone reads of the case; `None` for the paper backbone.
    pub scene: Option<Scene>,
}

impl ProposalExample {
    /// An example of `case` with its `proposals` (T_f points each), their `geometry`, the
    /// object's true future under each and the `best` proposal's index. Errors naming the case
    /// when the counts differ, there is no proposal, a point is not finite or `best` is out of
    /// range.
    pub fn new(
        case: &Case,
        proposals: Vec<Vec<[f32; 2]>>,
        geometry: Vec<ProposalGeometry>,
        truths: Vec<Vec<[f32; 2]>>,
        best: usize,
    ) -> Result<Self, PredictorError> {
        let observed = Observed::from_case(case)?;
        let bad = |reason: String| PredictorError::Input {
            case: case.id.clone(),
            reason,
        };
        let n = proposals.len();
        if n == 0 || geometry.len() != n || truths.len() != n || best >= n {
            return Err(bad(format!(
                "{n} proposals, {} geometries, {} truths, best {best}",
                geometry.len(),
                truths.len()
            )));
        }
        let steps = case.future_steps();
        for (i, (p, t)) in proposals.iter().zip(&truths).enumerate() {
            let finite = |v: &[[f32; 2]]| v.iter().flatten().all(|x| x.is_finite());
            if p.len() != steps || t.len() != steps || !finite(p) || !finite(t) {
                return Err(bad(format!(
                    "proposal {i} or its truth is not {steps} finite points"
                )));
            }
        }
        let object_start = observed.object_current_xy_m();
        let ego_half = [0.5 * case.ego.length_m, 0.5 * case.ego.width_m];
        let object_half = [0.5 * case.object.length_m, 0.5 * case.object.width_m];
        Ok(Self {
            case_id: case.id.clone(),
            passed: overlaps_now(&geometry[0], ego_half, object_start, object_half),
            observed,
            proposals,
            geometry,
            object_start_xy_m: object_start,
            truths,
            half_sum_m: [ego_half[0] + object_half[0], ego_half[1] + object_half[1]],
            step_s: case.step_s,
            best,
            scene: None,
        })
    }

    /// The example with the scene of its case, for the vector backbone.
    pub fn with_scene(mut self, scene: Scene) -> Self {
        self.scene = Some(scene);
        self
    }
}
