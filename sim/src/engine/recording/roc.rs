//! ROC curves in a recording: one plane per class (one-vs-rest per plan class for planning
//! tasks, the binary curve for warning) with every model's curve in its colour and a legend of
//! their areas, from the same labels and scores as the run's AUC-ROC ([`LabelledScores`]).

use rerun::{LineStrips2D, Points2D, RecordingStream};

use super::blueprint::{Node, ViewBounds};
use super::draw::{LABEL_ORDER, LogResult, PATH_ORDER, color, label_rgb, model_rgb, rgba, view_xy};
use crate::engine::results::{LabelledScores, RunResults, Ties};

/// When curves are logged: as static data (a run's), or at the stream's current time (a
/// training's, on `epoch`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum When {
    /// Once, for good.
    Static,
    /// At the current time of the stream.
    Now,
}

/// One model in a legend: its name, the area under its curve and its colour.
type LegendEntry = (String, f64, [u8; 3]);

/// The view bounds of an ROC plane: the unit square (TPR upwards) and the legend to its right.
const ROC_BOUNDS: ViewBounds = ViewBounds {
    x_m: [-0.04, 1.56],
    y_m: [-1.12, 0.1],
};

/// The ROC curves of each predictor of a run under `{prefix}/{class}/{model}`, one-vs-rest per
/// plan class (planning tasks) or the binary curve (warning), coloured by model; classes whose
/// curve is undefined (a class without cases) are left out. Each class's plane has its frame,
/// its chance diagonal and a legend (`{prefix}/{class}/legend`: each model's colour, name and
/// area under its curve). Returns the classes drawn.
pub(super) fn log_roc_curves(
    stream: &RecordingStream,
    results: &RunResults,
    names: &[String],
    prefix: &str,
    when: When,
) -> Result<Vec<&'static str>, rerun::RecordingStreamError> {
    let log = |entity: String, strips: &dyn rerun::AsComponents| match when {
        When::Static => stream.log_static(entity, strips),
        When::Now => stream.log(entity, strips),
    };
    let mut classes: Vec<(&'static str, Vec<LegendEntry>)> = Vec::new();
    for (i, (run, name)) in results.runs.iter().zip(names).enumerate() {
        for (class, curve) in LabelledScores::of(&run.cases, Ties::Keep).roc_curves() {
            let auc = planner::area_under(&curve);
            let strip: Vec<[f32; 2]> = curve
                .iter()
                .map(|p| view_xy([p.fpr as f32, p.tpr as f32]))
                .collect();
            let rgb = model_rgb(i);
            log(
                format!("{prefix}/{class}/{name}"),
                &LineStrips2D::new([strip])
                    .with_colors([rgba(rgb, 255)])
                    .with_radii([0.006])
                    .with_draw_order(PATH_ORDER),
            )?;
            match classes.iter_mut().find(|(c, _)| *c == class) {
                Some((_, models)) => models.push((name.clone(), auc, rgb)),
                None => classes.push((class, vec![(name.clone(), auc, rgb)])),
            }
        }
    }
    for (class, models) in &classes {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]].map(view_xy);
        log(
            format!("{prefix}/{class}/frame"),
            &LineStrips2D::new([
                square.to_vec(),
                vec![view_xy([0.0, 0.0]), view_xy([1.0, 1.0])],
            ])
            .with_colors([color([120, 120, 120, 255])])
            .with_radii([0.003]),
        )?;
        log_legend(&log, &format!("{prefix}/{class}/legend"), models)?;
    }
    Ok(classes.into_iter().map(|(c, _)| c).collect())
}

/// The legend of one ROC plane, right of the unit square: one dot per model in its colour,
/// labelled with its name and area; and the axes' names.
fn log_legend(
    log: &dyn Fn(String, &dyn rerun::AsComponents) -> LogResult,
    entity: &str,
    models: &[LegendEntry],
) -> LogResult {
    // Rerun centres a point's label under it: the legend is a column of dots at x = 1.28, each
    // with its text under it.
    let mut points = vec![
        (view_xy([0.5, -0.03]), [200, 200, 200], "FPR".to_string()),
        (view_xy([0.04, 1.06]), [200, 200, 200], "TPR".to_string()),
    ];
    for (k, (name, auc, rgb)) in models.iter().enumerate() {
        let y = 0.9 - 0.1 * k as f32;
        points.push((view_xy([1.28, y]), *rgb, format!("{name} {auc:.3}")));
    }
    log(
        entity.to_string(),
        &Points2D::new(points.iter().map(|p| p.0))
            .with_colors(points.iter().map(|p| label_rgb(p.1)))
            .with_radii(
                points
                    .iter()
                    .enumerate()
                    .map(|(i, _)| if i < 2 { 0.0 } else { 0.018 }),
            )
            .with_labels(points.iter().map(|p| p.2.clone()))
            .with_show_labels(true)
            .with_draw_order(LABEL_ORDER),
    )
}

/// The blueprint's views of the ROC planes of `classes` under `prefix`, titled `title CLASS`.
pub(super) fn roc_views(prefix: &str, title: &str, classes: &[&str]) -> Vec<Node> {
    classes
        .iter()
        .map(|class| {
            let what = if *class == "warning" {
                "warning".to_string()
            } else {
                format!("{class} vs rest")
            };
            Node::bounded(
                format!("{title} {what} (AUC)"),
                format!("/{prefix}/{class}"),
                vec!["+ $origin/**".into()],
                Some(ROC_BOUNDS),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use planner::{Accuracy, area_under};

    use super::*;
    use crate::engine::results::{CaseRecord, Metrics, PlanCaseRecord, WarningCaseRecord};

    const ZERO: Accuracy = Accuracy {
        min_ade_m: 0.0,
        min_fde_m: 0.0,
        w_ade_m: 0.0,
        w_fde_m: 0.0,
    };

    /// A planning case whose optimal plan is `label` (true utilities tied at the top when
    /// `tied`), scored `scores`.
    fn plan(label: usize, tied: bool, scores: [f64; 3]) -> CaseRecord {
        let mut true_utilities = [0.0; 3];
        true_utilities[label] = 1.0;
        if tied {
            true_utilities[(label + 1) % 3] = 1.0;
        }
        CaseRecord::Plan(PlanCaseRecord {
            case_id: format!("{label}{tied}"),
            optimal_plan: label,
            true_utilities,
            predicted_utilities: scores,
            scores,
            tied,
            plan_progress_m: [8.0, 10.0, 12.0],
            contested: label != 2,
            accuracy: Some(ZERO),
        })
    }

    #[test]
    fn the_drawn_curves_and_the_reported_auc_score_the_same_cases() {
        // Two untied cases per class, each scored highest on its own class: without ties the
        // one-vs-one AUC is perfect. A tied case labelled 0 (by the lowest index) but scored
        // highest on class 2 stays in the headline AUC and in the drawn curves, and lowers both.
        let records = vec![
            plan(0, false, [0.8, 0.1, 0.1]),
            plan(0, false, [0.7, 0.2, 0.1]),
            plan(1, false, [0.1, 0.8, 0.1]),
            plan(1, false, [0.2, 0.7, 0.1]),
            plan(2, false, [0.1, 0.1, 0.8]),
            plan(2, false, [0.1, 0.2, 0.7]),
            plan(0, true, [0.05, 0.05, 0.9]),
        ];
        let metrics = Metrics::of(&records);
        let plans = metrics.plans().unwrap();
        assert_eq!(plans.auc_roc_untied, Some(1.0));
        assert_eq!(plans.tied_cases, 1);
        let reported = metrics.auc_roc.unwrap();
        let all = |r: &CaseRecord| match r {
            CaseRecord::Plan(p) => (p.optimal_plan, p.scores),
            CaseRecord::Warning(_) => unreachable!(),
        };
        let (labels, scores): (Vec<usize>, Vec<[f64; 3]>) = records.iter().map(all).unzip();
        assert_eq!(reported, planner::ovo_macro_auc(&labels, &scores).unwrap());
        assert!(reported < 1.0);
        // The curves are those of the same seven cases: each area is that class's
        // one-vs-rest AUC over them, and class 0's is below 1 because of the tied case.
        let curves = LabelledScores::of(&records, Ties::Keep).roc_curves();
        let ovr = planner::ovr_auc(&labels, &scores).unwrap();
        assert_eq!(curves.len(), 3);
        for ((class, curve), want) in curves.iter().zip(ovr) {
            assert_eq!(area_under(curve), want, "{class}");
        }
        assert!(area_under(&curves[0].1) < 1.0);

        // Warning: the binary curve's area is the reported AUC (3 of 4 pairs ordered: 0.75).
        let warning: Vec<CaseRecord> = [(1, 0.9), (1, 0.4), (0, 0.5), (0, 0.1)]
            .into_iter()
            .map(|(label, score)| {
                CaseRecord::Warning(WarningCaseRecord {
                    case_id: format!("{score}"),
                    label,
                    score,
                    accuracy: Some(ZERO),
                })
            })
            .collect();
        let reported = Metrics::of(&warning).auc_roc.unwrap();
        assert_eq!(reported, 0.75);
        let curves = LabelledScores::of(&warning, Ties::Keep).roc_curves();
        assert_eq!(curves.len(), 1);
        assert_eq!(area_under(&curves[0].1), reported);
    }
}
