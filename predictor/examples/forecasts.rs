//! Runs planning forecasts (`LearnedPredictor::forecast_plans`, one case and its three plans)
//! for profilers, as `train_steps` does for training: `forecasts [CALLS] [BACKBONE] [PASS]`
//! (default 20,000, paper, host; PASS `graph` runs candle's graph instead) trains the model for one epoch on 64 toy crossings (the vector backbone: on
//! 64 cases of the procedural generator, forecasting one with its map, as the criterion bench),
//! makes 100 warm-up calls, then CALLS timed ones, and prints the wall time per call and per
//! (case, plan).

use std::error::Error;

use planner::{PlanningUtility, plan_candidates};
use predictor::{Backbone, Pass, TrainConfig, Trainer, VectorConfig, toy};

fn main() -> Result<(), Box<dyn Error>> {
    let calls: usize = match std::env::args().nth(1) {
        Some(s) => s.parse().map_err(|e| format!("CALLS ({s:?}): {e}"))?,
        None => 20_000,
    };
    let backbone: Backbone = match std::env::args().nth(2) {
        Some(s) => s.parse()?,
        None => Backbone::Paper,
    };
    let pass = match std::env::args().nth(3).as_deref() {
        None | Some("host") => Pass::Host,
        Some("graph") => Pass::Graph,
        Some(other) => return Err(format!("PASS {other:?}: expected host or graph").into()),
    };
    let utility = PlanningUtility::default();
    let examples = match backbone {
        Backbone::Paper => toy::plan_examples(64, 3, &utility)?,
        Backbone::Vector => {
            toy::synthetic_plan_examples(64, 2024, &utility, Some(&VectorConfig::default()))?
        }
    };
    let config = TrainConfig {
        backbone,
        ..TrainConfig::default()
    };
    let mut trainer = Trainer::for_examples(config, &examples)?;
    trainer.train_epoch(&examples)?;
    let predictor = trainer.predictor("tip")?;
    let case = match backbone {
        Backbone::Paper => toy::case(5),
        Backbone::Vector => toy::synthetic_case(2023).ok_or("no synthetic case")?,
    };
    let plans = plan_candidates(&case)?;
    for _ in 0..100 {
        predictor.forecast_plans_with(&case, &plans, pass)?;
    }
    let start = std::time::Instant::now();
    for _ in 0..calls {
        std::hint::black_box(predictor.forecast_plans_with(
            std::hint::black_box(&case),
            &plans,
            pass,
        )?);
    }
    let per_call = start.elapsed().as_secs_f64() / calls.max(1) as f64;
    println!(
        "{backbone} ({pass:?}): {calls} calls: {:.2} us per call, {:.2} us per (case, plan)",
        per_call * 1e6,
        per_call * 1e6 / 3.0
    );
    Ok(())
}
