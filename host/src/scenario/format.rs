//! The binary scenario-file format shared by pools and validation sets (docs/formats.md).
//!
//! A file is a 96-byte [`Header`] followed by fixed-size little-endian [`Record`]s of
//! [`RECORD_LEN`] bytes, each ending in its CRC-32 (format version 3; versions 1 and 2 are read,
//! with 60-byte records and no checksum). Record i of a pool is a pure function of (seed, i), see
//! [`super::generator`].
//!
//! The header type, its validation and the byte-level encoding are veer-core's
//! [`veer_core::scenario_file`], which the firmware uses too; this module adds what a host reader
//! checks beyond one header: the kind and model a command expects, the preset in force
//! ([`check_rules`]), record counts and torn tails, and the headers this build writes
//! ([`new_header`], which records the generator version).

use crate::model::ModelKind;
use std::path::PathBuf;
use veer_core::preset::{Preset, RiskProfile};
use veer_core::risk::Grid;

pub use veer_core::scenario_file::{
    Difference, FileError, FileKind, Header, Record, Value, FORMAT_VERSION, HEADER_LEN, MAGIC,
    MAX_GRID_CELLS, MODEL_NAME_LEN, RECORD_DATA_LEN, RECORD_LEN,
};

/// What identifies the scenarios a run used: how many records, and the CRC-32 of their bytes
/// (this build's record layout). A training records it in its checkpoint, and a resume refuses a
/// pool or validation set that holds other scenarios under the same path (issue 29, class E).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Identity {
    /// Records used.
    pub records: u64,
    /// CRC-32 of their bytes.
    pub crc32: u32,
}

impl Identity {
    /// The identity of `records`, in order.
    pub fn of(records: impl IntoIterator<Item = Record>) -> Self {
        let mut h = crc32fast::Hasher::new();
        let mut n = 0;
        for r in records {
            // The data bytes only: a CRC over data followed by its own CRC is the same constant
            // for every data, so hashing whole records would identify nothing but their count.
            h.update(r.to_bytes().get(..RECORD_DATA_LEN).unwrap_or(&[]));
            n += 1;
        }
        Identity {
            records: n,
            crc32: h.finalize(),
        }
    }
}

impl std::fmt::Display for Identity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} records, CRC-32 {:08x}", self.records, self.crc32)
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
    /// What veer-core's reader rejects in a header (veer-core's messages): shorter than a
    /// header, not a scenario file, an unsupported version, a bad checksum, an unknown kind,
    /// model or profile, a field out of bounds.
    #[error(transparent)]
    File(FileError),
    /// The file is a pool where a validation set was expected, or vice versa.
    #[error("expected a {expected}, the file is a {found}")]
    WrongKind {
        /// What the caller wanted.
        expected: FileKind,
        /// What the file is.
        found: FileKind,
    },
    /// The file is for another model.
    #[error("model mismatch: the file holds `{found}` scenarios, `{expected}` was requested")]
    ModelMismatch {
        /// What the caller wanted.
        expected: ModelKind,
        /// What the file holds.
        found: ModelKind,
    },
    /// The file was made under another risk profile than the one requested.
    #[error("risk profile mismatch: the file's scenarios and CR were made under `{}`, `{}` was requested (pass --profile {}, or rebuild the file under `{}`)", found.name(), expected.name(), found.name(), expected.name())]
    ProfileMismatch {
        /// What the caller wanted.
        expected: RiskProfile,
        /// What the file holds.
        found: RiskProfile,
    },
    /// A header value that CR depends on differs from the model's preset in force.
    #[error("{} is {} in the file but {} in the `{model}` preset in force: its CR values were computed under other rules (rebuild the file with this build, or pass --accept-file-preset to use it anyway)", diff.field, diff.file, diff.want)]
    PresetMismatch {
        /// The model.
        model: ModelKind,
        /// The field that differs, with the file's and the preset's value.
        diff: Difference,
    },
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
    /// A file (or the part of it a `--limit` keeps) without a scenario, where a set is needed.
    #[error("holds no scenarios: a validation or evaluation set needs at least one")]
    Empty,
    /// A record that is not a valid scenario.
    #[error("record {index}: {reason}")]
    BadRecord {
        /// Record index.
        index: u64,
        /// What is wrong.
        reason: String,
    },
    /// Any of the others, in a file the message names (what the file is for, and its path).
    #[error("{what} {}: {inner}", path.display())]
    InFile {
        /// What the file is to the command (`pool`, `validation set`, `calibration set`, …).
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// What is wrong with it (not a `source`: the message already holds it).
        inner: Box<FormatError>,
    },
    /// An existing file's header differs from the one a command would write.
    #[error("{}: existing file does not match this command: {} is {} in the file, {} requested (use another --out or delete the file)", path.display(), diff.field, diff.file, diff.want)]
    HeaderMismatch {
        /// The file.
        path: PathBuf,
        /// The field that differs, with the file's and the requested value.
        diff: Difference,
    },
}

impl FormatError {
    /// This error named as being about `path`, the command's `what` (an error that already names
    /// its file is returned as it is).
    pub fn in_file(self, what: &'static str, path: &std::path::Path) -> FormatError {
        match self {
            FormatError::Io { .. }
            | FormatError::HeaderMismatch { .. }
            | FormatError::InFile { .. } => self,
            other => FormatError::InFile {
                what,
                path: path.to_path_buf(),
                inner: Box::new(other),
            },
        }
    }

    /// The error without the file [`FormatError::in_file`] named (for matching on its kind).
    pub fn unnamed(&self) -> &FormatError {
        match self {
            FormatError::InFile { inner, .. } => inner,
            other => other,
        }
    }

    /// [`FormatError::unnamed`], by value.
    pub fn into_unnamed(self) -> FormatError {
        match self {
            FormatError::InFile { inner, .. } => *inner,
            other => other,
        }
    }
}

/// Header errors keep veer-core's type and message; a record error becomes
/// [`FormatError::BadRecord`], whose message leads with the record's index.
impl From<FileError> for FormatError {
    fn from(e: FileError) -> Self {
        match e.record_index() {
            Some(index) => FormatError::BadRecord {
                index,
                reason: e.to_string(),
            },
            None => FormatError::File(e),
        }
    }
}

/// Which of a scenario's values a file's header declares a range for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ranged {
    /// The agent's initial surge u₀.
    U0,
    /// The agent's initial yaw rate r₀.
    R0,
}

/// The first of the agent's initial values u₀, r₀ of `scenario` outside the range `preset`
/// draws it from (and a file made under `preset` declares in its header, docs/formats.md),
/// with the message; `None` if both lie inside. Obstacle speeds are not checked: the header's
/// speed range is what obstacles are drawn from before the `authors` placement scales their
/// velocities to the meeting geometry, so generated scenarios exceed it (2.24 m/s against the
/// point mass's [0, 2]).
pub fn outside_ranges(
    preset: &Preset,
    scenario: &veer_core::scenario::Scenario,
) -> Option<(Ranged, String)> {
    let a = scenario.agent();
    let out = |what: &str, x: f32, r: veer_core::preset::Interval| {
        format!(
            "{what} {x} is outside the range [{}, {}] that the {} preset (and so the file's header) declares",
            r.lo, r.hi, preset.name
        )
    };
    if !preset.u0.contains(a.twist.u) {
        return Some((Ranged::U0, out("u0", a.twist.u, preset.u0)));
    }
    if !preset.r0.contains(a.twist.r) {
        return Some((Ranged::R0, out("r0", a.twist.r, preset.r0)));
    }
    None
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

/// The header this build writes for a file of `model` under its SPEC preset with `profile`.
pub fn new_header(
    kind: FileKind,
    model: ModelKind,
    profile: RiskProfile,
    grid: Grid,
    seed: u64,
    count: u64,
) -> Header {
    header_with_preset(
        kind,
        model,
        &model.preset().with_profile(profile),
        grid,
        seed,
        count,
    )
}

/// The header this build writes for a file of `model` under an explicit preset (its profile
/// included), with the generator version of that profile.
pub fn header_with_preset(
    kind: FileKind,
    model: ModelKind,
    p: &Preset,
    grid: Grid,
    seed: u64,
    count: u64,
) -> Header {
    let generator = super::generator::generator_version(p.profile);
    Header::with_preset(kind, model, p, grid, seed, generator, count)
}

/// [`FormatError::ProfileMismatch`] unless the file was made under `profile`.
pub fn expect_profile(h: &Header, profile: RiskProfile) -> Result<(), FormatError> {
    if h.profile == profile {
        Ok(())
    } else {
        Err(FormatError::ProfileMismatch {
            expected: profile,
            found: h.profile,
        })
    }
}

/// Checks a file's header against `rules`: the profile ([`FormatError::ProfileMismatch`]), then,
/// unless the rules accept the file's preset, every preset value CR depends on against the
/// model's preset in force ([`FormatError::PresetMismatch`], naming the first that differs), so
/// that nothing trains or evaluates on CR values computed under other rules.
pub fn check_rules(h: &Header, rules: ReadRules) -> Result<(), FormatError> {
    expect_profile(h, rules.profile)?;
    if rules.accept_file_preset {
        return Ok(());
    }
    match h.preset_difference(&h.model.preset()) {
        None => Ok(()),
        Some(diff) => Err(FormatError::PresetMismatch {
            model: h.model,
            diff,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> Header {
        new_header(
            FileKind::Pool,
            ModelKind::Robot,
            RiskProfile::Authors,
            Grid::default(),
            42,
            0,
        )
    }

    #[test]
    fn headers_record_profile_and_generator() {
        let h = header();
        let b = h.to_bytes();
        assert_eq!(Header::decode(&b), Ok(h));
        // The profile is stored (byte 11), read back, and named by first_difference.
        let paper = new_header(
            FileKind::Pool,
            ModelKind::Robot,
            RiskProfile::PaperText,
            Grid::default(),
            42,
            0,
        );
        let pb = paper.to_bytes();
        assert_eq!((b[11], pb[11]), (1, 0));
        assert_eq!(Header::decode(&pb), Ok(paper));
        assert_eq!(paper.generator, 1);
        assert_eq!(
            h.first_difference(&paper).map(|d| d.field),
            Some("risk profile")
        );
        // A format-1 file (byte 11 reserved as 0) reads as paper-text.
        let mut v1 = pb;
        v1[8] = 1;
        v1[76] = 60; // 60-byte records before version 3
        let crc = crc32fast::hash(&v1[..92]);
        v1[92..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(
            Header::decode(&v1).map(|h| h.profile),
            Ok(RiskProfile::PaperText)
        );
        // A header error keeps veer-core's message; a record error leads with its index.
        let e = FormatError::from(Header::decode(&b[..50]).unwrap_err());
        assert!(matches!(
            e,
            FormatError::File(FileError::TruncatedHeader { len: 50 })
        ));
        let h = Header::decode(&b).unwrap();
        let e = FormatError::from(Record::from_bytes(&b[..10], 7, &h).unwrap_err());
        assert_eq!(e.to_string(), "record 7: 10 bytes, a record has 64");
    }

    #[test]
    fn check_rules_names_the_stale_field() {
        let mut h = header();
        assert!(check_rules(&h, RiskProfile::Authors.into()).is_ok());
        assert!(matches!(
            check_rules(&h, RiskProfile::PaperText.into()),
            Err(FormatError::ProfileMismatch { .. })
        ));
        h.t_lim *= 2.0;
        let e = check_rules(&h, RiskProfile::Authors.into()).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("t_lim is 20.0 in the file but 10.0"),
            "{e}"
        );
        let accept = ReadRules {
            profile: RiskProfile::Authors,
            accept_file_preset: true,
        };
        assert!(check_rules(&h, accept).is_ok());
    }
}
