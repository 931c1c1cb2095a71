//! Test actors: veer-testkit's deterministic random networks at the point mass's shape.
#![allow(dead_code)]

/// The point mass's actor shape (observation 20 → 2 × 64 → 2).
pub const WIDTHS: [u16; 4] = [20, 64, 64, 2];

/// A VEERACTR file of that shape from `seed`.
pub fn f32_actor(seed: u64) -> Vec<u8> {
    veer_testkit::actors::f32_actor(&WIDTHS, seed)
}

/// A VEERQACT file of that shape from `seed`.
pub fn int8_actor(seed: u64) -> Vec<u8> {
    veer_testkit::actors::int8_actor(&WIDTHS, seed)
}
