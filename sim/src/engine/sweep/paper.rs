//! The paper's numbers that a sweep's tables put beside ours (`paper/`, Tables I-V). Table I
//! and II use the paper's heuristic reactor, Table IV the IDM; Tables III and V (warning)
//! label the logged futures (no reactor), so each of our reactors is set beside them. The paper's warning "AUC-ROC" behaves like an average precision at
//! about 10% positives (0.165 for TAP), so ours are shown with both the ROC-AUC and the AP.

use planner::Task;
use reactors::ReactorKind;

use super::spec::{AucTask, ModelKind};

/// One row of a paper table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperRow {
    /// Which table, in words (`Table I`, ...).
    pub table: &'static str,
    /// minFDE, m, when the table gives it.
    pub min_fde_m: Option<f64>,
    /// AUC-ROC_P (planning) or the warning AUC.
    pub auc_p_or_w: Option<f64>,
    /// AUC-ROC_Pa (planning).
    pub auc_pa: Option<f64>,
}

impl PaperRow {
    /// The AUC of `task` in this row.
    pub fn auc(&self, task: AucTask) -> Option<f64> {
        match task {
            AucTask::P | AucTask::W => self.auc_p_or_w,
            AucTask::Pa => self.auc_pa,
        }
    }
}

const fn row(
    table: &'static str,
    min_fde_m: Option<f64>,
    auc_p_or_w: Option<f64>,
    auc_pa: Option<f64>,
) -> PaperRow {
    PaperRow {
        table,
        min_fde_m,
        auc_p_or_w,
        auc_pa,
    }
}

/// The paper's row for `model` at `alpha` (K = 6) in the study of `family` with `agents`
/// agents under `reactor`, when it reports one.
pub fn paper_row(
    family: Task,
    agents: usize,
    reactor: ReactorKind,
    model: ModelKind,
    alpha: f64,
) -> Option<PaperRow> {
    use ModelKind::{Tap, TipP, TipPa, TipW};
    let a = alpha as u32;
    if f64::from(a) != alpha {
        return None;
    }
    match (family, agents, reactor, model, a) {
        // Table I (heuristic, alpha 20) and Table II (TIP_P over alpha; alpha 0 is TAP).
        (Task::Planning, 2, ReactorKind::Heuristic, Tap, 0) => {
            Some(row("Tables I, II", Some(6.44), Some(0.594), Some(0.616)))
        }
        (Task::Planning, 2, ReactorKind::Heuristic, TipP, 1) => {
            Some(row("Table II", Some(6.47), Some(0.613), None))
        }
        (Task::Planning, 2, ReactorKind::Heuristic, TipP, 5) => {
            Some(row("Table II", Some(6.52), Some(0.623), None))
        }
        (Task::Planning, 2, ReactorKind::Heuristic, TipP, 20) => {
            Some(row("Tables I, II", Some(6.54), Some(0.667), Some(0.586)))
        }
        (Task::Planning, 2, ReactorKind::Heuristic, TipP, 100) => {
            Some(row("Table II", Some(8.67), Some(0.676), None))
        }
        (Task::Planning, 2, ReactorKind::Heuristic, TipPa, 20) => {
            Some(row("Table I", Some(6.51), Some(0.555), Some(0.697)))
        }
        // Table IV (IDM, BARK's; alpha 20 as in Table I).
        (Task::Planning, 2, ReactorKind::Idm, Tap, 0) => {
            Some(row("Table IV", None, Some(0.732), Some(0.680)))
        }
        (Task::Planning, 2, ReactorKind::Idm, TipP, 20) => {
            Some(row("Table IV", None, Some(0.802), Some(0.620)))
        }
        (Task::Planning, 2, ReactorKind::Idm, TipPa, 20) => {
            Some(row("Table IV", None, Some(0.623), Some(0.825)))
        }
        // Table III (warning, 2 agents) and Table V (4 agents), both reactors against them.
        (Task::Warning, 2, _, Tap, 0) => Some(row("Table III", Some(10.57), Some(0.165), None)),
        (Task::Warning, 2, _, TipW, 1) => Some(row("Table III", Some(10.68), Some(0.299), None)),
        (Task::Warning, 2, _, TipW, 5) => Some(row("Table III", Some(10.98), Some(0.449), None)),
        (Task::Warning, 2, _, TipW, 20) => Some(row("Table III", Some(11.43), Some(0.655), None)),
        (Task::Warning, 2, _, TipW, 100) => Some(row("Table III", Some(12.01), Some(0.776), None)),
        (Task::Warning, 4, _, Tap, 0) => Some(row("Table V", Some(10.03), Some(0.226), None)),
        (Task::Warning, 4, _, TipW, 1) => Some(row("Table V", Some(10.18), Some(0.232), None)),
        (Task::Warning, 4, _, TipW, 5) => Some(row("Table V", Some(10.46), Some(0.251), None)),
        (Task::Warning, 4, _, TipW, 20) => Some(row("Table V", Some(10.57), Some(0.314), None)),
        (Task::Warning, 4, _, TipW, 100) => Some(row("Table V", Some(11.52), Some(0.477), None)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_rows_are_where_its_tables_put_them() {
        // Table IV: TIP_P 0.802 on AUC-ROC_P under IDM; Table I: TIP_Pa 0.697 on AUC-ROC_Pa.
        let idm = paper_row(Task::Planning, 2, ReactorKind::Idm, ModelKind::TipP, 20.0).unwrap();
        assert_eq!(idm.auc(AucTask::P), Some(0.802));
        let h = paper_row(
            Task::Planning,
            2,
            ReactorKind::Heuristic,
            ModelKind::TipPa,
            20.0,
        )
        .unwrap();
        assert_eq!(h.auc(AucTask::Pa), Some(0.697));
        // Table V at alpha 100; no row for IDM at alpha 5 (Table IV has alpha 20 only).
        let w = paper_row(Task::Warning, 4, ReactorKind::Idm, ModelKind::TipW, 100.0).unwrap();
        assert_eq!((w.table, w.auc(AucTask::W)), ("Table V", Some(0.477)));
        assert!(paper_row(Task::Planning, 2, ReactorKind::Idm, ModelKind::TipP, 5.0).is_none());
        assert!(paper_row(Task::Planning, 2, ReactorKind::Idm, ModelKind::Cv, 0.0).is_none());
    }
}
