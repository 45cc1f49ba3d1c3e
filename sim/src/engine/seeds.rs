//! Seeds: every random choice of a run flows from its one `--seed`, mixed with the case id, so
//! results depend neither on the number of threads nor on the order of the input files.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a derived seed is for: each use draws from its own stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Choosing the ego of a vehicle-vehicle pair.
    EgoChoice = 1,
    /// The reactor's random choices (the heuristic's coin).
    Reactor = 2,
    /// The training / validation split of a data set (seed 0: the same split for every run).
    Split = 3,
}

/// SplitMix64's finaliser: a bijective mix of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// FNV-1a of the id: a stable hash (std's hasher may change between releases).
fn id_hash(id: &str) -> u64 {
    id.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The seed of one use for one case of a run.
pub fn case_seed(run_seed: u64, case_id: &str, stream: Stream) -> u64 {
    mix(mix(run_seed ^ mix(stream as u64)) ^ id_hash(case_id))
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
