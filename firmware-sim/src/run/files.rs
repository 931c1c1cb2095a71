//! Actor files (the one reader of VEERACTR / VEERQACT files, by their magic bytes), their pairing
//! with a scenario set (veer-host's [`ScenarioSet`], the one loader of scenario files), writing
//! text outputs atomically.

use super::*;
use veer_host::input::{self, Limit};

/// An actor file's bytes, checked to parse.
#[derive(Debug, Clone)]
pub struct ActorFile {
    /// Where it came from.
    pub source: Origin,
    bytes: Vec<u8>,
}

impl ActorFile {
    /// Reads and checks an actor file (VEERACTR or VEERQACT, by its magic).
    pub fn read(path: &Path) -> Result<Self, SimError> {
        let bytes = input::read(path, Limit::ACTOR).map_err(io_error(path))?;
        Self::from_bytes(Origin::File(path.to_path_buf()), bytes)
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
        Self::from_bytes(Origin::Embedded(name), bytes.to_vec())
    }

    /// Checks `bytes` as an actor file (VEERACTR or VEERQACT, by its magic) from `source`: the
    /// one parser behind [`ActorFile::read`], [`ActorFile::embedded`] and veer-train's readers
    /// (which turn an ONNX model into VEERACTR bytes first).
    pub fn from_bytes(source: Origin, bytes: Vec<u8>) -> Result<Self, SimError> {
        AnyActor::from_bytes(&bytes).map_err(|error| SimError::Actor {
            path: source.path(),
            error,
        })?;
        Ok(ActorFile { source, bytes })
    }

    /// Whether `bytes` start with an actor file's magic (VEERACTR or VEERQACT), so that
    /// [`ActorFile::from_bytes`] reads them rather than another importer.
    pub fn has_magic(bytes: &[u8]) -> bool {
        bytes.starts_with(&veer_core::policy::weights::MAGIC)
            || bytes.starts_with(&veer_core::policy::quantized::MAGIC)
    }

    /// The file's bytes (VEERACTR or VEERQACT).
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// The parsed actor (borrowing the bytes).
    pub fn actor(&self) -> AnyActor<'_> {
        // Checked in `from_bytes`; parsing is deterministic.
        AnyActor::from_bytes(&self.bytes).expect("checked when read")
    }
}

/// The embedded point-mass validation set ([`embedded::VALIDATION`], made under `authors`, the
/// default profile).
pub fn embedded_set() -> Result<ScenarioSet, SimError> {
    let rules = veer_host::scenario::format::ReadRules::default();
    Ok(ScenarioSet::from_bytes(
        "data/point-mass.val",
        embedded::VALIDATION,
        rules,
    )?)
}

/// Checks that `actor` fits the scenarios' model (name and observation length).
pub fn check_pair(actor: &ActorFile, set: &ScenarioSet) -> Result<(), SimError> {
    let a = actor.actor();
    if !a.model().is_empty() && a.model() != set.model().name() {
        return Err(SimError::ModelMismatch {
            path: actor.source.path(),
            actor: a.model().into(),
            scenarios_path: set.path(),
            scenarios: set.model(),
        });
    }
    let expected = veer_core::observation::Observation::len_for(&set.preset());
    if a.input_len() != expected {
        return Err(SimError::InputLen {
            path: actor.source.path(),
            model: set.model(),
            expected,
            given: a.input_len(),
        });
    }
    Ok(())
}

/// Writes `parts` concatenated to `path` by veer-host's output rule ([`veer_host::output`]: a
/// temporary file beside it, then rename).
pub fn write_text(path: &Path, parts: &[&str]) -> Result<(), SimError> {
    veer_host::output::write_atomically(path, |w| {
        for p in parts {
            w.write_all(p.as_bytes())?;
        }
        Ok(())
    })
    .map_err(|e| SimError::Io {
        path: e.path,
        error: e.error,
    })
}
