//! # veer-host
//!
//! The host-side library that both CLIs share, `veer-train` (training) and `veer-sim` (the
//! closed loop): everything that needs `std` but neither the learner nor an ONNX runtime. Every
//! physical computation is veer-core's; this crate names models, reads and writes scenario files
//! and summarises evaluations.
//!
//! - [`cli`]: the arguments both CLIs take (`--profile`, `--accept-file-preset`, worker counts).
//! - [`model`]: the three dynamics models by name, and [`with_model!`] dispatch to generic code.
//! - [`scenario`]: the generator, pool files, the CR-targeted sampler, validation sets, JSON Lines
//!   and the authors' plain-text layout; [`scenario::set::ScenarioSet`], the one loader of a
//!   scenario file that every evaluation reads (both CLIs, training's validation, studies).
//! - [`env`]: the reinforcement-learning environment (reset/step over a pool's CR scenarios or
//!   the baseline box) that veer-train trains in and the Python package wraps.
//! - [`eval`]: success and minimum-distance statistics of a policy on a scenario set.
//! - [`input`]: reading input files within bounds (regular files only, each format's largest
//!   size).
//! - [`output`]: writing output files atomically, and standard output.
//! - [`progress`]: the progress bars' style.
//! - [`lock`]: one writer per run directory, study directory or pool.
//! - `plot` (feature `plot`): PNG figures (plotters).

// `unsafe` only for the read-only memory map of scenario files (`scenario::pool`), with its
// SAFETY comment.
#![deny(unsafe_code)]

pub mod cli;
pub mod env;
pub mod eval;
pub mod input;
pub mod lock;
pub mod model;
pub mod output;
#[cfg(feature = "plot")]
pub mod plot;
pub mod progress;
pub mod scenario;
