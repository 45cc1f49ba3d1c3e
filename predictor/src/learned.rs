//! A trained TIP/TAP model behind the [`Predictor`] interface: planning models forecast the
//! object under every plan asked for as one batch; the joint (warning) model forecasts ego and
//! object together. Inference runs without dropout, on host buffers ([`HostModel`]: the
//! graph's forecasts, bit for bit, without building a graph per call).

use std::path::Path;
use std::sync::Arc;

use candle_core::{DType, Device};
use candle_nn::{VarBuilder, VarMap};
use planner::{Forecast, JointForecast, Plan, Task};
use scenarios::case::Case;

use crate::batch::{joint_input, plan_input};
use crate::checkpoint;
use crate::error::PredictorError;
use crate::example::Observed;
use crate::model::host::{HostModel, HostOutput};
use crate::model::{Backbone, BackboneConfig, Head, ModelConfig, ModelInput, TipModel};
use crate::nn::init::{SeededInit, sorted_vars};
use crate::nn::seed::{Stream, rng};
use crate::predictor::Predictor;
use crate::scene::{Scene, SceneFlags, scene_input};

/// Which forward pass a forecast runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Pass {
    /// On host buffers ([`HostModel`]), what [`Predictor`]'s methods run.
    #[default]
    Host,
    /// Through candle's graph ([`TipModel::forward`]): the reference the host pass is tested
    /// and benchmarked against (the same bits, slower).
    Graph,
}

/// A learned predictor.
#[derive(Debug, Clone)]
pub struct LearnedPredictor {
    name: String,
    task: Task,
    model: TipModel,
    /// The model's weights on the host, for inference.
    host: Arc<HostModel>,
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
        let host = Arc::new(HostModel::of(&model)?);
        Ok(Self {
            name,
            task,
            model,
            host,
        })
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

    /// The positions and weights of `input` through `pass`.
    fn run(&self, input: &ModelInput, pass: Pass) -> Result<HostOutput, PredictorError> {
        match pass {
            Pass::Host => self.host.forward(input),
            Pass::Graph => {
                let out = self.model.forward(input)?;
                Ok(HostOutput {
                    xy_m: out.xy_m_vec()?,
                    weights: out.weights()?.flatten_all()?.to_vec1::<f32>()?,
                })
            }
        }
    }

    /// [`Predictor::forecast_plans`] through `pass`: all the plans in one forward pass, a
    /// batch of one case with P plans.
    pub fn forecast_plans_with(
        &self,
        case: &Case,
        plans: &[Plan],
        pass: Pass,
    ) -> Result<Vec<Forecast>, PredictorError> {
        if let Head::Joint { .. } = self.model.config().head {
            return Err(PredictorError::Config {
                reason: format!("{}: a joint (warning) model has no plan input", self.name),
            });
        }
        let observed = self.observed(case)?;
        let input = plan_input(&case.id, &observed, plans)?;
        let out = self.run(&self.with_scene(input, case, Some(plans))?, pass)?;
        let cfg = self.model.config();
        let (k, t) = (cfg.k, cfg.future_steps);
        let (xy, w) = (out.xy_m, out.weights);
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

    /// All the plans in one forward pass on the host ([`Pass::Host`]).
    fn forecast_plans(&self, case: &Case, plans: &[Plan]) -> Result<Vec<Forecast>, PredictorError> {
        self.forecast_plans_with(case, plans, Pass::Host)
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
        let out = self.run(&self.with_scene(input, case, None)?, Pass::Host)?;
        let (k, t) = (cfg.k, cfg.future_steps);
        // [1, 1, K, T, N (ego, object, others), 2].
        let xy = out.xy_m;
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
        let w = out.weights;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::PlanBatch;
    use crate::model::VectorConfig;
    use crate::nn::init::SeededInit;
    use crate::toy;
    use candle_nn::VarMap;
    use planner::{PlanningUtility, plan_candidates};

    /// A vector model of `task`'s head with seeded weights.
    fn vector_model(task: Task, seed: u64) -> TipModel {
        let cfg = ModelConfig {
            backbone: BackboneConfig::Vector(VectorConfig::default()),
            ..ModelConfig::paper(task, 6, 11, 80)
        };
        let vm = VarMap::new();
        TipModel::new(&cfg, SeededInit::var_builder(&vm, rng(seed, Stream::Init))).unwrap()
    }

    #[test]
    fn the_vector_backbone_on_the_host_gives_the_graphs_bits() {
        // One procedural case with its map and three plans, as `sim run` forecasts it, and a
        // batch of three examples of different agents and map elements (padding slots).
        let model = vector_model(Task::Planning, 4);
        let predictor = LearnedPredictor::from_model("v".into(), Task::Planning, model).unwrap();
        let case = toy::synthetic_case(2023).unwrap();
        let plans = plan_candidates(&case).unwrap();
        let observed = predictor.observed(&case).unwrap();
        let input = plan_input(&case.id, &observed, &plans).unwrap();
        let input = predictor.with_scene(input, &case, Some(&plans)).unwrap();
        let graph = predictor.model.forward(&input).unwrap();
        let host = predictor.host.forward(&input).unwrap();
        assert_eq!(host.xy_m, graph.xy_m_vec().unwrap());
        let w = graph.weights().unwrap().flatten_all().unwrap();
        assert_eq!(host.weights, w.to_vec1::<f32>().unwrap());
        let utility = PlanningUtility::default();
        let v = VectorConfig::default();
        let examples = toy::synthetic_plan_examples(3, 77, &utility, Some(&v)).unwrap();
        let refs: Vec<&_> = examples.iter().collect();
        let batch = PlanBatch::new(&refs)
            .unwrap()
            .with_scenes(&refs, predictor.model_config())
            .unwrap();
        let input = batch.input().unwrap();
        let graph = predictor.model.forward(&input).unwrap();
        assert_eq!(
            predictor.host.forward(&input).unwrap().xy_m,
            graph.xy_m_vec().unwrap()
        );
    }

    #[test]
    fn both_passes_give_the_same_forecasts_for_both_backbones() {
        let utility = PlanningUtility::default();
        let examples = toy::plan_examples(16, 3, &utility).unwrap();
        let mut trainer =
            crate::Trainer::for_examples(crate::TrainConfig::default(), &examples).unwrap();
        trainer.train_epoch(&examples).unwrap();
        let paper = trainer.predictor("tip").unwrap();
        let vector = LearnedPredictor::from_model(
            "v".into(),
            Task::Planning,
            vector_model(Task::Planning, 8),
        )
        .unwrap();
        for (predictor, case) in [
            (&paper, toy::case(5)),
            (&vector, toy::synthetic_case(2023).unwrap()),
        ] {
            let plans = plan_candidates(&case).unwrap();
            let host = predictor.forecast_plans(&case, &plans).unwrap();
            let graph = predictor
                .forecast_plans_with(&case, &plans, Pass::Graph)
                .unwrap();
            assert_eq!(host.len(), 3);
            for (h, g) in host.iter().zip(&graph) {
                assert_eq!(h.samples(), g.samples());
                assert_eq!(h.weights(), g.weights());
            }
        }
    }

    #[test]
    fn a_joint_vector_model_on_the_host_gives_the_graphs_bits() {
        let model = vector_model(Task::Warning, 6);
        let predictor = LearnedPredictor::from_model("w".into(), Task::Warning, model).unwrap();
        let case = toy::synthetic_case(2024).unwrap();
        let observed = predictor.observed(&case).unwrap();
        let input = joint_input(&case.id, &observed).unwrap();
        let input = predictor.with_scene(input, &case, None).unwrap();
        let graph = predictor.model.forward(&input).unwrap();
        let host = predictor.host.forward(&input).unwrap();
        assert_eq!(host.xy_m, graph.xy_m_vec().unwrap());
        let w = graph.weights().unwrap().flatten_all().unwrap();
        assert_eq!(host.weights, w.to_vec1::<f32>().unwrap());
        // The predictor's forecast is the host's.
        let forecast = predictor.forecast_joint(&case).unwrap();
        assert_eq!(forecast.weights(), host.weights.as_slice());
    }
}
