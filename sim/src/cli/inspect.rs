//! `sim scenarios inspect`: per scenario its id, tracks, validity, SDC, objects of interest,
//! tracks to predict and map counts, as text or JSON Lines.

use std::io::Write;

use scenarios::{Located, ScenarioSummary, summary::TrackRef};
use serde::Serialize;

use super::InspectArgs;
use super::read::for_each_scenario;

#[derive(Serialize)]
struct Line<'a> {
    file: String,
    record: u64,
    offset: u64,
    #[serde(flatten)]
    summary: &'a ScenarioSummary,
}

fn track(t: &TrackRef) -> String {
    format!("{} (id {}, {:?})", t.index, t.id, t.object_type).to_lowercase()
}

fn print_text(out: &mut impl Write, at: &Located<ScenarioSummary>) -> std::io::Result<()> {
    let s = &at.value;
    writeln!(
        out,
        "{} record {} (byte {})",
        at.path.display(),
        at.record,
        at.offset
    )?;
    writeln!(
        out,
        "  scenario {}: {} steps, current index {}",
        s.scenario_id, s.steps, s.current_time_index
    )?;
    let by_type: Vec<String> = s
        .tracks_by_type
        .iter()
        .map(|(t, n)| format!("{n} {t:?}").to_lowercase())
        .collect();
    writeln!(
        out,
        "  tracks: {} ({}); {} valid at step {}",
        s.tracks,
        by_type.join(", "),
        s.valid_at_current,
        s.current_time_index
    )?;
    writeln!(out, "  sdc: track {}", track(&s.sdc))?;
    let interest: Vec<String> = s.objects_of_interest.iter().map(track).collect();
    writeln!(
        out,
        "  objects of interest: {}",
        if interest.is_empty() {
            "none".into()
        } else {
            interest.join(", ")
        }
    )?;
    let predict: Vec<String> = s
        .tracks_to_predict
        .iter()
        .map(|p| format!("{} {:?}", track(&p.track), p.difficulty).to_lowercase())
        .collect();
    writeln!(
        out,
        "  tracks to predict: {}",
        if predict.is_empty() {
            "none".into()
        } else {
            predict.join(", ")
        }
    )?;
    let kinds: Vec<String> = s
        .map
        .iter()
        .map(|(k, c)| format!("{} {k} ({} points)", c.features, c.points))
        .collect();
    writeln!(
        out,
        "  map: {} features, {} points: {}",
        s.map_features,
        s.map_points,
        kinds.join(", ")
    )?;
    writeln!(out, "  traffic-signal lane states: {}", s.signal_states)
}

/// Runs `sim scenarios inspect`.
pub fn run(args: &InspectArgs) -> anyhow::Result<()> {
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let report = for_each_scenario(&args.paths, args.skip_corrupt, |located| {
        let at = Located {
            path: located.path,
            record: located.record,
            offset: located.offset,
            value: ScenarioSummary::of(&located.value),
        };
        if args.json {
            let line = Line {
                file: at.path.display().to_string(),
                record: at.record,
                offset: at.offset,
                summary: &at.value,
            };
            serde_json::to_writer(&mut out, &line)?;
            writeln!(out)?;
        } else {
            print_text(&mut out, &at)?;
        }
        Ok(())
    })?;
    out.flush()?;
    eprintln!("{report}");
    Ok(())
}
