//! The DSP kernel against the portable kernel and an i64 reference, on the target.
//!
//! 400 random shapes (rows 1..=256, columns 1..=128; every fifth case at the extremes, in turn
//! ±127 against ±32767 at random, all +127 against +32767 (the largest Σ wx and the largest sum
//! over the offset bytes) and all −127 against +32767; every fifth mixing ±32767 into random
//! inputs; every fifth with arbitrary weight bytes, pairs with −128 included), each through
//! `kernel::dot_rows`, `dot_rows` on blocks of 6 rows, `portable_dot_rows` and an i64 sum from
//! the unpacked weights, with the weights at offsets 0 (aligned: the SMLALD kernel, checked to
//! have run through `kernel::target_dot_rows`) and 1, 2 (unaligned: the portable fallback), and
//! the input at offset 1 code (unaligned: the fallback, checked too); plus an odd `out` and a
//! column count that is not a multiple of 4 (fallbacks).
//! Then 400 cases of the hidden layers' requantization, `kernel::requantize_hidden_rows` (the
//! two-row `SMMULR`/`USAT`/`SSAT` loop here, checked through `kernel::target_requantize_rows`
//! to have done the even part of every aligned case and nothing of the unaligned ones) against
//! `requantize_portable_rows` (the Rust loop), inside the fast path's domain: every shift
//! 0 ..= −31, multipliers 0, 2³⁰ and i32::MAX among random ones in [2³⁰, 2³¹), sums up to |acc + b| < 2³⁰ of both signs, 1 ..= 64 rows (odd
//! counts end in the Rust loop), the words aligned and, in every fourth case, at offset 1
//! (the Rust loop throughout).
//! Prints `kerneltest: N passed, 0 failed` and exits 0, or the first mismatch and exits 1.
//! Run: `cargo kernel-test` or `firmware-sim/firmware/run kerneltest`.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use panic_semihosting as _;
use veer_core::policy::kernel::{
    self, pack, packed_weight, padded, portable_dot_rows, requantize_portable_rows,
};
use veer_firmware::{out, println, Aligned};

use veer_testkit::Lcg;

const MAXW: usize = 256;
static mut W: [i8; MAXW * MAXW] = [0; MAXW * MAXW];
/// Packed weights, word-aligned, 4 bytes of slack in front for the unaligned cases.
static mut PACKED: Aligned<[u8; MAXW * MAXW + 4]> = Aligned([0; MAXW * MAXW + 4]);

fn mismatch(what: &str, case: u32, rows: usize, cols: usize, offset: usize, j: usize) -> ! {
    println!(
        "kerneltest: MISMATCH {} case {} ({}x{}, offset {}) row {}",
        what, case, rows, cols, offset, j
    );
    out::exit(1)
}

#[entry]
fn main() -> ! {
    // SAFETY: single-threaded, no interrupts; the only references to these statics.
    let (w, packed) = unsafe {
        (
            &mut *core::ptr::addr_of_mut!(W),
            &mut (*core::ptr::addr_of_mut!(PACKED)).0,
        )
    };
    let mut rng = Lcg(7);
    let mut passed = 0u32;
    for case in 0..400u32 {
        let rows = 1 + (rng.next_u32() % 256) as usize;
        let cols = 1 + (rng.next_u32() % 128) as usize;
        // Extremes, in turn: ±127 and ±32767 at random; all +127 against +32767 (the largest
        // Σ wx, and the largest sum over the offset bytes, 128·255·32767); all −127 against
        // +32767 (the most negative Σ wx).
        let extreme = (case % 5 == 0).then_some(case / 5 % 3);
        let mixed = case % 5 == 1;
        for v in w[..rows * cols].iter_mut() {
            *v = match (extreme, rng.next_u32() % 2) {
                (Some(0), 0) | (Some(1), _) => 127,
                (Some(_), _) => -127,
                (None, _) => rng.weight(),
            };
        }
        let (rp, cp) = padded(rows, cols);
        // Word-aligned like `QuantizedActor`'s inputs (the SMLALD kernel loads them with `LDM`),
        // one spare code for the unaligned case.
        let mut xs = Aligned([0i16; MAXW + 2]);
        for v in xs.0.iter_mut().take(cols) {
            *v = match (extreme, mixed, rng.next_u32() % 3) {
                (Some(0), _, 0) | (Some(1 | 2), _, _) => 32767,
                (Some(_), _, _) => -32767,
                (None, true, 0) => 32767,
                (None, true, 1) => -32767,
                _ => rng.code(),
            };
        }
        // Every fifth case with arbitrary weight bytes (pairs with −128 included).
        let raw = case % 5 == 2;
        // Offsets 0 (the SMLALD kernel), 1, 2 of the weights and 1 of the input (the fallback).
        for (offset, x_offset) in [(0usize, 0usize), (1, 0), (2, 0), (0, 1)] {
            if x_offset == 1 {
                xs.0.copy_within(0..cp, 1);
            }
            let x = &xs.0[x_offset..x_offset + cp];
            let p = &mut packed[offset..offset + rp * cp];
            if raw {
                let mut r = Lcg(u64::from(case));
                p.iter_mut().for_each(|b| *b = r.next_u32() as u8);
            } else if pack(&w[..rows * cols], rows, cols, p).is_err() {
                mismatch("pack", case, rows, cols, offset, 0);
            }
            let p = &packed[offset..offset + rp * cp];
            let mut dsp = [i32::MIN; MAXW];
            let mut blocks = [i32::MIN; MAXW];
            let mut port = [i32::MIN; MAXW];
            // The SMLALD kernel itself runs exactly when weights and input are aligned.
            let aligned = offset == 0 && x_offset == 0;
            if kernel::target_dot_rows(p, x, &mut dsp[..rp]) != aligned {
                mismatch("SMLALD kernel ran (or not)", case, rows, cols, offset, 0);
            }
            if !aligned {
                kernel::dot_rows(p, x, &mut dsp[..rp]);
            }
            for (k, out) in blocks[..rp].chunks_mut(6).enumerate() {
                let start = k * 6 * cp;
                kernel::dot_rows(&p[start..start + out.len() * cp], x, out);
            }
            portable_dot_rows(p, x, &mut port[..rp]);
            for j in 0..rp {
                let weight = |i: usize| match (raw, j < rows) {
                    (true, _) => packed_weight(p, j, i, cp) as i64,
                    (false, true) => w[j * cols + i] as i64,
                    (false, false) => 0,
                };
                let reference: i64 = (0..cp).map(|i| weight(i) * x[i] as i64).sum();
                if dsp[j] as i64 != reference {
                    mismatch("dot_rows vs i64", case, rows, cols, offset, j);
                }
                if blocks[j] != dsp[j] {
                    mismatch("blocks of 6 rows", case, rows, cols, offset, j);
                }
                if port[j] != dsp[j] {
                    mismatch("portable", case, rows, cols, offset, j);
                }
            }
            if x_offset == 1 {
                xs.0.copy_within(1..cp + 1, 0);
            }
            passed += 1;
        }
    }
    // Outside the clean contract (the portable path, same integers): an odd `out`, and 6 columns
    // (not a multiple of 4).
    let x = [3i16, -32767, 32767, 9, 1, -2, 7, 5];
    let p = [130u8; 16];
    let (mut a, mut b) = ([0i32; 1], [0i32; 1]);
    kernel::dot_rows(&p, &x, &mut a);
    portable_dot_rows(&p, &x, &mut b);
    if a != b {
        println!("kerneltest: MISMATCH odd out: {} vs {}", a[0], b[0]);
        out::exit(1);
    }
    let (mut a, mut b) = ([0i32; 2], [0i32; 2]);
    kernel::dot_rows(&p[..12], &x[..6], &mut a);
    portable_dot_rows(&p[..12], &x[..6], &mut b);
    if a != b {
        println!("kerneltest: MISMATCH 6 columns: {:?} vs {:?}", a, b);
        out::exit(1);
    }
    passed += 2;
    passed += requantization(&mut rng);
    println!("kerneltest: {} passed, 0 failed", passed);
    out::exit(0)
}

/// The requantization cases (see the module docs); returns how many passed, exits on a mismatch.
fn requantization(rng: &mut Lcg) -> u32 {
    const N: usize = 64;
    let big = (1i32 << 30) - 1;
    for case in 0..400u32 {
        let n = 1 + (rng.next_u32() as usize) % N;
        // Every fourth case with the words at offset 1 (unaligned: the Rust loop instead).
        let o = usize::from(case % 4 == 3);
        let mut acc = [0i32; N];
        // Little-endian words, word-aligned (the `LDRD` loop needs it), one word of slack.
        let words = || Aligned([0u8; 4 * N + 4]);
        let (mut bias_w, mut m_w, mut shift_w) = (words(), words(), words());
        let (bias, m, shift) = (&mut bias_w.0[o..], &mut m_w.0[o..], &mut shift_w.0[o..]);
        for j in 0..n {
            let a = match rng.next_u32() % 4 {
                0 => [big / 2, -big / 2, 0, 1][(rng.next_u32() % 4) as usize],
                _ => (rng.next_u32() % (1 << 29)) as i32 - (1 << 28),
            };
            let b = match rng.next_u32() % 3 {
                0 => (big - a.abs()) * a.signum(),
                _ => (rng.next_u32() % 4096) as i32 - 2048,
            };
            let mj = match rng.next_u32() % 5 {
                0 => 0,
                1 => 1 << 30,
                2 => i32::MAX,
                _ => (1 << 30) + (rng.next_u32() >> 2) as i32,
            };
            let e = -((rng.next_u32() % 32) as i32);
            acc[j] = a;
            bias[4 * j..4 * j + 4].copy_from_slice(&b.to_le_bytes());
            m[4 * j..4 * j + 4].copy_from_slice(&mj.to_le_bytes());
            shift[4 * j..4 * j + 4].copy_from_slice(&e.to_le_bytes());
        }
        let (mut got, mut want) = ([7i16; N], [7i16; N]);
        let args = (&acc[..n], &bias[..4 * n], &m[..4 * n], &shift[..4 * n]);
        kernel::requantize_hidden_rows(args.0, args.1, args.2, args.3, &mut got[..n]);
        // The asm loop itself does the even part exactly when the words are aligned.
        let mut scratch = [0i16; N];
        let done =
            kernel::target_requantize_rows(args.0, args.1, args.2, args.3, &mut scratch[..n]);
        if done != if o == 0 { n / 2 * 2 } else { 0 } || scratch[..done] != got[..done] {
            println!(
                "kerneltest: MISMATCH requantization case {}: asm loop did {} of {} rows",
                case, done, n
            );
            out::exit(1);
        }
        requantize_portable_rows(args.0, args.1, args.2, args.3, &mut want[..n]);
        if let Some(j) = (0..n).find(|&j| got[j] != want[j]) {
            println!(
                "kerneltest: MISMATCH requantization case {} row {}: acc {} m {} -> {} vs {}",
                case,
                j,
                acc[j],
                i32::from_le_bytes([m[4 * j], m[4 * j + 1], m[4 * j + 2], m[4 * j + 3]]),
                got[j],
                want[j]
            );
            out::exit(1);
        }
    }
    400
}
