//! What the commands show of long work on stderr: progress bars (drawn only on a terminal) and
//! a line per training epoch.

use indicatif::{ProgressBar, ProgressStyle};
use predictor::EpochMetrics;
use sim::engine::TrainProgress;

/// A progress bar on stderr, drawn only when stderr is a terminal.
pub fn progress(len: u64, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    let template = format!("{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} {{msg}}");
    bar.set_style(
        ProgressStyle::with_template(&template).unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// One line per epoch: the training loss terms and the validation metrics (an AUC-ROC that is
/// not defined, as for the pdm planner's proposals, shows as `-`).
pub fn epoch_line(m: &EpochMetrics) -> String {
    let nan = f64::NAN;
    let (loss, min_ade_m, min_fde_m, auc_roc) = m.validation.map_or((nan, nan, nan, nan), |v| {
        (v.loss, v.min_ade_m, v.min_fde_m, v.auc_roc)
    });
    let auc_roc = if auc_roc.is_nan() {
        "-".to_string()
    } else {
        format!("{auc_roc:.4}")
    };
    format!(
        "epoch {:>3}: train loss {:.3} (acc {:.3}, task {:.4}); validation loss {loss:.3}, minADE {min_ade_m:.3} m, minFDE {min_fde_m:.3} m, AUC-ROC {auc_roc}",
        m.epoch, m.train.total, m.train.acc, m.train.task,
    )
}

/// A training's progress on stderr: its notes, an epochs bar and one line per epoch.
#[derive(Default)]
pub struct EpochBar {
    bar: Option<ProgressBar>,
}

impl TrainProgress for EpochBar {
    fn note(&mut self, message: &str) {
        eprintln!("{message}");
    }

    fn start(&mut self, _label: &str, epochs: usize) {
        self.bar = Some(progress(epochs as u64, "epochs"));
    }

    fn epoch(&mut self, label: &str, m: &EpochMetrics) {
        let line = format!("{label} {}", epoch_line(m));
        match &self.bar {
            Some(bar) => {
                bar.suspend(|| eprintln!("{line}"));
                bar.set_position(m.epoch as u64);
            }
            None => eprintln!("{line}"),
        }
    }

    fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}
