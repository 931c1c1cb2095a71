//! The dense kernels behind the MLP: a small-matrix GEMM with fused epilogues, and a transpose.
//!
//! Every matrix product of TD3 at the paper's sizes has one side of 20 to 128 and a batch of 32,
//! too small for a BLAS's packing to pay off, so this module multiplies in place:
//!
//! C = post(init + A·B), with A addressed by arbitrary row and column strides (its elements are
//! only ever broadcast, so any layout works) and B, C row-major with unit column stride (their
//! rows are loaded as vectors). `init` is zero or a per-row bias, `post` is nothing, ReLU, or
//! "zero where a mask matrix is ≤ 0" (the ReLU derivative), and the result is either stored or,
//! for weight gradients, handed straight to Adam (and, on policy-delay steps, to the soft target
//! update) without ever being written to memory.
//!
//! Two implementations with the same semantics:
//! - [`Isa::Avx2Fma`]: register tiles of 6 rows × 16 columns (12 ymm accumulators, 2 B vectors,
//!   1 broadcast; the 6×16 shape of BLIS's Haswell sgemm), 2 rows × 32 columns for short row
//!   remainders, masked loads and stores for ragged column edges. Each accumulator sums
//!   init + Σ_p a·b in increasing p with fused multiply-adds.
//! - [`Isa::Portable`]: plain loops in the same order with separate multiply and add.
//!
//! The two differ only in rounding (fused vs unfused multiply-add); the epilogues (ReLU, mask,
//! Adam, soft update) use the same IEEE operations in both, so they are bit-identical given the
//! same accumulator. [`Isa::detect`] picks AVX2+FMA when the CPU has both.

use super::adam::{self, AdamStep, Soft};

/// Which instruction set the kernels use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// Plain Rust, any CPU.
    Portable,
    /// x86-64 AVX2 and FMA (checked at run time by [`Isa::detect`]).
    Avx2Fma,
}

impl Isa {
    /// The fastest instruction set this CPU supports.
    pub fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Isa::Avx2Fma;
            }
        }
        Isa::Portable
    }

    /// `self` if this CPU supports it, else [`Isa::Portable`].
    pub fn supported(self) -> Isa {
        match self {
            Isa::Portable => Isa::Portable,
            Isa::Avx2Fma => Isa::detect(),
        }
    }
}

/// Flush-to-zero and denormals-are-zero on the current thread while alive: on x86-64 the MXCSR
/// bits FTZ (15) and DAZ (6) are set, and the previous MXCSR comes back on drop; elsewhere
/// nothing changes.
///
/// Why: the update's moments and gradients drift into the subnormal range, and Intel cores take a
/// microcode assist for each subnormal operand or result (docs/td3.md: 927 → 1,296 env steps/s on
/// a Xeon). Deterministic: a subnormal always becomes the same zero, so a build gives the same bits
/// on every run, with one thread or two ([`super::Td3::update`] sets it around every update, its
/// worker threads for their lifetime); the bits differ from an IEEE-subnormal run only where a
/// subnormal occurred.
#[derive(Debug)]
pub struct FlushSubnormals {
    #[cfg(target_arch = "x86_64")]
    saved: u32,
}

impl FlushSubnormals {
    /// The MXCSR bits FTZ | DAZ.
    #[cfg(target_arch = "x86_64")]
    const BITS: u32 = (1 << 15) | (1 << 6);

    /// Sets FTZ and DAZ until the guard drops.
    #[allow(clippy::new_without_default)]
    pub fn new() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            let saved = mxcsr::get();
            mxcsr::set(saved | Self::BITS);
            FlushSubnormals { saved }
        }
        #[cfg(not(target_arch = "x86_64"))]
        FlushSubnormals {}
    }

    /// Sets FTZ and DAZ on this thread for good (the trainer's worker threads).
    pub fn forever() {
        #[cfg(target_arch = "x86_64")]
        mxcsr::set(mxcsr::get() | Self::BITS);
    }

    /// Whether FTZ and DAZ are both set on this thread.
    pub fn active() -> bool {
        #[cfg(target_arch = "x86_64")]
        return mxcsr::get() & Self::BITS == Self::BITS;
        #[cfg(not(target_arch = "x86_64"))]
        false
    }
}

impl Drop for FlushSubnormals {
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        mxcsr::set(self.saved);
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod mxcsr {
    /// The MXCSR register.
    pub(super) fn get() -> u32 {
        let mut x = 0u32;
        // SAFETY: stmxcsr stores the 4-byte register into `x`, a valid, aligned local; SSE is
        // part of the x86-64 baseline.
        unsafe {
            core::arch::asm!("stmxcsr [{}]", in(reg) &mut x, options(nostack, preserves_flags));
        }
        x
    }

    /// Sets MXCSR (callers only ever change FTZ and DAZ, which no Rust code relies on).
    pub(super) fn set(x: u32) {
        // SAFETY: ldmxcsr loads 4 bytes from `x`, a valid, aligned local; the value is the
        // current register with FTZ/DAZ changed, so no reserved bit is set (which would fault).
        unsafe {
            core::arch::asm!("ldmxcsr [{}]", in(reg) &x, options(nostack, preserves_flags, readonly));
        }
    }
}

/// How the accumulators start.
#[derive(Debug, Clone, Copy)]
pub enum Init<'a> {
    /// At zero.
    Zero,
    /// Row r at `bias[r]`.
    RowBias(&'a [f32]),
}

/// What is applied to the sum before it leaves the registers.
#[derive(Debug, Clone, Copy)]
pub enum Post<'a> {
    /// Nothing.
    None,
    /// max(x, 0) (0 for NaN).
    Relu,
    /// x where `mask[r·ld + j] > 0`, else 0: the ReLU derivative of the layer below.
    ReluMask {
        /// The post-ReLU activations of that layer, same shape as C.
        mask: &'a [f32],
        /// Its row stride.
        ld: usize,
    },
}

/// The operands of C = post(init + A·B), C being `m × n` and the inner dimension `k`.
#[derive(Debug, Clone, Copy)]
pub struct Gemm<'a> {
    /// Rows of C and A.
    pub m: usize,
    /// Columns of C and B.
    pub n: usize,
    /// Columns of A, rows of B.
    pub k: usize,
    /// A(r, p) = `a[r·a_rs + p·a_cs]`.
    pub a: &'a [f32],
    /// A's row stride.
    pub a_rs: usize,
    /// A's column stride.
    pub a_cs: usize,
    /// B(p, j) = `b[p·ldb + j]`.
    pub b: &'a [f32],
    /// B's row stride.
    pub ldb: usize,
    /// Start of the sums.
    pub init: Init<'a>,
    /// Applied to each sum.
    pub post: Post<'a>,
}

/// Where the result goes.
pub enum Out<'a> {
    /// C(r, j) = `c[r·ldc + j]`.
    Store {
        /// The output.
        c: &'a mut [f32],
        /// Its row stride.
        ldc: usize,
    },
    /// C is the gradient of a dense `m × n` parameter block: one Adam step on it, then
    /// optionally the soft target update, element by element ([`adam::update`], [`adam::soft`]).
    Adam(AdamOut<'a>),
}

/// A parameter block (row-major, `m × n`, dense), its Adam moments and optionally its target.
pub struct AdamOut<'a> {
    /// Parameters.
    pub p: &'a mut [f32],
    /// First moments.
    pub m: &'a mut [f32],
    /// Second moments.
    pub v: &'a mut [f32],
    /// This step's Adam coefficients.
    pub step: AdamStep,
    /// Target parameters and the soft-update rate, on steps that update targets.
    pub target: Option<(&'a mut [f32], Soft)>,
}

/// `true` when an m × n block with row stride `ld` fits in `len` elements.
fn fits(len: usize, m: usize, n: usize, ld: usize) -> bool {
    m == 0 || n == 0 || (m - 1) * ld + n <= len
}

impl Gemm<'_> {
    /// Panics unless every access of this product stays inside its slices (an internal
    /// invariant of the MLP's shapes; the SIMD path relies on it).
    fn check(&self, out: &Out<'_>) {
        let (m, n, k) = (self.m, self.n, self.k);
        if m == 0 || n == 0 {
            return;
        }
        if k > 0 {
            assert!(
                (m - 1) * self.a_rs + (k - 1) * self.a_cs < self.a.len(),
                "gemm: A too short"
            );
            assert!(fits(self.b.len(), k, n, self.ldb), "gemm: B too short");
        }
        if let Init::RowBias(b) = self.init {
            assert!(b.len() >= m, "gemm: bias too short");
        }
        if let Post::ReluMask { mask, ld } = self.post {
            assert!(fits(mask.len(), m, n, ld), "gemm: mask too short");
        }
        match out {
            Out::Store { c, ldc } => assert!(fits(c.len(), m, n, *ldc), "gemm: C too short"),
            Out::Adam(o) => {
                let len = m * n;
                assert!(
                    o.p.len() >= len && o.m.len() >= len && o.v.len() >= len,
                    "gemm: Adam block too short"
                );
                if let Some((t, _)) = &o.target {
                    assert!(t.len() >= len, "gemm: target block too short");
                }
            }
        }
    }
}

/// C = post(init + A·B) into `out`, on `isa` (falls back to portable if unsupported).
pub fn gemm(isa: Isa, g: &Gemm<'_>, mut out: Out<'_>) {
    g.check(&out);
    if g.m == 0 || g.n == 0 {
        return;
    }
    match isa.supported() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `supported` returned Avx2Fma only after run-time detection of AVX2 and FMA, and
        // `check` proved every index the kernel touches is inside its slice.
        Isa::Avx2Fma => unsafe { avx2::gemm(g, &mut out) },
        _ => portable_gemm(g, &mut out),
    }
}

/// The epilogue of one output element, shared by the portable path (and mirrored by the SIMD
/// path with the same IEEE operations).
#[inline]
fn finish(g: &Gemm<'_>, out: &mut Out<'_>, r: usize, j: usize, sum: f32) {
    let x = match g.post {
        Post::None => sum,
        Post::Relu => {
            if sum > 0.0 {
                sum
            } else {
                0.0
            }
        }
        Post::ReluMask { mask, ld } => {
            if mask[r * ld + j] > 0.0 {
                sum
            } else {
                0.0
            }
        }
    };
    match out {
        Out::Store { c, ldc } => c[r * *ldc + j] = x,
        Out::Adam(o) => {
            let i = r * g.n + j;
            adam::update(&mut o.p[i], &mut o.m[i], &mut o.v[i], x, &o.step);
            if let Some((t, s)) = &mut o.target {
                t[i] = adam::soft(o.p[i], t[i], s);
            }
        }
    }
}

fn portable_gemm(g: &Gemm<'_>, out: &mut Out<'_>) {
    for r in 0..g.m {
        for j in 0..g.n {
            let mut acc = match g.init {
                Init::Zero => 0.0,
                Init::RowBias(b) => b[r],
            };
            for p in 0..g.k {
                acc += g.a[r * g.a_rs + p * g.a_cs] * g.b[p * g.ldb + j];
            }
            finish(g, out, r, j, acc);
        }
    }
}

/// `dst[j·rows + i] = src[i·cols + j]`: a `rows × cols` row-major matrix into its transpose.
pub fn transpose(isa: Isa, src: &[f32], rows: usize, cols: usize, dst: &mut [f32]) {
    assert!(src.len() >= rows * cols && dst.len() >= rows * cols);
    match isa.supported() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX2 was detected at run time; the assert above bounds every access.
        Isa::Avx2Fma => unsafe { avx2::transpose(src, rows, cols, dst) },
        _ => {
            for i in 0..rows {
                for j in 0..cols {
                    dst[j * rows + i] = src[i * cols + j];
                }
            }
        }
    }
}

/// [`transpose`], and `sums[i] = Σⱼ src[i·cols + j]` for i < `rows`, summed from 0.0 in
/// increasing j with one rounding per add (the bias gradient Σ_batch δ of a layer, in the same
/// order as the plain loop `s = 0.0; for j { s += src[i·cols + j] }`, so the same bits on both
/// instruction sets). The AVX2 path adds the transposed 8 × 8 blocks as they leave the
/// registers, saving a second pass over the matrix.
pub fn transpose_row_sums(
    isa: Isa,
    src: &[f32],
    rows: usize,
    cols: usize,
    dst: &mut [f32],
    sums: &mut [f32],
) {
    assert!(src.len() >= rows * cols && dst.len() >= rows * cols && sums.len() >= rows);
    match isa.supported() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX2 was detected at run time; the assert above bounds every access.
        Isa::Avx2Fma => unsafe { avx2::transpose_row_sums(src, rows, cols, dst, sums) },
        _ => {
            for i in 0..rows {
                let mut s = 0.0f32;
                for j in 0..cols {
                    let x = src[i * cols + j];
                    dst[j * rows + i] = x;
                    s += x;
                }
                sums[i] = s;
            }
        }
    }
}

/// y\[j\] += Σₖ x\[k\]·w\[k·n + j\] over k in increasing order, for j < n = `y.len()`, with a
/// separate multiply and add (no FMA), so both instruction sets give the same bits and the sum
/// order matches veer-core's `Actor::forward`. `w` is `x.len() × n` row-major.
pub fn axpy_rows(isa: Isa, x: &[f32], w: &[f32], y: &mut [f32]) {
    assert!(w.len() >= x.len() * y.len());
    match isa.supported() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX2 was detected at run time; the function indexes safely.
        Isa::Avx2Fma => unsafe { avx2::axpy_rows(x, w, y) },
        _ => axpy_rows_portable(x, w, y),
    }
}

/// Multiply-adds of one round of [`fma_burst`]: 12 accumulators × 8 lanes.
pub const FMA_BURST_MACS: u64 = 96;

/// `rounds` rounds of 12 independent 8-lane fused multiply-adds, the register shape of the 6×16
/// GEMM tile with no loads: enough independent chains to keep both FMA pipes busy through their
/// latency, so timing it measures this core's FMA peak (the bench divides the GEMMs' rates by
/// it). Returns a sum of the accumulators (so the work is not optimised away), or `None` without
/// AVX2+FMA.
pub fn fma_burst(rounds: u64) -> Option<f32> {
    match Isa::Avx2Fma.supported() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX2 and FMA were detected at run time; the function touches no memory.
        Isa::Avx2Fma => Some(unsafe { avx2::fma_burst(rounds) }),
        _ => None,
    }
}

#[inline(always)]
fn axpy_rows_portable(x: &[f32], w: &[f32], y: &mut [f32]) {
    let n = y.len();
    if n == 0 {
        return;
    }
    for (xk, row) in x.iter().zip(w.chunks_exact(n)) {
        for (yj, wj) in y.iter_mut().zip(row) {
            *yj += *xk * *wj;
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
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
                kloop::<MR, NV, MASKED, true>(
                    &mut acc, g.k, a, g.a_rs, g.a_cs, b, g.ldb, mask, next,
                );
            } else {
                kloop::<MR, NV, MASKED, false>(
                    &mut acc, g.k, a, g.a_rs, g.a_cs, b, g.ldb, mask, next,
                );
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
                        Out::Store { c, ldc } => {
                            st(c.as_mut_ptr().add(i * *ldc + j), *x, masked, mask)
                        }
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
}
