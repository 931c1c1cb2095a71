//! x86-64 only: reading and setting MXCSR, the SSE control and status register (part of the
//! x86-64 baseline), for [`super::FlushSubnormals`].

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
