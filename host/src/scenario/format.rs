//! The binary scenario-file format shared by pools and validation sets (docs/formats.md).
//!
//! A file is a 96-byte [`Header`] followed by fixed-size little-endian [`Record`]s of
//! [`RECORD_LEN`] bytes. Record i of a pool is a pure function of (seed, i), see
//! [`super::generator`].
//!
//! The byte-level encoding and decoding (header fields, CRC, records) is veer-core's
//! [`veer_core::scenario_file`], which the firmware uses too; this module adds the file-level
//! checks (kind, model, record size, grid), the model and kind enums and the error messages.

use crate::model::ModelKind;
use std::path::PathBuf;
use veer_core::preset::{Interval, Preset, RiskProfile};
use veer_core::risk::Grid;

use veer_core::scenario_file::{FileError, RawHeader};
pub use veer_core::scenario_file::{
    Record, FORMAT_VERSION, HEADER_LEN, MAGIC, MODEL_NAME_LEN, RECORD_LEN,
};

/// What a scenario file holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// A Monte Carlo pool: record i generated from (seed, i).
    Pool = 1,
    /// A validation set: a fixed, stratified list.
    Validation = 2,
}

impl FileKind {
    fn from_byte(b: u8) -> Option<Self> {
        match b {
            1 => Some(FileKind::Pool),
            2 => Some(FileKind::Validation),
            _ => None,
        }
    }
}

impl std::fmt::Display for FileKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FileKind::Pool => "pool",
            FileKind::Validation => "validation set",
        })
    }
}

/// Everything that can be wrong with a scenario file.
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// An I/O error on a file.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause (shown in the message, so not also a `source`).
        error: std::io::Error,
    },
    /// What veer-core's reader rejects in the header's layout: shorter than a header, not a
    /// scenario file, an unsupported version, a bad checksum (veer-core's messages).
    #[error(transparent)]
    File(FileError),
    /// An unknown file-kind byte.
    #[error("unknown file kind byte {0}")]
    UnknownKind(u8),
    /// The file is a pool where a validation set was expected, or vice versa.
    #[error("expected a {expected}, the file is a {found}")]
    WrongKind {
        /// What the caller wanted.
        expected: FileKind,
        /// What the file is.
        found: FileKind,
    },
    /// The header names a model this build does not know.
    #[error("unknown model `{0}` in header")]
    UnknownModel(String),
    /// The file is for another model.
    #[error("model mismatch: the file holds `{found}` scenarios, `{expected}` was requested")]
    ModelMismatch {
        /// What the caller wanted.
        expected: ModelKind,
        /// What the file holds.
        found: ModelKind,
    },
    /// The header names a risk profile this build does not know.
    #[error("unknown risk profile byte {0} in header")]
    UnknownProfile(u8),
    /// The file was made under another risk profile than the one requested.
    #[error("risk profile mismatch: the file's scenarios and CR were made under `{}`, `{}` was requested (pass --profile {}, or rebuild the file under `{}`)", found.name(), expected.name(), found.name(), expected.name())]
    ProfileMismatch {
        /// What the caller wanted.
        expected: RiskProfile,
        /// What the file holds.
        found: RiskProfile,
    },
    /// A header value that CR depends on differs from the model's preset in force.
    #[error("{field} is {file} in the file but {preset} in the `{model}` preset in force: its CR values were computed under other rules (rebuild the file with this build, or pass --accept-file-preset to use it anyway)")]
    PresetMismatch {
        /// The model.
        model: ModelKind,
        /// The header field that differs.
        field: &'static str,
        /// Its value in the file.
        file: String,
        /// The preset's value.
        preset: String,
    },
    /// A record size other than [`RECORD_LEN`].
    #[error("record size {0} in header, this build reads {RECORD_LEN}")]
    BadRecordSize(u16),
    /// The file's records end in a partial record.
    #[error("{extra} trailing bytes after {records} whole records: the last record is torn (rerun `pool build` with the same arguments to repair and finish it)")]
    TornRecord {
        /// Whole records.
        records: u64,
        /// Bytes of the partial record.
        extra: u64,
    },
    /// The header declares a record count the file does not hold.
    #[error("header declares {declared} records, the file holds {found}")]
    CountMismatch {
        /// Declared.
        declared: u64,
        /// Present.
        found: u64,
    },
    /// A record that is not a valid scenario.
    #[error("record {index}: {reason}")]
    BadRecord {
        /// Record index.
        index: u64,
        /// What is wrong.
        reason: String,
    },
    /// A grid whose hit count does not fit the record's u16.
    #[error("a {0}-cell grid is too large for scenario files (at most 65535 cells)")]
    GridTooLarge(u32),
    /// An existing file's header differs from the one a command would write.
    #[error("{path}: existing file does not match this command: {field} is {file} in the file, {expected} requested (use another --out or delete the file)")]
    HeaderMismatch {
        /// The file.
        path: PathBuf,
        /// The field that differs.
        field: &'static str,
        /// Its value in the file.
        file: String,
        /// The requested value.
        expected: String,
    },
}

/// Header errors keep veer-core's type and message; a record error becomes
/// [`FormatError::BadRecord`], whose message leads with the record's index.
impl From<FileError> for FormatError {
    fn from(e: FileError) -> Self {
        match e {
            FileError::TruncatedHeader { .. }
            | FileError::BadMagic { .. }
            | FileError::UnsupportedVersion { .. }
            | FileError::HeaderChecksum { .. } => FormatError::File(e),
            FileError::ShortRecord { index, .. }
            | FileError::ObstacleCount { index, .. }
            | FileError::Hits { index, .. } => FormatError::BadRecord {
                index,
                reason: e.to_string(),
            },
        }
    }
}

/// The scenarios of `records`, validated by veer-core (in order; the first invalid record is
/// [`FormatError::BadRecord`] with its index).
pub fn scenarios(records: &[Record]) -> Result<Vec<veer_core::scenario::Scenario>, FormatError> {
    records
        .iter()
        .enumerate()
        .map(|(i, r)| {
            r.scenario().map_err(|e| FormatError::BadRecord {
                index: i as u64,
                reason: e.to_string(),
            })
        })
        .collect()
}

/// What a reader holds a file's header to, beyond its layout: the risk profile in force (always
/// checked: a file is never read under another profile than its own) and whether the preset
/// values CR depends on (Δt, t_lim, R_coll, the u₀, r₀ and obstacle-speed ranges) must equal the
/// model's preset in force. A `RiskProfile` converts to the strict rules.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReadRules {
    /// The risk profile in force.
    pub profile: RiskProfile,
    /// Accept a file whose preset values differ from the preset in force
    /// (`--accept-file-preset`); the profile is still checked.
    pub accept_file_preset: bool,
}

impl From<RiskProfile> for ReadRules {
    fn from(profile: RiskProfile) -> Self {
        ReadRules {
            profile,
            accept_file_preset: false,
        }
    }
}

/// The file header (96 bytes, little-endian; docs/formats.md has the byte layout).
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
    /// Grid points along a_u.
    pub grid_u: u16,
    /// Grid points along a_r.
    pub grid_r: u16,
    /// Initial surge range.
    pub u0: Interval,
    /// Initial yaw-rate range.
    pub r0: Interval,
    /// Obstacle speed range.
    pub obstacle_speed: Interval,
    /// The seed the records were generated or drawn with.
    pub seed: u64,
    /// Version of the generation algorithm ([`super::generator::generator_version`]).
    pub generator: u16,
    /// Number of records, or 0 for a streamed pool (count taken from the file length).
    pub count: u64,
}

impl Header {
    /// The header for `model` with its SPEC preset under `profile`, and `grid`.
    pub fn new(
        kind: FileKind,
        model: ModelKind,
        profile: RiskProfile,
        grid: Grid,
        seed: u64,
        count: u64,
    ) -> Self {
        let p = model.preset().with_profile(profile);
        Self::with_preset(kind, model, &p, grid, seed, count)
    }

    /// The header for `model` with an explicit preset (its profile included).
    pub fn with_preset(
        kind: FileKind,
        model: ModelKind,
        p: &Preset,
        grid: Grid,
        seed: u64,
        count: u64,
    ) -> Self {
        Header {
            kind,
            model,
            profile: p.profile,
            dt: p.dt,
            t_lim: p.t_lim,
            r_coll: p.r_coll,
            grid_u: grid.n_u(),
            grid_r: grid.n_r(),
            u0: p.u0,
            r0: p.r0,
            obstacle_speed: p.obstacle_speed,
            seed,
            generator: super::generator::generator_version(p.profile),
            count,
        }
    }

    /// [`FormatError::ProfileMismatch`] unless the file was made under `profile`.
    pub fn expect_profile(&self, profile: RiskProfile) -> Result<(), FormatError> {
        if self.profile == profile {
            Ok(())
        } else {
            Err(FormatError::ProfileMismatch {
                expected: profile,
                found: self.profile,
            })
        }
    }

    /// Checks the header against `rules`: the profile ([`FormatError::ProfileMismatch`]), then,
    /// unless the rules accept the file's preset, every preset value CR depends on against the
    /// model's preset in force ([`FormatError::PresetMismatch`], naming the first that differs),
    /// so that nothing trains or evaluates on CR values computed under other rules.
    pub fn check_rules(&self, rules: ReadRules) -> Result<(), FormatError> {
        self.expect_profile(rules.profile)?;
        if rules.accept_file_preset {
            return Ok(());
        }
        // The header this build would write for the same file: only preset fields can differ.
        let mut want = Header::new(
            self.kind,
            self.model,
            rules.profile,
            self.grid(),
            self.seed,
            self.count,
        );
        want.generator = self.generator;
        match self.first_difference(&want) {
            None => Ok(()),
            Some((field, file, preset)) => Err(FormatError::PresetMismatch {
                model: self.model,
                field,
                file,
                preset,
            }),
        }
    }

    /// The model's SPEC preset under the file's profile.
    pub fn preset(&self) -> Preset {
        self.model.preset().with_profile(self.profile)
    }

    /// The action grid.
    pub fn grid(&self) -> Grid {
        // The header was validated on read (non-zero sizes) or built from a Grid.
        Grid::new(self.grid_u, self.grid_r).unwrap_or_default()
    }

    /// Grid cells N_u · N_r (the CR denominator).
    pub fn cells(&self) -> u32 {
        u32::from(self.grid_u) * u32::from(self.grid_r)
    }

    /// The 96 header bytes, CRC included.
    pub fn to_bytes(&self) -> [u8; HEADER_LEN] {
        RawHeader {
            kind: self.kind as u8,
            profile: self.profile.code(),
            model: RawHeader::model_field(self.model.name()),
            dt: self.dt,
            t_lim: self.t_lim,
            r_coll: self.r_coll,
            grid_u: self.grid_u,
            grid_r: self.grid_r,
            ranges: [
                self.u0.lo,
                self.u0.hi,
                self.r0.lo,
                self.r0.hi,
                self.obstacle_speed.lo,
                self.obstacle_speed.hi,
            ],
            seed: self.seed,
            record_len: RECORD_LEN as u16,
            generator: self.generator,
            count: self.count,
        }
        .to_bytes()
    }

    /// Parses and checks a header: length, magic, version, CRC (veer-core's
    /// [`RawHeader::decode`]), then kind, model, risk profile, record size, grid.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, FormatError> {
        let raw = RawHeader::decode(bytes)?;
        let kind = FileKind::from_byte(raw.kind).ok_or(FormatError::UnknownKind(raw.kind))?;
        let end = raw
            .model
            .iter()
            .position(|&c| c == 0)
            .unwrap_or(MODEL_NAME_LEN);
        let name = String::from_utf8_lossy(&raw.model[..end]).into_owned();
        let model = ModelKind::from_name(&name).ok_or(FormatError::UnknownModel(name))?;
        let profile = raw
            .risk_profile()
            .ok_or(FormatError::UnknownProfile(raw.profile))?;
        if usize::from(raw.record_len) != RECORD_LEN {
            return Err(FormatError::BadRecordSize(raw.record_len));
        }
        let (grid_u, grid_r) = (raw.grid_u, raw.grid_r);
        if grid_u == 0 || grid_r == 0 {
            return Err(FormatError::BadRecord {
                index: 0,
                reason: format!("header grid {grid_u}x{grid_r} is empty"),
            });
        }
        let [u0_lo, u0_hi, r0_lo, r0_hi, s_lo, s_hi] = raw.ranges;
        Ok(Header {
            kind,
            model,
            profile,
            dt: raw.dt,
            t_lim: raw.t_lim,
            r_coll: raw.r_coll,
            grid_u,
            grid_r,
            u0: Interval::new(u0_lo, u0_hi),
            r0: Interval::new(r0_lo, r0_hi),
            obstacle_speed: Interval::new(s_lo, s_hi),
            seed: raw.seed,
            generator: raw.generator,
            count: raw.count,
        })
    }

    /// The first field in which `self` (a file's header) differs from `want`, as
    /// (field, file value, wanted value).
    pub fn first_difference(&self, want: &Header) -> Option<(&'static str, String, String)> {
        macro_rules! cmp {
            ($field:ident, $name:expr) => {
                if self.$field != want.$field {
                    return Some((
                        $name,
                        format!("{:?}", self.$field),
                        format!("{:?}", want.$field),
                    ));
                }
            };
        }
        cmp!(kind, "file kind");
        cmp!(model, "model");
        cmp!(profile, "risk profile");
        cmp!(dt, "dt");
        cmp!(t_lim, "t_lim");
        cmp!(r_coll, "r_coll");
        cmp!(grid_u, "grid n_u");
        cmp!(grid_r, "grid n_r");
        cmp!(u0, "u0 range");
        cmp!(r0, "r0 range");
        cmp!(obstacle_speed, "obstacle speed range");
        cmp!(seed, "seed");
        cmp!(generator, "generator version");
        cmp!(count, "record count");
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use veer_core::obstacle::Obstacle;

    fn header() -> Header {
        Header::new(
            FileKind::Pool,
            ModelKind::Robot,
            RiskProfile::Authors,
            Grid::default(),
            42,
            0,
        )
    }

    #[test]
    fn header_round_trips_and_detects_damage() {
        let h = header();
        let b = h.to_bytes();
        assert_eq!(Header::from_bytes(&b).unwrap(), h);
        let mut bad = b;
        bad[0] = b'X';
        assert!(matches!(
            Header::from_bytes(&bad),
            Err(FormatError::File(FileError::BadMagic { .. }))
        ));
        let mut bad = b;
        bad[8] = 9;
        assert!(matches!(
            Header::from_bytes(&bad),
            Err(FormatError::File(FileError::UnsupportedVersion {
                found: 9
            }))
        ));
        let mut bad = b;
        bad[70] ^= 1;
        assert!(matches!(
            Header::from_bytes(&bad),
            Err(FormatError::File(FileError::HeaderChecksum { .. }))
        ));
        assert!(matches!(
            Header::from_bytes(&b[..50]),
            Err(FormatError::File(FileError::TruncatedHeader { len: 50 }))
        ));
        assert!(matches!(
            Header::from_bytes(b"hello"),
            Err(FormatError::File(FileError::BadMagic { .. }))
        ));
        let other = Header { seed: 43, ..h };
        assert_eq!(h.first_difference(&other).map(|d| d.0), Some("seed"));
        // The profile is stored (byte 11), read back, and named by first_difference.
        let paper = Header::new(
            FileKind::Pool,
            ModelKind::Robot,
            RiskProfile::PaperText,
            Grid::default(),
            42,
            0,
        );
        let pb = paper.to_bytes();
        assert_eq!((b[11], pb[11]), (1, 0));
        assert_eq!(Header::from_bytes(&pb).unwrap(), paper);
        assert_eq!(paper.generator, 1);
        assert_eq!(
            h.first_difference(&paper).map(|d| d.0),
            Some("risk profile")
        );
        // A format-1 file (byte 11 reserved as 0) reads as paper-text.
        let mut v1 = pb;
        v1[8] = 1;
        let crc = crc32fast::hash(&v1[..92]);
        v1[92..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(
            Header::from_bytes(&v1).unwrap().profile,
            RiskProfile::PaperText
        );
        // An unknown profile byte is refused.
        let mut bad = pb;
        bad[11] = 7;
        let crc = crc32fast::hash(&bad[..92]);
        bad[92..].copy_from_slice(&crc.to_le_bytes());
        assert!(matches!(
            Header::from_bytes(&bad),
            Err(FormatError::UnknownProfile(7))
        ));
        assert_eq!(h.first_difference(&h), None);
    }

    #[test]
    fn record_round_trips_and_zeroes_unused_slots() {
        let o = Obstacle::new(1.0, -2.0, 3.0, 0.5).unwrap();
        let r = Record {
            u0: 1.5,
            r0: -0.05,
            n_obst: 1,
            hits: 17,
            obstacles: [o, o, o],
        };
        let b = r.to_bytes();
        assert!(b[28..].iter().all(|&x| x == 0));
        let back = Record::from_bytes(&b, 0, 121).unwrap();
        assert_eq!(back.used_obstacles(), &[o]);
        assert_eq!(back.obstacles[1], Obstacle::default());
        assert_eq!((back.u0, back.r0, back.hits), (1.5, -0.05, 17));
        let mut bad = b;
        bad[8] = 4;
        assert!(Record::from_bytes(&bad, 3, 121).is_err());
        assert!(Record::from_bytes(&b, 0, 10).is_err());
    }
}
