//! The one error type of veer-core.
//!
//! Every fallible entry point returns [`Error`]; nothing in the crate panics on input.

use crate::limits::MAX_OBSTACLES;
use core::fmt;

/// What was wrong with an input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Error {
    /// A value that must be finite was NaN or infinite. The payload names the quantity.
    NonFinite(&'static str),
    /// A finite value outside its documented domain (e.g. a negative speed, a zero step).
    OutOfRange(&'static str),
    /// A finite position, speed or rate larger in magnitude than
    /// [`MAX_INPUT`](crate::limits::MAX_INPUT), the bound of every observation input.
    BeyondBound(&'static str),
    /// A scenario had no obstacle; at least one is required.
    NoObstacles,
    /// More obstacles than a scenario holds ([`crate::scenario::MAX_OBSTACLES`]).
    TooManyObstacles {
        /// How many were given.
        given: usize,
    },
    /// A collision-risk grid with zero actions along an axis.
    EmptyGrid,
    /// The episode has already ended; start a new one.
    EpisodeOver,
    /// A weights file does not start with the expected magic bytes.
    BadMagic,
    /// A weights file of a format version this build does not read.
    UnsupportedVersion {
        /// The version in the file.
        found: u16,
    },
    /// A weights file shorter than its header or its declared shapes need.
    Truncated,
    /// A weights file whose shapes are impossible (zero or too wide layers, wrong layer count).
    BadShape,
    /// A weights file whose CRC-32 does not match its contents.
    Checksum,
    /// An f32 weights file with a parameter that is NaN or infinite (index in file order: per
    /// layer W row-major, then b).
    NonFiniteWeight {
        /// The parameter's index.
        index: u32,
    },
    /// An int8 actor file with a weight of −128, a scale that is not finite and positive, a
    /// multiplier outside [2³⁰, 2³¹) (and not 0), or a shift outside −31 ..= 30.
    BadQuantization,
    /// An input vector of the wrong length for the policy.
    WrongInputLen {
        /// What the policy takes.
        expected: usize,
        /// What was given.
        given: usize,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NonFinite(what) => write!(f, "{what} is not finite"),
            Error::OutOfRange(what) => write!(f, "{what} is out of range"),
            Error::BeyondBound(what) => write!(
                f,
                "{what} is beyond ±{:e}, the largest magnitude veer accepts",
                crate::limits::MAX_INPUT
            ),
            Error::NoObstacles => write!(f, "a scenario needs at least one obstacle"),
            Error::TooManyObstacles { given } => write!(
                f,
                "{given} obstacles given, a scenario holds at most {MAX_OBSTACLES}"
            ),
            Error::EmptyGrid => write!(
                f,
                "the collision-risk grid needs at least one action per axis"
            ),
            Error::EpisodeOver => write!(f, "the episode has ended"),
            Error::BadMagic => write!(f, "not a veer weights file (bad magic)"),
            Error::UnsupportedVersion { found } => {
                write!(f, "weights file version {found} is not supported")
            }
            Error::Truncated => write!(f, "weights file is truncated"),
            Error::BadShape => write!(f, "weights file declares impossible layer shapes"),
            Error::Checksum => write!(f, "weights file checksum mismatch (corrupted)"),
            Error::NonFiniteWeight { index } => write!(
                f,
                "weights file parameter {index} (in file order) is NaN or infinite"
            ),
            Error::BadQuantization => write!(
                f,
                "int8 actor file has an invalid weight, scale, multiplier or shift"
            ),
            Error::WrongInputLen { expected, given } => {
                write!(f, "policy takes {expected} inputs, {given} given")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for Error {}

/// Returns `Ok(x)` if `x` is finite, else [`Error::NonFinite`] naming `what`.
#[inline]
pub(crate) fn finite(x: f32, what: &'static str) -> Result<f32, Error> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::NonFinite(what))
    }
}
