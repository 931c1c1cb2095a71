//! Seeded randomness: ChaCha8 streams and Box–Muller Gaussians, bit-identical on every target.
//!
//! - [`stream`]`(seed, index)` is ChaCha8 keyed by `seed` (`SeedableRng::seed_from_u64`) with its
//!   stream number set to the scenario index, exactly as veer-train keys its scenario records, so
//!   scenario `index` draws the same numbers whether it runs alone, in a batch on any number of
//!   threads, or on the firmware.
//! - [`Normal`] turns the raw 64-bit words into uniforms with integer arithmetic and into
//!   standard normal deviates by the Box–Muller transform with libm's pure-Rust `log`, `sqrt`,
//!   `cos`, `sin` in f64. Rust never fuses or reorders floating-point operations and libm's only
//!   hardware paths (`sqrt`) are correctly rounded, so x86_64 and thumbv7em (soft f64) produce
//!   the same bits.

use core::f64::consts::TAU;
use rand_chacha::rand_core::Rng;
use rand_chacha::ChaCha8Rng;

/// 2⁻⁵³.
const EPS53: f64 = 1.0 / (1u64 << 53) as f64;

pub use veer_core::rng::stream;

/// Uniform and standard-normal draws from one ChaCha8 stream.
///
/// Each Box–Muller transform consumes two words and yields two deviates; the second is kept for
/// the next call, so the sequence of deviates depends only on the stream and the number of calls.
#[derive(Debug, Clone)]
pub struct Normal {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl Normal {
    /// Draws from [`stream`]`(seed, index)`.
    pub fn new(seed: u64, index: u64) -> Self {
        Normal {
            rng: stream(seed, index),
            spare: None,
        }
    }

    /// A uniform f64 in [0, 1): the top 53 bits of one word ([`veer_core::rng::unit`]).
    pub fn unit(&mut self) -> f64 {
        veer_core::rng::unit(&mut self.rng)
    }

    /// A uniform f64 in (0, 1]: never 0, so its logarithm is finite.
    fn unit_open0(&mut self) -> f64 {
        ((self.rng.next_u64() >> 11) + 1) as f64 * EPS53
    }

    /// A standard normal deviate N(0, 1) (Box–Muller). Always finite: |z| < 8.6.
    pub fn standard(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = self.unit_open0();
        let u2 = self.unit();
        let radius = libm::sqrt(-2.0 * libm::log(u1));
        let angle = TAU * u2;
        self.spare = Some(radius * libm::sin(angle));
        radius * libm::cos(angle)
    }

    /// A deviate of N(mean, sigma), rounded to f32.
    pub fn gaussian(&mut self, mean: f32, sigma: f32) -> f32 {
        (f64::from(mean) + f64::from(sigma) * self.standard()) as f32
    }
}
