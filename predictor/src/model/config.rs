//! The model's shape: what it predicts ([`Head`]), how it encodes the scene ([`Backbone`], with
//! the vector backbone's sizes in [`VectorConfig`]), and the sizes both share
//! ([`ModelConfig`]), as every checkpoint's sidecar records them.

use std::fmt;
use std::str::FromStr;

use planner::Task;
use serde::{Deserialize, Serialize};

use crate::error::PredictorError;

/// What the decoder predicts, and from what.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Head {
    /// The object's future conditioned on a plan (planning tasks): the state encoder reads the
    /// ego and the object, the task encoder the plan.
    Plan,
    /// The joint future of the ego, the object and `agents - 2` others (the case's nearest),
    /// without a plan (warning).
    Joint {
        /// Agents N, the ego and the object included (paper: 2; its appendix: 4).
        agents: usize,
    },
}

impl Head {
    /// The paper's head for `task`: [`Head::Plan`] for the planning tasks, the pair's
    /// [`Head::Joint`] for warning.
    pub fn of_task(task: Task) -> Self {
        match task {
            Task::Planning | Task::Altruistic => Head::Plan,
            Task::Warning => Head::Joint { agents: 2 },
        }
    }

    /// Whether a model with this head serves `task` (plans for the planning tasks, joint
    /// samples for warning).
    pub fn serves(self, task: Task) -> bool {
        matches!(
            (self, task),
            (Head::Plan, Task::Planning | Task::Altruistic) | (Head::Joint { .. }, Task::Warning)
        )
    }

    /// Number of predicted agents A: 1 (the object) for [`Head::Plan`], N for [`Head::Joint`].
    pub fn predicted_agents(self) -> usize {
        match self {
            Head::Plan => 1,
            Head::Joint { agents } => agents,
        }
    }

    /// Number of agents the state encoder reads: 2 (ego, object) for [`Head::Plan`], N for
    /// [`Head::Joint`].
    pub fn encoded_agents(self) -> usize {
        match self {
            Head::Plan => 2,
            Head::Joint { agents } => agents,
        }
    }

    /// `planning` or `joint`, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Head::Plan => "planning",
            Head::Joint { .. } => "joint",
        }
    }
}

/// How the model encodes what it observes: the choice `--backbone` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backbone {
    /// The paper's: each agent's past positions through an MLP and an LSTM, the case frame in
    /// metres, no map.
    #[default]
    Paper,
    /// The vector backbone: the object's frame at unit-ish scale, every agent's past (positions,
    /// velocities, heading, type, box, validity) and the map around the pair as polylines,
    /// PointNet encoders and attention between agents and map elements
    /// ([`crate::model::vector`]).
    Vector,
}

impl Backbone {
    /// `paper` or `vector`, as the command line and the sidecar write it.
    pub fn name(self) -> &'static str {
        match self {
            Backbone::Paper => "paper",
            Backbone::Vector => "vector",
        }
    }

    /// Whether the model reads the map around the case ([`scenarios::case::Case::map`]): the
    /// case sets it runs on must be built with maps.
    pub fn needs_map(self) -> bool {
        self == Backbone::Vector
    }
}

impl fmt::Display for Backbone {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Backbone {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "paper" => Ok(Backbone::Paper),
            "vector" => Ok(Backbone::Vector),
            other => Err(format!(
                "unknown backbone {other:?}: expected paper or vector"
            )),
        }
    }
}

/// The vector backbone's sizes (beside [`ModelConfig::hidden`], its token width).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VectorConfig {
    /// Agents encoded: the ego, the object and the nearest others (case order), at most.
    pub agents: usize,
    /// Map elements encoded, nearest first, at most ([`scenarios::case_map::MapBudget`]).
    pub map_elements: usize,
    /// Points read of each map element, at most (the map budget's 20).
    pub map_points: usize,
    /// Of those, every `map_stride`-th is a point of the encoder, and the last (the element's
    /// end): 2 turns 20 points 1 m apart into 11, halving the encoder's largest cost.
    pub map_stride: usize,
    /// Width of the first per-point layer of both polyline encoders.
    pub point_hidden: usize,
    /// Attention layers (agents attending to agents and map elements).
    pub layers: usize,
    /// Attention heads (the token width is a multiple).
    pub heads: usize,
    /// Width of the decoder's two hidden layers.
    pub decoder_hidden: usize,
}

impl Default for VectorConfig {
    /// 8 agents, the map budget's 64 elements of 20 points read every 2 m, 3 layers of 4
    /// heads, decoder 128: about 300k parameters with 64-wide tokens at K = 6.
    fn default() -> Self {
        Self {
            agents: 8,
            map_elements: 64,
            map_points: 20,
            map_stride: 2,
            point_hidden: 32,
            layers: 3,
            heads: 4,
            decoder_hidden: 128,
        }
    }
}

/// The encoder of a [`ModelConfig`]: the paper's, or the vector backbone with its sizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BackboneConfig {
    /// [`Backbone::Paper`].
    Paper,
    /// [`Backbone::Vector`] of these sizes.
    Vector(VectorConfig),
}

impl BackboneConfig {
    /// Which backbone.
    pub fn kind(&self) -> Backbone {
        match self {
            BackboneConfig::Paper => Backbone::Paper,
            BackboneConfig::Vector(_) => Backbone::Vector,
        }
    }
}

/// The model's shape. Serialised into every checkpoint's sidecar (in the sidecar's own form:
/// `joint` and `joint_agents` stand for the head, `backbone` and `vector` for the encoder).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ModelConfigWire", into = "ModelConfigWire")]
pub struct ModelConfig {
    /// Number of trajectory samples K (paper: 6).
    pub k: usize,
    /// Width H of every hidden layer and of the LSTM (paper: 32); the vector backbone's token
    /// width (64).
    pub hidden: usize,
    /// Observed steps T_p, the current one included (WOMD: 11).
    pub observed_steps: usize,
    /// Future steps T_f (WOMD: 80).
    pub future_steps: usize,
    /// What the decoder predicts: the object under a plan, or several agents jointly.
    pub head: Head,
    /// Dropout probability after the encodings (paper: 0.1).
    pub dropout: f32,
    /// How the scene is encoded.
    pub backbone: BackboneConfig,
}

/// [`ModelConfig`] as the sidecar stores it: `joint` for [`Head::Joint`], `joint_agents` its N
/// (2 for [`Head::Plan`], which ignores it; 2 when absent, in sidecars written before the field
/// existed); `backbone` (`paper` when absent: every sidecar written before the vector backbone
/// existed) and, for the vector backbone, its sizes in `vector`.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelConfigWire {
    k: usize,
    hidden: usize,
    observed_steps: usize,
    future_steps: usize,
    joint: bool,
    dropout: f32,
    #[serde(default = "two_agents")]
    joint_agents: usize,
    #[serde(default)]
    backbone: Backbone,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    vector: Option<VectorConfig>,
}

fn two_agents() -> usize {
    2
}

impl TryFrom<ModelConfigWire> for ModelConfig {
    type Error = String;

    fn try_from(w: ModelConfigWire) -> Result<Self, String> {
        let backbone = match (w.backbone, w.vector) {
            (Backbone::Paper, None) => BackboneConfig::Paper,
            (Backbone::Vector, Some(v)) => BackboneConfig::Vector(v),
            (Backbone::Vector, None) => {
                return Err("the vector backbone needs its sizes (`vector`)".into());
            }
            (Backbone::Paper, Some(_)) => {
                return Err("the paper backbone takes no `vector` sizes".into());
            }
        };
        Ok(Self {
            k: w.k,
            hidden: w.hidden,
            observed_steps: w.observed_steps,
            future_steps: w.future_steps,
            head: if w.joint {
                Head::Joint {
                    agents: w.joint_agents,
                }
            } else {
                Head::Plan
            },
            dropout: w.dropout,
            backbone,
        })
    }
}

impl From<ModelConfig> for ModelConfigWire {
    fn from(c: ModelConfig) -> Self {
        let (joint, joint_agents) = match c.head {
            Head::Plan => (false, two_agents()),
            Head::Joint { agents } => (true, agents),
        };
        let vector = match c.backbone {
            BackboneConfig::Paper => None,
            BackboneConfig::Vector(v) => Some(v),
        };
        Self {
            k: c.k,
            hidden: c.hidden,
            observed_steps: c.observed_steps,
            future_steps: c.future_steps,
            joint,
            dropout: c.dropout,
            joint_agents,
            backbone: c.backbone.kind(),
            vector,
        }
    }
}

impl ModelConfig {
    /// The paper's model for `task` ([`Head::of_task`]) with `k` samples: H = 32, dropout 0.1.
    pub fn paper(task: Task, k: usize, observed_steps: usize, future_steps: usize) -> Self {
        Self {
            k,
            hidden: 32,
            observed_steps,
            future_steps,
            head: Head::of_task(task),
            dropout: 0.1,
            backbone: BackboneConfig::Paper,
        }
    }

    /// The vector backbone's model for `task` with `k` samples: tokens of 64, dropout 0.1,
    /// [`VectorConfig::default`].
    pub fn vector(task: Task, k: usize, observed_steps: usize, future_steps: usize) -> Self {
        Self {
            hidden: 64,
            backbone: BackboneConfig::Vector(VectorConfig::default()),
            ..Self::paper(task, k, observed_steps, future_steps)
        }
    }

    /// The model of `backbone` ([`ModelConfig::paper`] or [`ModelConfig::vector`]).
    pub fn of_backbone(
        backbone: Backbone,
        task: Task,
        k: usize,
        observed_steps: usize,
        future_steps: usize,
    ) -> Self {
        match backbone {
            Backbone::Paper => Self::paper(task, k, observed_steps, future_steps),
            Backbone::Vector => Self::vector(task, k, observed_steps, future_steps),
        }
    }

    /// Number of predicted agents A ([`Head::predicted_agents`]).
    pub fn agents(&self) -> usize {
        self.head.predicted_agents()
    }

    /// Number of agents the state encoder reads ([`Head::encoded_agents`]).
    pub fn encoded_agents(&self) -> usize {
        self.head.encoded_agents()
    }

    /// Checks that every size is at least 1, a joint head has at least 2 agents, the dropout is
    /// in [0, 1), and the vector backbone's tokens split into its heads and hold every
    /// predicted agent.
    pub fn validate(&self) -> Result<(), PredictorError> {
        let bad = |reason: String| Err(PredictorError::Config { reason });
        if let Head::Joint { agents } = self.head
            && agents < 2
        {
            return bad(format!(
                "a joint model needs at least 2 agents, not {agents}"
            ));
        }
        if self.k == 0 || self.hidden == 0 || self.observed_steps == 0 || self.future_steps == 0 {
            return bad(format!(
                "model sizes must be >= 1: k {}, hidden {}, observed_steps {}, future_steps {}",
                self.k, self.hidden, self.observed_steps, self.future_steps
            ));
        }
        if !(self.dropout.is_finite() && (0.0..1.0).contains(&self.dropout)) {
            return bad(format!("dropout {} is not in [0, 1)", self.dropout));
        }
        if let BackboneConfig::Vector(v) = &self.backbone {
            if v.map_elements == 0
                || v.map_points == 0
                || v.map_stride == 0
                || v.point_hidden == 0
                || v.layers == 0
                || v.heads == 0
                || v.decoder_hidden == 0
            {
                return bad(format!("vector backbone sizes must be >= 1: {v:?}"));
            }
            if !self.hidden.is_multiple_of(v.heads) {
                return bad(format!(
                    "vector backbone: tokens of {} do not split into {} heads",
                    self.hidden, v.heads
                ));
            }
            if v.agents < self.encoded_agents() {
                return bad(format!(
                    "vector backbone: {} agents encoded, fewer than the {} the {} head needs",
                    v.agents,
                    self.encoded_agents(),
                    self.head.name()
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sidecar_form_of_the_head_is_joint_and_joint_agents() {
        // Every sidecar stores the head as `joint` plus `joint_agents` (2 for a plan head,
        // which ignores it), and the backbone by name; the typed config reads and writes
        // exactly that.
        let plan = ModelConfig::paper(Task::Planning, 6, 11, 80);
        let plan_json = r#"{"k":6,"hidden":32,"observed_steps":11,"future_steps":80,"joint":false,"dropout":0.1,"joint_agents":2,"backbone":"paper"}"#;
        assert_eq!(serde_json::to_string(&plan).unwrap(), plan_json);
        assert_eq!(
            serde_json::from_str::<ModelConfig>(plan_json).unwrap(),
            plan
        );
        let joint = ModelConfig {
            head: Head::Joint { agents: 4 },
            ..ModelConfig::paper(Task::Warning, 6, 11, 80)
        };
        let joint_json = r#"{"k":6,"hidden":32,"observed_steps":11,"future_steps":80,"joint":true,"dropout":0.1,"joint_agents":4,"backbone":"paper"}"#;
        assert_eq!(serde_json::to_string(&joint).unwrap(), joint_json);
        assert_eq!(
            serde_json::from_str::<ModelConfig>(joint_json).unwrap(),
            joint
        );
        // Unknown fields are still refused.
        let extra = plan_json.replace(r#""k":6"#, r#""k":6,"heads":2"#);
        assert!(serde_json::from_str::<ModelConfig>(&extra).is_err());
    }

    #[test]
    fn sidecars_from_before_the_backbone_read_as_the_paper_backbone() {
        // The model part of a sidecar written before this field (and before `joint_agents`).
        let old = r#"{"k":6,"hidden":32,"observed_steps":11,"future_steps":80,"joint":false,"dropout":0.1}"#;
        let cfg: ModelConfig = serde_json::from_str(old).unwrap();
        assert_eq!(cfg, ModelConfig::paper(Task::Planning, 6, 11, 80));
        assert_eq!(cfg.backbone.kind(), Backbone::Paper);
    }

    #[test]
    fn the_vector_backbone_writes_its_sizes_and_needs_them() {
        let cfg = ModelConfig::vector(Task::Planning, 6, 11, 80);
        let json = serde_json::to_string(&cfg).unwrap();
        assert_eq!(
            json,
            r#"{"k":6,"hidden":64,"observed_steps":11,"future_steps":80,"joint":false,"dropout":0.1,"joint_agents":2,"backbone":"vector","vector":{"agents":8,"map_elements":64,"map_points":20,"map_stride":2,"point_hidden":32,"layers":3,"heads":4,"decoder_hidden":128}}"#
        );
        assert_eq!(serde_json::from_str::<ModelConfig>(&json).unwrap(), cfg);
        let no_sizes = json.split(r#","vector""#).next().unwrap().to_owned() + "}";
        let e = serde_json::from_str::<ModelConfig>(&no_sizes).unwrap_err();
        assert!(e.to_string().contains("needs its sizes"), "{e}");
        let mixed = json.replace(r#""backbone":"vector""#, r#""backbone":"paper""#);
        assert!(serde_json::from_str::<ModelConfig>(&mixed).is_err());
        assert_eq!("vector".parse::<Backbone>(), Ok(Backbone::Vector));
        assert!("vectornet".parse::<Backbone>().is_err());
        // Tokens must split into heads, and hold every agent a joint head predicts.
        let odd = ModelConfig {
            hidden: 62,
            ..cfg.clone()
        };
        assert!(odd.validate().is_err());
        let mut few = ModelConfig {
            head: Head::Joint { agents: 4 },
            ..ModelConfig::vector(Task::Warning, 6, 11, 80)
        };
        assert!(few.validate().is_ok());
        if let BackboneConfig::Vector(v) = &mut few.backbone {
            v.agents = 3;
        }
        assert!(few.validate().is_err());
    }
}
