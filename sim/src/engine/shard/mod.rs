//! Sharded runs: `sim run --shard I/N` evaluates (open loop) or rolls out (closed loop) the cases whose id hashes to shard I of N
//! ([`shard_of`]: a pure function of the id, so every shard agrees on the split without talking
//! to the others) and writes a shard file ([`file`]); `sim merge` checks that the shards are
//! all there, once each, of one run, and computes the run's results from their case records
//! ([`merge`]), byte for byte what the single run writes.
//!
//! Without the flag, the shard comes from a job array's variables ([`Shard::from_env`]): Slurm's
//! `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN`) of `SLURM_ARRAY_TASK_COUNT`, or a
//! Kubernetes indexed job's `JOB_COMPLETION_INDEX` of [`SHARD_COUNT_VAR`] (Kubernetes exports
//! the index only, so the job sets the count, its `completions`, itself).

pub mod file;
pub mod input;
pub mod merge;

use scenarios::case::SkipReason;
use scenarios::case_map::MapBudget;
use serde::{Deserialize, Serialize};

use super::evaluate::{EvalSettings, Scorer, score_cases, skipped_names, tally};
use super::rollout::{Forecaster, RolloutSettings, roll_out};
use super::seeds::{Stream, case_seed};
use crate::{Error, Result};

use file::{ShardCases, ShardOf};
pub use file::{ShardFile, ShardHeader, ShardPart};
pub use input::{ShardInput, shard_input};
pub use merge::{Merged, merge};

/// The variable that gives the shard count beside Kubernetes' `JOB_COMPLETION_INDEX` (set it to
/// the job's `completions`).
pub const SHARD_COUNT_VAR: &str = "TIPSIM_SHARD_COUNT";

/// One shard of a run: the cases whose id hashes to `index` of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which shard, from 0.
    pub index: usize,
    /// Shards in all, at least 1.
    pub count: usize,
}

/// The shard of the case `case_id` among `count` (at least 1): the seed of the shard stream
/// ([`Stream::Shard`], run seed 0) of the id's [`shard_key`] modulo the count, so it depends on
/// the id alone.
pub fn shard_of(case_id: &str, count: usize) -> usize {
    (case_seed(0, shard_key(case_id), Stream::Shard) % count.max(1) as u64) as usize
}

/// The part of a case id that picks its shard: of a synthetic id `synth-{seed}-{index}-{kind}`
/// the stem `synth-{seed}-{index}`, the whole id otherwise. The kind is known only once the
/// scenario is generated (a draw that fails its checks is drawn again, maybe of another kind),
/// the stem before: so a shard of a synthetic set generates its own scenarios only.
pub fn shard_key(case_id: &str) -> &str {
    let stem = || {
        let rest = case_id.strip_prefix("synth-")?;
        let (seed, rest) = rest.split_once('-')?;
        let (index, _kind) = rest.split_once('-')?;
        let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
        (digits(seed) && digits(index))
            .then(|| &case_id[.."synth-".len() + seed.len() + 1 + index.len()])
    };
    stem().unwrap_or(case_id)
}

/// The shard among `count` of the synthetic scenario `index` of generator seed `seed`, before
/// it is generated: [`shard_of`] its id, whatever its kind.
pub fn synthetic_shard(seed: u64, index: u64, count: usize) -> usize {
    shard_of(&format!("synth-{seed}-{index}-"), count)
}

impl Shard {
    /// Shard `index` of `count`; `given` names where they came from, for the error when the
    /// count is 0 or the index not below it.
    pub fn new(index: usize, count: usize, given: &str) -> Result<Self> {
        if count == 0 || index >= count {
            return Err(Error::Shard {
                reason: format!(
                    "{given}: shard {index} of {count}: the count must be at least 1 and the index (from 0) below it"
                ),
            });
        }
        Ok(Self { index, count })
    }

    /// Whether the case `case_id` is this shard's.
    pub fn owns(&self, case_id: &str) -> bool {
        shard_of(case_id, self.count) == self.index
    }

    /// The shard of a Slurm array task or a Kubernetes indexed job, read through `var` (the
    /// environment: `|k| std::env::var(k).ok()`): `SLURM_ARRAY_TASK_ID` less
    /// `SLURM_ARRAY_TASK_MIN` (0 when unset) of `SLURM_ARRAY_TASK_COUNT`, else
    /// `JOB_COMPLETION_INDEX` of [`SHARD_COUNT_VAR`]; `None` when neither index is set. Errors
    /// name the variable and its value: a count that is missing, a value that is not a number,
    /// an index out of range (a Slurm array with a step, `--array=0-6:2`, cannot be a shard set).
    pub fn from_env(var: impl Fn(&str) -> Option<String>) -> Result<Option<Self>> {
        let number = |name: &str| -> Result<Option<usize>> {
            var(name)
                .map(|v| {
                    v.trim().parse::<usize>().map_err(|_| Error::Shard {
                        reason: format!("{name}={v:?} is not a whole number"),
                    })
                })
                .transpose()
        };
        let needed = |name: &str, beside: &str| -> Result<usize> {
            number(name)?.ok_or_else(|| Error::Shard {
                reason: format!("{beside} is set but {name} is not: it gives the shard count"),
            })
        };
        if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
            let count = needed("SLURM_ARRAY_TASK_COUNT", "SLURM_ARRAY_TASK_ID")?;
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let index = id.checked_sub(min).ok_or_else(|| Error::Shard {
                reason: format!("SLURM_ARRAY_TASK_ID={id} is below SLURM_ARRAY_TASK_MIN={min}"),
            })?;
            let given = format!(
                "SLURM_ARRAY_TASK_ID={id} less SLURM_ARRAY_TASK_MIN={min} of SLURM_ARRAY_TASK_COUNT={count}"
            );
            return Self::new(index, count, &given).map(Some);
        }
        if let Some(index) = number("JOB_COMPLETION_INDEX")? {
            let count = needed(SHARD_COUNT_VAR, "JOB_COMPLETION_INDEX")?;
            let given = format!("JOB_COMPLETION_INDEX={index} of {SHARD_COUNT_VAR}={count}");
            return Self::new(index, count, &given).map(Some);
        }
        Ok(None)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// `I/N`: shard I (from 0) of N.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let parsed = s
            .split_once('/')
            .and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)));
        let Some((index, count)) = parsed else {
            return Err(format!(
                "--shard {s:?}: expected I/N, shard I (from 0) of N"
            ));
        };
        Shard::new(index, count, &format!("--shard {s}")).map_err(|e| e.to_string())
    }
}

/// What a shard ran: its header's settings text and this shard.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardRun {
    /// The shard.
    pub shard: Shard,
    /// The run's settings in words, the same in every shard of the run
    /// ([`super::RunPlan::settings_text`]).
    pub settings: String,
    /// Where the results file keeps its case records after the merge.
    pub case_records: super::results::CaseRecords,
}

/// `input` with its cases given their maps when `maps`.
fn with_maps(input: ShardInput, maps: Option<&MapBudget>) -> Result<ShardInput> {
    Ok(match maps {
        Some(budget) => ShardInput {
            set: input.set.with_maps(budget)?,
            ..input
        },
        None => input,
    })
}

/// The open-loop scoring of `run.shard`'s cases, `input`, with `predictors` (the cases given
/// their maps first when `maps`): its shard file, and the table of its own cases.
pub fn score_shard(
    input: ShardInput,
    settings: &EvalSettings,
    predictors: &[Scorer],
    run: &ShardRun,
    maps: Option<&MapBudget>,
) -> Result<(ShardFile, String)> {
    let names: Vec<String> = predictors.iter().map(Scorer::name).collect();
    let input = with_maps(input, maps)?;
    let (mut scored, _) = score_cases(&input.set, settings, predictors, &[])?;
    for case in &mut scored.cases {
        case.index = input.places[case.index];
    }
    for index in &mut scored.parked {
        *index = input.places[*index];
    }
    let of = ShardOf::new(run, *settings, &input, names.clone());
    let parked = scored
        .parked
        .iter()
        .map(|&i| (i, SkipReason::ParkedEgo))
        .collect();
    let file = ShardFile::new(of, ShardCases::open_loop(&scored), parked);
    let skipped = skipped_names(&input.set.skipped);
    let own = tally(settings, &input.set.source, skipped, names, scored);
    Ok((file, own.table()))
}

/// The closed-loop rollouts of `run.shard`'s cases, `input`, with `forecasters` (the cases
/// given their maps first when `maps`): its shard file, and the table of its own cases.
pub fn roll_shard(
    input: ShardInput,
    settings: &RolloutSettings,
    forecasters: &[Forecaster],
    run: &ShardRun,
    maps: Option<&MapBudget>,
) -> Result<(ShardFile, String)> {
    let names: Vec<String> = forecasters.iter().map(Forecaster::name).collect();
    let eval = EvalSettings {
        task: settings.task(),
        reactor: settings.reactor(),
        seed: settings.seed(),
    };
    let input = with_maps(input, maps)?;
    let (mut rolled, _) = roll_out(&input.set, settings, forecasters, &[])?;
    for (index, _) in &mut rolled.cases {
        *index = input.places[*index];
    }
    for (index, _) in &mut rolled.skipped {
        *index = input.places[*index];
    }
    let of = ShardOf::new(run, eval, &input, names.clone());
    let file = ShardFile::new(
        of,
        ShardCases::ClosedLoop {
            replan_s: settings.replan_s(),
            planner: settings.planner(),
            others: settings.others(),
            rollouts: rolled.cases.clone(),
        },
        rolled.skipped.clone(),
    );
    let skipped = skipped_names(&input.set.skipped);
    let own = rolled.results(settings, &input.set.source, skipped, names);
    Ok((file, own.table()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            pairs
                .iter()
                .find(|(name, _)| *name == k)
                .map(|(_, v)| (*v).to_owned())
        }
    }

    #[test]
    fn the_flag_is_i_of_n_from_zero() {
        assert_eq!("2/4".parse::<Shard>(), Ok(Shard { index: 2, count: 4 }));
        for bad in ["4/4", "0/0", "1", "a/4", "1/b", "-1/4"] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.contains("--shard"), "{bad}: {e}");
        }
    }

    #[test]
    fn job_arrays_give_the_shard_and_errors_name_the_variable() {
        assert_eq!(Shard::from_env(env(&[])).unwrap(), None);
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(
            Shard::from_env(env(&slurm)).unwrap(),
            Some(Shard { index: 1, count: 4 })
        );
        let k8s = [("JOB_COMPLETION_INDEX", "3"), (SHARD_COUNT_VAR, "4")];
        assert_eq!(
            Shard::from_env(env(&k8s)).unwrap(),
            Some(Shard { index: 3, count: 4 })
        );
        let message = |pairs: &[(&str, &str)]| Shard::from_env(env(pairs)).unwrap_err().to_string();
        assert!(message(&[("JOB_COMPLETION_INDEX", "3")]).contains(SHARD_COUNT_VAR));
        assert!(message(&[("SLURM_ARRAY_TASK_ID", "x")]).contains("SLURM_ARRAY_TASK_ID=\"x\""));
        assert!(message(&[("SLURM_ARRAY_TASK_ID", "1")]).contains("SLURM_ARRAY_TASK_COUNT is not"));
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert!(message(&stepped).contains("SLURM_ARRAY_TASK_ID=6"));
    }

    #[test]
    fn a_synthetic_case_is_known_to_be_a_shards_before_it_is_generated() {
        assert_eq!(shard_key("synth-2023-17-four_way_curved"), "synth-2023-17");
        assert_eq!(shard_key("synth-2023-17-real-map-1"), "synth-2023-17");
        for other in [
            "synth-x-17-four_way",
            "synth-2023-17",
            "1a2b3c",
            "synth--1-a",
        ] {
            assert_eq!(shard_key(other), other);
        }
        // The shard from the index alone is the shard of the id the generator gives.
        let set = super::super::dataset::synthetic_case_set(2023, 300, 0).unwrap();
        assert!(set.skipped.is_empty());
        for (index, case) in set.cases.iter().enumerate() {
            assert!(
                case.id.starts_with(&format!("synth-2023-{index}-")),
                "{}",
                case.id
            );
            for count in [2, 3, 4] {
                assert_eq!(
                    synthetic_shard(2023, index as u64, count),
                    shard_of(&case.id, count),
                    "{}",
                    case.id
                );
            }
        }
    }

    #[test]
    fn every_case_has_one_shard_and_they_share_the_cases() {
        let ids: Vec<String> = (0..4000).map(|i| format!("synthetic-{i}")).collect();
        let mut sizes = [0usize; 4];
        for id in &ids {
            let owners: Vec<usize> = (0..4)
                .filter(|&i| Shard { index: i, count: 4 }.owns(id))
                .collect();
            assert_eq!(owners.len(), 1);
            sizes[owners[0]] += 1;
        }
        // A fair split: each shard within 4 binomial standard deviations (sqrt(4000 * 1/4 *
        // 3/4) = 27.4) of 1000.
        assert!(sizes.iter().all(|&n| n.abs_diff(1000) < 110), "{sizes:?}");
        // Synthetic ids, split by their index: as fair.
        let mut sizes = [0usize; 4];
        for index in 0..4000 {
            sizes[synthetic_shard(2023, index, 4)] += 1;
        }
        assert!(sizes.iter().all(|&n| n.abs_diff(1000) < 110), "{sizes:?}");
    }
}
