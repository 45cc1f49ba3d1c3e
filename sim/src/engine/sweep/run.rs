//! Running a sweep: every model trained in parallel (or its checkpoint continued or reused),
//! then scored on the default evaluation set under each AUC task of the family.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use planner::Task;
use predictor::{LearnedPredictor, TrainConfig, checkpoint};
use rayon::prelude::*;
use reactors::ReactorKind;
use scenarios::case_map::MapBudget;

use super::report::{SweepResults, SweepRow};
use super::spec::{AucTask, SweepJob, SweepSpec, jobs};
use crate::engine::dataset::{
    CaseSet, DEFAULT_SET_SEED, DEFAULT_TRAIN_SEED, DEFAULT_VALIDATION_SEED,
};
use crate::engine::evaluate::{EvalSettings, Scorer, evaluate};
use crate::engine::training::{Quiet, TrainingSets, Watch, train_model, training_sets};
use crate::{Error, Result};

/// Trains the model of `job` in `dir`, or continues or reuses its checkpoint there; returns it
/// and whether a checkpoint was there already.
fn train_job(
    job: &SweepJob,
    spec: &SweepSpec,
    sets: &TrainingSets,
    dir: &Path,
) -> Result<(LearnedPredictor, bool)> {
    let path = dir.join(job.file_name(spec));
    let resume = checkpoint::sidecar_path(&path).exists();
    if resume {
        let meta = checkpoint::read_meta(&path).map_err(Error::training(&path))?;
        let stored = TrainConfig {
            epochs: job.config.epochs,
            ..meta.train.clone()
        };
        if stored != job.config {
            return Err(Error::Mismatch {
                path,
                reason: format!("stored {:?}, wanted {:?}", meta.train, job.config),
            });
        }
    }
    let settings = EvalSettings {
        task: job.config.task,
        reactor: job.reactor,
        seed: job.config.seed,
    };
    let watch = Watch {
        progress: &mut Quiet,
        recorder: None,
    };
    let model = train_model(sets, &settings, job.config.clone(), &path, resume, watch)?;
    Ok((model, resume))
}

/// Runs `spec`: trains every model (in parallel, each on one thread) into `dir/models`, scores
/// them and returns one row per model. `on_trained` hears of each model as it finishes: how
/// long it took and whether its checkpoint was there already (continued or reused).
pub fn run_sweep(
    spec: &SweepSpec,
    dir: &Path,
    on_trained: &(dyn Fn(&SweepJob, Duration, bool) + Sync),
) -> Result<SweepResults> {
    let jobs = jobs(spec)?;
    let models_dir = dir.join("models");
    std::fs::create_dir_all(&models_dir).map_err(|error| Error::Write {
        path: models_dir.clone(),
        error,
    })?;
    // The case sets of each seed (the seed drives the ego choice), shared by its models.
    let mut sets: BTreeMap<u64, TrainingSets> = BTreeMap::new();
    for &seed in &spec.seeds {
        let seed_sets = training_sets(
            &[],
            spec.train_cases,
            spec.validation_cases,
            seed,
            &spec.agents,
        )?
        .for_backbone(spec.train.backbone)?;
        sets.insert(seed, seed_sets);
    }
    let trained: Vec<(LearnedPredictor, f64)> = jobs
        .par_iter()
        .map(|job| {
            let start = Instant::now();
            let (model, reused) = train_job(job, spec, &sets[&job.config.seed], &models_dir)?;
            let took = start.elapsed();
            on_trained(job, took, reused);
            Ok((model, took.as_secs_f64()))
        })
        .collect::<Result<_>>()?;
    drop(sets);
    let mut rows: Vec<Option<SweepRow>> = vec![None; jobs.len()];
    for &seed in &spec.seeds {
        let mut eval = spec
            .agents
            .synthetic_set(DEFAULT_SET_SEED, spec.eval_cases, seed)?;
        if spec.train.backbone.needs_map() {
            eval = eval.with_maps(&MapBudget::default())?;
        }
        for &reactor in &spec.reactors {
            score(spec, &eval, (reactor, seed), &jobs, &trained, &mut rows)?;
        }
    }
    Ok(SweepResults {
        axis: spec.axis.axis(),
        values: spec.axis.values(),
        family: spec.family,
        protocol: format!(
            "{} backbone, trained on {} synthetic cases (generator seed {DEFAULT_TRAIN_SEED}, validated on {} of seed {DEFAULT_VALIDATION_SEED}) for {} epochs, batch {}; scored on {} cases of the default set (generator seed {}); seeds {:?}",
            spec.train.backbone,
            spec.train_cases,
            spec.validation_cases,
            spec.train.epochs,
            spec.train.batch,
            spec.eval_cases,
            DEFAULT_SET_SEED,
            spec.seeds
        ) + &if spec.family == Task::Warning && spec.agents.count() > 2 {
            format!(
                "; warning with {} agents (the ego, the object and the {} nearest others; {} background vehicles per scenario)",
                spec.agents.count(),
                spec.agents.count() - 2,
                spec.agents.background()
            )
        } else {
            String::new()
        },
        rows: rows.into_iter().flatten().collect(),
    })
}

/// Scores the models of one (reactor, seed) on `eval` under every AUC task of the family,
/// filling their rows (`trained[i]`, the model of `jobs[i]` and its training seconds, fills
/// `rows[i]`).
fn score(
    spec: &SweepSpec,
    eval: &CaseSet,
    (reactor, seed): (ReactorKind, u64),
    jobs: &[SweepJob],
    trained: &[(LearnedPredictor, f64)],
    rows: &mut [Option<SweepRow>],
) -> Result<()> {
    let mine: Vec<usize> = (0..jobs.len())
        .filter(|&i| jobs[i].reactor == reactor && jobs[i].config.seed == seed)
        .collect();
    if mine.is_empty() {
        return Ok(());
    }
    let predictors: Vec<Scorer> = mine
        .iter()
        .map(|&i| Scorer::Predictor(Box::new(trained[i].0.clone())))
        .collect();
    for &task in AucTask::of_family(spec.family) {
        let settings = EvalSettings {
            task: task.task(),
            reactor,
            seed,
        };
        let results = evaluate(eval, &settings, &predictors)?;
        for (&i, run) in mine.iter().zip(&results.runs) {
            let m = &run.metrics;
            let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
            let job = &jobs[i];
            let row = rows[i].get_or_insert_with(|| SweepRow {
                reactor,
                value: job.value,
                model: job.kind,
                seed,
                alpha: job.config.alpha,
                k: job.config.k,
                min_ade_m: nan(m.min_ade_m),
                min_fde_m: nan(m.min_fde_m),
                w_ade_m: nan(m.w_ade_m),
                w_fde_m: nan(m.w_fde_m),
                auc: BTreeMap::new(),
                train_s: trained[i].1,
            });
            row.auc.insert(task, nan(m.auc_roc));
        }
    }
    Ok(())
}
