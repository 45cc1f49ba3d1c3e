//! The `scenarios` error type: every message says what went wrong, where, and ends with the file.

use std::path::PathBuf;

use crate::gpudrive::JsonProblem;
use crate::tfrecord::FramingProblem;
use crate::validate::ScenarioProblem;
use crate::womd::DecodeProblem;

/// What is wrong with one record of a TFRecord file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordProblem {
    /// The framing (length, CRCs, truncation) is broken.
    #[error(transparent)]
    Framing(#[from] FramingProblem),
    /// The payload is not a usable `Scenario`.
    #[error(transparent)]
    Decode(#[from] DecodeProblem),
}

/// Errors of the `scenarios` crate.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be opened, read or written.
    #[error("{action} failed: {source}, in {path}")]
    Io {
        /// What was being done, e.g. "open".
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is empty: no scenario at all is not a valid input.
    #[error("file is empty (0 bytes), in {path}")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The content is neither a TFRecord nor JSON.
    #[error(
        "neither a TFRecord (first 12 bytes are no length header with a matching CRC) nor JSON, in {path}"
    )]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// One record of a TFRecord file is bad.
    #[error("record {index} at byte {offset}: {problem}, in {path}")]
    Record {
        /// The file.
        path: PathBuf,
        /// Record index in the file.
        index: u64,
        /// Byte offset of the record's header.
        offset: u64,
        /// What was wrong.
        problem: RecordProblem,
    },
    /// A GPUDrive JSON file is bad.
    #[error("GPUDrive JSON {problem}, in {path}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What was wrong, and where in the document.
        problem: JsonProblem,
    },
    /// A GPUDrive JSON document parsed but holds an inconsistent scenario.
    #[error("GPUDrive JSON scenario is invalid: {problem}, in {path}")]
    InvalidJsonScenario {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        problem: ScenarioProblem,
    },
}

impl Error {
    /// True when reading can go on past this error with the file's next record.
    pub fn is_record_local(&self) -> bool {
        matches!(self, Error::Record { .. })
    }
}

/// The `scenarios` result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
