//! Runs training steps on toy crossings for profilers (`valgrind --tool=callgrind`,
//! `perf stat -e task-clock`), which need a fixed amount of work rather than criterion's
//! adaptive loop: `train_steps [STEPS] [BATCH] [SHARD] [THREADS] [BACKBONE]` (defaults 200,
//! 32, 16, 1, paper; `vector` for the vector backbone on cases of the procedural generator with
//! their maps, as the criterion bench) runs 5 warm-up steps, then STEPS timed ones, and prints
//! the wall time per step.

use std::error::Error;

use planner::PlanningUtility;
use predictor::{Backbone, TrainConfig, Trainer, VectorConfig, toy};

fn arg(index: usize, default: usize) -> Result<usize, Box<dyn Error>> {
    match std::env::args().nth(index) {
        Some(s) => Ok(s
            .parse()
            .map_err(|e| format!("argument {index} ({s:?}): {e}"))?),
        None => Ok(default),
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let (steps, batch) = (arg(1, 200)?, arg(2, 32)?);
    let backbone: Backbone = match std::env::args().nth(5) {
        Some(s) => s.parse()?,
        None => Backbone::Paper,
    };
    let config = TrainConfig {
        batch,
        shard: arg(3, 16)?,
        threads: arg(4, 1)?,
        backbone,
        ..TrainConfig::default()
    };
    // One epoch of `batch` examples is one step.
    let utility = PlanningUtility::default();
    let examples = match backbone {
        Backbone::Paper => toy::plan_examples(batch, 1, &utility)?,
        Backbone::Vector => {
            toy::vector_plan_examples(batch, 1, &utility, &VectorConfig::default())?
        }
    };
    let mut trainer = Trainer::for_examples(config, &examples)?;
    for _ in 0..5 {
        trainer.train_epoch(&examples)?;
    }
    let start = std::time::Instant::now();
    for _ in 0..steps {
        trainer.train_epoch(&examples)?;
    }
    let per_step = start.elapsed().as_secs_f64() / steps.max(1) as f64;
    println!(
        "{backbone}: {steps} steps at batch {batch}: {:.3} ms per step, {:.0} examples/s",
        per_step * 1e3,
        batch as f64 / per_step
    );
    Ok(())
}
