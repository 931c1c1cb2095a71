//! Seeded random streams (veer-core's [`stream`] and [`unit`], re-exported) and the draws the
//! generator and the validation sets build on them.
//!
//! Each stream is ChaCha8 (rand_chacha) keyed by `seed` (through `SeedableRng::seed_from_u64`)
//! with its stream number set to a record index (`set_stream`), so record i depends on (seed, i)
//! alone. Uniform values are built from raw `next_u64` output by the two functions below rather
//! than by rand's distributions, so a file's bytes depend only on the ChaCha8 keystream, which is
//! fixed by the algorithm.

use rand_chacha::rand_core::Rng;

pub use veer_core::rng::{stream, unit};

/// A uniform integer in [0, n) for n ≥ 1 (Lemire's multiply-shift with rejection, unbiased).
pub fn below(rng: &mut impl Rng, n: u64) -> u64 {
    debug_assert!(n > 0);
    if n <= 1 {
        return 0;
    }
    let threshold = n.wrapping_neg() % n;
    loop {
        let m = u128::from(rng.next_u64()) * u128::from(n);
        if (m as u64) >= threshold {
            return (m >> 64) as u64;
        }
    }
}

/// A uniform f32 in [lo, hi] (computed in f64, then rounded).
pub fn uniform(rng: &mut impl Rng, lo: f32, hi: f32) -> f32 {
    (f64::from(lo) + (f64::from(hi) - f64::from(lo)) * unit(rng)) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_independent_and_reproducible() {
        let a: Vec<u64> = (0..4).map(|_| stream(7, 3).next_u64()).collect();
        assert!(a.iter().all(|&x| x == a[0]));
        assert_ne!(stream(7, 3).next_u64(), stream(7, 4).next_u64());
        assert_ne!(stream(7, 3).next_u64(), stream(8, 3).next_u64());
    }

    #[test]
    fn below_is_in_range_and_roughly_uniform() {
        let mut rng = stream(1, 0);
        let mut counts = [0u32; 3];
        for _ in 0..30_000 {
            counts[below(&mut rng, 3) as usize] += 1;
        }
        assert!(
            counts.iter().all(|&c| (9_500..10_500).contains(&c)),
            "{counts:?}"
        );
        for _ in 0..1000 {
            let u = unit(&mut rng);
            assert!((0.0..1.0).contains(&u));
        }
    }
}
