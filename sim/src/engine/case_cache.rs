//! A cache of synthetic case sets in the user's cache folder: the [`CasePair`]s of generator
//! (seed, count), so that a run turns them into its cases ([`CasePair::into_case`]) instead of
//! generating and analysing 50,000 scenarios again.
//!
//! A file is used only when all of these hold, and is rewritten otherwise:
//! - its header names this format, [`GENERATOR_VERSION`], the seed and the count;
//! - the CRC-32C of its payload matches (a torn or damaged file);
//! - [`FINGERPRINT_SAMPLES`] pairs spread over the set, generated afresh, encode to exactly the
//!   bytes the file holds for them (a generator changed without a version bump, another libm).
//!
//! Files are written to a temporary name and renamed into place, so readers never see half a
//! file. The cache is an optimisation only: a folder that cannot be read or written means the
//! set is generated as before.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use scenarios::ObjectType;
use scenarios::case::{CaseAgent, CasePair, EgoChoice, ObjectRelation, SkipReason};
use scenarios::synth::{GENERATOR_VERSION, Generator};

/// Fewest cases a cached set has: smaller sets generate in well under a second, and would only
/// fill the folder.
pub const CACHE_MIN_CASES: u64 = 5_000;
/// Pairs regenerated to check a file against the generator.
pub const FINGERPRINT_SAMPLES: u64 = 8;
/// What a file starts with.
const MAGIC: &[u8; 8] = b"tipsimcp";
/// This file layout.
const FORMAT_VERSION: u32 = 1;
/// Header bytes: magic, format, generator version, seed, count, payload length, CRC-32C.
const HEADER_LEN: usize = 8 + 4 + 4 + 8 + 8 + 8 + 4;

/// One scenario of the set: its pair, or why it has none for any ego.
pub type Entry = Result<CasePair, SkipReason>;

/// The cache folder: `TIPSIM_CACHE_DIR` (empty: no cache), else `$XDG_CACHE_HOME/tipsim`, else
/// `$HOME/.cache/tipsim`; `None` when none is set.
pub fn cache_dir() -> Option<PathBuf> {
    let var = |name| std::env::var_os(name).filter(|v| !v.is_empty());
    if let Some(dir) = std::env::var_os("TIPSIM_CACHE_DIR") {
        return (!dir.is_empty()).then(|| PathBuf::from(dir));
    }
    var("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| var("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .map(|d| d.join("tipsim"))
}

/// The file of generator `seed`'s first `count` procedural pairs (no background) in `dir`.
pub fn cache_file(dir: &Path, seed: u64, count: u64) -> PathBuf {
    dir.join(format!(
        "pairs-f{FORMAT_VERSION}-g{GENERATOR_VERSION}-seed{seed}-n{count}.bin"
    ))
}

/// The entries of `generator`'s first `count` scenarios from `path`, when the file passes every
/// check of the module docs; `None` otherwise.
pub fn load(path: &Path, generator: &Generator, count: u64) -> Option<Vec<Entry>> {
    let (bytes, payload_crc) = read_with_crc(path).ok()?;
    let seed = generator.config().seed;
    let (header, rest) = bytes.split_at_checked(HEADER_LEN)?;
    let mut r = Reader(header);
    let fields_match = r.take(8)? == MAGIC
        && r.u32()? == FORMAT_VERSION
        && r.u32()? == GENERATOR_VERSION
        && r.u64()? == seed
        && r.u64()? == count;
    let payload_len = usize::try_from(r.u64()?).ok()?;
    let crc = r.u32()?;
    if !fields_match || rest.len() != payload_len || payload_crc != crc {
        return None;
    }
    let n = usize::try_from(count).ok()?;
    let table_len = n.checked_mul(8)?.checked_add(8)?;
    let (table, data) = rest.split_at_checked(table_len)?;
    let offsets: Vec<usize> = table
        .chunks_exact(8)
        .map(|c| usize::try_from(u64::from_le_bytes(c.try_into().expect("8 bytes"))).ok())
        .collect::<Option<_>>()?;
    let entry_bytes = |i: usize| {
        let (a, b) = (offsets[i], offsets[i + 1]);
        (a <= b).then(|| data.get(a..b)).flatten()
    };
    for k in 0..FINGERPRINT_SAMPLES.min(count) {
        let i = k * (count - 1) / (FINGERPRINT_SAMPLES - 1).max(1);
        let fresh = CasePair::of(&generator.scenario(i));
        if entry_bytes(usize::try_from(i).ok()?)? != encode_entry(&fresh) {
            return None;
        }
    }
    (0..n)
        .into_par_iter()
        .map(|i| {
            let mut r = Reader(entry_bytes(i)?);
            let entry = decode_entry(&mut r)?;
            r.0.is_empty().then_some(entry)
        })
        .collect()
}

/// Bytes read in parallel per piece of the file: the file is tens of MB, and one thread reads
/// and checks it at about 2 GB/s.
const READ_PIECE_BYTES: usize = 4 << 20;

/// The bytes of the file at `path` and the CRC-32C of those past the header, both made in
/// parallel pieces (the CRCs of the pieces combined in file order: the CRC of the whole).
fn read_with_crc(path: &Path) -> std::io::Result<(Vec<u8>, u32)> {
    use std::os::unix::fs::FileExt as _;
    let file = std::fs::File::open(path)?;
    let len = usize::try_from(file.metadata()?.len()).map_err(std::io::Error::other)?;
    let mut bytes = vec![0u8; len];
    let pieces: Vec<(u32, usize)> = bytes
        .par_chunks_mut(READ_PIECE_BYTES)
        .enumerate()
        .map(|(k, piece)| {
            let start = k * READ_PIECE_BYTES;
            file.read_exact_at(piece, start as u64)?;
            let payload = &piece[HEADER_LEN.saturating_sub(start).min(piece.len())..];
            Ok((crc32c::crc32c(payload), payload.len()))
        })
        .collect::<std::io::Result<_>>()?;
    let crc = pieces
        .into_iter()
        .fold(0, |crc, (piece, n)| crc32c::crc32c_combine(crc, piece, n));
    Ok((bytes, crc))
}

/// Writes `entries` (generator `seed`'s first `entries.len()` scenarios) to `path`, through a
/// temporary file renamed into place.
pub fn store(path: &Path, seed: u64, entries: &[Entry]) -> std::io::Result<()> {
    let encoded: Vec<Vec<u8>> = entries.par_iter().map(encode_entry).collect();
    let mut payload =
        Vec::with_capacity(8 * (entries.len() + 1) + encoded.iter().map(Vec::len).sum::<usize>());
    let mut offset = 0u64;
    payload.extend(offset.to_le_bytes());
    for e in &encoded {
        offset += e.len() as u64;
        payload.extend(offset.to_le_bytes());
    }
    for e in &encoded {
        payload.extend(e);
    }
    let mut file = Vec::with_capacity(HEADER_LEN + payload.len());
    file.extend(MAGIC);
    file.extend(FORMAT_VERSION.to_le_bytes());
    file.extend(GENERATOR_VERSION.to_le_bytes());
    file.extend(seed.to_le_bytes());
    file.extend((entries.len() as u64).to_le_bytes());
    file.extend((payload.len() as u64).to_le_bytes());
    file.extend(crc32c::crc32c(&payload).to_le_bytes());
    file.extend(payload);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, &file)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// Skip reasons by their code in a file.
const SKIPS: [SkipReason; 9] = [
    SkipReason::NoInteractivePair,
    SkipReason::NoVehicle,
    SkipReason::WrongLayout,
    SkipReason::TooFewObservedSteps,
    SkipReason::IncompleteFuture,
    SkipReason::ParkedEgo,
    SkipReason::TooFewAgents,
    SkipReason::RouteTooShort,
    SkipReason::MissingStates,
];
/// Relations by their code in a file.
const RELATIONS: [ObjectRelation; 4] = [
    ObjectRelation::ObjectYields,
    ObjectRelation::ObjectLeads,
    ObjectRelation::Following,
    ObjectRelation::None,
];
/// Ego choices by their code in a file.
const CHOICES: [EgoChoice; 3] = [EgoChoice::Coin, EgoChoice::First, EgoChoice::Second];

fn code_of<T: PartialEq>(table: &[T], value: &T) -> u8 {
    let i = table.iter().position(|t| t == value);
    u8::try_from(i.expect("every value is in its table")).expect("tables are short")
}

fn encode_entry(entry: &Entry) -> Vec<u8> {
    let mut w = Vec::with_capacity(2400);
    match entry {
        Err(reason) => {
            w.push(0);
            w.push(code_of(&SKIPS, reason));
        }
        Ok(p) => {
            w.push(1);
            put_len(&mut w, p.id.len());
            w.extend(p.id.as_bytes());
            w.extend(p.step_s.to_le_bytes());
            put_len(&mut w, p.current);
            w.extend(p.origin_m[0].to_le_bytes());
            w.extend(p.origin_m[1].to_le_bytes());
            w.push(code_of(&CHOICES, &p.choice));
            for outcome in &p.outcome {
                match outcome {
                    None => w.push(0),
                    Some(Ok(relation)) => w.extend([1, code_of(&RELATIONS, relation)]),
                    Some(Err(reason)) => w.extend([2, code_of(&SKIPS, reason)]),
                }
            }
            for a in &p.agents {
                put_agent(&mut w, a);
            }
            put_len(&mut w, p.others.len());
            for a in &p.others {
                put_agent(&mut w, a);
            }
            for d in p.others_distance_m.iter().flatten() {
                w.extend(d.to_le_bytes());
            }
        }
    }
    w
}

fn put_len(w: &mut Vec<u8>, n: usize) {
    w.extend(u32::try_from(n).expect("lengths fit in u32").to_le_bytes());
}

fn put_agent(w: &mut Vec<u8>, a: &CaseAgent) {
    put_len(w, a.track_index);
    w.extend(a.track_id.to_le_bytes());
    w.extend(a.object_type.code().to_le_bytes());
    w.extend(a.length_m.to_le_bytes());
    w.extend(a.width_m.to_le_bytes());
    put_len(w, a.xy_m.len());
    for p in &a.xy_m {
        w.extend(p[0].to_le_bytes());
        w.extend(p[1].to_le_bytes());
    }
    put_len(w, a.heading_rad.len());
    for h in &a.heading_rad {
        w.extend(h.to_le_bytes());
    }
    put_len(w, a.valid.len());
    w.extend(a.valid.iter().map(|&v| u8::from(v)));
}

/// Bytes read from the front; every read is `None` past the end.
struct Reader<'a>(&'a [u8]);

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let (head, rest) = self.0.split_at_checked(n)?;
        self.0 = rest;
        Some(head)
    }
    fn array<const N: usize>(&mut self) -> Option<[u8; N]> {
        self.take(N)?.try_into().ok()
    }
    fn u8(&mut self) -> Option<u8> {
        Some(self.array::<1>()?[0])
    }
    fn u32(&mut self) -> Option<u32> {
        self.array().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Option<u64> {
        self.array().map(u64::from_le_bytes)
    }
    fn len(&mut self) -> Option<usize> {
        usize::try_from(self.u32()?).ok()
    }
    fn f32(&mut self) -> Option<f32> {
        self.array().map(f32::from_le_bytes)
    }
    fn f64(&mut self) -> Option<f64> {
        self.array().map(f64::from_le_bytes)
    }
    /// A length-prefixed list of items of `width` f32s each, as chunks of `4 * width` bytes
    /// (an exact-size iterator: the caller's vector is allocated once).
    fn floats(&mut self, width: usize) -> Option<std::slice::ChunksExact<'a, u8>> {
        let n = self.len()?;
        Some(
            self.take(n.checked_mul(4 * width)?)?
                .chunks_exact(4 * width),
        )
    }
    fn code<T: Copy>(&mut self, table: &[T]) -> Option<T> {
        table.get(usize::from(self.u8()?)).copied()
    }
}

/// The f32 of 4 little-endian bytes.
fn le_f32(b: &[u8]) -> f32 {
    f32::from_le_bytes(b.try_into().expect("4 bytes"))
}

fn decode_entry(r: &mut Reader<'_>) -> Option<Entry> {
    if r.u8()? == 0 {
        return Some(Err(r.code(&SKIPS)?));
    }
    let id_len = r.len()?;
    let id = String::from_utf8(r.take(id_len)?.to_vec()).ok()?;
    let step_s = r.f32()?;
    let current = r.len()?;
    let origin_m = [r.f64()?, r.f64()?];
    let choice = r.code(&CHOICES)?;
    let mut outcome = [None, None];
    for slot in &mut outcome {
        *slot = match r.u8()? {
            0 => None,
            1 => Some(Ok(r.code(&RELATIONS)?)),
            2 => Some(Err(r.code(&SKIPS)?)),
            _ => return None,
        };
    }
    let agents = [agent(r)?, agent(r)?];
    let n = r.len()?;
    let others = (0..n).map(|_| agent(r)).collect::<Option<Vec<_>>>()?;
    let mut distance = || (0..n).map(|_| r.f64()).collect::<Option<Vec<_>>>();
    let others_distance_m = [distance()?, distance()?];
    Some(Ok(CasePair {
        id,
        step_s,
        current,
        origin_m,
        agents,
        choice,
        outcome,
        others,
        others_distance_m,
    }))
}

fn agent(r: &mut Reader<'_>) -> Option<CaseAgent> {
    let track_index = r.len()?;
    let track_id = i32::from_le_bytes(r.array()?);
    let object_type = ObjectType::from_code(i32::from_le_bytes(r.array()?))?;
    let length_m = r.f32()?;
    let width_m = r.f32()?;
    let xy_m = r
        .floats(2)?
        .map(|c| [le_f32(&c[..4]), le_f32(&c[4..])])
        .collect();
    let heading_rad = r.floats(1)?.map(le_f32).collect();
    let n = r.len()?;
    let flags = r.take(n)?;
    if flags.iter().any(|&b| b > 1) {
        return None;
    }
    let valid = flags.iter().map(|&b| b == 1).collect();
    Some(CaseAgent {
        track_index,
        track_id,
        object_type,
        length_m,
        width_m,
        xy_m,
        heading_rad,
        valid,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenarios::synth::{GenerateConfig, MapSource};

    fn generator(seed: u64) -> Generator {
        let config = GenerateConfig {
            seed,
            maps: MapSource::Procedural,
            background_agents: 0,
        };
        Generator::new(config, &[]).unwrap()
    }

    fn entries(g: &Generator, count: u64) -> Vec<Entry> {
        (0..count).map(|i| CasePair::of(&g.scenario(i))).collect()
    }

    #[test]
    fn a_stored_set_loads_back_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let g = generator(11);
        let set = entries(&g, 20);
        let path = cache_file(dir.path(), 11, 20);
        store(&path, 11, &set).unwrap();
        assert_eq!(load(&path, &g, 20).unwrap(), set);
        // Another seed or count never reads it.
        assert_eq!(load(&path, &generator(12), 20), None);
        assert_eq!(load(&path, &g, 19), None);
        assert_eq!(load(&dir.path().join("absent.bin"), &g, 20), None);
    }

    #[test]
    fn files_of_several_pieces_read_back_with_the_crc_of_their_payload() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pieces.bin");
        for len in [0, HEADER_LEN - 1, HEADER_LEN, 2 * READ_PIECE_BYTES + 12_345] {
            let bytes: Vec<u8> = (0..len).map(|i| (i * 7919 % 251) as u8).collect();
            std::fs::write(&path, &bytes).unwrap();
            let (read, crc) = read_with_crc(&path).unwrap();
            assert!(read == bytes, "{len} bytes");
            let payload = bytes.get(HEADER_LEN..).unwrap_or_default();
            assert_eq!(crc, crc32c::crc32c(payload), "{len} bytes");
        }
    }

    #[test]
    fn damaged_or_stale_files_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let g = generator(11);
        let set = entries(&g, 20);
        let path = cache_file(dir.path(), 11, 20);
        store(&path, 11, &set).unwrap();
        let good = std::fs::read(&path).unwrap();
        // One flipped bit in the payload: the CRC catches it.
        let mut bad = good.clone();
        let last = bad.len() - 1;
        bad[last] ^= 1;
        std::fs::write(&path, &bad).unwrap();
        assert_eq!(load(&path, &g, 20), None);
        // Cut short.
        std::fs::write(&path, &good[..good.len() - 10]).unwrap();
        assert_eq!(load(&path, &g, 20), None);
        // A consistent file of other pairs (as a changed generator would leave under the same
        // version): the regenerated samples differ from what it holds.
        let other = entries(&generator(13), 20);
        store(&path, 11, &other).unwrap();
        assert_eq!(load(&path, &g, 20), None);
    }
}
