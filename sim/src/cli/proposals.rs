//! `sim proposals`: the `pdm` planner's open loop at each case's start (issue 16's open-loop
//! table): every predictor's AUC-ROC over the proposals, mean regret and wrong choices, as JSON.

use std::path::{Path, PathBuf};

use planner::Task;
use reactors::ReactorKind;
use sim::engine::proposal_eval::{ProposalRow, proposal_open_loop};
use sim::engine::proposal_scatter::{ScatterPoint, scatter_svg, spearman};
use sim::engine::rollout::{DEFAULT_REPLAN_S, OthersMode, PlannerKind, RolloutSettings};
use sim::engine::{Agents, DEFAULT_SET_SEED, Forecaster, PredictorSpec};

/// Arguments of `sim proposals`.
#[derive(Debug, clap::Args)]
pub struct ProposalsArgs {
    /// Predictors to score (`log`, `blind`, `cv`, `tap:PATH`, `tip:PATH`), one or more.
    #[arg(long = "predictor", required = true)]
    predictors: Vec<PredictorSpec>,
    /// Reactor of the object (and of the oracle's truths).
    #[arg(long, default_value = "idm")]
    reactor: ReactorKind,
    /// How the other agents move (`log` or `idm`).
    #[arg(long, default_value = "log")]
    others: OthersMode,
    /// The first N cases of the default evaluation set (generator seed 2023).
    #[arg(long, default_value_t = 2_000)]
    default_cases: u64,
    /// Background vehicles per scenario of that set (the others that `--others` moves).
    #[arg(long, default_value_t = 0)]
    background_agents: usize,
    /// Run seed (the reactor's and the ego choice's).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Where to write the rows (JSON).
    #[arg(long, default_value = "proposals.json")]
    out: PathBuf,
    /// A closed-loop `results.json` of the same predictors: print Spearman's rank correlation
    /// between the trained models' (`tap:`, `tip:`) open-loop AUC-ROC (and regret) and their
    /// closed-loop score, and draw the scatter into `--figure`.
    #[arg(long, value_name = "RESULTS.json")]
    closed: Option<PathBuf>,
    /// The scatter's SVG file (with `--closed`).
    #[arg(long, default_value = "open_vs_closed.svg")]
    figure: PathBuf,
}

/// Runs `sim proposals`.
pub fn run(args: &ProposalsArgs) -> anyhow::Result<()> {
    let settings = RolloutSettings::new(Task::Planning, args.reactor, args.seed, DEFAULT_REPLAN_S)?
        .with(PlannerKind::Pdm, args.others);
    let set = Agents::new(Task::Planning, 2, Some(args.background_agents))?
        .synthetic_set(DEFAULT_SET_SEED, args.default_cases, args.seed)?
        .with_maps(&settings.map_budget())?;
    let forecasters = args
        .predictors
        .iter()
        .map(|p| Forecaster::from_spec(p, &settings))
        .collect::<sim::Result<Vec<_>>>()?;
    let rows = proposal_open_loop(&set, &settings, &forecasters)?;
    println!(
        "{:<40} {:>6} {:>8} {:>8} {:>7}",
        "predictor", "cases", "AUC-ROC", "regret", "wrong"
    );
    for r in &rows {
        let auc = r.auc_roc.map_or("-".into(), |a| format!("{a:.4}"));
        println!(
            "{:<40} {:>6} {:>8} {:>8.4} {:>7.4}",
            r.predictor, r.cases, auc, r.mean_regret, r.wrong_choices
        );
    }
    std::fs::write(&args.out, serde_json::to_string_pretty(&rows)? + "\n")?;
    eprintln!("rows written to {}", args.out.display());
    if let Some(closed) = &args.closed {
        correlate(&rows, closed, &args.figure)?;
    }
    Ok(())
}

/// The rank correlations of the trained models' open-loop rows with their closed-loop scores in
/// `closed`, printed, and the AUC scatter drawn into `figure`.
fn correlate(rows: &[ProposalRow], closed: &Path, figure: &Path) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(closed)
        .map_err(|e| anyhow::anyhow!("{}: {e}", closed.display()))?;
    let results: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", closed.display()))?;
    let score = |name: &str| {
        results["runs"].as_array().and_then(|runs| {
            runs.iter()
                .find(|r| r["predictor"] == name)
                .and_then(|r| r["aggregates"]["score_mean"].as_f64())
        })
    };
    let mut points = Vec::new();
    let mut regrets = Vec::new();
    for r in rows {
        let trained = r.predictor.starts_with("tap:") || r.predictor.starts_with("tip:");
        let Some(auc) = r.auc_roc.filter(|_| trained) else {
            continue;
        };
        let Some(s) = score(&r.predictor) else {
            anyhow::bail!(
                "{}: no closed-loop run of {}",
                closed.display(),
                r.predictor
            );
        };
        regrets.push((r.mean_regret, s));
        points.push(ScatterPoint {
            label: r.predictor.clone(),
            open: auc,
            closed: s,
        });
    }
    let (open, score_of): (Vec<f64>, Vec<f64>) = points.iter().map(|p| (p.open, p.closed)).unzip();
    let (regret, score_r): (Vec<f64>, Vec<f64>) = regrets.into_iter().unzip();
    let show = |r: Option<f64>| r.map_or("-".into(), |r| format!("{r:+.3}"));
    println!(
        "{} trained models: Spearman(open-loop AUC-ROC, closed-loop score) {}, Spearman(open-loop regret, closed-loop score) {}",
        points.len(),
        show(spearman(&open, &score_of)),
        show(spearman(&regret, &score_r))
    );
    let svg = scatter_svg(
        "Open-loop AUC-ROC over the proposals vs closed-loop score",
        "open-loop AUC-ROC",
        &points,
    );
    std::fs::write(figure, svg).map_err(|e| anyhow::anyhow!("{}: {e}", figure.display()))?;
    eprintln!("scatter written to {}", figure.display());
    Ok(())
}
