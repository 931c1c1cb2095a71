//! The Cortex-M4 (Armv7E-M DSP) kernel of [`kernel::dot_rows`](super::kernel::dot_rows) and a
//! one-instruction rounding high multiply for the requantization.
//!
//! Compiled only with `cfg(veer_dsp)` (set by `core/build.rs` for `thumbv7em-*`, unless
//! `VEER_NO_DSP` is set). The scheme is the one in [`kernel`](super::kernel)'s module docs:
//!
//! - The input is read as it is: the i16 codes' word k is (x₂ₖ, x₂ₖ₊₁), the two columns of
//!   the weight word k of a row pair (the pairs h₂ₖ, h₂ₖ₊₁). Once per call, `sum_codes` adds
//!   Σᵢxᵢ (one `SMLAD` with (1, 1) per word).
//! - One hand-written loop over the row pairs. Per 8 columns: one `LDM` of the four weight words
//!   W₀ … W₃, one `LDM` of the four input words X₀ … X₃, and per word `SMLALD(W, X)` (into the
//!   64-bit sum S = Σ(256·B + A′)) then `SMLAD(UXTB16(W), X)` (into the 32-bit sum A′ of row 2p's
//!   offset bytes alone): 14 instructions for 16 multiply-adds (18 with the byte tiles of version
//!   1, which sign-extended every byte). Both sums start at −128·Σᵢxᵢ, so at the end of a row
//!   pair the 32-bit sum is row 2p itself (A′ − 128·Σᵢxᵢ = A) and row 2p + 1 is bits 8 … 39 of
//!   the difference of the two sums (`SUBS`, `SBC`, `LSR`, `ORR`). The column loop is unrolled
//!   in full (Duff's device: the code jumps into a chain of 32 eight-column groups, so a row
//!   pair runs no loop counter); a column count that is 4 mod 8 runs one four-column block
//!   first. Every product and partial sum is exact (the bounds of
//!   [`kernel`](super::kernel)'s invariants; S in 64 bits), so the result is the portable
//!   kernel's bit for bit.
//!
//! Alignment: `LDM` faults on an unaligned address even on the M4, so the weights and the input
//! must be 4-byte aligned (true for a `Vec<u8>`, for the firmware's aligned `include_bytes!`
//! wrapper and for `QuantizedActor`'s activation buffers; plain `include_bytes!` data has
//! alignment 1). [`dot_rows`] checks both and returns `false` (the caller then runs the portable
//! kernel) when one is not aligned or the shapes are not the clean ones of the contract.
#![allow(unsafe_code)]

use super::int8::MAX_WIDTH;
use core::arch::asm;

/// One eight-column group: weight words (W₀ … W₃) → r4, r5, r8, r9; input words (X₀ … X₃) →
/// r10, r11, r12, lr; the 64-bit sum S in r3 (low) and r7 (high), row 2p's sum A′ in r2. Each
/// weight register is overwritten by its own `UXTB16` once `SMLALD` has used it.
macro_rules! group {
    () => {
        concat!(
            "ldm.w r0!, {{r4, r5, r8, r9}}\n",
            "ldm.w r1!, {{r10, r11, r12, lr}}\n",
            "smlald r3, r7, r4, r10\n",
            "uxtb16 r4, r4\n",
            "smlad r2, r4, r10, r2\n",
            "smlald r3, r7, r5, r11\n",
            "uxtb16 r5, r5\n",
            "smlad r2, r5, r11, r2\n",
            "smlald r3, r7, r8, r12\n",
            "uxtb16 r8, r8\n",
            "smlad r2, r8, r12, r2\n",
            "smlald r3, r7, r9, lr\n",
            "uxtb16 r9, r9\n",
            "smlad r2, r9, lr, r2\n",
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
/// Eight-column groups in the unrolled chain: covers 256 columns, twice [`MAX_WIDTH`].
const GROUPS: usize = 32;
/// Bytes of machine code per group: 14 instructions, all 32-bit encodings (`LDM.W` forced;
/// `SMLALD`, `UXTB16` and `SMLAD` have no 16-bit encoding).
const GROUP_BYTES: usize = 56;

const _: () = assert!(GROUPS == 32, "concat_groups! writes 32 groups");

/// `SMMULR`: ⌊(a·b + 2³¹)/2³²⌋, the rounded high word of the signed product.
#[inline(always)]
pub(crate) fn smmulr(a: i32, b: i32) -> i32 {
    let r: i32;
    // SAFETY: register-only instruction, no memory, no stack, no flags.
    unsafe {
        asm!("smmulr {r}, {a}, {b}", r = lateout(reg) r, a = in(reg) a, b = in(reg) b,
             options(pure, nomem, nostack, preserves_flags));
    }
    r
}

/// out_j = Σᵢ w_ji·xᵢ for the row pairs of `packed` (the kernel layout with `x.len()` columns),
/// as many pairs as both `packed` and `out` hold; exactly the portable kernel's result. Returns
/// `false` without touching `out` if this kernel does not apply: `x.len()` not a multiple of 4
/// in 4 ..= [`MAX_WIDTH`], `packed` or `x` not 4-byte aligned, or an odd `out.len()`.
pub fn dot_rows(packed: &[u8], x: &[i16], out: &mut [i32]) -> bool {
    let cols = x.len();
    let chunks = cols / 4;
    if cols % 4 != 0
        || chunks == 0
        || cols > MAX_WIDTH
        || packed.as_ptr() as usize % 4 != 0
        || x.as_ptr() as usize % 4 != 0
        || out.len() % 2 != 0
    {
        return false;
    }
    let pair_bytes = 2 * cols;
    let pairs = (packed.len() / pair_bytes).min(out.len() / 2);
    if pairs == 0 {
        return true;
    }
    let odd = chunks % 2;
    let gbytes = GROUP_BYTES * (chunks / 2);
    let w = packed.as_ptr();
    // In bounds: pairs · pair_bytes ≤ packed.len().
    let w_end = w.wrapping_add(pairs * pair_bytes);
    // Both sums start at −128·Σx (|·| ≤ 2²⁹), S sign-extended to 64 bits.
    // SAFETY: `x` is 4-byte aligned (checked above).
    let start = unsafe { sum_codes(x) }.wrapping_mul(-128);
    // [x, A′ start, S low start, first target, group target, S high start, out, w_end]; the asm
    // fills 3, 4.
    let mut params: [u32; 8] = [
        x.as_ptr() as u32,
        start as u32,
        start as u32,
        0,
        0,
        (start >> 31) as u32,
        out.as_mut_ptr() as u32,
        w_end as u32,
    ];
    // SAFETY: memory reads: the weights from `w` up to `w_end` (pairs·2·cols bytes, checked
    // ≤ packed.len() above, 4-byte aligned as LDM needs: checked above), for every pair the
    // cols/2 words of `x` (4-byte aligned: checked above) and `params` (aligned u32 array).
    // Memory writes: 2·pairs i32 of `out` (pairs ≤ out.len()/2; i32-aligned) and words 3, 4
    // and 6 of `params`. The jump targets are labels of this block: the chain entry lies
    // `gbytes` = 56·⌊chunks/2⌋ ≤ 56·GROUPS bytes before label 3 (chunks ≤ MAX_WIDTH/4 = 32), i.e.
    // on a group boundary inside the chain of GROUPS groups of exactly 56 bytes (every
    // instruction a 32-bit encoding). Label addresses come from the exact PC (`mov r4, pc` reads
    // its own address + 4) plus label differences fixed by the assembler, not from ADR (relative
    // to Align(PC, 4), off by 2 when the function sits at 2 mod 4). r6 and r7 (not allowed as asm
    // operands) are saved and restored around the block; the stack is used only for that
    // push/pop. The flags set by `SUBS` are consumed by the next `SBC`; no flags are relied upon
    // across the block.
    unsafe {
        asm!(
            "push {{r6, r7}}",
            "mov r6, r1",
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
            // Per row pair: x, A′ and S (low) start, first target, group target, S (high) start.
            "2:",
            "ldm.w r6, {{r1, r2, r3, r4, r5, r7}}",
            "bx r4",
            concat_groups!(),
            // Row 2p = A′; row 2p + 1 = bits 8 … 39 of S − A′.
            "3:",
            "subs r3, r3, r2",
            "sbc r7, r7, r2, asr #31",
            "lsr r3, r3, #8",
            "orr r3, r3, r7, lsl #24",
            "ldrd r4, r5, [r6, #24]",
            "stm r4!, {{r2, r3}}",
            "str r4, [r6, #24]",
            "cmp r0, r5",
            "bne 2b",
            "b 5f",
            // Four columns (a column count of 4 mod 8), then into the chain.
            "4:",
            "ldm.w r0!, {{r8, r9}}",
            "ldm.w r1!, {{r10, r11}}",
            "smlald r3, r7, r8, r10",
            "uxtb16 r8, r8",
            "smlad r2, r8, r10, r2",
            "smlald r3, r7, r9, r11",
            "uxtb16 r9, r9",
            "smlad r2, r9, r11, r2",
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

/// Σᵢxᵢ of the first 4·⌊`x.len()`/4⌋ codes, one `SMLAD` with (1, 1) per word: 7 instructions
/// per 8 codes.
///
/// # Safety
/// `x` must be 4-byte aligned (`LDM` faults otherwise); [`dot_rows`] checks it before calling.
unsafe fn sum_codes(x: &[i16]) -> i32 {
    let sum: i32;
    // SAFETY: memory reads: the first 2·⌊x.len()/4⌋ words of `x` (4-byte aligned as `LDM`
    // needs: the caller's contract), as ⌊x.len()/8⌋ blocks of four words and, when bit 2 of
    // x.len() is set, one block of two first. Registers: the operands below; no stack.
    // Flags are clobbered (`LSRS`, `SUBS`); `SMLAD` may set Q, which nothing reads.
    unsafe {
        asm!(
            "mov.w r3, #0x00010001",
            "movs r2, #0",
            "lsrs r1, r1, #3",
            "bcc 2f",
            "ldm.w r0!, {{r8, r9}}",
            "smlad r2, r8, r3, r2",
            "smlad r2, r9, r3, r2",
            "2:",
            "cbz r1, 4f",
            "3:",
            "ldm.w r0!, {{r8, r9, r10, r11}}",
            "smlad r2, r8, r3, r2",
            "smlad r2, r9, r3, r2",
            "smlad r2, r10, r3, r2",
            "smlad r2, r11, r3, r2",
            "subs r1, r1, #1",
            "bne 3b",
            "4:",
            inout("r0") x.as_ptr() => _,
            inout("r1") x.len() => _,
            out("r2") sum,
            out("r3") _,
            out("r8") _,
            out("r9") _,
            out("r10") _,
            out("r11") _,
            options(nostack, readonly),
        );
    }
    sum
}

/// The hidden layers' requantization on their fast path
/// ([`kernel::requantize_hidden_rows`](super::kernel::requantize_hidden_rows)) for the first
/// 2·⌊n/2⌋ of n = min(`dst.len()`, `acc.len()`, ⌊`bias.len()`/4⌋, ⌊`multiplier.len()`/4⌋,
/// ⌊`shift.len()`/4⌋) rows, two rows per pass in 28 instructions; returns how many rows it did
/// (0 if `acc`, `bias`, `multiplier` or `shift` is not 4-byte aligned: `LDRD` needs it).
///
/// Why it gives the same integers with fewer steps: with a = acc + b, q = `SMMULR`(2a, M) and
/// e = −shift, the portable result is clamp(⌊(q − 𝟙(a < 0)𝟙(e ≥ 1) + ⌊2^e/2⌋)/2^e⌋ − 32767,
/// ±32767). For q ≥ 0 (a ≥ 0, as M ≥ 0) the correction term is 0 and ⌊(q + ⌊2^e/2⌋)/2^e⌋ =
/// ⌊(⌊2q/2^e⌋ + 1)/2⌋ for every e ≥ 0; for q < 0 both are ≤ 0, and the clamp at the zero point
/// maps every r ≤ 0 to −32767. So this loop computes r = ⌊(⌊2q/2^e⌋ + 1)/2⌋ (`LSL`, `ASR` by
/// e, `ADD`, and the last halving inside `USAT`'s shifted operand), clamps it to [0, 65535]
/// with `USAT`, subtracts 32767 and saturates to 16 bits with `SSAT`, which turns 32768 (from
/// r = 65535) into 32767 and so completes the clamp to ±32767. The two rows' codes leave as one
/// word (`PKHBT`, `STR`).
pub fn requantize_rows(
    acc: &[i32],
    bias: &[u8],
    multiplier: &[u8],
    shift: &[u8],
    dst: &mut [i16],
) -> usize {
    let n = super::int8::rows_in_all(acc, bias, multiplier, shift, dst);
    let aligned = |p: *const u8| p as usize % 4 == 0;
    let pairs = n / 2;
    if pairs == 0
        || ![
            acc.as_ptr().cast(),
            bias.as_ptr(),
            multiplier.as_ptr(),
            shift.as_ptr(),
        ]
        .into_iter()
        .all(aligned)
    {
        return 0;
    }
    // SAFETY: memory reads: 2·pairs ≤ n i32 of `acc` and as many words of `bias`, `multiplier`,
    // `shift` (n ≤ len/4 each), all 4-byte aligned as `LDRD` needs (checked above); writes:
    // 2·pairs ≤ n i16 of `dst` as `pairs` words (`STR` may be unaligned on the M4:
    // UNALIGN_TRP is 0 out of reset and Rust code relies on that too). Registers: the operands
    // below; no stack. Flags are clobbered (no `preserves_flags`); `USAT`/`SSAT` may set Q,
    // which nothing reads.
    unsafe {
        asm!(
            "movw r11, #32767",
            "2:",
            "ldrd r8, r9, [r1], #8",
            "ldrd r10, r12, [r2], #8",
            "add r8, r8, r10",
            "add r9, r9, r12",
            "ldrd r10, r12, [r3], #8",
            "lsl r8, r8, #1",
            "lsl r9, r9, #1",
            "smmulr r8, r8, r10",
            "smmulr r9, r9, r12",
            "ldrd r10, r12, [r4], #8",
            "rsb r10, r10, #0",
            "rsb r12, r12, #0",
            "lsl r8, r8, #1",
            "lsl r9, r9, #1",
            "asr r8, r8, r10",
            "asr r9, r9, r12",
            "add r8, r8, #1",
            "add r9, r9, #1",
            "usat r8, #16, r8, asr #1",
            "usat r9, #16, r9, asr #1",
            "sub r8, r8, r11",
            "sub r9, r9, r11",
            "ssat r8, #16, r8",
            "ssat r9, #16, r9",
            "pkhbt r8, r8, r9, lsl #16",
            "str r8, [r0], #4",
            "subs r5, r5, #1",
            "bne 2b",
            inout("r0") dst.as_mut_ptr() => _,
            inout("r1") acc.as_ptr() => _,
            inout("r2") bias.as_ptr() => _,
            inout("r3") multiplier.as_ptr() => _,
            inout("r4") shift.as_ptr() => _,
            inout("r5") pairs => _,
            out("r8") _,
            out("r9") _,
            out("r10") _,
            out("r11") _,
            out("r12") _,
            options(nostack),
        );
    }
    2 * pairs
}
