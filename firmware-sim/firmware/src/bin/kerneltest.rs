//! The DSP kernel against the portable kernel and an i64 reference, on the target.
//!
//! 400 random shapes (rows 1..=256, columns 1..=256, a fifth at the extremes ±127), each through
//! `kernel::dot_rows` (the SMLAD kernel here), `Prepared` with row blocks, `portable_dot_rows`
//! and an i64 sum from the unpacked weights; plus unaligned weights (the fallback) and an odd
//! `out`. Prints `kerneltest: N passed, 0 failed` and exits 0, or the first mismatch and exits 1.
//! Run: `cargo kernel-test`.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use panic_semihosting as _;
use veer_core::policy::kernel::{self, encode, packed_index, padded, portable_dot_rows};
use veer_firmware::{out, println};

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) as u32
    }
    fn weight(&mut self) -> i8 {
        ((self.next() % 255) as i32 - 127) as i8
    }
}

const MAXW: usize = 256;
static mut W: [i8; MAXW * MAXW] = [0; MAXW * MAXW];
/// Packed weights, 4 bytes of slack in front for the unaligned case.
#[repr(C, align(4))]
struct Buf([u8; MAXW * MAXW + 4]);
static mut PACKED: Buf = Buf([0; MAXW * MAXW + 4]);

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
        let rows = 1 + (rng.next() % 256) as usize;
        let cols = 1 + (rng.next() % 256) as usize;
        let extreme = case % 5 == 0;
        for v in w[..rows * cols].iter_mut() {
            *v = match (extreme, rng.next() % 2) {
                (true, 0) => 127,
                (true, _) => -127,
                _ => rng.weight(),
            };
        }
        let (rp, cp) = padded(rows, cols);
        let mut x = [0i8; MAXW];
        for v in x.iter_mut().take(cols) {
            *v = if extreme { -127 } else { rng.weight() };
        }
        let x = &x[..cp];
        // Aligned (offset 0) and unaligned (offset 1: the portable fallback).
        for offset in [0usize, 1] {
            let p = &mut packed[offset..offset + rp * cp];
            for j in 0..rp {
                for i in 0..cp {
                    let v = if j < rows && i < cols {
                        w[j * cols + i]
                    } else {
                        0
                    };
                    p[packed_index(j, i, cp)] = encode(v, i);
                }
            }
            let p = &packed[offset..offset + rp * cp];
            let mut dsp = [i32::MIN; MAXW];
            let mut blocks = [i32::MIN; MAXW];
            let mut port = [i32::MIN; MAXW];
            kernel::dot_rows(p, x, &mut dsp[..rp]);
            let mut prep = kernel::Prepared::new();
            prep.set(x);
            for (k, out) in blocks[..rp].chunks_mut(6).enumerate() {
                let start = k * 6 * cp;
                prep.dot_rows(&p[start..start + out.len() * cp], out);
            }
            portable_dot_rows(p, x, &mut port[..rp]);
            for j in 0..rp {
                let reference: i64 = if j < rows {
                    (0..cols)
                        .map(|i| w[j * cols + i] as i64 * x[i] as i64)
                        .sum()
                } else {
                    0
                };
                if dsp[j] as i64 != reference || blocks[j] != dsp[j] || port[j] != dsp[j] {
                    println!(
                        "kerneltest: MISMATCH case {} ({}x{}, offset {}) row {}: dsp {} blocks {} portable {} reference {}",
                        case, rows, cols, offset, j, dsp[j], blocks[j], port[j], reference
                    );
                    out::exit(1);
                }
            }
            passed += 1;
        }
    }
    // An odd `out` (outside the clean contract): the portable path, same integers.
    let x = [3i8; 8];
    let p = [130u8; 16];
    let (mut a, mut b) = ([0i32; 1], [0i32; 1]);
    kernel::dot_rows(&p, &x, &mut a);
    portable_dot_rows(&p, &x, &mut b);
    if a != b {
        println!("kerneltest: MISMATCH odd out: {} vs {}", a[0], b[0]);
        out::exit(1);
    }
    passed += 1;
    println!("kerneltest: {} passed, 0 failed", passed);
    out::exit(0)
}
