//! The one error type of the crate.

/// Why a reactor could not answer a plan, or a reactor could not be built.
///
/// Messages end with the case they concern (`(case ID)`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReactorError {
    /// The plan does not have one point per future step.
    #[error("plan has {got} points, expected one per future step, {expected} (case {case_id})")]
    PlanLength {
        /// The case.
        case_id: String,
        /// The case's future steps.
        expected: usize,
        /// Points in the plan.
        got: usize,
    },
    /// A coordinate that must be a number is NaN or infinite.
    #[error("{what} is not finite at step {step} (case {case_id})")]
    NonFinite {
        /// The case.
        case_id: String,
        /// What holds it: `"plan"` (step index into the plan), `"ego"` or `"object"` (step
        /// index into the log).
        what: &'static str,
        /// The step.
        step: usize,
    },
    /// An agent is not valid at a step a reactor needs: the ego at the current step, the
    /// object from the current step to the end.
    #[error("{agent} is not valid at step {step} (case {case_id})")]
    InvalidStep {
        /// The case.
        case_id: String,
        /// `"ego"` or `"object"`.
        agent: &'static str,
        /// The step (index into the log).
        step: usize,
    },
    /// The case's step period is not a positive number.
    #[error("step period {step_s} s is not a positive number (case {case_id})")]
    StepPeriod {
        /// The case.
        case_id: String,
        /// The step period, s.
        step_s: f32,
    },
    /// The agents' per-step vectors disagree in length, or the current step is past the end.
    #[error(
        "inconsistent layout: ego has {ego_steps} steps, object {object_steps}, current step \
         {current} (case {case_id})"
    )]
    Layout {
        /// The case.
        case_id: String,
        /// Length of the ego's shortest per-step vector.
        ego_steps: usize,
        /// Length of the object's shortest per-step vector.
        object_steps: usize,
        /// The case's current step index.
        current: usize,
    },
    /// An agent's box size is negative or not finite.
    #[error("{agent} box {length_m} m x {width_m} m is not a valid size (case {case_id})")]
    BoxSize {
        /// The case.
        case_id: String,
        /// `"ego"` or `"object"`.
        agent: &'static str,
        /// Box length, m.
        length_m: f32,
        /// Box width, m.
        width_m: f32,
    },
    /// IDM parameters out of their domain.
    #[error("invalid IDM parameters for {object}: {problem}")]
    IdmParams {
        /// Which parameter set (`"vehicle"`, `"pedestrian"`, `"cyclist"`).
        object: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// A name that is not one of the choices.
    #[error("unknown {what} `{name}` (expected one of: {expected})")]
    UnknownName {
        /// What was being named (`"reactor"`, `"IDM preset"`).
        what: &'static str,
        /// The name given.
        name: String,
        /// The accepted names, comma-separated.
        expected: &'static str,
    },
    /// The reactor has no step-by-step form for closed-loop rollouts.
    #[error("the {reactor} reactor cannot drive a closed-loop rollout: {reason} (case {case_id})")]
    NoStepForm {
        /// The case.
        case_id: String,
        /// The reactor's name.
        reactor: &'static str,
        /// Why not, and what to use instead.
        reason: &'static str,
    },
}
