//! The cross-check's deterministic observations, regenerated bit for bit by the host
//! (`veer-tests`, `src/firmware.rs`).
//!
//! An LCG on u32 (Numerical Recipes' constants): sₖ₊₁ = 1664525·sₖ + 1013904223 (mod 2³²),
//! s₀ = [`SEED`]. Each observation takes `n` consecutive states; component j is
//! ((s >> 8) − 2²³) · 2⁻²¹, i.e. uniform in [−4, 4) on a grid of 2⁻²¹ (exact in f32, so no
//! rounding differs between machines).

/// The LCG's seed.
pub const SEED: u32 = 0x5EED_0001;

/// The observation generator.
pub struct Observations(pub u32);

impl Observations {
    /// A generator at [`SEED`].
    pub const fn new() -> Self {
        Observations(SEED)
    }

    /// The next value in [−4, 4).
    pub fn next_value(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        ((self.0 >> 8) as i32 - (1 << 23)) as f32 * (1.0 / (1 << 21) as f32)
    }

    /// Fills `obs` with the next observation.
    pub fn fill(&mut self, obs: &mut [f32]) {
        for o in obs {
            *o = self.next_value();
        }
    }
}

impl Default for Observations {
    fn default() -> Self {
        Self::new()
    }
}
