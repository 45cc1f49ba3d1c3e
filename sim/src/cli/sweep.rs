//! `sim sweep`: the paper's alpha and K studies in one command each.

use std::path::PathBuf;

use anyhow::Context;
use planner::Task;
use predictor::{AccNorm, Backbone, TrainConfig};
use reactors::ReactorKind;
use sim::engine::Shard;
use sim::engine::sweep::{SweepAxis, SweepSpec, missing_models, run_sweep, train_sweep_shard};

use super::progress::progress;
use super::train::AgentArgs;

/// Arguments of `sim sweep`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("axis").required(true).args(["alpha", "k"])))]
pub struct SweepArgs {
    /// Sweep the task-loss weight over these values (paper: 0,1,5,20,100); K is `--k-fixed`.
    #[arg(long, value_delimiter = ',')]
    alpha: Vec<f64>,
    /// Sweep the number of samples over these values (paper: 1,2,4,6,8); TIP's alpha is
    /// `--alpha-fixed`.
    #[arg(long, value_delimiter = ',')]
    k: Vec<usize>,
    /// `planning` (trains TIP_P and TIP_Pa, scores each on AUC-ROC_P and AUC-ROC_Pa) or
    /// `warning`.
    #[arg(long, default_value = "planning")]
    task: Task,
    /// Reactors, each swept separately.
    #[arg(long, value_delimiter = ',', default_value = "idm,heuristic")]
    reactor: Vec<ReactorKind>,
    /// Seeds; every model is trained and scored once per seed.
    #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
    seeds: Vec<u64>,
    /// K of every model in an alpha sweep (paper: 6).
    #[arg(long, default_value_t = 6)]
    k_fixed: usize,
    /// Alpha of the TIP models in a K sweep (paper: 20).
    #[arg(long, default_value_t = 20.0)]
    alpha_fixed: f64,
    /// Epochs per model at most (paper: 20), with early stopping (see --patience).
    #[arg(long, default_value_t = 20)]
    epochs: usize,
    /// Early stopping: stop after this many epochs in a row without a new best validation loss
    /// (0: never) [default: 3, PyTorch Lightning's].
    #[arg(long, default_value_t = predictor::DEFAULT_PATIENCE)]
    patience: usize,
    /// The norm of L_acc: `trajectory` (the paper's) or `mean` (the mean per-step distance).
    #[arg(long, default_value = "trajectory")]
    acc_norm: AccNorm,
    /// Synthetic training cases per model.
    #[arg(long, default_value_t = 50_000)]
    train_cases: u64,
    /// Synthetic validation cases per model.
    #[arg(long, default_value_t = 5_000)]
    validation_cases: u64,
    /// Cases of the default evaluation set each model (and baseline) is scored on: all 50,000
    /// by default, which hold about 150 of the rarest class under IDM.
    #[arg(long, default_value_t = sim::engine::DEFAULT_SET_CASES)]
    eval_cases: u64,
    /// Gaussian noise on the task loss's estimated utilities, as a fraction of their magnitude.
    #[arg(long, default_value_t = 0.0)]
    utility_noise: f64,
    /// The scene encoder of every model: `paper` or `vector` (its sets are built with maps).
    #[arg(long, default_value = "paper")]
    backbone: Backbone,
    /// Output folder: tables.md, summary.csv, runs.csv, sweep.json, one SVG per reactor, and
    /// the checkpoints under models/ (reused when the sweep runs again).
    #[arg(long, default_value = "sweep")]
    out: PathBuf,
    #[command(flatten)]
    agents: AgentArgs,
    /// Train only shard I (from 0) of N of the models (model i of the sweep's list is shard
    /// i % N's) into OUT/models, then stop; the same `sim sweep` without it (and with
    /// --trained) scores them all and writes the tables. Without the flag, Slurm's and
    /// Kubernetes' job-array variables as for `sim run --shard`.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
    /// Score only: refuse, naming them, models whose checkpoint is not in OUT/models (the
    /// last step after `--shard` runs).
    #[arg(long, conflicts_with = "shard")]
    trained: bool,
}

/// Runs `sim sweep`.
pub fn run(args: &SweepArgs) -> anyhow::Result<()> {
    let axis = if args.alpha.is_empty() {
        SweepAxis::K(args.k.clone())
    } else {
        SweepAxis::Alpha(args.alpha.clone())
    };
    let spec = SweepSpec {
        axis,
        family: args.task,
        reactors: args.reactor.clone(),
        seeds: args.seeds.clone(),
        train: TrainConfig {
            alpha: args.alpha_fixed,
            k: args.k_fixed,
            acc_norm: args.acc_norm,
            epochs: args.epochs,
            patience: (args.patience > 0).then_some(args.patience),
            utility_noise: args.utility_noise,
            backbone: args.backbone,
            ..TrainConfig::default()
        },
        train_cases: args.train_cases,
        validation_cases: args.validation_cases,
        eval_cases: args.eval_cases,
        agents: args.agents.agents(args.task)?,
    };
    let shard = match args.shard {
        Some(shard) => Some(shard),
        None if args.trained => None,
        None => Shard::from_env(|name| std::env::var(name).ok())?,
    };
    if args.trained {
        let missing = missing_models(&spec, &args.out)?;
        anyhow::ensure!(
            missing.is_empty(),
            "sweep --trained: {} of the models are not in {}: {}",
            missing.len(),
            args.out.join("models").display(),
            missing.join(", ")
        );
    }
    let total = sim::engine::sweep::jobs(&spec)?.len();
    let report = |job: &sim::engine::sweep::SweepJob, took: std::time::Duration, reused: bool| {
        eprintln!(
            "{} {} {} alpha {} k {} seed {} in {:.1} s",
            if reused { "checkpoint of" } else { "trained" },
            job.reactor,
            job.kind.name(),
            job.config.alpha,
            job.config.k,
            job.config.seed,
            took.as_secs_f64()
        )
    };
    if let Some(shard) = shard {
        let mine = train_sweep_shard(&spec, &args.out, shard, &report)
            .with_context(|| format!("sweep shard {shard} into {}", args.out.display()))?;
        eprintln!(
            "shard {shard}: {mine} of {total} models in {}; score them all with the same sweep, --trained, without --shard",
            args.out.join("models").display()
        );
        return Ok(());
    }
    eprintln!(
        "sweep over {}: {total} models into {}",
        spec.axis.name(),
        args.out.join("models").display()
    );
    let bar = progress(total as u64, "models");
    let results = run_sweep(&spec, &args.out, &|job, took, reused| {
        bar.suspend(|| report(job, took, reused));
        bar.inc(1);
    })
    .with_context(|| format!("sweep into {}", args.out.display()))?;
    bar.finish_and_clear();
    println!("{}", results.markdown());
    for path in results.write(&args.out)? {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
