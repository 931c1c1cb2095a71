//! The int8 actor: integer-only inference over a `VEERQACT` file ([`format`]).
//!
//! Weights are int8; activations are int16 codes (TFLite's "16×8" mode), because the trained
//! actors are high-gain (pre-tanh values of ±25 are common) and int8 activations moved their
//! actions by 0.02 on average, four times the accuracy budget (docs/quantization.md).
//!
//! ## Arithmetic (TFLite / CMSIS-NN fully-connected rules)
//! - Input: feature i is quantized with its own scale sᵢ:
//!   qᵢ = clamp(round(xᵢ / sᵢ), −32767, 32767) (round half away from zero, zero point 0). The
//!   quantizer folds the per-feature scales into the first layer's weights, and likewise each
//!   hidden unit's scale into the next layer's, so every layer sees one integer vector.
//! - Weights: symmetric int8 in [−127, 127], one scale per output channel (row).
//! - Hidden layer l: acc_j = b_j + Σᵢ w_ji·xᵢ (i32, exact), then
//!   y_j = clamp(z + `multiply_by_quantized_multiplier`(acc_j, M_j, shift_j), −32767, 32767) with
//!   the zero point z = [`HIDDEN_ZERO_POINT`] = −32767: real 0 is the lowest code, so the clamp
//!   *is* the ReLU and all 65535 codes cover [0, max]. The input zero point's term −z·Σᵢ w_ji is
//!   folded into the stored bias b_j, so the kernel multiplies raw codes.
//! - Output layer: a_j = tanh(acc_j · s_j) in f32, with s_j = s_in·s_w,j stored per channel.
//!
//! Everything from the quantized input to the output layer's accumulator is integer arithmetic,
//! identical on every target: the host and a Cortex-M4F give the same bytes.
//!
//! ## Where things are
//! - [`format`]: the file layout, [`QuantizedWeights::parse`] (every check) and [`write()`].
//!   Its items are re-exported here, their established paths (`quantized::write`, …).
//! - This module: [`QuantizedActor`], the forward pass and the [`Policy`] impl.
//! - [`kernel`]: the matrix–vector product and the requantization it calls.
//!
//! ## Invariants
//! - The forward pass relies on what [`QuantizedWeights::parse`] checked and validates only the
//!   observation (length, finiteness); its slice reads are bounds-checked only so that no input
//!   can panic. It allocates nothing and uses a fixed stack.
//! - The fast requantization is chosen per layer once, in [`QuantizedActor::from_bytes`], and
//!   only where it gives the reference requantization's integers for every input.

pub mod format;

pub use format::{
    file_len, write, LayerParams, QuantizedLayer, QuantizedWeights, Requant, HEADER_LEN, MAGIC,
    VERSION, WEIGHT_MAX,
};
// Defined in the leaf `int8`, which the kernels import too; public here, their documented path.
pub use super::int8::{ACT_MAX, HIDDEN_ZERO_POINT, MAX_WIDTH};

use super::int8::le;
use super::kernel::{self, padded, weight_pairs};
use super::weights::MAX_LAYERS;
use super::Policy;
use crate::error::Error;
use crate::state::Action;

/// The int8 actor over a parsed `VEERQACT` file.
///
/// Stack use of [`forward`](QuantizedActor::forward): two i16 activation buffers and one i32
/// accumulator buffer of [`MAX_WIDTH`] entries (1 KiB) plus frames; the DSP and SSE2 kernels read
/// the input in place, the portable kernel adds its two 256-byte rows (measured on the M4:
/// 1,816 bytes, `firmware-sim/firmware/README.md`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuantizedActor<'a> {
    weights: QuantizedWeights<'a>,
    /// Per hidden layer: [`kernel::requantize_fast`] gives the reference's integers for every
    /// input (checked once in [`from_bytes`](QuantizedActor::from_bytes), not per row).
    fast: [bool; MAX_LAYERS],
}

/// Whether [`kernel::requantize_fast`] applies to hidden layer `layer` for every input: every
/// shift in −31 ..= 0 and, for every row, |b_j| + 32767·Σᵢ|w_ji| < 2³⁰ (so neither the bias
/// add saturates nor 2·acc overflows, whatever the activation codes in [−32767, 32767]).
fn fast_applies(layer: &QuantizedLayer<'_>) -> bool {
    let Requant::Hidden { shift, .. } = layer.requant else {
        return false;
    };
    let cp = padded(layer.rows, layer.cols).1;
    let shifts_ok = shift
        .chunks_exact(4)
        .take(layer.rows)
        .all(|s| (-31..=0).contains(&le(s)));
    if cp == 0 || !shifts_ok {
        return false;
    }
    let limit = 1u64 << 30;
    layer
        .packed
        .chunks_exact(2 * cp)
        .enumerate()
        .all(|(p, pair)| {
            let mut l1 = [0u64; 2];
            for (even, odd) in weight_pairs(pair) {
                l1[0] += u64::from(even.unsigned_abs());
                l1[1] += u64::from(odd.unsigned_abs());
            }
            l1.iter().enumerate().all(|(k, s)| {
                let bias = u64::from(layer.bias(2 * p + k).unsigned_abs());
                bias + s * (ACT_MAX as u64) < limit
            })
        })
}

impl<'a> QuantizedActor<'a> {
    /// An actor from the bytes of a `VEERQACT` file.
    pub fn from_bytes(bytes: &'a [u8]) -> Result<Self, Error> {
        let weights = QuantizedWeights::parse(bytes)?;
        let mut fast = [false; MAX_LAYERS];
        for (l, f) in fast.iter_mut().enumerate() {
            *f = weights.layer(l).is_some_and(|layer| fast_applies(&layer));
        }
        Ok(QuantizedActor { weights, fast })
    }

    /// The parsed file.
    pub fn weights(&self) -> &QuantizedWeights<'a> {
        &self.weights
    }

    /// The quantized input codes of `obs` (length n₀, finite): clamp(round(xᵢ / sᵢ), ±32767).
    pub fn quantize_input(&self, obs: &[f32], codes: &mut [i16]) -> Result<(), Error> {
        let n = self.weights.input_len();
        if obs.len() != n {
            return Err(Error::WrongInputLen {
                expected: n,
                given: obs.len(),
            });
        }
        if obs.iter().any(|x| !x.is_finite()) {
            return Err(Error::NonFinite("observation"));
        }
        for (i, (c, x)) in codes.iter_mut().zip(obs).enumerate() {
            let q = libm::roundf(x / self.weights.input_scale(i));
            *c = q.clamp(-(ACT_MAX as f32), ACT_MAX as f32) as i16;
        }
        Ok(())
    }

    /// The network output (after tanh) for `obs`, written into `out` (length 2).
    pub fn forward(&self, obs: &[f32], out: &mut [f32]) -> Result<(), Error> {
        let (mut codes_a, mut codes_b) = (Codes([0; MAX_WIDTH]), Codes([0; MAX_WIDTH]));
        // The layer's input and output; swapped as references, not as 256-byte arrays.
        let (mut a, mut b) = (&mut codes_a, &mut codes_b);
        let mut acc = [0i32; MAX_WIDTH];
        self.quantize_input(obs, &mut a.0)?;
        for l in 0..self.weights.layers() {
            let layer = self.weights.layer(l).ok_or(Error::BadShape)?;
            let (rp, cp) = padded(layer.rows, layer.cols);
            let x = a.0.get(..cp).ok_or(Error::BadShape)?;
            let acc = acc.get_mut(..rp).ok_or(Error::BadShape)?;
            // The whole layer in one kernel call.
            kernel::dot_rows(layer.packed, x, acc);
            let rows = layer.rows;
            match layer.requant {
                Requant::Hidden { multiplier, shift } => {
                    let dst = b.0.get_mut(..rows).ok_or(Error::BadShape)?;
                    if self.fast.get(l).copied().unwrap_or(false) {
                        // No saturation and no overflow on this layer (`fast_applies`).
                        kernel::requantize_hidden_rows(acc, layer.bias, multiplier, shift, dst);
                    } else {
                        let terms = dst
                            .iter_mut()
                            .zip(acc.iter())
                            .zip(words4(layer.bias))
                            .zip(words4(multiplier))
                            .zip(words4(shift));
                        for ((((d, s), bias), m), sh) in terms {
                            let y = kernel::multiply_by_quantized_multiplier(
                                s.saturating_add(le(bias)),
                                le(m),
                                le(sh),
                            );
                            *d =
                                y.saturating_add(HIDDEN_ZERO_POINT).clamp(-ACT_MAX, ACT_MAX) as i16;
                        }
                    }
                    // Padding rows, and the next layer's padding columns, read zeros.
                    if let Some(pad) = b.0.get_mut(rows..padded(0, rp).1) {
                        pad.fill(0);
                    }
                }
                Requant::Output { scale } => {
                    for (((o, s), bias), s_j) in out
                        .iter_mut()
                        .zip(acc.iter())
                        .zip(words4(layer.bias))
                        .zip(words4(scale))
                        .take(rows)
                    {
                        let s = s.saturating_add(le(bias));
                        *o = libm::tanhf(s as f32 * f32::from_bits(le(s_j) as u32));
                    }
                }
            }
            core::mem::swap(&mut a, &mut b);
        }
        Ok(())
    }
}

/// A layer's activation codes, word-aligned: the M4 kernel loads them as (xᵢ, xᵢ₊₁) words with
/// `LDM`, which faults on an unaligned address.
#[repr(C, align(4))]
struct Codes([i16; MAX_WIDTH]);

/// Consecutive little-endian words of `b`.
fn words4(b: &[u8]) -> core::slice::ChunksExact<'_, u8> {
    b.chunks_exact(4)
}

impl Policy for QuantizedActor<'_> {
    fn input_len(&self) -> usize {
        self.weights.input_len()
    }

    fn act(&self, obs: &[f32]) -> Result<Action, Error> {
        let mut out = [0.0f32; 2];
        self.forward(obs, &mut out)?;
        Action::new(out[0], out[1])
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    use super::format::tests::{random_net, Net};
    use crate::policy::kernel::tests::Lcg;

    /// The straightforward model of the arithmetic in the module docs, in i64 from row-major
    /// weights (no packing, no kernel).
    fn reference_forward(net: &Net, obs: &[f32]) -> [f32; 2] {
        let mut x: Vec<i64> = obs
            .iter()
            .zip(&net.input_scales)
            .map(|(v, s)| libm::roundf(v / s).clamp(-32767.0, 32767.0) as i64)
            .collect();
        let n = net.weights.len();
        let mut out = [0.0; 2];
        for l in 0..n {
            let rows = net.bias[l].len();
            let cols = x.len();
            let acc: Vec<i64> = (0..rows)
                .map(|j| {
                    i64::from(net.bias[l][j])
                        + (0..cols)
                            .map(|i| i64::from(net.weights[l][j * cols + i]) * x[i])
                            .sum::<i64>()
                })
                .collect();
            if l + 1 < n {
                x = acc
                    .iter()
                    .zip(&net.requant[l])
                    .map(|(&a, &(m, s))| {
                        let high = (i128::from(a) * i128::from(m) + (1 << 30)).div_euclid(1 << 31);
                        let d = 1i128 << (-s);
                        let q = (high.abs() + d / 2) / d;
                        let q = if high < 0 { -q } else { q };
                        (q as i64 - 32767).clamp(-32767, 32767)
                    })
                    .collect();
            } else {
                for j in 0..2 {
                    out[j] = libm::tanhf(acc[j] as f32 * net.scale[j]);
                }
            }
        }
        out
    }

    #[test]
    fn forward_equals_the_reference_model_bit_for_bit() {
        for (seed, widths) in [
            (1, &[20u16, 128, 128, 2][..]),
            (2, &[21, 128, 128, 2][..]),
            (3, &[5, 7, 3, 2][..]),
            (4, &[9, 4, 6, 3, 2][..]),
        ] {
            let net = random_net(widths, seed);
            let actor = QuantizedActor::from_bytes(&net.bytes).unwrap();
            let mut rng = Lcg(seed + 100);
            for _ in 0..200 {
                let obs: Vec<f32> = (0..widths[0]).map(|_| 30.0 * rng.unit()).collect();
                let mut out = [0.0; 2];
                actor.forward(&obs, &mut out).unwrap();
                let want = reference_forward(&net, &obs);
                assert_eq!(out.map(f32::to_bits), want.map(f32::to_bits), "{widths:?}");
            }
        }
    }

    #[test]
    fn fast_requantization_path_equals_the_reference_path() {
        for (seed, widths) in [
            (11, &[20u16, 128, 128, 2][..]),
            (12, &[21, 128, 64, 2][..]),
            (13, &[9, 4, 6, 3, 2][..]),
        ] {
            let net = random_net(widths, seed);
            let actor = QuantizedActor::from_bytes(&net.bytes).unwrap();
            // The random nets are inside the fast path's domain on every hidden layer.
            let hidden = widths.len() - 2;
            assert!(actor.fast[..hidden].iter().all(|&f| f), "{widths:?}");
            let slow = QuantizedActor {
                fast: [false; MAX_LAYERS],
                ..actor
            };
            let mut rng = Lcg(seed + 7);
            for k in 0..300 {
                // Large inputs too: codes clamped at ±32767.
                let gain = if k % 3 == 0 { 1e4 } else { 30.0 };
                let obs: Vec<f32> = (0..widths[0]).map(|_| gain * rng.unit()).collect();
                let (mut y, mut z) = ([0.0; 2], [0.0; 2]);
                actor.forward(&obs, &mut y).unwrap();
                slow.forward(&obs, &mut z).unwrap();
                assert_eq!(y.map(f32::to_bits), z.map(f32::to_bits), "{widths:?}");
            }
        }
    }

    #[test]
    fn fast_requantization_is_refused_outside_its_domain() {
        let widths = [20u16, 128, 128, 2];
        let mut net = random_net(&widths, 14);
        // A bias of 2³⁰ on layer 0 and a positive shift on layer 1.
        net.bias[0][5] = 1 << 30;
        net.requant[1][7].1 = 1;
        let params: Vec<LayerParams> = (0..3)
            .map(|l| LayerParams {
                weights: &net.weights[l],
                bias: &net.bias[l],
                requant: &net.requant[l],
                scale: if l == 2 { &net.scale } else { &[] },
            })
            .collect();
        let mut bytes = std::vec![0; file_len(&widths)];
        write("test", &widths, &net.input_scales, &params, &mut bytes).unwrap();
        let actor = QuantizedActor::from_bytes(&bytes).unwrap();
        assert_eq!(actor.fast[..2], [false, false]);
        // The shipped actor is inside the domain.
        let shipped = std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../data/point-mass.actor.q8"
        ));
        if let Ok(b) = shipped {
            let q = QuantizedActor::from_bytes(&b).unwrap();
            assert_eq!(q.fast[..2], [true, true]);
        }
    }

    #[test]
    fn forward_refuses_nan_observations_and_wrong_lengths() {
        let net = random_net(&[20, 128, 128, 2], 5);
        let b = &net.bytes;
        let actor = QuantizedActor::from_bytes(b).unwrap();
        let mut out = [0.0; 2];
        assert_eq!(
            actor.forward(&[0.0; 19], &mut out),
            Err(Error::WrongInputLen {
                expected: 20,
                given: 19
            })
        );
        let mut obs = [0.0; 20];
        obs[3] = f32::NAN;
        assert!(matches!(
            actor.forward(&obs, &mut out),
            Err(Error::NonFinite(_))
        ));
    }
}
