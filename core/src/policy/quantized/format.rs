//! The `VEERQACT` file format, version 2: the bytes of an int8 actor, checked once by
//! [`QuantizedWeights::parse`] into zero-copy views, and written by [`write()`].
//!
//! The arithmetic these numbers feed is in [`quantized`](super)'s module docs; the packed weight
//! layout in [`kernel`]'s.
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
//!
//! ## Invariants
//! - A [`QuantizedWeights`] exists only for bytes that passed every check above (magic,
//!   version, 2 ..= [`MAX_LAYERS`] layers each 1 ..= [`MAX_WIDTH`] wide, n_L = 2, the exact
//!   length, the checksum, and every value in its range), so the inference need not validate
//!   it again; every failure is its own [`Error`].
//! - Views borrow the file's bytes: nothing is copied or allocated.
//! - [`write()`] produces only files that [`QuantizedWeights::parse`] accepts (it parses its
//!   output before returning).

use crate::error::Error;
use crate::policy::int8::MAX_WIDTH;
use crate::policy::kernel::{self, packed_weight, padded, weight_pairs};
use crate::policy::weights::{checked_body, name_str, read_preamble, u16_at, MAX_LAYERS, NAME_LEN};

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
    // pub(super): the forward pass in `quantized` reads the raw views (the bias as bytes).
    pub(super) rows: usize,
    pub(super) cols: usize,
    pub(super) packed: &'a [u8],
    pub(super) bias: &'a [u8],
    pub(super) requant: Requant<'a>,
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

#[cfg(test)]
pub(crate) mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    use crate::policy::kernel::tests::Lcg;

    /// A random int8 network with these widths, as (file bytes, per-layer row-major params).
    pub(crate) struct Net {
        pub(crate) bytes: Vec<u8>,
        pub(crate) weights: Vec<Vec<i8>>,
        pub(crate) bias: Vec<Vec<i32>>,
        pub(crate) requant: Vec<Vec<(i32, i32)>>,
        pub(crate) scale: Vec<f32>,
        pub(crate) input_scales: Vec<f32>,
    }

    pub(crate) fn random_net(widths: &[u16], seed: u64) -> Net {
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
                    .map(|_| (rng.next_u32() % 200_001) as i32 - 100_000)
                    .collect(),
            );
            if l + 1 < n {
                net.requant.push(
                    (0..rows)
                        .map(|_| {
                            let m = (1 << 30) + (rng.next_u32() % (1 << 30)) as i32;
                            (m, -((6 + rng.next_u32() % 8) as i32))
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
