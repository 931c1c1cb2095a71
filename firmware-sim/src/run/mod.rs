//! Running an actor file on a scenario set (std): the actor file, runs on threads, the
//! noiseless evaluation, summaries, traces, noise sweeps and plots. The `veer-sim` CLI is a thin
//! layer over this module; veer-train's `eval`, `quantize` and studies use it too.
//!
//! Scenario files are read with veer-host's one loader ([`ScenarioSet`], re-exported here: the
//! binary VEERSCEN pool / validation format and the JSON Lines interchange), plots are
//! veer-host's; nothing of those formats is re-implemented here. Every output is written by
//! veer-host's output rule ([`veer_host::output`]: a temporary file beside the target, renamed
//! when complete), and every input is checked before the first output is written.
//!
//! - `files`: [`ActorFile`] (the one actor reader) and its pairing with a set ([`check_pair`]),
//!   [`write_text`].
//! - `runs`: [`NoiseKind`], [`run_set`] (a set through [`batch`] on threads), [`evaluate`] (the
//!   noiseless score, through [`batch::evaluate`]), [`trajectory`].
//! - `report`: [`summary`], the per-scenario table and CSV, [`TraceFormat`].
//! - `sweep`: [`parse_grid`], [`sweep`](fn@sweep) and its CSV, table and figure.
//!
//! The submodules share this module's imports (`use super::*`); their items are re-exported
//! here, so the paths are `veer_sim::run::…`.

use crate::batch;
use crate::closed_loop::{AnyActor, ControlStep, RunResult};
use crate::embedded;
use crate::sensor::{NoiseError, SensorNoise};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use veer_core::controller::Controller;
use veer_core::dynamics::Dynamics;
use veer_core::episode::Outcome;
use veer_core::policy::Policy;
use veer_core::preset::Preset;
use veer_core::scenario::{Scenario, MAX_OBSTACLES};
use veer_host::eval::Summary;
use veer_host::model::ModelKind;
#[cfg(feature = "plot")]
use veer_host::plot::PlotError;
pub use veer_host::scenario::set::{Origin, ScenarioSet, SetError};
use veer_host::with_model;

mod files;
mod report;
mod runs;
mod sweep;

pub use files::*;
pub use report::*;
pub use runs::*;
pub use sweep::*;

impl From<batch::RunError> for SimError {
    fn from(e: batch::RunError) -> Self {
        SimError::Episode {
            index: e.index,
            error: e.error,
        }
    }
}

impl From<veer_host::output::StdoutError> for SimError {
    fn from(e: veer_host::output::StdoutError) -> Self {
        SimError::Stdout(e)
    }
}

/// Everything that can go wrong on the host side; every variant names its file where it has one.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Standard output could not be written (a closed pipe ends the program quietly).
    #[error("{0}")]
    Stdout(#[source] veer_host::output::StdoutError),
    /// A file could not be read or written.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        error: std::io::Error,
    },
    /// The actor file is not a valid VEERACTR / VEERQACT file.
    #[error("{path}: not a valid veer actor file (VEERACTR f32 or VEERQACT int8): {error}")]
    Actor {
        /// The file.
        path: PathBuf,
        /// veer-core's reason (bad magic, truncated, checksum, shape, quantization …).
        error: veer_core::Error,
    },
    /// The actor does not fit the scenarios' model.
    #[error("{path}: the actor is for `{actor}`, the scenarios ({scenarios_path}) are for `{scenarios}`")]
    ModelMismatch {
        /// The actor file.
        path: PathBuf,
        /// The actor's model name.
        actor: String,
        /// The scenario file.
        scenarios_path: PathBuf,
        /// The scenarios' model.
        scenarios: ModelKind,
    },
    /// The actor's input length is not the model's observation length.
    #[error("{path}: the actor takes {given} inputs, `{model}` observations have {expected}")]
    InputLen {
        /// The actor file.
        path: PathBuf,
        /// The model.
        model: ModelKind,
        /// The observation length.
        expected: usize,
        /// The actor's input length.
        given: usize,
    },
    /// A scenario file that cannot be read, does not parse or holds no scenario (veer-host's
    /// loader, [`ScenarioSet::read`]; the message names the file).
    #[error(transparent)]
    Set(#[from] SetError),
    /// A noise parameter out of range.
    #[error(transparent)]
    Noise(#[from] NoiseError),
    /// A scenario whose episode failed (non-finite state or policy output).
    #[error("scenario {index}: {error}")]
    Episode {
        /// The scenario's index in its file.
        index: usize,
        /// veer-core's reason.
        error: veer_core::Error,
    },
    /// A plot could not be drawn.
    #[cfg(feature = "plot")]
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A bad combination of arguments.
    #[error("{0}")]
    Usage(String),
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> SimError + '_ {
    move |error| SimError::Io {
        path: path.to_path_buf(),
        error,
    }
}
