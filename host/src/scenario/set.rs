//! Scenario sets: the one loader of a scenario file for evaluation, training's validation,
//! quantization's calibration and every `veer-sim` run.
//!
//! A [`ScenarioSet`] holds a file's records (with their CR) and the scenarios veer-core
//! validated from them, in file order, with the model, risk profile and CR grid they were made
//! under. It is made by one of three constructors, one per kind of input:
//!
//! - [`ScenarioSet::open`]: a VEERSCEN file on disk (pool or validation set, memory-mapped),
//!   held to the read rules and to the kind and model a command expects (`veer-train`: `eval`,
//!   `quantize --calibrate`, training's validation, a study's final evaluation). Errors are
//!   [`FormatError`]s naming the file and what it is (`validation set data/x.val: …`).
//! - [`ScenarioSet::read`]: any scenario file, told apart by its first bytes: a VEERSCEN file
//!   (pool or validation set) held to the read rules, or JSON Lines (CR recomputed under the
//!   rules' profile) (`veer-sim run` and `sweep`). Errors are [`SetError`]s.
//! - [`ScenarioSet::from_bytes`]: a VEERSCEN file held in memory, such as the point-mass
//!   validation set embedded in veer-sim.
//!
//! [`ScenarioSet::truncate`] keeps a prefix (`--limit`); a validation set's records are shuffled
//! when it is made, so any prefix is a representative subset.

use super::format::{
    self, check_rules, FileKind, FormatError, Header, Identity, ReadRules, Record, MAGIC,
};
use super::jsonl::{self, JsonlError};
use super::pool::{self, ScenarioFile};
use crate::input::Limit;
use crate::model::ModelKind;
use std::path::{Path, PathBuf};
use veer_core::preset::{Preset, RiskProfile};
use veer_core::risk::Grid;
use veer_core::scenario::Scenario;

/// Where an input came from: a path, or bytes embedded in the binary.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// A file on disk.
    File(PathBuf),
    /// Embedded at build time (the name of the data file).
    Embedded(&'static str),
}

impl Origin {
    /// The path shown in messages.
    pub fn path(&self) -> PathBuf {
        match self {
            Origin::File(p) => p.clone(),
            Origin::Embedded(name) => PathBuf::from(format!("{name} (embedded)")),
        }
    }
}

/// What a command expects of a VEERSCEN file beyond the read rules ([`ScenarioSet::open`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Expect {
    /// The file's kind (`None`: a pool or a validation set).
    pub kind: Option<FileKind>,
    /// The file's model (`None`: any).
    pub model: Option<ModelKind>,
    /// Keep only the first `n` records (`--limit`): all are read and checked as records, only
    /// these become scenarios.
    pub limit: Option<usize>,
}

impl Expect {
    /// A validation set of `model` (training's validation, a study's final evaluation).
    pub fn validation(model: ModelKind) -> Self {
        Expect {
            kind: Some(FileKind::Validation),
            model: Some(model),
            limit: None,
        }
    }

    /// Any VEERSCEN file, its first `limit` records if given.
    pub fn any(limit: Option<usize>) -> Self {
        Expect {
            limit,
            ..Expect::default()
        }
    }
}

/// Errors of [`ScenarioSet::read`] and [`ScenarioSet::from_bytes`]; every variant names its file.
#[derive(Debug, thiserror::Error)]
pub enum SetError {
    /// The file could not be read.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        error: std::io::Error,
    },
    /// A VEERSCEN file that does not parse or does not meet the read rules.
    #[error("{path}: {error}")]
    Format {
        /// The file.
        path: PathBuf,
        /// The reason.
        error: FormatError,
    },
    /// A JSON Lines file that does not parse (the message names file and line).
    #[error(transparent)]
    Jsonl(#[from] JsonlError),
    /// Neither a VEERSCEN file nor JSON Lines.
    #[error("{0}: not a scenario file (neither a VEERSCEN pool / validation set nor JSON Lines)")]
    UnknownFormat(PathBuf),
    /// A file with no scenario.
    #[error("{0}: no scenarios")]
    Empty(PathBuf),
}

/// A scenario set, validated: records (with their CR) and scenarios, in file order (module docs).
#[derive(Debug, Clone)]
pub struct ScenarioSet {
    origin: Origin,
    header: Option<Header>,
    model: ModelKind,
    profile: RiskProfile,
    cells: u32,
    records: Vec<Record>,
    scenarios: Vec<Scenario>,
    warnings: Vec<String>,
}

impl ScenarioSet {
    /// Opens a VEERSCEN file (pool or validation set) held to `rules` and `expect`
    /// ([`ScenarioFile::open_expecting`]), reads every record and validates the first
    /// `expect.limit` (all if `None`) as scenarios. A set without a scenario (an empty file,
    /// `--limit 0`) is [`FormatError::Empty`]: its success ratio would be 0/0.
    pub fn open(path: &Path, expect: Expect, rules: ReadRules) -> Result<Self, FormatError> {
        let f = ScenarioFile::open_expecting(path, expect.kind, expect.model, rules)?;
        let header = *f.header();
        let mut records = f.read_all()?;
        if let Some(n) = expect.limit {
            records.truncate(n);
        }
        if records.is_empty() {
            return Err(FormatError::Empty.in_file(header.kind.name(), path));
        }
        let scenarios =
            format::scenarios(&records).map_err(|e| e.in_file(header.kind.name(), path))?;
        Ok(ScenarioSet {
            origin: Origin::File(path.to_path_buf()),
            header: Some(header),
            model: header.model,
            profile: rules.profile,
            cells: header.cells(),
            records,
            scenarios,
            warnings: vec![],
        })
    }

    /// Reads a VEERSCEN file (pool or validation set) held to `rules` (its profile and preset,
    /// [`check_rules`]), or a JSON Lines file (CR recomputed under the rules' profile), told
    /// apart by the first bytes. A file without scenarios is [`SetError::Empty`].
    pub fn read(path: &Path, rules: ReadRules) -> Result<Self, SetError> {
        let bytes = crate::input::read(path, Limit::SCENARIOS).map_err(|error| SetError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        let origin = Origin::File(path.to_path_buf());
        if bytes.starts_with(&MAGIC) {
            return Self::from_veerscen(origin, &bytes, rules);
        }
        let first = bytes.iter().find(|b| !b.is_ascii_whitespace());
        if first != Some(&b'{') {
            return Err(SetError::UnknownFormat(path.to_path_buf()));
        }
        let profile = rules.profile;
        let imported = jsonl::import_bytes(&bytes, path, Grid::default(), None, profile)?;
        Self::checked(
            origin,
            None,
            imported.model,
            profile,
            Grid::default().cells(),
            imported.records,
            imported.warnings,
        )
    }

    /// A VEERSCEN file held in memory (e.g. `include_bytes!`), named `name` in messages, with
    /// the checks of [`ScenarioSet::read`].
    pub fn from_bytes(
        name: &'static str,
        bytes: &[u8],
        rules: ReadRules,
    ) -> Result<Self, SetError> {
        Self::from_veerscen(Origin::Embedded(name), bytes, rules)
    }

    fn from_veerscen(origin: Origin, bytes: &[u8], rules: ReadRules) -> Result<Self, SetError> {
        let bad = |error| SetError::Format {
            path: origin.path(),
            error,
        };
        let (header, records) = pool::read_bytes(bytes).map_err(bad)?;
        check_rules(&header, rules).map_err(bad)?;
        Self::checked(
            origin,
            Some(header),
            header.model,
            rules.profile,
            header.cells(),
            records,
            vec![],
        )
    }

    fn checked(
        origin: Origin,
        header: Option<Header>,
        model: ModelKind,
        profile: RiskProfile,
        cells: u32,
        records: Vec<Record>,
        warnings: Vec<String>,
    ) -> Result<Self, SetError> {
        if records.is_empty() {
            return Err(SetError::Empty(origin.path()));
        }
        let scenarios = format::scenarios(&records).map_err(|error| SetError::Format {
            path: origin.path(),
            error,
        })?;
        Ok(ScenarioSet {
            origin,
            header,
            model,
            profile,
            cells,
            records,
            scenarios,
            warnings,
        })
    }

    /// The identity of its scenarios (what a resumed training checks).
    pub fn identity(&self) -> Identity {
        Identity::of(self.records().iter().copied())
    }

    /// Where the set came from.
    pub fn origin(&self) -> &Origin {
        &self.origin
    }

    /// The path shown in messages.
    pub fn path(&self) -> PathBuf {
        self.origin.path()
    }

    /// The VEERSCEN header (`None` for JSON Lines).
    pub fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }

    /// The dynamics model.
    pub fn model(&self) -> ModelKind {
        self.model
    }

    /// The risk profile the scenarios were made under (and are run under: collision distance).
    pub fn profile(&self) -> RiskProfile {
        self.profile
    }

    /// CR grid cells.
    pub fn cells(&self) -> u32 {
        self.cells
    }

    /// The model's preset in force under the set's profile.
    pub fn preset(&self) -> Preset {
        self.model.preset().with_profile(self.profile)
    }

    /// The records (with their CR).
    pub fn records(&self) -> &[Record] {
        &self.records
    }

    /// The scenarios, in file order.
    pub fn scenarios(&self) -> &[Scenario] {
        &self.scenarios
    }

    /// Reader warnings (JSON Lines: CR values recomputed by veer-core).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Number of scenarios.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Keeps the first `n` scenarios.
    pub fn truncate(&mut self, n: usize) {
        self.records.truncate(n);
        self.scenarios.truncate(n);
    }
}
