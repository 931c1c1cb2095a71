//! The byte layout of veer's scenario files (pools and validation sets, magic `VEERSCEN`):
//! encoding and decoding of the 96-byte [`Header`] and the 64-byte [`Record`]s (each with its own
//! CRC-32, so an edited or flipped record byte is found; 60 bytes without it in versions 1 and 2),
//! without std.
//!
//! [docs/formats.md](../../docs/formats.md) is the one description of the format; this module is
//! its one implementation, shared by veer-host (`scenario::format`, which adds the file-level
//! checks: kind and model expected, record count, the preset in force) and the firmware (which
//! decodes the embedded validation set). [`Header::decode`] returns a validated header (layout,
//! CRC-32, every field known and in bounds, see [`Header::check`]); [`Record::from_bytes`] checks
//! N_obst and hits, and [`Record::scenario`] the scenario itself.

use crate::model::ModelKind;
use crate::obstacle::Obstacle;
use crate::preset::{Interval, Preset, RiskProfile};
use crate::risk::Grid;
use crate::scenario::{Scenario, MAX_OBSTACLES};
use crate::state::State;
use core::fmt;

/// The first 8 bytes of every veer scenario file.
pub const MAGIC: [u8; 8] = *b"VEERSCEN";
/// The format version this build writes: records carry a CRC-32. It also reads version 2
/// (records without one) and version 1, whose files all predate risk profiles and were made under
/// `paper-text` (byte 11 was reserved, 0 = `paper-text`).
pub const FORMAT_VERSION: u16 = 3;
/// Header length, bytes.
pub const HEADER_LEN: usize = 96;
/// Record length, bytes: [`RECORD_DATA_LEN`] bytes of data, then their CRC-32.
pub const RECORD_LEN: usize = 64;
/// A record's data bytes (all of a version 1 or 2 record, which has no CRC).
pub const RECORD_DATA_LEN: usize = 60;
/// Length of the NUL-padded model name field.
pub const MODEL_NAME_LEN: usize = 16;

/// Grid cells at most: a record stores its hits as a u16.
pub const MAX_GRID_CELLS: u32 = u16::MAX as u32;

/// What a scenario file holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FileKind {
    /// A Monte Carlo pool: record i generated from (seed, i).
    Pool = 1,
    /// A validation set: a fixed, stratified list.
    Validation = 2,
}

impl FileKind {
    /// The kind of a stored byte.
    pub const fn from_byte(b: u8) -> Option<Self> {
        match b {
            1 => Some(FileKind::Pool),
            2 => Some(FileKind::Validation),
            _ => None,
        }
    }
}

impl FileKind {
    /// `pool` or `validation set`.
    pub fn name(self) -> &'static str {
        match self {
            FileKind::Pool => "pool",
            FileKind::Validation => "validation set",
        }
    }
}

impl fmt::Display for FileKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A scenario file's header, validated: every value is one this build can use (docs/formats.md
/// has the byte layout). [`Header::decode`] returns only such headers; [`Header::check`] holds a
/// header about to be written to the same rules.
///
/// Invariants (checked by [`Header::check`]): Δt, t_lim and R_coll finite and > 0; every range
/// finite with lo ≤ hi; the grid at most [`MAX_GRID_CELLS`] cells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Header {
    /// Pool or validation set.
    pub kind: FileKind,
    /// The dynamics model.
    pub model: ModelKind,
    /// The risk profile the records (placement and CR) were made under.
    pub profile: RiskProfile,
    /// Simulation step Δt, s (changes CR).
    pub dt: f32,
    /// Risk horizon t_lim, s (changes CR and the meeting times).
    pub t_lim: f32,
    /// Collision radius R_coll, m (changes CR).
    pub r_coll: f32,
    /// The action grid (its cells are the CR denominator).
    pub grid: Grid,
    /// Initial surge range, m/s.
    pub u0: Interval,
    /// Initial yaw-rate range, 1/s.
    pub r0: Interval,
    /// Obstacle speed range, m/s.
    pub obstacle_speed: Interval,
    /// The seed the records were generated or drawn with.
    pub seed: u64,
    /// Version of the generation algorithm.
    pub generator: u16,
    /// Number of records, or 0 for a streamed pool (count taken from the file length).
    pub count: u64,
    /// The format version of the file it was read from ([`FORMAT_VERSION`] for one to be
    /// written: [`Header::to_bytes`] always writes this build's version). It sets the record
    /// layout ([`Header::record_len`]).
    pub version: u16,
}

/// A header value, for messages that name what differs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A file kind.
    Kind(FileKind),
    /// A model.
    Model(ModelKind),
    /// A risk profile.
    Profile(RiskProfile),
    /// A real value.
    Real(f32),
    /// A range.
    Range(Interval),
    /// A grid.
    Grid(Grid),
    /// A count, seed or version.
    Int(u64),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Kind(k) => write!(f, "{k}"),
            Value::Model(m) => write!(f, "{m}"),
            Value::Profile(p) => f.write_str(p.name()),
            Value::Real(x) => write!(f, "{x:?}"),
            Value::Range(r) => write!(f, "[{:?}, {:?}]", r.lo, r.hi),
            Value::Grid(g) => write!(f, "{}x{}", g.n_u(), g.n_r()),
            Value::Int(n) => write!(f, "{n}"),
        }
    }
}

/// The first header field in which two headers differ: its name and both values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Difference {
    /// The field, as docs/formats.md names it (`dt`, `u0 range`, `seed`, ...).
    pub field: &'static str,
    /// Its value in the file.
    pub file: Value,
    /// The value wanted (the preset's or the command's).
    pub want: Value,
}

/// What [`Header::decode`], [`Header::check`] and [`Record::from_bytes`] reject.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FileError {
    /// Shorter than a header (and starting like one).
    TruncatedHeader {
        /// The length given.
        len: usize,
    },
    /// Not a veer scenario file: the first (up to) 8 bytes, zero-padded.
    BadMagic {
        /// The first bytes.
        found: [u8; 8],
    },
    /// A format version other than 1 to [`FORMAT_VERSION`].
    UnsupportedVersion {
        /// The version in the file.
        found: u16,
    },
    /// The header's CRC-32 does not match.
    HeaderChecksum {
        /// Stored CRC.
        stored: u32,
        /// Computed CRC.
        computed: u32,
    },
    /// An unknown file-kind byte.
    UnknownKind {
        /// The byte.
        found: u8,
    },
    /// A model name this build does not know.
    UnknownModel {
        /// The NUL-padded name field.
        found: [u8; MODEL_NAME_LEN],
    },
    /// A risk-profile byte this build does not know.
    UnknownProfile {
        /// The byte.
        found: u8,
    },
    /// A record size other than the version's ([`Header::record_len`]).
    RecordSize {
        /// The stored size.
        found: u16,
        /// The version's size.
        expected: u16,
    },
    /// An empty grid, or one of more than [`MAX_GRID_CELLS`] cells.
    BadGrid {
        /// Points along a_u.
        n_u: u16,
        /// Points along a_r.
        n_r: u16,
    },
    /// Δt, t_lim or R_coll not finite and > 0.
    BadValue {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f32,
    },
    /// A range not finite with lo ≤ hi.
    BadRange {
        /// The field.
        field: &'static str,
        /// Its value.
        range: Interval,
    },
    /// Record `index` is shorter than the file's record length.
    ShortRecord {
        /// Record index.
        index: u64,
        /// Its length.
        len: usize,
        /// The file's record length.
        expected: usize,
    },
    /// Record `index`'s CRC-32 does not match its bytes: edited or corrupted.
    RecordChecksum {
        /// Record index.
        index: u64,
        /// Stored CRC.
        stored: u32,
        /// Computed CRC.
        computed: u32,
    },
    /// Record `index` has N_obst outside 1..=3.
    ObstacleCount {
        /// Record index.
        index: u64,
        /// The stored N_obst.
        n_obst: u8,
    },
    /// Record `index` has more hits than the grid has cells.
    Hits {
        /// Record index.
        index: u64,
        /// Stored hits.
        hits: u16,
        /// Grid cells.
        cells: u32,
    },
    /// Record `index` encodes no valid scenario (a NaN, an infinity, a negative speed or a
    /// value beyond the observation's bounds), whatever its checksum says.
    BadRecord {
        /// Record index.
        index: u64,
        /// What [`Scenario::new`] refused.
        error: crate::Error,
    },
    /// Record `index` has a non-zero byte where the format has zeros (the reserved byte 9, or an
    /// obstacle slot past N_obst).
    Padding {
        /// Record index.
        index: u64,
        /// The offset of the first non-zero byte in the record.
        at: usize,
    },
    /// A version 1 header whose byte 11 (reserved then, a risk profile since version 2) is not
    /// 0: version 1 files were all made under `paper-text`.
    Version1Profile {
        /// The byte.
        found: u8,
    },
}

impl FileError {
    /// The record index of a record error.
    pub fn record_index(&self) -> Option<u64> {
        match *self {
            FileError::ShortRecord { index, .. }
            | FileError::RecordChecksum { index, .. }
            | FileError::ObstacleCount { index, .. }
            | FileError::Hits { index, .. }
            | FileError::BadRecord { index, .. }
            | FileError::Padding { index, .. } => Some(index),
            _ => None,
        }
    }
}

/// The model-name field up to its first NUL, if it is UTF-8.
fn name_of(field: &[u8; MODEL_NAME_LEN]) -> Option<&str> {
    let end = field.iter().position(|&c| c == 0).unwrap_or(MODEL_NAME_LEN);
    field.get(..end).and_then(|n| core::str::from_utf8(n).ok())
}

/// Record errors print their reason only (the caller adds `record {index}: `).
impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FileError::TruncatedHeader { len } => write!(
                f,
                "truncated header: {len} bytes, a scenario file header has {HEADER_LEN}"
            ),
            FileError::BadMagic { found } => write!(
                f,
                "not a veer scenario file (it starts with \"{}\", a scenario file with \"{}\")",
                found.escape_ascii(),
                MAGIC.escape_ascii()
            ),
            FileError::UnsupportedVersion { found } => write!(
                f,
                "scenario file format version {found} is not supported (this build reads 1 to {FORMAT_VERSION})"
            ),
            FileError::HeaderChecksum { stored, computed } => write!(
                f,
                "header checksum mismatch (stored {stored:#010x}, computed {computed:#010x}): corrupted header"
            ),
            FileError::UnknownKind { found } => write!(
                f,
                "header: unknown file kind byte {found} (1 = pool, 2 = validation set)"
            ),
            FileError::UnknownModel { found } => match name_of(found) {
                Some(name) => write!(
                    f,
                    "header: unknown model `{name}` (expected one of: point-mass, robot, kvlcc2)"
                ),
                None => write!(f, "header: model name {found:?} is not UTF-8"),
            },
            FileError::UnknownProfile { found } => write!(
                f,
                "header: unknown risk profile byte {found} (0 = paper-text, 1 = authors)"
            ),
            FileError::RecordSize { found, expected } => write!(
                f,
                "header: record size {found}, this format version has {expected}"
            ),
            FileError::BadGrid { n_u, n_r } => write!(
                f,
                "header: grid {n_u}x{n_r} must have 1 to {MAX_GRID_CELLS} cells"
            ),
            FileError::BadValue { field, value } => {
                write!(f, "header: {field} is {value:?}, must be finite and > 0")
            }
            FileError::BadRange { field, range } => write!(
                f,
                "header: {field} is {}, must be finite with lo <= hi",
                Value::Range(*range)
            ),
            FileError::ShortRecord { len, expected, .. } => {
                write!(f, "{len} bytes, a record has {expected}")
            }
            FileError::RecordChecksum {
                stored, computed, ..
            } => write!(
                f,
                "checksum mismatch (stored {stored:#010x}, computed {computed:#010x}): the record was edited or corrupted"
            ),
            FileError::ObstacleCount { n_obst, .. } => {
                write!(f, "N_obst = {n_obst}, must be 1..=3")
            }
            FileError::Hits { hits, cells, .. } => write!(f, "{hits} hits of {cells} grid cells"),
            FileError::BadRecord { error, .. } => write!(f, "not a valid scenario: {error}"),
            FileError::Padding { at, .. } => write!(
                f,
                "byte {at} is not 0 (the format's reserved byte and unused obstacle slots are 0)"
            ),
            FileError::Version1Profile { found } => write!(
                f,
                "header: format version 1 predates risk profiles, so byte 11 must be 0 (paper-text), not {found}"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for FileError {}

/// `N` bytes at `at` (zeros past the end; callers check lengths first).
fn bytes<const N: usize>(b: &[u8], at: usize) -> [u8; N] {
    let mut out = [0u8; N];
    if let Some(src) = b.get(at..at.saturating_add(N)) {
        out.copy_from_slice(src);
    }
    out
}

fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_le_bytes(bytes(b, at))
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes(bytes(b, at))
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(bytes(b, at))
}

fn put(b: &mut [u8], at: usize, src: &[u8]) {
    if let Some(dst) = b.get_mut(at..at.saturating_add(src.len())) {
        dst.copy_from_slice(src);
    }
}

/// The model-name field for `name` (NUL-padded; every model name fits).
fn model_field(name: &str) -> [u8; MODEL_NAME_LEN] {
    let mut m = [0u8; MODEL_NAME_LEN];
    for (d, s) in m.iter_mut().zip(name.bytes()) {
        *d = s;
    }
    m
}

/// Bytes per record in format `version`: [`RECORD_LEN`] from version 3 on, [`RECORD_DATA_LEN`]
/// (no CRC) before.
const fn record_len_of(version: u16) -> usize {
    if version >= 3 {
        RECORD_LEN
    } else {
        RECORD_DATA_LEN
    }
}

impl Header {
    /// The header of a file of `model` made under the preset `p` (its Δt, t_lim, R_coll, ranges
    /// and profile) with `grid`.
    pub fn with_preset(
        kind: FileKind,
        model: ModelKind,
        p: &Preset,
        grid: Grid,
        seed: u64,
        generator: u16,
        count: u64,
    ) -> Self {
        Header {
            kind,
            model,
            profile: p.profile,
            dt: p.dt,
            t_lim: p.t_lim,
            r_coll: p.r_coll,
            grid,
            u0: p.u0,
            r0: p.r0,
            obstacle_speed: p.obstacle_speed,
            seed,
            generator,
            count,
            version: FORMAT_VERSION,
        }
    }

    /// Bytes per record in this file's version: [`RECORD_LEN`] from version 3 on, with a
    /// CRC-32; [`RECORD_DATA_LEN`] before, without.
    pub fn record_len(&self) -> usize {
        record_len_of(self.version)
    }

    /// Whether the records carry a CRC-32 (version 3 on).
    pub fn has_record_checksums(&self) -> bool {
        self.record_len() == RECORD_LEN
    }

    /// The bytes of record `i` of `file` (the whole file, header included), if it holds them
    /// whole.
    pub fn record_bytes<'a>(&self, file: &'a [u8], i: usize) -> Option<&'a [u8]> {
        let len = self.record_len();
        let at = i.checked_mul(len)?.checked_add(HEADER_LEN)?;
        file.get(at..at.checked_add(len)?)
    }

    /// The model's SPEC preset under the file's profile.
    pub fn preset(&self) -> Preset {
        self.model.preset().with_profile(self.profile)
    }

    /// Grid cells N_u · N_r (the CR denominator).
    pub fn cells(&self) -> u32 {
        self.grid.cells()
    }

    /// Checks the invariants of the type's docs: what [`Header::decode`] guarantees and every
    /// writer checks before writing.
    pub fn check(&self) -> Result<(), FileError> {
        if self.grid.cells() > MAX_GRID_CELLS {
            return Err(FileError::BadGrid {
                n_u: self.grid.n_u(),
                n_r: self.grid.n_r(),
            });
        }
        for (field, value) in [
            ("dt", self.dt),
            ("t_lim", self.t_lim),
            ("r_coll", self.r_coll),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(FileError::BadValue { field, value });
            }
        }
        for (field, range) in [
            ("u0 range", self.u0),
            ("r0 range", self.r0),
            ("obstacle speed range", self.obstacle_speed),
        ] {
            if !(range.lo.is_finite() && range.hi.is_finite() && range.lo <= range.hi) {
                return Err(FileError::BadRange { field, range });
            }
        }
        Ok(())
    }

    /// The 96 header bytes, with [`MAGIC`], [`FORMAT_VERSION`] (whatever `self.version`: this
    /// build writes its own records), [`RECORD_LEN`] and the CRC-32 of bytes 0..92.
    pub fn to_bytes(&self) -> [u8; HEADER_LEN] {
        let mut b = [0u8; HEADER_LEN];
        put(&mut b, 0, &MAGIC);
        put(&mut b, 8, &FORMAT_VERSION.to_le_bytes());
        put(&mut b, 10, &[self.kind as u8, self.profile.code()]);
        put(&mut b, 12, &model_field(self.model.name()));
        for (i, v) in [self.dt, self.t_lim, self.r_coll].iter().enumerate() {
            put(&mut b, 28 + 4 * i, &v.to_le_bytes());
        }
        put(&mut b, 40, &self.grid.n_u().to_le_bytes());
        put(&mut b, 42, &self.grid.n_r().to_le_bytes());
        let ranges = [self.u0, self.r0, self.obstacle_speed];
        for (i, r) in ranges.iter().enumerate() {
            put(&mut b, 44 + 8 * i, &r.lo.to_le_bytes());
            put(&mut b, 48 + 8 * i, &r.hi.to_le_bytes());
        }
        put(&mut b, 68, &self.seed.to_le_bytes());
        put(&mut b, 76, &(RECORD_LEN as u16).to_le_bytes());
        put(&mut b, 78, &self.generator.to_le_bytes());
        put(&mut b, 80, &self.count.to_le_bytes());
        let crc = crc32fast::hash(b.get(..92).unwrap_or(&[]));
        put(&mut b, 92, &crc.to_le_bytes());
        b
    }

    /// Decodes and validates the header at the start of `file`: length, magic, version, CRC-32
    /// (in that order; a short input that does not start like the magic is
    /// [`FileError::BadMagic`]), then kind, model, risk profile, record size and [`Header::check`].
    pub fn decode(file: &[u8]) -> Result<Self, FileError> {
        let found: [u8; 8] = bytes(file, 0);
        let Some(b) = file.get(..HEADER_LEN) else {
            let n = file.len().min(8);
            let mut found = [0u8; 8];
            put(&mut found, 0, file.get(..n).unwrap_or(&[]));
            if found.get(..n) != MAGIC.get(..n) {
                return Err(FileError::BadMagic { found });
            }
            return Err(FileError::TruncatedHeader { len: file.len() });
        };
        if found != MAGIC {
            return Err(FileError::BadMagic { found });
        }
        let version = u16_at(b, 8);
        if !(1..=FORMAT_VERSION).contains(&version) {
            return Err(FileError::UnsupportedVersion { found: version });
        }
        let stored = u32::from_le_bytes(bytes(b, 92));
        let computed = crc32fast::hash(b.get(..92).unwrap_or(&[]));
        // Fuzzing builds skip the checksum (as veer-core's weights parser does).
        if stored != computed && !cfg!(fuzzing) {
            return Err(FileError::HeaderChecksum { stored, computed });
        }
        let [kind, profile] = bytes::<2>(b, 10);
        let kind = FileKind::from_byte(kind).ok_or(FileError::UnknownKind { found: kind })?;
        if version == 1 && profile != 0 {
            return Err(FileError::Version1Profile { found: profile });
        }
        let name: [u8; MODEL_NAME_LEN] = bytes(b, 12);
        let model = name_of(&name)
            .and_then(ModelKind::from_name)
            .ok_or(FileError::UnknownModel { found: name })?;
        let profile =
            RiskProfile::from_code(profile).ok_or(FileError::UnknownProfile { found: profile })?;
        let record_len = u16_at(b, 76);
        let expected = record_len_of(version) as u16;
        if record_len != expected {
            return Err(FileError::RecordSize {
                found: record_len,
                expected,
            });
        }
        let (n_u, n_r) = (u16_at(b, 40), u16_at(b, 42));
        let grid = Grid::new(n_u, n_r).map_err(|_| FileError::BadGrid { n_u, n_r })?;
        let range = |i: usize| Interval::new(f32_at(b, 44 + 8 * i), f32_at(b, 48 + 8 * i));
        let header = Header {
            kind,
            model,
            profile,
            dt: f32_at(b, 28),
            t_lim: f32_at(b, 32),
            r_coll: f32_at(b, 36),
            grid,
            u0: range(0),
            r0: range(1),
            obstacle_speed: range(2),
            seed: u64_at(b, 68),
            generator: u16_at(b, 78),
            count: u64_at(b, 80),
            version,
        };
        header.check()?;
        Ok(header)
    }

    /// The first preset value CR depends on (Δt, t_lim, R_coll, the u₀, r₀ and obstacle-speed
    /// ranges) in which the file differs from `preset`: a file made under other rules.
    pub fn preset_difference(&self, preset: &Preset) -> Option<Difference> {
        let want = Header::with_preset(
            self.kind,
            self.model,
            &preset.with_profile(self.profile),
            self.grid,
            self.seed,
            self.generator,
            self.count,
        );
        // The format version is no preset value: an older file's CR is as good.
        self.first_difference(&Header {
            version: self.version,
            ..want
        })
    }

    /// The first field in which `self` (a file's header) differs from `want`.
    pub fn first_difference(&self, want: &Header) -> Option<Difference> {
        let fields = |h: &Header| {
            [
                ("file kind", Value::Kind(h.kind)),
                ("model", Value::Model(h.model)),
                ("risk profile", Value::Profile(h.profile)),
                ("dt", Value::Real(h.dt)),
                ("t_lim", Value::Real(h.t_lim)),
                ("r_coll", Value::Real(h.r_coll)),
                ("grid", Value::Grid(h.grid)),
                ("u0 range", Value::Range(h.u0)),
                ("r0 range", Value::Range(h.r0)),
                ("obstacle speed range", Value::Range(h.obstacle_speed)),
                ("seed", Value::Int(h.seed)),
                ("generator version", Value::Int(u64::from(h.generator))),
                ("record count", Value::Int(h.count)),
                ("format version", Value::Int(u64::from(h.version))),
            ]
        };
        fields(self)
            .into_iter()
            .zip(fields(want))
            .find(|((_, file), (_, want))| file != want)
            .map(|((field, file), (_, want))| Difference { field, file, want })
    }
}

/// One scenario: the agent starts at the origin, heading 0, with (u₀, 0, r₀); 1 to 3 obstacles;
/// its CR as `hits` of the header's grid cells. [`RECORD_LEN`] bytes on disk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record {
    /// Initial surge u₀, m/s.
    pub u0: f32,
    /// Initial yaw rate r₀, 1/s.
    pub r0: f32,
    /// Number of obstacles, 1..=3.
    pub n_obst: u8,
    /// Colliding grid actions (CR = hits / cells).
    pub hits: u16,
    /// The obstacles; slots past `n_obst` are all zero.
    pub obstacles: [Obstacle; MAX_OBSTACLES],
}

impl Record {
    /// The record of `scenario` with `hits` colliding grid actions. The file convention (agent at
    /// the origin, heading 0, v = 0) is the caller's to check: only u₀ and r₀ are stored.
    pub fn of(scenario: &Scenario, hits: u16) -> Self {
        let mut obstacles = [Obstacle::default(); MAX_OBSTACLES];
        for (slot, o) in obstacles.iter_mut().zip(scenario.obstacles()) {
            *slot = *o;
        }
        Record {
            u0: scenario.agent().twist.u,
            r0: scenario.agent().twist.r,
            // A scenario holds 1..=MAX_OBSTACLES obstacles.
            n_obst: scenario.obstacles().len() as u8,
            hits,
            obstacles,
        }
    }

    /// The agent's initial state, (0, 0, 0, u₀, 0, r₀).
    pub fn agent(&self) -> State {
        State::new(0.0, 0.0, 0.0, self.u0, 0.0, self.r0)
    }

    /// The obstacles in use.
    pub fn used_obstacles(&self) -> &[Obstacle] {
        let n = usize::from(self.n_obst).min(MAX_OBSTACLES);
        self.obstacles.get(..n).unwrap_or(&[])
    }

    /// The scenario, validated by [`Scenario::new`].
    pub fn scenario(&self) -> Result<Scenario, crate::Error> {
        Scenario::new(self.agent(), self.used_obstacles())
    }

    /// CR = hits / cells.
    pub fn cr(&self, cells: u32) -> f64 {
        f64::from(self.hits) / f64::from(cells.max(1))
    }

    /// The 64 record bytes of this build's format (obstacle slots past `n_obst` written as
    /// zeros), the last 4 the CRC-32 of the first 60.
    pub fn to_bytes(&self) -> [u8; RECORD_LEN] {
        let mut b = [0u8; RECORD_LEN];
        put(&mut b, 0, &self.u0.to_le_bytes());
        put(&mut b, 4, &self.r0.to_le_bytes());
        put(&mut b, 8, &[self.n_obst]);
        put(&mut b, 10, &self.hits.to_le_bytes());
        for (k, o) in self.obstacles.iter().enumerate() {
            let o = if k < usize::from(self.n_obst) {
                *o
            } else {
                Obstacle::default()
            };
            for (m, v) in [o.x, o.y, o.psi, o.speed].iter().enumerate() {
                put(&mut b, 12 + 16 * k + 4 * m, &v.to_le_bytes());
            }
        }
        let crc = crc32fast::hash(b.get(..RECORD_DATA_LEN).unwrap_or(&[]));
        put(&mut b, RECORD_DATA_LEN, &crc.to_le_bytes());
        b
    }

    /// Decodes a record of a file with `header`; `index` only labels errors. Checks the length,
    /// the CRC-32 (version 3 on), 1 ≤ N_obst ≤ 3, hits ≤ the header's cells, zeros in the
    /// reserved byte and the unused obstacle slots, and that the scenario is valid
    /// ([`Record::scenario`]): a record is checked field by field whatever its checksum says.
    pub fn from_bytes(b: &[u8], index: u64, header: &Header) -> Result<Self, FileError> {
        let expected = header.record_len();
        if b.len() < expected {
            return Err(FileError::ShortRecord {
                index,
                len: b.len(),
                expected,
            });
        }
        if header.has_record_checksums() {
            let stored = u32::from_le_bytes(bytes(b, RECORD_DATA_LEN));
            let computed = crc32fast::hash(b.get(..RECORD_DATA_LEN).unwrap_or(&[]));
            // Fuzzing builds skip the checksum, as for the header.
            if stored != computed && !cfg!(fuzzing) {
                return Err(FileError::RecordChecksum {
                    index,
                    stored,
                    computed,
                });
            }
        }
        let cells = header.cells();
        let n_obst = bytes::<1>(b, 8)[0];
        if !(1..=MAX_OBSTACLES as u8).contains(&n_obst) {
            return Err(FileError::ObstacleCount { index, n_obst });
        }
        let hits = u16_at(b, 10);
        if u32::from(hits) > cells {
            return Err(FileError::Hits { index, hits, cells });
        }
        // Zeros where the format has them: the reserved byte and the unused obstacle slots.
        let unused = 12 + 16 * usize::from(n_obst);
        let padding = core::iter::once(9).chain(unused..RECORD_DATA_LEN);
        if let Some(at) = padding
            .into_iter()
            .find(|&at| b.get(at).is_some_and(|&v| v != 0))
        {
            return Err(FileError::Padding { index, at });
        }
        let obstacles = core::array::from_fn(|k| {
            let at = 12 + 16 * k;
            Obstacle {
                x: f32_at(b, at),
                y: f32_at(b, at + 4),
                psi: f32_at(b, at + 8),
                speed: f32_at(b, at + 12),
            }
        });
        let record = Record {
            u0: f32_at(b, 0),
            r0: f32_at(b, 4),
            n_obst,
            hits,
            obstacles,
        };
        // Every field is checked, whatever the checksum says: the scenario must be valid.
        record
            .scenario()
            .map_err(|error| FileError::BadRecord { index, error })?;
        Ok(record)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> Header {
        let p = ModelKind::PointMass.preset();
        Header::with_preset(
            FileKind::Validation,
            ModelKind::PointMass,
            &p,
            Grid::default(),
            7,
            1,
            1,
        )
    }

    /// The header with bytes `at..` replaced by `patch` and the CRC recomputed.
    fn patched(h: &Header, at: usize, patch: &[u8]) -> [u8; HEADER_LEN] {
        resealed_header(h.to_bytes(), at, patch)
    }

    /// Header bytes `b` with bytes `at..` replaced by `patch` and the CRC recomputed.
    fn resealed_header(mut b: [u8; HEADER_LEN], at: usize, patch: &[u8]) -> [u8; HEADER_LEN] {
        b[at..at + patch.len()].copy_from_slice(patch);
        let crc = crc32fast::hash(&b[..92]);
        b[92..].copy_from_slice(&crc.to_le_bytes());
        b
    }

    #[test]
    fn decode_bounds_every_field() {
        let h = header();
        let d = |b: &[u8]| Header::decode(b);
        assert_eq!(
            d(&patched(&h, 10, &[3])),
            Err(FileError::UnknownKind { found: 3 })
        );
        assert!(matches!(
            d(&patched(&h, 12, b"tanker\0")),
            Err(FileError::UnknownModel { .. })
        ));
        assert_eq!(
            d(&patched(&h, 11, &[9])),
            Err(FileError::UnknownProfile { found: 9 })
        );
        assert_eq!(
            d(&patched(&h, 76, &[61, 0])),
            Err(FileError::RecordSize {
                found: 61,
                expected: 64
            })
        );
        // Version 2 has 60-byte records, without a checksum.
        let v2 = resealed_header(patched(&h, 8, &[2, 0]), 76, &[60, 0]);
        let v2 = Header::decode(&v2).unwrap();
        assert_eq!((v2.version, v2.record_len()), (2, 60));
        assert!(!v2.has_record_checksums());
        assert_eq!(
            d(&patched(&h, 8, &[2, 0])),
            Err(FileError::RecordSize {
                found: 64,
                expected: 60
            })
        );
        assert_eq!(
            d(&patched(&h, 8, &[4, 0])),
            Err(FileError::UnsupportedVersion { found: 4 })
        );
        // The crafted header of issue 13: a 65535 x 65535 grid with a valid checksum.
        let big = patched(&h, 40, &[0xff, 0xff, 0xff, 0xff]);
        assert_eq!(
            d(&big),
            Err(FileError::BadGrid {
                n_u: 65535,
                n_r: 65535
            })
        );
        assert_eq!(
            d(&patched(&h, 40, &[0, 0])),
            Err(FileError::BadGrid { n_u: 0, n_r: 11 })
        );
        // 65535 x 1 is the largest grid a u16 hit count covers.
        let wide = patched(&h, 40, &[0xff, 0xff, 1, 0]);
        assert_eq!(d(&wide).map(|h| h.cells()), Ok(MAX_GRID_CELLS));
        for (at, field) in [(28, "dt"), (32, "t_lim"), (36, "r_coll")] {
            for bad in [0.0f32, -1.0, f32::NAN, f32::INFINITY] {
                assert!(matches!(
                    d(&patched(&h, at, &bad.to_le_bytes())),
                    Err(FileError::BadValue { field: f, .. }) if f == field
                ));
            }
        }
        for (at, field) in [
            (44, "u0 range"),
            (52, "r0 range"),
            (64, "obstacle speed range"),
        ] {
            assert!(matches!(
                d(&patched(&h, at, &f32::NAN.to_le_bytes())),
                Err(FileError::BadRange { field: f, .. }) if f == field
            ));
        }
        // lo > hi.
        assert!(matches!(
            d(&patched(&h, 44, &100.0f32.to_le_bytes())),
            Err(FileError::BadRange {
                field: "u0 range",
                ..
            })
        ));
    }

    #[test]
    fn differences_name_the_first_field() {
        let h = header();
        let p = h.preset();
        assert_eq!(h.preset_difference(&p), None);
        let mut q = p;
        q.r_coll *= 2.0;
        q.obstacle_speed.hi = 9.0;
        let diff = h.preset_difference(&q).unwrap();
        assert_eq!(diff.field, "r_coll");
        assert_eq!(
            (diff.file, diff.want),
            (Value::Real(p.r_coll), Value::Real(q.r_coll))
        );
        let mut other = h;
        other.seed = 8;
        assert_eq!(h.first_difference(&other).map(|d| d.field), Some("seed"));
        assert_eq!(h.preset_difference(&other.preset()), None);
        // A file of an older version is never extended with this build's records.
        let mut old = h;
        old.version = 2;
        assert_eq!(
            old.first_difference(&h).map(|d| d.field),
            Some("format version")
        );
    }

    /// Issue 29, class K: a record whose checksum holds is still checked field by field.
    #[test]
    fn records_are_checked_field_by_field_whatever_the_checksum() {
        let h = header();
        let o = Obstacle::new(1.0, -2.0, 3.0, 0.5).unwrap();
        let r = Record {
            u0: 1.5,
            r0: -0.05,
            n_obst: 2,
            hits: 17,
            obstacles: [o, o, Obstacle::default()],
        };
        assert_eq!(Record::from_bytes(&r.to_bytes(), 0, &h), Ok(r));
        // Each patch is resealed (CRC recomputed), so only the field checks can catch it.
        let patched = |at: usize, v: &[u8]| {
            let mut b = r.to_bytes();
            b[at..at + v.len()].copy_from_slice(v);
            Record::from_bytes(&resealed(b), 9, &h)
        };
        assert!(matches!(
            patched(0, &f32::NAN.to_le_bytes()),
            Err(FileError::BadRecord { index: 9, .. })
        ));
        assert!(matches!(
            patched(4, &f32::INFINITY.to_le_bytes()),
            Err(FileError::BadRecord { .. })
        ));
        // Obstacle 1's x, then its speed (negative).
        assert!(matches!(
            patched(28, &f32::NAN.to_le_bytes()),
            Err(FileError::BadRecord { .. })
        ));
        let negative = patched(12 + 16 + 12, &(-1.0f32).to_le_bytes());
        assert!(
            matches!(negative, Err(FileError::BadRecord { .. })),
            "{negative:?}"
        );
        assert_eq!(
            patched(9, &[1]),
            Err(FileError::Padding { index: 9, at: 9 })
        );
        assert_eq!(
            patched(50, &[7]),
            Err(FileError::Padding { index: 9, at: 50 })
        );
        // A version 1 header holds 0 in byte 11 (it predates profiles).
        let mut v1 = h.to_bytes();
        v1[8..10].copy_from_slice(&1u16.to_le_bytes());
        v1[76..78].copy_from_slice(&60u16.to_le_bytes());
        let with = |profile: u8| Header::decode(&resealed_header(v1, 11, &[profile]));
        assert_eq!(
            with(0).map(|h| (h.version, h.profile)),
            Ok((1, RiskProfile::PaperText))
        );
        assert_eq!(with(1), Err(FileError::Version1Profile { found: 1 }));
    }

    #[test]
    fn header_and_record_round_trip() {
        let h = header();
        let hb = h.to_bytes();
        assert_eq!(Header::decode(&hb), Ok(h));
        assert!(matches!(
            Header::decode(&hb[..40]),
            Err(FileError::TruncatedHeader { len: 40 })
        ));
        // N_obst = 2: slot 2 is written as zeros and read back as the default obstacle.
        let o = Obstacle::new(1.0, -2.0, 3.0, 0.5).unwrap();
        let r = Record {
            u0: 1.5,
            r0: -0.05,
            n_obst: 2,
            hits: 17,
            obstacles: [o, o, o],
        };
        let mut file = [0u8; HEADER_LEN + RECORD_LEN];
        file[..HEADER_LEN].copy_from_slice(&hb);
        file[HEADER_LEN..].copy_from_slice(&r.to_bytes());
        assert!(file[HEADER_LEN + 44..HEADER_LEN + 60]
            .iter()
            .all(|&x| x == 0));
        let back = Record::from_bytes(h.record_bytes(&file, 0).unwrap(), 0, &h).unwrap();
        assert_eq!((back.u0, back.r0, back.hits), (1.5, -0.05, 17));
        assert_eq!(back.used_obstacles(), &[o, o]);
        assert_eq!(back.obstacles[2], Obstacle::default());
        assert_eq!(h.record_bytes(&file, 1), None);
        // A bad N_obst behind a valid checksum.
        let mut bad = r.to_bytes();
        bad[8] = 4;
        assert_eq!(
            Record::from_bytes(&resealed(bad), 3, &h),
            Err(FileError::ObstacleCount {
                index: 3,
                n_obst: 4
            })
        );
        let mut small = h;
        small.grid = Grid::new(2, 5).unwrap();
        assert_eq!(
            Record::from_bytes(&r.to_bytes(), 5, &small),
            Err(FileError::Hits {
                index: 5,
                hits: 17,
                cells: 10
            })
        );
        assert_eq!(
            Record::from_bytes(&file[HEADER_LEN..HEADER_LEN + 63], 4, &h),
            Err(FileError::ShortRecord {
                index: 4,
                len: 63,
                expected: 64
            })
        );
    }

    /// `b` with its CRC recomputed.
    fn resealed(mut b: [u8; RECORD_LEN]) -> [u8; RECORD_LEN] {
        let crc = crc32fast::hash(&b[..RECORD_DATA_LEN]);
        b[RECORD_DATA_LEN..].copy_from_slice(&crc.to_le_bytes());
        b
    }

    #[test]
    fn every_flipped_record_bit_is_found_and_old_records_have_no_checksum() {
        let h = header();
        let o = Obstacle::new(10.0, -20.0, 3.0, 0.5).unwrap();
        let r = Record {
            u0: 1.0,
            r0: 0.01,
            n_obst: 1,
            hits: 3,
            obstacles: [o, Obstacle::default(), Obstacle::default()],
        };
        let good = r.to_bytes();
        assert_eq!(Record::from_bytes(&good, 0, &h), Ok(r));
        // CRC-32 finds every single-bit error (and every burst up to 32 bits), the hits field's
        // and the checksum's own included.
        for bit in 0..RECORD_LEN * 8 {
            let mut b = good;
            b[bit / 8] ^= 1 << (bit % 8);
            assert!(
                matches!(
                    Record::from_bytes(&b, 9, &h),
                    Err(FileError::RecordChecksum { index: 9, .. })
                ),
                "bit {bit}"
            );
        }
        // A version-2 file: its 60 bytes read as they are, an edit included.
        let mut v2 = h;
        v2.version = 2;
        let mut old = [0u8; RECORD_DATA_LEN];
        old.copy_from_slice(&good[..RECORD_DATA_LEN]);
        old[10] = 4;
        let back = Record::from_bytes(&old, 0, &v2).unwrap();
        assert_eq!(back.hits, 4);
        assert!(matches!(
            Record::from_bytes(&old, 0, &h),
            Err(FileError::ShortRecord { len: 60, .. })
        ));
    }
}
