//! Pool files: a resumable parallel writer and a memory-mapped reader (docs/formats.md).
//!
//! # Resume rule
//! [`build_pool`] on a path that already exists reads its header and refuses to continue unless
//! every header field equals the one this command would write (model, preset values, grid, seed,
//! generator version). It then cuts a torn last record (a file length that is not
//! header + whole records), checks the last batch against the generator (cutting from the first
//! record that differs) and every earlier record by its checksum (writing a failing one again
//! from the generator, in place), and continues with the next record index. A record whose
//! checksum holds is trusted. Since record i depends on
//! (seed, i) only, the finished file is byte-identical to an uninterrupted run. Records are
//! written in index order in batches of whole chunks; the file is flushed and fsynced after each
//! batch, so a crash loses at most the batch in flight.

use super::format::{
    check_rules, new_header, FileKind, FormatError, Header, ReadRules, Record, HEADER_LEN,
    RECORD_LEN,
};
use super::generator::Generator;
use crate::input::{self, Limit};
use crate::model::ModelKind;
use crate::with_model;
use indicatif::ProgressBar;
use memmap2::Mmap;
use rayon::prelude::*;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;
use veer_core::dynamics::Dynamics;
use veer_core::preset::RiskProfile;
use veer_core::risk::Grid;
use veer_core::scenario_file::FileError;

/// Records generated per chunk (one rayon task).
pub const CHUNK: u64 = 1024;

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> FormatError + '_ {
    move |error| FormatError::Io {
        path: path.to_path_buf(),
        error,
    }
}

/// What `pool build` should produce.
#[derive(Debug, Clone)]
pub struct BuildOptions {
    /// The dynamics model.
    pub model: ModelKind,
    /// The risk profile (placement and CR; default `authors`).
    pub profile: RiskProfile,
    /// Number of records the finished file holds.
    pub size: u64,
    /// The seed.
    pub seed: u64,
    /// The CR grid (11 × 11 by default).
    pub grid: Grid,
    /// Worker threads (None: rayon's default, one per core).
    pub threads: Option<usize>,
    /// Show an indicatif progress bar on stderr.
    pub progress: bool,
    /// Stop after writing this many records in this run (tests: an interruption at a batch
    /// boundary). None: run to `size`.
    pub stop_after: Option<u64>,
}

impl BuildOptions {
    /// Options for `size` records of `model` with `seed`, the default profile and grid, all
    /// cores, no bar.
    pub fn new(model: ModelKind, size: u64, seed: u64) -> Self {
        BuildOptions {
            model,
            profile: RiskProfile::default(),
            size,
            seed,
            grid: Grid::default(),
            threads: None,
            progress: false,
            stop_after: None,
        }
    }

    /// The header this build writes.
    pub fn header(&self) -> Header {
        new_header(
            FileKind::Pool,
            self.model,
            self.profile,
            self.grid,
            self.seed,
            0,
        )
    }
}

/// What a build did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuildReport {
    /// Records already in the file when the build started (after cutting a torn record).
    pub resumed_from: u64,
    /// Bytes of a torn last record that were cut.
    pub torn_bytes: u64,
    /// Records written again: whole records at the end that did not hold what the generator
    /// gives for their index (zero-filled by a crash between a file extension and its data,
    /// say), and earlier records whose checksum failed (a zeroed sector mid-file).
    pub repaired: u64,
    /// Records written by this run.
    pub written: u64,
    /// Records in the file now.
    pub total: u64,
    /// Wall time of the generation, s.
    pub seconds: f64,
}

impl BuildReport {
    /// Scenarios per second of this run.
    pub fn rate(&self) -> f64 {
        if self.seconds > 0.0 {
            self.written as f64 / self.seconds
        } else {
            0.0
        }
    }
}

/// Opens or creates `path` for `want`, checking an existing header and cutting a torn record.
/// Returns the file positioned at its end, the number of whole records and the bytes cut.
fn open_for_append(path: &Path, want: &Header) -> Result<(File, u64, u64), FormatError> {
    let expected = want.to_bytes();
    // A pool is extended and cut in place: only a regular file (or a new one) can be. Checked
    // before the open, which would block on a FIFO.
    if let Ok(meta) = std::fs::metadata(path) {
        if !meta.is_file() {
            let why = format!(
                "is {}: a pool is built into a regular file, which `pool build` extends and \
                 resumes in place",
                input::kind_of(&meta)
            );
            let error = std::io::Error::new(std::io::ErrorKind::InvalidInput, why);
            return Err(io(path)(error));
        }
    }
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(io(path))?;
    let len = file.metadata().map_err(io(path))?.len();
    if len < HEADER_LEN as u64 {
        let mut head = Vec::new();
        file.read_to_end(&mut head).map_err(io(path))?;
        if head[..] != expected[..head.len()] {
            // Not a torn header of this very build: a foreign or damaged file.
            return Err(Header::decode(&head)
                .err()
                .map(FormatError::from)
                .unwrap_or(FormatError::File(FileError::TruncatedHeader {
                    len: len as usize,
                })));
        }
        file.set_len(0).map_err(io(path))?;
        file.seek(SeekFrom::Start(0)).map_err(io(path))?;
        file.write_all(&expected).map_err(io(path))?;
        file.sync_all().map_err(io(path))?;
        return Ok((file, 0, 0));
    }
    let mut head = [0u8; HEADER_LEN];
    file.read_exact(&mut head).map_err(io(path))?;
    let found = Header::decode(&head)?;
    if let Some(diff) = found.first_difference(want) {
        return Err(FormatError::HeaderMismatch {
            path: path.to_path_buf(),
            diff,
        });
    }
    let body = len - HEADER_LEN as u64;
    let records = body / RECORD_LEN as u64;
    let torn = body % RECORD_LEN as u64;
    let end = HEADER_LEN as u64 + records * RECORD_LEN as u64;
    if torn != 0 {
        file.set_len(end).map_err(io(path))?;
        file.sync_all().map_err(io(path))?;
    }
    file.seek(SeekFrom::Start(end)).map_err(io(path))?;
    Ok((file, records, torn))
}

/// Builds (or resumes) the pool at `path` (module docs: the resume rule).
pub fn build_pool(path: &Path, opts: &BuildOptions) -> Result<BuildReport, FormatError> {
    with_model!(opts.model, opts.profile, |m| build_with(m, path, opts))
}

fn build_with<D: Dynamics + Sync>(
    model: D,
    path: &Path,
    opts: &BuildOptions,
) -> Result<BuildReport, FormatError> {
    let want = opts.header();
    want.check()?;
    // One writer per pool (crate::lock): `POOL.lock` beside it, held to the end of the build.
    let mut lock_path = path.as_os_str().to_owned();
    lock_path.push(".lock");
    let _lock =
        crate::lock::Lock::acquire(Path::new(&lock_path), format!("pool {}", path.display()))
            .map_err(|e| FormatError::Io {
                path: path.to_path_buf(),
                error: std::io::Error::other(e.to_string()),
            })?;
    let (mut file, have, torn) = open_for_append(path, &want)?;
    let generator = Generator::new(model, opts.grid, opts.seed);
    let target = match opts.stop_after {
        Some(n) => opts.size.min(have.saturating_add(n)),
        None => opts.size,
    };
    let threads = opts
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let workers = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| FormatError::Io {
            path: path.to_path_buf(),
            error: std::io::Error::other(e),
        })?;
    let bar = if opts.progress {
        let bar = ProgressBar::new(opts.size);
        bar.set_style(crate::progress::style(
            "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} ({rate} scenarios/s, ETA {eta})",
        ));
        bar.set_position(have);
        bar.reset_eta();
        bar
    } else {
        ProgressBar::hidden()
    };
    let start = Instant::now();
    let batch = CHUNK * 8 * threads as u64;
    // The last batch before a crash may be on disk only in part (whole records of zeros, say):
    // records are a pure function of (seed, i), so it is checked against the generator and cut
    // from the first record that differs.
    let good = first_bad_record(
        &mut file,
        path,
        &generator,
        &workers,
        have.saturating_sub(batch),
        have,
    )?;
    if good < have {
        let end = HEADER_LEN as u64 + good * RECORD_LEN as u64;
        file.set_len(end).map_err(io(path))?;
        file.sync_all().map_err(io(path))?;
    }
    // Every earlier record is checked by its checksum (reading 5·10⁶ records takes about a
    // second): one that fails (a sector zeroed mid-file, an edit) is written again from the
    // generator, in place.
    let rewritten = rewrite_bad_checksums(&mut file, path, &want, &generator, &workers, good)?;
    file.seek(SeekFrom::Start(
        HEADER_LEN as u64 + good * RECORD_LEN as u64,
    ))
    .map_err(io(path))?;
    let (repaired, have) = (have - good + rewritten, good);
    let mut next = have;
    while next < target {
        let end = target.min(next + batch);
        let chunks: Vec<(u64, u64)> = (next..end)
            .step_by(CHUNK as usize)
            .map(|a| (a, end.min(a + CHUNK)))
            .collect();
        let bufs: Vec<Vec<u8>> = workers.install(|| {
            chunks
                .par_iter()
                .map(|&(a, b)| {
                    let mut buf = Vec::with_capacity(((b - a) as usize) * RECORD_LEN);
                    for i in a..b {
                        buf.extend_from_slice(&generator.record(i).to_bytes());
                    }
                    buf
                })
                .collect()
        });
        for buf in &bufs {
            file.write_all(buf).map_err(io(path))?;
        }
        file.flush().map_err(io(path))?;
        file.sync_data().map_err(io(path))?;
        bar.set_position(end);
        next = end;
    }
    bar.finish_and_clear();
    Ok(BuildReport {
        resumed_from: have,
        torn_bytes: torn,
        repaired,
        written: next - have,
        total: next.max(have),
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Records `0..n` of `file` whose checksum (or any other field check of
/// `Record::from_bytes`) fails are written again from the generator, in place; returns how many.
/// Leaves the file position anywhere.
fn rewrite_bad_checksums<D: Dynamics + Sync>(
    file: &mut File,
    path: &Path,
    header: &Header,
    generator: &Generator<D>,
    workers: &rayon::ThreadPool,
    n: u64,
) -> Result<u64, FormatError> {
    const CHUNK_RECORDS: u64 = 1 << 16;
    let mut rewritten = 0;
    let mut buf = Vec::new();
    let mut lo = 0;
    while lo < n {
        let hi = n.min(lo + CHUNK_RECORDS);
        buf.resize(((hi - lo) as usize) * RECORD_LEN, 0);
        file.seek(SeekFrom::Start(HEADER_LEN as u64 + lo * RECORD_LEN as u64))
            .map_err(io(path))?;
        file.read_exact(&mut buf).map_err(io(path))?;
        let bad: Vec<u64> = workers.install(|| {
            buf.par_chunks(RECORD_LEN)
                .enumerate()
                .filter(|(k, b)| Record::from_bytes(b, lo + *k as u64, header).is_err())
                .map(|(k, _)| lo + k as u64)
                .collect()
        });
        for &i in &bad {
            file.seek(SeekFrom::Start(HEADER_LEN as u64 + i * RECORD_LEN as u64))
                .map_err(io(path))?;
            file.write_all(&generator.record(i).to_bytes())
                .map_err(io(path))?;
        }
        if !bad.is_empty() {
            file.sync_data().map_err(io(path))?;
        }
        rewritten += bad.len() as u64;
        lo = hi;
    }
    Ok(rewritten)
}

/// The first index in `lo..hi` whose record in `file` differs from the generator's (`hi` if none).
/// Leaves the file position anywhere.
fn first_bad_record<D: Dynamics + Sync>(
    file: &mut File,
    path: &Path,
    generator: &Generator<D>,
    workers: &rayon::ThreadPool,
    lo: u64,
    hi: u64,
) -> Result<u64, FormatError> {
    if lo >= hi {
        return Ok(hi);
    }
    let mut stored = vec![0u8; ((hi - lo) as usize) * RECORD_LEN];
    file.seek(SeekFrom::Start(HEADER_LEN as u64 + lo * RECORD_LEN as u64))
        .map_err(io(path))?;
    file.read_exact(&mut stored).map_err(io(path))?;
    let bad = workers.install(|| {
        stored
            .par_chunks(RECORD_LEN)
            .enumerate()
            .find_first(|(k, b)| generator.record(lo + *k as u64).to_bytes()[..] != b[..])
            .map(|(k, _)| k as u64)
    });
    Ok(bad.map_or(hi, |k| lo + k))
}

/// A memory-mapped scenario file (a pool or a validation set), checked on open.
#[derive(Debug)]
pub struct ScenarioFile {
    path: PathBuf,
    header: Header,
    map: Mmap,
    count: u64,
}

/// A pool is a [`ScenarioFile`] of kind [`FileKind::Pool`].
pub type Pool = ScenarioFile;

impl ScenarioFile {
    /// Opens and checks a file: header (magic, version, CRC, model, record size), whole records
    /// only (a torn last record is [`FormatError::TornRecord`]) and the declared count.
    pub fn open(path: &Path) -> Result<Self, FormatError> {
        // A scenario file is memory-mapped: anything but a regular file is refused by name
        // before it is opened (a FIFO would block the open, mmap would say "No such device").
        input::check(path, Limit::SCENARIOS).map_err(io(path))?;
        let file = File::open(path).map_err(io(path))?;
        // SAFETY: the map is read-only; veer's files are replaced by rename, never rewritten in
        // place while read, except by a resuming `pool build`, which only appends or cuts a torn
        // tail beyond the whole records this map covers.
        #[allow(unsafe_code)]
        let map = unsafe { Mmap::map(&file) }.map_err(io(path))?;
        let (header, count) = check_layout(&map).map_err(|e| e.in_file("scenario file", path))?;
        Ok(ScenarioFile {
            path: path.to_path_buf(),
            header,
            map,
            count,
        })
    }

    /// Opens a file and checks its kind, model, risk profile and preset values
    /// ([`check_rules`]; a `RiskProfile` is the strict rules).
    pub fn open_expecting(
        path: &Path,
        kind: Option<FileKind>,
        model: Option<ModelKind>,
        rules: impl Into<ReadRules>,
    ) -> Result<Self, FormatError> {
        let f = Self::open(path)?;
        let named = |e: FormatError| e.in_file(f.header.kind.name(), path);
        if let Some(k) = kind {
            if f.header.kind != k {
                return Err(named(FormatError::WrongKind {
                    expected: k,
                    found: f.header.kind,
                }));
            }
        }
        if let Some(m) = model {
            if f.header.model != m {
                return Err(named(FormatError::ModelMismatch {
                    expected: m,
                    found: f.header.model,
                }));
            }
        }
        check_rules(&f.header, rules.into()).map_err(named)?;
        Ok(f)
    }

    /// The path it was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// Number of records.
    pub fn len(&self) -> u64 {
        self.count
    }

    /// Whether there are no records.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The raw bytes of record `i`.
    pub fn record_bytes(&self, i: u64) -> Option<&[u8]> {
        if i >= self.count {
            return None;
        }
        self.header
            .record_bytes(&self.map, usize::try_from(i).ok()?)
    }

    /// Record `i` (N_obst and hits checked; [`Record::scenario`] checks the rest).
    pub fn record(&self, i: u64) -> Result<Record, FormatError> {
        let b = self.record_bytes(i).ok_or_else(|| {
            FormatError::BadRecord {
                index: i,
                reason: format!("index out of range (the file has {} records)", self.count),
            }
            .in_file(self.header.kind.name(), &self.path)
        })?;
        Record::from_bytes(b, i, &self.header)
            .map_err(|e| FormatError::from(e).in_file(self.header.kind.name(), &self.path))
    }

    /// All records in order.
    pub fn records(&self) -> impl Iterator<Item = Result<Record, FormatError>> + '_ {
        (0..self.count).map(|i| self.record(i))
    }

    /// All records, or the first bad one's error.
    pub fn read_all(&self) -> Result<Vec<Record>, FormatError> {
        self.records().collect()
    }
}

/// Checks a whole scenario file's bytes (header, whole records, declared count) and returns the
/// header and the record count: the checks of [`ScenarioFile::open`].
fn check_layout(bytes: &[u8]) -> Result<(Header, u64), FormatError> {
    let header = Header::decode(bytes)?;
    let body = bytes.len() as u64 - HEADER_LEN as u64;
    let len = header.record_len() as u64;
    let (count, extra) = (body / len, body % len);
    if extra != 0 {
        return Err(FormatError::TornRecord {
            records: count,
            extra,
        });
    }
    if header.count != 0 && header.count != count {
        return Err(FormatError::CountMismatch {
            declared: header.count,
            found: count,
        });
    }
    Ok((header, count))
}

/// Parses a whole scenario file held in memory (e.g. `include_bytes!`) with the checks of
/// [`ScenarioFile::open`] and [`ScenarioFile::read_all`]: the header and every record.
pub fn read_bytes(bytes: &[u8]) -> Result<(Header, Vec<Record>), FormatError> {
    let (header, count) = check_layout(bytes)?;
    let body = bytes.get(HEADER_LEN..).unwrap_or_default();
    let records = body
        .chunks_exact(header.record_len())
        .take(count as usize)
        .enumerate()
        .map(|(i, b)| Record::from_bytes(b, i as u64, &header))
        .collect::<Result<_, _>>()?;
    Ok((header, records))
}

/// Writes a complete scenario file (header + records) to a temporary file beside `path`, fsyncs
/// it and renames it over `path`, so `path` is either the old file or the whole new one.
pub fn write_scenario_file(
    path: &Path,
    header: &Header,
    records: &[Record],
) -> Result<(), FormatError> {
    header.check()?;
    // What the readers refuse is never written: each record by the reader's own checks.
    for (i, r) in records.iter().enumerate() {
        let index = i as u64;
        Record::from_bytes(&r.to_bytes(), index, header)?;
        r.scenario().map_err(|e| FormatError::BadRecord {
            index,
            reason: e.to_string(),
        })?;
    }
    write_atomically(path, |w| {
        w.write_all(&header.to_bytes())?;
        for r in records {
            w.write_all(&r.to_bytes())?;
        }
        Ok(())
    })
}

/// [`crate::output::write_atomically`] with its error as a [`FormatError`], for the scenario
/// writers (other files: [`crate::output`]).
pub(crate) fn write_atomically(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<&File>) -> std::io::Result<()>,
) -> Result<(), FormatError> {
    crate::output::write_atomically(path, fill).map_err(|e| FormatError::Io {
        path: e.path,
        error: e.error,
    })
}
