//! Actor and scenario files: reading and checking them (and their pairing), writing text
//! outputs atomically.

use super::*;

/// Where a file came from: a path, or the bytes embedded in the binary.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// A file on disk.
    File(PathBuf),
    /// Embedded at build time (the name of the data file).
    Embedded(&'static str),
}

impl Source {
    /// The path shown in messages.
    pub fn path(&self) -> PathBuf {
        match self {
            Source::File(p) => p.clone(),
            Source::Embedded(name) => PathBuf::from(format!("{name} (embedded)")),
        }
    }
}

/// An actor file's bytes, checked to parse.
#[derive(Debug, Clone)]
pub struct ActorFile {
    /// Where it came from.
    pub source: Source,
    bytes: Vec<u8>,
}

impl ActorFile {
    /// Reads and checks an actor file (VEERACTR or VEERQACT, by its magic).
    pub fn read(path: &Path) -> Result<Self, SimError> {
        let bytes = std::fs::read(path).map_err(io_error(path))?;
        Self::from_bytes(Source::File(path.to_path_buf()), bytes)
    }

    /// The embedded actor (see [`embedded::ACTOR`]).
    pub fn embedded() -> Result<Self, SimError> {
        let (name, bytes) = embedded::ACTOR.ok_or_else(|| {
            SimError::Usage(
                "this build has no embedded actor (neither data/point-mass.actor.q8 nor \
                 data/point-mass.actor.veer was in the checkout when it was built): give --actor FILE"
                    .into(),
            )
        })?;
        Self::from_bytes(Source::Embedded(name), bytes.to_vec())
    }

    fn from_bytes(source: Source, bytes: Vec<u8>) -> Result<Self, SimError> {
        AnyActor::from_bytes(&bytes).map_err(|error| SimError::Actor {
            path: source.path(),
            error,
        })?;
        Ok(ActorFile { source, bytes })
    }

    /// The parsed actor (borrowing the bytes).
    pub fn actor(&self) -> AnyActor<'_> {
        // Checked in `from_bytes`; parsing is deterministic.
        AnyActor::from_bytes(&self.bytes).expect("checked when read")
    }
}

/// A scenario set, validated: records (with their CR) and scenarios, in file order.
#[derive(Debug, Clone)]
pub struct ScenarioSet {
    /// Where it came from.
    pub source: Source,
    /// The dynamics model.
    pub model: ModelKind,
    /// The risk profile the scenarios were made under (and are run under: collision distance).
    pub profile: RiskProfile,
    /// CR grid cells.
    pub cells: u32,
    /// The records.
    pub records: Vec<Record>,
    /// The scenarios.
    pub scenarios: Vec<Scenario>,
    /// Reader warnings (JSON Lines: CR values recomputed by veer-core).
    pub warnings: Vec<String>,
}

impl ScenarioSet {
    /// Reads a VEERSCEN file (pool or validation set) held to `rules` (its profile and preset,
    /// [`check_rules`](veer_host::scenario::format::check_rules)), or a JSON
    /// Lines file (CR recomputed under the rules' profile), told apart by the first bytes.
    pub fn read(path: &Path, rules: ReadRules) -> Result<Self, SimError> {
        let profile = rules.profile;
        let bytes = std::fs::read(path).map_err(io_error(path))?;
        let source = Source::File(path.to_path_buf());
        if bytes.starts_with(&SCENARIO_MAGIC) {
            return Self::from_veerscen(source, &bytes, rules);
        }
        let first = bytes.iter().find(|b| !b.is_ascii_whitespace());
        if first != Some(&b'{') {
            return Err(SimError::UnknownScenarioFormat(path.to_path_buf()));
        }
        let imported = jsonl::import(path, Grid::default(), None, profile)?;
        Self::from_records(
            source,
            imported.model,
            profile,
            Grid::default().cells(),
            imported.records,
            imported.warnings,
        )
    }

    /// The embedded point-mass validation set (made under `authors`, the default profile).
    pub fn embedded() -> Result<Self, SimError> {
        Self::from_veerscen(
            Source::Embedded("data/point-mass.val"),
            embedded::VALIDATION,
            ReadRules::default(),
        )
    }

    fn from_veerscen(source: Source, bytes: &[u8], rules: ReadRules) -> Result<Self, SimError> {
        let bad = |error| SimError::Scenarios {
            path: source.path(),
            error,
        };
        let (header, records) = pool::read_bytes(bytes).map_err(bad)?;
        veer_host::scenario::format::check_rules(&header, rules).map_err(bad)?;
        Self::from_records(
            source,
            header.model,
            rules.profile,
            header.cells(),
            records,
            vec![],
        )
    }

    fn from_records(
        source: Source,
        model: ModelKind,
        profile: RiskProfile,
        cells: u32,
        records: Vec<Record>,
        warnings: Vec<String>,
    ) -> Result<Self, SimError> {
        if records.is_empty() {
            return Err(SimError::NoScenarios(source.path()));
        }
        let scenarios = veer_host::scenario::format::scenarios(&records).map_err(|error| {
            SimError::Scenarios {
                path: source.path(),
                error,
            }
        })?;
        Ok(ScenarioSet {
            source,
            model,
            profile,
            cells,
            records,
            scenarios,
            warnings,
        })
    }

    /// Keeps the first `n` scenarios.
    pub fn truncate(&mut self, n: usize) {
        self.records.truncate(n);
        self.scenarios.truncate(n);
    }

    /// The model's preset under the set's profile.
    pub fn preset(&self) -> Preset {
        self.model.preset().with_profile(self.profile)
    }
}

/// Checks that `actor` fits the scenarios' model (name and observation length).
pub fn check_pair(actor: &ActorFile, set: &ScenarioSet) -> Result<(), SimError> {
    let a = actor.actor();
    if !a.model().is_empty() && a.model() != set.model.name() {
        return Err(SimError::ModelMismatch {
            path: actor.source.path(),
            actor: a.model().into(),
            scenarios_path: set.source.path(),
            scenarios: set.model,
        });
    }
    let expected = veer_core::observation::Observation::len_for(&set.preset());
    if a.input_len() != expected {
        return Err(SimError::InputLen {
            path: actor.source.path(),
            model: set.model,
            expected,
            given: a.input_len(),
        });
    }
    Ok(())
}

/// Writes `parts` concatenated to `path` atomically (temporary file beside it, then rename).
pub fn write_text(path: &Path, parts: &[&str]) -> Result<(), SimError> {
    pool::write_atomically(path, |w| {
        for p in parts {
            w.write_all(p.as_bytes())?;
        }
        Ok(())
    })
    .map_err(|e| match e {
        FormatError::Io { path, error } => SimError::Io { path, error },
        error => SimError::Scenarios {
            path: path.to_path_buf(),
            error,
        },
    })
}
