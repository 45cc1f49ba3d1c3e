//! `sim train`: train TIP (alpha > 0) or TAP (alpha 0) in the loop, with per-epoch validation.

use std::path::PathBuf;

use planner::Task;
use predictor::{AccNorm, Backbone, TrainConfig};
use reactors::ReactorKind;
use sim::engine::rollout::{DEFAULT_REPLAN_S, OthersMode, PlannerKind, RolloutSettings};
use sim::engine::training::{Objective, TrainingSets, Watch, train_model_for, training_sets};
use sim::engine::{Agents, EvalSettings, Layout, Recorder};

use super::progress::EpochBar;

/// The agents of the warning task, and the synthetic background traffic that supplies them.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct AgentArgs {
    /// Agents of the warning task: the ego, the object and the N - 2 nearest others valid
    /// throughout (paper: 2; its appendix: 4). Cases with fewer are skipped and counted.
    #[arg(long, default_value_t = 2)]
    pub agents: usize,
    /// Background vehicles per synthetic scenario [default: 0; 2 (N - 2) with --agents N > 2].
    #[arg(long)]
    pub background_agents: Option<usize>,
}

impl AgentArgs {
    /// The agents of `task`'s cases, checked against it.
    pub fn agents(&self, task: Task) -> sim::Result<Agents> {
        Agents::new(task, self.agents, self.background_agents)
    }
}

/// Arguments of `sim train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Task whose utility the task loss uses.
    #[arg(long, default_value = "planning")]
    task: Task,
    /// Weight of the task loss (paper: 20; 0 trains TAP).
    #[arg(long, default_value_t = 20.0)]
    alpha: f64,
    /// Samples per forecast (paper: 6).
    #[arg(long, default_value_t = 6)]
    k: usize,
    /// Reactor that gives the training truths.
    #[arg(long, default_value = "idm")]
    reactor: ReactorKind,
    /// Scenario files or folders (one in ten cases, by id hash, validates), one or more after
    /// the flag. Without it, a synthetic training set and a separate validation set, never the
    /// evaluation set.
    #[arg(long, num_args = 1.., value_name = "PATH")]
    data: Vec<PathBuf>,
    /// Epochs at most (paper: 20); early stopping may end training sooner (see --patience).
    #[arg(long, default_value_t = 20)]
    epochs: usize,
    /// Early stopping: stop after this many epochs in a row without a new best validation loss
    /// (0: never) [default: 3, PyTorch Lightning's].
    #[arg(long, default_value_t = predictor::DEFAULT_PATIENCE)]
    patience: usize,
    /// The norm of L_acc: `trajectory` (the paper's ||x^(k) - S||_2 over the whole trajectory)
    /// or `mean` (the mean per-step distance, about 1/sqrt(80) of the paper's scale); recorded
    /// in the checkpoint's sidecar.
    #[arg(long, default_value = "trajectory")]
    acc_norm: AccNorm,
    /// Seed of every random choice (weights, dropout, shuffling, ego choice, reactor coins).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Checkpoint: `MODEL.safetensors` and its `MODEL.json` sidecar, written every epoch.
    #[arg(long, default_value = "model.safetensors")]
    out: PathBuf,
    /// Continue the checkpoint at `--out` up to `--epochs`.
    #[arg(long)]
    resume: bool,
    /// Synthetic training cases (without `--data`).
    #[arg(long, default_value_t = 50_000)]
    train_cases: u64,
    /// Synthetic validation cases (without `--data`).
    #[arg(long, default_value_t = 5_000)]
    validation_cases: u64,
    /// Softmax temperature of the task loss (paper: 1; an extension).
    #[arg(long, default_value_t = 1.0)]
    temperature: f64,
    /// Gaussian noise on the task loss's estimated utilities, as a fraction of their magnitude
    /// (the paper's robustness study: 0.25).
    #[arg(long, default_value_t = 0.0)]
    utility_noise: f64,
    /// The scene encoder: `paper` (the pair's past positions) or `vector` (every agent's state
    /// and the map around the pair; its sets are built with maps).
    #[arg(long, default_value = "paper")]
    backbone: Backbone,
    /// The planner whose choice the task loss trains for: `paper` (the three plans under the
    /// task's utility) or `pdm` (the PDM planner's proposals at each case's start, L_task over
    /// a smooth surrogate of its score, softmax temperature 1/12 whatever --temperature says;
    /// the sets are built with the closed loop's maps). Planning task only.
    #[arg(long, default_value = "paper")]
    planner: PlannerKind,
    /// With `--planner pdm`: the other agents of the closed loop whose oracle labels the best
    /// proposal (`log` replays them, `idm` drives them).
    #[arg(long, default_value = "log")]
    others: OthersMode,
    #[command(flatten)]
    agents: AgentArgs,
    /// Write a Rerun recording of the training to this `.rrd` file: loss terms, validation
    /// minADE/minFDE/AUC-ROC and ROC curves per epoch.
    #[arg(long, value_name = "FILE.rrd")]
    record: Option<PathBuf>,
}

/// Runs `sim train`.
pub fn run(args: &TrainArgs) -> anyhow::Result<()> {
    let settings = EvalSettings {
        task: args.task,
        reactor: args.reactor,
        seed: args.seed,
    };
    let agents = args.agents.agents(args.task)?;
    let sets = training_sets(
        &args.data,
        args.train_cases,
        args.validation_cases,
        args.seed,
        &agents,
    )?
    .for_backbone(args.backbone)?;
    // The closed loop whose proposals a pdm model trains for (none for the paper's plans).
    let rollout = match args.planner {
        PlannerKind::Paper => None,
        PlannerKind::Pdm => {
            if args.task != Task::Planning {
                anyhow::bail!("--planner pdm trains the planning task, not {}", args.task);
            }
            Some(
                RolloutSettings::new(args.task, args.reactor, args.seed, DEFAULT_REPLAN_S)?
                    .with(args.planner, args.others),
            )
        }
    };
    let (sets, objective) = match &rollout {
        None => (sets, Objective::ThreePlans),
        Some(rollout) => {
            let budget = rollout.map_budget();
            let sets = TrainingSets {
                train: sets.train.with_maps(&budget)?,
                validation: sets.validation.with_maps(&budget)?,
            };
            (sets, Objective::Pdm(rollout))
        }
    };
    eprintln!(
        "training the {} backbone on {} cases ({}), validating on {} ({})",
        args.backbone,
        sets.train.cases.len(),
        sets.train.source,
        sets.validation.cases.len(),
        sets.validation.source
    );
    let config = TrainConfig {
        task: args.task,
        alpha: args.alpha,
        k: args.k,
        acc_norm: args.acc_norm,
        epochs: args.epochs,
        patience: (args.patience > 0).then_some(args.patience),
        seed: args.seed,
        temperature: args.temperature,
        utility_noise: args.utility_noise,
        backbone: args.backbone,
        ..TrainConfig::default()
    };
    let mut recorder = args
        .record
        .as_deref()
        .map(|p| Recorder::create(p, Layout::Training))
        .transpose()?;
    let watch = Watch {
        progress: &mut EpochBar::default(),
        recorder: recorder.as_mut(),
    };
    train_model_for(
        objective,
        &sets,
        &settings,
        config,
        &args.out,
        args.resume,
        watch,
    )?;
    if let (Some(recorder), Some(path)) = (recorder, &args.record) {
        recorder.finish()?;
        eprintln!("recording written to {}", path.display());
    }
    eprintln!(
        "model written to {} (sidecar {})",
        args.out.display(),
        predictor::sidecar_path(&args.out).display()
    );
    Ok(())
}
