//! The planner's one error type: bad cases, bad forecasts, mismatched inputs and undefined
//! metrics. Every variant says what was wrong and where (sample, step, index or class).

/// What went wrong in the planner.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The case has no future step after its current one (or its current index lies past the
    /// ego's track), so no plan can be built.
    #[error("case {case}: current step {current} leaves no future in {steps} ego steps")]
    NoFuture {
        /// Case id.
        case: String,
        /// The case's current step index.
        current: usize,
        /// Number of ego steps in the case.
        steps: usize,
    },
    /// The ego is not valid at a step from the current one on (plans follow all of it).
    #[error("case {case}: ego invalid at step {step}")]
    InvalidEgoStep {
        /// Case id.
        case: String,
        /// Step index (in the case's steps).
        step: usize,
    },
    /// A case value (a position, the step period or the current speed) is not finite or out
    /// of range.
    #[error("case {case}: {what}")]
    BadCase {
        /// Case id.
        case: String,
        /// What was wrong.
        what: String,
    },
    /// A forecast without samples.
    #[error("forecast has no samples")]
    NoSamples,
    /// A sample without steps.
    #[error("forecast sample {sample} has no steps")]
    EmptySample {
        /// Sample index.
        sample: usize,
    },
    /// Samples of different lengths (all must have the first sample's length).
    #[error("forecast sample {sample} has {found} steps, expected {expected}")]
    SampleLength {
        /// Sample index.
        sample: usize,
        /// Steps of sample 0.
        expected: usize,
        /// Steps of this sample.
        found: usize,
    },
    /// A coordinate that is NaN or infinite.
    #[error("{what} sample {sample} step {step}: non-finite position")]
    NonFinitePosition {
        /// Which trajectory set ("object", "ego").
        what: &'static str,
        /// Sample index.
        sample: usize,
        /// Step index.
        step: usize,
    },
    /// Joint forecasts whose ego and object sets have different sample counts.
    #[error("joint forecast has {ego} ego samples and {object} object samples")]
    JointSampleCount {
        /// Ego samples.
        ego: usize,
        /// Object samples.
        object: usize,
    },
    /// Not one truth per agent of a joint forecast.
    #[error("joint forecast of {forecast} agents scored against {truths} true futures")]
    AgentCount {
        /// Agents in the forecast.
        forecast: usize,
        /// True futures given.
        truths: usize,
    },
    /// Not one weight per sample.
    #[error("forecast has {samples} samples but {weights} weights")]
    WeightCount {
        /// Samples.
        samples: usize,
        /// Weights.
        weights: usize,
    },
    /// A weight that is negative, NaN or infinite.
    #[error("forecast weight {sample} is {weight}, not a finite value >= 0")]
    BadWeight {
        /// Sample index.
        sample: usize,
        /// The weight.
        weight: f32,
    },
    /// Weights that do not sum to 1 within [`crate::forecast::WEIGHT_SUM_TOLERANCE`].
    #[error("forecast weights sum to {sum}, not 1")]
    WeightSum {
        /// Their sum (accumulated in f64).
        sum: f64,
    },
    /// Two trajectories that must have one point per future step have different lengths.
    #[error("{what}: {found} steps, expected {expected}")]
    StepMismatch {
        /// What was compared.
        what: &'static str,
        /// Steps of the reference (the plan, or the truth).
        expected: usize,
        /// Steps found.
        found: usize,
    },
    /// Plans not in class order ([`scenarios::case::PlanKind::ALL`]), so that position i would
    /// not be class i.
    #[error("plan {index} is {found:?}, out of class order")]
    PlanOrder {
        /// Position in the plan array.
        index: usize,
        /// The kind found there.
        found: scenarios::case::PlanKind,
    },
    /// A utility parameter out of range (d_safe, d_warn, beta, a softmax temperature).
    #[error("parameter {name} = {value} is out of range ({expected})")]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// Labels and scores of different lengths.
    #[error("{labels} labels but {scores} scores")]
    LengthMismatch {
        /// Labels.
        labels: usize,
        /// Score rows.
        scores: usize,
    },
    /// A class label outside `0..classes`.
    #[error("label {label} at index {index} is not one of {classes} classes")]
    LabelOutOfRange {
        /// Position in the inputs.
        index: usize,
        /// The label.
        label: usize,
        /// Number of classes.
        classes: usize,
    },
    /// A score that is NaN or infinite.
    #[error("score at index {index} is not finite")]
    NonFiniteScore {
        /// Position in the inputs.
        index: usize,
    },
    /// A class with no sample, so an AUC that needs it is undefined. For a binary AUC, class 1
    /// is the positive label and class 0 the negative one.
    #[error("class {class} has no sample: the AUC is undefined")]
    MissingClass {
        /// The missing class.
        class: usize,
    },
    /// Fewer than two classes for a one-vs-one AUC.
    #[error("a one-vs-one AUC needs at least 2 classes, got {classes}")]
    TooFewClasses {
        /// Number of classes.
        classes: usize,
    },
    /// A mean over no values.
    #[error("no {what} to average")]
    NothingToAverage {
        /// What was averaged.
        what: &'static str,
    },
    /// A task name that is not `planning`, `altruistic` or `warning`.
    #[error("unknown task {name:?}: expected planning, altruistic or warning")]
    UnknownTask {
        /// The name given.
        name: String,
    },
}

/// The planner's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
