//! What the int8 actor's file format, kernels and inference all rely on: the activation code
//! range and zero point, the widest layer, the little-endian word reader and the row count of a
//! requantization call.
//!
//! A leaf: it imports nothing, so [`quantized`](super::quantized), [`kernel`](super::kernel)
//! and the private `dsp` and `sse2` kernels all import it downward. The public paths are the
//! re-exports in [`quantized`](super::quantized).
//!
//! ## Invariants
//! - Activation codes are i16 in [−[`ACT_MAX`], [`ACT_MAX`]] (−32768 is never produced). A
//!   hidden activation's real 0 is the lowest code, [`HIDDEN_ZERO_POINT`], so the clamp to this
//!   range is the ReLU.
//! - At most [`MAX_WIDTH`] inputs per layer: the kernels' sums stay inside i32 for that width
//!   (the bounds in [`kernel`](super::kernel)'s module docs) and the scratch buffers are that
//!   long.
//! - [`le`] is total: a slice of any other length than 4 reads as 0.

/// Widest layer of an int8 actor (the paper's 128; the f32 format allows 256). It sizes the
/// scratch buffers on the stack, the microcontroller's budget: 3 × 128 codes and accumulators.
pub const MAX_WIDTH: usize = 128;
/// Zero point of every hidden activation (real 0 ↔ code −32767).
pub const HIDDEN_ZERO_POINT: i32 = -ACT_MAX;
/// Activation codes (i16) lie in [−`ACT_MAX`, `ACT_MAX`].
pub const ACT_MAX: i32 = 32767;

/// The i32 of four little-endian bytes (0 for any other length).
pub(super) fn le(w: &[u8]) -> i32 {
    match w {
        &[a, b, c, d] => i32::from_le_bytes([a, b, c, d]),
        _ => 0,
    }
}

/// The rows that every slice of a requantization call holds: min(`dst.len()`, `acc.len()`, and
/// the word counts of `bias`, `multiplier` and `shift`).
pub(super) fn rows_in_all(
    acc: &[i32],
    bias: &[u8],
    multiplier: &[u8],
    shift: &[u8],
    dst: &[i16],
) -> usize {
    let words = bias.len().min(multiplier.len()).min(shift.len()) / 4;
    dst.len().min(acc.len()).min(words)
}
