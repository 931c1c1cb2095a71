//! The int8 actor: file format `VEERQACT` version 2 and integer-only inference.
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
//! ## File layout (little-endian; every offset a multiple of 4)
//!
//! | size | field |
//! |---|---|
//! | 8 | magic `b"VEERQACT"` |
//! | 2 | format version, u16 = 2 (version 1, with 2 × 4 byte tiles, is no longer read: re-run `veer-train quantize`) |
//! | 2 | number of layers L, u16 (2 ..= [`MAX_LAYERS`]) |
//! | 16 | model name, ASCII, NUL-padded |
//! | 10 | widths n₀ … n_L as u16, then zeros up to [`MAX_LAYERS`] + 1 entries; n_L = 2 |
//! | 2 | zero |
//! | 4·n₀ | input scales sᵢ, f32 (finite, > 0) |
//! | per hidden layer | packed weights (R·C bytes, [`kernel`] layout), bias i32 × R, multiplier M i32 × R (0 or in [2³⁰, 2³¹)), shift i32 × R (−31 ..= 30) |
//! | output layer | packed weights (R·C bytes), bias i32 × R, scale f32 × R (finite) |
//! | 4 | CRC-32 (IEEE, as zlib) of every byte before it |
//!
//! R and C are the padded row and column counts of [`padded`]; padding rows carry zeros.

use super::int8::le;
// Defined in the leaf `int8`, which the kernels import too; public here, their documented path.
pub use super::int8::{ACT_MAX, HIDDEN_ZERO_POINT, MAX_WIDTH};
use super::kernel::{self, packed_weight, padded, weight_pairs};
use super::weights::{checked_body, name_str, read_preamble, u16_at, MAX_LAYERS, NAME_LEN};
use super::Policy;
use crate::error::Error;
use crate::state::Action;

/// File magic.
pub const MAGIC: [u8; 8] = *b"VEERQACT";
/// Format version this build reads and writes.
pub const VERSION: u16 = 2;
/// Weight codes lie in [−`WEIGHT_MAX`, `WEIGHT_MAX`] (symmetric: −128 is never used).
pub const WEIGHT_MAX: i8 = 127;
/// Header length.
pub const HEADER_LEN: usize = 40;

/// How a layer's accumulators become its output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Requant<'a> {
    /// A hidden layer: per-channel Q31 multiplier and shift, then ReLU as the clamp.
    Hidden {
        /// M_j as little-endian i32 bytes (one per padded row).
        multiplier: &'a [u8],
        /// shift_j as little-endian i32 bytes.
        shift: &'a [u8],
    },
    /// The output layer: per-channel f32 scale, then tanh.
    Output {
        /// s_j as little-endian f32 bytes.
        scale: &'a [u8],
    },
}

/// One parsed layer (a zero-copy view).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuantizedLayer<'a> {
    rows: usize,
    cols: usize,
    packed: &'a [u8],
    bias: &'a [u8],
    requant: Requant<'a>,
}

fn word(b: &[u8], k: usize) -> [u8; 4] {
    match b.get(4 * k..4 * k + 4) {
        Some(&[a, b, c, d]) => [a, b, c, d],
        _ => [0; 4],
    }
}

impl<'a> QuantizedLayer<'a> {
    /// Logical output count.
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Logical input count.
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// The packed weight bytes (R·C, [`kernel`] layout).
    pub fn packed(&self) -> &'a [u8] {
        self.packed
    }
    /// Weight w_ji.
    pub fn weight(&self, j: usize, i: usize) -> i8 {
        let (_, cp) = padded(self.rows, self.cols);
        // In [−127, 127] for a parsed file (`check_values`).
        packed_weight(self.packed, j, i, cp) as i8
    }
    /// Bias b_j (with the input zero point's term folded in).
    pub fn bias(&self, j: usize) -> i32 {
        i32::from_le_bytes(word(self.bias, j))
    }
    /// How the accumulators become outputs.
    pub fn requant(&self) -> Requant<'a> {
        self.requant
    }
}

/// A parsed, checked `VEERQACT` file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuantizedWeights<'a> {
    widths: [u16; MAX_LAYERS + 1],
    layers: usize,
    name: [u8; NAME_LEN],
    input_scales: &'a [u8],
    body: &'a [u8],
}

/// Byte length of layer `l` of `widths` (weights, bias, requantization) and of the whole file.
fn layer_len(rows: usize, cols: usize, last: bool) -> usize {
    let (rp, cp) = padded(rows, cols);
    rp * cp + 4 * rp + if last { 4 * rp } else { 8 * rp }
}

/// Length of a `VEERQACT` file with these widths.
pub fn file_len(widths: &[u16]) -> usize {
    let layers = widths.len().saturating_sub(1);
    let n0 = widths.first().map_or(0, |&w| usize::from(w));
    let body: usize = widths
        .windows(2)
        .enumerate()
        .map(|(l, w)| match w {
            [a, b] => layer_len(usize::from(*b), usize::from(*a), l + 1 == layers),
            _ => 0,
        })
        .sum();
    HEADER_LEN + 4 * n0 + body + 4
}

fn check_widths(widths: &[u16]) -> Result<(), Error> {
    let layers = widths.len().saturating_sub(1);
    if !(2..=MAX_LAYERS).contains(&layers)
        || widths.iter().any(|&w| w == 0 || usize::from(w) > MAX_WIDTH)
        || widths.last() != Some(&2)
    {
        return Err(Error::BadShape);
    }
    Ok(())
}

impl<'a> QuantizedWeights<'a> {
    /// Parses and checks a `VEERQACT` file: magic, version, shapes, length, checksum, and that
    /// every weight is in [−127, 127], every scale finite and positive, every multiplier in range
    /// and every shift in −31 ..= 30.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, Error> {
        let (layers, name) = read_preamble(bytes, &MAGIC, VERSION)?;
        if !(2..=MAX_LAYERS).contains(&layers) {
            return Err(Error::BadShape);
        }
        let mut widths = [0u16; MAX_LAYERS + 1];
        for (i, w) in widths.iter_mut().enumerate() {
            *w = u16_at(bytes, 28 + 2 * i)?;
        }
        let used = widths.get(..=layers).ok_or(Error::BadShape)?;
        check_widths(used)?;
        if widths.iter().skip(layers + 1).any(|&w| w != 0) {
            return Err(Error::BadShape);
        }
        let body = checked_body(bytes, file_len(used))?;
        let n0 = usize::from(widths[0]);
        let input_scales = body
            .get(HEADER_LEN..HEADER_LEN + 4 * n0)
            .ok_or(Error::Truncated)?;
        let q = QuantizedWeights {
            widths,
            layers,
            name,
            input_scales,
            body: body.get(HEADER_LEN + 4 * n0..).ok_or(Error::Truncated)?,
        };
        q.check_values()?;
        Ok(q)
    }

    fn check_values(&self) -> Result<(), Error> {
        let positive = |s: f32| s.is_finite() && s > 0.0;
        if !(0..self.input_len()).all(|i| positive(self.input_scale(i))) {
            return Err(Error::BadQuantization);
        }
        for l in 0..self.layers {
            let layer = self.layer(l).ok_or(Error::Truncated)?;
            let rows = padded(layer.rows, layer.cols).0;
            let max = i32::from(WEIGHT_MAX);
            let weights_ok =
                weight_pairs(layer.packed).all(|(even, odd)| even.abs() <= max && odd.abs() <= max);
            let ok = weights_ok
                && match layer.requant {
                    Requant::Hidden { multiplier, shift } => (0..rows).all(|j| {
                        let m = i32::from_le_bytes(word(multiplier, j));
                        let s = i32::from_le_bytes(word(shift, j));
                        (m == 0 || m >= 1 << 30) && (-31..=30).contains(&s)
                    }),
                    Requant::Output { scale } => {
                        (0..rows).all(|j| f32::from_le_bytes(word(scale, j)).is_finite())
                    }
                };
            if !ok {
                return Err(Error::BadQuantization);
            }
        }
        Ok(())
    }

    /// Layer widths n₀ … n_L.
    pub fn widths(&self) -> &[u16] {
        self.widths.get(..=self.layers).unwrap_or(&[])
    }

    /// Observation length n₀.
    pub fn input_len(&self) -> usize {
        usize::from(self.widths[0])
    }

    /// Number of layers L.
    pub fn layers(&self) -> usize {
        self.layers
    }

    /// The model name the quantizer wrote.
    pub fn model(&self) -> &str {
        name_str(&self.name)
    }

    /// Input scale sᵢ.
    pub fn input_scale(&self, i: usize) -> f32 {
        f32::from_le_bytes(word(self.input_scales, i))
    }

    /// Layer `l` (0-based).
    pub fn layer(&self, l: usize) -> Option<QuantizedLayer<'a>> {
        let mut at = 0;
        for (k, w) in self.widths().windows(2).enumerate() {
            let (cols, rows) = match w {
                [a, b] => (usize::from(*a), usize::from(*b)),
                _ => return None,
            };
            let last = k + 1 == self.layers;
            let (rp, cp) = padded(rows, cols);
            if k == l {
                let packed = self.body.get(at..at + rp * cp)?;
                let at = at + rp * cp;
                let bias = self.body.get(at..at + 4 * rp)?;
                let at = at + 4 * rp;
                let requant = if last {
                    Requant::Output {
                        scale: self.body.get(at..at + 4 * rp)?,
                    }
                } else {
                    Requant::Hidden {
                        multiplier: self.body.get(at..at + 4 * rp)?,
                        shift: self.body.get(at + 4 * rp..at + 8 * rp)?,
                    }
                };
                return Some(QuantizedLayer {
                    rows,
                    cols,
                    packed,
                    bias,
                    requant,
                });
            }
            at += layer_len(rows, cols, last);
        }
        None
    }
}

/// One layer's parameters for [`write()`], row-major and unpadded.
#[derive(Debug, Clone, Copy)]
pub struct LayerParams<'p> {
    /// w_ji at `j·cols + i`, in [−127, 127].
    pub weights: &'p [i8],
    /// b_j (input zero-point term folded in), one per row.
    pub bias: &'p [i32],
    /// Hidden layers: (M_j, shift_j) per row. The output layer: empty.
    pub requant: &'p [(i32, i32)],
    /// The output layer: s_j per row. Hidden layers: empty.
    pub scale: &'p [f32],
}

/// Writes a `VEERQACT` file into `out` (at least [`file_len`] bytes) and returns its length.
/// The result parses with [`QuantizedWeights::parse`] or the error says why it would not.
pub fn write(
    model: &str,
    widths: &[u16],
    input_scales: &[f32],
    layers: &[LayerParams<'_>],
    out: &mut [u8],
) -> Result<usize, Error> {
    check_widths(widths)?;
    let n_layers = widths.len() - 1;
    if layers.len() != n_layers
        || model.len() > NAME_LEN
        || Some(input_scales.len()) != widths.first().map(|&w| usize::from(w))
    {
        return Err(Error::BadShape);
    }
    let total = file_len(widths);
    let out = out.get_mut(..total).ok_or(Error::Truncated)?;
    out.fill(0);
    let mut at = 0;
    let mut put = |b: &[u8]| {
        if let Some(dst) = out.get_mut(at..at + b.len()) {
            dst.copy_from_slice(b);
        }
        at += b.len();
    };
    put(&MAGIC);
    put(&VERSION.to_le_bytes());
    put(&(n_layers as u16).to_le_bytes());
    let mut name = [0u8; NAME_LEN];
    if let Some(dst) = name.get_mut(..model.len()) {
        dst.copy_from_slice(model.as_bytes());
    }
    put(&name);
    for k in 0..=MAX_LAYERS {
        put(&widths.get(k).copied().unwrap_or(0).to_le_bytes());
    }
    put(&[0, 0]);
    for s in input_scales {
        put(&s.to_le_bytes());
    }
    for (k, (p, w)) in layers.iter().zip(widths.windows(2)).enumerate() {
        let (cols, rows) = match w {
            [a, b] => (usize::from(*a), usize::from(*b)),
            _ => return Err(Error::BadShape),
        };
        let last = k + 1 == n_layers;
        let shapes_ok = p.weights.len() == rows * cols
            && p.bias.len() == rows
            && p.weights.iter().all(|&w| w >= -WEIGHT_MAX)
            && if last {
                p.scale.len() == rows && p.requant.is_empty()
            } else {
                p.requant.len() == rows && p.scale.is_empty()
            };
        if !shapes_ok {
            return Err(Error::BadShape);
        }
        let (rp, cp) = padded(rows, cols);
        // Row pair by row pair, so the packing needs no buffer of the layer's size.
        for first in (0..rp).step_by(2) {
            let n = (rows - first).min(2);
            let w = p.weights.get(first * cols..(first + n) * cols);
            let mut buf = [0u8; 2 * MAX_WIDTH];
            let dst = buf.get_mut(..2 * cp).ok_or(Error::BadShape)?;
            kernel::pack(w.ok_or(Error::BadShape)?, n, cols, dst)?;
            put(dst);
        }
        for j in 0..rp {
            put(&p.bias.get(j).copied().unwrap_or(0).to_le_bytes());
        }
        if last {
            for j in 0..rp {
                put(&p.scale.get(j).copied().unwrap_or(0.0).to_le_bytes());
            }
        } else {
            for j in 0..rp {
                put(&p.requant.get(j).map_or(0, |r| r.0).to_le_bytes());
            }
            for j in 0..rp {
                put(&p.requant.get(j).map_or(0, |r| r.1).to_le_bytes());
            }
        }
    }
    let (body, tail) = out.split_at_mut(total - 4);
    tail.copy_from_slice(&crc32fast::hash(body).to_le_bytes());
    QuantizedWeights::parse(out)?;
    Ok(total)
}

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

    use crate::policy::kernel::tests::Lcg;

    /// A random int8 network with these widths, as (file bytes, per-layer row-major params).
    struct Net {
        bytes: Vec<u8>,
        weights: Vec<Vec<i8>>,
        bias: Vec<Vec<i32>>,
        requant: Vec<Vec<(i32, i32)>>,
        scale: Vec<f32>,
        input_scales: Vec<f32>,
    }

    fn random_net(widths: &[u16], seed: u64) -> Net {
        let mut rng = Lcg(seed);
        let n = widths.len() - 1;
        let mut net = Net {
            bytes: std::vec![0; file_len(widths)],
            weights: Vec::new(),
            bias: Vec::new(),
            requant: Vec::new(),
            scale: Vec::new(),
            input_scales: (0..widths[0]).map(|_| 0.01 + rng.unit().abs()).collect(),
        };
        for (l, w) in widths.windows(2).enumerate() {
            let (cols, rows) = (usize::from(w[0]), usize::from(w[1]));
            net.weights
                .push((0..rows * cols).map(|_| rng.weight()).collect());
            net.bias.push(
                (0..rows)
                    .map(|_| (rng.next() % 200_001) as i32 - 100_000)
                    .collect(),
            );
            if l + 1 < n {
                net.requant.push(
                    (0..rows)
                        .map(|_| {
                            let m = (1 << 30) + (rng.next() % (1 << 30)) as i32;
                            (m, -((6 + rng.next() % 8) as i32))
                        })
                        .collect(),
                );
            } else {
                net.requant.push(Vec::new());
                net.scale = (0..rows).map(|_| 1e-5 * (1.0 + rng.unit().abs())).collect();
            }
        }
        let params: Vec<LayerParams> = (0..n)
            .map(|l| LayerParams {
                weights: &net.weights[l],
                bias: &net.bias[l],
                requant: &net.requant[l],
                scale: if l + 1 == n { &net.scale } else { &[] },
            })
            .collect();
        let mut bytes = std::vec![0; file_len(widths)];
        write("test", widths, &net.input_scales, &params, &mut bytes).unwrap();
        net.bytes = bytes;
        net
    }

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
    fn accessors_read_back_what_was_written() {
        let widths = [6u16, 10, 2];
        let net = random_net(&widths, 9);
        let q = QuantizedWeights::parse(&net.bytes).unwrap();
        assert_eq!(q.widths(), &widths);
        assert_eq!(q.model(), "test");
        assert_eq!(q.bytes_len_check(), net.bytes.len());
        for (i, s) in net.input_scales.iter().enumerate() {
            assert_eq!(q.input_scale(i), *s);
        }
        for l in 0..2 {
            let layer = q.layer(l).unwrap();
            let cols = layer.cols();
            for j in 0..layer.rows() {
                assert_eq!(layer.bias(j), net.bias[l][j]);
                for i in 0..cols {
                    assert_eq!(layer.weight(j, i), net.weights[l][j * cols + i]);
                }
            }
        }
    }

    impl QuantizedWeights<'_> {
        fn bytes_len_check(&self) -> usize {
            file_len(self.widths())
        }
    }

    #[test]
    fn every_corruption_is_a_typed_error() {
        let net = random_net(&[20, 128, 128, 2], 5);
        let b = &net.bytes;
        for cut in [0, 7, 8, 12, 40, 100, b.len() / 2, b.len() - 1] {
            assert_eq!(
                QuantizedWeights::parse(&b[..cut]),
                Err(Error::Truncated),
                "{cut}"
            );
        }
        let mut long = b.clone();
        long.push(0);
        assert_eq!(QuantizedWeights::parse(&long), Err(Error::BadShape));
        let mut bad = b.clone();
        bad[0] = b'X';
        assert_eq!(QuantizedWeights::parse(&bad), Err(Error::BadMagic));
        let mut bad = b.clone();
        bad[8] = 1; // the 2 × 4 byte tiles of version 1
        assert_eq!(
            QuantizedWeights::parse(&bad),
            Err(Error::UnsupportedVersion { found: 1 })
        );
        let mut bad = b.clone();
        bad[28 + 6] = 3; // n_L = 3 outputs
        assert_eq!(QuantizedWeights::parse(&bad), Err(Error::BadShape));
        let mut bad = b.clone();
        bad[5000] ^= 1;
        assert_eq!(QuantizedWeights::parse(&bad), Err(Error::Checksum));
        // A NaN input scale with a valid checksum is still refused.
        let mut bad = b.clone();
        bad[HEADER_LEN..HEADER_LEN + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        let n = bad.len();
        let crc = crc32fast::hash(&bad[..n - 4]);
        bad[n - 4..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(QuantizedWeights::parse(&bad), Err(Error::BadQuantization));
        // A weight pair with a −128 (byte 0 = 0 or byte 1 = 0x80), checksum valid: refused.
        for pair in [[0x00, 0x00], [0x80, 0x80], [0x00, 0x80]] {
            let mut bad = b.clone();
            let at = HEADER_LEN + 4 * 20 + 2 * 7;
            bad[at..at + 2].copy_from_slice(&pair);
            let n = bad.len();
            let crc = crc32fast::hash(&bad[..n - 4]);
            bad[n - 4..].copy_from_slice(&crc.to_le_bytes());
            assert_eq!(
                QuantizedWeights::parse(&bad),
                Err(Error::BadQuantization),
                "{pair:?}"
            );
        }
        // And the actor refuses NaN observations and wrong lengths.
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

    #[test]
    fn layers_wider_than_the_int8_budget_are_refused() {
        let mut out = std::vec![0u8; 1 << 20];
        let w = std::vec![0i8; 129 * 2];
        let h = LayerParams {
            weights: &w,
            bias: &[0; 129],
            requant: &[(1 << 30, -1); 129],
            scale: &[],
        };
        let o = LayerParams {
            weights: &std::vec![0i8; 2 * 129],
            bias: &[0, 0],
            requant: &[],
            scale: &[1.0, 1.0],
        };
        assert_eq!(
            write("x", &[2, 129, 2], &[1.0, 1.0], &[h, o], &mut out),
            Err(Error::BadShape)
        );
    }

    #[test]
    fn write_refuses_impossible_parameters() {
        let w = [0i8; 4];
        let p = LayerParams {
            weights: &w,
            bias: &[0, 0],
            requant: &[],
            scale: &[1.0, 1.0],
        };
        let mut out = [0u8; 256];
        // One layer is not an MLP with a hidden layer.
        assert_eq!(
            write("x", &[2, 2], &[1.0, 1.0], &[p], &mut out),
            Err(Error::BadShape)
        );
        let h = LayerParams {
            weights: &[i8::MIN, 0, 0, 0],
            bias: &[0, 0],
            requant: &[(1 << 30, -1), (1 << 30, -1)],
            scale: &[],
        };
        // −128 is outside the symmetric range.
        assert_eq!(
            write("x", &[2, 2, 2], &[1.0, 1.0], &[h, p], &mut out),
            Err(Error::BadShape)
        );
        let h = LayerParams {
            weights: &[0; 4],
            requant: &[(5, -1), (1 << 30, -1)],
            ..h
        };
        assert_eq!(
            write("x", &[2, 2, 2], &[1.0, 1.0], &[h, p], &mut out),
            Err(Error::BadQuantization)
        );
    }
}
