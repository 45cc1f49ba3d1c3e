//! TFRecord framing: `u64` length (little endian), masked CRC-32C of the length, the data, masked
//! CRC-32C of the data. Records are read one at a time, so a multi-GB shard streams in bounded
//! memory, and after a corrupt record the reader can find the next good one.

use std::collections::VecDeque;
use std::io::{self, Read, Write};

/// Bytes of a record header: the length and its CRC.
pub const HEADER_BYTES: usize = 12;
/// Bytes of the CRC that follows the data.
pub const FOOTER_BYTES: usize = 4;
/// Largest record accepted, bytes. A WOMD scenario is 1 to 5 MB; a length past this is corrupt
/// even when its CRC matches.
pub const MAX_RECORD_BYTES: u64 = 1 << 30;

const MASK_DELTA: u32 = 0xa282_ead8;

/// TFRecord's masked CRC-32C (Castagnoli), as TensorFlow computes it.
pub fn masked_crc32c(data: &[u8]) -> u32 {
    let crc = crc32c::crc32c(data);
    crc.rotate_right(15).wrapping_add(MASK_DELTA)
}

/// What is wrong with a record's framing.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FramingProblem {
    /// The file ends inside a record.
    #[error("truncated {part}: expected {expected} bytes, found {found}")]
    Truncated {
        /// Which part was cut: "length header", "data" or "data CRC".
        part: &'static str,
        /// Bytes the part needs.
        expected: u64,
        /// Bytes that were there.
        found: u64,
    },
    /// The length's CRC does not match: the length cannot be trusted.
    #[error("length CRC mismatch (stored {stored:#010x}, computed {computed:#010x})")]
    LengthCrc {
        /// CRC in the file.
        stored: u32,
        /// CRC of the length bytes.
        computed: u32,
    },
    /// The data's CRC does not match.
    #[error("data CRC mismatch (stored {stored:#010x}, computed {computed:#010x})")]
    DataCrc {
        /// CRC in the file.
        stored: u32,
        /// CRC of the data.
        computed: u32,
    },
    /// The length is larger than any real record.
    #[error("record length {length} exceeds the limit of {MAX_RECORD_BYTES} bytes")]
    TooLong {
        /// The stored length.
        length: u64,
    },
    /// Reading failed.
    #[error("read failed: {0}")]
    Io(String),
}

/// A framing error, with where it happened.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("record {index} at byte {offset}: {problem}")]
pub struct FramingError {
    /// Index of the record (counting every record framed so far, good or bad).
    pub index: u64,
    /// Byte offset of the record's header.
    pub offset: u64,
    /// What was wrong.
    pub problem: FramingProblem,
}

/// One record's payload and where it was in the stream.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Record {
    /// Index of the record in the stream.
    pub index: u64,
    /// Byte offset of its header.
    pub offset: u64,
    /// The payload.
    pub data: Vec<u8>,
}

/// What the reader does after an error, when asked for the next record.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Recovery {
    /// Framing is intact: carry on at the current offset.
    Continue,
    /// The length is untrustworthy: scan forward byte by byte for the next valid header.
    Resync,
    /// Nothing more can be read.
    Stop,
}

/// Streams the records of a TFRecord file.
///
/// It yields `Err` for a bad record and, when asked again, goes on with the next record it can
/// trust: after a data CRC mismatch the next header; after a length CRC mismatch the next byte
/// offset whose 12 bytes form a header with a matching CRC; after truncation or a read failure,
/// nothing.
pub struct RecordReader<R> {
    inner: R,
    /// Bytes read from `inner` but not consumed yet (only used while resynchronising).
    pending: VecDeque<u8>,
    offset: u64,
    index: u64,
    recovery: Recovery,
}

impl<R: Read> RecordReader<R> {
    /// Wraps a reader positioned at the start of a record (use a `BufReader` for files).
    pub fn new(inner: R) -> Self {
        Self {
            inner,
            pending: VecDeque::new(),
            offset: 0,
            index: 0,
            recovery: Recovery::Continue,
        }
    }

    /// Reads up to `buf.len()` bytes, pending ones first; returns how many it got.
    fn read_up_to(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let mut filled = 0;
        while filled < buf.len() {
            if let Some(byte) = self.pending.pop_front() {
                buf[filled] = byte;
                filled += 1;
                continue;
            }
            match self.inner.read(&mut buf[filled..]) {
                Ok(0) => break,
                Ok(n) => filled += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(filled)
    }

    fn fail(&mut self, offset: u64, problem: FramingProblem, recovery: Recovery) -> FramingError {
        let error = FramingError {
            index: self.index,
            offset,
            problem,
        };
        self.index += 1;
        self.recovery = recovery;
        error
    }

    /// Slides forward one byte at a time until the next 12 bytes are a header with a matching
    /// CRC, leaving them pending. Returns false at the end of the stream.
    fn resync(&mut self) -> io::Result<bool> {
        // The failed header's first byte is skipped: the next header starts after it.
        self.offset += 1;
        loop {
            while self.pending.len() < HEADER_BYTES {
                let mut byte = [0u8; 1];
                if self.inner.read(&mut byte)? == 0 {
                    return Ok(false);
                }
                self.pending.push_back(byte[0]);
            }
            let header: Vec<u8> = self.pending.iter().take(HEADER_BYTES).copied().collect();
            if header_crc_matches(&header) && parse_length(&header) <= MAX_RECORD_BYTES {
                return Ok(true);
            }
            self.pending.pop_front();
            self.offset += 1;
        }
    }

    fn read_record(&mut self) -> Option<Result<Record, FramingError>> {
        match self.recovery {
            Recovery::Stop => return None,
            Recovery::Resync => match self.resync() {
                Ok(true) => self.recovery = Recovery::Continue,
                Ok(false) => {
                    self.recovery = Recovery::Stop;
                    return None;
                }
                Err(e) => {
                    let at = self.offset;
                    return Some(Err(self.fail(
                        at,
                        FramingProblem::Io(e.to_string()),
                        Recovery::Stop,
                    )));
                }
            },
            Recovery::Continue => {}
        }
        let start = self.offset;
        let mut header = [0u8; HEADER_BYTES];
        let got = match self.read_up_to(&mut header) {
            Ok(n) => n,
            Err(e) => {
                return Some(Err(self.fail(
                    start,
                    FramingProblem::Io(e.to_string()),
                    Recovery::Stop,
                )));
            }
        };
        if got == 0 {
            self.recovery = Recovery::Stop;
            return None;
        }
        if got < HEADER_BYTES {
            let problem = FramingProblem::Truncated {
                part: "length header",
                expected: HEADER_BYTES as u64,
                found: got as u64,
            };
            return Some(Err(self.fail(start, problem, Recovery::Stop)));
        }
        if !header_crc_matches(&header) {
            let problem = FramingProblem::LengthCrc {
                stored: u32::from_le_bytes(header[8..12].try_into().expect("4 bytes")),
                computed: masked_crc32c(&header[..8]),
            };
            // Put the header back (minus its first byte, which resync skips) to scan it.
            self.pending.extend(&header[1..]);
            return Some(Err(self.fail(start, problem, Recovery::Resync)));
        }
        let length = parse_length(&header);
        if length > MAX_RECORD_BYTES {
            self.pending.extend(&header[1..]);
            return Some(Err(self.fail(
                start,
                FramingProblem::TooLong { length },
                Recovery::Resync,
            )));
        }
        Some(self.read_body(start, length))
    }

    fn read_body(&mut self, start: u64, length: u64) -> Result<Record, FramingError> {
        // Grows as bytes arrive, so a length that lies about a truncated file costs no memory.
        let mut data = Vec::new();
        let mut taken = 0u64;
        let mut chunk = [0u8; 64 * 1024];
        while taken < length {
            let want =
                usize::try_from((length - taken).min(chunk.len() as u64)).unwrap_or(chunk.len());
            let n = self
                .read_up_to(&mut chunk[..want])
                .map_err(|e| self.fail(start, FramingProblem::Io(e.to_string()), Recovery::Stop))?;
            data.extend_from_slice(&chunk[..n]);
            taken += n as u64;
            if n < want {
                let problem = FramingProblem::Truncated {
                    part: "data",
                    expected: length,
                    found: taken,
                };
                return Err(self.fail(start, problem, Recovery::Stop));
            }
        }
        let mut footer = [0u8; FOOTER_BYTES];
        let got = self
            .read_up_to(&mut footer)
            .map_err(|e| self.fail(start, FramingProblem::Io(e.to_string()), Recovery::Stop))?;
        if got < FOOTER_BYTES {
            let problem = FramingProblem::Truncated {
                part: "data CRC",
                expected: FOOTER_BYTES as u64,
                found: got as u64,
            };
            return Err(self.fail(start, problem, Recovery::Stop));
        }
        self.offset = start + (HEADER_BYTES + FOOTER_BYTES) as u64 + length;
        let stored = u32::from_le_bytes(footer);
        let computed = masked_crc32c(&data);
        if stored != computed {
            return Err(self.fail(
                start,
                FramingProblem::DataCrc { stored, computed },
                Recovery::Continue,
            ));
        }
        let record = Record {
            index: self.index,
            offset: start,
            data,
        };
        self.index += 1;
        Ok(record)
    }
}

impl<R: Read> Iterator for RecordReader<R> {
    type Item = Result<Record, FramingError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.read_record()
    }
}

fn parse_length(header: &[u8]) -> u64 {
    u64::from_le_bytes(header[..8].try_into().expect("8 bytes"))
}

/// True when the first 12 bytes are a length and its matching masked CRC.
pub fn header_crc_matches(header: &[u8]) -> bool {
    header.len() >= HEADER_BYTES
        && masked_crc32c(&header[..8])
            == u32::from_le_bytes(header[8..12].try_into().expect("4 bytes"))
}

/// Writes TFRecord framing around each payload.
pub struct RecordWriter<W> {
    inner: W,
}

impl<W: Write> RecordWriter<W> {
    /// Wraps a writer (use a `BufWriter` for files).
    pub fn new(inner: W) -> Self {
        Self { inner }
    }

    /// Writes one record.
    pub fn write_record(&mut self, data: &[u8]) -> io::Result<()> {
        let length = (data.len() as u64).to_le_bytes();
        self.inner.write_all(&length)?;
        self.inner
            .write_all(&masked_crc32c(&length).to_le_bytes())?;
        self.inner.write_all(data)?;
        self.inner.write_all(&masked_crc32c(data).to_le_bytes())
    }

    /// Flushes and returns the inner writer.
    pub fn into_inner(mut self) -> io::Result<W> {
        self.inner.flush()?;
        Ok(self.inner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_crc_matches_tensorflow() {
        // TensorFlow's crc32c_test: crc32c("123456789") = 0xe3069283 (RFC 3720's check value);
        // masked = rotr(crc, 15) + 0xa282ead8, computed by hand.
        assert_eq!(crc32c::crc32c(b"123456789"), 0xe306_9283);
        assert_eq!(
            masked_crc32c(b"123456789"),
            0xe306_9283u32.rotate_right(15).wrapping_add(0xa282_ead8)
        );
    }

    fn framed(payloads: &[&[u8]]) -> Vec<u8> {
        let mut w = RecordWriter::new(Vec::new());
        for p in payloads {
            w.write_record(p).unwrap();
        }
        w.into_inner().unwrap()
    }

    #[test]
    fn round_trip_records_with_offsets() {
        let bytes = framed(&[b"alpha", b"", b"gamma!"]);
        let records: Vec<Record> = RecordReader::new(&bytes[..]).map(Result::unwrap).collect();
        assert_eq!(records.len(), 3);
        assert_eq!(records[1].data, b"");
        assert_eq!(records[2].data, b"gamma!");
        // 16 bytes of framing per record: 5 + 16 = 21, then 0 + 16 = 16.
        assert_eq!(
            [records[0].offset, records[1].offset, records[2].offset],
            [0, 21, 37]
        );
    }

    #[test]
    fn data_crc_mismatch_is_reported_and_skipped() {
        let mut bytes = framed(&[b"alpha", b"beta", b"gamma"]);
        bytes[21 + 12] ^= 0x01; // first data byte of record 1
        let items: Vec<_> = RecordReader::new(&bytes[..]).collect();
        assert_eq!(items.len(), 3);
        let err = items[1].as_ref().unwrap_err();
        assert_eq!((err.index, err.offset), (1, 21));
        assert!(matches!(err.problem, FramingProblem::DataCrc { .. }));
        assert_eq!(items[2].as_ref().unwrap().data, b"gamma");
    }

    #[test]
    fn length_crc_mismatch_resyncs_to_next_record() {
        let mut bytes = framed(&[b"alpha", b"beta", b"gamma"]);
        bytes[21] ^= 0x40; // length of record 1
        let items: Vec<_> = RecordReader::new(&bytes[..]).collect();
        assert_eq!(items.len(), 3, "{items:?}");
        let err = items[1].as_ref().unwrap_err();
        assert!(matches!(err.problem, FramingProblem::LengthCrc { .. }));
        let next = items[2].as_ref().unwrap();
        assert_eq!(
            (next.offset, next.data.as_slice()),
            (21 + 20, &b"gamma"[..])
        );
    }

    #[test]
    fn truncation_in_each_part_is_reported() {
        let bytes = framed(&[b"alpha"]);
        for (cut, part) in [(5, "length header"), (14, "data"), (19, "data CRC")] {
            let items: Vec<_> = RecordReader::new(&bytes[..cut]).collect();
            assert_eq!(items.len(), 1);
            match &items[0].as_ref().unwrap_err().problem {
                FramingProblem::Truncated { part: p, .. } => assert_eq!(*p, part),
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn huge_length_with_matching_crc_is_refused_without_allocating() {
        let length = (1u64 << 40).to_le_bytes();
        let mut bytes = length.to_vec();
        bytes.extend(masked_crc32c(&length).to_le_bytes());
        let items: Vec<_> = RecordReader::new(&bytes[..]).collect();
        assert!(matches!(
            items[0].as_ref().unwrap_err().problem,
            FramingProblem::TooLong { .. }
        ));
    }
}
