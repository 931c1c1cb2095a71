//! Policies: the actor network's inference, read without allocation from a weights file.
//!
//! - [`weights`]: the versioned, checksummed little-endian f32 weights format (`VEERACTR`),
//!   parsed from `&[u8]` (so firmware can `include_bytes!` it) into a zero-copy
//!   [`weights::Weights`] view.
//! - [`actor`]: the f32 [`actor::Actor`]: hidden layers ReLU, output tanh.
//! - [`quantized`]: the int8 [`quantized::QuantizedActor`], integer-only from the quantized input
//!   to the output layer's accumulators; its file format `VEERQACT` (layout, parsing, checks,
//!   writing) in [`quantized::format`].
//! - [`kernel`]: the int8 matrix–vector kernel and TFLite's fixed-point requantization (on
//!   `thumbv7em-*` targets `SMLALD`/`SMLAD`/`SMMULR` inline assembly, private module `dsp`; on x86-64
//!   SSE2 intrinsics, private module `sse2`, which also holds the f32 actor's product; each the
//!   portable Rust's integers or bits).
//! - private `int8`: the activation code range, zero point, widest layer and little-endian word
//!   reader that the int8 format, kernels and inference share (a leaf, so all import it
//!   downward; public as [`quantized::ACT_MAX`] etc.).
//!
//! Every policy implements [`Policy`], the one call a [`Controller`](crate::controller::Controller)
//! makes each control period.

pub mod actor;
#[cfg(veer_dsp)]
mod dsp;
mod int8;
pub mod kernel;
pub mod quantized;
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
mod sse2;
mod sum;
pub mod weights;

use crate::error::Error;
use crate::state::Action;

/// A deterministic policy μ(s) → a ∈ [−1, 1]².
pub trait Policy {
    /// Length of the observation the policy takes.
    fn input_len(&self) -> usize;

    /// The action for observation `obs`. Errors: [`Error::WrongInputLen`], or
    /// [`Error::NonFinite`] if an input is not finite.
    fn act(&self, obs: &[f32]) -> Result<Action, Error>;
}

impl<P: Policy + ?Sized> Policy for &P {
    fn input_len(&self) -> usize {
        (**self).input_len()
    }

    fn act(&self, obs: &[f32]) -> Result<Action, Error> {
        (**self).act(obs)
    }
}
