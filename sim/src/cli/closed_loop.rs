//! `sim run --closed-loop`: roll every case out with each predictor in the loop and write
//! `results.json` (per-rollout records and aggregates).

use std::path::Path;

use anyhow::Context;
use sim::engine::rollout::DEFAULT_REPLAN_S;
use sim::engine::{
    CaseSet, EvalSettings, Forecaster, PredictorSpec, RolloutSettings, run_closed_loop,
};

use super::run::train_brief;
use super::train::AgentArgs;

/// Runs the closed loop on `set` with the predictors `named` (without any: log, cv, and TAP
/// and TIP trained briefly, as the open loop does), replanning every `replan_s` seconds.
pub fn run(
    set: &CaseSet,
    settings: &EvalSettings,
    named: Option<&[PredictorSpec]>,
    replan_s: Option<f32>,
    out: &Path,
) -> anyhow::Result<()> {
    let rollout = RolloutSettings {
        task: settings.task,
        reactor: settings.reactor,
        seed: settings.seed,
        replan_s: replan_s.unwrap_or(DEFAULT_REPLAN_S),
    };
    rollout.check()?;
    let mut forecasters = Vec::new();
    for spec in named.unwrap_or(&PredictorSpec::BUILT_IN) {
        forecasters.push(
            Forecaster::from_spec(spec, &rollout).with_context(|| format!("predictor {spec}"))?,
        );
    }
    if named.is_none() {
        for model in train_brief(settings, &AgentArgs::pair(), out)? {
            forecasters.push(Forecaster::Model(Box::new(model)));
        }
    }
    let results = run_closed_loop(set, &rollout, &forecasters)?;
    println!("{}", results.table());
    results
        .write_json(out)
        .with_context(|| format!("cannot write {}", out.display()))?;
    eprintln!("results written to {}", out.display());
    Ok(())
}
