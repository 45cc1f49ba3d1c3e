//! A sweep's SVG figures: per reactor, minFDE, wFDE and the task AUC-ROC against the swept
//! value (mean ± sd over seeds), TAP dashed; the baselines are in the tables, not drawn.

use super::report::{Slot, SweepResults, SweepRow, mean_sd};
use super::spec::{AucTask, Axis, ModelKind};
use crate::engine::plot::{Panel, Series, line_chart_svg};

impl SweepResults {
    /// One SVG figure per reactor (minFDE, wFDE and task AUC against the swept value), named
    /// `{axis}-{reactor}.svg`. TAP is dashed; in an alpha sweep it is the alpha = 0 point of
    /// every TIP line.
    pub fn figures(&self) -> Vec<(String, String)> {
        let groups = self.groups();
        let ticks: Vec<String> = self.values.iter().map(|&v| self.axis.label(v)).collect();
        let x_label = self.axis.title();
        self.reactors()
            .into_iter()
            .map(|reactor| {
                let series = |model: ModelKind, get: &dyn Fn(&SweepRow) -> f64, label: String| {
                    let mut points: Vec<(usize, f64, f64)> = groups
                        .iter()
                        .filter(|((r, m, _), _)| {
                            *r == reactor
                                && (*m == model
                                    || (self.axis == Axis::Alpha && *m == ModelKind::Tap))
                        })
                        .filter_map(|((_, _, slot), rows)| match slot {
                            Slot::Value(i) => {
                                let (m, s) =
                                    mean_sd(&rows.iter().map(|r| get(r)).collect::<Vec<_>>());
                                Some((*i, m, s))
                            }
                            Slot::Baseline => None,
                        })
                        .collect();
                    points.sort_by_key(|p| p.0);
                    Series {
                        label,
                        points,
                        dashed: model == ModelKind::Tap,
                    }
                };
                let models: Vec<ModelKind> = if self.axis == Axis::K {
                    std::iter::once(ModelKind::Tap)
                        .chain(ModelKind::tips(self.family).iter().copied())
                        .collect()
                } else {
                    ModelKind::tips(self.family).to_vec()
                };
                let accuracy = |title: &str, get: fn(&SweepRow) -> f64| Panel {
                    title: title.into(),
                    y_label: format!("{title} (m)"),
                    series: models
                        .iter()
                        .map(|&m| series(m, &get, m.name().into()))
                        .collect(),
                };
                let mut auc = Panel {
                    title: "task AUC-ROC".into(),
                    y_label: "AUC-ROC".into(),
                    series: Vec::new(),
                };
                for &m in &models {
                    for &task in AucTask::of_family(self.family) {
                        // Each TIP on its own task's AUC (the paper's highlighted cells); TAP
                        // on all of them.
                        let own = match m {
                            ModelKind::TipP => task == AucTask::P,
                            ModelKind::TipPa => task == AucTask::Pa,
                            _ => true,
                        };
                        if own {
                            let get = move |r: &SweepRow| r.auc_of(task);
                            let label = format!("{} AUC_{}", m.name(), task.name());
                            auc.series.push(series(m, &get, label));
                        }
                    }
                }
                let panels = [
                    accuracy("minFDE", |r| r.min_fde_m),
                    accuracy("wFDE", |r| r.w_fde_m),
                    auc,
                ];
                let title = format!(
                    "{} sweep, {} family, reactor {reactor} (mean ± sd over seeds)",
                    self.axis, self.family
                );
                (
                    format!("{}-{reactor}.svg", self.axis),
                    line_chart_svg(&title, x_label, &ticks, &panels),
                )
            })
            .collect()
    }
}
