//! Running a sweep: every model trained in parallel (or its checkpoint continued or reused),
//! then scored, with the baselines (blind, cv, log), on the default evaluation set under each
//! AUC task of the family.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use planner::Task;
use predictor::{LearnedPredictor, TrainConfig, checkpoint};
use reactors::ReactorKind;
use scenarios::case_map::MapBudget;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use super::report::{SweepResults, SweepRow, TaskScores};
use super::spec::{AucTask, ModelKind, SweepJob, SweepSpec, jobs};
use crate::engine::dataset::{
    CaseSet, DEFAULT_SET_SEED, DEFAULT_TRAIN_SEED, DEFAULT_VALIDATION_SEED,
};
use crate::engine::evaluate::{EvalSettings, Scorer, evaluate};
use crate::engine::predictors::PredictorSpec;
use crate::engine::shard::Shard;
use crate::engine::training::{Quiet, TrainingSets, Watch, train_model, training_sets};
use crate::{Error, Result};

/// A trained model of a sweep: the predictor, the epochs it trained (early stopping may end
/// it sooner) and the seconds this run spent on it.
struct Trained {
    model: LearnedPredictor,
    epochs: usize,
    seconds: f64,
}

/// Trains the model of `job` in `dir`, or continues or reuses its checkpoint there; returns it,
/// the epochs it trained, and whether a checkpoint was there already.
fn train_job(
    job: &SweepJob,
    spec: &SweepSpec,
    sets: &TrainingSets,
    dir: &Path,
) -> Result<(LearnedPredictor, usize, bool)> {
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
    let epochs = checkpoint::read_meta(&path)
        .map_err(Error::training(&path))?
        .epochs_done;
    Ok((model, epochs, resume))
}

/// `train(job)` for every job, as many at a time as the global rayon pool has threads, each on
/// a worker thread of its own that takes the next job when it is done; results in job order,
/// or the first error in job order (no job starts after one has failed).
///
/// Not a `par_iter` over the jobs: a training waits inside parallel loops of its own (building
/// its examples, validating), and a rayon thread that waits steals other work, which would
/// start further trainings, each holding its 50,000 examples (a 54-model sweep reached 12 GB
/// that way). Worker threads outside the pool never steal, so at most that many trainings
/// hold their examples at once.
fn train_all<T: Send>(
    jobs: &[SweepJob],
    train: impl Fn(&SweepJob) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let slots: Vec<Mutex<Option<Result<T>>>> = jobs.iter().map(|_| Mutex::new(None)).collect();
    let workers = rayon::current_num_threads().clamp(1, jobs.len().max(1));
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                while !failed.load(Ordering::SeqCst) {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(job) = jobs.get(i) else { break };
                    let outcome = train(job);
                    failed.fetch_or(outcome.is_err(), Ordering::SeqCst);
                    if let Ok(mut slot) = slots[i].lock() {
                        *slot = Some(outcome);
                    }
                }
            });
        }
    });
    let mut out = Vec::with_capacity(jobs.len());
    for (slot, job) in slots.into_iter().zip(jobs) {
        match slot.into_inner().ok().flatten() {
            Some(outcome) => out.push(outcome?),
            None => {
                return Err(Error::Sweep {
                    reason: format!(
                        "{} {} seed {} was not trained: an earlier model failed",
                        job.reactor,
                        job.kind.name(),
                        job.config.seed
                    ),
                });
            }
        }
    }
    Ok(out)
}

/// Runs `spec`: trains every model (a few at a time, each on one thread) into `dir/models`, scores
/// them and returns one row per model. `on_trained` hears of each model as it finishes: how
/// long it took and whether its checkpoint was there already (continued or reused).
pub fn run_sweep(
    spec: &SweepSpec,
    dir: &Path,
    on_trained: &(dyn Fn(&SweepJob, Duration, bool) + Sync),
) -> Result<SweepResults> {
    let jobs = jobs(spec)?;
    let trained = train_jobs(spec, &jobs, dir, on_trained)?;
    let mut rows: Vec<Option<SweepRow>> = vec![None; jobs.len()];
    let mut baselines: Vec<SweepRow> = Vec::new();
    for &seed in &spec.seeds {
        let mut eval = spec
            .agents
            .synthetic_set(DEFAULT_SET_SEED, spec.eval_cases, seed)?;
        if spec.train.backbone.needs_map() {
            eval = eval.with_maps(&MapBudget::default())?;
        }
        for &reactor in &spec.reactors {
            score(
                spec,
                &eval,
                (reactor, seed),
                (&jobs, &trained),
                &mut rows,
                &mut baselines,
            )?;
        }
    }
    Ok(SweepResults {
        axis: spec.axis.axis(),
        values: spec.axis.values(),
        family: spec.family,
        agents: spec.agents.count(),
        protocol: format!(
            "{} backbone, trained on {} synthetic cases (generator seed {DEFAULT_TRAIN_SEED}, validated on {} of seed {DEFAULT_VALIDATION_SEED}) for at most {} epochs ({}), batch {}, L_acc norm `{}`; scored on {} cases of the default set (generator seed {}); seeds {:?}",
            spec.train.backbone,
            spec.train_cases,
            spec.validation_cases,
            spec.train.epochs,
            spec.train.patience.map_or_else(
                || "no early stopping".to_string(),
                |p| format!("early stopping after {p} epochs without a better validation loss")
            ),
            spec.train.batch,
            spec.train.acc_norm,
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
        rows: rows.into_iter().flatten().chain(baselines).collect(),
    })
}

/// Trains (or continues, or reuses) every model of `jobs` into `dir/models`, a few at a time
/// ([`train_all`]), on the case sets of their seeds.
fn train_jobs(
    spec: &SweepSpec,
    jobs: &[SweepJob],
    dir: &Path,
    on_trained: &(dyn Fn(&SweepJob, Duration, bool) + Sync),
) -> Result<Vec<Trained>> {
    let models_dir = dir.join("models");
    std::fs::create_dir_all(&models_dir).map_err(|error| Error::Write {
        path: models_dir.clone(),
        error,
    })?;
    // The case sets of each seed (the seed drives the ego choice), shared by its models.
    let mut sets: BTreeMap<u64, TrainingSets> = BTreeMap::new();
    for seed in jobs.iter().map(|j| j.config.seed) {
        if sets.contains_key(&seed) {
            continue;
        }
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
    train_all(jobs, |job| {
        let start = Instant::now();
        let (model, epochs, reused) = train_job(job, spec, &sets[&job.config.seed], &models_dir)?;
        let took = start.elapsed();
        on_trained(job, took, reused);
        Ok(Trained {
            model,
            epochs,
            seconds: took.as_secs_f64(),
        })
    })
}

/// The jobs of `shard`: job `i` of the sweep's list ([`jobs`]) is shard `i % N`'s, so N shards
/// of an M-model sweep hold M/N models each, rounded (one each when N = M).
pub fn shard_jobs(jobs: Vec<SweepJob>, shard: Shard) -> Vec<SweepJob> {
    jobs.into_iter()
        .enumerate()
        .filter(|(i, _)| i % shard.count == shard.index)
        .map(|(_, job)| job)
        .collect()
}

/// Trains (or continues, or reuses) the models of `shard` of `spec` into `dir/models`, and
/// nothing else: the unsharded sweep then finds every checkpoint, reuses it, scores the models
/// and writes the tables ([`run_sweep`], [`missing_models`]). Returns the shard's job count.
pub fn train_sweep_shard(
    spec: &SweepSpec,
    dir: &Path,
    shard: Shard,
    on_trained: &(dyn Fn(&SweepJob, Duration, bool) + Sync),
) -> Result<usize> {
    let mine = shard_jobs(jobs(spec)?, shard);
    train_jobs(spec, &mine, dir, on_trained)?;
    Ok(mine.len())
}

/// The checkpoints of `spec`'s models that are not in `dir/models` yet (a shard that did not
/// run, or has not finished), by file name.
pub fn missing_models(spec: &SweepSpec, dir: &Path) -> Result<Vec<String>> {
    Ok(jobs(spec)?
        .iter()
        .map(|job| job.file_name(spec))
        .filter(|name| !checkpoint::sidecar_path(&dir.join("models").join(name)).exists())
        .collect())
}

/// Scores the models of one (reactor, seed) and the baselines on `eval` under every AUC task
/// of the family, filling their rows (`trained[i]`, the model of `jobs[i]`, fills `rows[i]`;
/// the baselines' rows are pushed to `baselines`).
fn score(
    spec: &SweepSpec,
    eval: &CaseSet,
    (reactor, seed): (ReactorKind, u64),
    (jobs, trained): (&[SweepJob], &[Trained]),
    rows: &mut [Option<SweepRow>],
    baselines: &mut Vec<SweepRow>,
) -> Result<()> {
    let mine: Vec<usize> = (0..jobs.len())
        .filter(|&i| jobs[i].reactor == reactor && jobs[i].config.seed == seed)
        .collect();
    if mine.is_empty() {
        return Ok(());
    }
    let base_kinds: Vec<(ModelKind, PredictorSpec)> = ModelKind::BASELINES
        .iter()
        .filter_map(|&k| Some((k, k.baseline()?)))
        .collect();
    let mut base: Vec<Option<SweepRow>> = vec![None; base_kinds.len()];
    for &task in AucTask::of_family(spec.family) {
        let settings = EvalSettings {
            task: task.task(),
            reactor,
            seed,
        };
        let mut predictors: Vec<Scorer> = mine
            .iter()
            .map(|&i| Scorer::Predictor(Box::new(trained[i].model.clone())))
            .collect();
        for (_, builtin) in &base_kinds {
            predictors.push(builtin.scorer(&settings)?);
        }
        let results = evaluate(eval, &settings, &predictors)?;
        let (models, builtins) = results.runs.split_at(mine.len());
        let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
        let new_row = |model, value, alpha, k, m: &crate::engine::results::Metrics| SweepRow {
            reactor,
            value,
            model,
            seed,
            alpha,
            k,
            min_ade_m: nan(m.min_ade_m),
            min_fde_m: nan(m.min_fde_m),
            w_ade_m: nan(m.w_ade_m),
            w_fde_m: nan(m.w_fde_m),
            scores: BTreeMap::new(),
            epochs: 0,
            train_s: 0.0,
        };
        for (&i, run) in mine.iter().zip(models) {
            let job = &jobs[i];
            let row = rows[i].get_or_insert_with(|| SweepRow {
                epochs: trained[i].epochs,
                train_s: trained[i].seconds,
                ..new_row(
                    job.kind,
                    Some(job.value),
                    Some(job.config.alpha),
                    Some(job.config.k),
                    &run.metrics,
                )
            });
            row.scores.insert(task, TaskScores::of(&run.metrics));
        }
        for ((slot, (kind, _)), run) in base.iter_mut().zip(&base_kinds).zip(builtins) {
            let kind = *kind;
            slot.get_or_insert_with(|| new_row(kind, None, None, None, &run.metrics))
                .scores
                .insert(task, TaskScores::of(&run.metrics));
        }
    }
    baselines.extend(base.into_iter().flatten());
    Ok(())
}
