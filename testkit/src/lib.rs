//! # veer-testkit
//!
//! Test data for veer's tests, defined once: a tiny linear congruential generator (no
//! dependency, reproducible everywhere, `no_std` so the firmware's kernel test uses it too) and,
//! with the `actors` feature, deterministic random actor files of any shape, and with
//! `scenarios`, scenario files that readers must refuse. Not for anything
//! but tests: the LCG is no statistical generator (veer's random processes use
//! `veer_core::rng`).
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

#[cfg(feature = "actors")]
pub mod actors;
#[cfg(feature = "scenarios")]
pub mod scenarios;
#[cfg(all(feature = "signals", unix))]
pub mod signals;

/// Knuth's MMIX LCG, s ← 6364136223846793005·s + 1442695040888963407 (mod 2⁶⁴); every draw
/// advances it once and reads the new state.
#[derive(Debug, Clone)]
pub struct Lcg(pub u64);

impl Lcg {
    /// The next state.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }

    /// The top 31 bits of the next state.
    pub fn next_u32(&mut self) -> u32 {
        (self.next_u64() >> 33) as u32
    }

    /// Uniform in [−1, 1) from 31 bits.
    pub fn unit(&mut self) -> f32 {
        self.next_u32() as f32 / (1u64 << 31) as f32 * 2.0 - 1.0
    }

    /// Uniform in [−0.5, 0.5) from the top 24 bits (exact in f32).
    pub fn centered(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32 - 0.5
    }

    /// An int8 weight, uniform in [−127, 127].
    pub fn weight(&mut self) -> i8 {
        ((self.next_u32() % 255) as i32 - 127) as i8
    }

    /// An int16 activation code, uniform in [−32767, 32767].
    pub fn code(&mut self) -> i16 {
        ((self.next_u32() % 65535) as i32 - 32767) as i16
    }
}
