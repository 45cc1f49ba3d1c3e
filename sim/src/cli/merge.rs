//! `sim merge`: a sharded run's shard files into its `results.json`.

use std::path::PathBuf;

use anyhow::Context;
use sim::engine::RunOutcome;
use sim::engine::results::{CaseRecords, case_lines_path};

/// Arguments of `sim merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The shard files of one run (`sim run --shard I/N`), every shard once, in any order.
    #[arg(required = true, value_name = "SHARD")]
    shards: Vec<PathBuf>,
    /// Results file [default: results.json].
    #[arg(long, default_value = "results.json")]
    out: PathBuf,
}

/// Runs `sim merge`.
pub fn run(args: &MergeArgs) -> anyhow::Result<()> {
    let (merged, records) = sim::engine::merge(&args.shards)?;
    let mut outcome = RunOutcome::from(merged);
    println!("{}", outcome.table());
    outcome
        .write_json(&args.out, records)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    match records {
        CaseRecords::Inline => eprintln!(
            "{} shards merged into {}",
            args.shards.len(),
            args.out.display()
        ),
        CaseRecords::Jsonl => eprintln!(
            "{} shards merged into {} (case records in {})",
            args.shards.len(),
            args.out.display(),
            case_lines_path(&args.out).display()
        ),
    }
    Ok(())
}
