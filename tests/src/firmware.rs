//! The host side of veer-firmware's `crosscheck`: the same observations, the same actors run by
//! veer-core on the host, the same lines; and stand-in actor files for when the trained ones
//! are not there.
//!
//! Observations (identical to `firmware-sim/firmware/src/obs.rs`): an LCG on u32,
//! sₖ₊₁ = 1664525·sₖ + 1013904223 mod 2³², s₀ = 0x5EED0001; component = ((s >> 8) − 2²³)·2⁻²¹,
//! in [−4, 4) and exact in f32. Lines: `# veer crosscheck n=1000`, then `k q0 q1 f0 f1` (int8
//! and f32 actor outputs as f32 bits, 8 hex digits), then `# end`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use veer_core::policy::actor::Actor;
use veer_core::policy::quantized::QuantizedActor;

/// Observations in the cross-check.
pub const N: usize = 1000;
/// The LCG's seed.
pub const SEED: u32 = 0x5EED_0001;

/// The firmware's observation generator.
pub struct Observations(u32);

impl Default for Observations {
    fn default() -> Self {
        Observations(SEED)
    }
}

impl Observations {
    /// The next value in [−4, 4).
    pub fn next_value(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        ((self.0 >> 8) as i32 - (1 << 23)) as f32 * (1.0 / (1 << 21) as f32)
    }
}

/// The lines the firmware's `crosscheck` must print for these actor files.
pub fn crosscheck_lines(q8: &[u8], f32_file: &[u8]) -> Result<String, veer_core::Error> {
    let q = QuantizedActor::from_bytes(q8)?;
    let f = Actor::from_bytes(f32_file)?;
    let n = q.weights().input_len();
    let mut gen = Observations::default();
    let mut s = String::new();
    let _ = writeln!(s, "# veer crosscheck n={N}");
    let mut obs = vec![0.0f32; n];
    for k in 0..N {
        obs.iter_mut().for_each(|o| *o = gen.next_value());
        let (mut a, mut b) = ([0.0f32; 2], [0.0f32; 2]);
        q.forward(&obs, &mut a)?;
        f.forward(&obs, &mut b)?;
        let _ = writeln!(
            s,
            "{k} {:08x} {:08x} {:08x} {:08x}",
            a[0].to_bits(),
            a[1].to_bits(),
            b[0].to_bits(),
            b[1].to_bits()
        );
    }
    let _ = writeln!(s, "# end");
    Ok(s)
}

/// The repository root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The actor files the firmware embeds: `VEER_ACTOR_Q8` / `VEER_ACTOR_F32`, or
/// `data/point-mass.actor.{q8,veer}` (the firmware's build.rs uses the same rule).
pub fn actor_paths() -> (PathBuf, PathBuf) {
    let data = repo_root().join("data");
    let pick = |var: &str, name: &str| {
        std::env::var_os(var).map_or_else(|| data.join(name), PathBuf::from)
    };
    (
        pick("VEER_ACTOR_Q8", "point-mass.actor.q8"),
        pick("VEER_ACTOR_F32", "point-mass.actor.veer"),
    )
}

/// Stand-in point-mass actors (20 → 128 → 128 → 2, random weights from `seed`): the bytes of a
/// `VEERQACT` and a `VEERACTR` file. Not trained: only for exercising the firmware.
pub fn standin_actors(seed: u64) -> (Vec<u8>, Vec<u8>) {
    let widths = [20u16, 128, 128, 2];
    (
        veer_testkit::actors::int8_actor(&widths, seed),
        veer_testkit::actors::f32_actor(&widths, seed),
    )
}
