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
    load_in_pieces(path, generator, count, READ_PIECE_BYTES)
}

/// Bytes of entries read, checked and decoded at once on one thread: the file is tens of MB,
/// and a piece at a time keeps it out of memory as a whole (and its reads in the cache).
const READ_PIECE_BYTES: usize = 4 << 20;

/// [`load`], the entries read in runs of about `piece_bytes` bytes (at least one entry each),
/// each run read, its CRC taken and decoded on one thread into a buffer that thread reuses; the
/// CRCs combined in file order are the payload's.
fn load_in_pieces(
    path: &Path,
    generator: &Generator,
    count: u64,
    piece_bytes: usize,
) -> Option<Vec<Entry>> {
    use std::os::unix::fs::FileExt as _;
    let file = std::fs::File::open(path).ok()?;
    let mut header = [0u8; HEADER_LEN];
    file.read_exact_at(&mut header, 0).ok()?;
    let mut r = Reader(&header);
    let fields_match = r.take(8)? == MAGIC
        && r.u32()? == FORMAT_VERSION
        && r.u32()? == GENERATOR_VERSION
        && r.u64()? == generator.config().seed
        && r.u64()? == count;
    let payload_len = r.u64()?;
    let crc = r.u32()?;
    let file_len = file.metadata().ok()?.len();
    if !fields_match || file_len.checked_sub(HEADER_LEN as u64)? != payload_len {
        return None;
    }
    let n = usize::try_from(count).ok()?;
    let table_len = n.checked_mul(8)?.checked_add(8)?;
    let mut table = vec![0u8; table_len];
    file.read_exact_at(&mut table, HEADER_LEN as u64).ok()?;
    let offsets: Vec<usize> = table
        .chunks_exact(8)
        .map(|c| usize::try_from(u64::from_le_bytes(c.try_into().expect("8 bytes"))).ok())
        .collect::<Option<_>>()?;
    let data_start = (HEADER_LEN + table_len) as u64;
    let data_len = usize::try_from(payload_len).ok()?.checked_sub(table_len)?;
    if offsets[0] != 0 || offsets[n] != data_len || offsets.windows(2).any(|w| w[0] > w[1]) {
        return None;
    }
    let read = |a: usize, b: usize, buf: &mut Vec<u8>| {
        buf.resize(b - a, 0);
        file.read_exact_at(buf, data_start + a as u64).ok()
    };
    let mut fresh_bytes = Vec::new();
    for k in 0..FINGERPRINT_SAMPLES.min(count) {
        let i = usize::try_from(k * (count - 1) / (FINGERPRINT_SAMPLES - 1).max(1)).ok()?;
        read(offsets[i], offsets[i + 1], &mut fresh_bytes)?;
        if fresh_bytes != encode_entry(&CasePair::of(&generator.scenario(i as u64))) {
            return None;
        }
    }
    let pieces: Vec<(u32, usize, Vec<Entry>)> = entry_runs(&offsets, piece_bytes)
        .into_par_iter()
        .map_init(Vec::new, |buf, (lo, hi)| {
            let (a, b) = (offsets[lo], offsets[hi]);
            read(a, b, buf)?;
            let entries = (lo..hi)
                .map(|i| {
                    let mut r = Reader(&buf[offsets[i] - a..offsets[i + 1] - a]);
                    let entry = decode_entry(&mut r)?;
                    r.0.is_empty().then_some(entry)
                })
                .collect::<Option<Vec<_>>>()?;
            Some((crc32c::crc32c(buf), b - a, entries))
        })
        .collect::<Option<_>>()?;
    let whole = pieces
        .iter()
        .fold(crc32c::crc32c(&table), |crc, (piece, len, _)| {
            crc32c::crc32c_combine(crc, *piece, *len)
        });
    (whole == crc).then(|| {
        pieces
            .into_par_iter()
            .flat_map_iter(|(_, _, entries)| entries)
            .collect()
    })
}

/// Runs `(first, past_last)` of the entries at `offsets` (one more than there are entries: each
/// entry's start, then the end) that cover them all in order, each about `piece_bytes` long and
/// at least one entry.
fn entry_runs(offsets: &[usize], piece_bytes: usize) -> Vec<(usize, usize)> {
    let n = offsets.len() - 1;
    let mut runs = Vec::new();
    let mut lo = 0;
    while lo < n {
        let mut hi = lo + 1;
        while hi < n && offsets[hi + 1] - offsets[lo] <= piece_bytes {
            hi += 1;
        }
        runs.push((lo, hi));
        lo = hi;
    }
    runs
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

    /// Generator 11's first 20 pairs, stored in `dir`: the generator, the pairs and the file.
    fn stored(dir: &Path) -> (Generator, Vec<Entry>, PathBuf) {
        let g = generator(11);
        let set = entries(&g, 20);
        let path = cache_file(dir, 11, 20);
        store(&path, 11, &set).unwrap();
        (g, set, path)
    }

    #[test]
    fn a_stored_set_loads_back_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let (g, set, path) = stored(dir.path());
        assert_eq!(load(&path, &g, 20).unwrap(), set);
        // Another seed or count never reads it.
        assert_eq!(load(&path, &generator(12), 20), None);
        assert_eq!(load(&path, &g, 19), None);
        assert_eq!(load(&dir.path().join("absent.bin"), &g, 20), None);
    }

    #[test]
    fn a_set_read_in_many_pieces_loads_back_exactly_and_any_damaged_piece_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let (g, set, path) = stored(dir.path());
        // Pieces of one to three entries (each a few kB), and one piece of everything.
        for piece_bytes in [1, 6_000, 1 << 30] {
            assert_eq!(load_in_pieces(&path, &g, 20, piece_bytes).unwrap(), set);
        }
        let good = std::fs::read(&path).unwrap();
        for at in [
            HEADER_LEN + 3,
            good.len() / 3,
            good.len() / 2,
            good.len() - 1,
        ] {
            let mut bad = good.clone();
            bad[at] ^= 0x10;
            std::fs::write(&path, &bad).unwrap();
            assert_eq!(load_in_pieces(&path, &g, 20, 6_000), None, "byte {at}");
        }
    }

    #[test]
    fn damaged_or_stale_files_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let (g, _, path) = stored(dir.path());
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
