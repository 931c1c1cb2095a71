//! The closed-loop cross-check: one text line per (scenario, noise model), printed by the
//! firmware's `closedloop` binary on QEMU and by `veer-sim firmware-lines` on the host through
//! this one function, [`write_lines`], so the two outputs can be diffed bit for bit.
//!
//! The run: the first [`SCENARIOS`] records of a VEERSCEN file (the shipped
//! `data/point-mass.val`, decoded by veer-core's [`veer_core::scenario_file`]), each played by
//! [`closed_loop::run_quiet`] under each of [`noises`] (noiseless, multiplicative σ_N = 0.1,
//! additive σ = 0.1 of d_scale / u_scale, dropout p = 0.5) with seed [`SEED`] (scenario i draws
//! from stream (SEED, i)). Point-mass files and actors only.
//!
//! Lines:
//! ```text
//! # veer closedloop n=<scenarios> seed=0
//! <index> <noise> <outcome> <control steps> <min distance> <final time>
//! ...
//! # end
//! ```
//! with noise `none`/`multiplicative`/`additive`/`dropout`, outcome `collision`/`passed`/
//! `time-cap`, and the min distance (m) and final time (s) as f32 bits in 8 hex digits.

use crate::closed_loop::{self, AnyActor, RunResult};
use crate::sensor::{NoiseError, SensorNoise};
use core::fmt;
use veer_core::controller::Controller;
use veer_core::dynamics::{Dynamics, PointMass};
use veer_core::episode::Outcome;
use veer_core::model::ModelKind;
use veer_core::preset::Preset;
use veer_core::scenario_file::{Difference, FileError, Header, Record};

/// Scenarios the firmware runs (the first records of the file).
pub const SCENARIOS: usize = 60;
/// The noise seed.
pub const SEED: u64 = 0;

/// What can go wrong in [`write_lines`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinesError {
    /// The actor file does not parse (or the controller rejects it).
    Actor(veer_core::Error),
    /// The scenario file's header or a record does not decode.
    File(FileError),
    /// The scenario file is not a point-mass file, or the actor is not a point-mass actor.
    NotPointMass,
    /// The scenario file was made under other preset values than the point mass's (stale CR).
    StalePreset(Difference),
    /// The file holds fewer records than asked for.
    TooFewRecords {
        /// Records asked for.
        wanted: usize,
    },
    /// A record is not a valid scenario.
    Scenario {
        /// Record index.
        index: usize,
        /// Why.
        error: veer_core::Error,
    },
    /// The closed loop failed.
    Run {
        /// Record index.
        index: usize,
        /// Why.
        error: veer_core::Error,
    },
    /// A noise level out of range (a bug: the levels are constants).
    Noise(NoiseError),
    /// The writer failed.
    Write,
}

impl fmt::Display for LinesError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LinesError::Actor(e) => write!(f, "actor: {e}"),
            LinesError::File(e) => match e.record_index() {
                Some(i) => write!(f, "scenario file: record {i}: {e}"),
                None => write!(f, "scenario file: {e}"),
            },
            LinesError::NotPointMass => write!(
                f,
                "the cross-check needs a point-mass scenario file and actor"
            ),
            LinesError::StalePreset(d) => write!(
                f,
                "scenario file: {} is {} in the file but {} in the point-mass preset",
                d.field, d.file, d.want
            ),
            LinesError::TooFewRecords { wanted } => {
                write!(f, "the scenario file holds fewer than {wanted} records")
            }
            LinesError::Scenario { index, error } => write!(f, "record {index}: {error}"),
            LinesError::Run { index, error } => write!(f, "scenario {index}: {error}"),
            LinesError::Noise(e) => write!(f, "{e}"),
            LinesError::Write => write!(f, "output failed"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for LinesError {}

impl From<fmt::Error> for LinesError {
    fn from(_: fmt::Error) -> Self {
        LinesError::Write
    }
}

/// The outcome's name in the lines and the CLI tables.
pub fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Collision => "collision",
        Outcome::Passed => "passed",
        Outcome::TimeCap => "time-cap",
    }
}

/// The four sensors of the cross-check, with their names.
pub fn noises(preset: &Preset) -> Result<[(&'static str, SensorNoise); 4], NoiseError> {
    Ok([
        ("none", SensorNoise::NONE),
        ("multiplicative", SensorNoise::multiplicative(0.1)?),
        ("additive", SensorNoise::additive_scaled(preset, 0.1)?),
        ("dropout", SensorNoise::dropout(0.5)?),
    ])
}

/// One result line (without the newline).
pub fn write_line(
    out: &mut impl fmt::Write,
    index: usize,
    noise: &str,
    r: &RunResult,
) -> fmt::Result {
    write!(
        out,
        "{index} {noise} {} {} {:08x} {:08x}",
        outcome_name(r.outcome),
        r.actions_taken,
        r.min_distance.to_bits(),
        r.time.to_bits()
    )
}

/// Record `index` of the scenario file `file` (header already checked by [`point_mass_file`]).
pub fn record(file: &[u8], header: &Header, index: usize) -> Result<Record, LinesError> {
    let b = header
        .record_bytes(file, index)
        .ok_or(LinesError::TooFewRecords {
            wanted: index.saturating_add(1),
        })?;
    Record::from_bytes(b, index as u64, header).map_err(LinesError::File)
}

/// The header of `file`, checked to be a point-mass file made under the point mass's preset.
pub fn point_mass_file(file: &[u8]) -> Result<Header, LinesError> {
    let h = Header::decode(file).map_err(LinesError::File)?;
    if h.model != ModelKind::PointMass {
        return Err(LinesError::NotPointMass);
    }
    match h.preset_difference(&PointMass::default().preset) {
        Some(d) => Err(LinesError::StalePreset(d)),
        None => Ok(h),
    }
}

/// The point-mass controller for the actor file `actor`, its plant under the risk profile of the
/// scenario file `header` (the episodes' collision distance).
pub fn controller<'a>(
    actor: &'a [u8],
    header: &Header,
) -> Result<Controller<AnyActor<'a>, PointMass>, LinesError> {
    let policy = AnyActor::from_bytes(actor).map_err(LinesError::Actor)?;
    if policy.model() != "point-mass" {
        return Err(LinesError::NotPointMass);
    }
    let mut model = PointMass::default();
    model.preset.profile = header.profile;
    Controller::new(policy, model).map_err(LinesError::Actor)
}

/// Runs the first `n` scenarios of `file` under the actor `actor` with each of [`noises`] and
/// writes the lines (header, one per (scenario, noise), `# end`), each followed by `\n`, to
/// `out`. `line` is called after every line (the firmware flushes there).
pub fn write_lines<W: fmt::Write>(
    actor: &[u8],
    file: &[u8],
    n: usize,
    out: &mut W,
    mut line: impl FnMut(&mut W),
) -> Result<(), LinesError> {
    let header = point_mass_file(file)?;
    let controller = controller(actor, &header)?;
    let sensors = noises(controller.model().preset()).map_err(LinesError::Noise)?;
    writeln!(out, "# veer closedloop n={n} seed={SEED}")?;
    line(out);
    for index in 0..n {
        let scenario = record(file, &header, index)?
            .scenario()
            .map_err(|error| LinesError::Scenario { index, error })?;
        for (name, noise) in &sensors {
            let r = closed_loop::run_quiet(&controller, &scenario, noise, SEED, index as u64)
                .map_err(|error| LinesError::Run { index, error })?;
            write_line(out, index, name, &r)?;
            writeln!(out)?;
            line(out);
        }
    }
    writeln!(out, "# end")?;
    line(out);
    Ok(())
}
