//! # veer-sim
//!
//! The closed loop of a veer controller against its plant, with sensor emulation, and the
//! host tools around it.
//!
//! no_std and allocation-free (`--no-default-features`; the firmware runs this very code):
//! - [`closed_loop`]: veer-core's `Controller` (f32 or int8 policy) against the plant
//!   (veer-core dynamics + linear obstacles, veer-core's episode rules), in fixed steps.
//! - [`sensor`]: the noise models between plant and controller (multiplicative, additive,
//!   dropout).
//! - [`rng`]: ChaCha8 streams per scenario and Box–Muller Gaussians, bit-identical on x86_64 and
//!   thumbv7em.
//! - [`embedded`]: the shipped actor and validation set as bytes.
//! - [`lines`]: the closed-loop cross-check (the first scenarios of a VEERSCEN file under four
//!   sensors, one line each), printed by the firmware's `closedloop` and `veer-sim firmware-lines`.
//!
//! With the default `std` feature:
//! - [`batch`]: scenario sets through the closed loop on threads, and their summary: the one
//!   evaluator of veer-train and veer-sim.
//! - [`run`]: an actor file (the one actor reader) on a scenario set (veer-host's one loader):
//!   batches on threads, the noiseless evaluation, summaries, traces, noise sweeps, plots; what
//!   the `veer-sim` CLI (`run`, `sweep`) and veer-train's `eval` and studies run.
//! - [`test_bench`]: the dynamics models open loop: fixed inputs and the standard ship
//!   maneuvering tests (`veer-sim maneuver`).
//!
//! See the crate's README for the commands, noise models, determinism guarantee and formats.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod closed_loop;
pub mod embedded;
pub mod lines;
pub mod rng;
pub mod sensor;

#[cfg(feature = "std")]
pub mod batch;
#[cfg(feature = "std")]
pub mod run;
#[cfg(feature = "std")]
pub mod test_bench;
