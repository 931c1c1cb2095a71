//! Instruction counting with SysTick and stack painting.
//!
//! Under `qemu-system-arm -icount shift=0` one instruction takes 1 ns of virtual time and the
//! mps2-an386 SysTick (core clock, 25 MHz) ticks every 40 ns: instructions = ticks × 40. The
//! `bench` binary checks the factor on a block of NOPs. A count is exact to ±40 instructions
//! (one tick); [`instructions`] runs a closure `reps` times to divide that error.

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;

/// Instructions per SysTick tick under `-icount shift=0` on mps2-an386 (25 MHz SysTick).
pub const INSTRUCTIONS_PER_TICK: u32 = 40;

/// Starts SysTick free-running from the core clock (24-bit down counter, no interrupt).
pub fn start(syst: &mut SYST) {
    syst.disable_interrupt();
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(0x00ff_ffff);
    syst.clear_current();
    syst.enable_counter();
}

/// SysTick ticks elapsed while `f` runs `reps` times (at most 2²⁴ − 1 ticks in all, ~670 M
/// instructions), less the ticks of the same loop around an empty closure.
pub fn ticks<F: FnMut()>(reps: u32, mut f: F) -> u32 {
    let run = |f: &mut dyn FnMut()| {
        let t0 = SYST::get_current();
        for _ in 0..reps {
            f();
        }
        let t1 = SYST::get_current();
        t0.wrapping_sub(t1) & 0x00ff_ffff
    };
    let empty = run(&mut || {});
    run(&mut f).saturating_sub(empty)
}

/// Instructions per run of `f` (ticks × 40 / reps), with the loop's own cost removed.
pub fn instructions<F: FnMut()>(reps: u32, f: F) -> u32 {
    ticks(reps, f) * INSTRUCTIONS_PER_TICK / reps.max(1)
}

const PAINT: u32 = 0xDEAD_BEEF;
/// Bytes painted below the caller's stack pointer.
pub const PAINT_BYTES: usize = 16 * 1024;

/// Bytes of stack `f` used below the stack pointer of this call's caller: paints
/// [`PAINT_BYTES`] below the current stack pointer, runs `f` and finds the lowest word that
/// changed.
#[inline(never)]
pub fn stack_use<F: FnOnce()>(f: F) -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    // Leave this frame's own words (and the painting loop's) alone.
    let top = (sp - 64) & !3;
    let bottom = top - PAINT_BYTES;
    let mut a = bottom;
    while a < top {
        // SAFETY: [bottom, top) is free stack below the live frames (RAM is 4 MiB, the stack
        // starts at its top; the program's statics are far below).
        unsafe { core::ptr::write_volatile(a as *mut u32, PAINT) };
        a += 4;
    }
    f();
    let mut a = bottom;
    // SAFETY: the same region, read back.
    while a < top && unsafe { core::ptr::read_volatile(a as *const u32) } == PAINT {
        a += 4;
    }
    sp - a
}
