//! The integration tests of the `sim` crate, in one binary (each test binary links candle and
//! rerun, so one binary links once): the command line end to end on the real WOMD fixtures
//! ([`cli`]), the decision metrics recomputed by scikit-learn ([`metrics`]), Rerun recordings
//! read back ([`recording`]), the HTML report in headless Chromium ([`report`]), closed-loop
//! rollouts ([`rollout`]), sharded runs and their merge ([`shard`]) and the Ray driver that runs them ([`ray`]), the paper's studies ([`studies`]) and the vector backbone through all
//! of them ([`backbone`]).

mod backbone;
mod cli;
mod common;
mod metrics;
mod pdm_training;
mod ray;
mod recording;
mod report;
mod rollout;
mod shard;
mod studies;
