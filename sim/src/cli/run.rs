//! `sim run`: evaluate predictors in the loop and write `results.json`.
//!
//! Options come from the command line, from a TOML experiment file (`--config`), or both: a
//! flag given on the command line overrides the file, the file overrides the defaults.

use std::path::{Path, PathBuf};

use anyhow::Context;
use planner::Task;
use predictor::Backbone;
use reactors::ReactorKind;
use sim::engine::results::{CaseRecords, case_lines_path};
use sim::engine::rollout::{OthersMode, PlannerKind};
use sim::engine::shard::SHARD_COUNT_VAR;
use sim::engine::{PredictorSpec, RecordRequest, RunOptions, RunPlan, Shard};

use super::progress::EpochBar;
use super::train::AgentArgs;

/// Arguments of `sim run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// TOML experiment file with any of the keys below (`task`, `reactor`, `predictors`, `data`,
    /// `seed`, `out`, `default_cases`, `closed_loop`, `replan_s`, `planner`, `others`,
    /// `case_records`, `train_cases`, `validation_cases`, `epochs`, `stratify`, `stratify_pool`,
    /// `backbone`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// How the object reacts to the ego's plans: idm, heuristic or log [default: idm].
    #[arg(long)]
    reactor: Option<ReactorKind>,
    /// Predictor to score (repeatable): log (the truth), blind (nothing known of the object),
    /// cv, tip:MODEL.safetensors or tap:MODEL.safetensors, and in the closed loop aggressive
    /// (always the fastest plan). Without it: log, blind, cv, and TAP and TIP trained here first
    /// (to convergence: see --train-cases, --epochs).
    #[arg(long = "predictor")]
    predictors: Vec<PredictorSpec>,
    /// Decision task: planning, altruistic or warning [default: planning].
    #[arg(long)]
    task: Option<Task>,
    /// Scenario files or folders (each scenario's objects_of_interest pair is a case), one or
    /// more after the flag (`--data A B`). Without it, the embedded default synthetic set.
    #[arg(long, num_args = 1.., value_name = "PATH")]
    data: Vec<PathBuf>,
    /// Seed of every random choice (ego choice, reactor coins) [default: 0].
    #[arg(long)]
    seed: Option<u64>,
    /// Results file [default: results.json].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Where the results file keeps its case records: `inline` (in `results.json`), or `jsonl`
    /// (one line per case and predictor in `NAME.cases.jsonl` beside `NAME.json`, which then
    /// holds the settings and the metrics only) [default: inline].
    #[arg(long, value_name = "inline|jsonl")]
    case_records: Option<CaseRecords>,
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
    /// Without --predictor: synthetic training cases of TAP and TIP [default: 50000].
    #[arg(long)]
    train_cases: Option<u64>,
    /// Without --predictor: their validation cases [default: 5000].
    #[arg(long)]
    validation_cases: Option<u64>,
    /// Without --predictor: their epochs at most, with early stopping on the validation loss
    /// (patience 3) [default: 20].
    #[arg(long)]
    epochs: Option<usize>,
    /// Also score a stratified set: N cases of each ground-truth class drawn (with the seed)
    /// from a larger generated pool, reported as its own section beside the natural set.
    #[arg(long, value_name = "N")]
    stratify: Option<usize>,
    /// Pairs in the stratified set's pool (generator seed 2026) [default: 200000].
    #[arg(long, requires = "stratify")]
    stratify_pool: Option<u64>,
    /// Backbone of the TAP and TIP trained when no predictor is named: paper or vector
    /// [default: paper]; named checkpoints carry their own.
    #[arg(long)]
    backbone: Option<Backbone>,
    /// The closed loop's planner: paper (its 0.8x / 1.0x / 1.2x plans and task utility) or pdm
    /// (IDM proposals with a stop and lateral offsets, nuPlan's closed-loop score, an emergency
    /// brake) [default: paper].
    #[arg(long)]
    planner: Option<PlannerKind>,
    /// How a closed loop's other agents move: log (replay, nuPlan's CLS-NR) or idm (IDM along
    /// their logged paths, following whoever is ahead; CLS-R) [default: log].
    #[arg(long)]
    others: Option<OthersMode>,
    /// Write a Rerun recording to this `.rrd` file: the recorded cases (map, agents, plans,
    /// truths, every model's samples, closest approaches, boxes, a summary), each model's ROC
    /// curves, and the trainings' curves when TAP and TIP are trained here.
    #[arg(long, value_name = "FILE.rrd")]
    record: Option<PathBuf>,
    /// Cases to record: the first ones of the set (that match `--record-filter`); parked egos,
    /// which the loop skips, are not recorded.
    #[arg(long, default_value_t = DEFAULT_RECORD_CASES, requires = "record")]
    record_cases: usize,
    /// Record only the cases whose id contains this text (e.g. `four_way`, or a whole id).
    #[arg(long, requires = "record")]
    record_filter: Option<String>,
    /// Evaluate shard I (from 0) of N: the cases whose id hashes to I, written as a shard file
    /// (`results.shard-I-of-N.json` unless --out names one) for `sim merge`. Needs named
    /// predictors. Without the flag: Slurm's SLURM_ARRAY_TASK_ID (less SLURM_ARRAY_TASK_MIN)
    /// of SLURM_ARRAY_TASK_COUNT, or a Kubernetes indexed job's JOB_COMPLETION_INDEX of
    /// TIPSIM_SHARD_COUNT, when set.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
}

/// Cases a recording holds unless `--record-cases` says otherwise (a few MB).
const DEFAULT_RECORD_CASES: usize = 100;

fn read_experiment(path: &Path) -> anyhow::Result<RunOptions> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read experiment file {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("invalid experiment file {}", path.display()))
}

impl RunArgs {
    /// The options the flags set.
    fn options(&self) -> RunOptions {
        RunOptions {
            task: self.task,
            reactor: self.reactor,
            predictors: self.predictors.clone(),
            data: self.data.clone(),
            seed: self.seed,
            out: self.out.clone(),
            default_cases: self.default_cases,
            closed_loop: self.closed_loop.then_some(true),
            replan_s: self.replan_s,
            case_records: self.case_records,
            train_cases: self.train_cases,
            validation_cases: self.validation_cases,
            epochs: self.epochs,
            stratify: self.stratify,
            stratify_pool: self.stratify_pool,
            backbone: self.backbone,
            planner: self.planner,
            others: self.others,
        }
    }

    /// The run's plan: the flags over the experiment file over the defaults, checked.
    fn plan(&self) -> anyhow::Result<RunPlan> {
        let file = match &self.config {
            Some(path) => read_experiment(path)?,
            None => RunOptions::default(),
        };
        let record = self.record.as_ref().map(|path| RecordRequest {
            path: path.clone(),
            cases: self.record_cases,
            filter: self.record_filter.clone(),
        });
        let plan = RunPlan::new(
            self.options().over(file),
            self.agents.agents,
            self.agents.background_agents,
            record,
        )?;
        let shard = match self.shard {
            Some(shard) => Some(shard),
            None => Shard::from_env(|name| std::env::var(name).ok()).with_context(|| {
                format!(
                    "no --shard given, so the shard comes from SLURM_ARRAY_TASK_* or JOB_COMPLETION_INDEX and {SHARD_COUNT_VAR}"
                )
            })?,
        };
        Ok(match shard {
            Some(shard) => plan.sharded(shard)?,
            None => plan,
        })
    }
}

/// Runs `sim run`.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let plan = args.plan()?;
    let mut outcome = sim::engine::run(&plan, &mut EpochBar::default())?;
    println!("{}", outcome.table());
    if let Some(record) = plan.record() {
        eprintln!(
            "recording of {} written to {}",
            outcome.recorded(),
            record.path.display()
        );
    }
    outcome
        .write_json(plan.out(), plan.case_records())
        .with_context(|| format!("cannot write {}", plan.out().display()))?;
    match plan.case_records() {
        _ if plan.shard_run().is_some() => {
            eprintln!("shard file written to {}", plan.out().display());
        }
        CaseRecords::Inline => eprintln!("results written to {}", plan.out().display()),
        CaseRecords::Jsonl => eprintln!(
            "results written to {} (case records in {})",
            plan.out().display(),
            case_lines_path(plan.out()).display()
        ),
    }
    Ok(())
}
