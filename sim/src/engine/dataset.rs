//! Case sets: interactive pairs read from files, or the embedded default synthetic set.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::Arc;

use rayon::iter::Either;
use rayon::prelude::*;
use scenarios::case::{Case, CasePair, SkipReason, build_case};
use scenarios::case_map::MapBudget;
use scenarios::synth::{GenerateConfig, Generator, MapSource};
use scenarios::{RoadMap, Scenario, ScenarioReader};

use super::case_cache;
use super::seeds::{Stream, case_rng};
use crate::{Error, Result};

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

/// Where a set's scenarios can be read again. Cases do not carry their map (about 16 KB per
/// synthetic case, 800 MB for the default set), so the few cases a recording shows get it back
/// from here.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum ScenarioSource {
    /// No source: maps cannot be recovered (a set built by hand).
    #[default]
    Unknown,
    /// Synthetic pairs on procedural maps: scenario `synth-{seed}-{index}-{kind}` is
    /// `Generator::scenario(index)` of this configuration, regenerated exactly.
    Synthetic(GenerateConfig),
    /// Scenario files, re-read and matched by scenario id (the first scenario with the id).
    Files(Vec<PathBuf>),
}

/// The cases of a run and what was skipped on the way.
#[derive(Debug, Default)]
pub struct CaseSet {
    /// Where the cases came from, for the results file.
    pub source: String,
    /// Where the scenarios can be read again (for the maps of recorded cases).
    pub scenarios: ScenarioSource,
    /// The cases, in input order.
    pub cases: Vec<Case>,
    /// Scenarios or cases that could not be evaluated, by reason.
    pub skipped: BTreeMap<SkipReason, usize>,
}

impl CaseSet {
    /// Adds a case, or counts why there is none.
    pub(crate) fn push(&mut self, case: Result<Case, SkipReason>) {
        match case {
            Ok(case) => self.cases.push(case),
            Err(reason) => *self.skipped.entry(reason).or_default() += 1,
        }
    }

    /// The road maps of the scenarios with these ids (scenario ids are case ids), in the order
    /// given, recovered from [`CaseSet::scenarios`]: regenerated for synthetic sets, re-read for
    /// files (one pass over the files whatever the number of ids).
    pub fn maps_of(&self, case_ids: &[&str]) -> Result<Vec<RoadMap>> {
        match &self.scenarios {
            ScenarioSource::Unknown => Err(Error::NoSource {
                case: case_ids.first().copied().unwrap_or_default().to_string(),
            }),
            ScenarioSource::Synthetic(config) => {
                let generator = Generator::new(*config, &[])?;
                case_ids
                    .iter()
                    .map(|id| {
                        let scenario = synthetic_index(id, config.seed)
                            .map(|index| generator.scenario(index))
                            .filter(|s| s.id == *id)
                            .ok_or_else(|| Error::NotSynthetic {
                                case: id.to_string(),
                                seed: config.seed,
                            })?;
                        Ok(scenario.map)
                    })
                    .collect()
            }
            ScenarioSource::Files(paths) => maps_from_files(paths, case_ids),
        }
    }
}

impl CaseSet {
    /// The set with every case's map around the pair ([`Case::with_map`] in `budget`),
    /// recovered from [`CaseSet::scenarios`] as [`CaseSet::maps_of`] does, but without holding
    /// more than one full map per thread: synthetic maps are regenerated in parallel, files
    /// are read once in a stream. Errors as [`CaseSet::maps_of`] (no source, an id not found).
    pub fn with_maps(mut self, budget: &MapBudget) -> Result<CaseSet> {
        match &self.scenarios {
            ScenarioSource::Unknown => {
                if let Some(case) = self.cases.first() {
                    return Err(Error::NoSource {
                        case: case.id.clone(),
                    });
                }
            }
            ScenarioSource::Synthetic(config) => {
                let generator = Generator::new(*config, &[])?;
                let seed = config.seed;
                self.cases = std::mem::take(&mut self.cases)
                    .into_par_iter()
                    .map(|case| {
                        let scenario = synthetic_index(&case.id, seed)
                            .map(|index| generator.scenario(index))
                            .filter(|s| s.id == case.id)
                            .ok_or_else(|| Error::NotSynthetic {
                                case: case.id.clone(),
                                seed,
                            })?;
                        Ok(case.with_map(&scenario.map, budget))
                    })
                    .collect::<Result<_>>()?;
            }
            ScenarioSource::Files(paths) => {
                let paths = paths.clone();
                // Cases by id; the first scenario with an id gives the map of its cases.
                let mut waiting: BTreeMap<String, Vec<usize>> = BTreeMap::new();
                for (i, case) in self.cases.iter().enumerate() {
                    waiting.entry(case.id.clone()).or_default().push(i);
                }
                let mut mapped = vec![false; self.cases.len()];
                let (files, _ignored) = scenarios::expand_paths(&paths)?;
                'files: for path in files {
                    for item in ScenarioReader::open(&path)? {
                        let scenario = item?.value;
                        for i in waiting.remove(&scenario.id).unwrap_or_default() {
                            let map = self.cases[i].map_around(&scenario.map, budget);
                            self.cases[i].map = Some(Arc::new(map));
                            mapped[i] = true;
                        }
                        if waiting.is_empty() {
                            break 'files;
                        }
                    }
                }
                if let Some(i) = mapped.iter().position(|&m| !m) {
                    return Err(Error::NotFound {
                        case: self.cases[i].id.clone(),
                        paths: joined(&paths),
                    });
                }
            }
        }
        Ok(self)
    }
}

/// The generator index in a synthetic id `synth-{seed}-{index}-{kind}`, when the seed matches.
pub(crate) fn synthetic_index(id: &str, seed: u64) -> Option<u64> {
    let rest = id.strip_prefix("synth-")?;
    let (id_seed, rest) = rest.split_once('-')?;
    let (index, _kind) = rest.split_once('-')?;
    (id_seed.parse::<u64>().ok()? == seed).then_some(())?;
    index.parse().ok()
}

fn maps_from_files(paths: &[PathBuf], case_ids: &[&str]) -> Result<Vec<RoadMap>> {
    let wanted: BTreeSet<&str> = case_ids.iter().copied().collect();
    let mut found: BTreeMap<String, RoadMap> = BTreeMap::new();
    let (files, _ignored) = scenarios::expand_paths(paths)?;
    'files: for path in files {
        for item in ScenarioReader::open(&path)? {
            let scenario = item?.value;
            if wanted.contains(scenario.id.as_str()) && !found.contains_key(&scenario.id) {
                found.insert(scenario.id, scenario.map);
                if found.len() == wanted.len() {
                    break 'files;
                }
            }
        }
    }
    case_ids
        .iter()
        .map(|id| {
            found.get(*id).cloned().ok_or_else(|| Error::NotFound {
                case: id.to_string(),
                paths: joined(paths),
            })
        })
        .collect()
}

pub(crate) fn joined(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

pub(crate) fn case_of(scenario: &Scenario, run_seed: u64) -> Result<Case, SkipReason> {
    build_case(
        scenario,
        &mut case_rng(run_seed, &scenario.id, Stream::EgoChoice),
    )
}

/// The cases of every scenario in `paths` (files or folders, read as `sim scenarios` reads
/// them). Each scenario's `objects_of_interest` pair is its case.
pub fn load_case_set(paths: &[PathBuf], run_seed: u64) -> Result<CaseSet> {
    let mut set = CaseSet {
        source: joined(paths),
        scenarios: ScenarioSource::Files(paths.to_vec()),
        ..CaseSet::default()
    };
    read_cases(paths, run_seed, None, |_, case| set.push(case))?;
    Ok(set)
}

/// Streams the scenarios of `paths` in input order and gives `each` the case of every one whose
/// id `wanted` keeps (all when `None`), with its place among all the inputs (records of the
/// files in turn, a JSON file one); the others are passed over by their id
/// ([`scenarios::Pending::scenario_id`]), not decoded. Returns how many inputs there were.
pub(crate) fn read_cases(
    paths: &[PathBuf],
    run_seed: u64,
    wanted: Option<&dyn Fn(&str) -> bool>,
    mut each: impl FnMut(usize, Result<Case, SkipReason>),
) -> Result<usize> {
    let (files, _ignored) = scenarios::expand_paths(paths)?;
    let mut inputs = 0;
    for path in files {
        let mut reader = ScenarioReader::open(&path)?;
        while let Some(pending) = reader.next_pending() {
            let pending = pending?;
            let place = inputs;
            inputs += 1;
            // An id that cannot be read is decoded, so that the error says what is wrong.
            if let Some(wanted) = wanted
                && pending.scenario_id().is_some_and(|id| !wanted(&id))
            {
                continue;
            }
            let scenario = pending.decode()?.value;
            // A record whose id could not be read cheaply but decodes is kept by its id too.
            if wanted.is_none_or(|wanted| wanted(&scenario.id)) {
                each(place, case_of(&scenario, run_seed));
            }
        }
    }
    Ok(inputs)
}

/// The embedded default evaluation set: `count` synthetic pairs on procedural maps with the
/// fixed seed [`DEFAULT_SET_SEED`].
pub fn default_case_set(count: u64, run_seed: u64) -> Result<CaseSet> {
    synthetic_case_set(DEFAULT_SET_SEED, count, run_seed)
}

/// `count` synthetic pairs on procedural maps from generator seed `generator_seed`, generated in
/// parallel (the same set whatever the thread count).
pub fn synthetic_case_set(generator_seed: u64, count: u64, run_seed: u64) -> Result<CaseSet> {
    synthetic_case_set_with_background(generator_seed, count, run_seed, 0)
}

/// [`synthetic_case_set`] with `background_agents` extra vehicles per scenario (the other
/// agents of a multi-agent warning task).
pub fn synthetic_case_set_with_background(
    generator_seed: u64,
    count: u64,
    run_seed: u64,
    background_agents: usize,
) -> Result<CaseSet> {
    let (config, source) = synthetic_spec(generator_seed, count, background_agents);
    if background_agents == 0
        && count >= case_cache::CACHE_MIN_CASES
        && let Some(dir) = case_cache::cache_dir()
    {
        return cached_case_set(&dir, config, count, run_seed, source);
    }
    let indices: Vec<u64> = (0..count).collect();
    synthetic_cases_at(config, &indices, run_seed, source)
}

/// The generator of `count` procedural pairs of seed `generator_seed` with `background_agents`
/// background vehicles, and the set's source in words.
pub(crate) fn synthetic_spec(
    generator_seed: u64,
    count: u64,
    background_agents: usize,
) -> (GenerateConfig, String) {
    let config = GenerateConfig {
        seed: generator_seed,
        maps: MapSource::Procedural,
        background_agents,
    };
    let source = if background_agents > 0 {
        format!(
            "synthetic set ({count} procedural pairs with {background_agents} background vehicles, generator seed {generator_seed})"
        )
    } else {
        format!("synthetic set ({count} procedural pairs, generator seed {generator_seed})")
    };
    (config, source)
}

/// The first `count` pairs of `config` from the case cache in `dir` ([`super::case_cache`]),
/// generated and stored there first when the cache has no valid file of them: the same set as
/// [`synthetic_cases_at`] over `0..count`.
pub fn cached_case_set(
    dir: &std::path::Path,
    config: GenerateConfig,
    count: u64,
    run_seed: u64,
    source: String,
) -> Result<CaseSet> {
    let generator = Generator::new(config, &[])?;
    let path = case_cache::cache_file(dir, config.seed, count);
    let entries = match case_cache::load(&path, &generator, count) {
        Some(entries) => entries,
        None => {
            let entries: Vec<case_cache::Entry> = (0..count)
                .into_par_iter()
                .map(|i| CasePair::of(&generator.scenario(i)))
                .collect();
            // The cache only saves time: a folder that cannot be written changes nothing.
            let _ = case_cache::store(&path, config.seed, &entries);
            entries
        }
    };
    let cases = entries.into_par_iter().map(|entry| {
        let pair = entry?;
        let mut rng = case_rng(run_seed, &pair.id, Stream::EgoChoice);
        pair.into_case(&mut rng)
    });
    Ok(set_of(cases, ScenarioSource::Synthetic(config), source))
}

/// The synthetic pairs of generator `config` at `indices` (in that order), generated in
/// parallel, as a set described by `source`.
pub fn synthetic_cases_at(
    config: GenerateConfig,
    indices: &[u64],
    run_seed: u64,
    source: String,
) -> Result<CaseSet> {
    let cases = synthetic_cases(config, indices, run_seed)?;
    Ok(set_of(
        cases.into_par_iter(),
        ScenarioSource::Synthetic(config),
        source,
    ))
}

/// The set of `cases` (in their order) and the count of each reason for none, gathered on
/// every thread (each case moved once: tens of thousands of them).
fn set_of(
    cases: impl ParallelIterator<Item = Result<Case, SkipReason>>,
    scenarios: ScenarioSource,
    source: String,
) -> CaseSet {
    let (cases, reasons): (Vec<Case>, Vec<SkipReason>) = cases.partition_map(|case| match case {
        Ok(case) => Either::Left(case),
        Err(reason) => Either::Right(reason),
    });
    let mut set = CaseSet {
        source,
        scenarios,
        cases,
        ..CaseSet::default()
    };
    for reason in reasons {
        set.push(Err(reason));
    }
    set
}

/// The cases of generator `config`'s scenarios at `indices`, in that order, generated in
/// parallel (the same whatever the thread count).
pub(crate) fn synthetic_cases(
    config: GenerateConfig,
    indices: &[u64],
    run_seed: u64,
) -> Result<Vec<Result<Case, SkipReason>>> {
    let generator = Generator::new(config, &[])?;
    Ok(indices
        .par_iter()
        .map(|&i| case_of(&generator.scenario(i), run_seed))
        .collect())
}

/// Splits a set into training and validation cases by a stable hash of the case id: about one
/// case in `every` goes to validation, whatever the order and the seed (recorded in the model's
/// sidecar through the set's `source`).
pub fn split_for_validation(set: CaseSet, every: u64) -> (CaseSet, CaseSet) {
    let mut train = CaseSet {
        source: format!("{} (training split: id hash % {every} != 0)", set.source),
        scenarios: set.scenarios.clone(),
        skipped: set.skipped.clone(),
        ..CaseSet::default()
    };
    let mut validation = CaseSet {
        source: format!("{} (validation split: id hash % {every} == 0)", set.source),
        scenarios: set.scenarios.clone(),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_ids_give_their_index_for_their_seed_only() {
        assert_eq!(synthetic_index("synth-2023-17-four_way", 2023), Some(17));
        assert_eq!(
            synthetic_index("synth-2023-17-four_way_curved", 2023),
            Some(17)
        );
        assert_eq!(synthetic_index("synth-2024-17-four_way", 2023), None);
        assert_eq!(synthetic_index("womd-abc", 2023), None);
    }

    #[test]
    fn synthetic_maps_are_regenerated_exactly() {
        let set = synthetic_case_set(7, 6, 0).unwrap();
        let config = match &set.scenarios {
            ScenarioSource::Synthetic(config) => *config,
            other => panic!("unexpected source {other:?}"),
        };
        let generator = Generator::new(config, &[]).unwrap();
        let ids: Vec<&str> = set.cases.iter().rev().map(|c| c.id.as_str()).collect();
        let maps = set.maps_of(&ids).unwrap();
        for (id, map) in ids.iter().zip(&maps) {
            let index = synthetic_index(id, 7).unwrap();
            assert_eq!(*map, generator.scenario(index).map, "{id}");
        }
    }

    #[test]
    fn cases_get_their_own_map_around_the_pair() {
        let set = synthetic_case_set(7, 6, 0).unwrap();
        let budget = MapBudget::default();
        let ids: Vec<String> = set.cases.iter().map(|c| c.id.clone()).collect();
        let id_refs: Vec<&str> = ids.iter().map(String::as_str).collect();
        let maps = set.maps_of(&id_refs).unwrap();
        let with = set.with_maps(&budget).unwrap();
        for (case, map) in with.cases.iter().zip(&maps) {
            let got = case.map.as_deref().expect("a map");
            assert_eq!(*got, case.map_around(map, &budget), "{}", case.id);
            // Every procedural junction has lanes near the pair, within the budget.
            assert!(got.lanes().count() > 0, "{}", case.id);
            assert!(got.elements.len() <= budget.elements);
        }
        let e = CaseSet {
            cases: with.cases,
            ..CaseSet::default()
        }
        .with_maps(&budget)
        .unwrap_err();
        assert!(e.to_string().contains("has no source"), "{e}");
    }

    #[test]
    fn cached_sets_are_the_generated_sets() {
        let dir = tempfile::tempdir().unwrap();
        let config = GenerateConfig {
            seed: 9,
            maps: MapSource::Procedural,
            background_agents: 0,
        };
        let indices: Vec<u64> = (0..40).collect();
        for run_seed in [0, 3] {
            let want = synthetic_cases_at(config, &indices, run_seed, "s".into()).unwrap();
            // The first call generates and stores, the second reads the file back.
            for _ in 0..2 {
                let got = cached_case_set(dir.path(), config, 40, run_seed, "s".into()).unwrap();
                assert_eq!(got.cases, want.cases);
                assert_eq!(got.skipped, want.skipped);
                assert_eq!(got.scenarios, want.scenarios);
            }
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn unknown_ids_and_sources_are_clear_errors() {
        let set = synthetic_case_set(7, 2, 0).unwrap();
        let e = set.maps_of(&["synth-8-0-four_way"]).unwrap_err();
        assert!(e.to_string().contains("generator seed 7"), "{e}");
        let e = CaseSet::default().maps_of(&["x"]).unwrap_err();
        assert!(
            e.to_string().contains("case x: the case set has no source"),
            "{e}"
        );
        let e = maps_from_files(&[], &["x"]).unwrap_err();
        assert!(
            e.to_string().contains("case x: no scenario with this id"),
            "{e}"
        );
    }
}
