//! Writing results files: atomically (a temporary file renamed into place), their per-case
//! records inline or in a JSON-lines file beside them ([`CaseRecords`]).

use std::collections::BTreeMap;
use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// A results file whose runs each hold a list of per-case records (`cases`, `rollouts`).
pub(crate) trait CaseLists: Serialize {
    /// One case's record.
    type Record: Serialize + Sync;
    /// The name of each run's list in the file.
    const LIST: &'static str;
    /// Each run's predictor and list, in run order.
    fn lists(&mut self) -> Vec<(String, &mut Vec<Self::Record>)>;
}

/// Writes `results` to `path` atomically, its case records inline or, with
/// [`CaseRecords::Jsonl`], apart ([`write_split`]): the lists are taken out for the write and put
/// back after it.
pub(crate) fn write_results<T: CaseLists>(
    results: &mut T,
    path: &Path,
    records: CaseRecords,
) -> std::io::Result<()> {
    let (names, taken): (Vec<String>, Vec<Vec<T::Record>>) = results
        .lists()
        .into_iter()
        .map(|(name, list)| (name, std::mem::take(list)))
        .unzip();
    let written = match records {
        CaseRecords::Inline => write_inline(path, &*results, T::LIST, &taken),
        CaseRecords::Jsonl => write_split(path, &*results, T::LIST, &names, &taken),
    };
    for ((_, list), records) in results.lists().into_iter().zip(taken) {
        *list = records;
    }
    written
}

/// Records per piece of a case list rendered on one thread.
const RENDER_PIECE: usize = 1024;

/// Writes `summary` (a results value whose runs' `list` were taken out: they are `records`, by
/// run) to `path` atomically with the records inline: the bytes [`write_json_atomic`] writes of
/// the whole, with the lists rendered in parallel ([`write_list`]: tens of MB for 50,000
/// cases). The lists go where the summary has each run's empty list, in run order: JSON
/// strings escape their quotes, so `"LIST": []` appears nowhere else before the runs' ends.
fn write_inline<S: Serialize, R: Serialize + Sync>(
    path: &Path,
    summary: &S,
    list: &str,
    records: &[Vec<R>],
) -> std::io::Result<()> {
    use std::io::Write as _;
    let text = serde_json::to_vec_pretty(summary).map_err(std::io::Error::other)?;
    let marker = format!("\"{list}\": []");
    let mut places = Vec::with_capacity(records.len());
    let mut from = 0;
    for _ in records {
        let Some(at) = find(&text[from..], marker.as_bytes()).map(|at| from + at) else {
            return Err(std::io::Error::other(format!(
                "no empty `{list}` list left in the results to put records in"
            )));
        };
        let line_start = text[..at]
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |n| n + 1);
        places.push((at + marker.len() - 2, at - line_start));
        from = at + marker.len();
    }
    write_atomic_with(path, |w| {
        let mut done = 0;
        for (&(at, indent), run) in places.iter().zip(records) {
            w.write_all(&text[done..at])?;
            write_list(w, run, indent)?;
            done = at + 2;
        }
        w.write_all(&text[done..])
    })
}

/// The first place of `needle` in `haystack`.
fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

/// Writes `records` to `w` as serde_json's pretty printer writes them as the value of a field
/// whose line is indented by `indent` spaces. Pieces are rendered in parallel and written in
/// order as they come, so that writing the file (tens of MB copied by the kernel) overlaps the
/// rendering.
fn write_list<R: Serialize + Sync>(
    w: &mut impl std::io::Write,
    records: &[R],
    indent: usize,
) -> std::io::Result<()> {
    if records.is_empty() {
        return w.write_all(b"[]");
    }
    let pad = vec![b' '; indent + 2];
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::scope(|scope| {
        std::thread::Builder::new().spawn_scoped(scope, || {
            let pieces = records.par_chunks(RENDER_PIECE).enumerate();
            pieces.for_each_with(tx, |tx, (k, piece)| {
                // A closed channel means the write failed: nothing is waiting for the rest.
                let _ = tx.send((k, render_piece(piece, &pad)));
            });
        })?;
        w.write_all(b"[")?;
        let (mut waiting, mut next) = (BTreeMap::new(), 0);
        for (k, piece) in rx {
            waiting.insert(k, piece);
            while let Some(piece) = waiting.remove(&next) {
                // The first record follows the bracket on a new line, without a comma.
                w.write_all(&piece?[usize::from(next == 0)..])?;
                next += 1;
            }
        }
        w.write_all(b"\n")?;
        w.write_all(&pad[..indent])?;
        w.write_all(b"]")
    })
}

/// `records`, each after a comma and a new line, printed as serde_json's pretty printer prints
/// them at the depth whose indentation is `pad` ([`Nested`]).
fn render_piece<R: Serialize>(records: &[R], pad: &[u8]) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    for record in records {
        out.extend(b",\n");
        out.extend(pad);
        let nested = Nested {
            depth: pad.len() / INDENT.len(),
            has_value: false,
        };
        let mut printer = serde_json::Serializer::with_formatter(&mut out, nested);
        record
            .serialize(&mut printer)
            .map_err(std::io::Error::other)?;
    }
    Ok(out)
}

/// serde_json's pretty printer's indentation unit.
const INDENT: &[u8] = b"  ";

/// serde_json's pretty formatter (`PrettyFormatter`, two spaces) started `depth` levels deep, as
/// a value inside a larger document is printed: the same bytes, without printing it alone and
/// indenting every line after.
struct Nested {
    depth: usize,
    has_value: bool,
}

impl Nested {
    fn open<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        bracket: &[u8],
    ) -> std::io::Result<()> {
        self.depth += 1;
        self.has_value = false;
        w.write_all(bracket)
    }

    fn close<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        bracket: &[u8],
    ) -> std::io::Result<()> {
        self.depth -= 1;
        if self.has_value {
            w.write_all(b"\n")?;
            self.indent(w)?;
        }
        w.write_all(bracket)
    }

    fn next<W: ?Sized + std::io::Write>(&mut self, w: &mut W, first: bool) -> std::io::Result<()> {
        w.write_all(if first { b"\n" } else { b",\n" })?;
        self.indent(w)
    }

    fn indent<W: ?Sized + std::io::Write>(&self, w: &mut W) -> std::io::Result<()> {
        (0..self.depth).try_for_each(|_| w.write_all(INDENT))
    }
}

impl serde_json::ser::Formatter for Nested {
    fn begin_array<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.open(w, b"[")
    }
    fn end_array<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.close(w, b"]")
    }
    fn begin_array_value<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        self.next(w, first)
    }
    fn end_array_value<W: ?Sized + std::io::Write>(&mut self, _: &mut W) -> std::io::Result<()> {
        self.has_value = true;
        Ok(())
    }
    fn begin_object<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.open(w, b"{")
    }
    fn end_object<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.close(w, b"}")
    }
    fn begin_object_key<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        self.next(w, first)
    }
    fn begin_object_value<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        w.write_all(b": ")
    }
    fn end_object_value<W: ?Sized + std::io::Write>(&mut self, _: &mut W) -> std::io::Result<()> {
        self.has_value = true;
        Ok(())
    }
}

/// Where a results file keeps its per-case records.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CaseRecords {
    /// In `results.json`, in each run's `cases` (closed loop: `rollouts`) list.
    #[default]
    Inline,
    /// In a JSON-lines file beside it, `NAME.cases.jsonl` for `NAME.json` ([`case_lines_path`]):
    /// one `{"predictor": NAME, ...record}` per line, run after run in case order; the summary
    /// names it in its `case_records` field and holds no per-case list (a 50,000-case run's
    /// `results.json` is tens of MB).
    Jsonl,
}

impl std::str::FromStr for CaseRecords {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "inline" => Ok(CaseRecords::Inline),
            "jsonl" => Ok(CaseRecords::Jsonl),
            other => Err(format!(
                "unknown case records form {other:?}: inline or jsonl"
            )),
        }
    }
}

/// The summary's field that names its JSON-lines file of case records.
pub const CASE_RECORDS_KEY: &str = "case_records";

/// The JSON-lines file of the case records of the results file `summary`:
/// `results.json` -> `results.cases.jsonl`.
pub fn case_lines_path(summary: &Path) -> std::path::PathBuf {
    let stem = summary
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "results".into());
    summary.with_file_name(format!("{stem}.cases.jsonl"))
}

/// One line of the JSON-lines file: the predictor, then the record's fields.
#[derive(Serialize)]
struct CaseLine<'a, R> {
    predictor: &'a str,
    #[serde(flatten)]
    record: &'a R,
}

/// Writes `summary` (a results value whose runs' `list` were taken out: they are `records`, by
/// run, of the predictors `names`) to `path` with a `case_records` field naming the JSON-lines
/// file ([`case_lines_path`]) that holds the records; both files atomically, the lines first.
fn write_split<S: Serialize, R: Serialize>(
    path: &Path,
    summary: &S,
    list: &str,
    names: &[String],
    records: &[Vec<R>],
) -> std::io::Result<()> {
    use std::io::Write as _;
    let lines = case_lines_path(path);
    write_atomic_with(&lines, |w| {
        for (name, run) in names.iter().zip(records) {
            for record in run {
                let line = CaseLine {
                    predictor: name,
                    record,
                };
                serde_json::to_writer(&mut *w, &line).map_err(std::io::Error::other)?;
                w.write_all(b"\n")?;
            }
        }
        Ok(())
    })?;
    let mut value = serde_json::to_value(summary).map_err(std::io::Error::other)?;
    if let Some(runs) = value.get_mut("runs").and_then(|r| r.as_array_mut()) {
        for run in runs.iter_mut().filter_map(|r| r.as_object_mut()) {
            run.remove(list);
        }
    }
    if let Some(map) = value.as_object_mut() {
        let name = lines
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        map.insert(CASE_RECORDS_KEY.into(), name.into());
    }
    write_json_atomic(&value, path)
}

/// Writes `value` as pretty JSON to `path` atomically ([`write_atomic`]).
pub fn write_json_atomic(value: &impl Serialize, path: &Path) -> std::io::Result<()> {
    // Streamed: a 50,000-case file is not held whole in memory first.
    write_atomic_with(path, |w| {
        serde_json::to_writer_pretty(w, value).map_err(std::io::Error::other)
    })
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, renamed into place, so a
/// reader never sees half a file and an interrupted write leaves the old one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write as _;
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes what `write` writes to `path` atomically ([`write_atomic`]), streamed through a
/// buffer rather than held whole in memory.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    use std::io::Write as _;
    let tmp = path.with_file_name(format!(
        ".{}.tmp-{}",
        path.file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default(),
        std::process::id()
    ));
    let written = std::fs::File::create(&tmp).and_then(|file| {
        let mut w = std::io::BufWriter::new(file);
        write(&mut w)?;
        w.flush()
    });
    written
        .and_then(|()| std::fs::rename(&tmp, path))
        .inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Record {
        id: String,
        values: Vec<f64>,
        nested: Option<Vec<Vec<u8>>>,
    }

    #[derive(Serialize)]
    struct Run {
        predictor: String,
        metrics: BTreeMap<String, f64>,
        cases: Vec<Record>,
    }

    #[derive(Serialize)]
    struct Results {
        data: String,
        runs: Vec<Run>,
        after: Vec<u8>,
    }

    impl CaseLists for Results {
        type Record = Record;
        const LIST: &'static str = "cases";

        fn lists(&mut self) -> Vec<(String, &mut Vec<Record>)> {
            self.runs
                .iter_mut()
                .map(|r| (r.predictor.clone(), &mut r.cases))
                .collect()
        }
    }

    fn record(i: usize) -> Record {
        Record {
            // Quotes, newlines and the list's own marker inside strings.
            id: format!("case {i}\n\"cases\": []"),
            values: (0..i % 4).map(|k| k as f64 / 3.0).collect(),
            nested: i.is_multiple_of(3).then(|| vec![vec![1, 2], vec![]]),
        }
    }

    fn results() -> Results {
        let run = |name: &str, n: usize| Run {
            predictor: name.into(),
            metrics: [("cases".to_string(), n as f64)].into(),
            cases: (0..n).map(record).collect(),
        };
        Results {
            data: "\"cases\": [] in a string".into(),
            runs: vec![run("a", 2 * RENDER_PIECE + 7), run("empty", 0), run("b", 3)],
            after: vec![],
        }
    }

    #[test]
    fn inline_records_are_the_bytes_of_the_whole_printed_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.json");
        let mut value = results();
        write_results(&mut value, &path, CaseRecords::Inline).unwrap();
        let whole = serde_json::to_vec_pretty(&results()).unwrap();
        assert!(std::fs::read(&path).unwrap() == whole);
        // The lists are back in place.
        assert_eq!(value.runs[0].cases.len(), 2 * RENDER_PIECE + 7);
        assert_eq!(value.runs[2].cases[1].id, record(1).id);
    }

    /// A writer that takes `left` bytes, then fails.
    struct Full {
        left: usize,
    }

    impl std::io::Write for Full {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.left == 0 {
                return Err(std::io::Error::other("disk full"));
            }
            let n = buf.len().min(self.left);
            self.left -= n;
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_write_that_fails_mid_list_is_an_error_not_a_hang() {
        let records: Vec<Record> = (0..3 * RENDER_PIECE).map(record).collect();
        let err = write_list(&mut Full { left: 1000 }, &records, 6).unwrap_err();
        assert_eq!(err.to_string(), "disk full");
    }
}
