//! The x86-64 kernels of the actors, in SSE2 (part of the x86-64 baseline, so every x86-64 build
//! has them: `cfg(target_feature = "sse2")`, set at compile time). Each gives exactly what the
//! portable Rust it replaces gives (integers, or f32 bits), and the tests compare them:
//!
//! - `dot_rows`: [`kernel::dot_rows`](super::kernel::dot_rows), `pmaddwd` on the weight pairs
//!   (below);
//! - `requantize_rows`: [`kernel::requantize_hidden_rows`](super::kernel::requantize_hidden_rows)
//!   four rows at a time (`pmuludq` for the 64-bit products, f32 exponent bits for the per-row
//!   powers of two);
//! - `dots_f32`: the f32 [`Actor`](super::actor::Actor)'s matrix–vector product, four rows at a
//!   time with the scalar loop's eight partial sums per row.
//!
//! ## The int8 kernel
//! SSE2's `pmaddwd` (`_mm_madd_epi16`, eight i16 × i16 products summed in pairs into four i32)
//! on the weight pairs of the packed layout as they are in the file.
//!
//! Why explicit: the portable kernel's loops compile to `pmaddwd` with every other i16 lane zero
//! (four products per instruction, ≈ 3× the instructions of this one), because LLVM's cost model
//! rejects a full-width `pmaddwd` for signed 16-bit operands on the SSE2 baseline. SSE2 is part
//! of the x86-64 baseline, so every x86-64 build has this path (`cfg(target_feature = "sse2")`,
//! set at compile time).
//!
//! Scheme: per 8 columns of a row pair, one unaligned load of the 8 weight pairs h and one of the
//! 8 inputs as they are. Row 2p + 1's weights are h's high bytes, sign-extended by one arithmetic
//! shift right by 8; row 2p's offset bytes w + 128 are h's low bytes, by one mask. One `pmaddwd`
//! each with the inputs; row 2p's sums then lose 128·Σᵢxᵢ, summed once per call. Two row pairs
//! run together and share the input loads, and their four sums leave in one vector (a 4 × 4
//! transpose folded into the last additions). Every product and partial sum is exact
//! (|Σ| < 2³¹), so the result is the portable kernel's bit for bit.
#![allow(unsafe_code)]

use super::int8::{ACT_MAX, HIDDEN_ZERO_POINT, MAX_WIDTH};
use super::sum::{add_tail, reduce};
use core::arch::x86_64::{
    __m128, __m128i, _mm_add_epi32, _mm_add_epi64, _mm_add_ps, _mm_and_si128, _mm_andnot_si128,
    _mm_castsi128_ps, _mm_cmpgt_epi32, _mm_cvtsi32_si128, _mm_cvttps_epi32, _mm_loadl_epi64,
    _mm_loadu_ps, _mm_loadu_si128, _mm_madd_epi16, _mm_max_epi16, _mm_movehl_ps, _mm_movelh_ps,
    _mm_mul_epu32, _mm_mul_ps, _mm_or_si128, _mm_packs_epi32, _mm_set1_epi16, _mm_set1_epi32,
    _mm_set_epi32, _mm_setzero_ps, _mm_setzero_si128, _mm_sll_epi64, _mm_slli_epi32,
    _mm_srai_epi16, _mm_srai_epi32, _mm_srl_epi64, _mm_srli_epi64, _mm_storel_epi64, _mm_storeu_ps,
    _mm_storeu_si128, _mm_sub_epi32, _mm_unpackhi_epi32, _mm_unpackhi_epi64, _mm_unpackhi_ps,
    _mm_unpacklo_epi32, _mm_unpacklo_epi64, _mm_unpacklo_ps, _mm_xor_si128,
};

/// [`kernel::dot_rows`](super::kernel::dot_rows) when the shapes are the clean ones of its
/// contract (`x.len()` a multiple of 4 in 4 ..= [`MAX_WIDTH`], `out.len()` even); returns
/// whether it ran. Rows are computed for as many whole row pairs as `packed` and `out` hold.
pub(super) fn dot_rows(packed: &[u8], x: &[i16], out: &mut [i32]) -> bool {
    if x.is_empty() || x.len() % 4 != 0 || x.len() > MAX_WIDTH || out.len() % 2 != 0 {
        return false;
    }
    let pair_row = 2 * x.len();
    // Subtracted from row 2p's sums over the offset bytes (|128·Σx| ≤ 2²⁹).
    let k: i32 = 128 * x.iter().map(|&v| i32::from(v)).sum::<i32>();
    let mut done = 0;
    for (o, q) in out
        .chunks_exact_mut(4)
        .zip(packed.chunks_exact(2 * pair_row))
    {
        let (p0, p1) = q.split_at(pair_row);
        let sums = row_sums(pair_sums([p0, p1], x), k);
        // SAFETY: SSE2 is enabled (cfg); one unaligned store of 4 i32 into the 4-element `o`.
        unsafe { _mm_storeu_si128(o.as_mut_ptr().cast::<__m128i>(), sums) };
        done += 1;
    }
    // One row pair left over (an odd pair count, or fewer quads in `packed` than in `out`).
    let rest = packed
        .get(2 * pair_row * done..)
        .and_then(|p| p.get(..pair_row));
    if let (Some(o), Some(p)) = (out.get_mut(4 * done..4 * done + 2), rest) {
        let [acc] = pair_sums([p], x);
        // SAFETY: SSE2 is enabled (cfg); a zero vector, and one 8-byte store of the two lower
        // i32 lanes into the 2-element `o`.
        unsafe {
            let sums = row_sums([acc, [_mm_setzero_si128(); 2]], k);
            _mm_storel_epi64(o.as_mut_ptr().cast::<__m128i>(), sums);
        }
    }
    true
}

/// The accumulators (row 2p, row 2p + 1) of each of the `P` row pairs (2·`x.len()` bytes of
/// weight pairs each) over the input `x` (a multiple of 4 long): row j's sum is the sum of its
/// vector's four lanes. Zeros if a slice has another length.
#[inline(always)]
fn pair_sums<const P: usize>(pairs: [&[u8]; P], x: &[i16]) -> [[__m128i; 2]; P] {
    // SAFETY: SSE2 is enabled (cfg); register operations only.
    let mut acc = unsafe { [[_mm_setzero_si128(); 2]; P] };
    if pairs.iter().any(|p| p.len() != 2 * x.len()) || x.len() % 4 != 0 {
        return acc;
    }
    let (full, half) = (x.len() / 8, x.len() % 8 == 4);
    // SAFETY: SSE2 is enabled (cfg). Block c < full reads x[8c .. 8c + 8] and bytes
    // 16c .. 16c + 16 of each pair; the half block c = full reads x[8c .. 8c + 4] and bytes
    // 16c .. 16c + 8; all inside (each pair is 2·x.len() bytes, checked above). Loads are
    // unaligned.
    unsafe {
        for c in 0..full {
            let xv = _mm_loadu_si128(x.as_ptr().add(8 * c).cast::<__m128i>());
            let w = pairs.map(|p| _mm_loadu_si128(p.as_ptr().add(16 * c).cast::<__m128i>()));
            accumulate(&mut acc, w, xv);
        }
        if half {
            let xv = _mm_loadl_epi64(x.as_ptr().add(8 * full).cast::<__m128i>());
            let w = pairs.map(|p| _mm_loadl_epi64(p.as_ptr().add(16 * full).cast::<__m128i>()));
            accumulate(&mut acc, w, xv);
        }
    }
    acc
}

/// The four row sums (rows 2p, 2p + 1, 2p + 2, 2p + 3) of two row pairs' accumulators, in one
/// vector: a 4 × 4 transpose folded into the additions, then −`k` on the even rows.
#[inline(always)]
fn row_sums([[e0, o0], [e1, o1]]: [[__m128i; 2]; 2], k: i32) -> __m128i {
    // SAFETY: SSE2 is enabled (cfg); register operations only.
    unsafe {
        // (Σ lanes 0, 2 and Σ lanes 1, 3 of e and o, interleaved): (e₀₂, o₀₂, e₁₃, o₁₃).
        let half = |e, o| _mm_add_epi32(_mm_unpacklo_epi32(e, o), _mm_unpackhi_epi32(e, o));
        let (s0, s1) = (half(e0, o0), half(e1, o1));
        let sums = _mm_add_epi32(_mm_unpacklo_epi64(s0, s1), _mm_unpackhi_epi64(s0, s1));
        _mm_sub_epi32(sums, _mm_set_epi32(0, k, 0, k))
    }
}

/// acc_p += (pmaddwd(w_{2p} + 128, x), pmaddwd(w_{2p+1}, x)) for each of the `P` vectors of 8
/// weight pairs, the bytes split as in the module docs.
#[inline(always)]
fn accumulate<const P: usize>(acc: &mut [[__m128i; 2]; P], w: [__m128i; P], x: __m128i) {
    for ([even_acc, odd_acc], h) in acc.iter_mut().zip(w) {
        // SAFETY: SSE2 is enabled (cfg); register operations only.
        unsafe {
            let even = _mm_and_si128(h, _mm_set1_epi16(0xFF));
            let odd = _mm_srai_epi16(h, 8);
            *even_acc = _mm_add_epi32(*even_acc, _mm_madd_epi16(even, x));
            *odd_acc = _mm_add_epi32(*odd_acc, _mm_madd_epi16(odd, x));
        }
    }
}

/// out_j = Σᵢ w_ji·xᵢ for the rows of `w` (little-endian f32, row-major, `x.len()` columns), as
/// many as `w` and `out` hold, with the bits of [`actor`](super::actor)'s scalar dot product.
///
/// Why it keeps the bits: the scalar product keeps eight partial sums, lane k taking the columns
/// i ≡ k (mod 8), and adds them pairwise at the end, ((s₀ + s₄) + (s₁ + s₅)) + ((s₂ + s₆) +
/// (s₃ + s₇)); here lanes 0–3 and 4–7 are two `__m128` and each lane sees the same `mulps` and
/// `addps` (one rounding each, no fused multiply-add) in the same order, a last half chunk of 4
/// columns goes to lanes 0–3 as in the scalar loop, and four rows are reduced at once after a
/// 4 × 4 transpose with the same additions. Fewer than 4 columns left over (never the case for
/// the actor's 20- and 128-wide inputs) go through the scalar `sum::add_tail` and
/// `actor::reduce`. Why faster: the scalar loop is one chain of dependent additions per row;
/// four rows at a time give eight independent chains and share every input load.
pub(super) fn dots_f32(w: &[u8], x: &[f32], out: &mut [f32]) {
    let row = 4 * x.len();
    if row == 0 {
        out.iter_mut().for_each(|o| *o = 0.0);
        return;
    }
    let mut blocks = w.chunks_exact(4 * row);
    let mut outs = out.chunks_exact_mut(4);
    for (o, block) in (&mut outs).zip(&mut blocks) {
        let (lo, hi) = partial_sums::<4>(block, x);
        if x.len() % 4 == 0 {
            let ([l0, l1, l2, l3], [h0, h1, h2, h3]) = (lo, hi);
            // SAFETY: SSE2 is enabled (cfg); register operations and one store of 4 f32
            // into the 4-element chunk `o`.
            unsafe {
                let (s0, s1) = (_mm_add_ps(l0, h0), _mm_add_ps(l1, h1));
                let (s2, s3) = (_mm_add_ps(l2, h2), _mm_add_ps(l3, h3));
                let (t0, t1) = (_mm_unpacklo_ps(s0, s1), _mm_unpacklo_ps(s2, s3));
                let (t2, t3) = (_mm_unpackhi_ps(s0, s1), _mm_unpackhi_ps(s2, s3));
                let c01 = _mm_add_ps(_mm_movelh_ps(t0, t1), _mm_movehl_ps(t1, t0));
                let c23 = _mm_add_ps(_mm_movelh_ps(t2, t3), _mm_movehl_ps(t3, t2));
                _mm_storeu_ps(o.as_mut_ptr(), _mm_add_ps(c01, c23));
            }
        } else {
            for ((o, r), (l, h)) in o
                .iter_mut()
                .zip(block.chunks_exact(row))
                .zip(lo.into_iter().zip(hi))
            {
                *o = finish(l, h, r, x);
            }
        }
    }
    for (o, r) in outs
        .into_remainder()
        .iter_mut()
        .zip(blocks.remainder().chunks_exact(row))
    {
        let ([lo], [hi]) = partial_sums::<1>(r, x);
        *o = finish(lo, hi, r, x);
    }
}

/// Lanes 0–3 and 4–7 of the eight partial sums of each of the `R` rows in `w` (`R` rows of
/// `x.len()` f32) over the whole chunks of 8 columns and a last half chunk of 4; zeros if `w` is
/// shorter.
#[inline(always)]
fn partial_sums<const R: usize>(w: &[u8], x: &[f32]) -> ([__m128; R], [__m128; R]) {
    let n = x.len();
    // SAFETY: SSE2 is enabled (cfg). Chunk q < n / 8 reads x[8q .. 8q + 8] (inside x) and, of
    // row r < R, the f32 rn + 8q .. rn + 8q + 8 of w (inside: w holds R·4n bytes, checked); the
    // half chunk at c = 8⌊n/8⌋, taken only if c + 4 ≤ n, reads x[c .. c + 4] and the f32
    // rn + c .. rn + c + 4. Loads are unaligned.
    unsafe {
        let mut lo = [_mm_setzero_ps(); R];
        let mut hi = [_mm_setzero_ps(); R];
        if w.len() < R * 4 * n {
            return (lo, hi);
        }
        let wp = w.as_ptr().cast::<f32>();
        let whole = n / 8;
        for q in 0..whole {
            let xl = _mm_loadu_ps(x.as_ptr().add(8 * q));
            let xh = _mm_loadu_ps(x.as_ptr().add(8 * q + 4));
            for (r, (l, h)) in lo.iter_mut().zip(hi.iter_mut()).enumerate() {
                let p = wp.add(r * n + 8 * q);
                *l = _mm_add_ps(*l, _mm_mul_ps(_mm_loadu_ps(p), xl));
                *h = _mm_add_ps(*h, _mm_mul_ps(_mm_loadu_ps(p.add(4)), xh));
            }
        }
        let c = 8 * whole;
        if c + 4 <= n {
            let xl = _mm_loadu_ps(x.as_ptr().add(c));
            for (r, l) in lo.iter_mut().enumerate() {
                *l = _mm_add_ps(*l, _mm_mul_ps(_mm_loadu_ps(wp.add(r * n + c)), xl));
            }
        }
        (lo, hi)
    }
}

/// One row's dot product from its partial-sum lanes: the columns [`partial_sums`] left (fewer
/// than 4) added in the scalar loop's way, then the scalar reduction.
fn finish(lo: __m128, hi: __m128, row: &[u8], x: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    // SAFETY: SSE2 is enabled (cfg); two stores of 4 f32 into the 8-element local.
    unsafe {
        _mm_storeu_ps(lanes.as_mut_ptr(), lo);
        _mm_storeu_ps(lanes.as_mut_ptr().add(4), hi);
    }
    let done = x.len() / 4 * 4;
    let (rest_w, rest_x) = (
        row.get(4 * done..).unwrap_or(&[]),
        x.get(done..).unwrap_or(&[]),
    );
    // The leftover columns follow a multiple of 8 or of 4 columns: lanes 0–2 or 4–6.
    add_tail(lanes.get_mut(done % 8..).unwrap_or(&mut []), rest_w, rest_x);
    reduce(lanes)
}

/// The hidden layers' fast-path requantization
/// ([`kernel::requantize_hidden_rows`](super::kernel::requantize_hidden_rows)) four rows at a time: dst_j = clamp([`requantize_fast`](super::kernel::requantize_fast)(acc_j + b_j,
/// M_j, −shift_j) − 32767, ±32767) for the first ⌊n/4⌋·4 of the n rows every slice holds;
/// returns how many rows it wrote. Only for the fast path's domain (|acc_j + b_j| < 2³⁰,
/// 0 ≤ M_j < 2³¹, shift_j in −31 ..= 0), where it gives the scalar function's integers.
///
/// The two steps without 64-bit signed multiplies or per-lane shifts, which SSE2 lacks:
/// - q = ⌊(2a·M + 2³¹)/2³²⌋: `pmuludq` gives the unsigned product u(2a)·M, and for 2a < 0,
///   u(2a) = 2a + 2³², so q is the high word of u(2a)·M + 2³¹ minus M (exact modulo 2³², and
///   q fits an i32).
/// - ⌊t/2^e⌋ for t = q − 𝟙(a < 0)𝟙(e ≥ 1) + ⌊2^e/2⌋: with u = t + 2³¹ (flip the sign bit),
///   ⌊t/2^e⌋ = ⌊u·2^(31−e)/2³¹⌋ − 2^(31−e), one more `pmuludq`. The powers 2^(31−e) and
///   2^(e−1) come from f32 exponent bits and `cvttps2dq`, exact; for e = 0, 2³¹ is out of the
///   i32 range and converts to 0x8000_0000, which read as unsigned is 2³¹ itself.
pub(super) fn requantize_rows(
    acc: &[i32],
    bias: &[u8],
    multiplier: &[u8],
    shift: &[u8],
    dst: &mut [i16],
) -> usize {
    let n = super::int8::rows_in_all(acc, bias, multiplier, shift, dst) / 4 * 4;
    // SAFETY: SSE2 is enabled (cfg). For group g < n/4, the loads read 16 bytes at byte 16g of
    // `acc` (as i32), `bias`, `multiplier` and `shift`, inside each (n ≤ len, ≤ len/4 words);
    // the store writes 8 bytes at dst[4g ..] (n ≤ dst.len()). All unaligned.
    unsafe {
        let nudge = _mm_set_epi32(0, i32::MIN, 0, i32::MIN); // 2³¹ per 64-bit lane
        let sign = _mm_set1_epi32(i32::MIN);
        let zero_point = _mm_set1_epi32(HIDDEN_ZERO_POINT);
        let act_min = _mm_set1_epi16(-(ACT_MAX as i16));
        for g in 0..n / 4 {
            let load = |b: *const u8| _mm_loadu_si128(b.add(16 * g).cast::<__m128i>());
            let a = _mm_add_epi32(load(acc.as_ptr().cast()), load(bias.as_ptr()));
            let m = load(multiplier.as_ptr());
            let e = _mm_sub_epi32(_mm_setzero_si128(), load(shift.as_ptr()));
            let a2 = _mm_add_epi32(a, a);
            let q = _mm_sub_epi32(
                high_words(mul_lanes(a2, m), nudge, 32),
                _mm_and_si128(_mm_srai_epi32(a2, 31), m),
            );
            let e_pos = _mm_cmpgt_epi32(e, _mm_setzero_si128());
            let pow = |exp: __m128i| _mm_cvttps_epi32(_mm_castsi128_ps(_mm_slli_epi32(exp, 23)));
            let p = pow(_mm_sub_epi32(_mm_set1_epi32(127 + 31), e));
            // ⌊2^e/2⌋: 2^(e−1), and for e = 0 the conversion truncates 0.5 to 0.
            let half = pow(_mm_add_epi32(e, _mm_set1_epi32(127 - 1)));
            let t = _mm_add_epi32(
                _mm_add_epi32(q, _mm_and_si128(_mm_srai_epi32(a, 31), e_pos)),
                half,
            );
            let u = _mm_xor_si128(t, sign);
            let floor = high_words(mul_lanes(u, p), _mm_setzero_si128(), 31);
            let y = _mm_add_epi32(_mm_sub_epi32(floor, p), zero_point);
            let packed = _mm_max_epi16(_mm_packs_epi32(y, y), act_min);
            _mm_storel_epi64(dst.as_mut_ptr().add(4 * g).cast::<__m128i>(), packed);
        }
    }
    n
}

/// The four unsigned 32 × 32 → 64-bit products aᵢ·bᵢ: lanes 0 and 2 as the 64-bit halves of
/// the first vector, lanes 1 and 3 of the second.
#[inline(always)]
unsafe fn mul_lanes(a: __m128i, b: __m128i) -> (__m128i, __m128i) {
    // SAFETY: SSE2 register operations (the caller's cfg).
    unsafe {
        (
            _mm_mul_epu32(a, b),
            _mm_mul_epu32(_mm_srli_epi64(a, 32), _mm_srli_epi64(b, 32)),
        )
    }
}

/// Bits `k` .. `k` + 32 of each of the four 64-bit products of [`mul_lanes`] plus `add`, as four
/// 32-bit lanes in the original order (0 < k ≤ 32).
#[inline(always)]
unsafe fn high_words((even, odd): (__m128i, __m128i), add: __m128i, k: i32) -> __m128i {
    // SAFETY: SSE2 register operations (the caller's cfg).
    unsafe {
        let lo_words = _mm_set_epi32(0, -1, 0, -1);
        let even = _mm_srl_epi64(_mm_add_epi64(even, add), _mm_cvtsi32_si128(k));
        let odd = _mm_sll_epi64(_mm_add_epi64(odd, add), _mm_cvtsi32_si128(32 - k));
        _mm_or_si128(
            _mm_and_si128(even, lo_words),
            _mm_andnot_si128(lo_words, odd),
        )
    }
}
