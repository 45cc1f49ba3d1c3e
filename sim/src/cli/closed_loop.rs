//! `sim run --closed-loop`: roll every case out with each predictor in the loop and write
//! `results.json` (per-rollout records and aggregates).

use std::path::{Path, PathBuf};

use anyhow::Context;
use sim::engine::rollout::record::RecordedRollouts;
use sim::engine::rollout::{DEFAULT_REPLAN_S, rollout_case};
use sim::engine::{
    CaseSet, EvalSettings, Forecaster, PredictorSpec, Recorder, RolloutSettings, run_closed_loop,
};

/// A recording asked for with `--record`: the recorder, its file, and the indices of the cases
/// to record.
pub struct Recording {
    /// The open recording.
    pub recorder: Recorder,
    /// Its file.
    pub path: PathBuf,
    /// Indices of the cases to record, in set order.
    pub cases: Vec<usize>,
}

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
    recording: Option<Recording>,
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
        for model in train_brief(settings, &AgentArgs::pair(), out, None)? {
            forecasters.push(Forecaster::Model(Box::new(model)));
        }
    }
    let results = run_closed_loop(set, &rollout, &forecasters)?;
    println!("{}", results.table());
    if let Some(recording) = recording {
        record(set, &rollout, &forecasters, recording)?;
    }
    results
        .write_json(out)
        .with_context(|| format!("cannot write {}", out.display()))?;
    eprintln!("results written to {}", out.display());
    Ok(())
}

/// Rolls the recorded cases out again (a rollout is a pure function of the case, the settings
/// and the seed, so these are the rollouts of the results) and records them; parked egos,
/// which have no rollout, are left out.
fn record(
    set: &CaseSet,
    rollout: &RolloutSettings,
    forecasters: &[Forecaster],
    mut recording: Recording,
) -> anyhow::Result<()> {
    let utility = rollout
        .task
        .plan_utility()
        .context("closed loops need a planning task")?;
    let reactor = rollout.reactor.reactor();
    let mut cases = Vec::new();
    'cases: for &index in &recording.cases {
        let mut rollouts = Vec::new();
        for f in forecasters {
            match rollout_case(
                &set.cases[index],
                rollout,
                utility.as_ref(),
                reactor.as_ref(),
                f,
            )? {
                Some(r) => rollouts.push((f.name(), r)),
                None => continue 'cases,
            }
        }
        cases.push(RecordedRollouts { index, rollouts });
    }
    recording.recorder.record_rollouts(set, &cases)?;
    recording.recorder.finish()?;
    eprintln!(
        "recording of {} rollouts written to {}",
        cases.len(),
        recording.path.display()
    );
    Ok(())
}
