//! Integer kernels of the int8 actor: the packed weight layout, the exact int8 × int16
//! matrix–vector product and TFLite's fixed-point requantization.
//!
//! ## Packed weight layout (`VEERQACT` version 2)
//! A layer with `rows` outputs and `cols` inputs is padded to R = 2⌈rows/2⌉ rows and
//! C = 4⌈cols/4⌉ columns (see [`padded`]; padding weights are 0) and stored as R/2 × C *weight
//! pairs* of two bytes, row pair by row pair: the pair of rows 2p, 2p + 1 at column i is at
//! byte [`pair_index`]`(p, i, C)` = 2·(p·C + i) and holds
//!
//! - byte 0: w_{2p,i} + 128 (offset binary, in [1, 255] for weights in [−127, 127]);
//! - byte 1: w_{2p+1,i} (two's complement),
//!
//! so that, read as a little-endian i16, the pair is h = 256·w_{2p+1,i} + (w_{2p,i} + 128).
//! Every byte pair decodes to one (w_{2p}, w_{2p+1}) in [−128, 127]² ([`split_pair`]); a parsed
//! file holds only [−127, 127].
//!
//! Why this shape: a Cortex-M4 multiplies 16-bit lanes, so an int8 weight normally costs a
//! sign-extension (`SXTB16`, two bytes per instruction) before its `SMLAD`. Here one 32-bit word
//! holds the pairs of two consecutive columns, and the input's own i16 word (xᵢ, xᵢ₊₁) multiplies
//! it as it is: `SMLALD` adds xᵢhᵢ + xᵢ₊₁hᵢ₊₁ = 256·B + A′ into a 64-bit sum, where B is the
//! two products of row 2p + 1 and A′ = A + 128·(xᵢ + xᵢ₊₁) those of row 2p on the offset bytes;
//! `UXTB16` of the word gives the two offset bytes and one `SMLAD` adds A′ alone. Three
//! instructions per four multiply-adds instead of four, and the input needs no rearranging. At
//! the end of a row pair, row 2p + 1 = (Σ(256·B + A′) − ΣA′)/256 and row 2p = ΣA′ − 128·Σᵢxᵢ,
//! where Σᵢxᵢ is summed once per call. On x86-64 the offset makes the split two instructions
//! (a mask and an arithmetic shift). Every kernel returns the exact integer dot product, so all of
//! them agree bit for bit, for any bytes.
//!
//! ## Invariants of [`dot_rows`]
//! Activations are i16 codes in [−32767, 32767], weights decode to [−128, 127]. With at most
//! [`MAX_WIDTH`] = 128 columns |Σ wx| ≤ 128·128·32767 < 2²⁹, |ΣA′| ≤ 128·255·32767 < 2³¹ and
//! 128·|Σᵢxᵢ| ≤ 2²⁹, so every row sum and every partial sum fits an i32 (the M4's 256·B + A′ is
//! kept in 64 bits).

use super::int8::{le, ACT_MAX, HIDDEN_ZERO_POINT, MAX_WIDTH};
use crate::error::Error;

/// Rows and columns of a layer after padding: (2⌈rows/2⌉, 4⌈cols/4⌉).
pub const fn padded(rows: usize, cols: usize) -> (usize, usize) {
    (rows.div_ceil(2) * 2, cols.div_ceil(4) * 4)
}

/// Byte index of the weight pair of row pair `p` (rows 2p, 2p + 1) at column `i`, in a packed
/// layer with `cols_padded` columns (see the module docs).
pub const fn pair_index(p: usize, i: usize, cols_padded: usize) -> usize {
    2 * (p * cols_padded + i)
}

/// The two bytes of the weight pair of w_{2p} = `even` and w_{2p+1} = `odd`:
/// [`even` + 128, `odd`].
pub const fn pair_bytes(even: i8, odd: i8) -> [u8; 2] {
    [(even as u8) ^ 0x80, odd as u8]
}

/// The weights (w_{2p}, w_{2p+1}) of the weight pair `[lo, hi]`: (lo − 128, hi as an i8).
pub const fn split_pair([lo, hi]: [u8; 2]) -> (i32, i32) {
    (lo as i32 - 128, hi as i8 as i32)
}

/// The decoded weights (w_{2p,i}, w_{2p+1,i}) of the consecutive weight pairs in `packed`
/// ([`split_pair`] of each; a trailing odd byte is ignored).
pub fn weight_pairs(packed: &[u8]) -> impl Iterator<Item = (i32, i32)> + '_ {
    packed.chunks_exact(2).map(|h| match h {
        &[lo, hi] => split_pair([lo, hi]),
        _ => (0, 0),
    })
}

/// w_ji of a packed layer with `cols_padded` columns (0 where `packed` is too short).
pub fn packed_weight(packed: &[u8], j: usize, i: usize, cols_padded: usize) -> i32 {
    let at = pair_index(j / 2, i, cols_padded);
    match packed.get(at..at + 2) {
        Some(&[lo, hi]) => {
            let (even, odd) = split_pair([lo, hi]);
            if j % 2 == 0 {
                even
            } else {
                odd
            }
        }
        _ => 0,
    }
}

/// Packs the row-major `rows` × `cols` matrix `weights` (w_ji at j·cols + i, each in
/// [−127, 127]) into `out`, which must hold exactly the padded R·C bytes; padding is zero.
/// [`Error::BadShape`] for other lengths or a weight of −128, and then `out` is untouched.
pub fn pack(weights: &[i8], rows: usize, cols: usize, out: &mut [u8]) -> Result<(), Error> {
    let (rp, cp) = padded(rows, cols);
    if weights.len() != rows * cols || out.len() != rp * cp || weights.contains(&i8::MIN) {
        return Err(Error::BadShape);
    }
    let w = |j: usize, i: usize| {
        if j < rows && i < cols {
            weights.get(j * cols + i).copied().unwrap_or(0)
        } else {
            0
        }
    };
    for (p, pair_row) in out.chunks_exact_mut(2 * cp).enumerate() {
        for (i, h) in pair_row.chunks_exact_mut(2).enumerate() {
            h.copy_from_slice(&pair_bytes(w(2 * p, i), w(2 * p + 1, i)));
        }
    }
    Ok(())
}

/// out_j = Σᵢ w_ji·xᵢ for every padded row j, exactly.
///
/// `packed` is one layer in the packed layout with `x.len()` padded columns (a multiple of 4) and
/// `out.len()` padded rows (even); `x` holds activation codes in [−32767, 32767]. Shorter slices are read
/// as far as they go: this never panics, but the caller's shapes decide the result.
///
/// On a DSP target (`cfg(veer_dsp)`: `thumbv7em-*`) this is the `SMLALD` kernel of `dsp` when the
/// weights and `x` are 4-byte aligned and the shapes clean (`x.len()` a multiple of 4, `out.len()`
/// even), on x86-64 the SSE2 `pmaddwd` kernel of `sse2` when the shapes are clean, else
/// [`portable_dot_rows`]; all give the same integers.
pub fn dot_rows(packed: &[u8], x: &[i16], out: &mut [i32]) {
    if !target_dot_rows(packed, x, out) {
        portable_dot_rows(packed, x, out);
    }
}

/// The target's own kernel of [`dot_rows`] alone (the DSP kernel on `cfg(veer_dsp)`, SSE2 on
/// x86-64): returns whether it ran; `false`, with `out` untouched, on other targets and outside
/// its contract (unclean shapes; on the M4 also unaligned weights or input). Public so that
/// tests can tell that the fast path really ran and not its portable fallback.
pub fn target_dot_rows(packed: &[u8], x: &[i16], out: &mut [i32]) -> bool {
    #[cfg(veer_dsp)]
    let ran = super::dsp::dot_rows(packed, x, out);
    #[cfg(all(not(veer_dsp), target_arch = "x86_64", target_feature = "sse2"))]
    let ran = super::sse2::dot_rows(packed, x, out);
    #[cfg(not(any(veer_dsp, all(target_arch = "x86_64", target_feature = "sse2"))))]
    let ran = {
        let _ = (packed, x, out);
        false
    };
    ran
}

/// The portable kernel: each row pair's weights are first split into two contiguous i16 rows,
/// then each row is one plain i16 × i16 → i32 dot product (vectorised by the compiler); exact.
/// Same contract as [`dot_rows`] (public so the firmware's `kerneltest` can compare the kernels).
pub fn portable_dot_rows(packed: &[u8], x: &[i16], out: &mut [i32]) {
    let pair_row = 2 * x.len();
    if pair_row == 0 {
        // No columns: every sum is empty.
        out.fill(0);
        return;
    }
    let mut rows = [[0i16; MAX_WIDTH]; 2];
    for (pair, acc) in packed.chunks_exact(pair_row).zip(out.chunks_mut(2)) {
        let [r0, r1] = &mut rows;
        // Not `weight_pairs`: this plain loop over the byte pairs vectorises better (on the M4
        // the portable forward took 235,156 instructions through `weight_pairs`, 121,046 so).
        for ((h, a), b) in pair.chunks_exact(2).zip(r0.iter_mut()).zip(r1.iter_mut()) {
            if let &[lo, hi] = h {
                let (even, odd) = split_pair([lo, hi]);
                // In range: both in [−128, 127].
                (*a, *b) = (even as i16, odd as i16);
            }
        }
        for (o, r) in acc.iter_mut().zip(&rows) {
            *o = r
                .iter()
                .zip(x)
                .map(|(&w, &xi)| i32::from(w) * i32::from(xi))
                .sum();
        }
    }
}

/// TFLite's `SaturatingRoundingDoublingHighMul`: the high 32 bits of 2·a·b rounded to nearest,
/// ties toward +∞ (its negative nudge is 1 − 2³⁰, not −2³⁰), saturating the one overflowing case
/// a = b = i32::MIN.
pub const fn saturating_rounding_doubling_high_mul(a: i32, b: i32) -> i32 {
    if a == i32::MIN && b == i32::MIN {
        return i32::MAX;
    }
    let ab = a as i64 * b as i64;
    let nudge = if ab >= 0 { 1 << 30 } else { 1 - (1 << 30) };
    // Integer division truncates toward zero, as in C++: that is what makes the nudge round.
    ((ab + nudge) / (1i64 << 31)) as i32
}

/// TFLite's `RoundingDivideByPOT`: x / 2^exponent rounded to nearest, ties away from zero;
/// `exponent` in 0 ..= 31.
pub const fn rounding_divide_by_pot(x: i32, exponent: u32) -> i32 {
    let exponent = if exponent > 31 { 31 } else { exponent };
    let mask = ((1u64 << exponent) - 1) as i32;
    let remainder = x & mask;
    let threshold = (mask >> 1) + (x < 0) as i32;
    (x >> exponent) + (remainder > threshold) as i32
}

/// TFLite's `MultiplyByQuantizedMultiplier`: x · m · 2^(shift − 31) with the reference kernels'
/// two roundings (the high multiply's ties toward +∞, then the shift's ties away from zero). `m` is a Q31 multiplier in [2³⁰, 2³¹) (or 0); `shift` in −31 ..= 30, positive
/// shifts left (the left shift wraps like the reference's int32 arithmetic on real hardware).
pub const fn multiply_by_quantized_multiplier(x: i32, m: i32, shift: i32) -> i32 {
    let left = if shift > 0 { shift as u32 } else { 0 };
    let right = if shift < 0 { shift.unsigned_abs() } else { 0 };
    rounding_divide_by_pot(
        saturating_rounding_doubling_high_mul(x.wrapping_shl(left), m),
        right,
    )
}

/// [`multiply_by_quantized_multiplier`]`(a, m, −e)` in one rounding high multiply and one
/// rounding shift, for |a| < 2³⁰, 0 ≤ m and 0 ≤ e ≤ 31 (the hidden layers of real files;
/// [`QuantizedActor`](super::quantized::QuantizedActor) checks the conditions per layer when it
/// loads a file, not per row). Outside that domain the result is some integer (no panic).
///
/// Why it is the same integer: with q = SRDHM(a, m) = ⌊(a·m + 2³⁰)/2³¹⌋ = ⌊(2a·m + 2³¹)/2³²⌋
/// (TFLite's nudges give exactly this floor for both signs; on the M4 one `SMMULR`), e = 0 is q
/// itself, and for e ≥ 1 the ties-away-from-zero shift is ⌊(q + 2^(e−1) − 𝟙(q < 0))/2^e⌋;
/// 𝟙(a < 0) may stand for 𝟙(q < 0): they differ only when q = 0, where both give 0. So the result
/// is ⌊(q − 𝟙(a < 0)·𝟙(e ≥ 1) + ⌊2^e/2⌋)/2^e⌋, computed without branches. No step overflows:
/// |q| < 2³⁰.
#[inline(always)]
pub fn requantize_fast(a: i32, m: i32, e: u32) -> i32 {
    let a2 = a.wrapping_mul(2);
    #[cfg(veer_dsp)]
    let q = super::dsp::smmulr(a2, m);
    #[cfg(not(veer_dsp))]
    let q = ((i64::from(a2) * i64::from(m) + (1 << 31)) >> 32) as i32;
    let e = e & 31;
    let half = (1u32 << e) >> 1;
    // −1 when e ≥ 1 (half in 1 ..= 2³⁰, so −half has its top bit set), else 0.
    let e_pos = (half.wrapping_neg() as i32) >> 31;
    let v = q.wrapping_add((a >> 31) & e_pos);
    v.wrapping_add(half as i32) >> e
}

/// A hidden layer's requantization on its fast path, for as many rows as every slice holds:
/// dst_j = clamp([`requantize_fast`](acc_j + b_j, M_j, −shift_j) + z, ±32767) with the zero
/// point z = [`HIDDEN_ZERO_POINT`], b, M and shift little-endian i32 words. Only for the fast
/// path's domain, which [`QuantizedActor`](super::quantized::QuantizedActor) checks per layer
/// when it loads a file: every shift in −31 ..= 0, 0 ≤ M < 2³¹, |acc_j + b_j| < 2³⁰; outside it
/// the result is some integers (no panic).
///
/// On the M4 an inline-assembly loop over pairs of rows (`dsp::requantize_rows`, when the words
/// are 4-byte aligned), on x86-64 an SSE2 loop over groups of four rows (`sse2::requantize_rows`),
/// and [`requantize_portable_rows`] for the rest; elsewhere that Rust loop alone: the same
/// integers (public so the firmware's `kerneltest` can compare them on the target).
pub fn requantize_hidden_rows(
    acc: &[i32],
    bias: &[u8],
    multiplier: &[u8],
    shift: &[u8],
    dst: &mut [i16],
) {
    let done = target_requantize_rows(acc, bias, multiplier, shift, dst);
    fn rest(b: &[u8], rows: usize) -> &[u8] {
        b.get(4 * rows..).unwrap_or(&[])
    }
    requantize_portable_rows(
        acc.get(done..).unwrap_or(&[]),
        rest(bias, done),
        rest(multiplier, done),
        rest(shift, done),
        dst.get_mut(done..).unwrap_or(&mut []),
    );
}

/// The target's own loop of [`requantize_hidden_rows`] alone (the M4's two-row asm loop, SSE2's
/// four-row loop): the leading rows it did (a multiple of 2 or 4; 0 on other targets and, on the
/// M4, for unaligned words); the caller does the rest. Public so that tests can tell that it ran.
pub fn target_requantize_rows(
    acc: &[i32],
    bias: &[u8],
    multiplier: &[u8],
    shift: &[u8],
    dst: &mut [i16],
) -> usize {
    #[cfg(veer_dsp)]
    let done = super::dsp::requantize_rows(acc, bias, multiplier, shift, dst);
    #[cfg(all(not(veer_dsp), target_arch = "x86_64", target_feature = "sse2"))]
    let done = super::sse2::requantize_rows(acc, bias, multiplier, shift, dst);
    #[cfg(not(any(veer_dsp, all(target_arch = "x86_64", target_feature = "sse2"))))]
    let done = {
        let _ = (acc, bias, multiplier, shift, dst);
        0
    };
    done
}

/// [`requantize_hidden_rows`] in plain Rust, one row at a time with [`requantize_fast`].
pub fn requantize_portable_rows(
    acc: &[i32],
    bias: &[u8],
    multiplier: &[u8],
    shift: &[u8],
    dst: &mut [i16],
) {
    for ((((d, s), b), m), sh) in dst
        .iter_mut()
        .zip(acc)
        .zip(bias.chunks_exact(4))
        .zip(multiplier.chunks_exact(4))
        .zip(shift.chunks_exact(4))
    {
        let y = requantize_fast(s.wrapping_add(le(b)), le(m), le(sh).unsigned_abs());
        *d = y.wrapping_add(HIDDEN_ZERO_POINT).clamp(-ACT_MAX, ACT_MAX) as i16;
    }
}

#[cfg(test)]
pub(crate) mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    /// The test LCG (veer-testkit), shared by the policy tests.
    pub(crate) use veer_testkit::Lcg;

    /// Packs a row-major rows × cols matrix (weights in [−127, 127]).
    pub(crate) fn pack(w: &[i8], rows: usize, cols: usize) -> Vec<u8> {
        let (rp, cp) = padded(rows, cols);
        let mut b = std::vec![0u8; rp * cp];
        assert_eq!(super::pack(w, rows, cols, &mut b), Ok(()));
        b
    }

    #[test]
    fn the_layout_stores_each_row_pair_as_weight_pairs() {
        // By the module docs' formula, written out: bytes (w_{2p,i} + 128, w_{2p+1,i}) at
        // 2(p·C + i), i.e. the i16 h = 256·w_{2p+1,i} + w_{2p,i} + 128.
        let (rows, cols) = (5, 6);
        let w: Vec<i8> = (0..rows * cols)
            .map(|k| [127, -127, 0, 1, -1, 64, -65][k % 7])
            .collect();
        let packed = pack(&w, rows, cols);
        let (rp, cp) = padded(rows, cols);
        assert_eq!((rp, cp, packed.len()), (6, 8, 48));
        let at = |j: usize, i: usize| {
            if j < rows && i < cols {
                i32::from(w[j * cols + i])
            } else {
                0
            }
        };
        for p in 0..rp / 2 {
            for i in 0..cp {
                let k = 2 * (p * cp + i);
                let h = i32::from(i16::from_le_bytes([packed[k], packed[k + 1]]));
                assert_eq!(
                    h,
                    256 * at(2 * p + 1, i) + at(2 * p, i) + 128,
                    "pair {p} column {i}"
                );
                assert_eq!(packed_weight(&packed, 2 * p, i, cp), at(2 * p, i));
                assert_eq!(packed_weight(&packed, 2 * p + 1, i, cp), at(2 * p + 1, i));
            }
        }
        // Every one of the 65536 byte pairs decodes to weights that encode to it again.
        for h in 0..=u16::MAX {
            let bytes = h.to_le_bytes();
            let (even, odd) = split_pair(bytes);
            assert!(
                (-128..=127).contains(&even) && (-128..=127).contains(&odd),
                "{h}"
            );
            assert_eq!(pair_bytes(even as i8, odd as i8), bytes);
        }
        // Wrong lengths and −128 are refused, and leave the output alone.
        let mut out = [9u8; 48];
        assert_eq!(
            super::pack(&w[1..], rows, cols, &mut out),
            Err(Error::BadShape)
        );
        assert_eq!(
            super::pack(&w, rows, cols, &mut out[1..]),
            Err(Error::BadShape)
        );
        let mut bad = w.clone();
        bad[3] = i8::MIN;
        assert_eq!(
            super::pack(&bad, rows, cols, &mut out),
            Err(Error::BadShape)
        );
        assert_eq!(out, [9u8; 48]);
    }

    #[test]
    fn dot_rows_equals_an_i64_reference_on_random_shapes() {
        // `dot_rows` (on x86-64 the SSE2 kernel, on a DSP target the SMLALD one) and the portable
        // kernel it falls back to, each against the reference.
        type Kernel = fn(&[u8], &[i16], &mut [i32]);
        let kernels: [(&str, Kernel); 2] =
            [("dot_rows", dot_rows), ("portable", portable_dot_rows)];
        let mut rng = Lcg(7);
        for case in 0..300 {
            let rows = 1 + (rng.next_u32() % 130) as usize;
            let cols = 1 + (rng.next_u32() % 128) as usize;
            // Every fifth case at the extremes, in turn: ±127 at random against −32767; all +127
            // against +32767 (the largest Σ wx, and on the M4 the largest sum over the offset
            // bytes, 128·255·32767); all −127 against +32767 (the most negative Σ wx).
            let extreme = (case % 5 == 0).then_some(case / 5 % 3);
            let w: Vec<i8> = (0..rows * cols)
                .map(|_| match (extreme, rng.next_u32() % 2) {
                    (Some(0), 0) | (Some(1), _) => 127,
                    (Some(_), _) => -127,
                    (None, _) => rng.weight(),
                })
                .collect();
            let (rp, cp) = padded(rows, cols);
            let mut x = std::vec![0i16; cp];
            for v in x.iter_mut().take(cols) {
                *v = match extreme {
                    Some(0) => -32767,
                    Some(_) => 32767,
                    None => rng.code(),
                };
            }
            let packed = pack(&w, rows, cols);
            // On x86-64 the SSE2 kernel takes every one of these shapes itself.
            #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
            assert!(
                target_dot_rows(&packed, &x, &mut std::vec![0; rp]),
                "case {case}"
            );
            for (name, kernel) in kernels {
                let mut out = std::vec![i32::MIN; rp];
                kernel(&packed, &x, &mut out);
                for (j, o) in out.iter().enumerate() {
                    let reference: i64 = if j < rows {
                        (0..cols)
                            .map(|i| i64::from(w[j * cols + i]) * i64::from(x[i]))
                            .sum()
                    } else {
                        0
                    };
                    assert_eq!(i64::from(*o), reference, "{name} case {case} row {j}");
                }
            }
        }
    }

    #[test]
    fn dot_rows_equals_the_portable_kernel_on_unclean_shapes() {
        // Input lengths not a multiple of 4, odd or short outputs, short weights: whichever
        // kernel `dot_rows` picks, it writes what the portable kernel writes.
        let mut rng = Lcg(8);
        for case in 0..500 {
            let n = 1 + (rng.next_u32() % 140) as usize;
            let rows = 1 + (rng.next_u32() % 20) as usize;
            let bytes = (rng.next_u32() as usize) % (2 * n * rows + 16);
            // Any bytes: weight pairs with −128 on either row included.
            let packed: Vec<u8> = (0..bytes).map(|_| rng.next_u32() as u8).collect();
            let x: Vec<i16> = (0..n).map(|_| rng.code()).collect();
            let mut want = std::vec![7i32; rows];
            let mut got = want.clone();
            portable_dot_rows(&packed, &x, &mut want);
            dot_rows(&packed, &x, &mut got);
            assert_eq!(got, want, "case {case}: n {n} rows {rows} bytes {bytes}");
        }
    }

    #[test]
    fn no_columns_give_empty_sums_without_panicking() {
        let packed = [1u8, 2, 3, 4, 5, 6, 7, 8];
        for kernel in [dot_rows, portable_dot_rows] {
            let mut out = [7i32; 4];
            kernel(&packed, &[], &mut out);
            assert_eq!(out, [0; 4]);
        }
    }

    /// x·m·2^(shift−31) with TFLite's two roundings, modelled in i128 from their definitions:
    /// ⌊(x·m + 2³⁰) / 2³¹⌋ (nearest, ties up), then nearest with ties away from zero.
    fn requantize_reference(x: i32, m: i32, shift: i32) -> i32 {
        fn round_half_away(n: i128, d: i128) -> i128 {
            let q = (n.abs() + d / 2) / d;
            if n < 0 {
                -q
            } else {
                q
            }
        }
        let x = if shift > 0 {
            i128::from(x.wrapping_shl(shift as u32))
        } else {
            i128::from(x)
        };
        let high = if x == i128::from(i32::MIN) && m == i32::MIN {
            i128::from(i32::MAX)
        } else {
            (x * i128::from(m) + (1 << 30)).div_euclid(1 << 31)
        };
        if shift >= 0 {
            high as i32
        } else {
            round_half_away(high, 1 << (-shift)) as i32
        }
    }

    #[test]
    fn requantization_matches_an_independent_model() {
        let mut rng = Lcg(11);
        for case in 0..50_000 {
            let x = (rng.next_u32() as i32) >> (rng.next_u32() % 28);
            let x = if case % 2 == 0 { x } else { -x };
            let m = (1 << 30) + (rng.next_u32() % (1 << 30)) as i32;
            let shift = match case % 10 {
                0 => (rng.next_u32() % 4) as i32,
                _ => -((rng.next_u32() % 32) as i32),
            };
            let x = if shift > 0 { x >> 5 } else { x };
            assert_eq!(
                multiply_by_quantized_multiplier(x, m, shift),
                requantize_reference(x, m, shift),
                "x {x} m {m} shift {shift}"
            );
        }
    }

    #[test]
    fn requantization_edge_cases() {
        // Saturation: the only overflowing product.
        assert_eq!(
            saturating_rounding_doubling_high_mul(i32::MIN, i32::MIN),
            i32::MAX
        );
        assert_eq!(
            saturating_rounding_doubling_high_mul(i32::MIN, i32::MAX),
            -i32::MAX
        );
        // The high multiply's ties go up, the shift's away from zero.
        assert_eq!(saturating_rounding_doubling_high_mul(3, 1 << 30), 2); // 1.5
        assert_eq!(saturating_rounding_doubling_high_mul(-3, 1 << 30), -1); // −1.5
        assert_eq!(saturating_rounding_doubling_high_mul(-5, 1 << 30), -2); // −2.5
        assert_eq!(rounding_divide_by_pot(5, 1), 3); // 2.5
        assert_eq!(rounding_divide_by_pot(-5, 1), -3); // −2.5
        assert_eq!(rounding_divide_by_pot(-6, 2), -2); // −1.5
        assert_eq!(rounding_divide_by_pot(-7, 2), -2); // −1.75
        assert_eq!(rounding_divide_by_pot(-5, 2), -1); // −1.25
        assert_eq!(rounding_divide_by_pot(7, 0), 7);
        assert_eq!(rounding_divide_by_pot(i32::MIN, 31), -1);
        assert_eq!(rounding_divide_by_pot(i32::MAX, 31), 1);
        assert_eq!(rounding_divide_by_pot(-1, 40), 0); // exponent clamped to 31
                                                       // Negative shift divides; positive shift multiplies first.
        assert_eq!(multiply_by_quantized_multiplier(1000, 1 << 30, -1), 250);
        assert_eq!(multiply_by_quantized_multiplier(1000, 1 << 30, 2), 2000);
        assert_eq!(multiply_by_quantized_multiplier(-1000, 1 << 30, -3), -63); // −62.5
        assert_eq!(multiply_by_quantized_multiplier(-20, 1 << 30, -2), -3); // −10 / 4 = −2.5
        assert_eq!(multiply_by_quantized_multiplier(0, i32::MAX, -31), 0);
        assert_eq!(
            multiply_by_quantized_multiplier(i32::MAX, i32::MAX, 0),
            i32::MAX - 1
        );
    }

    #[test]
    fn fast_requantization_equals_tflite_on_its_domain() {
        let mut rng = Lcg(21);
        let check = |a: i32, m: i32, e: u32| {
            let want = multiply_by_quantized_multiplier(a, m, -(e as i32));
            assert_eq!(requantize_fast(a, m, e), want, "a {a} m {m} e {e}");
            assert_eq!(
                want,
                requantize_reference(a, m, -(e as i32)),
                "a {a} m {m} e {e}"
            );
        };
        let lim = (1 << 30) - 1;
        for e in 0..=31u32 {
            for m in [0, 1 << 30, (1 << 30) + 1, i32::MAX, i32::MAX - 1, 3 << 29] {
                for a in [
                    0,
                    1,
                    -1,
                    2,
                    -2,
                    3,
                    -3,
                    lim,
                    -lim,
                    1 << 20,
                    -(1 << 20),
                    1 << 29,
                ] {
                    check(a, m, e);
                }
                // Ties of the shift: high = ±k·2^(e−1) exactly (m = 2³⁰ halves a).
                for k in [1, 3, 5] {
                    let t = (k as i64) << e;
                    if e > 0 && t < i64::from(lim) {
                        check(t as i32, 1 << 30, e);
                        check(-t as i32, 1 << 30, e);
                        check(t as i32 + 1, 1 << 30, e);
                        check(-t as i32 - 1, 1 << 30, e);
                    }
                }
            }
        }
        for _ in 0..200_000 {
            let a = ((rng.next_u32() << 1) as i32) >> (2 + rng.next_u32() % 28);
            let m = if rng.next_u32() % 50 == 0 {
                0
            } else {
                (1 << 30) + (rng.next_u32() % (1 << 30)) as i32
            };
            let e = rng.next_u32() % 32;
            check(a, m, e);
            check(a & !((1 << e.saturating_sub(1)) - 1), 1 << 30, e);
        }
    }

    #[test]
    fn fast_requantization_rows_equal_the_row_by_row_loop() {
        // On x86-64 the SSE2 loop over groups of four rows: every shift, multipliers at both
        // ends of their range and 0, sums up to the domain's |acc + b| < 2³⁰, odd lengths.
        let mut rng = Lcg(21);
        let words = |v: &[i32]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
        for case in 0..2000 {
            let n = (rng.next_u32() % 41) as usize;
            let big = (1 << 30) - 1;
            let acc: Vec<i32> = (0..n)
                .map(|_| match rng.next_u32() % 4 {
                    0 => [big / 2, -big / 2, 0, 1][(rng.next_u32() % 4) as usize],
                    _ => (rng.next_u32() % (1 << 29)) as i32 - (1 << 28),
                })
                .collect();
            let bias: Vec<i32> = acc
                .iter()
                .map(|a| match rng.next_u32() % 3 {
                    0 => big.min(big - a.abs()) * a.signum(),
                    _ => (rng.next_u32() % 4096) as i32 - 2048,
                })
                .collect();
            let m: Vec<i32> = (0..n)
                .map(|_| match rng.next_u32() % 5 {
                    0 => 0,
                    1 => 1 << 30,
                    2 => i32::MAX,
                    _ => (1 << 30) + (rng.next_u32() >> 2) as i32,
                })
                .collect();
            let shift: Vec<i32> = (0..n).map(|_| -((rng.next_u32() % 32) as i32)).collect();
            let (b, m, s) = (words(&bias), words(&m), words(&shift));
            let mut want = std::vec![7i16; n];
            let mut got = want.clone();
            requantize_portable_rows(&acc, &b, &m, &s, &mut want);
            requantize_hidden_rows(&acc, &b, &m, &s, &mut got);
            assert_eq!(got, want, "case {case}");
        }
    }
}
