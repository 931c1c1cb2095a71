//! The x86-64 kernel of [`kernel::dot_rows`](super::kernel::dot_rows): SSE2's `pmaddwd`
//! (`_mm_madd_epi16`, eight i16 × i16 products summed in pairs into four i32) on the packed 2 × 4
//! tiles as they are in the file.
//!
//! Why explicit: the portable kernel's loops compile to `pmaddwd` with every other i16 lane zero
//! (four products per instruction, ≈ 3× the instructions of this one), because LLVM's cost model
//! rejects a full-width `pmaddwd` for signed 16-bit operands on the SSE2 baseline; with
//! Rust 1.85 an explicit intrinsic is `unsafe`. SSE2 is part of the x86-64 baseline, so every
//! x86-64 build has this path (`cfg(target_feature = "sse2")`, set at compile time).
//!
//! Scheme: once per call the input of every 4-column chunk is written twice,
//! (x₀, x₁, x₂, x₃, x₀, x₁, x₂, x₃), into a stack buffer, matching a tile's byte order (row 2p's
//! four weights, then row 2p + 1's). Per 16 weight bytes (two tiles) one unaligned load, the bytes
//! sign-extended to i16 by unpacking each with itself and shifting right by 8, and per tile one
//! `pmaddwd` with the doubled input: lanes (row 2p, row 2p, row 2p + 1, row 2p + 1). Every product
//! and partial sum is exact (|Σ| < 2³⁰), so the result is the portable kernel's bit for bit.
#![allow(unsafe_code)]

use super::quantized::MAX_WIDTH;
use core::arch::x86_64::{
    __m128i, _mm_add_epi32, _mm_loadl_epi64, _mm_loadu_si128, _mm_madd_epi16, _mm_setzero_si128,
    _mm_srai_epi16, _mm_storeu_si128, _mm_unpackhi_epi8, _mm_unpacklo_epi8,
};

/// [`kernel::dot_rows`](super::kernel::dot_rows) when the shapes are the clean ones of its
/// contract (`x.len()` a multiple of 4, at most [`MAX_WIDTH`], `out.len()` even); returns whether
/// it ran. Rows are computed for as many whole row pairs as `packed` and `out` hold.
pub(super) fn dot_rows(packed: &[u8], x: &[i16], out: &mut [i32]) -> bool {
    if x.len() % 4 != 0 || x.len() > MAX_WIDTH || out.len() % 2 != 0 {
        return false;
    }
    let mut doubled = [0i16; 2 * MAX_WIDTH];
    for (d, c) in doubled.chunks_exact_mut(8).zip(x.chunks_exact(4)) {
        let (a, b) = d.split_at_mut(4);
        a.copy_from_slice(c);
        b.copy_from_slice(c);
    }
    let tile_row = 2 * x.len();
    let xd = doubled.get(..tile_row).unwrap_or(&[]);
    for (pair, acc) in packed.chunks_exact(tile_row).zip(out.chunks_exact_mut(2)) {
        let mut blocks = pair.chunks_exact(16);
        let mut xs = xd.chunks_exact(16);
        // SAFETY: SSE2 is enabled (cfg). Every load reads inside its slice: 16 bytes of a 16-byte
        // weight chunk, 8 i16 at offsets 0 and 8 of a 16-element input chunk, below 8 bytes of an
        // 8-byte tile and 8 i16 of an 8-element input slice; the store writes a 4 × i32 local.
        unsafe {
            let mut s = _mm_setzero_si128();
            for (b, xq) in (&mut blocks).zip(&mut xs) {
                let w = _mm_loadu_si128(b.as_ptr().cast::<__m128i>());
                let lo = _mm_srai_epi16(_mm_unpacklo_epi8(w, w), 8);
                let hi = _mm_srai_epi16(_mm_unpackhi_epi8(w, w), 8);
                let x0 = _mm_loadu_si128(xq.as_ptr().cast::<__m128i>());
                let x1 = _mm_loadu_si128(xq.as_ptr().add(8).cast::<__m128i>());
                s = _mm_add_epi32(s, _mm_madd_epi16(lo, x0));
                s = _mm_add_epi32(s, _mm_madd_epi16(hi, x1));
            }
            // An odd tile count leaves one tile (8 bytes) and its 8 doubled inputs.
            if let (Some(t), Some(xq)) = (blocks.remainder().get(..8), xs.remainder().get(..8)) {
                let w = _mm_loadl_epi64(t.as_ptr().cast::<__m128i>());
                let lo = _mm_srai_epi16(_mm_unpacklo_epi8(w, w), 8);
                s = _mm_add_epi32(s, _mm_madd_epi16(lo, _mm_loadu_si128(xq.as_ptr().cast())));
            }
            let mut lanes = [0i32; 4];
            _mm_storeu_si128(lanes.as_mut_ptr().cast::<__m128i>(), s);
            if let ([r0, r1], [a, b, c, d]) = (acc, lanes) {
                *r0 = a + b;
                *r1 = c + d;
            }
        }
    }
    true
}
