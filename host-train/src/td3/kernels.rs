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
//! - [`Isa::Avx2Fma`] (in `kernels/avx2.rs`): register tiles of 6 rows × 16 columns (12 ymm accumulators, 2 B vectors,
//!   1 broadcast; the 6×16 shape of BLIS's Haswell sgemm), 2 rows × 32 columns for short row
//!   remainders, masked loads and stores for ragged column edges. Each accumulator sums
//!   init + Σ_p a·b in increasing p with fused multiply-adds.
//! - [`Isa::Portable`] (here): plain loops in the same order with separate multiply and add.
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
mod mxcsr;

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
mod avx2;
