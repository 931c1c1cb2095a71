//! The AVX2+FMA implementation. Every function here requires AVX2 and FMA, and that the
//! caller checked the bounds (`Gemm::check`).
use super::{AdamOut, Gemm, Init, Out, Post};

/// [`super::axpy_rows`] compiled for AVX2 (the compiler widens the loop; Rust never fuses
/// the multiply and add, so the bits equal the portable build's).
#[target_feature(enable = "avx2,fma")]
pub(super) fn axpy_rows(x: &[f32], w: &[f32], y: &mut [f32]) {
    super::axpy_rows_portable(x, w, y)
}
use std::arch::x86_64::*;

/// [`super::fma_burst`].
#[target_feature(enable = "avx2,fma")]
pub(super) fn fma_burst(rounds: u64) -> f32 {
    let (a, b) = (_mm256_set1_ps(0.999_999), _mm256_set1_ps(1e-7));
    let mut acc = [_mm256_set1_ps(1.0); 12];
    for _ in 0..rounds {
        for c in acc.iter_mut() {
            *c = _mm256_fmadd_ps(*c, a, b);
        }
    }
    let mut sum = _mm256_setzero_ps();
    for c in acc {
        sum = _mm256_add_ps(sum, c);
    }
    let mut out = [0.0f32; 8];
    // SAFETY: `out` holds 8 f32s (storeu has no alignment requirement).
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), sum) };
    out.iter().sum()
}

/// Lane masks for a vector holding the first `w` (0..=8) of 8 columns.
static MASKS: [[i32; 8]; 9] = {
    let mut t = [[0i32; 8]; 9];
    let mut w = 0;
    while w <= 8 {
        let mut l = 0;
        while l < w {
            t[w][l] = -1;
            l += 1;
        }
        w += 1;
    }
    t
};

#[inline(always)]
fn mask_for(w: usize) -> __m256i {
    let row = &MASKS[w.min(8)];
    // SAFETY: `row` is 8 aligned-enough i32s (loadu has no alignment requirement).
    unsafe { _mm256_loadu_si256(row.as_ptr().cast()) }
}

/// Loads 8 floats at `p`, or only the lanes of `mask` when `masked`.
#[inline(always)]
unsafe fn ld(p: *const f32, masked: bool, mask: __m256i) -> __m256 {
    // SAFETY: the caller guarantees the (masked) lanes at `p` are in bounds.
    unsafe {
        if masked {
            _mm256_maskload_ps(p, mask)
        } else {
            _mm256_loadu_ps(p)
        }
    }
}

/// Stores the 8 floats (or the lanes of `mask`) of `x` at `p`.
#[inline(always)]
unsafe fn st(p: *mut f32, x: __m256, masked: bool, mask: __m256i) {
    // SAFETY: as `ld`.
    unsafe {
        if masked {
            _mm256_maskstore_ps(p, mask, x)
        } else {
            _mm256_storeu_ps(p, x)
        }
    }
}

/// The k loop of a tile: acc\[r\]\[v\] += A(r, p)·B(p, 8v..8v+8) for p in 0..k.
///
/// With `PF`, each step also prefetches the same column of the next row block (`next`,
/// same strides): for a column stride of a cache line or more (the forward pass walking
/// Wᵀ) every step touches a new line at a stride the hardware prefetcher does not follow
/// well, so the next block's lines are requested a whole block ahead.
// Index loops over the const-sized arrays (rather than iterators) are what lets LLVM keep
// all accumulators in registers; with iterators it spilled them every step (half speed).
#[inline(always)]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
unsafe fn kloop<const MR: usize, const NV: usize, const MASKED: bool, const PF: bool>(
    acc: &mut [[__m256; NV]; MR],
    k: usize,
    a: *const f32,
    a_rs: usize,
    a_cs: usize,
    b: *const f32,
    ldb: usize,
    mask: __m256i,
    next: *const f32,
) {
    // SAFETY: the caller (`tile`) passes pointers whose k·stride ranges are in bounds; a
    // prefetch of any address is harmless (it never faults), and its address is formed
    // with wrapping arithmetic.
    unsafe {
        let mut c = *acc;
        let mut off = [0usize; MR];
        for (r, o) in off.iter_mut().enumerate() {
            *o = r * a_rs;
        }
        let (mut pa, mut pb, mut pn) = (a, b, next);
        for _ in 0..k {
            if PF {
                _mm_prefetch::<_MM_HINT_T0>(pn.cast());
                pn = pn.wrapping_add(a_cs);
            }
            let mut bv = [_mm256_setzero_ps(); NV];
            for v in 0..NV {
                bv[v] = ld(pb.add(8 * v), MASKED && v == NV - 1, mask);
            }
            for r in 0..MR {
                let av = _mm256_set1_ps(*pa.add(off[r]));
                for v in 0..NV {
                    c[r][v] = _mm256_fmadd_ps(av, bv[v], c[r][v]);
                }
            }
            pa = pa.add(a_cs);
            pb = pb.add(ldb);
        }
        *acc = c;
    }
}

/// One register tile: rows `r0..r0+MR`, columns `j0..j0+8·NV` of which the last vector holds
/// only the lanes of `mask` when `MASKED`.
#[inline(always)]
unsafe fn tile<const MR: usize, const NV: usize, const MASKED: bool>(
    g: &Gemm<'_>,
    out: &mut Out<'_>,
    r0: usize,
    j0: usize,
    mask: __m256i,
) {
    // SAFETY (whole body): `Gemm::check` proved that rows r0..r0+MR < m and columns
    // j0..j0+8·NV (masked lanes excluded) < n are inside every slice; pointer offsets below
    // are exactly those element indices.
    unsafe {
        let zero = _mm256_setzero_ps();
        let mut acc = [[zero; NV]; MR];
        if let Init::RowBias(b) = g.init {
            for (r, row) in acc.iter_mut().enumerate() {
                *row = [_mm256_set1_ps(*b.as_ptr().add(r0 + r)); NV];
            }
        }
        let a = g.a.as_ptr().add(r0 * g.a_rs);
        let b = g.b.as_ptr().add(j0);
        // Ask for the next tile's Adam state (same rows, next 8·NV columns, or the next
        // row block); it arrives while this tile's k loop runs.
        if let Out::Adam(o) = out {
            let (nr, nj) = if j0 + 8 * NV < g.n {
                (r0, j0 + 8 * NV)
            } else {
                (r0 + MR, 0)
            };
            for r in 0..MR {
                let e = (nr + r) * g.n + nj;
                for v in (0..NV).step_by(2) {
                    let e = e + 8 * v;
                    _mm_prefetch::<_MM_HINT_T0>(o.p.as_ptr().wrapping_add(e).cast());
                    _mm_prefetch::<_MM_HINT_T0>(o.m.as_ptr().wrapping_add(e).cast());
                    _mm_prefetch::<_MM_HINT_T0>(o.v.as_ptr().wrapping_add(e).cast());
                    if let Some((t, _)) = &o.target {
                        _mm_prefetch::<_MM_HINT_T0>(t.as_ptr().wrapping_add(e).cast());
                    }
                }
            }
        }
        // The next row block's first column needs a line this block did not touch only
        // when its last element starts a new cache line; prefetch only then.
        let next = a.wrapping_add(MR * g.a_rs);
        let last = |p: *const f32| (p.wrapping_add((MR - 1) * g.a_rs) as usize) / 64;
        let new_line = last(next) != last(a);
        if g.a_cs >= 16 && j0 == 0 && g.a_rs == 1 && new_line {
            kloop::<MR, NV, MASKED, true>(&mut acc, g.k, a, g.a_rs, g.a_cs, b, g.ldb, mask, next);
        } else {
            kloop::<MR, NV, MASKED, false>(&mut acc, g.k, a, g.a_rs, g.a_cs, b, g.ldb, mask, next);
        }
        for (r, row) in acc.iter_mut().enumerate() {
            for (v, x) in row.iter_mut().enumerate() {
                let masked = MASKED && v == NV - 1;
                let (i, j) = (r0 + r, j0 + 8 * v);
                *x = match g.post {
                    Post::None => *x,
                    Post::Relu => _mm256_max_ps(*x, zero),
                    Post::ReluMask { mask: h, ld: ldh } => {
                        let h = ld(h.as_ptr().add(i * ldh + j), masked, mask);
                        _mm256_and_ps(*x, _mm256_cmp_ps::<_CMP_GT_OQ>(h, zero))
                    }
                };
                match out {
                    Out::Store { c, ldc } => st(c.as_mut_ptr().add(i * *ldc + j), *x, masked, mask),
                    Out::Adam(o) => adam8(o, i * g.n + j, *x, masked, mask),
                }
            }
        }
    }
}

/// Adam (and the soft update) on 8 consecutive parameters at `at`, with the same IEEE
/// operations as `adam::update` and `adam::soft`, so bit-identical to them.
#[inline(always)]
unsafe fn adam8(o: &mut AdamOut<'_>, at: usize, g: __m256, masked: bool, mask: __m256i) {
    // SAFETY: `Gemm::check` bounded the block to m·n ≥ at + lanes.
    unsafe {
        let s = &o.step;
        let pp = o.p.as_mut_ptr().add(at);
        let mp = o.m.as_mut_ptr().add(at);
        let vp = o.v.as_mut_ptr().add(at);
        let (p, m, v) = (
            ld(pp, masked, mask),
            ld(mp, masked, mask),
            ld(vp, masked, mask),
        );
        // m ← m + (1−β₁)(g − m)   (torch lerp, weight < 0.5)
        let m = _mm256_add_ps(m, _mm256_mul_ps(_mm256_set1_ps(s.w1), _mm256_sub_ps(g, m)));
        // v ← v·β₂ + ((1−β₂)·g)·g   (torch addcmul)
        let v = _mm256_add_ps(
            _mm256_mul_ps(v, _mm256_set1_ps(s.beta2)),
            _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(s.w2), g), g),
        );
        // denom ← √v / √(1−β₂ᵗ) + ε;  p ← p + (−lr/(1−β₁ᵗ))·(m / denom). Once √(1−β₂ᵗ)
        // rounds to 1 (from t = 16 628 on for β₂ = 0.999) the division is the identity and skipped.
        let root = _mm256_sqrt_ps(v);
        let root = if s.bc2_sqrt == 1.0 {
            root
        } else {
            _mm256_div_ps(root, _mm256_set1_ps(s.bc2_sqrt))
        };
        let denom = _mm256_add_ps(root, _mm256_set1_ps(s.eps));
        let p = _mm256_add_ps(
            p,
            _mm256_mul_ps(_mm256_set1_ps(s.neg_step), _mm256_div_ps(m, denom)),
        );
        st(pp, p, masked, mask);
        st(mp, m, masked, mask);
        st(vp, v, masked, mask);
        if let Some((t, soft)) = &mut o.target {
            let tp = t.as_mut_ptr().add(at);
            let tv = ld(tp, masked, mask);
            // t ← τ·p + (1−τ)·t
            let tv = _mm256_add_ps(
                _mm256_mul_ps(_mm256_set1_ps(soft.tau), p),
                _mm256_mul_ps(_mm256_set1_ps(soft.keep), tv),
            );
            st(tp, tv, masked, mask);
        }
    }
}

/// Row block `r0..r0+MR`, columns `j..n`: 16-column tiles, the ragged rest masked.
#[inline(always)]
unsafe fn cols_from<const MR: usize>(g: &Gemm<'_>, out: &mut Out<'_>, r0: usize, mut j: usize) {
    let full = _mm256_set1_epi32(-1);
    // SAFETY: every tile covers columns < n (the last one masked), rows r0..r0+MR < m.
    unsafe {
        while j + 16 <= g.n {
            tile::<MR, 2, false>(g, out, r0, j, full);
            j += 16;
        }
        let rest = g.n - j;
        if rest > 8 {
            tile::<MR, 2, true>(g, out, r0, j, mask_for(rest - 8));
        } else if rest == 8 {
            tile::<MR, 1, false>(g, out, r0, j, full);
        } else if rest > 0 {
            tile::<MR, 1, true>(g, out, r0, j, mask_for(rest));
        }
    }
}

/// Like `cols_from(.., 0)`, for 1 or 2 rows: 32-column tiles first (4 or 8 accumulators
/// instead of 2 or 4, to cover the FMA latency), then the ordinary tiles for the rest.
#[inline(always)]
unsafe fn short_rows<const MR: usize>(g: &Gemm<'_>, out: &mut Out<'_>, r0: usize) {
    let full = _mm256_set1_epi32(-1);
    let mut j = 0;
    // SAFETY: as `cols_from`.
    unsafe {
        while j + 32 <= g.n {
            tile::<MR, 4, false>(g, out, r0, j, full);
            j += 32;
        }
        cols_from::<MR>(g, out, r0, j);
    }
}

/// The whole product, row blocks of 6 then the remainder.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn gemm(g: &Gemm<'_>, out: &mut Out<'_>) {
    let mut r = 0;
    // SAFETY: row blocks stay below m; see `tile`.
    unsafe {
        while r + 6 <= g.m {
            cols_from::<6>(g, out, r, 0);
            r += 6;
        }
        match g.m - r {
            5 => cols_from::<5>(g, out, r, 0),
            4 => cols_from::<4>(g, out, r, 0),
            3 => cols_from::<3>(g, out, r, 0),
            2 => short_rows::<2>(g, out, r),
            1 => short_rows::<1>(g, out, r),
            _ => {}
        }
    }
}

/// 8×8 block transpose, scalar edges.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn transpose(src: &[f32], rows: usize, cols: usize, dst: &mut [f32]) {
    // SAFETY: as `transpose_impl` (no sums written).
    unsafe { transpose_impl::<false>(src, rows, cols, dst, &mut []) }
}

/// [`super::transpose_row_sums`]: the transpose, and the row sums accumulated from the
/// transposed blocks (lane l of block row i holds row i + l; the column blocks go in
/// increasing order, the 8 columns of a block one add each in increasing order, then the
/// ragged columns: every row's sum runs over j = 0, 1, 2, … from 0.0, as the scalar loop).
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn transpose_row_sums(
    src: &[f32],
    rows: usize,
    cols: usize,
    dst: &mut [f32],
    sums: &mut [f32],
) {
    // SAFETY: the caller checked `sums.len() >= rows` and the matrix bounds.
    unsafe { transpose_impl::<true>(src, rows, cols, dst, sums) }
}

#[inline(always)]
unsafe fn transpose_impl<const SUMS: bool>(
    src: &[f32],
    rows: usize,
    cols: usize,
    dst: &mut [f32],
    sums: &mut [f32],
) {
    let (r8, c8) = (rows / 8 * 8, cols / 8 * 8);
    // SAFETY: the caller asserted both slices hold rows·cols elements; every block index
    // below is i < r8 ≤ rows, j < c8 ≤ cols.
    unsafe {
        let s = src.as_ptr();
        let d = dst.as_mut_ptr();
        for i in (0..r8).step_by(8) {
            let mut sum = _mm256_setzero_ps();
            for j in (0..c8).step_by(8) {
                let mut x = [_mm256_setzero_ps(); 8];
                for (q, xq) in x.iter_mut().enumerate() {
                    *xq = _mm256_loadu_ps(s.add((i + q) * cols + j));
                }
                let t0 = _mm256_unpacklo_ps(x[0], x[1]);
                let t1 = _mm256_unpackhi_ps(x[0], x[1]);
                let t2 = _mm256_unpacklo_ps(x[2], x[3]);
                let t3 = _mm256_unpackhi_ps(x[2], x[3]);
                let t4 = _mm256_unpacklo_ps(x[4], x[5]);
                let t5 = _mm256_unpackhi_ps(x[4], x[5]);
                let t6 = _mm256_unpacklo_ps(x[6], x[7]);
                let t7 = _mm256_unpackhi_ps(x[6], x[7]);
                let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
                let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
                let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
                let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
                let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
                let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
                let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
                let u7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
                let y = [
                    _mm256_permute2f128_ps::<0x20>(u0, u4),
                    _mm256_permute2f128_ps::<0x20>(u1, u5),
                    _mm256_permute2f128_ps::<0x20>(u2, u6),
                    _mm256_permute2f128_ps::<0x20>(u3, u7),
                    _mm256_permute2f128_ps::<0x31>(u0, u4),
                    _mm256_permute2f128_ps::<0x31>(u1, u5),
                    _mm256_permute2f128_ps::<0x31>(u2, u6),
                    _mm256_permute2f128_ps::<0x31>(u3, u7),
                ];
                for (q, yq) in y.iter().enumerate() {
                    _mm256_storeu_ps(d.add((j + q) * rows + i), *yq);
                    if SUMS {
                        sum = _mm256_add_ps(sum, *yq);
                    }
                }
            }
            if SUMS {
                _mm256_storeu_ps(sums.as_mut_ptr().add(i), sum);
            }
        }
    }
    // The ragged right columns of the blocked rows, then the ragged bottom rows.
    for i in 0..r8 {
        for j in c8..cols {
            let x = src[i * cols + j];
            dst[j * rows + i] = x;
            if SUMS {
                sums[i] += x;
            }
        }
    }
    for i in r8..rows {
        let mut s = 0.0f32;
        for j in 0..cols {
            let x = src[i * cols + j];
            dst[j * rows + i] = x;
            s += x;
        }
        if SUMS {
            sums[i] = s;
        }
    }
}
