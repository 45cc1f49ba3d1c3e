//! Reading scenarios from files and folders, whatever their format: the format is told by the
//! content (a TFRecord header with a matching CRC, or a JSON object), the name only breaking ties.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read};
use std::path::{Path, PathBuf};

use crate::error::{Error, RecordProblem, Result};
use crate::gpudrive;
use crate::model::Scenario;
use crate::tfrecord::{self, RecordReader, RecordWriter};
use crate::womd;

/// A file format tipsim reads scenarios from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// TFRecord of WOMD `Scenario` protos.
    TfRecord,
    /// GPUDrive JSON, one scenario per file.
    GpuDriveJson,
}

/// A value read from a file, with where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Located<T> {
    /// The file.
    pub path: PathBuf,
    /// Record index in the file (0 for a JSON file).
    pub record: u64,
    /// Byte offset of the record (0 for a JSON file).
    pub offset: u64,
    /// The value.
    pub value: T,
}

fn io_error<'a>(action: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> Error + 'a {
    move |source| Error::Io {
        action,
        path: path.to_path_buf(),
        source,
    }
}

/// Tells a file's format from its first bytes; `None` when they are neither format's.
fn sniff_bytes(head: &[u8]) -> Option<Format> {
    if tfrecord::header_crc_matches(head) {
        return Some(Format::TfRecord);
    }
    match head.iter().find(|b| !b.is_ascii_whitespace()) {
        Some(b'{') => Some(Format::GpuDriveJson),
        _ => None,
    }
}

fn read_head(path: &Path) -> Result<Vec<u8>> {
    let mut head = Vec::with_capacity(64);
    File::open(path)
        .map_err(io_error("open", path))?
        .take(64)
        .read_to_end(&mut head)
        .map_err(io_error("read", path))?;
    Ok(head)
}

/// The format of a file, by content. When the content says neither (say, a TFRecord whose first
/// header is corrupt), a name ending in `.json` or containing `tfrecord` decides, so that the
/// reader can report the corrupt record instead of an unknown format.
pub fn detect_format(path: &Path) -> Result<Format> {
    let head = read_head(path)?;
    if head.is_empty() {
        return Err(Error::Empty {
            path: path.to_path_buf(),
        });
    }
    if let Some(format) = sniff_bytes(&head) {
        return Ok(format);
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    if name.ends_with(".json") {
        Ok(Format::GpuDriveJson)
    } else if name.contains("tfrecord") {
        Ok(Format::TfRecord)
    } else {
        Err(Error::UnknownFormat {
            path: path.to_path_buf(),
        })
    }
}

/// The input files named by `paths`: files as given, folders walked recursively in name order,
/// keeping the files whose content is a TFRecord or JSON. The second list holds the files in
/// folders that were left out because they are neither.
pub fn expand_paths(paths: &[PathBuf]) -> Result<(Vec<PathBuf>, Vec<PathBuf>)> {
    let mut files = Vec::new();
    let mut ignored = Vec::new();
    for path in paths {
        let meta = std::fs::metadata(path).map_err(io_error("open", path))?;
        if meta.is_dir() {
            walk(path, &mut files, &mut ignored)?;
        } else {
            files.push(path.clone());
        }
    }
    Ok((files, ignored))
}

fn walk(dir: &Path, files: &mut Vec<PathBuf>, ignored: &mut Vec<PathBuf>) -> Result<()> {
    let mut entries = std::fs::read_dir(dir)
        .map_err(io_error("list", dir))?
        .map(|e| e.map(|e| e.path()))
        .collect::<std::io::Result<Vec<_>>>()
        .map_err(io_error("list", dir))?;
    entries.sort();
    for path in entries {
        if path.is_dir() {
            walk(&path, files, ignored)?;
        } else if sniff_bytes(&read_head(&path)?).is_some() {
            files.push(path);
        } else {
            ignored.push(path);
        }
    }
    Ok(())
}

/// Streams the scenarios of one file, one record at a time.
///
/// A bad record yields an `Err`; asking for the next item goes on past it where the framing
/// allows (see [`RecordReader`]), so a caller can skip corrupt records or stop at the first.
/// [`ScenarioReader::next_pending`] yields a record before it is decoded, for a caller that
/// wants some records only (a shard: by [`Pending::scenario_id`]).
pub struct ScenarioReader {
    path: PathBuf,
    inner: Inner,
}

enum Inner {
    Records(RecordReader<BufReader<File>>),
    /// A JSON file, read when its one scenario is asked for.
    Json {
        done: bool,
    },
}

impl ScenarioReader {
    /// Opens a file of either format.
    pub fn open(path: &Path) -> Result<Self> {
        let inner = match detect_format(path)? {
            Format::TfRecord => {
                let file = File::open(path).map_err(io_error("open", path))?;
                Inner::Records(RecordReader::new(BufReader::with_capacity(1 << 20, file)))
            }
            Format::GpuDriveJson => Inner::Json { done: false },
        };
        Ok(Self {
            path: path.to_path_buf(),
            inner,
        })
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The next record (or the JSON file's document) with its framing checked, not decoded;
    /// errors as the iterator's for framing and reading.
    pub fn next_pending(&mut self) -> Option<Result<Pending>> {
        let path = &self.path;
        match &mut self.inner {
            Inner::Json { done: true } => None,
            Inner::Json { done } => {
                *done = true;
                Some(
                    std::fs::read(path)
                        .map_err(io_error("read", path))
                        .map(|text| Pending {
                            path: path.clone(),
                            record: 0,
                            offset: 0,
                            body: Body::Json(text),
                        }),
                )
            }
            Inner::Records(records) => records.next().map(|item| {
                let record = item.map_err(|e| Error::Record {
                    path: path.clone(),
                    index: e.index,
                    offset: e.offset,
                    problem: RecordProblem::Framing(e.problem),
                })?;
                Ok(Pending {
                    path: path.clone(),
                    record: record.index,
                    offset: record.offset,
                    body: Body::Proto(record.data),
                })
            }),
        }
    }
}

/// One input of a file, read and framed but not decoded: a TFRecord record's payload, or a
/// JSON file's text.
#[derive(Debug, Clone, PartialEq)]
pub struct Pending {
    /// The file.
    pub path: PathBuf,
    /// Record index in the file (0 for a JSON file).
    pub record: u64,
    /// Byte offset of the record (0 for a JSON file).
    pub offset: u64,
    body: Body,
}

#[derive(Debug, Clone, PartialEq)]
enum Body {
    Proto(Vec<u8>),
    Json(Vec<u8>),
}

impl Pending {
    /// Its scenario id, read without decoding the rest ([`crate::scenario_id`],
    /// [`gpudrive::scenario_id`]); `None` when the bytes are too broken to tell, which
    /// [`Pending::decode`] then reports.
    pub fn scenario_id(&self) -> Option<String> {
        match &self.body {
            Body::Proto(bytes) => crate::wire::scenario_id(bytes),
            Body::Json(text) => gpudrive::scenario_id(text),
        }
    }

    /// The scenario, decoded and validated; errors name the file, and the record and offset.
    pub fn decode(self) -> Result<Located<Scenario>> {
        let value = match self.body {
            Body::Json(text) => json_scenario(&self.path, &text)?,
            Body::Proto(bytes) => {
                womd::decode_scenario(&bytes).map_err(|problem| Error::Record {
                    path: self.path.clone(),
                    index: self.record,
                    offset: self.offset,
                    problem: RecordProblem::Decode(problem),
                })?
            }
        };
        Ok(Located {
            path: self.path,
            record: self.record,
            offset: self.offset,
            value,
        })
    }
}

fn json_scenario(path: &Path, text: &[u8]) -> Result<Scenario> {
    let scenario = gpudrive::parse_scenario(text).map_err(|problem| Error::Json {
        path: path.to_path_buf(),
        problem,
    })?;
    scenario
        .validate()
        .map_err(|problem| Error::InvalidJsonScenario {
            path: path.to_path_buf(),
            problem,
        })?;
    Ok(scenario)
}

impl Iterator for ScenarioReader {
    type Item = Result<Located<Scenario>>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_pending()
            .map(|pending| pending.and_then(Pending::decode))
    }
}

/// Writes scenarios to a TFRecord file atomically: records go to a temporary file beside the
/// target, renamed into place by [`ScenarioWriter::finish`]; dropped unfinished (an error on the
/// way), it removes the temporary file, so a failure never leaves a half-written output.
pub struct ScenarioWriter {
    path: PathBuf,
    tmp: PathBuf,
    writer: Option<RecordWriter<BufWriter<File>>>,
    count: usize,
}

impl ScenarioWriter {
    /// Starts writing `path`.
    pub fn create(path: &Path) -> Result<Self> {
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
        let file = File::create(&tmp).map_err(io_error("create", &tmp))?;
        Ok(Self {
            path: path.to_path_buf(),
            writer: Some(RecordWriter::new(BufWriter::with_capacity(1 << 20, file))),
            tmp,
            count: 0,
        })
    }

    /// Appends one scenario.
    pub fn write(&mut self, scenario: &Scenario) -> Result<()> {
        let writer = self.writer.as_mut().expect("writer lives until finish");
        writer
            .write_record(&womd::encode_scenario(scenario))
            .map_err(io_error("write", &self.tmp))?;
        self.count += 1;
        Ok(())
    }

    /// Flushes, syncs and renames the file into place; returns how many scenarios it holds.
    pub fn finish(mut self) -> Result<usize> {
        let writer = self.writer.take().expect("writer lives until finish");
        let file = writer.into_inner().map_err(io_error("write", &self.tmp))?;
        file.into_inner()
            .map_err(|e| e.into_error())
            .and_then(|f| f.sync_all())
            .map_err(io_error("write", &self.tmp))?;
        std::fs::rename(&self.tmp, &self.path)
            .map_err(io_error("rename into place", &self.path))?;
        Ok(self.count)
    }
}

impl Drop for ScenarioWriter {
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes scenarios to a TFRecord file atomically (see [`ScenarioWriter`]); returns how many.
pub fn write_tfrecord<'a>(
    path: &Path,
    scenarios: impl IntoIterator<Item = &'a Scenario>,
) -> Result<usize> {
    let mut writer = ScenarioWriter::create(path)?;
    for scenario in scenarios {
        writer.write(scenario)?;
    }
    writer.finish()
}
