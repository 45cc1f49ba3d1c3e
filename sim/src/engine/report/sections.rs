//! The sections of a report, one per input: a run's settings, class shares, the table of every
//! predictor (whatever `metrics` or `aggregates` hold), ROC curves and regret histograms (open
//! loop), and a sweep's tables and figures.

use std::fmt::Write;

use planner::{DecisionMetrics, area_under, regret_m};
use scenarios::case::PlanKind;
use serde_json::Value;

use super::html::{Cell, cells, definitions, markdown, table};
use super::input::{Input, runs};
use crate::engine::plot::{
    Bin, HistogramPanel, XyPanel, XySeries, escape, histogram_svg, xy_chart_svg,
};
use crate::engine::results::{CASE_RECORDS_KEY, CaseRecord, LabelledScores, Ties};

/// Panels per figure row: wider figures are split.
const PANELS_PER_FIGURE: usize = 3;
/// More metric columns than this: the table has one row per metric instead of per predictor.
const WIDE_TABLE: usize = 8;
/// Bins of the regret histograms.
const REGRET_BINS: usize = 20;

/// The section of one input.
pub(super) fn section(input: &Input) -> String {
    let title = input.path().display().to_string();
    match input {
        Input::OpenLoop { json, records, .. } => {
            let mut html = format!("<h2>{} (open loop)</h2>\n", escape(&title));
            html.push_str(&settings(json));
            html.push_str(&class_shares(json));
            html.push_str(&predictor_table(json, "metrics"));
            html.push_str(&roc_figure(json, records));
            html.push_str(&regret_figure(json, records));
            html
        }
        Input::ClosedLoop { json, .. } => {
            let mut html = format!("<h2>{} (closed loop)</h2>\n", escape(&title));
            html.push_str(&settings(json));
            html.push_str(&predictor_table(json, "aggregates"));
            html
        }
        Input::Sweep {
            tables_md, figures, ..
        } => {
            let mut html = format!("<h2>{} (sweep)</h2>\n", escape(&title));
            html.push_str(&markdown(tables_md));
            for (name, svg) in figures {
                let svg = svg.trim_start_matches(|c| c != '<');
                let svg = match svg.strip_prefix("<?xml") {
                    Some(rest) => rest.split_once("?>").map_or(rest, |(_, s)| s),
                    None => svg,
                };
                let _ = write!(
                    html,
                    "<h3>{}</h3>\n<figure>{}</figure>\n",
                    escape(name),
                    svg.trim()
                );
            }
            html
        }
    }
}

/// The keys of a results file that are not settings.
const NOT_SETTINGS: [&str; 3] = ["runs", "class_counts", CASE_RECORDS_KEY];

/// The run's settings: every top-level field but the runs and the class counts.
fn settings(json: &Value) -> String {
    let mut items = Vec::new();
    if let Some(map) = json.as_object() {
        for (key, value) in map
            .iter()
            .filter(|(k, _)| !NOT_SETTINGS.contains(&k.as_str()))
        {
            match value {
                Value::Object(o) if o.is_empty() => {
                    items.push((key.clone(), Cell::Text("none".into())))
                }
                _ => cells(key, key, value, &mut items),
            }
        }
    }
    format!("<h3>Settings</h3>\n{}", definitions(&items))
}

/// The ground-truth classes' counts and shares (planning tasks: optimal plans; warning: labels).
fn class_shares(json: &Value) -> String {
    let Some(counts) = json.get("class_counts").and_then(Value::as_array) else {
        return String::new();
    };
    let warning = json.get("task").and_then(Value::as_str) == Some("warning");
    let names: Vec<String> = if warning {
        vec!["no near collision".into(), "near collision".into()]
    } else {
        PlanKind::ALL.iter().map(|k| k.name().to_string()).collect()
    };
    let total: f64 = counts.iter().filter_map(Value::as_f64).sum();
    let rows: Vec<Vec<Cell>> = counts
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let n = c.as_f64().unwrap_or(f64::NAN);
            vec![
                Cell::Text(
                    names
                        .get(i)
                        .cloned()
                        .unwrap_or_else(|| format!("class {i}")),
                ),
                Cell::Number {
                    path: format!("class_counts/{i}"),
                    value: n,
                },
                Cell::Text(format!("{:.1}%", 100.0 * n / total.max(1.0))),
            ]
        })
        .collect();
    let header = ["class", "cases", "share"].map(String::from);
    format!("<h3>Class shares</h3>\n{}", table(&header, &rows))
}

/// One row per predictor, one column per member of each run's `key` object (`metrics` or
/// `aggregates`), in the order they first appear; with more than [`WIDE_TABLE`] members, one
/// row per member and one column per predictor.
fn predictor_table(json: &Value, key: &str) -> String {
    let mut columns: Vec<String> = Vec::new();
    let mut per_run: Vec<(String, Vec<(String, Cell)>)> = Vec::new();
    for (i, run) in runs(json).iter().enumerate() {
        let name = run
            .get("predictor")
            .and_then(Value::as_str)
            .unwrap_or("?")
            .to_string();
        let mut row = Vec::new();
        if let Some(Value::Object(map)) = run.get(key) {
            for (k, v) in map {
                cells(k, &format!("runs/{i}/{key}/{k}"), v, &mut row);
            }
        }
        for (column, _) in &row {
            if !columns.contains(column) {
                columns.push(column.clone());
            }
        }
        per_run.push((name, row));
    }
    let cell = |row: &[(String, Cell)], column: &str| {
        row.iter()
            .find(|(k, _)| k == column)
            .map_or(Cell::Text(String::new()), |(_, cell)| cell.clone())
    };
    let (header, rows): (Vec<String>, Vec<Vec<Cell>>) = if columns.len() <= WIDE_TABLE {
        // One row per predictor.
        let header = std::iter::once("predictor".to_string())
            .chain(columns.iter().cloned())
            .collect();
        let rows = per_run
            .iter()
            .map(|(name, row)| {
                std::iter::once(Cell::Text(name.clone()))
                    .chain(columns.iter().map(|c| cell(row, c)))
                    .collect()
            })
            .collect();
        (header, rows)
    } else {
        // Many metrics: one row per metric, one column per predictor.
        let header = std::iter::once(key.to_string())
            .chain(per_run.iter().map(|(name, _)| name.clone()))
            .collect();
        let rows = columns
            .iter()
            .map(|c| {
                std::iter::once(Cell::Text(c.clone()))
                    .chain(per_run.iter().map(|(_, row)| cell(row, c)))
                    .collect()
            })
            .collect();
        (header, rows)
    };
    format!("<h3>Predictors ({key})</h3>\n{}", table(&header, &rows))
}

fn predictor_names(json: &Value) -> Vec<String> {
    runs(json)
        .iter()
        .map(|r| {
            r.get("predictor")
                .and_then(Value::as_str)
                .unwrap_or("?")
                .to_string()
        })
        .collect()
}

/// The ROC curves: one panel per class (one-vs-rest; warning: the binary curve), one line per
/// predictor with the area under it, from the labels and scores its AUC-ROC uses.
fn roc_figure(json: &Value, records: &[Vec<CaseRecord>]) -> String {
    let mut panels: Vec<(&str, XyPanel)> = Vec::new();
    for (name, run) in predictor_names(json).iter().zip(records) {
        for (class, curve) in LabelledScores::of(run, Ties::Keep).roc_curves() {
            let series = XySeries {
                label: format!("{name} {:.3}", area_under(&curve)),
                points: curve.iter().map(|p| (p.fpr, p.tpr)).collect(),
                dashed: false,
            };
            match panels.iter_mut().find(|(c, _)| *c == class) {
                Some((_, panel)) => panel.series.push(series),
                None => panels.push((
                    class,
                    XyPanel {
                        title: if class == "warning" {
                            "warning (area under the curve)".into()
                        } else {
                            format!("{class} vs rest (area under the curve)")
                        },
                        x_label: "false positive rate".into(),
                        y_label: "true positive rate".into(),
                        x_range: (0.0, 1.0),
                        y_range: (0.0, 1.0),
                        diagonal: true,
                        series: vec![series],
                    },
                )),
            }
        }
    }
    let panels: Vec<XyPanel> = panels.into_iter().map(|(_, p)| p).collect();
    if panels.is_empty() {
        return "<h3>ROC curves</h3>\n<p class=\"note\">Undefined: a class has no case.</p>\n"
            .into();
    }
    let mut html = String::from(
        "<h3>ROC curves</h3>\n<p class=\"note\">One-vs-rest per ground-truth class, cases whose \
         true utilities tie at the top left out (as the AUC-ROC leaves them out).</p>\n",
    );
    for chunk in panels.chunks(PANELS_PER_FIGURE) {
        let _ = writeln!(
            html,
            "<figure>{}</figure>",
            xy_chart_svg("ROC curves", chunk)
        );
    }
    html
}

/// The regret histograms of a planning run: per predictor, the share of cases per bin of the
/// true utility its decision lost (`planner::regret_m`), over the cases where it lost any; the
/// bins are shared, so the panels compare.
fn regret_figure(json: &Value, records: &[Vec<CaseRecord>]) -> String {
    let regrets: Vec<Vec<f64>> = records
        .iter()
        .map(|run| {
            run.iter()
                .filter_map(|r| match r {
                    CaseRecord::Plan(p) => {
                        Some(regret_m(&p.true_utilities, &p.predicted_utilities))
                    }
                    CaseRecord::Warning(_) => None,
                })
                .collect()
        })
        .collect();
    if regrets.iter().all(Vec::is_empty) {
        return String::new();
    }
    let max = regrets
        .iter()
        .flatten()
        .copied()
        .fold(0.0, f64::max)
        .max(1e-9);
    let width = max / REGRET_BINS as f64;
    let mut panels = Vec::new();
    for (i, ((name, run), regret)) in predictor_names(json)
        .iter()
        .zip(records)
        .zip(&regrets)
        .enumerate()
    {
        let Some(m) = DecisionMetrics::of(run.iter().filter_map(|r| match r {
            CaseRecord::Plan(p) => Some((&p.true_utilities, &p.predicted_utilities)),
            CaseRecord::Warning(_) => None,
        })) else {
            continue;
        };
        let n = regret.len() as f64;
        let bins = (0..REGRET_BINS)
            .map(|b| {
                let (lo, hi) = (b as f64 * width, (b + 1) as f64 * width);
                let count = regret
                    .iter()
                    .filter(|&&r| {
                        r > 0.0 && (r > lo || b == 0) && (r <= hi || b + 1 == REGRET_BINS)
                    })
                    .count();
                Bin {
                    lo,
                    hi,
                    value: count as f64 / n,
                }
            })
            .collect();
        panels.push(HistogramPanel {
            title: format!(
                "{name}: {:.1}% wrong, mean {:.2} m",
                100.0 * m.wrong_decision_share,
                m.regret_mean_m
            ),
            x_label: "regret (m of true utility lost)".into(),
            y_label: "share of all cases".into(),
            bins,
            colour: i,
        });
    }
    let mut html = String::from(
        "<h3>Regret</h3>\n<p class=\"note\">The true utility lost by each decision (the plan \
         with the highest predicted utility) against the best plan's; bars count the cases that \
         lost any, as a share of all cases.</p>\n",
    );
    for chunk in panels.chunks(PANELS_PER_FIGURE) {
        let _ = writeln!(html, "<figure>{}</figure>", histogram_svg("Regret", chunk));
    }
    html
}
