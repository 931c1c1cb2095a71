//! The Cortex-M4 (Armv7E-M DSP) kernel of [`kernel::dot_rows`](super::kernel::dot_rows).
//!
//! Compiled only with `cfg(veer_dsp)` (set by `core/build.rs` for `thumbv7em-*`). The scheme is
//! the one in [`kernel`](super::kernel)'s module docs:
//!
//! - [`Prepared::new`], once per input vector: for every 4-column chunk (x₀, x₁, x₂, x₃) the
//!   packed i16 pairs P = (x₁, x₃) and Q = (256x₀ − x₁, 256x₂ − x₃) (`SXTB16 ror #8`, an `AND`
//!   with a shifted operand and `SSUB16`), and E = Σ x_even (two halfword sums by `SXTAB16`,
//!   folded into −32768·E by one `SMUAD` with (−32768, −32768)).
//! - [`Prepared::dot_rows`]: one hand-written loop over the tile pairs (two rows share every
//!   input word). Per two chunks of a row pair: one `LDM` of the four weight words, one `LDM` of
//!   (P, Q, P′, Q′), eight `SMLAD` and four `UXTB16`: 14 instructions for 16 multiply-adds. The
//!   column loop is unrolled in full (Duff's device: the code jumps into a chain of 32 two-chunk
//!   groups, so a row pair runs no loop counter); an odd chunk count runs one one-chunk block
//!   first. Each accumulator starts at −32768·E, so it ends at exactly 256·Σ wᵢxᵢ (wrapping
//!   arithmetic, exact because the true value fits), and `ASR #8` gives the dot product.
//!
//! Alignment: `LDM` faults on an unaligned address even on the M4, so the weights must be
//! 4-byte aligned (true for a `Vec<u8>` and for the firmware's aligned `include_bytes!` wrapper;
//! plain `include_bytes!` data has alignment 1). [`Prepared::dot_rows`] checks it and returns
//! `false` (the caller then runs the portable kernel) when the weights are not aligned, when
//! the shapes are not the clean ones of the contract or when the input was not usable.
#![allow(unsafe_code)]

use super::weights::MAX_WIDTH;
use core::arch::asm;

/// One two-chunk group: weights (W₀, W₁, W₀′, W₁′) → r4, r5, r8, r9; (P, Q, P′, Q′) →
/// r10, r11, r12, lr; accumulators r2 (row 2p) and r3 (row 2p + 1).
macro_rules! group {
    () => {
        concat!(
            "ldm.w r0!, {{r4, r5, r8, r9}}\n",
            "ldm.w r1!, {{r10, r11, r12, lr}}\n",
            "smlad r2, r4, r10, r2\n",
            "smlad r3, r5, r10, r3\n",
            "uxtb16 r4, r4\n",
            "uxtb16 r5, r5\n",
            "smlad r2, r4, r11, r2\n",
            "smlad r3, r5, r11, r3\n",
            "smlad r2, r8, r12, r2\n",
            "smlad r3, r9, r12, r3\n",
            "uxtb16 r8, r8\n",
            "uxtb16 r9, r9\n",
            "smlad r2, r8, lr, r2\n",
            "smlad r3, r9, lr, r3\n",
        )
    };
}

/// [`GROUPS`] = 32 copies of [`group`].
macro_rules! concat_groups {
    () => {
        concat!(
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
            group!(),
        )
    };
}
/// Two-chunk groups in the unrolled chain: covers [`MAX_WIDTH`] columns.
const GROUPS: usize = MAX_WIDTH / 8;
/// Bytes of machine code per group: 14 instructions, all forced to 32-bit encodings.
const GROUP_BYTES: usize = 56;

/// `SXTB16 r, x, ROR #8`: (sign-extended x₁, sign-extended x₃) as two i16.
#[inline(always)]
fn sxtb16_ror8(x: u32) -> u32 {
    let r: u32;
    // SAFETY: register-only instruction, no memory, no stack, no flags.
    unsafe {
        asm!("sxtb16 {r}, {x}, ror #8", r = lateout(reg) r, x = in(reg) x,
             options(pure, nomem, nostack, preserves_flags));
    }
    r
}

/// `SSUB16`: halfword-wise a − b (wrapping; sets only the GE flags).
#[inline(always)]
fn ssub16(a: u32, b: u32) -> u32 {
    let r: u32;
    // SAFETY: register-only instruction, no memory, no stack.
    unsafe {
        asm!("ssub16 {r}, {a}, {b}", r = lateout(reg) r, a = in(reg) a, b = in(reg) b,
             options(pure, nomem, nostack));
    }
    r
}

/// `SXTAB16`: acc + (sign-extended x₀, sign-extended x₂), halfword-wise.
#[inline(always)]
fn sxtab16(acc: u32, x: u32) -> u32 {
    let r: u32;
    // SAFETY: register-only instruction, no memory, no stack, no flags.
    unsafe {
        asm!("sxtab16 {r}, {acc}, {x}", r = lateout(reg) r, acc = in(reg) acc, x = in(reg) x,
             options(pure, nomem, nostack, preserves_flags));
    }
    r
}

/// `SMUAD`: lo(a)·lo(b) + hi(a)·hi(b) (wrapping; may set Q).
#[inline(always)]
fn smuad(a: u32, b: u32) -> i32 {
    let r: i32;
    // SAFETY: register-only instruction, no memory, no stack.
    unsafe {
        asm!("smuad {r}, {a}, {b}", r = lateout(reg) r, a = in(reg) a, b = in(reg) b,
             options(pure, nomem, nostack));
    }
    r
}

/// `SMMULR`: ⌊(a·b + 2³¹)/2³²⌋, the rounded high word of the signed product.
#[inline(always)]
pub fn smmulr(a: i32, b: i32) -> i32 {
    let r: i32;
    // SAFETY: register-only instruction, no memory, no stack, no flags.
    unsafe {
        asm!("smmulr {r}, {a}, {b}", r = lateout(reg) r, a = in(reg) a, b = in(reg) b,
             options(pure, nomem, nostack, preserves_flags));
    }
    r
}

/// An input vector prepared for the SMLAD kernel: (P, Q) per chunk and −32768·E.
pub struct Prepared {
    /// P₀, Q₀, P₁, Q₁, … (one pair of words per 4-column chunk).
    pq: [u32; MAX_WIDTH / 2],
    /// −32768·Σ x_even: the accumulators' start value.
    init: i32,
    /// 4-column chunks of the input (0: the input is not usable here).
    chunks: usize,
}

impl Default for Prepared {
    fn default() -> Self {
        Self::new()
    }
}

impl Prepared {
    /// Nothing prepared yet.
    pub const fn new() -> Self {
        Prepared {
            pq: [0; MAX_WIDTH / 2],
            init: 0,
            chunks: 0,
        }
    }

    /// Prepares `x` in place (length a multiple of 4, at most [`MAX_WIDTH`], codes in
    /// [−127, 127]); another length leaves it unusable, and [`dot_rows`](Self::dot_rows)
    /// declines.
    pub fn set(&mut self, x: &[i8]) {
        self.chunks = 0;
        if x.is_empty() || x.len() % 4 != 0 || x.len() > MAX_WIDTH {
            return;
        }
        let mut even = 0u32;
        for (pq, xs) in self.pq.chunks_exact_mut(2).zip(x.chunks_exact(4)) {
            if let ([pw, qw], &[x0, x1, x2, x3]) = (pq, xs) {
                let w = u32::from_le_bytes([x0 as u8, x1 as u8, x2 as u8, x3 as u8]);
                let pv = sxtb16_ror8(w);
                // (256·x₀, 256·x₂) as halfwords: the low byte of each halfword moved up.
                let hi = (w << 8) & 0xff00_ff00;
                *pw = pv;
                *qw = ssub16(hi, pv);
                even = sxtab16(even, w);
            }
        }
        // Each halfword sum is at most 64·127 in magnitude: no i16 overflow.
        self.init = smuad(even, 0x8000_8000);
        self.chunks = x.len() / 4;
    }

    /// The prepared input decoded back into `x` (x₁ = P.lo, x₀ = (Q.lo + x₁)/256, …): for the
    /// portable fallback. Returns its length (0 if nothing usable is prepared).
    pub fn input(&self, x: &mut [i8]) -> usize {
        let n = 4 * self.chunks;
        for (pq, xs) in self
            .pq
            .chunks_exact(2)
            .zip(x.chunks_exact_mut(4))
            .take(self.chunks)
        {
            if let ([p, q], [x0, x1, x2, x3]) = (pq, xs) {
                let (p1, p3) = (*p as i16, (*p >> 16) as i16);
                let (q0, q2) = (*q as i16, (*q >> 16) as i16);
                *x1 = p1 as i8;
                *x3 = p3 as i8;
                *x0 = ((i32::from(q0) + i32::from(p1)) >> 8) as i8;
                *x2 = ((i32::from(q2) + i32::from(p3)) >> 8) as i8;
            }
        }
        n.min(x.len())
    }

    /// out_j = Σᵢ w_jiᵢ·xᵢ for the row pairs of `packed` (the kernel layout with 4·chunks
    /// columns), as many pairs as both `packed` and `out` hold. Returns `false` without
    /// touching `out` if this kernel does not apply (see the module docs): unusable input,
    /// `packed` not 4-byte aligned or not whole row pairs, or an odd `out.len()`.
    pub fn dot_rows(&self, packed: &[u8], out: &mut [i32]) -> bool {
        let chunks = self.chunks;
        let pair_bytes = 8 * chunks;
        if chunks == 0
            || chunks > 2 * GROUPS
            || packed.as_ptr() as usize % 4 != 0
            || packed.len() % pair_bytes != 0
            || out.len() % 2 != 0
        {
            return false;
        }
        let pairs = (packed.len() / pair_bytes).min(out.len() / 2);
        if pairs == 0 {
            return true;
        }
        let odd = chunks % 2;
        let gbytes = GROUP_BYTES * (chunks / 2);
        let w = packed.as_ptr();
        // In bounds: pairs · pair_bytes ≤ packed.len().
        let w_end = w.wrapping_add(pairs * pair_bytes);
        // [pq, init, init, first target, group target, out, w_end]; the asm fills 3 and 4.
        let mut params: [u32; 8] = [
            self.pq.as_ptr() as u32,
            self.init as u32,
            self.init as u32,
            0,
            0,
            out.as_mut_ptr() as u32,
            w_end as u32,
            0,
        ];
        // SAFETY: memory reads: the weights from `w` up to `w_end` (pairs·8·chunks bytes,
        // checked ≤ packed.len() above, 4-byte aligned as LDM needs: checked above), for every
        // pair the 2·chunks words of `self.pq` (chunks ≤ 2·GROUPS = MAX_WIDTH/4, so within its
        // MAX_WIDTH/2 words; u32-aligned) and `params` (aligned u32 array). Memory writes: 2·pairs
        // i32 of `out` (pairs ≤ out.len()/2; i32-aligned) and words 3..=5 of `params`. The jump
        // targets are labels of this block: the chain entry lies `gbytes` = 56·⌊chunks/2⌋ ≤
        // 56·GROUPS bytes before label 3, i.e. on a group boundary inside the chain of GROUPS
        // groups of exactly 56 bytes (every instruction forced to a 32-bit encoding). r6 and r7
        // are saved and restored around the block; the stack is used only for that push/pop.
        unsafe {
            asm!(
                "push {{r6, r7}}",
                "mov r6, r1",
                // Targets, Thumb bit set: label 3 − gbytes (chain entry), label 4 (one-chunk block).
                // Label addresses from the exact PC (`mov rX, pc` reads its own address + 4) and
                // label differences fixed by the assembler. Not ADR: its offset is relative to
                // Align(PC, 4), which moves by 2 when the linker places this function at 2 mod 4.
                "mov r4, pc",
                "b.w 9f",
                "6:",
                ".hword 3f - 6b",
                ".hword 4f - 6b",
                "9:",
                "ldrh r8, [r4, #2]",
                "ldrh r9, [r4, #4]",
                "add r4, r4, #3",
                "add r8, r8, r4",
                "sub r8, r8, r5",
                "add r5, r9, r4",
                "str r8, [r6, #16]",
                "mov r4, r8",
                "cmp r2, #0",
                "it ne",
                "movne r4, r5",
                "str r4, [r6, #12]",
                // Per row pair: pq, acc₀, acc₁, first target, group target.
                "2:",
                "ldm.w r6, {{r1, r2, r3, r4, r5}}",
                "bx r4",
                concat_groups!(),
                "3:",
                "asr r2, r2, #8",
                "asr r3, r3, #8",
                "ldrd r4, r5, [r6, #20]",
                "stm r4!, {{r2, r3}}",
                "str r4, [r6, #20]",
                "cmp r0, r5",
                "bne 2b",
                "b 5f",
                // One chunk (odd chunk counts), then into the chain.
                "4:",
                "ldm.w r0!, {{r8, r9}}",
                "ldm.w r1!, {{r10, r11}}",
                "smlad r2, r8, r10, r2",
                "smlad r3, r9, r10, r3",
                "uxtb16 r8, r8",
                "uxtb16 r9, r9",
                "smlad r2, r8, r11, r2",
                "smlad r3, r9, r11, r3",
                "bx r5",
                "5:",
                "pop {{r6, r7}}",
                inout("r0") w => _,
                inout("r1") params.as_mut_ptr() => _,
                inout("r2") odd => _,
                out("r3") _,
                out("r4") _,
                inout("r5") gbytes => _,
                out("r8") _,
                out("r9") _,
                out("r10") _,
                out("r11") _,
                out("r12") _,
                out("lr") _,
            );
        }
        true
    }
}

const _: () = assert!(GROUPS == 32, "concat_groups! writes 32 groups");
