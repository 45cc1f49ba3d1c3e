//! The integration tests of the `sim` crate, in one binary (each test binary links candle and
//! rerun, so one binary links once): the command line end to end on the real WOMD fixtures
//! ([`cli`]), Rerun recordings read back ([`recording`]), closed-loop rollouts ([`rollout`]),
//! the paper's studies ([`studies`]) and the vector backbone through all of them
//! ([`backbone`]).

mod backbone;
mod cli;
mod common;
mod recording;
mod rollout;
mod studies;
