//! A shard's share of a run's input, made without the other shards' cases: the default set's
//! scenarios of this shard only are generated (the shard of a synthetic id is known from its
//! generator index, [`super::shard_key`]), and of files only this shard's records are decoded,
//! the others passed over by their id (read without decoding the rest). Every case keeps its
//! place among the whole run's inputs, so that the merge puts them back in the single run's
//! order, and every input skipped on the way is counted by the shard that owns it.

use scenarios::case::SkipReason;

use super::super::agents::Agents;
use super::super::dataset::{
    CaseSet, DEFAULT_SET_SEED, ScenarioSource, joined, read_cases, synthetic_cases, synthetic_spec,
};
use super::super::plan::RunData;
use super::{Shard, synthetic_shard};
use crate::Result;

/// A shard's cases and where they sit in the run's input.
#[derive(Debug, Default)]
pub struct ShardInput {
    /// The shard's cases, ready for the task, in input order; `skipped` counts the shard's own
    /// inputs that gave no case.
    pub set: CaseSet,
    /// Each case's place among the run's inputs (the generator index, or the record's number
    /// over the files in turn), ascending.
    pub places: Vec<usize>,
    /// The shard's inputs that gave no case, by place, with why.
    pub skipped_at: Vec<(usize, SkipReason)>,
    /// Inputs of the whole run, every shard's (scenarios generated or records read).
    pub inputs: usize,
    /// Inputs this shard generated or decoded in full: its own, never the others'.
    pub decoded: usize,
}

impl ShardInput {
    /// Adds the case at `place` (prepared for `agents`), or counts why there is none.
    fn push(&mut self, place: usize, case: Result<scenarios::case::Case, SkipReason>) {
        self.decoded += 1;
        match case {
            Ok(case) => {
                self.set.cases.push(case);
                self.places.push(place);
            }
            Err(reason) => {
                *self.set.skipped.entry(reason).or_default() += 1;
                self.skipped_at.push((place, reason));
            }
        }
    }
}

/// `shard`'s cases of `data` for `agents`, cases built with `run_seed`: what the single run's
/// set holds of this shard, with the same source, and nothing of the other shards.
pub fn shard_input(
    data: &RunData,
    agents: &Agents,
    run_seed: u64,
    shard: Shard,
) -> Result<ShardInput> {
    let mut input = ShardInput::default();
    match data {
        RunData::DefaultSet { cases } => {
            let (config, source) = synthetic_spec(DEFAULT_SET_SEED, *cases, agents.background());
            let indices: Vec<u64> = (0..*cases)
                .filter(|&i| synthetic_shard(DEFAULT_SET_SEED, i, shard.count) == shard.index)
                .collect();
            input.set.source = agents.source(source);
            input.set.scenarios = ScenarioSource::Synthetic(config);
            input.inputs = usize::try_from(*cases).unwrap_or(usize::MAX);
            let built = synthetic_cases(config, &indices, run_seed)?;
            for (&index, case) in indices.iter().zip(built) {
                input.push(index as usize, case.and_then(|c| agents.prepare_case(c)));
            }
        }
        RunData::Files(paths) => {
            input.set.source = agents.source(joined(paths));
            input.set.scenarios = ScenarioSource::Files(paths.clone());
            let owns = |id: &str| shard.owns(id);
            input.inputs = read_cases(paths, run_seed, Some(&owns), |place, case| {
                input.push(place, case.and_then(|c| agents.prepare_case(c)));
            })?;
        }
    }
    Ok(input)
}
