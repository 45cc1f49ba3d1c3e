//! `sim merge`: the shard files of one run back into its results, every count and metric
//! computed from the merged case records in the single run's case order ([`tally`]; closed
//! loop: [`RolledOut::results`]), never
//! averaged over shards. The shards are checked first, and nothing is merged when they are
//! not all there, each once, of one run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::super::evaluate::{Scored, tally};
use super::super::results::{CaseRecords, RunResults, reason_name};
use super::super::rollout::ClosedLoopResults;
use super::super::rollout::{OthersMode, PlannerKind, RolledOut, RolloutSettings};
use super::file::{ShardFile, ShardPart};
use crate::{Error, Result};

/// A merged run's results.
#[derive(Debug)]
pub enum Merged {
    /// One-shot scores.
    OpenLoop(RunResults),
    /// Closed-loop rollouts.
    ClosedLoop(ClosedLoopResults),
}

fn refuse(reason: String) -> Error {
    Error::Merge { reason }
}

/// The files' names, for a message.
fn names<'a>(paths: impl IntoIterator<Item = &'a PathBuf>) -> String {
    paths
        .into_iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The results of the run whose shard files are at `paths` (any order; open or closed loop),
/// and where its case records go. Refuses, naming the files, shards of different runs (another
/// settings hash, shard count, source or input count), a shard given twice, missing shards,
/// and shards whose cases and skips do not cover the run's inputs once each.
pub fn merge(paths: &[PathBuf]) -> Result<(Merged, CaseRecords)> {
    let Some(first_path) = paths.first() else {
        return Err(refuse("no shard files given".into()));
    };
    let files = paths
        .iter()
        .map(|p| ShardFile::read(p))
        .collect::<Result<Vec<_>>>()?;
    let first = &files[0];
    for (path, file) in paths.iter().zip(&files).skip(1) {
        let (a, b) = (&first.header, &file.header);
        let differs = if a.settings_hash != b.settings_hash || a.settings != b.settings {
            Some(format!(
                "settings hash {} against {}",
                b.settings_hash, a.settings_hash
            ))
        } else if a.shard.count != b.shard.count {
            Some(format!(
                "{} shards against {}",
                b.shard.count, a.shard.count
            ))
        } else if a.inputs != b.inputs
            || first.data != file.data
            || first.predictors != file.predictors
        {
            Some("the same settings but another case set".into())
        } else {
            None
        };
        if let Some(what) = differs {
            return Err(refuse(format!(
                "{} is a shard of another run than {} ({what})",
                path.display(),
                first_path.display()
            )));
        }
    }
    let count = first.header.shard.count;
    let mut by_index: BTreeMap<usize, &Path> = BTreeMap::new();
    for (path, file) in paths.iter().zip(&files) {
        if let Some(other) = by_index.insert(file.header.shard.index, path) {
            return Err(refuse(format!(
                "{} and {} are both shard {}",
                other.display(),
                path.display(),
                file.header.shard
            )));
        }
    }
    let missing: Vec<String> = (0..count)
        .filter(|i| !by_index.contains_key(i))
        .map(|i| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(refuse(format!(
            "shard {} missing (given: {})",
            missing.join(", "),
            names(paths)
        )));
    }
    // Every input once: a case, a case the loop skipped, or an input that gave no case.
    let inputs = first.header.inputs;
    let mut seen = vec![false; inputs];
    let mut skipped: BTreeMap<String, usize> = BTreeMap::new();
    for (path, file) in paths.iter().zip(&files) {
        for (_, reason) in &file.skipped_inputs {
            *skipped.entry(reason_name(*reason)).or_default() += 1;
        }
        for index in file
            .case_indices()
            .into_iter()
            .chain(file.skipped_cases.iter().map(|s| s.0))
            .chain(file.skipped_inputs.iter().map(|s| s.0))
        {
            match seen.get_mut(index) {
                Some(s) if !*s => *s = true,
                _ => {
                    return Err(refuse(format!(
                        "{}: input {index} is out of the run's {inputs} or in another shard too",
                        path.display()
                    )));
                }
            }
        }
    }
    if let Some(index) = seen.iter().position(|s| !s) {
        return Err(refuse(format!(
            "input {index} of {inputs} is in none of the shards {}",
            names(paths)
        )));
    }
    let settings = first.settings();
    let (source, predictors, records) = (
        first.data.clone(),
        first.predictors.clone(),
        first.case_records,
    );
    // One kind in every shard: the mode is part of the settings, whose hashes agree.
    let mut open = Scored::default();
    let mut closed: Option<(f32, PlannerKind, OthersMode, RolledOut)> = None;
    for part in files.into_iter().map(ShardFile::into_part) {
        match part {
            ShardPart::OpenLoop(part) => {
                open.cases.extend(part.cases);
                open.parked.extend(part.parked);
            }
            ShardPart::ClosedLoop {
                replan_s,
                planner,
                others,
                rolled,
            } => {
                let (.., all) =
                    closed.get_or_insert_with(|| (replan_s, planner, others, RolledOut::default()));
                all.cases.extend(rolled.cases);
                all.skipped.extend(rolled.skipped);
            }
        }
    }
    let outcome = match closed {
        None => {
            open.cases.sort_by_key(|c| c.index);
            open.parked.sort_unstable();
            Merged::OpenLoop(tally(&settings, &source, skipped, predictors, open))
        }
        Some((replan_s, planner, others, mut rolled)) => {
            rolled.cases.sort_by_key(|c| c.0);
            rolled.skipped.sort_by_key(|s| s.0);
            let rollout =
                RolloutSettings::new(settings.task, settings.reactor, settings.seed, replan_s)?
                    .with(planner, others);
            Merged::ClosedLoop(rolled.results(&rollout, &source, skipped, predictors))
        }
    };
    Ok((outcome, records))
}
