//! `sim run`: evaluate predictors in the loop and write `results.json`.
//!
//! Options come from the command line, from a TOML experiment file (`--config`), or both: a
//! flag given on the command line overrides the file, the file overrides the defaults.

use std::path::{Path, PathBuf};

use anyhow::Context;
use planner::Task;
use reactors::ReactorKind;
use serde::Deserialize;
use sim::engine::{
    DEFAULT_SET_CASES, EvalSettings, PredictorSpec, default_case_set, evaluate, load_case_set,
};

/// Arguments of `sim run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// TOML experiment file with any of the keys below (`task`, `reactor`, `predictors`, `data`,
    /// `seed`, `out`, `default_cases`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// How the object reacts to the ego's plans: idm, heuristic or log [default: idm].
    #[arg(long)]
    reactor: Option<ReactorKind>,
    /// Predictor to score (repeatable): log (the truth) or cv. Without it, all are compared.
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
}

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
}

fn read_experiment(path: &Path) -> anyhow::Result<ExperimentFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read experiment file {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("invalid experiment file {}", path.display()))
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
    let specs = [&args.predictors, &file.predictors]
        .into_iter()
        .find(|p| !p.is_empty())
        .cloned()
        .unwrap_or_else(|| PredictorSpec::BUILT_IN.to_vec());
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
    let set = if data.is_empty() {
        default_case_set(
            args.default_cases
                .or(file.default_cases)
                .unwrap_or(DEFAULT_SET_CASES),
            settings.seed,
        )?
    } else {
        load_case_set(data, settings.seed)?
    };
    let predictors: Vec<_> = specs.iter().map(|s| s.build(&settings)).collect();
    let results = evaluate(set, &settings, &predictors)?;
    println!("{}", results.table());
    results
        .write_json(&out)
        .with_context(|| format!("cannot write {}", out.display()))?;
    eprintln!("results written to {}", out.display());
    Ok(())
}
