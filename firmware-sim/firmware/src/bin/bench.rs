//! Instructions of one inference of the embedded actors, and their stack use.
//!
//! Run: `cargo bench-fw` (= `cargo run --release --bin bench`, QEMU with `-icount shift=0`).
#![no_std]
#![no_main]

use core::hint::black_box;
use cortex_m_rt::entry;
use panic_semihosting as _;
use veer_core::policy::actor::Actor;
use veer_core::policy::kernel::{self, padded};
use veer_core::policy::quantized::QuantizedActor;
use veer_firmware::measure::{self, INSTRUCTIONS_PER_TICK};
use veer_firmware::obs::Observations;
use veer_firmware::{log, out, Aligned, ACTOR_F32, ACTOR_Q8};

#[entry]
fn main() -> ! {
    let mut cp = cortex_m::Peripherals::take().unwrap_or_else(|| out::exit(2));
    measure::start(&mut cp.SYST);
    log!("veer bench: mps2-an386, cortex-m4, -icount shift=0");

    // The factor: 40,000 NOPs must take 1,000 ticks.
    let nops = measure::ticks(1, || unsafe {
        core::arch::asm!(".rept 40000", "nop", ".endr", options(nomem, nostack));
    });
    log!(
        "calibration: 40000 nops = {} ticks (expected 1000 at {} instructions/tick)",
        nops,
        INSTRUCTIONS_PER_TICK
    );

    let q = QuantizedActor::from_bytes(&ACTOR_Q8.0).unwrap_or_else(|_| out::exit(3));
    let f = Actor::from_bytes(&ACTOR_F32.0).unwrap_or_else(|_| out::exit(4));
    let mut obs = [0.0f32; 20];
    let n = q.weights().input_len().min(obs.len());
    let obs = &mut obs[..n];
    Observations::new().fill(obs);
    let mut y = [0.0f32; 2];

    let one = measure::instructions(1, || {
        let _ = black_box(&q).forward(black_box(&*obs), &mut y);
    });
    let avg = measure::instructions(100, || {
        let _ = black_box(&q).forward(black_box(&*obs), &mut y);
    });
    log!(
        "int8 forward: {} instructions (one run), {} (mean of 100)",
        one,
        avg
    );

    let mut codes = [0i16; 256];
    let qi = measure::instructions(100, || {
        let _ = black_box(&q).quantize_input(black_box(&*obs), &mut codes);
    });
    log!("  quantize_input: {} instructions", qi);
    let th = measure::instructions(100, || {
        black_box(libm::tanhf(black_box(0.3)));
    });
    log!("  tanhf: {} instructions", th);

    // The kernel alone, per layer (all row pairs).
    let mut macs = 0u32;
    let mut kernel_total = 0u32;
    // Word-aligned like `QuantizedActor`'s buffers (else the DSP kernel falls back).
    let x = Aligned([5i16; 256]);
    let x = &x.0;
    let mut acc = [0i32; 256];
    for l in 0..q.weights().layers() {
        if let Some(layer) = q.weights().layer(l) {
            let (rp, cp) = padded(layer.rows(), layer.cols());
            let k = measure::instructions(100, || {
                // `black_box` on the output too, or the portable kernel's work is dead code.
                kernel::dot_rows(
                    black_box(layer.packed()),
                    black_box(&x[..cp]),
                    black_box(&mut acc[..rp]),
                );
            });
            macs += (rp * cp) as u32;
            kernel_total += k;
            log!(
                "  layer {}: {}x{} (padded) kernel {} instructions",
                l,
                rp,
                cp,
                k
            );
        }
    }
    log!(
        "  kernel total {} instructions for {} multiply-adds ({} per 1000 MACs)",
        kernel_total,
        macs,
        kernel_total * 1000 / macs.max(1)
    );

    let fone = measure::instructions(10, || {
        let _ = black_box(&f).forward(black_box(&*obs), &mut y);
    });
    log!("f32 forward: {} instructions (mean of 10)", fone);

    let sq = measure::stack_use(|| {
        let _ = black_box(&q).forward(black_box(&*obs), &mut y);
    });
    let sf = measure::stack_use(|| {
        let _ = black_box(&f).forward(black_box(&*obs), &mut y);
    });
    log!(
        "stack high-water mark: int8 forward {} bytes, f32 forward {} bytes",
        sq as u32,
        sf as u32
    );
    out::exit(0)
}
