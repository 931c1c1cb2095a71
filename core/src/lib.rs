//! # veer-core
//!
//! The `#![no_std]`, allocation-free heart of veer: every equation of the method lives here once
//! and is shared by the trainer (veer-train), the simulator (veer-sim) and robot firmware.
//!
//! - [`dynamics`]: the [`Dynamics`](dynamics::Dynamics) trait with the paper's fixed-step update
//!   and three models: [`PointMass`](dynamics::PointMass), [`Bicycle`](dynamics::Bicycle) (the
//!   mobile robot) and [`Kvlcc2`](dynamics::Kvlcc2) (the MMG tanker).
//! - [`model`]: the three models by name ([`ModelKind`](model::ModelKind)).
//! - [`obstacle`]: linear (constant-velocity) obstacles.
//! - [`cpa`]: DCPA/TCPA, by the zero-input prediction and in closed form for straight lines.
//! - [`observation`]: the paper's state vector with N_max = 3 slots.
//! - [`risk`]: the collision-risk metric (share of the constant-action grid that collides).
//! - [`scenario`] and [`episode`]: a scenario and the episode rules (reward, termination).
//! - [`scenario_file`]: the byte layout of scenario files (96-byte header and 64-byte records,
//!   60 bytes in format versions 1 and 2), shared by veer-host and the firmware.
//! - [`baseline`]: the deterministic rules of the random baseline box.
//! - [`policy`]: the actor's inference from a checksummed weights file, behind the
//!   [`Policy`](policy::Policy) trait: the f32 actor and the int8
//!   [`QuantizedActor`](policy::quantized::QuantizedActor).
//! - [`controller`]: own state + measured obstacles → observation → policy → physical command.
//!
//! ## Invariants
//! - No heap: every buffer has a size known at compile time; state and scratch live on the stack.
//! - No panics on any input: validated entry points return [`Error`]; the rest is total f32
//!   arithmetic without indexing that can fail.
//! - Deterministic: no randomness and no global state; the same inputs give the same bits (for a
//!   fixed math backend, see [`math`]).
#![no_std]
// `unsafe` only in `policy::dsp` (inline assembly, `cfg(veer_dsp)`) and `policy::sse2` (SSE2
// intrinsics, x86-64), one SAFETY comment per block.
#![deny(unsafe_code)]
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::indexing_slicing,
        clippy::panic
    )
)]

pub mod baseline;
pub mod controller;
pub mod cpa;
pub mod dynamics;
pub mod episode;
pub mod error;
mod limits;
pub mod math;
pub mod model;
pub mod observation;
pub mod obstacle;
pub mod policy;
pub mod preset;
pub mod risk;
#[cfg(feature = "rng")]
pub mod rng;
pub mod scenario;
pub mod scenario_file;
pub mod state;

#[cfg(feature = "std")]
extern crate std;

pub use error::Error;
