//! A trained TIP/TAP model behind the [`Predictor`] interface: planning models forecast the
//! object under every plan asked for as one batch; the joint (warning) model forecasts ego and
//! object together. Inference runs without dropout.

use std::path::Path;

use candle_core::{DType, Device};
use candle_nn::{VarBuilder, VarMap};
use planner::{Forecast, JointForecast, Plan, Task};
use scenarios::case::Case;

use crate::batch::{joint_input, plan_input};
use crate::checkpoint;
use crate::error::PredictorError;
use crate::example::Observed;
use crate::model::{Backbone, BackboneConfig, Head, ModelConfig, ModelInput, TipModel};
use crate::nn::init::{SeededInit, sorted_vars};
use crate::nn::seed::{Stream, rng};
use crate::predictor::Predictor;
use crate::scene::{Scene, SceneFlags, scene_input};

/// A learned predictor.
#[derive(Debug, Clone)]
pub struct LearnedPredictor {
    name: String,
    task: Task,
    model: TipModel,
}

impl LearnedPredictor {
    /// The model of the checkpoint at `path` (its `.safetensors` file; the sidecar lies beside
    /// it), shown as `name` (e.g. `tip:runs/p.safetensors`). Errors naming the file when either
    /// file is missing or malformed, or the weights do not match the recorded model (missing,
    /// extra or misshapen variables).
    pub fn load(path: impl AsRef<Path>, name: impl Into<String>) -> Result<Self, PredictorError> {
        let path = path.as_ref();
        let (meta, mut tensors) = checkpoint::read(path)?;
        let err = |reason: String| PredictorError::Checkpoint {
            path: path.to_path_buf(),
            reason,
        };
        let expected = variable_names(&meta.model)?;
        if expected != meta.weights {
            return Err(err(format!(
                "variables {:?} do not match the model's {expected:?}",
                meta.weights
            )));
        }
        tensors.retain(|name, _| expected.contains(name));
        let vb = VarBuilder::from_tensors(tensors, DType::F32, &Device::Cpu);
        let model = TipModel::new(&meta.model, vb).map_err(|e| err(e.to_string()))?;
        Self::from_model(name.into(), meta.train.task, model).map_err(|e| err(e.to_string()))
    }

    /// A predictor over `model`, trained for `task`. Errors when a joint model is given a
    /// planning task or the reverse.
    pub fn from_model(name: String, task: Task, model: TipModel) -> Result<Self, PredictorError> {
        let head = model.config().head;
        if !head.serves(task) {
            return Err(PredictorError::Config {
                reason: format!("a {} model cannot serve the {task} task", head.name()),
            });
        }
        Ok(Self { name, task, model })
    }

    /// The task the model was trained for.
    pub fn task(&self) -> Task {
        self.task
    }

    /// The model's shape.
    pub fn model_config(&self) -> &ModelConfig {
        self.model.config()
    }

    /// The model's backbone.
    pub fn backbone(&self) -> Backbone {
        self.model.config().backbone.kind()
    }

    /// `input` with the scene of `case` for the vector backbone (and the case-frame `plans`
    /// for a plan head); unchanged for the paper backbone.
    fn with_scene(
        &self,
        mut input: ModelInput,
        case: &Case,
        plans: Option<&[Plan]>,
    ) -> Result<ModelInput, PredictorError> {
        let cfg = self.model.config();
        if let BackboneConfig::Vector(v) = &cfg.backbone {
            let scene = Scene::of_case(case, v)?;
            let plans = plans.map(|p| vec![p.iter().map(|p| p.xy_m.as_slice()).collect()]);
            input.scene = Some(scene_input(
                &[&scene],
                plans.as_deref(),
                v,
                cfg.observed_steps,
            )?);
        }
        Ok(input)
    }

    /// The observed steps of the agents the model encodes: the pair, and for a joint model of
    /// N agents the N - 2 nearest of `case.others`.
    fn observed(&self, case: &Case) -> Result<Observed, PredictorError> {
        let cfg = self.model.config();
        let observed = Observed::of_agents(case, cfg.encoded_agents())?;
        if observed.steps() != cfg.observed_steps || case.future_steps() != cfg.future_steps {
            return Err(PredictorError::Input {
                case: case.id.clone(),
                reason: format!(
                    "{} observed and {} future steps, the model takes {} and {}",
                    observed.steps(),
                    case.future_steps(),
                    cfg.observed_steps,
                    cfg.future_steps
                ),
            });
        }
        Ok(observed)
    }
}

/// The variable names of a model of shape `cfg`, sorted.
fn variable_names(cfg: &ModelConfig) -> Result<Vec<String>, PredictorError> {
    let varmap = VarMap::new();
    TipModel::new(cfg, SeededInit::var_builder(&varmap, rng(0, Stream::Init)))?;
    Ok(sorted_vars(&varmap)?.into_iter().map(|v| v.0).collect())
}

/// Rows of `[x, y]` from a flat buffer.
fn points(flat: &[f32]) -> Vec<[f32; 2]> {
    flat.chunks_exact(2).map(|p| [p[0], p[1]]).collect()
}

impl Predictor for LearnedPredictor {
    fn name(&self) -> String {
        self.name.clone()
    }

    /// All the plans in one forward pass: a batch of one case with P plans.
    fn forecast_plans(&self, case: &Case, plans: &[Plan]) -> Result<Vec<Forecast>, PredictorError> {
        if let Head::Joint { .. } = self.model.config().head {
            return Err(PredictorError::Config {
                reason: format!("{}: a joint (warning) model has no plan input", self.name),
            });
        }
        let observed = self.observed(case)?;
        let input = plan_input(&case.id, &observed, plans)?;
        let out = self
            .model
            .forward(&self.with_scene(input, case, Some(plans))?)?;
        let cfg = self.model.config();
        let (k, t) = (cfg.k, cfg.future_steps);
        let xy = out.xy_m_vec()?;
        let w = out.weights()?.flatten_all()?.to_vec1::<f32>()?;
        (0..plans.len())
            .map(|p| {
                let samples = (0..k)
                    .map(|s| {
                        let at = (p * k + s) * t * 2;
                        points(&xy[at..at + t * 2])
                    })
                    .collect();
                Ok(Forecast::new(samples, w[p * k..(p + 1) * k].to_vec())?)
            })
            .collect()
    }

    fn forecast_joint(&self, case: &Case) -> Result<JointForecast, PredictorError> {
        let cfg = self.model.config();
        let Head::Joint { agents: n } = cfg.head else {
            return Err(PredictorError::Config {
                reason: format!("{}: a planning model needs plans", self.name),
            });
        };
        let observed = self.observed(case)?;
        let input = joint_input(&case.id, &observed)?;
        let out = self.model.forward(&self.with_scene(input, case, None)?)?;
        let (k, t) = (cfg.k, cfg.future_steps);
        // [1, 1, K, T, N (ego, object, others), 2].
        let xy = out.xy_m_vec()?;
        let agent = |a: usize| -> Vec<Vec<[f32; 2]>> {
            (0..k)
                .map(|s| {
                    (0..t)
                        .map(|step| {
                            let at = ((s * t + step) * n + a) * 2;
                            [xy[at], xy[at + 1]]
                        })
                        .collect()
                })
                .collect()
        };
        let w = out.weights()?.flatten_all()?.to_vec1::<f32>()?;
        Ok(JointForecast::new(agent(0), agent(1), w)?.with_others((2..n).map(agent).collect())?)
    }

    fn needs_map(&self) -> bool {
        self.backbone().needs_map()
    }

    fn masked_inputs(&self, case: &Case) -> Option<SceneFlags> {
        match &self.model.config().backbone {
            BackboneConfig::Vector(v) => Scene::of_case(case, v).ok().map(|s| s.flags),
            BackboneConfig::Paper => None,
        }
    }
}
