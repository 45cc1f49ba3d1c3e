//! The world vocabulary of tipsim (scenarios, tracks, road maps) and its I/O: real WOMD
//! `Scenario` TFRecords read and written, GPUDrive JSON imported, all into one model.
//!
//! Reading streams: [`ScenarioReader`] yields one scenario per record, so a multi-GB shard is
//! processed in bounded memory, and every bad record is an [`Error`] that names the file, the
//! record index and the byte offset.
//!
//! Around the model: pair analysis ([`interaction`]: closest approach, conflicts, who goes
//! first), [`mining`], set [`stats`], [`case`]s for evaluation, re-timing along a [`path`],
//! synthesis of interactive pairs on procedural and real maps ([`synth`]), seeds ([`seed`]),
//! and the planar [`geometry`] every crate shares: vectors, segment crossings, the first
//! crossing of two polylines, and oriented boxes (overlap, distance, time to collision through
//! parry2d), each kernel once, generic over f32 and f64.

pub mod case;
pub mod case_map;
mod decode;
pub mod error;
pub mod geometry;
pub mod gpudrive;
pub mod interaction;
pub mod mining;
pub mod model;
pub mod path;
pub mod proto;
mod record_parts;
pub mod seed;
pub mod source;
pub mod stats;
pub mod summary;
pub mod synth;
pub mod tfrecord;
pub mod validate;
mod wire;
pub mod womd;

pub use error::{Error, RecordProblem, Result};
pub use model::*;
pub use source::{
    Format, Located, Pending, ScenarioReader, ScenarioWriter, detect_format, expand_paths,
    write_tfrecord,
};
pub use summary::ScenarioSummary;
pub use validate::{LayoutMismatch, ScenarioProblem};
pub use wire::scenario_id;
pub use womd::{decode_scenario, decode_scenario_with_prost, encode_scenario};
