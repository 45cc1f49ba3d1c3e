//! Case sets: interactive pairs read from files, or the embedded default synthetic set.

use std::collections::BTreeMap;
use std::path::PathBuf;

use rayon::prelude::*;
use scenarios::case::{Case, SkipReason, build_case};
use scenarios::synth::{GenerateConfig, Generator, MapSource};
use scenarios::{Scenario, ScenarioReader};

use super::seeds::{Stream, case_rng};

/// Generator seed of the embedded default evaluation set (fixed: the set is the same whatever
/// the run's seed).
pub const DEFAULT_SET_SEED: u64 = 2023;
/// Generator seed of the default training set: another seed, so training and evaluation
/// scenarios never coincide.
pub const DEFAULT_TRAIN_SEED: u64 = 2024;
/// Generator seed of the default validation set (per-epoch metrics during training).
pub const DEFAULT_VALIDATION_SEED: u64 = 2025;
/// Size of the embedded default set: the rarest plan class (conservative, about 0.6% under the
/// IDM reactor) needs about 50,000 cases to hold a few hundred (DESIGN.md, "Pitfalls").
pub const DEFAULT_SET_CASES: u64 = 50_000;

/// The cases of a run and what was skipped on the way.
#[derive(Debug, Default)]
pub struct CaseSet {
    /// Where the cases came from, for the results file.
    pub source: String,
    /// The cases, in input order.
    pub cases: Vec<Case>,
    /// Scenarios or cases that could not be evaluated, by reason.
    pub skipped: BTreeMap<SkipReason, usize>,
}

impl CaseSet {
    fn push(&mut self, case: Result<Case, SkipReason>) {
        match case {
            Ok(case) => self.cases.push(case),
            Err(reason) => *self.skipped.entry(reason).or_default() += 1,
        }
    }

    /// The set for a joint (warning) task of `agents` agents: each case keeps the
    /// `agents - 2` nearest others that are valid throughout ([`Case::with_others`]; none for
    /// the pair alone), and cases with fewer are skipped as `too_few_agents`. Warning scores
    /// every agent a case carries, so warning sets always pass through here.
    pub fn with_agents(self, agents: usize) -> CaseSet {
        let mut set = CaseSet {
            source: if agents > 2 {
                format!("{} ({agents} agents per case)", self.source)
            } else {
                self.source
            },
            skipped: self.skipped,
            cases: Vec::with_capacity(self.cases.len()),
        };
        for case in self.cases {
            set.push(case.with_others(agents.saturating_sub(2)));
        }
        set
    }
}

fn case_of(scenario: &Scenario, run_seed: u64) -> Result<Case, SkipReason> {
    build_case(
        scenario,
        &mut case_rng(run_seed, &scenario.id, Stream::EgoChoice),
    )
}

/// The cases of every scenario in `paths` (files or folders, read as `sim scenarios` reads
/// them). Each scenario's `objects_of_interest` pair is its case.
pub fn load_case_set(paths: &[PathBuf], run_seed: u64) -> scenarios::Result<CaseSet> {
    let (files, _ignored) = scenarios::expand_paths(paths)?;
    let mut set = CaseSet {
        source: paths
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        ..CaseSet::default()
    };
    for path in files {
        for item in ScenarioReader::open(&path)? {
            set.push(case_of(&item?.value, run_seed));
        }
    }
    Ok(set)
}

/// The embedded default evaluation set: `count` synthetic pairs on procedural maps with the
/// fixed seed [`DEFAULT_SET_SEED`].
pub fn default_case_set(
    count: u64,
    run_seed: u64,
) -> Result<CaseSet, scenarios::synth::SynthError> {
    synthetic_case_set(DEFAULT_SET_SEED, count, run_seed)
}

/// `count` synthetic pairs on procedural maps from generator seed `generator_seed`, generated in
/// parallel (the same set whatever the thread count).
pub fn synthetic_case_set(
    generator_seed: u64,
    count: u64,
    run_seed: u64,
) -> Result<CaseSet, scenarios::synth::SynthError> {
    synthetic_case_set_with_background(generator_seed, count, run_seed, 0)
}

/// [`synthetic_case_set`] with `background_agents` extra vehicles per scenario (the other
/// agents of a multi-agent warning task).
pub fn synthetic_case_set_with_background(
    generator_seed: u64,
    count: u64,
    run_seed: u64,
    background_agents: usize,
) -> Result<CaseSet, scenarios::synth::SynthError> {
    let config = GenerateConfig {
        seed: generator_seed,
        maps: MapSource::Procedural,
        background_agents,
    };
    let generator = Generator::new(config, &[])?;
    let cases: Vec<Result<Case, SkipReason>> = (0..count)
        .into_par_iter()
        .map(|i| case_of(&generator.scenario(i), run_seed))
        .collect();
    let mut set = CaseSet {
        source: if background_agents > 0 {
            format!(
                "synthetic set ({count} procedural pairs with {background_agents} background vehicles, generator seed {generator_seed})"
            )
        } else {
            format!("synthetic set ({count} procedural pairs, generator seed {generator_seed})")
        },
        ..CaseSet::default()
    };
    for case in cases {
        set.push(case);
    }
    Ok(set)
}

/// Splits a set into training and validation cases by a stable hash of the case id: about one
/// case in `every` goes to validation, whatever the order and the seed (recorded in the model's
/// sidecar through the set's `source`).
pub fn split_for_validation(set: CaseSet, every: u64) -> (CaseSet, CaseSet) {
    let mut train = CaseSet {
        source: format!("{} (training split: id hash % {every} != 0)", set.source),
        skipped: set.skipped.clone(),
        ..CaseSet::default()
    };
    let mut validation = CaseSet {
        source: format!("{} (validation split: id hash % {every} == 0)", set.source),
        ..CaseSet::default()
    };
    for case in set.cases {
        let hash = super::seeds::case_seed(0, &case.id, super::seeds::Stream::Split);
        if hash.is_multiple_of(every) {
            validation.cases.push(case)
        } else {
            train.cases.push(case)
        }
    }
    (train, validation)
}
