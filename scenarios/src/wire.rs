//! The protobuf wire format, read by hand: varints, field keys, length-delimited payloads and
//! skipping what a reader does not need (the encoding: protobuf.dev/programming-guides/encoding),
//! with prost's limits (a varint's tenth byte at most 1, keys within 32 bits).
//! [`scenario_id`] reads a `Scenario` record's id without decoding the rest, so a shard can
//! pass over the records of the others.

/// A field's wire type (the key's low 3 bits).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum WireType {
    /// 0: a varint.
    Varint,
    /// 1: 8 bytes.
    Fixed64,
    /// 2: a varint length, then that many bytes.
    Len,
    /// 3: the start of a group (deprecated; skipped as prost skips it).
    StartGroup,
    /// 4: the end of a group.
    EndGroup,
    /// 5: 4 bytes.
    Fixed32,
}

/// Why bytes are not well-formed protobuf.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum WireProblem {
    /// A varint runs past the end, or past 64 bits.
    Varint,
    /// A key above 32 bits, with wire type 6 or 7, or with field number 0.
    Key,
    /// A payload runs past the end of its message.
    Truncated,
    /// A known field with another wire type than its type has.
    WrongType(u32),
    /// A group's end without its start, or with another field number.
    Group,
    /// A packed run whose length is not a multiple of its values' size.
    Packed,
    /// A string that is not UTF-8.
    Utf8,
}

impl std::fmt::Display for WireProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WireProblem::Varint => write!(f, "a varint runs past its end or 64 bits"),
            WireProblem::Key => write!(f, "an invalid field key"),
            WireProblem::Truncated => write!(f, "a field runs past the end of its message"),
            WireProblem::WrongType(field) => write!(f, "field {field} has the wrong wire type"),
            WireProblem::Group => write!(f, "an unmatched group end"),
            WireProblem::Packed => write!(f, "a packed field of a partial value"),
            WireProblem::Utf8 => write!(f, "a string that is not UTF-8"),
        }
    }
}

/// A [`WireProblem`] at a byte offset of the record.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct WireError {
    /// What is wrong.
    pub problem: WireProblem,
    /// Where, bytes from the record's start.
    pub offset: usize,
}

/// What a wire read gives.
pub(crate) type WireResult<T> = Result<T, WireError>;

/// A cursor over one message's bytes, which knows where they sit in the record.
#[derive(Clone)]
pub(crate) struct Wire<'a> {
    bytes: &'a [u8],
    at: usize,
    /// Offset of `bytes` in the record.
    base: usize,
}

impl<'a> Wire<'a> {
    /// A cursor at the start of a record.
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Self {
            bytes,
            at: 0,
            base: 0,
        }
    }

    /// Whether every byte was read.
    #[inline]
    pub(crate) fn done(&self) -> bool {
        self.at >= self.bytes.len()
    }

    /// Bytes not read yet.
    #[inline]
    pub(crate) fn remaining(&self) -> usize {
        self.bytes.len() - self.at
    }

    /// The bytes not read yet.
    #[inline]
    pub(crate) fn rest(&self) -> &'a [u8] {
        &self.bytes[self.at..]
    }

    /// Passes over `n` bytes the caller has seen are there.
    #[inline]
    pub(crate) fn advance(&mut self, n: usize) {
        debug_assert!(n <= self.remaining());
        self.at += n;
    }

    /// `problem` here.
    pub(crate) fn error(&self, problem: WireProblem) -> WireError {
        WireError {
            problem,
            offset: self.base + self.at,
        }
    }

    /// The next varint, as prost reads it: at most 10 bytes, the tenth at most 1.
    #[inline(always)]
    pub(crate) fn varint(&mut self) -> WireResult<u64> {
        // The common cases first: one byte (keys, small values, a state's length), two bytes
        // (a map point's or lane's length, most ids).
        match self.rest() {
            [low, ..] if *low < 0x80 => {
                self.at += 1;
                Ok(u64::from(*low))
            }
            [low, high, ..] if *high < 0x80 => {
                self.at += 2;
                Ok(u64::from(low & 0x7f) | u64::from(*high) << 7)
            }
            _ => self.long_varint(),
        }
    }

    /// A varint of three bytes or more, or one that runs past the end.
    #[inline(never)]
    fn long_varint(&mut self) -> WireResult<u64> {
        let start = self.at;
        let mut value = 0u64;
        for shift in 0..10 {
            let Some(&byte) = self.bytes.get(self.at) else {
                self.at = start;
                return Err(self.error(WireProblem::Varint));
            };
            self.at += 1;
            if shift == 9 && byte > 1 {
                self.at = start;
                return Err(self.error(WireProblem::Varint));
            }
            value |= u64::from(byte & 0x7f) << (7 * shift);
            if byte < 0x80 {
                return Ok(value);
            }
        }
        self.at = start;
        Err(self.error(WireProblem::Varint))
    }

    /// The next field key: its number and wire type.
    #[inline]
    pub(crate) fn key(&mut self) -> WireResult<(u32, WireType)> {
        let start = self.at;
        let key = self.varint()?;
        let bad = |wire: &mut Self| {
            wire.at = start;
            Err(wire.error(WireProblem::Key))
        };
        if key > u64::from(u32::MAX) || key >> 3 == 0 {
            return bad(self);
        }
        let wire = match key & 7 {
            0 => WireType::Varint,
            1 => WireType::Fixed64,
            2 => WireType::Len,
            3 => WireType::StartGroup,
            4 => WireType::EndGroup,
            5 => WireType::Fixed32,
            _ => return bad(self),
        };
        Ok(((key >> 3) as u32, wire))
    }

    /// The next `n` bytes.
    #[inline]
    pub(crate) fn take(&mut self, n: usize) -> WireResult<&'a [u8]> {
        match self.at.checked_add(n) {
            Some(end) if end <= self.bytes.len() => {
                let bytes = &self.bytes[self.at..end];
                self.at = end;
                Ok(bytes)
            }
            _ => Err(self.error(WireProblem::Truncated)),
        }
    }

    /// A length-delimited payload's bytes.
    #[inline]
    pub(crate) fn len_delimited(&mut self) -> WireResult<&'a [u8]> {
        self.sub().map(|sub| sub.bytes)
    }

    /// A length-delimited payload, as a cursor of its own.
    #[inline]
    pub(crate) fn sub(&mut self) -> WireResult<Wire<'a>> {
        let n = self.varint()?;
        let base = self.base + self.at;
        let bytes = self.take(usize::try_from(n).unwrap_or(usize::MAX))?;
        Ok(Wire { bytes, at: 0, base })
    }

    /// 8 little-endian bytes as a double.
    #[inline]
    pub(crate) fn double(&mut self) -> WireResult<f64> {
        let b = self.take(8)?;
        Ok(f64::from_le_bytes(b.try_into().expect("8 bytes")))
    }

    /// 4 little-endian bytes as a float.
    #[inline]
    pub(crate) fn float(&mut self) -> WireResult<f32> {
        let b = self.take(4)?;
        Ok(f32::from_le_bytes(b.try_into().expect("4 bytes")))
    }

    /// Passes over a field's value of wire type `wire` (field `number`): a group up to its end.
    pub(crate) fn skip(&mut self, number: u32, wire: WireType) -> WireResult<()> {
        match wire {
            WireType::Varint => self.varint().map(drop),
            WireType::Fixed64 => self.take(8).map(drop),
            WireType::Len => self.len_delimited().map(drop),
            WireType::Fixed32 => self.take(4).map(drop),
            WireType::EndGroup => Err(self.error(WireProblem::Group)),
            WireType::StartGroup => loop {
                let (inner, kind) = self.key()?;
                if kind == WireType::EndGroup {
                    if inner != number {
                        return Err(self.error(WireProblem::Group));
                    }
                    return Ok(());
                }
                self.skip(inner, kind)?;
            },
        }
    }

    /// The error for field `number` of wire type `wire` when its type wants another.
    pub(crate) fn wrong(&self, number: u32) -> WireError {
        self.error(WireProblem::WrongType(number))
    }
}

/// The `scenario_id` (field 5) of a `Scenario` record, read by passing over every other
/// top-level field (a few hundred keys for a real record, whatever its size): the last one
/// when it occurs more than once and `""` when it is absent, as a full decode gives it.
/// `None` when the bytes are not well-formed at the top level or the id is not UTF-8: the full
/// decode then says what is wrong.
pub fn scenario_id(record: &[u8]) -> Option<String> {
    const SCENARIO_ID: u32 = 5;
    let mut wire = Wire::new(record);
    let mut id: &[u8] = b"";
    while !wire.done() {
        let (number, kind) = wire.key().ok()?;
        if number == SCENARIO_ID && kind == WireType::Len {
            id = wire.len_delimited().ok()?;
        } else {
            wire.skip(number, kind).ok()?;
        }
    }
    String::from_utf8(id.to_vec()).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proto;
    use prost::Message;

    #[test]
    fn the_id_is_read_without_the_rest_as_prost_reads_it() {
        let mut wire = proto::Scenario {
            scenario_id: Some("abc-1".into()),
            timestamps_seconds: vec![0.0, 0.1],
            current_time_index: Some(1),
            ..Default::default()
        };
        assert_eq!(scenario_id(&wire.encode_to_vec()).as_deref(), Some("abc-1"));
        wire.scenario_id = None;
        assert_eq!(scenario_id(&wire.encode_to_vec()).as_deref(), Some(""));
        // Two ids in one record (concatenated messages merge): the last one, as prost.
        let mut two = proto::Scenario {
            scenario_id: Some("first".into()),
            ..Default::default()
        }
        .encode_to_vec();
        two.extend(
            proto::Scenario {
                scenario_id: Some("second".into()),
                ..Default::default()
            }
            .encode_to_vec(),
        );
        let prost_id = proto::Scenario::decode(two.as_slice()).unwrap().scenario_id;
        assert_eq!(scenario_id(&two), prost_id);
        // Truncated, an unterminated group, a varint past 64 bits: not an id.
        let bytes = wire.encode_to_vec();
        assert_eq!(scenario_id(&bytes[..bytes.len() - 1]), None);
        assert_eq!(scenario_id(&[0x0b]), None);
        assert_eq!(scenario_id(&[0x80; 11]), None);
        // A non-UTF-8 id.
        assert_eq!(scenario_id(&[0x2a, 1, 0xff]), None);
    }
}
