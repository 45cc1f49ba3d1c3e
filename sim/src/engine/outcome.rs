//! What a run measured ([`RunOutcome`]): one-shot scores, closed-loop rollouts or one shard's
//! file, with its printed table and its results file. `sim run` and `sim merge` both end here.

use std::path::Path;

use super::results::{CaseRecords, RunResults};
use super::rollout::ClosedLoopResults;
use super::shard::{Merged, ShardFile};

/// What a run measured, and how many cases its recording holds.
#[derive(Debug)]
pub enum RunOutcome {
    /// One-shot scores.
    OpenLoop {
        /// The results.
        results: RunResults,
        /// Cases recorded (0 without a recording).
        recorded: usize,
    },
    /// One shard's scores or rollouts (`--shard`).
    Shard {
        /// What `sim merge` reads of it.
        file: Box<ShardFile>,
        /// The printed table of its own cases alone.
        own: String,
    },
    /// Closed-loop rollouts.
    ClosedLoop {
        /// The results.
        results: ClosedLoopResults,
        /// Cases whose rollouts were recorded (0 without a recording).
        recorded: usize,
    },
}

impl RunOutcome {
    /// The printed summary.
    pub fn table(&self) -> String {
        match self {
            RunOutcome::OpenLoop { results, .. } => results.table(),
            RunOutcome::Shard { file, own } => format!(
                "shard {} ({} cases of its {} inputs decoded, of the run's {}; the metrics of these alone: `sim merge` gives the run's)\n{}",
                file.header.shard, file.header.cases, file.header.decoded, file.header.inputs, own
            ),
            RunOutcome::ClosedLoop { results, .. } => results.table(),
        }
    }

    /// What the recording holds, in words: `N cases` or `N rollouts`.
    pub fn recorded(&self) -> String {
        match self {
            RunOutcome::OpenLoop { recorded, .. } => format!("{recorded} cases"),
            RunOutcome::Shard { .. } => "0 cases".into(),
            RunOutcome::ClosedLoop { recorded, .. } => format!("{recorded} rollouts"),
        }
    }

    /// Writes `results.json` atomically, its case records as `records` says (a shard: its
    /// shard file, which keeps them for the merge).
    pub fn write_json(&mut self, path: &Path, records: CaseRecords) -> std::io::Result<()> {
        match self {
            RunOutcome::OpenLoop { results, .. } => results.write_json(path, records),
            RunOutcome::Shard { file, .. } => file.write(path),
            RunOutcome::ClosedLoop { results, .. } => results.write_json(path, records),
        }
    }
}

impl From<Merged> for RunOutcome {
    fn from(merged: Merged) -> Self {
        match merged {
            Merged::OpenLoop(results) => RunOutcome::OpenLoop {
                results,
                recorded: 0,
            },
            Merged::ClosedLoop(results) => RunOutcome::ClosedLoop {
                results,
                recorded: 0,
            },
        }
    }
}
