//! The paper's studies as sweeps: train TAP and TIP at each value of alpha (Tables II, III) or
//! of K (Fig. 5), for several seeds and both reactors, and score every model in the loop.
//!
//! - Planning family (`Task::Planning`): every setting with alpha > 0 trains TIP_P (u_P) and
//!   TIP_Pa (u_Pa); alpha 0 trains TAP once (the task loss is off, so the task does not
//!   matter). Every model is scored on both AUC-ROC_P and AUC-ROC_Pa, as in the paper's
//!   Table I.
//! - Warning family (`Task::Warning`): TIP_W for alpha > 0, TAP for alpha 0, scored on the
//!   warning AUC-ROC.
//! - A K sweep trains, at each K, TAP (alpha 0) and the TIP models at the spec's alpha, as the
//!   paper's Fig. 5 compares them.
//!
//! Models are trained on the default training set (generator seed 2024, validated on 2025) and
//! scored on the default evaluation set (2023), each with its own seed (which also drives the
//! ego choice and the reactor's coins). Checkpoints go to `DIR/models/`; a sweep run again
//! with the same settings continues or reuses them instead of training again.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use planner::Task;
use predictor::{LearnedPredictor, Predictor, PredictorError, TrainConfig, checkpoint};
use rayon::prelude::*;
use reactors::ReactorKind;
use serde::Serialize;

use super::dataset::{
    CaseSet, DEFAULT_SET_SEED, DEFAULT_TRAIN_SEED, DEFAULT_VALIDATION_SEED,
    synthetic_case_set_with_background,
};
use super::evaluate::{EngineError, EvalSettings, evaluate};
use super::plot::{Panel, Series, line_chart_svg};
use super::results::write_atomic;
use super::training::train_model;

/// What a sweep varies.
#[derive(Debug, Clone, PartialEq)]
pub enum SweepAxis {
    /// The task-loss weight alpha (K from the spec's training config).
    Alpha(Vec<f64>),
    /// The number of samples K (TIP's alpha from the spec's training config).
    K(Vec<usize>),
}

impl SweepAxis {
    /// `alpha` or `k`: the name in file names, tables and figures.
    pub fn name(&self) -> &'static str {
        match self {
            SweepAxis::Alpha(_) => "alpha",
            SweepAxis::K(_) => "k",
        }
    }

    /// The values, in the order given.
    pub fn values(&self) -> Vec<f64> {
        match self {
            SweepAxis::Alpha(v) => v.clone(),
            SweepAxis::K(v) => v.iter().map(|&k| k as f64).collect(),
        }
    }
}

/// The models of a sweep, by the paper's names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum ModelKind {
    /// Task-agnostic (alpha 0).
    #[serde(rename = "TAP")]
    Tap,
    /// Trained with u_P.
    #[serde(rename = "TIP_P")]
    TipP,
    /// Trained with u_Pa.
    #[serde(rename = "TIP_Pa")]
    TipPa,
    /// Trained with the warning utility.
    #[serde(rename = "TIP_W")]
    TipW,
}

impl ModelKind {
    /// The paper's name.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Tap => "TAP",
            ModelKind::TipP => "TIP_P",
            ModelKind::TipPa => "TIP_Pa",
            ModelKind::TipW => "TIP_W",
        }
    }

    /// The task the model trains on within `family` (TAP trains on the family's first task;
    /// with alpha 0 its loss does not depend on it).
    fn train_task(self, family: Task) -> Task {
        match self {
            ModelKind::Tap => family,
            ModelKind::TipP => Task::Planning,
            ModelKind::TipPa => Task::Altruistic,
            ModelKind::TipW => Task::Warning,
        }
    }

    /// The TIP models of a family.
    fn tips(family: Task) -> &'static [ModelKind] {
        if family == Task::Warning {
            &[ModelKind::TipW]
        } else {
            &[ModelKind::TipP, ModelKind::TipPa]
        }
    }
}

/// A sweep's settings.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    /// What varies.
    pub axis: SweepAxis,
    /// `Planning` (TIP_P and TIP_Pa, scored on AUC_P and AUC_Pa) or `Warning`.
    pub family: Task,
    /// Reactors that give the truths, each swept separately.
    pub reactors: Vec<ReactorKind>,
    /// Seeds; each trains and scores every model once.
    pub seeds: Vec<u64>,
    /// Everything else of the training (epochs, batch, K or alpha outside its own sweep, utility
    /// noise); its `task`, `seed` and the swept value are set per model.
    pub train: TrainConfig,
    /// Synthetic training cases per model.
    pub train_cases: u64,
    /// Synthetic validation cases per model.
    pub validation_cases: u64,
    /// Cases of the default evaluation set each model is scored on.
    pub eval_cases: u64,
    /// Agents of the warning models (2, or the paper's appendix: 4); planning uses the pair.
    pub agents: usize,
    /// Background vehicles per synthetic scenario (the others of a warning model of more than
    /// two agents).
    pub background_agents: usize,
}

impl SweepSpec {
    /// A synthetic set of this sweep (background traffic, and the warning family's agents).
    fn case_set(&self, generator_seed: u64, count: u64, seed: u64) -> Result<CaseSet, SweepError> {
        let set = synthetic_case_set_with_background(
            generator_seed,
            count,
            seed,
            self.background_agents,
        )?;
        Ok(if self.family == Task::Warning {
            set.with_agents(self.agents)
        } else {
            set
        })
    }
}

/// One model of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepJob {
    /// The reactor of its truths.
    pub reactor: ReactorKind,
    /// Index of the swept value in the axis.
    pub value_index: usize,
    /// The swept value.
    pub value: f64,
    /// Which model.
    pub kind: ModelKind,
    /// Its whole training configuration.
    pub config: TrainConfig,
}

impl SweepJob {
    /// Checkpoint file name: reactor, model, alpha, K, seed, the training set's sizes and
    /// agents (so a sweep on other data never reuses it).
    pub fn file_name(&self, spec: &SweepSpec) -> String {
        format!(
            "{}-{}-alpha{}-k{}-s{}-n{}v{}b{}a{}.safetensors",
            self.reactor,
            self.kind.name(),
            self.config.alpha,
            self.config.k,
            self.config.seed,
            spec.train_cases,
            spec.validation_cases,
            spec.background_agents,
            if spec.family == Task::Warning {
                spec.agents
            } else {
                2
            }
        )
    }
}

/// A failure of a sweep.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The settings make no sweep.
    #[error("sweep settings: {0}")]
    Settings(String),
    /// A data set could not be generated.
    #[error(transparent)]
    Synth(#[from] scenarios::synth::SynthError),
    /// Training or evaluation failed.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// An existing checkpoint does not belong to this sweep.
    #[error(
        "{path}: the checkpoint was trained with other settings ({reason}); remove it or use another output folder"
    )]
    Mismatch {
        /// The checkpoint.
        path: PathBuf,
        /// What differs.
        reason: String,
    },
    /// A checkpoint could not be read.
    #[error(transparent)]
    Checkpoint(#[from] PredictorError),
    /// An output could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

/// Every model of `spec`, in a stable order: reactor, value, model, seed.
pub fn jobs(spec: &SweepSpec) -> Result<Vec<SweepJob>, SweepError> {
    let values = spec.axis.values();
    if values.is_empty() || spec.seeds.is_empty() || spec.reactors.is_empty() {
        return Err(SweepError::Settings(
            "a sweep needs at least one value, one seed and one reactor".into(),
        ));
    }
    if spec.family == Task::Altruistic {
        return Err(SweepError::Settings(
            "the planning family trains and scores both u_P and u_Pa: sweep --task planning".into(),
        ));
    }
    let mut jobs = Vec::new();
    for &reactor in &spec.reactors {
        for (value_index, &value) in values.iter().enumerate() {
            let settings: Vec<(ModelKind, f64, usize)> = match &spec.axis {
                SweepAxis::Alpha(_) if value == 0.0 => vec![(ModelKind::Tap, 0.0, spec.train.k)],
                SweepAxis::Alpha(_) => ModelKind::tips(spec.family)
                    .iter()
                    .map(|&m| (m, value, spec.train.k))
                    .collect(),
                SweepAxis::K(_) => std::iter::once((ModelKind::Tap, 0.0, value as usize))
                    .chain(
                        ModelKind::tips(spec.family)
                            .iter()
                            .map(|&m| (m, spec.train.alpha, value as usize)),
                    )
                    .collect(),
            };
            for (kind, alpha, k) in settings {
                for &seed in &spec.seeds {
                    let config = TrainConfig {
                        task: kind.train_task(spec.family),
                        alpha,
                        k,
                        seed,
                        ..spec.train.clone()
                    };
                    config
                        .validate()
                        .map_err(|e| SweepError::Settings(e.to_string()))?;
                    jobs.push(SweepJob {
                        reactor,
                        value_index,
                        value,
                        kind,
                        config,
                    });
                }
            }
        }
    }
    Ok(jobs)
}

/// One model's scores.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    /// Reactor of the truths (training and scoring).
    pub reactor: ReactorKind,
    /// Swept value.
    pub value: f64,
    /// Model.
    pub model: ModelKind,
    /// Seed.
    pub seed: u64,
    /// Task-loss weight.
    pub alpha: f64,
    /// Samples.
    pub k: usize,
    /// minADE, m.
    pub min_ade_m: f64,
    /// minFDE, m.
    pub min_fde_m: f64,
    /// wADE, m.
    pub w_ade_m: f64,
    /// wFDE, m.
    pub w_fde_m: f64,
    /// AUC-ROC by the task whose optimal plan (or label) scores it: `P`, `Pa` or `W`.
    pub auc: BTreeMap<String, f64>,
    /// Seconds this run spent on the model (training, or continuing or loading a checkpoint).
    pub train_s: f64,
}

/// A finished sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepResults {
    /// `alpha` or `k`.
    pub axis: &'static str,
    /// The swept values.
    pub values: Vec<f64>,
    /// `planning` or `warning`.
    pub family: Task,
    /// How the models were trained and scored, in words.
    pub protocol: String,
    /// One row per model.
    pub rows: Vec<SweepRow>,
}

/// The short names of the AUC columns of a family.
fn auc_names(family: Task) -> &'static [&'static str] {
    if family == Task::Warning {
        &["W"]
    } else {
        &["P", "Pa"]
    }
}

fn auc_task(name: &str) -> Task {
    match name {
        "P" => Task::Planning,
        "Pa" => Task::Altruistic,
        _ => Task::Warning,
    }
}

/// Trains the model of `job` in `dir`, or continues or reuses its checkpoint there; returns it
/// and whether a checkpoint was there already.
fn train_job(
    job: &SweepJob,
    spec: &SweepSpec,
    sets: &(CaseSet, CaseSet),
    dir: &Path,
) -> Result<(LearnedPredictor, bool), SweepError> {
    let path = dir.join(job.file_name(spec));
    let resume = checkpoint::sidecar_path(&path).exists();
    if resume {
        let meta = checkpoint::read_meta(&path)?;
        let stored = TrainConfig {
            epochs: job.config.epochs,
            ..meta.train.clone()
        };
        if stored != job.config {
            return Err(SweepError::Mismatch {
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
    let model = train_model(
        &sets.0,
        &sets.1,
        &settings,
        job.config.clone(),
        &path,
        resume,
        &mut |_, _| Ok(()),
    )?;
    Ok((model, resume))
}

/// Runs `spec`: trains every model (in parallel, each on one thread) into `dir/models`, scores
/// them and returns one row per model. `on_trained` hears of each model as it finishes: how
/// long it took and whether its checkpoint was there already (continued or reused).
pub fn run_sweep(
    spec: &SweepSpec,
    dir: &Path,
    on_trained: &(dyn Fn(&SweepJob, Duration, bool) + Sync),
) -> Result<SweepResults, SweepError> {
    let jobs = jobs(spec)?;
    let models_dir = dir.join("models");
    std::fs::create_dir_all(&models_dir).map_err(|source| SweepError::Io {
        path: models_dir.clone(),
        source,
    })?;
    // The case sets of each seed (the seed drives the ego choice), shared by its models.
    let mut sets: BTreeMap<u64, (CaseSet, CaseSet)> = BTreeMap::new();
    for &seed in &spec.seeds {
        let train = spec.case_set(DEFAULT_TRAIN_SEED, spec.train_cases, seed)?;
        let validation = spec.case_set(DEFAULT_VALIDATION_SEED, spec.validation_cases, seed)?;
        sets.insert(seed, (train, validation));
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
        .collect::<Result<_, SweepError>>()?;
    drop(sets);
    let mut rows: Vec<Option<SweepRow>> = vec![None; jobs.len()];
    for &seed in &spec.seeds {
        let eval = spec.case_set(DEFAULT_SET_SEED, spec.eval_cases, seed)?;
        for &reactor in &spec.reactors {
            let mine: Vec<usize> = (0..jobs.len())
                .filter(|&i| jobs[i].reactor == reactor && jobs[i].config.seed == seed)
                .collect();
            score(
                spec, &eval, reactor, seed, &jobs, &trained, &mine, &mut rows,
            )?;
        }
    }
    Ok(SweepResults {
        axis: spec.axis.name(),
        values: spec.axis.values(),
        family: spec.family,
        protocol: format!(
            "trained on {} synthetic cases (generator seed {DEFAULT_TRAIN_SEED}, validated on {} of seed {DEFAULT_VALIDATION_SEED}) for {} epochs, batch {}; scored on {} cases of the default set (generator seed {}); seeds {:?}",
            spec.train_cases,
            spec.validation_cases,
            spec.train.epochs,
            spec.train.batch,
            spec.eval_cases,
            DEFAULT_SET_SEED,
            spec.seeds
        ) + &if spec.family == Task::Warning && spec.agents > 2 {
            format!(
                "; warning with {} agents (the ego, the object and the {} nearest others; {} background vehicles per scenario)",
                spec.agents,
                spec.agents - 2,
                spec.background_agents
            )
        } else {
            String::new()
        },
        rows: rows.into_iter().flatten().collect(),
    })
}

/// Scores the models `mine` (of one reactor and seed) on `eval` under every AUC task of the
/// family, filling their rows.
#[allow(clippy::too_many_arguments)]
fn score(
    spec: &SweepSpec,
    eval: &CaseSet,
    reactor: ReactorKind,
    seed: u64,
    jobs: &[SweepJob],
    trained: &[(LearnedPredictor, f64)],
    mine: &[usize],
    rows: &mut [Option<SweepRow>],
) -> Result<(), SweepError> {
    if mine.is_empty() {
        return Ok(());
    }
    let predictors: Vec<Box<dyn Predictor>> = mine
        .iter()
        .map(|&i| Box::new(trained[i].0.clone()) as Box<dyn Predictor>)
        .collect();
    for name in auc_names(spec.family) {
        let settings = EvalSettings {
            task: auc_task(name),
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
            row.auc.insert(name.to_string(), nan(m.auc_roc));
        }
    }
    Ok(())
}

/// Mean and sample standard deviation (NaN for fewer than two values; non-finite values are
/// left out).
pub fn mean_sd(values: &[f64]) -> (f64, f64) {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    if v.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
    (mean, var.sqrt())
}

/// The metric columns: name in tables and how to read it from a row.
type Column = (String, Box<dyn Fn(&SweepRow) -> f64>);

fn columns(family: Task) -> Vec<Column> {
    let mut cols: Vec<Column> = vec![
        ("minADE (m)".into(), Box::new(|r: &SweepRow| r.min_ade_m)),
        ("minFDE (m)".into(), Box::new(|r: &SweepRow| r.min_fde_m)),
        ("wADE (m)".into(), Box::new(|r: &SweepRow| r.w_ade_m)),
        ("wFDE (m)".into(), Box::new(|r: &SweepRow| r.w_fde_m)),
    ];
    for name in auc_names(family) {
        let key = name.to_string();
        cols.push((
            format!("AUC-ROC_{name}"),
            Box::new(move |r: &SweepRow| r.auc.get(&key).copied().unwrap_or(f64::NAN)),
        ));
    }
    cols
}

/// Rows grouped by (reactor, model, value index), each group's rows over seeds.
fn groups(results: &SweepResults) -> BTreeMap<(ReactorKind, ModelKind, usize), Vec<&SweepRow>> {
    let mut g: BTreeMap<_, Vec<&SweepRow>> = BTreeMap::new();
    for r in &results.rows {
        let index = results
            .values
            .iter()
            .position(|&v| v == r.value)
            .unwrap_or(usize::MAX);
        g.entry((r.reactor, r.model, index)).or_default().push(r);
    }
    g
}

fn value_label(axis: &str, v: f64) -> String {
    if axis == "k" {
        format!("{}", v as usize)
    } else {
        format!("{v}")
    }
}

impl SweepResults {
    /// One CSV line per model.
    pub fn runs_csv(&self) -> String {
        let aucs = auc_names(self.family);
        let mut out = format!(
            "reactor,model,{},seed,alpha,k,min_ade_m,min_fde_m,w_ade_m,w_fde_m,{},train_s\n",
            self.axis,
            aucs.iter()
                .map(|a| format!("auc_roc_{}", a.to_lowercase()))
                .collect::<Vec<_>>()
                .join(",")
        );
        for r in &self.rows {
            let auc: Vec<String> = aucs
                .iter()
                .map(|a| format!("{:.6}", r.auc.get(*a).copied().unwrap_or(f64::NAN)))
                .collect();
            out.push_str(&format!(
                "{},{},{},{},{},{},{:.4},{:.4},{:.4},{:.4},{},{:.1}\n",
                r.reactor,
                r.model.name(),
                value_label(self.axis, r.value),
                r.seed,
                r.alpha,
                r.k,
                r.min_ade_m,
                r.min_fde_m,
                r.w_ade_m,
                r.w_fde_m,
                auc.join(","),
                r.train_s
            ));
        }
        out
    }

    /// One CSV line per (reactor, model, value): mean and standard deviation over seeds.
    pub fn summary_csv(&self) -> String {
        let cols = columns(self.family);
        let mut out = format!("reactor,model,{},seeds", self.axis);
        for (name, _) in &cols {
            let slug = csv_slug(name);
            out.push_str(&format!(",{slug}_mean,{slug}_sd"));
        }
        out.push('\n');
        for ((reactor, model, index), rows) in groups(self) {
            let value = self.values.get(index).copied().unwrap_or(f64::NAN);
            out.push_str(&format!(
                "{reactor},{},{},{}",
                model.name(),
                value_label(self.axis, value),
                rows.len()
            ));
            for (_, get) in &cols {
                let (m, s) = mean_sd(&rows.iter().map(|r| get(r)).collect::<Vec<_>>());
                out.push_str(&format!(",{m:.6},{s:.6}"));
            }
            out.push('\n');
        }
        out
    }

    /// The paper's tables as markdown: per reactor, one row per (value, model) with mean ± sd
    /// over seeds.
    pub fn markdown(&self) -> String {
        let cols = columns(self.family);
        let mut out = format!(
            "# Sweep over {} ({} family)\n\n{}.\n\nMean ± standard deviation over seeds.\n",
            self.axis, self.family, self.protocol
        );
        let groups = groups(self);
        let reactors: Vec<ReactorKind> = {
            let mut r: Vec<ReactorKind> = self.rows.iter().map(|r| r.reactor).collect();
            r.dedup();
            r
        };
        for reactor in reactors {
            out.push_str(&format!(
                "\n## Reactor `{reactor}`\n\n| {} | model | {} |\n|---|---|{}\n",
                self.axis,
                cols.iter()
                    .map(|c| c.0.as_str())
                    .collect::<Vec<_>>()
                    .join(" | "),
                "---|".repeat(cols.len())
            ));
            let mut keyed: Vec<(usize, ModelKind, &Vec<&SweepRow>)> = groups
                .iter()
                .filter(|((r, _, _), _)| *r == reactor)
                .map(|((_, m, i), rows)| (*i, *m, rows))
                .collect();
            keyed.sort_by_key(|(i, m, _)| (*i, *m));
            for (index, model, rows) in keyed {
                let value = self.values.get(index).copied().unwrap_or(f64::NAN);
                let cells: Vec<String> = cols
                    .iter()
                    .map(|(name, get)| {
                        let (m, s) = mean_sd(&rows.iter().map(|r| get(r)).collect::<Vec<_>>());
                        let digits = if name.starts_with("AUC") { 3 } else { 2 };
                        if s.is_finite() {
                            format!("{m:.digits$} ± {s:.digits$}")
                        } else {
                            format!("{m:.digits$}")
                        }
                    })
                    .collect();
                out.push_str(&format!(
                    "| {} | {} | {} |\n",
                    value_label(self.axis, value),
                    model.name(),
                    cells.join(" | ")
                ));
            }
        }
        out
    }

    /// One SVG figure per reactor (minFDE, wFDE and task AUC against the swept value), named
    /// `{axis}-{reactor}.svg`. TAP is dashed; in an alpha sweep it is the alpha = 0 point of
    /// every TIP line.
    pub fn figures(&self) -> Vec<(String, String)> {
        let groups = groups(self);
        let ticks: Vec<String> = self
            .values
            .iter()
            .map(|&v| value_label(self.axis, v))
            .collect();
        let mut reactors: Vec<ReactorKind> = self.rows.iter().map(|r| r.reactor).collect();
        reactors.dedup();
        let x_label = if self.axis == "k" {
            "number of samples K"
        } else {
            "task-loss weight alpha"
        };
        reactors
            .into_iter()
            .map(|reactor| {
                let series = |model: ModelKind, get: &dyn Fn(&SweepRow) -> f64, label: String| {
                    let mut points: Vec<(usize, f64, f64)> = groups
                        .iter()
                        .filter(|((r, m, _), _)| {
                            *r == reactor
                                && (*m == model || (self.axis == "alpha" && *m == ModelKind::Tap))
                        })
                        .map(|((_, _, i), rows)| {
                            let (m, s) = mean_sd(&rows.iter().map(|r| get(r)).collect::<Vec<_>>());
                            (*i, m, s)
                        })
                        .collect();
                    points.sort_by_key(|p| p.0);
                    Series {
                        label,
                        points,
                        dashed: model == ModelKind::Tap,
                    }
                };
                let models: Vec<ModelKind> = if self.axis == "k" {
                    std::iter::once(ModelKind::Tap)
                        .chain(ModelKind::tips(self.family).iter().copied())
                        .collect()
                } else {
                    ModelKind::tips(self.family).to_vec()
                };
                let accuracy = |title: &str, get: fn(&SweepRow) -> f64| Panel {
                    title: title.into(),
                    y_label: format!("{title} (m)"),
                    series: models
                        .iter()
                        .map(|&m| series(m, &get, m.name().into()))
                        .collect(),
                };
                let mut auc = Panel {
                    title: "task AUC-ROC".into(),
                    y_label: "AUC-ROC".into(),
                    series: Vec::new(),
                };
                for &m in &models {
                    for name in auc_names(self.family) {
                        // Each TIP on its own task's AUC (the paper's highlighted cells); TAP
                        // on all of them.
                        let own = match m {
                            ModelKind::TipP => *name == "P",
                            ModelKind::TipPa => *name == "Pa",
                            _ => true,
                        };
                        if own {
                            let key = name.to_string();
                            let get =
                                move |r: &SweepRow| r.auc.get(&key).copied().unwrap_or(f64::NAN);
                            auc.series
                                .push(series(m, &get, format!("{} AUC_{name}", m.name())));
                        }
                    }
                }
                let panels = [
                    accuracy("minFDE", |r| r.min_fde_m),
                    accuracy("wFDE", |r| r.w_fde_m),
                    auc,
                ];
                let title = format!(
                    "{} sweep, {} family, reactor {reactor} (mean ± sd over seeds)",
                    self.axis, self.family
                );
                (
                    format!("{}-{reactor}.svg", self.axis),
                    line_chart_svg(&title, x_label, &ticks, &panels),
                )
            })
            .collect()
    }

    /// Writes `runs.csv`, `summary.csv`, `tables.md`, `sweep.json` and the figures into `dir`
    /// (each atomically); returns the paths written.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, SweepError> {
        let mut files = vec![
            ("runs.csv".to_string(), self.runs_csv()),
            ("summary.csv".to_string(), self.summary_csv()),
            ("tables.md".to_string(), self.markdown()),
            (
                "sweep.json".to_string(),
                serde_json::to_string_pretty(self).map_err(|e| SweepError::Io {
                    path: dir.join("sweep.json"),
                    source: std::io::Error::other(e),
                })?,
            ),
        ];
        files.extend(self.figures());
        let mut written = Vec::new();
        for (name, text) in files {
            let path = dir.join(name);
            write_atomic(&path, text.as_bytes()).map_err(|source| SweepError::Io {
                path: path.clone(),
                source,
            })?;
            written.push(path);
        }
        Ok(written)
    }
}

fn csv_slug(name: &str) -> String {
    name.split(' ')
        .next()
        .unwrap_or(name)
        .to_lowercase()
        .replace('-', "_")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(axis: SweepAxis, family: Task) -> SweepSpec {
        SweepSpec {
            axis,
            family,
            reactors: vec![ReactorKind::Idm, ReactorKind::Heuristic],
            seeds: vec![0, 1],
            train: TrainConfig::default(),
            train_cases: 10,
            validation_cases: 10,
            eval_cases: 10,
            agents: 2,
            background_agents: 0,
        }
    }

    #[test]
    fn alpha_zero_is_tap_once_and_k_sweeps_compare_tap_with_tip() {
        let j = jobs(&spec(SweepAxis::Alpha(vec![0.0, 20.0]), Task::Planning)).unwrap();
        // Per reactor and seed: TAP at 0, TIP_P and TIP_Pa at 20: 2 reactors x 2 seeds x 3.
        assert_eq!(j.len(), 12);
        let idm: Vec<(ModelKind, f64, Task)> = j
            .iter()
            .filter(|j| j.reactor == ReactorKind::Idm && j.config.seed == 0)
            .map(|j| (j.kind, j.config.alpha, j.config.task))
            .collect();
        assert_eq!(
            idm,
            [
                (ModelKind::Tap, 0.0, Task::Planning),
                (ModelKind::TipP, 20.0, Task::Planning),
                (ModelKind::TipPa, 20.0, Task::Altruistic)
            ]
        );
        let k = jobs(&spec(SweepAxis::K(vec![1, 4]), Task::Warning)).unwrap();
        let idm: Vec<(ModelKind, f64, usize)> = k
            .iter()
            .filter(|j| j.reactor == ReactorKind::Idm && j.config.seed == 1)
            .map(|j| (j.kind, j.config.alpha, j.config.k))
            .collect();
        assert_eq!(
            idm,
            [
                (ModelKind::Tap, 0.0, 1),
                (ModelKind::TipW, 20.0, 1),
                (ModelKind::Tap, 0.0, 4),
                (ModelKind::TipW, 20.0, 4)
            ]
        );
        let s = spec(SweepAxis::K(vec![1, 4]), Task::Warning);
        let names: std::collections::BTreeSet<String> = k.iter().map(|j| j.file_name(&s)).collect();
        assert_eq!(names.len(), k.len(), "every model has its own file");
        assert!(jobs(&spec(SweepAxis::K(vec![0]), Task::Warning)).is_err());
        assert!(jobs(&spec(SweepAxis::Alpha(vec![]), Task::Warning)).is_err());
        assert!(jobs(&spec(SweepAxis::Alpha(vec![1.0]), Task::Altruistic)).is_err());
    }

    #[test]
    fn mean_and_sample_sd_by_hand() {
        // (1, 2, 6): mean 3, squared deviations 4 + 1 + 9 = 14, / 2 = 7.
        let (m, s) = mean_sd(&[1.0, 2.0, f64::NAN, 6.0]);
        assert_eq!(m, 3.0);
        assert!((s - 7f64.sqrt()).abs() < 1e-12);
        assert!(mean_sd(&[4.0]).1.is_nan());
        assert!(mean_sd(&[]).0.is_nan());
    }

    #[test]
    fn tables_and_figures_hold_every_group() {
        let row = |model, value: f64, seed, auc_p: f64| SweepRow {
            reactor: ReactorKind::Idm,
            value,
            model,
            seed,
            alpha: value,
            k: 6,
            min_ade_m: 1.0 + seed as f64,
            min_fde_m: 2.0,
            w_ade_m: 3.0,
            w_fde_m: 4.0,
            auc: BTreeMap::from([("P".into(), auc_p), ("Pa".into(), 0.5)]),
            train_s: 1.0,
        };
        let results = SweepResults {
            axis: "alpha",
            values: vec![0.0, 20.0],
            family: Task::Planning,
            protocol: "test".into(),
            rows: vec![
                row(ModelKind::Tap, 0.0, 0, 0.6),
                row(ModelKind::Tap, 0.0, 1, 0.8),
                row(ModelKind::TipP, 20.0, 0, 0.7),
                row(ModelKind::TipPa, 20.0, 0, 0.5),
            ],
        };
        let md = results.markdown();
        // TAP over two seeds: minADE 1 and 2 -> 1.50 ± 0.71; AUC_P 0.6 and 0.8 -> 0.700 ± 0.141.
        assert!(md.contains("| 0 | TAP | 1.50 ± 0.71 | 2.00 ± 0.00 | 3.00 ± 0.00 | 4.00 ± 0.00 | 0.700 ± 0.141 | 0.500 ± 0.000 |"), "{md}");
        assert!(md.contains("| 20 | TIP_P | 1.00 |"), "{md}");
        let summary = results.summary_csv();
        assert_eq!(summary.lines().count(), 1 + 3);
        assert!(summary.starts_with("reactor,model,alpha,seeds,minade_mean,minade_sd"));
        assert_eq!(results.runs_csv().lines().count(), 1 + 4);
        let figures = results.figures();
        assert_eq!(figures.len(), 1);
        assert_eq!(figures[0].0, "alpha-idm.svg");
        // Three panels; TIP_P and TIP_Pa each start at TAP's alpha-0 point.
        assert_eq!(figures[0].1.matches("<polyline").count(), 3 * 2);
    }
}
