//! `sim scenarios stats`: distributions of a set's interactive pairs, as a table or JSON.

use std::path::PathBuf;

use scenarios::stats::{Distribution, SetStats, StatsBuilder};

use super::read::for_each_scenario;

/// Arguments of `sim scenarios stats`.
#[derive(Debug, clap::Args)]
pub struct StatsArgs {
    /// Files or folders of scenarios (each scenario's `objects_of_interest` pair is measured).
    #[arg(required = true)]
    paths: Vec<PathBuf>,
    /// Print the statistics as one JSON object.
    #[arg(long)]
    json: bool,
    /// Go on past corrupt records and unreadable files.
    #[arg(long)]
    skip_corrupt: bool,
}

fn row(name: &str, d: &Distribution) -> String {
    format!(
        "{name:<22}{:>9}{:>9.2}{:>9.2}{:>9.2}{:>9.2}{:>9.2}",
        d.count, d.mean, d.p10, d.p50, d.p90, d.max
    )
}

fn counts<K: serde::Serialize>(map: &std::collections::BTreeMap<K, usize>) -> String {
    let value = serde_json::to_value(map).unwrap_or_default();
    let parts: Vec<String> = value
        .as_object()
        .map(|o| o.iter().map(|(k, v)| format!("{k} {v}")).collect())
        .unwrap_or_default();
    parts.join(", ")
}

fn table(s: &SetStats) -> String {
    [
        format!("{} scenarios, {} interactive pairs", s.scenarios, s.pairs),
        format!(
            "{:<22}{:>9}{:>9}{:>9}{:>9}{:>9}{:>9}",
            "", "count", "mean", "p10", "p50", "p90", "max"
        ),
        row("speed (m/s)", &s.speed_mps),
        row("|accel| (m/s^2)", &s.abs_accel_mps2),
        row("closest approach (m)", &s.closest_approach_m),
        format!("relations: {}", counts(&s.relations)),
        format!("conflicts: {}", counts(&s.conflicts)),
        format!("pair types: {}", counts(&s.pair_types)),
    ]
    .join("\n")
}

/// Runs `sim scenarios stats`.
pub fn run(args: &StatsArgs) -> anyhow::Result<()> {
    let mut builder = StatsBuilder::default();
    let report = for_each_scenario(&args.paths, args.skip_corrupt, |located| {
        builder.add(&located.value);
        Ok(())
    })?;
    let stats = builder.finish();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&stats)?);
    } else {
        println!("{}", table(&stats));
    }
    eprintln!("{report}");
    Ok(())
}
