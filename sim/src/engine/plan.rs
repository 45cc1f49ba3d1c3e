//! The plan of `sim run`, checked once. The options come raw ([`RunOptions`], each one
//! optional: the experiment file's schema, and what the flags set); [`RunPlan::new`] lays the
//! flags over the file over the defaults and checks the result into a plan the engine runs
//! without checking again ([`super::run`]).

use std::path::{Path, PathBuf};

use planner::Task;
use predictor::Backbone;
use reactors::ReactorKind;
use serde::Deserialize;

use super::agents::Agents;
use super::dataset::DEFAULT_SET_CASES;
use super::evaluate::EvalSettings;
use super::predictors::PredictorSpec;
use super::results::CaseRecords;
use super::rollout::settings::{DEFAULT_REPLAN_S, OthersMode, PlannerKind, RolloutSettings};
use super::shard::{Shard, ShardRun};
use super::stratify::{DEFAULT_STRATIFY_POOL, StratifySpec};
use super::training::RunTraining;
use crate::{Error, Result};

/// The results file of a run that names none.
const DEFAULT_OUT: &str = "results.json";

/// The options of a run as given, each optional: the keys of the TOML experiment file
/// (`--config`), and what the flags set. Unknown keys are errors.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunOptions {
    /// The decision task [default: planning].
    pub task: Option<Task>,
    /// How the object reacts to the ego's plans [default: idm].
    pub reactor: Option<ReactorKind>,
    /// Predictors to score; none: log, blind, cv, and TAP and TIP trained here.
    #[serde(default)]
    pub predictors: Vec<PredictorSpec>,
    /// Scenario files or folders; none: the embedded default synthetic set.
    #[serde(default)]
    pub data: Vec<PathBuf>,
    /// Seed of every random choice [default: 0].
    pub seed: Option<u64>,
    /// Results file [default: results.json].
    pub out: Option<PathBuf>,
    /// Cases of the default set [default: [`DEFAULT_SET_CASES`]].
    pub default_cases: Option<u64>,
    /// Closed-loop rollouts instead of one-shot scoring [default: false].
    pub closed_loop: Option<bool>,
    /// Time between replans of a closed loop, s [default: [`DEFAULT_REPLAN_S`]].
    pub replan_s: Option<f32>,
    /// Where the results file keeps its case records [default: inline].
    pub case_records: Option<CaseRecords>,
    /// Training cases of TAP and TIP when no predictor is named [default:
    /// [`super::training::RUN_TRAIN_CASES`]].
    pub train_cases: Option<u64>,
    /// Their validation cases [default: [`super::training::RUN_VALIDATION_CASES`]].
    pub validation_cases: Option<u64>,
    /// Their epochs at most [default: [`super::training::RUN_EPOCHS`]].
    pub epochs: Option<usize>,
    /// Also score a stratified set of this many cases per ground-truth class
    /// ([`super::stratify`]).
    pub stratify: Option<usize>,
    /// Pairs in the stratified set's pool [default: [`DEFAULT_STRATIFY_POOL`]].
    pub stratify_pool: Option<u64>,
    /// The backbone of the models trained when no predictor is named [default:
    /// paper].
    pub backbone: Option<Backbone>,
    /// The planner of a closed loop [default: paper].
    pub planner: Option<PlannerKind>,
    /// How a closed loop's other agents move [default: log].
    pub others: Option<OthersMode>,
}

impl RunOptions {
    /// These options laid over `base`: each option set here wins (a list, when not empty).
    pub fn over(self, base: RunOptions) -> RunOptions {
        fn list<T>(mine: Vec<T>, theirs: Vec<T>) -> Vec<T> {
            if mine.is_empty() { theirs } else { mine }
        }
        RunOptions {
            task: self.task.or(base.task),
            reactor: self.reactor.or(base.reactor),
            predictors: list(self.predictors, base.predictors),
            data: list(self.data, base.data),
            seed: self.seed.or(base.seed),
            out: self.out.or(base.out),
            default_cases: self.default_cases.or(base.default_cases),
            closed_loop: self.closed_loop.or(base.closed_loop),
            replan_s: self.replan_s.or(base.replan_s),
            case_records: self.case_records.or(base.case_records),
            train_cases: self.train_cases.or(base.train_cases),
            validation_cases: self.validation_cases.or(base.validation_cases),
            epochs: self.epochs.or(base.epochs),
            stratify: self.stratify.or(base.stratify),
            stratify_pool: self.stratify_pool.or(base.stratify_pool),
            backbone: self.backbone.or(base.backbone),
            planner: self.planner.or(base.planner),
            others: self.others.or(base.others),
        }
    }
}

/// Where a run's cases come from.
#[derive(Debug, Clone, PartialEq)]
pub enum RunData {
    /// The objects_of_interest pairs of these scenario files or folders.
    Files(Vec<PathBuf>),
    /// This many pairs of the embedded default synthetic set.
    DefaultSet {
        /// Cases generated.
        cases: u64,
    },
}

/// Which predictors a run scores.
#[derive(Debug, Clone, PartialEq)]
pub enum Predictors {
    /// The ones named.
    Named(Vec<PredictorSpec>),
    /// None named: the built-in ones ([`PredictorSpec::BUILT_IN`]) and TAP and TIP of this
    /// backbone trained beside the results file as [`RunPlan::training`] says.
    BuiltInAndTrained(Backbone),
}

/// Open-loop scoring or closed-loop rollouts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mode {
    /// One-shot scoring of every case (`results.json` of [`super::RunResults`]).
    OpenLoop,
    /// Closed-loop rollouts with these settings.
    ClosedLoop(RolloutSettings),
}

/// A recording asked for: the file and which cases it shows.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordRequest {
    /// The `.rrd` file.
    pub path: PathBuf,
    /// How many cases: the first ones of the set that match `filter`.
    pub cases: usize,
    /// Only cases whose id contains this text.
    pub filter: Option<String>,
}

/// A run, checked: what `sim run` does, in a form that cannot be inconsistent.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPlan {
    pub(super) settings: EvalSettings,
    pub(super) predictors: Predictors,
    pub(super) data: RunData,
    pub(super) agents: Agents,
    pub(super) mode: Mode,
    pub(super) out: PathBuf,
    pub(super) case_records: CaseRecords,
    pub(super) record: Option<RecordRequest>,
    pub(super) training: RunTraining,
    pub(super) stratify: Option<StratifySpec>,
    pub(super) shard: Option<Shard>,
}

impl RunPlan {
    /// The plan of `options` (the flags already laid over the file: [`RunOptions::over`]) with
    /// the defaults, for `agents` agents per case and `background_agents` background vehicles
    /// per synthetic scenario ([`Agents::new`]), recorded as `record` asks. Errors when the
    /// agents do not fit the task, a closed loop is asked for a task that chooses no plan or
    /// with a replan interval that is not positive, a closed loop's option (planner, others,
    /// replan interval) is given to an open-loop run, the training sizes are 0, `--stratify` is
    /// 0 or asked with files or a closed loop (it draws from a generated pool of one-shot cases),
    /// or a backbone is given beside named predictors (whose checkpoints carry theirs).
    pub fn new(
        options: RunOptions,
        agents: usize,
        background_agents: Option<usize>,
        record: Option<RecordRequest>,
    ) -> Result<Self> {
        let settings = EvalSettings {
            task: options.task.unwrap_or(Task::Planning),
            reactor: options.reactor.unwrap_or(ReactorKind::Idm),
            seed: options.seed.unwrap_or(0),
        };
        let agents = Agents::new(settings.task, agents, background_agents)?;
        let mode = if options.closed_loop.unwrap_or(false) {
            Mode::ClosedLoop(
                RolloutSettings::new(
                    settings.task,
                    settings.reactor,
                    settings.seed,
                    options.replan_s.unwrap_or(DEFAULT_REPLAN_S),
                )?
                .with(
                    options.planner.unwrap_or(PlannerKind::Paper),
                    options.others.unwrap_or(OthersMode::Log),
                ),
            )
        } else if options.planner.is_some()
            || options.others.is_some()
            || options.replan_s.is_some()
        {
            return Err(Error::ClosedLoopOption);
        } else {
            Mode::OpenLoop
        };
        let defaults = RunTraining::default();
        let training = RunTraining {
            train_cases: options.train_cases.unwrap_or(defaults.train_cases),
            validation_cases: options
                .validation_cases
                .unwrap_or(defaults.validation_cases),
            epochs: options.epochs.unwrap_or(defaults.epochs),
        };
        if training.train_cases == 0 || training.validation_cases == 0 || training.epochs == 0 {
            return Err(Error::Settings {
                reason: format!("training sizes must be >= 1: {training:?}"),
            });
        }
        let stratify = match options.stratify {
            None => None,
            Some(per_class) => {
                let refuse = |reason: &str| Error::Stratify {
                    per_class,
                    reason: reason.into(),
                };
                if per_class == 0 {
                    return Err(refuse("draw at least one case per class"));
                }
                if !options.data.is_empty() {
                    return Err(refuse("it draws from a generated pool, not from --data"));
                }
                if !matches!(mode, Mode::OpenLoop) {
                    return Err(refuse("it scores one-shot cases, not closed-loop rollouts"));
                }
                Some(StratifySpec {
                    per_class,
                    pool: options.stratify_pool.unwrap_or(DEFAULT_STRATIFY_POOL),
                })
            }
        };
        let predictors = match (options.predictors.is_empty(), options.backbone) {
            (true, backbone) => Predictors::BuiltInAndTrained(backbone.unwrap_or_default()),
            (false, None) => Predictors::Named(options.predictors),
            (false, Some(backbone)) => return Err(Error::BackboneOfNamed(backbone)),
        };
        Ok(Self {
            settings,
            training,
            stratify,
            predictors,
            data: if options.data.is_empty() {
                RunData::DefaultSet {
                    cases: options.default_cases.unwrap_or(DEFAULT_SET_CASES),
                }
            } else {
                RunData::Files(options.data)
            },
            agents,
            mode,
            out: options.out.unwrap_or_else(|| PathBuf::from(DEFAULT_OUT)),
            case_records: options.case_records.unwrap_or_default(),
            record,
            shard: None,
        })
    }

    /// This plan run as `shard` of a sharded run ([`super::shard`]): its results file becomes a
    /// shard file, `results.shard-I-of-N.json` unless an output was named. Refuses a plan whose
    /// shards would not add up to the single run: TAP and TIP trained here (each shard would
    /// train its own: train them once with `sim train` and name them with `--predictor`),
    /// `--stratify` (its set is drawn, not split) and `--record`.
    pub fn sharded(mut self, shard: Shard) -> Result<Self> {
        let refuse = |reason: &str| Error::Shard {
            reason: format!("--shard {shard}: {reason}"),
        };
        if matches!(self.predictors, Predictors::BuiltInAndTrained(_)) {
            return Err(refuse(
                "a sharded run needs named predictors (--predictor): without them each shard would train its own TAP and TIP; train them once with `sim train` and pass --predictor tap:PATH --predictor tip:PATH",
            ));
        }
        if self.stratify.is_some() {
            return Err(refuse(
                "--stratify draws its own set, which is not split into shards",
            ));
        }
        if self.record.is_some() {
            return Err(refuse(
                "--record records one process's cases; run it unsharded",
            ));
        }
        if self.out == Path::new(DEFAULT_OUT) {
            self.out = PathBuf::from(format!(
                "results.shard-{}-of-{}.json",
                shard.index, shard.count
            ));
        }
        self.shard = Some(shard);
        Ok(self)
    }

    /// The run's settings in words, the same in every shard of it: the sim version and the plan
    /// less its output file and shard. A shard file keeps it and its hash
    /// ([`super::shard::ShardHeader`]).
    pub fn settings_text(&self) -> String {
        let mut plan = self.clone();
        plan.out = PathBuf::new();
        plan.shard = None;
        format!("sim {} {plan:?}", env!("CARGO_PKG_VERSION"))
    }

    /// The shard this plan runs, with what its file records.
    pub fn shard_run(&self) -> Option<ShardRun> {
        self.shard.map(|shard| ShardRun {
            shard,
            settings: self.settings_text(),
            case_records: self.case_records,
        })
    }

    /// The run's task, reactor and seed.
    pub fn settings(&self) -> &EvalSettings {
        &self.settings
    }

    /// Open or closed loop.
    pub fn mode(&self) -> &Mode {
        &self.mode
    }

    /// The results file.
    pub fn out(&self) -> &std::path::Path {
        &self.out
    }

    /// Where the results file keeps its case records.
    pub fn case_records(&self) -> CaseRecords {
        self.case_records
    }

    /// The recording asked for, if any.
    pub fn record(&self) -> Option<&RecordRequest> {
        self.record.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_override_the_file_and_the_file_the_defaults() {
        let file: RunOptions = toml::from_str(
            "task = \"warning\"\nreactor = \"idm\"\npredictors = [\"cv\"]\nseed = 7\n",
        )
        .unwrap();
        let flags = RunOptions {
            reactor: Some(ReactorKind::Log),
            ..RunOptions::default()
        };
        let plan = RunPlan::new(flags.over(file), 2, None, None).unwrap();
        assert_eq!(
            plan.settings,
            EvalSettings {
                task: Task::Warning,
                reactor: ReactorKind::Log,
                seed: 7
            }
        );
        assert_eq!(plan.predictors, Predictors::Named(vec![PredictorSpec::Cv]));
        assert_eq!(
            plan.data,
            RunData::DefaultSet {
                cases: DEFAULT_SET_CASES
            }
        );
        assert_eq!(plan.out(), std::path::Path::new("results.json"));
        assert_eq!(plan.mode, Mode::OpenLoop);
        assert!(toml::from_str::<RunOptions>("bogus = 1").is_err());
    }

    #[test]
    fn a_plan_that_cannot_run_is_refused_when_it_is_made() {
        let closed = |task, replan_s| RunOptions {
            task: Some(task),
            closed_loop: Some(true),
            replan_s,
            ..RunOptions::default()
        };
        let plan = RunPlan::new(closed(Task::Altruistic, None), 2, None, None).unwrap();
        assert!(matches!(plan.mode, Mode::ClosedLoop(s) if s.replan_s() == DEFAULT_REPLAN_S));
        assert!(matches!(
            RunPlan::new(closed(Task::Warning, None), 2, None, None),
            Err(Error::NotPlanning(Task::Warning))
        ));
        assert!(matches!(
            RunPlan::new(closed(Task::Planning, Some(-1.0)), 2, None, None),
            Err(Error::ReplanInterval(_))
        ));
        assert!(matches!(
            RunPlan::new(RunOptions::default(), 4, None, None),
            Err(Error::Agents { agents: 4 })
        ));
        // --stratify draws one-shot cases from a generated pool: not from files, not for a
        // closed loop, and at least one per class.
        let stratify = |per_class, data: Vec<PathBuf>, closed_loop| RunOptions {
            stratify: Some(per_class),
            data,
            closed_loop,
            ..RunOptions::default()
        };
        let plan = RunPlan::new(stratify(5, Vec::new(), None), 2, None, None).unwrap();
        assert_eq!(
            plan.stratify,
            Some(StratifySpec {
                per_class: 5,
                pool: DEFAULT_STRATIFY_POOL
            })
        );
        for bad in [
            stratify(0, Vec::new(), None),
            stratify(5, vec![PathBuf::from("x.tfrecord")], None),
            stratify(5, Vec::new(), Some(true)),
        ] {
            assert!(matches!(
                RunPlan::new(bad, 2, None, None),
                Err(Error::Stratify { .. })
            ));
        }
        let no_epochs = RunOptions {
            epochs: Some(0),
            ..RunOptions::default()
        };
        assert!(matches!(
            RunPlan::new(no_epochs, 2, None, None),
            Err(Error::Settings { .. })
        ));
        assert_eq!(
            RunPlan::new(RunOptions::default(), 2, None, None)
                .unwrap()
                .training,
            RunTraining::default()
        );
        // The backbone picks the trained models; named checkpoints carry their own.
        let vector = RunOptions {
            backbone: Some(Backbone::Vector),
            ..RunOptions::default()
        };
        let plan = RunPlan::new(vector.clone(), 2, None, None).unwrap();
        assert_eq!(
            plan.predictors,
            Predictors::BuiltInAndTrained(Backbone::Vector)
        );
        let named = RunOptions {
            predictors: vec![PredictorSpec::Cv],
            ..vector
        };
        assert!(matches!(
            RunPlan::new(named, 2, None, None),
            Err(Error::BackboneOfNamed(Backbone::Vector))
        ));
        let file: RunOptions = toml::from_str("backbone = \"vector\"\n").unwrap();
        assert_eq!(file.backbone, Some(Backbone::Vector));
    }

    #[test]
    fn a_shard_needs_a_plan_whose_shards_add_up() {
        let shard = Shard { index: 1, count: 4 };
        let named = RunOptions {
            predictors: vec![PredictorSpec::Cv],
            ..RunOptions::default()
        };
        let plan = RunPlan::new(named.clone(), 2, None, None)
            .unwrap()
            .sharded(shard)
            .unwrap();
        assert_eq!(plan.out(), Path::new("results.shard-1-of-4.json"));
        let run = plan.shard_run().unwrap();
        assert_eq!(run.shard, shard);
        // Every shard of the run has the same settings, whatever its output file.
        let elsewhere = RunOptions {
            out: Some(PathBuf::from("elsewhere/s1.json")),
            ..named.clone()
        };
        let other = RunPlan::new(elsewhere, 2, None, None).unwrap();
        assert_eq!(
            other.clone().sharded(shard).unwrap().out(),
            Path::new("elsewhere/s1.json")
        );
        assert_eq!(other.settings_text(), run.settings);
        let seed = RunOptions {
            seed: Some(1),
            ..named.clone()
        };
        assert_ne!(
            RunPlan::new(seed, 2, None, None).unwrap().settings_text(),
            run.settings
        );
        // Refused: trained here, a drawn set, a recording.
        let record = RecordRequest {
            path: PathBuf::from("r.rrd"),
            cases: 1,
            filter: None,
        };
        let stratified = RunOptions {
            stratify: Some(5),
            ..named.clone()
        };
        for plan in [
            RunPlan::new(RunOptions::default(), 2, None, None),
            RunPlan::new(stratified, 2, None, None),
            RunPlan::new(named, 2, None, Some(record)),
        ] {
            assert!(matches!(
                plan.unwrap().sharded(shard),
                Err(Error::Shard { .. })
            ));
        }
    }
}
