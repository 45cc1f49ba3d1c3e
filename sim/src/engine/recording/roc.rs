//! ROC curves in a recording: one-vs-rest per plan class (planning tasks) or the binary curve
//! (warning), from the same labels and scores as the run's AUC-ROC
//! ([`LabelledScores`]).

use planner::{RocPoint, ovr_roc_curves, roc_curve};
use rerun::{LineStrips2D, RecordingStream};
use scenarios::case::PlanKind;

use super::draw::{LOGGED_RGB, LogResult, PLAN_RGB, color, rgba, view_xy};
use crate::engine::results::{CaseRecord, LabelledScores, RunResults, Ties};

/// The ROC curves of each predictor of a run, one-vs-rest per plan class (planning tasks) or
/// the binary curve (warning), each labelled with its area; classes whose curve is undefined (a
/// class without cases) are left out. The ROC plane is drawn with TPR upwards. `path` names the
/// entity of a (model, class) curve; each model's chance diagonal is its class `chance`.
pub(super) fn log_roc_curves(
    stream: &RecordingStream,
    results: &RunResults,
    names: &[String],
    path: &dyn Fn(&str, &str) -> String,
) -> LogResult {
    for (run, name) in results.runs.iter().zip(names) {
        stream.log(
            path(name, "chance"),
            &LineStrips2D::new([[view_xy([0.0, 0.0]), view_xy([1.0, 1.0])]])
                .with_colors([color([120, 120, 120, 255])]),
        )?;
        for (class, curve, rgb) in roc_curves(&run.cases) {
            let auc = planner::area_under(&curve);
            let strip: Vec<[f32; 2]> = curve
                .iter()
                .map(|p| view_xy([p.fpr as f32, p.tpr as f32]))
                .collect();
            stream.log(
                path(name, class),
                &LineStrips2D::new([strip])
                    .with_colors([rgba(rgb, 255)])
                    .with_radii([0.005])
                    .with_labels([format!("{name} {class} AUC {auc:.3}")]),
            )?;
        }
    }
    Ok(())
}

/// Each class's ROC curve from a predictor's case records, by the labels and scores its
/// headline AUC-ROC uses ([`LabelledScores::of`] with every case, tied truths included).
fn roc_curves(records: &[CaseRecord]) -> Vec<(&'static str, Vec<RocPoint>, [u8; 3])> {
    match LabelledScores::of(records, Ties::Keep) {
        LabelledScores::Warning { labels, scores } => roc_curve(&labels, &scores)
            .map(|c| vec![("warning", c, LOGGED_RGB)])
            .unwrap_or_default(),
        LabelledScores::Plans { labels, scores } => ovr_roc_curves(&labels, &scores)
            .map(|curves| {
                PlanKind::ALL
                    .iter()
                    .zip(curves)
                    .map(|(k, c)| (k.name(), c, PLAN_RGB[*k as usize]))
                    .collect()
            })
            .unwrap_or_default(),
    }
}

#[cfg(test)]
mod tests {
    use planner::{Accuracy, area_under};

    use super::*;
    use crate::engine::results::{Metrics, PlanCaseRecord, WarningCaseRecord};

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
        let curves = roc_curves(&records);
        let ovr = planner::ovr_auc(&labels, &scores).unwrap();
        assert_eq!(curves.len(), 3);
        for ((class, curve, _), want) in curves.iter().zip(ovr) {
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
        let curves = roc_curves(&warning);
        assert_eq!(curves.len(), 1);
        assert_eq!(area_under(&curves[0].1), reported);
    }
}
