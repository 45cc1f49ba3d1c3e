//! `--stratify N`: an evaluation set with N cases of each ground-truth class, so that the rare
//! classes (under IDM 0.6% of cases are conservative) weigh as much as the common one.
//!
//! The pool is a separate synthetic set (generator seed [`STRATIFY_POOL_SEED`], never the
//! training, validation or default evaluation set) of `pool` pairs, larger than the natural
//! set. Every pool case's truth is computed under the run's task and reactor (its optimal
//! plan, or its warning label); for each class its cases are ordered by a hash of the run's
//! seed and the case id ([`Stream::Stratify`]) and the first N are drawn, so the draw depends
//! on neither the thread count nor the order cases were generated in. The drawn cases are then
//! scored like any set, in generator order. The pool is generated in chunks and only the
//! (index, id, class) of each case is kept, so its memory does not grow with its size.
//! Results are reported beside the natural set's, never in place of them.

use rayon::prelude::*;
use scenarios::synth::{GenerateConfig, MapSource};

use super::agents::Agents;
use super::dataset::{CaseSet, synthetic_cases_at, synthetic_index};
use super::evaluate::{EvalSettings, Truth, case_truth};
use super::seeds::{Stream, case_seed};
use crate::{Error, Result};

/// Generator seed of the stratified sets' pool.
pub const STRATIFY_POOL_SEED: u64 = 2026;
/// Pool size by default: under IDM about 0.6% of pairs are conservative, so 200,000 hold about
/// 1,200 of the rarest class.
pub const DEFAULT_STRATIFY_POOL: u64 = 200_000;
/// Pool pairs generated and scored at a time.
const CHUNK: u64 = 10_000;

/// What `--stratify` asks for: cases per class, from a pool of this many pairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StratifySpec {
    /// Cases drawn per ground-truth class (>= 1).
    pub per_class: usize,
    /// Pairs in the pool.
    pub pool: u64,
}

/// The drawn set, and the pool's class counts and description.
pub struct Drawn {
    /// The drawn cases, in generator order, prepared for the task's agents.
    pub set: CaseSet,
    /// Cases per class in the pool (parked egos and skipped cases not counted).
    pub pool_class_counts: Vec<usize>,
    /// The pool, in words.
    pub pool: String,
}

/// The class of a truth: the optimal plan's index, or the warning label (1: near collision).
fn class_of(truth: &Truth) -> usize {
    match truth {
        Truth::Plans { optimal, .. } => optimal.kind as usize,
        Truth::Warning { label, .. } => usize::from(*label),
    }
}

/// Draws `spec.per_class` cases of each class of `settings.task` from the pool (see the module
/// doc). Errors when the pool holds fewer than that in some class, or a case cannot be scored.
pub fn draw(spec: StratifySpec, settings: &EvalSettings, agents: &Agents) -> Result<Drawn> {
    let config = GenerateConfig {
        seed: STRATIFY_POOL_SEED,
        maps: MapSource::Procedural,
        background_agents: agents.background(),
    };
    let classes = if settings.task.is_planning() { 3 } else { 2 };
    let reactor = settings.reactor.reactor();
    let utility = settings.task.plan_utility();
    // (hash, index, class) of every pool case with a truth.
    let mut pooled: Vec<(u64, u64, usize)> = Vec::new();
    let mut start = 0;
    while start < spec.pool {
        let indices: Vec<u64> = (start..(start + CHUNK).min(spec.pool)).collect();
        start += CHUNK;
        let set = agents.prepare(synthetic_cases_at(
            config,
            &indices,
            settings.seed,
            String::new(),
        )?);
        let chunk: Vec<Option<(u64, u64, usize)>> = set
            .cases
            .par_iter()
            .map(|case| {
                let truth = case_truth(case, settings, utility.as_deref(), reactor.as_ref())?;
                let index = synthetic_index(&case.id, STRATIFY_POOL_SEED).ok_or_else(|| {
                    Error::NotSynthetic {
                        case: case.id.clone(),
                        seed: STRATIFY_POOL_SEED,
                    }
                })?;
                let hash = case_seed(settings.seed, &case.id, Stream::Stratify);
                Ok(truth.map(|t| (hash, index, class_of(&t))))
            })
            .collect::<Result<_>>()?;
        pooled.extend(chunk.into_iter().flatten());
    }
    let mut counts = vec![0usize; classes];
    for &(_, _, class) in &pooled {
        counts[class] += 1;
    }
    if let Some(class) = counts.iter().position(|&c| c < spec.per_class) {
        return Err(Error::Stratify {
            per_class: spec.per_class,
            reason: format!(
                "the pool of {} pairs holds {} cases of class {class} (classes {counts:?}); \
                 raise --stratify-pool",
                spec.pool, counts[class]
            ),
        });
    }
    pooled.sort_unstable();
    let mut taken = vec![0usize; classes];
    let mut chosen: Vec<u64> = Vec::with_capacity(spec.per_class * classes);
    for &(_, index, class) in &pooled {
        if taken[class] < spec.per_class {
            taken[class] += 1;
            chosen.push(index);
        }
    }
    chosen.sort_unstable();
    let pool = format!(
        "a pool of {} synthetic procedural pairs (generator seed {STRATIFY_POOL_SEED})",
        spec.pool
    );
    let set = agents.prepare(synthetic_cases_at(
        config,
        &chosen,
        settings.seed,
        format!("{} cases per class drawn from {pool}", spec.per_class),
    )?);
    Ok(Drawn {
        set,
        pool_class_counts: counts,
        pool,
    })
}
