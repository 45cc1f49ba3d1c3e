//! `sim run`: evaluate predictors in the loop and write `results.json`.
//!
//! Options come from the command line, from a TOML experiment file (`--config`), or both: a
//! flag given on the command line overrides the file, the file overrides the defaults.

use std::path::{Path, PathBuf};

use anyhow::Context;
use planner::Task;
use predictor::TrainConfig;
use reactors::ReactorKind;
use serde::Deserialize;
use sim::engine::dataset::synthetic_case_set_with_background;
use sim::engine::{
    CaseSet, DEFAULT_SET_CASES, DEFAULT_SET_SEED, EvalSettings, Layout, PredictorSpec, Recorder,
    evaluate_detailed, load_case_set,
};

use super::train::{AgentArgs, TrainRecording, train_one, training_sets};

/// Arguments of `sim run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// TOML experiment file with any of the keys below (`task`, `reactor`, `predictors`, `data`,
    /// `seed`, `out`, `default_cases`, `closed_loop`, `replan_s`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// How the object reacts to the ego's plans: idm, heuristic or log [default: idm].
    #[arg(long)]
    reactor: Option<ReactorKind>,
    /// Predictor to score (repeatable): log (the truth), cv, tip:MODEL.safetensors or
    /// tap:MODEL.safetensors. Without it: log, cv, and TAP and TIP trained briefly here.
    #[arg(long = "predictor")]
    predictors: Vec<PredictorSpec>,
    /// Decision task: planning, altruistic or warning [default: planning].
    #[arg(long)]
    task: Option<Task>,
    /// Scenario files or folders (each scenario's objects_of_interest pair is a case). Without
    /// it, the embedded default synthetic set.
    #[arg(long)]
    data: Vec<PathBuf>,
    /// Seed of every random choice (ego choice, reactor coins) [default: 0].
    #[arg(long)]
    seed: Option<u64>,
    /// Results file [default: results.json].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Cases in the embedded default set [default: 50000].
    #[arg(long)]
    default_cases: Option<u64>,
    #[command(flatten)]
    agents: AgentArgs,
    /// Closed-loop rollouts instead of one-shot scoring: the ego replans with the predictor in
    /// the loop and the object reacts step by step (reactors idm or log; tasks planning or
    /// altruistic); `log` is the oracle that runs the reactor forward from the current state.
    #[arg(long)]
    closed_loop: bool,
    /// Time between replans of a closed-loop rollout, s [default: 1].
    #[arg(long)]
    replan_s: Option<f32>,
    /// Write a Rerun recording to this `.rrd` file: the recorded cases (map, agents, plans,
    /// truths, every model's samples, closest approaches, boxes, a summary), each model's ROC
    /// curves, and the brief trainings' curves when TAP and TIP are trained here.
    #[arg(long, value_name = "FILE.rrd")]
    record: Option<PathBuf>,
    /// Cases to record: the first ones of the set (that match `--record-filter`); parked egos,
    /// which the loop skips, are not recorded.
    #[arg(long, default_value_t = DEFAULT_RECORD_CASES, requires = "record")]
    record_cases: usize,
    /// Record only the cases whose id contains this text (e.g. `four_way`, or a whole id).
    #[arg(long, requires = "record")]
    record_filter: Option<String>,
}

/// Cases a recording holds unless `--record-cases` says otherwise (a few MB).
const DEFAULT_RECORD_CASES: usize = 100;

/// The experiment file: the same options as the flags.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExperimentFile {
    task: Option<Task>,
    reactor: Option<ReactorKind>,
    #[serde(default)]
    predictors: Vec<PredictorSpec>,
    #[serde(default)]
    data: Vec<PathBuf>,
    seed: Option<u64>,
    out: Option<PathBuf>,
    default_cases: Option<u64>,
    closed_loop: Option<bool>,
    replan_s: Option<f32>,
}

fn read_experiment(path: &Path) -> anyhow::Result<ExperimentFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read experiment file {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("invalid experiment file {}", path.display()))
}

/// Training cases of the brief TAP/TIP training that `sim run` does when no predictor is named.
const BRIEF_TRAIN_CASES: u64 = 8_000;
/// Validation cases of that training.
const BRIEF_VALIDATION_CASES: u64 = 2_000;
/// Epochs of that training (the paper trains 20; `sim train` does by default).
const BRIEF_EPOCHS: usize = 8;

/// Trains TAP (alpha 0) and TIP (the paper's alpha 20) briefly on the default training set,
/// saving them beside the results file, so the README's main command shows both side by side.
pub(super) fn train_brief(
    settings: &EvalSettings,
    agents: &AgentArgs,
    out: &Path,
    mut recording: TrainRecording,
) -> anyhow::Result<Vec<predictor::LearnedPredictor>> {
    let (train, validation) = training_sets(
        &[],
        BRIEF_TRAIN_CASES,
        BRIEF_VALIDATION_CASES,
        settings.seed,
        settings.task,
        agents,
    )?;
    let dir = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut models = Vec::new();
    for (name, alpha) in [("tap", 0.0), ("tip", TrainConfig::default().alpha)] {
        let path = dir.join(format!(
            "{name}-{}-{}.safetensors",
            settings.task, settings.reactor
        ));
        eprintln!(
            "training {name} briefly ({BRIEF_TRAIN_CASES} cases, {BRIEF_EPOCHS} epochs) into {}",
            path.display()
        );
        let config = TrainConfig {
            task: settings.task,
            alpha,
            epochs: BRIEF_EPOCHS,
            seed: settings.seed,
            ..TrainConfig::default()
        };
        models.push(train_one(
            &train,
            &validation,
            settings,
            config,
            &path,
            false,
            recording.as_deref_mut(),
        )?);
    }
    Ok(models)
}

/// Indices of the cases to record: the first `count` of the set whose id contains `filter`.
fn recorded_cases(set: &CaseSet, count: usize, filter: Option<&str>) -> Vec<usize> {
    set.cases
        .iter()
        .enumerate()
        .filter(|(_, c)| filter.is_none_or(|f| c.id.contains(f)))
        .map(|(i, _)| i)
        .take(count)
        .collect()
}

/// Runs `sim run`.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let file = match &args.config {
        Some(path) => read_experiment(path)?,
        None => ExperimentFile::default(),
    };
    let settings = EvalSettings {
        task: args.task.or(file.task).unwrap_or(Task::Planning),
        reactor: args.reactor.or(file.reactor).unwrap_or(ReactorKind::Idm),
        seed: args.seed.or(file.seed).unwrap_or(0),
    };
    let named = [&args.predictors, &file.predictors]
        .into_iter()
        .find(|p| !p.is_empty())
        .cloned();
    let data = if args.data.is_empty() {
        &file.data
    } else {
        &args.data
    };
    let out = args
        .out
        .clone()
        .or(file.out)
        .unwrap_or_else(|| PathBuf::from("results.json"));
    args.agents.check(settings.task)?;
    let set = if data.is_empty() {
        synthetic_case_set_with_background(
            DEFAULT_SET_SEED,
            args.default_cases
                .or(file.default_cases)
                .unwrap_or(DEFAULT_SET_CASES),
            settings.seed,
            args.agents.background(),
        )?
    } else {
        load_case_set(data, settings.seed)?
    };
    let set = args.agents.prepare(set, settings.task);
    if args.closed_loop || file.closed_loop.unwrap_or(false) {
        let replan_s = args.replan_s.or(file.replan_s);
        let recording = match &args.record {
            Some(path) => Some(super::closed_loop::Recording {
                recorder: Recorder::create(path, Layout::Run)?,
                path: path.clone(),
                cases: recorded_cases(&set, args.record_cases, args.record_filter.as_deref()),
            }),
            None => None,
        };
        return super::closed_loop::run(
            &set,
            &settings,
            named.as_deref(),
            replan_s,
            &out,
            recording,
        );
    }
    let mut predictors = Vec::new();
    for spec in named.as_deref().unwrap_or(&PredictorSpec::BUILT_IN) {
        predictors.push(
            spec.build(&settings)
                .with_context(|| format!("predictor {spec}"))?,
        );
    }
    let mut recorder = args
        .record
        .as_deref()
        .map(|p| Recorder::create(p, Layout::Run))
        .transpose()?;
    if named.is_none() {
        for model in train_brief(&settings, &args.agents, &out, recorder.as_mut())? {
            predictors.push(Box::new(model));
        }
    }
    let recorded = match recorder {
        Some(_) => recorded_cases(&set, args.record_cases, args.record_filter.as_deref()),
        None => Vec::new(),
    };
    let (results, details) = evaluate_detailed(&set, &settings, &predictors, &recorded)?;
    println!("{}", results.table());
    if let (Some(mut recorder), Some(path)) = (recorder, &args.record) {
        recorder.record_run(&set, &results, &details)?;
        recorder.finish()?;
        eprintln!(
            "recording of {} cases written to {}",
            details.len(),
            path.display()
        );
    }
    results
        .write_json(&out)
        .with_context(|| format!("cannot write {}", out.display()))?;
    eprintln!("results written to {}", out.display());
    Ok(())
}
