//! The cases a model trains and validates on: the synthetic training and validation sets, or a
//! split of scenario files.

use std::path::PathBuf;

use predictor::Backbone;
use scenarios::case_map::MapBudget;

use crate::Result;
use crate::engine::agents::Agents;
use crate::engine::dataset::{
    CaseSet, DEFAULT_TRAIN_SEED, DEFAULT_VALIDATION_SEED, load_case_set, split_for_validation,
};

/// One validation case in this many, by case-id hash, when training on files.
pub const VALIDATION_EVERY: u64 = 10;

/// The cases of one training.
#[derive(Debug)]
pub struct TrainingSets {
    /// The cases trained on.
    pub train: CaseSet,
    /// The cases scored after every epoch.
    pub validation: CaseSet,
}

impl TrainingSets {
    /// The sets a model of `backbone` trains on: with every case's map around the pair
    /// ([`CaseSet::with_maps`], the default budget) when the backbone reads maps; unchanged
    /// (and no slower) for the paper's.
    pub fn for_backbone(self, backbone: Backbone) -> Result<Self> {
        if !backbone.needs_map() {
            return Ok(self);
        }
        let budget = MapBudget::default();
        Ok(Self {
            train: self.train.with_maps(&budget)?,
            validation: self.validation.with_maps(&budget)?,
        })
    }
}

/// Training and validation sets for `agents`' task: the files of `data` split by id hash (one
/// case in [`VALIDATION_EVERY`] validates), or without files the synthetic sets of generator
/// seeds [`DEFAULT_TRAIN_SEED`] and [`DEFAULT_VALIDATION_SEED`] (never the evaluation set);
/// prepared for the task's agents ([`Agents::prepare`]).
pub fn training_sets(
    data: &[PathBuf],
    train_cases: u64,
    validation_cases: u64,
    seed: u64,
    agents: &Agents,
) -> Result<TrainingSets> {
    if data.is_empty() {
        return Ok(TrainingSets {
            train: agents.synthetic_set(DEFAULT_TRAIN_SEED, train_cases, seed)?,
            validation: agents.synthetic_set(DEFAULT_VALIDATION_SEED, validation_cases, seed)?,
        });
    }
    let (train, validation) = split_for_validation(load_case_set(data, seed)?, VALIDATION_EVERY);
    Ok(TrainingSets {
        train: agents.prepare(train),
        validation: agents.prepare(validation),
    })
}
