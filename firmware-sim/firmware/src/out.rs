//! Output through semihosting (QEMU's stdout) and the exit status through SYS_EXIT_EXTENDED.

use core::fmt::Write;
use cortex_m_semihosting::hio;

/// Writes formatted text to the host's stdout (plain text, whatever the features).
pub fn print(args: core::fmt::Arguments<'_>) {
    if let Ok(mut out) = hio::hstdout() {
        let _ = out.write_fmt(args);
    }
}

/// `print!` to the host's stdout.
#[macro_export]
macro_rules! print {
    ($($t:tt)*) => { $crate::out::print(format_args!($($t)*)) };
}

/// `println!` to the host's stdout.
#[macro_export]
macro_rules! println {
    ($($t:tt)*) => { $crate::out::print(format_args!("{}\n", format_args!($($t)*))) };
}

/// A log line: defmt (through defmt-semihosting, decode with `defmt-print -e ELF`) with the
/// `defmt` feature, plain text otherwise. Arguments must be `u32`/`i32`/`&str`.
#[cfg(feature = "defmt")]
#[macro_export]
macro_rules! log {
    ($($t:tt)*) => { defmt::println!($($t)*) };
}

/// A log line: defmt with the `defmt` feature, plain text otherwise.
#[cfg(not(feature = "defmt"))]
#[macro_export]
macro_rules! log {
    ($($t:tt)*) => { $crate::println!($($t)*) };
}

#[cfg(feature = "defmt")]
use defmt_semihosting as _;

/// Ends the program with `code` as QEMU's exit status (semihosting SYS_EXIT_EXTENDED, 0x20, with
/// the block [ADP_Stopped_ApplicationExit = 0x20026, code]).
pub fn exit(code: u32) -> ! {
    let block = [0x20026u32, code];
    loop {
        // SAFETY: the semihosting call reads the two-word block, which lives for the call.
        unsafe {
            cortex_m_semihosting::syscall(0x20, &block);
        }
    }
}
