//! veer-firmware: veer-core's actors on a Cortex-M4F under QEMU (mps2-an386).
//!
//! Shared by the binaries (`bench`, `crosscheck`, `kerneltest`): the embedded actor files,
//! semihosting output and exit status, SysTick instruction counting, stack painting and the
//! observation generator whose lines the host regenerates (`veer-tests`' `fw-lines`).
#![no_std]

pub mod measure;
pub mod obs;
pub mod out;

/// A value with 4-byte alignment: the DSP kernels' `LDM`/`LDRD` need aligned weights, inputs
/// and requantization words, and `include_bytes!` alone gives alignment 1.
#[repr(C, align(4))]
pub struct Aligned<T: ?Sized>(pub T);

/// The int8 actor file (`VEERQACT`), from `VEER_ACTOR_Q8` at build time (see build.rs).
pub static ACTOR_Q8: &Aligned<[u8]> =
    &Aligned(*include_bytes!(concat!(env!("OUT_DIR"), "/actor.q8")));

/// The f32 actor file (`VEERACTR`), from `VEER_ACTOR_F32` at build time.
pub static ACTOR_F32: &Aligned<[u8]> =
    &Aligned(*include_bytes!(concat!(env!("OUT_DIR"), "/actor.veer")));
