//! Seeds: every random choice of a run flows from its one `--seed`, mixed with the case id, so
//! results depend neither on the number of threads nor on the order of the input files.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use scenarios::seed::{id_hash, splitmix64};

/// What a derived seed is for: each use draws from its own stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Choosing the ego of a vehicle-vehicle pair.
    EgoChoice = 1,
    /// The reactor's random choices (the heuristic's coin).
    Reactor = 2,
    /// The training / validation split of a data set (seed 0: the same split for every run).
    Split = 3,
    /// The bootstrap resamples of a closed-loop run's aggregates (one stream per run: the
    /// "case" is the run itself).
    Bootstrap = 4,
    /// The order in which `--stratify` draws a class's cases from its pool.
    Stratify = 5,
    /// Which shard of a sharded run evaluates a case (run seed 0: a case's shard depends on its
    /// id alone).
    Shard = 6,
}

/// The seed of one use for one case of a run.
pub fn case_seed(run_seed: u64, case_id: &str, stream: Stream) -> u64 {
    splitmix64(splitmix64(run_seed ^ splitmix64(stream as u64)) ^ id_hash(case_id))
}

/// A generator for one use for one case of a run.
pub fn case_rng(run_seed: u64, case_id: &str, stream: Stream) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(case_seed(run_seed, case_id, stream))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_differ_by_run_case_and_stream() {
        let s = case_seed(1, "a", Stream::EgoChoice);
        assert_eq!(s, case_seed(1, "a", Stream::EgoChoice));
        assert_ne!(s, case_seed(2, "a", Stream::EgoChoice));
        assert_ne!(s, case_seed(1, "b", Stream::EgoChoice));
        assert_ne!(s, case_seed(1, "a", Stream::Reactor));
    }
}
