//! Integration tests live in `tests/tests/`; [`firmware`] is the host side of the firmware
//! cross-check (the `fw-lines` binary and `tests/firmware_qemu.rs`).

pub mod firmware;
