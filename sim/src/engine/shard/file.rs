//! A shard's file: a small header (the run's settings, their hash, the shard, its case count)
//! and what the merge needs of each of its cases: the place in the whole set and, open loop,
//! the truth's tally, every predictor's record with its accuracy and what each masked, or,
//! closed loop, every predictor's rollout record.
//!
//! It is JSON, but with every float written exactly: serde_json parses floats to within one
//! unit in the last place unless its `float_roundtrip` feature is on (which would rebuild every
//! crate that uses serde_json), and a merge that must give the single run's bytes needs the
//! very same floats back. So each float is written as `{"$f64": "<Rust's shortest repr>"}`,
//! which Rust's `str::parse` reads back to the same bits ([`encode_floats`], [`decode_floats`]).

use std::path::Path;

use planner::{Accuracy, Task};
use predictor::SceneFlags;
use reactors::ReactorKind;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::super::evaluate::{CaseTally, EvalSettings, Scored, ScoredCase};
use super::super::results::{CaseRecord, CaseRecords, write_atomic};
use super::super::rollout::{OthersMode, PlannerKind, RolledOut, RolloutRecord};
use super::{Shard, ShardInput, ShardRun};
use crate::{Error, Result};
use scenarios::case::SkipReason;

/// The key of an exactly written float.
const FLOAT_KEY: &str = "$f64";

/// A shard file's header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardHeader {
    /// This shard.
    pub shard: Shard,
    /// Cases this shard evaluated (parked egos not counted).
    pub cases: usize,
    /// Inputs of the whole run, every shard's: scenarios generated, or records read.
    pub inputs: usize,
    /// Inputs this shard generated or decoded in full: its own (the others' are passed over).
    pub decoded: usize,
    /// FNV-1a of `settings`, 16 hex digits: shards of one run share it.
    pub settings_hash: String,
    /// The run's settings in words (the sim version, the plan less its output file and shard).
    pub settings: String,
}

/// One case of an open-loop shard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct ShardCase {
    /// Its place among the run's inputs.
    index: usize,
    /// What the totals need of its truth.
    tally: CaseTally,
    /// Each predictor's record (accuracy apart: `results.json` leaves it out).
    records: Vec<CaseRecord>,
    /// Each predictor's accuracy on it.
    accuracy: Vec<Option<Accuracy>>,
    /// What each predictor masked.
    masked: Vec<Option<SceneFlags>>,
}

/// A shard's cases: open-loop records, or closed-loop rollouts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum ShardCases {
    /// One-shot scores.
    OpenLoop(Vec<ShardCase>),
    /// Rollouts, with the run's replan interval.
    ClosedLoop {
        /// Time between replans, s.
        replan_s: f32,
        /// The planner.
        planner: PlannerKind,
        /// How the other agents moved.
        others: OthersMode,
        /// Each case's place among the run's inputs and its rollout record per predictor.
        rollouts: Vec<(usize, Vec<RolloutRecord>)>,
    },
}

impl ShardCases {
    /// The open-loop cases of `scored`.
    pub(super) fn open_loop(scored: &Scored) -> Self {
        ShardCases::OpenLoop(
            scored
                .cases
                .iter()
                .map(|c| ShardCase {
                    index: c.index,
                    tally: c.tally,
                    accuracy: c.records.iter().map(|r| r.accuracy().copied()).collect(),
                    records: c.records.clone(),
                    masked: c.masked.clone(),
                })
                .collect(),
        )
    }

    fn len(&self) -> usize {
        match self {
            ShardCases::OpenLoop(cases) => cases.len(),
            ShardCases::ClosedLoop { rollouts, .. } => rollouts.len(),
        }
    }
}

/// What a shard's cases are once read back.
#[derive(Debug, Clone, PartialEq)]
pub enum ShardPart {
    /// One-shot scores, accuracies restored.
    OpenLoop(Scored),
    /// Rollouts.
    ClosedLoop {
        /// Time between replans, s.
        replan_s: f32,
        /// The planner.
        planner: PlannerKind,
        /// How the other agents moved.
        others: OthersMode,
        /// The rollouts.
        rolled: RolledOut,
    },
}

/// A shard's file: its header, the run's settings the results file names, and its cases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardFile {
    /// The header.
    pub header: ShardHeader,
    /// The run's task.
    pub task: Task,
    /// Its reactor.
    pub reactor: ReactorKind,
    /// Its seed.
    pub seed: u64,
    /// Where the cases came from, for the results file.
    pub data: String,
    /// Where the merged results file keeps its case records.
    pub case_records: CaseRecords,
    /// The predictors, in run order.
    pub predictors: Vec<String>,
    /// This shard's inputs that gave no case, by place among the run's inputs, with why (the
    /// single run counts them in `skipped`).
    pub skipped_inputs: Vec<(usize, SkipReason)>,
    /// This shard's cases the loop skipped, by place among the run's inputs, with why (the
    /// open loop: parked egos; the closed loop also routes too short and missing states).
    pub skipped_cases: Vec<(usize, SkipReason)>,
    cases: ShardCases,
}

/// FNV-1a of a run's settings text, as 16 hex digits.
pub fn settings_hash(settings: &str) -> String {
    format!("{:016x}", scenarios::seed::id_hash(settings))
}

/// What a shard file says of its run and input besides its cases.
pub(super) struct ShardOf<'a> {
    /// The shard and the run's settings text.
    run: &'a ShardRun,
    /// The run's task, reactor and seed.
    settings: EvalSettings,
    /// The shard's input.
    input: &'a ShardInput,
    /// The predictors, in run order.
    predictors: Vec<String>,
}

impl<'a> ShardOf<'a> {
    /// What the file of `run`'s shard with `settings` over `input` by `predictors` says.
    pub(super) fn new(
        run: &'a ShardRun,
        settings: EvalSettings,
        input: &'a ShardInput,
        predictors: Vec<String>,
    ) -> Self {
        Self {
            run,
            settings,
            input,
            predictors,
        }
    }
}

impl ShardFile {
    /// The file of the shard `of`, with its `cases` and those it skipped.
    pub(super) fn new(
        of: ShardOf<'_>,
        cases: ShardCases,
        skipped_cases: Vec<(usize, SkipReason)>,
    ) -> Self {
        Self {
            header: ShardHeader {
                shard: of.run.shard,
                cases: cases.len(),
                inputs: of.input.inputs,
                decoded: of.input.decoded,
                settings_hash: settings_hash(&of.run.settings),
                settings: of.run.settings.clone(),
            },
            task: of.settings.task,
            reactor: of.settings.reactor,
            seed: of.settings.seed,
            data: of.input.set.source.clone(),
            case_records: of.run.case_records,
            predictors: of.predictors,
            skipped_inputs: of.input.skipped_at.clone(),
            skipped_cases,
            cases,
        }
    }

    /// The run's task, reactor and seed.
    pub fn settings(&self) -> EvalSettings {
        EvalSettings {
            task: self.task,
            reactor: self.reactor,
            seed: self.seed,
        }
    }

    /// Places among the run's inputs of the cases this shard evaluated, in order.
    pub fn case_indices(&self) -> Vec<usize> {
        match &self.cases {
            ShardCases::OpenLoop(cases) => cases.iter().map(|c| c.index).collect(),
            ShardCases::ClosedLoop { rollouts, .. } => rollouts.iter().map(|r| r.0).collect(),
        }
    }

    /// Its cases as the loop left them, by ascending index (open-loop accuracies restored).
    pub fn into_part(self) -> ShardPart {
        let cases = match self.cases {
            ShardCases::ClosedLoop {
                replan_s,
                planner,
                others,
                rollouts,
            } => {
                return ShardPart::ClosedLoop {
                    replan_s,
                    planner,
                    others,
                    rolled: RolledOut {
                        cases: rollouts,
                        skipped: self.skipped_cases,
                    },
                };
            }
            ShardCases::OpenLoop(cases) => cases,
        };
        let cases = cases
            .into_iter()
            .map(|c| ScoredCase {
                index: c.index,
                tally: c.tally,
                records: c
                    .records
                    .into_iter()
                    .zip(c.accuracy)
                    .map(|(mut record, accuracy)| {
                        match &mut record {
                            CaseRecord::Plan(p) => p.accuracy = accuracy,
                            CaseRecord::Warning(w) => w.accuracy = accuracy,
                        }
                        record
                    })
                    .collect(),
                masked: c.masked,
            })
            .collect();
        ShardPart::OpenLoop(Scored {
            cases,
            parked: self.skipped_cases.iter().map(|s| s.0).collect(),
        })
    }

    /// Writes the file to `path` atomically, the header first, every float exact.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        /// The file as written: the header first, then the rest with its floats encoded.
        #[derive(Serialize)]
        struct Written<'a> {
            header: &'a ShardHeader,
            #[serde(flatten)]
            rest: serde_json::Map<String, Value>,
        }
        let mut value = serde_json::to_value(self).map_err(std::io::Error::other)?;
        encode_floats(&mut value);
        let Value::Object(mut rest) = value else {
            unreachable!("a struct serializes to an object")
        };
        rest.remove("header");
        let written = Written {
            header: &self.header,
            rest,
        };
        let text = serde_json::to_vec(&written).map_err(std::io::Error::other)?;
        write_atomic(path, &text)
    }

    /// Reads the shard file at `path`; errors name it.
    pub fn read(path: &Path) -> Result<Self> {
        let refuse = |reason: String| Error::Merge {
            reason: format!("{}: {reason}", path.display()),
        };
        let text = std::fs::read(path).map_err(|e| refuse(format!("cannot read it: {e}")))?;
        let mut value: Value = serde_json::from_slice(&text)
            .map_err(|e| refuse(format!("not a JSON shard file: {e}")))?;
        decode_floats(&mut value).map_err(refuse)?;
        serde_json::from_value(value).map_err(|e| {
            refuse(format!(
                "not a shard file of `sim run --shard` (or of another sim version): {e}"
            ))
        })
    }
}

/// Replaces every float of `value` by `{"$f64": "<shortest repr>"}` (integers stay numbers).
fn encode_floats(value: &mut Value) {
    match value {
        Value::Number(n) if n.is_f64() => {
            if let Some(x) = n.as_f64() {
                let mut exact = serde_json::Map::new();
                exact.insert(FLOAT_KEY.into(), Value::String(format!("{x:?}")));
                *value = Value::Object(exact);
            }
        }
        Value::Array(items) => items.iter_mut().for_each(encode_floats),
        Value::Object(map) => map.values_mut().for_each(encode_floats),
        _ => {}
    }
}

/// The inverse of [`encode_floats`]: each `{"$f64": TEXT}` back to its float, bit for bit.
fn decode_floats(value: &mut Value) -> std::result::Result<(), String> {
    match value {
        Value::Object(map) if map.len() == 1 && map.contains_key(FLOAT_KEY) => {
            let text = map[FLOAT_KEY].as_str().unwrap_or_default();
            let number = text
                .parse::<f64>()
                .ok()
                .and_then(serde_json::Number::from_f64)
                .ok_or_else(|| format!("{text:?} is not a finite float"))?;
            *value = Value::Number(number);
            Ok(())
        }
        Value::Array(items) => items.iter_mut().try_for_each(decode_floats),
        Value::Object(map) => map.values_mut().try_for_each(decode_floats),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_come_back_bit_for_bit() {
        // Floats that serde_json's default parser misreads by one unit in the last place
        // (17 significant digits: the significand does not fit in 53 bits, so it rounds twice)
        // and small, large and negative ones.
        let floats = [
            0.1f64,
            2.638_344_616_030_823e-256,
            1.0 / 3.0,
            -123_456.789_012_345_68,
            5e-324,
            f64::MAX,
            0.0,
        ];
        let many: Vec<f64> = (1..2000).map(|i| 1.0 / f64::from(i) * 7.3).collect();
        let mut value = serde_json::json!({ "f": floats, "g": many, "n": 3, "s": "x" });
        let original = value.clone();
        // Without the encoding some of them come back another float (which is why it exists).
        let plain: Value = serde_json::from_str(&serde_json::to_string(&value).unwrap()).unwrap();
        let lost = plain["g"]
            .as_array()
            .unwrap()
            .iter()
            .zip(&many)
            .filter(|(x, y)| x.as_f64().unwrap().to_bits() != y.to_bits())
            .count();
        assert!(lost > 0, "serde_json read every float back exactly");
        encode_floats(&mut value);
        let text = serde_json::to_string(&value).unwrap();
        let mut back: Value = serde_json::from_str(&text).unwrap();
        decode_floats(&mut back).unwrap();
        let bits = |v: &Value, key: &str| -> Vec<u64> {
            v[key]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap().to_bits())
                .collect()
        };
        assert_eq!(bits(&back, "f"), bits(&original, "f"));
        assert_eq!(bits(&back, "g"), bits(&original, "g"));
        assert_eq!(back["n"], 3);
        assert!(back["n"].is_u64());
        assert_eq!(back["s"], "x");
    }
}
