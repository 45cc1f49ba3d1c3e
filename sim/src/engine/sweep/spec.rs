//! What a sweep trains: the swept axis (alpha or K), the models by the paper's names, the AUC
//! tasks they are scored on, the sweep's settings, and the jobs (one model each) they make.

use std::fmt;

use planner::Task;
use predictor::{Backbone, TrainConfig};
use reactors::ReactorKind;
use serde::Serialize;

use crate::engine::agents::Agents;
use crate::engine::predictors::PredictorSpec;
use crate::{Error, Result};

/// Which quantity a sweep varies, named `alpha` or `k` in file names, tables, figures and
/// `sweep.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// The task-loss weight alpha.
    Alpha,
    /// The number of samples K.
    K,
}

impl Axis {
    /// `alpha` or `k`.
    pub fn name(self) -> &'static str {
        match self {
            Axis::Alpha => "alpha",
            Axis::K => "k",
        }
    }

    /// A value as tables and ticks write it (K as a whole number).
    pub fn label(self, v: f64) -> String {
        match self {
            Axis::Alpha => format!("{v}"),
            Axis::K => format!("{}", v as usize),
        }
    }

    /// The figures' x-axis title.
    pub fn title(self) -> &'static str {
        match self {
            Axis::Alpha => "task-loss weight alpha",
            Axis::K => "number of samples K",
        }
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What a sweep varies, and over which values.
#[derive(Debug, Clone, PartialEq)]
pub enum SweepAxis {
    /// The task-loss weight alpha (K from the spec's training config).
    Alpha(Vec<f64>),
    /// The number of samples K (TIP's alpha from the spec's training config).
    K(Vec<usize>),
}

impl SweepAxis {
    /// The quantity varied.
    pub fn axis(&self) -> Axis {
        match self {
            SweepAxis::Alpha(_) => Axis::Alpha,
            SweepAxis::K(_) => Axis::K,
        }
    }

    /// `alpha` or `k`: the name in file names, tables and figures.
    pub fn name(&self) -> &'static str {
        self.axis().name()
    }

    /// The values, in the order given.
    pub fn values(&self) -> Vec<f64> {
        match self {
            SweepAxis::Alpha(v) => v.clone(),
            SweepAxis::K(v) => v.iter().map(|&k| k as f64).collect(),
        }
    }
}

/// The task whose optimal plan (or label) scores an AUC-ROC column, as the paper writes it:
/// `P` (u_P), `Pa` (u_Pa) or `W` (warning); serialized so in `sweep.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum AucTask {
    /// Selfish planning, u_P.
    P,
    /// Altruistic planning, u_Pa.
    Pa,
    /// Warning, u_W.
    W,
}

impl AucTask {
    /// `P`, `Pa` or `W`.
    pub fn name(self) -> &'static str {
        match self {
            AucTask::P => "P",
            AucTask::Pa => "Pa",
            AucTask::W => "W",
        }
    }

    /// The task whose truth scores it.
    pub fn task(self) -> Task {
        match self {
            AucTask::P => Task::Planning,
            AucTask::Pa => Task::Altruistic,
            AucTask::W => Task::Warning,
        }
    }

    /// The AUC columns of a family: u_P and u_Pa for planning, u_W for warning.
    pub fn of_family(family: Task) -> &'static [AucTask] {
        if family == Task::Warning {
            &[AucTask::W]
        } else {
            &[AucTask::P, AucTask::Pa]
        }
    }
}

/// The models of a sweep, by the paper's names, and the baselines every sweep scores beside
/// them (not trained; one row per reactor and seed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum ModelKind {
    /// The object-blind baseline (`blind`): plans ranked by their own progress.
    #[serde(rename = "blind")]
    Blind,
    /// Constant velocity (`cv`).
    #[serde(rename = "cv")]
    Cv,
    /// The reactor's truth (`log`): an upper bound.
    #[serde(rename = "log")]
    Oracle,
    /// Task-agnostic (alpha 0).
    #[serde(rename = "TAP")]
    Tap,
    /// Trained with u_P.
    #[serde(rename = "TIP_P")]
    TipP,
    /// Trained with u_Pa.
    #[serde(rename = "TIP_Pa")]
    TipPa,
    /// Trained with the warning utility.
    #[serde(rename = "TIP_W")]
    TipW,
}

impl ModelKind {
    /// The baselines, in table order.
    pub const BASELINES: [ModelKind; 3] = [ModelKind::Blind, ModelKind::Cv, ModelKind::Oracle];

    /// Whether this is a baseline (not trained, not swept).
    pub fn is_baseline(self) -> bool {
        self.baseline().is_some()
    }

    /// The predictor of a baseline (`None` for a trained model).
    pub fn baseline(self) -> Option<PredictorSpec> {
        match self {
            ModelKind::Blind => Some(PredictorSpec::Blind),
            ModelKind::Cv => Some(PredictorSpec::Cv),
            ModelKind::Oracle => Some(PredictorSpec::Log),
            ModelKind::Tap | ModelKind::TipP | ModelKind::TipPa | ModelKind::TipW => None,
        }
    }

    /// The paper's name (the predictor's name for the baselines).
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Blind => "blind",
            ModelKind::Cv => "cv",
            ModelKind::Oracle => "log",
            ModelKind::Tap => "TAP",
            ModelKind::TipP => "TIP_P",
            ModelKind::TipPa => "TIP_Pa",
            ModelKind::TipW => "TIP_W",
        }
    }

    /// The task the model trains on within `family` (TAP trains on the family's first task;
    /// with alpha 0 its loss does not depend on it).
    pub(super) fn train_task(self, family: Task) -> Task {
        match self {
            ModelKind::Tap | ModelKind::Blind | ModelKind::Cv | ModelKind::Oracle => family,
            ModelKind::TipP => Task::Planning,
            ModelKind::TipPa => Task::Altruistic,
            ModelKind::TipW => Task::Warning,
        }
    }

    /// The TIP models of a family.
    pub(super) fn tips(family: Task) -> &'static [ModelKind] {
        if family == Task::Warning {
            &[ModelKind::TipW]
        } else {
            &[ModelKind::TipP, ModelKind::TipPa]
        }
    }
}

/// A sweep's settings.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    /// What varies.
    pub axis: SweepAxis,
    /// `Planning` (TIP_P and TIP_Pa, scored on AUC_P and AUC_Pa) or `Warning`.
    pub family: Task,
    /// Reactors that give the truths, each swept separately.
    pub reactors: Vec<ReactorKind>,
    /// Seeds; each trains and scores every model once.
    pub seeds: Vec<u64>,
    /// Everything else of the training (epochs, batch, K or alpha outside its own sweep, utility
    /// noise, the backbone); its `task`, `seed` and the swept value are set per model.
    pub train: TrainConfig,
    /// Synthetic training cases per model.
    pub train_cases: u64,
    /// Synthetic validation cases per model.
    pub validation_cases: u64,
    /// Cases of the default evaluation set each model is scored on.
    pub eval_cases: u64,
    /// The agents of the family's cases (the warning models: 2, or the paper's appendix: 4;
    /// planning uses the pair) and the background vehicles per synthetic scenario.
    pub agents: Agents,
}

/// One model of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepJob {
    /// The reactor of its truths.
    pub reactor: ReactorKind,
    /// Index of the swept value in the axis.
    pub value_index: usize,
    /// The swept value.
    pub value: f64,
    /// Which model.
    pub kind: ModelKind,
    /// Its whole training configuration.
    pub config: TrainConfig,
}

impl SweepJob {
    /// Checkpoint file name: reactor, model, backbone (the vector backbone's only, so the
    /// paper's keep their names), alpha, K, seed, the training set's sizes and agents, and
    /// L_acc's norm (so a sweep on other data or with another loss never reuses it).
    pub fn file_name(&self, spec: &SweepSpec) -> String {
        let backbone = match self.config.backbone {
            Backbone::Paper => String::new(),
            other => format!("-{other}"),
        };
        format!(
            "{}-{}{backbone}-alpha{}-k{}-s{}-n{}v{}b{}a{}-{}.safetensors",
            self.reactor,
            self.kind.name(),
            self.config.alpha,
            self.config.k,
            self.config.seed,
            spec.train_cases,
            spec.validation_cases,
            spec.agents.background(),
            spec.agents.count(),
            self.config.acc_norm
        )
    }
}

/// Every model of `spec`, in a stable order: reactor, value, model, seed.
pub fn jobs(spec: &SweepSpec) -> Result<Vec<SweepJob>> {
    let values = spec.axis.values();
    if values.is_empty() || spec.seeds.is_empty() || spec.reactors.is_empty() {
        return Err(Error::Sweep {
            reason: "a sweep needs at least one value, one seed and one reactor".into(),
        });
    }
    if spec.family == Task::Altruistic {
        return Err(Error::Sweep {
            reason:
                "the planning family trains and scores both u_P and u_Pa: sweep --task planning"
                    .into(),
        });
    }
    let mut jobs = Vec::new();
    for &reactor in &spec.reactors {
        for (value_index, &value) in values.iter().enumerate() {
            let settings: Vec<(ModelKind, f64, usize)> = match &spec.axis {
                SweepAxis::Alpha(_) if value == 0.0 => vec![(ModelKind::Tap, 0.0, spec.train.k)],
                SweepAxis::Alpha(_) => ModelKind::tips(spec.family)
                    .iter()
                    .map(|&m| (m, value, spec.train.k))
                    .collect(),
                SweepAxis::K(_) => std::iter::once((ModelKind::Tap, 0.0, value as usize))
                    .chain(
                        ModelKind::tips(spec.family)
                            .iter()
                            .map(|&m| (m, spec.train.alpha, value as usize)),
                    )
                    .collect(),
            };
            for (kind, alpha, k) in settings {
                for &seed in &spec.seeds {
                    let config = TrainConfig {
                        task: kind.train_task(spec.family),
                        alpha,
                        k,
                        seed,
                        ..spec.train.clone()
                    };
                    config.validate().map_err(|e| Error::Sweep {
                        reason: e.to_string(),
                    })?;
                    jobs.push(SweepJob {
                        reactor,
                        value_index,
                        value,
                        kind,
                        config,
                    });
                }
            }
        }
    }
    Ok(jobs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(axis: SweepAxis, family: Task) -> SweepSpec {
        SweepSpec {
            axis,
            family,
            reactors: vec![ReactorKind::Idm, ReactorKind::Heuristic],
            seeds: vec![0, 1],
            train: TrainConfig::default(),
            train_cases: 10,
            validation_cases: 10,
            eval_cases: 10,
            agents: Agents::pair(family),
        }
    }

    #[test]
    fn alpha_zero_is_tap_once_and_k_sweeps_compare_tap_with_tip() {
        let j = jobs(&spec(SweepAxis::Alpha(vec![0.0, 20.0]), Task::Planning)).unwrap();
        // Per reactor and seed: TAP at 0, TIP_P and TIP_Pa at 20: 2 reactors x 2 seeds x 3.
        assert_eq!(j.len(), 12);
        let idm: Vec<(ModelKind, f64, Task)> = j
            .iter()
            .filter(|j| j.reactor == ReactorKind::Idm && j.config.seed == 0)
            .map(|j| (j.kind, j.config.alpha, j.config.task))
            .collect();
        assert_eq!(
            idm,
            [
                (ModelKind::Tap, 0.0, Task::Planning),
                (ModelKind::TipP, 20.0, Task::Planning),
                (ModelKind::TipPa, 20.0, Task::Altruistic)
            ]
        );
        let k = jobs(&spec(SweepAxis::K(vec![1, 4]), Task::Warning)).unwrap();
        let idm: Vec<(ModelKind, f64, usize)> = k
            .iter()
            .filter(|j| j.reactor == ReactorKind::Idm && j.config.seed == 1)
            .map(|j| (j.kind, j.config.alpha, j.config.k))
            .collect();
        assert_eq!(
            idm,
            [
                (ModelKind::Tap, 0.0, 1),
                (ModelKind::TipW, 20.0, 1),
                (ModelKind::Tap, 0.0, 4),
                (ModelKind::TipW, 20.0, 4)
            ]
        );
        let s = spec(SweepAxis::K(vec![1, 4]), Task::Warning);
        let names: std::collections::BTreeSet<String> = k.iter().map(|j| j.file_name(&s)).collect();
        assert_eq!(names.len(), k.len(), "every model has its own file");
        // The paper backbone's names are those of the sweeps before the backbone existed
        // (with L_acc's norm since it is recorded); the vector backbone's say so.
        assert_eq!(
            k[0].file_name(&s),
            "idm-TAP-alpha0-k1-s0-n10v10b0a2-trajectory.safetensors"
        );
        let vector = SweepJob {
            config: TrainConfig {
                backbone: Backbone::Vector,
                ..k[0].config.clone()
            },
            ..k[0].clone()
        };
        assert_eq!(
            vector.file_name(&s),
            "idm-TAP-vector-alpha0-k1-s0-n10v10b0a2-trajectory.safetensors"
        );
        assert!(jobs(&spec(SweepAxis::K(vec![0]), Task::Warning)).is_err());
        assert!(jobs(&spec(SweepAxis::Alpha(vec![]), Task::Warning)).is_err());
        assert!(jobs(&spec(SweepAxis::Alpha(vec![1.0]), Task::Altruistic)).is_err());
    }
}
