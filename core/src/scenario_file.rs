//! The byte layout of veer's scenario files (pools and validation sets, magic `VEERSCEN`):
//! encoding and decoding of the 96-byte header and the 60-byte records, without std.
//!
//! [docs/formats.md](../../docs/formats.md) is the one description of the format; this module is
//! its one implementation at the byte level, shared by veer-train (`scenario::format`, which adds
//! the file-level checks, model names and error messages) and the firmware (which decodes the
//! embedded validation set). Decoding checks only what it must to return sound values: lengths,
//! magic, version and CRC-32 of the header; N_obst and hits of a record. Everything else (file
//! kind, model name, record size, grid) is returned raw for the caller to judge.

use crate::obstacle::Obstacle;
use crate::preset::RiskProfile;
use crate::scenario::{Scenario, MAX_OBSTACLES};
use crate::state::State;
use core::fmt;

/// The first 8 bytes of every veer scenario file.
pub const MAGIC: [u8; 8] = *b"VEERSCEN";
/// The format version this build writes; it also reads version 1, whose files all predate risk
/// profiles and were made under `paper-text` (byte 11 was reserved, 0 = `paper-text`).
pub const FORMAT_VERSION: u16 = 2;
/// Header length, bytes.
pub const HEADER_LEN: usize = 96;
/// Record length, bytes.
pub const RECORD_LEN: usize = 60;
/// Length of the NUL-padded model name field.
pub const MODEL_NAME_LEN: usize = 16;

/// The header's fields as stored (docs/formats.md has the byte layout).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawHeader {
    /// File-kind byte: 1 pool, 2 validation set.
    pub kind: u8,
    /// The risk profile the records were made under ([`RiskProfile::code`]).
    pub profile: u8,
    /// The model name, NUL-padded.
    pub model: [u8; MODEL_NAME_LEN],
    /// Simulation step Δt, s.
    pub dt: f32,
    /// Risk horizon t_lim, s.
    pub t_lim: f32,
    /// Collision radius R_coll, m.
    pub r_coll: f32,
    /// Grid points along a_u.
    pub grid_u: u16,
    /// Grid points along a_r.
    pub grid_r: u16,
    /// u₀ lo, hi; r₀ lo, hi; obstacle speed lo, hi.
    pub ranges: [f32; 6],
    /// The seed.
    pub seed: u64,
    /// Record size, bytes (this build reads [`RECORD_LEN`]).
    pub record_len: u16,
    /// Version of the generation algorithm.
    pub generator: u16,
    /// Number of records, or 0 for a streamed pool.
    pub count: u64,
}

/// What [`RawHeader::decode`] and [`Record::from_bytes`] reject.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
    /// A format version other than 1 or [`FORMAT_VERSION`].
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
    /// Record `index` is shorter than [`RECORD_LEN`].
    ShortRecord {
        /// Record index.
        index: u64,
        /// Its length.
        len: usize,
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
}

impl FileError {
    /// The record index of a record error.
    pub fn record_index(&self) -> Option<u64> {
        match *self {
            FileError::ShortRecord { index, .. }
            | FileError::ObstacleCount { index, .. }
            | FileError::Hits { index, .. } => Some(index),
            _ => None,
        }
    }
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
                "not a veer scenario file (magic {found:?}, expected {MAGIC:?})"
            ),
            FileError::UnsupportedVersion { found } => write!(
                f,
                "scenario file format version {found} is not supported (this build reads 1 and {FORMAT_VERSION})"
            ),
            FileError::HeaderChecksum { stored, computed } => write!(
                f,
                "header checksum mismatch (stored {stored:#010x}, computed {computed:#010x}): corrupted header"
            ),
            FileError::ShortRecord { len, .. } => {
                write!(f, "{len} bytes, a record has {RECORD_LEN}")
            }
            FileError::ObstacleCount { n_obst, .. } => {
                write!(f, "N_obst = {n_obst}, must be 1..=3")
            }
            FileError::Hits { hits, cells, .. } => write!(f, "{hits} hits of {cells} grid cells"),
        }
    }
}

#[cfg(feature = "std")]
extern crate std;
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

impl RawHeader {
    /// The model name up to its first NUL (empty if it is not UTF-8).
    pub fn model_name(&self) -> &str {
        let end = self
            .model
            .iter()
            .position(|&c| c == 0)
            .unwrap_or(MODEL_NAME_LEN);
        self.model
            .get(..end)
            .and_then(|n| core::str::from_utf8(n).ok())
            .unwrap_or("")
    }

    /// The model-name field for `name` (NUL-padded, cut at [`MODEL_NAME_LEN`] bytes).
    pub fn model_field(name: &str) -> [u8; MODEL_NAME_LEN] {
        let mut m = [0u8; MODEL_NAME_LEN];
        for (d, s) in m.iter_mut().zip(name.bytes()) {
            *d = s;
        }
        m
    }

    /// The risk profile, if the byte names one.
    pub fn risk_profile(&self) -> Option<RiskProfile> {
        RiskProfile::from_code(self.profile)
    }

    /// Grid cells N_u · N_r.
    pub fn cells(&self) -> u32 {
        u32::from(self.grid_u) * u32::from(self.grid_r)
    }

    /// The 96 header bytes, with [`MAGIC`], [`FORMAT_VERSION`] and the CRC-32 of bytes 0..92.
    pub fn to_bytes(&self) -> [u8; HEADER_LEN] {
        let mut b = [0u8; HEADER_LEN];
        put(&mut b, 0, &MAGIC);
        put(&mut b, 8, &FORMAT_VERSION.to_le_bytes());
        put(&mut b, 10, &[self.kind, self.profile]);
        put(&mut b, 12, &self.model);
        for (i, v) in [self.dt, self.t_lim, self.r_coll].iter().enumerate() {
            put(&mut b, 28 + 4 * i, &v.to_le_bytes());
        }
        put(&mut b, 40, &self.grid_u.to_le_bytes());
        put(&mut b, 42, &self.grid_r.to_le_bytes());
        for (i, v) in self.ranges.iter().enumerate() {
            put(&mut b, 44 + 4 * i, &v.to_le_bytes());
        }
        put(&mut b, 68, &self.seed.to_le_bytes());
        put(&mut b, 76, &self.record_len.to_le_bytes());
        put(&mut b, 78, &self.generator.to_le_bytes());
        put(&mut b, 80, &self.count.to_le_bytes());
        let crc = crc32fast::hash(b.get(..92).unwrap_or(&[]));
        put(&mut b, 92, &crc.to_le_bytes());
        b
    }

    /// Decodes the header at the start of `file`, checking its length, magic, version and
    /// CRC-32 (in that order; a short input that does not start like the magic is
    /// [`FileError::BadMagic`]).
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
        if version != 1 && version != FORMAT_VERSION {
            return Err(FileError::UnsupportedVersion { found: version });
        }
        let stored = u32::from_le_bytes(bytes(b, 92));
        let computed = crc32fast::hash(b.get(..92).unwrap_or(&[]));
        if stored != computed {
            return Err(FileError::HeaderChecksum { stored, computed });
        }
        Ok(RawHeader {
            kind: bytes::<1>(b, 10)[0],
            profile: bytes::<1>(b, 11)[0],
            model: bytes(b, 12),
            dt: f32_at(b, 28),
            t_lim: f32_at(b, 32),
            r_coll: f32_at(b, 36),
            grid_u: u16_at(b, 40),
            grid_r: u16_at(b, 42),
            ranges: core::array::from_fn(|i| f32_at(b, 44 + 4 * i)),
            seed: u64_at(b, 68),
            record_len: u16_at(b, 76),
            generator: u16_at(b, 78),
            count: u64_at(b, 80),
        })
    }
}

/// The bytes of record `i` of `file` (after the header), if the file holds them whole.
pub fn record_bytes(file: &[u8], i: usize) -> Option<&[u8]> {
    let at = i.checked_mul(RECORD_LEN)?.checked_add(HEADER_LEN)?;
    file.get(at..at.checked_add(RECORD_LEN)?)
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

    /// The 60 record bytes (obstacle slots past `n_obst` written as zeros).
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
        b
    }

    /// Decodes a record; `index` only labels errors. Checks the length, 1 ≤ N_obst ≤ 3 and
    /// hits ≤ `cells`; the scenario itself is checked by [`Record::scenario`].
    pub fn from_bytes(b: &[u8], index: u64, cells: u32) -> Result<Self, FileError> {
        if b.len() < RECORD_LEN {
            return Err(FileError::ShortRecord {
                index,
                len: b.len(),
            });
        }
        let n_obst = bytes::<1>(b, 8)[0];
        if !(1..=MAX_OBSTACLES as u8).contains(&n_obst) {
            return Err(FileError::ObstacleCount { index, n_obst });
        }
        let hits = u16_at(b, 10);
        if u32::from(hits) > cells {
            return Err(FileError::Hits { index, hits, cells });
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
        Ok(Record {
            u0: f32_at(b, 0),
            r0: f32_at(b, 4),
            n_obst,
            hits,
            obstacles,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_record_round_trip() {
        let h = RawHeader {
            kind: 2,
            profile: RiskProfile::Authors.code(),
            model: RawHeader::model_field("point-mass"),
            dt: 0.1,
            t_lim: 10.0,
            r_coll: 1.0,
            grid_u: 11,
            grid_r: 11,
            ranges: [1.0, 2.0, -0.1, 0.1, 0.0, 1.5],
            seed: 7,
            record_len: RECORD_LEN as u16,
            generator: 1,
            count: 1,
        };
        let hb = h.to_bytes();
        assert_eq!(RawHeader::decode(&hb), Ok(h));
        assert_eq!(h.model_name(), "point-mass");
        assert!(matches!(
            RawHeader::decode(&hb[..40]),
            Err(FileError::TruncatedHeader { len: 40 })
        ));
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
        let back = Record::from_bytes(record_bytes(&file, 0).unwrap(), 0, h.cells()).unwrap();
        assert_eq!(back.used_obstacles(), &[o, o]);
        assert_eq!(back.obstacles[2], Obstacle::default());
        assert_eq!(record_bytes(&file, 1), None);
        assert_eq!(
            Record::from_bytes(&file[HEADER_LEN..HEADER_LEN + 59], 4, 121),
            Err(FileError::ShortRecord { index: 4, len: 59 })
        );
    }
}
