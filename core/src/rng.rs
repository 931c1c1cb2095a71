//! The seeded random streams of veer (feature `rng`): one definition for the scenario generator
//! and the validation draws (veer-host) and for the sensor noise (veer-sim, the firmware).
//!
//! [`stream`]`(seed, index)` is ChaCha8 (rand_chacha) keyed by `seed` through
//! `SeedableRng::seed_from_u64`, with its stream number set to `index` (a record or scenario
//! index), so item `index` depends on (seed, index) alone: the same numbers alone, in a batch on
//! any number of threads, or on the firmware. [`unit`] turns one raw word into a uniform with
//! integer arithmetic, so the values depend only on the ChaCha8 keystream, which the algorithm
//! fixes, and not on rand's distributions.

use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Stream `index` of the ChaCha8 generator keyed by `seed`.
pub fn stream(seed: u64, index: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    rng
}

/// A uniform f64 in [0, 1): the top 53 bits of one `next_u64`.
pub fn unit(rng: &mut impl Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}
