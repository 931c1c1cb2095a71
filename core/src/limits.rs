//! Compile-time sizes shared across veer-core.
//!
//! A leaf: it imports nothing from the crate, so [`error`](crate::error) (which names the limit
//! in a message) and [`scenario`](crate::scenario) (which enforces it) both import it downward.
//! The public path is [`crate::scenario::MAX_OBSTACLES`], a re-export.

/// Most obstacles a scenario (and the observation) holds: N_max = 3.
pub const MAX_OBSTACLES: usize = 3;

/// Largest accepted magnitude of a position, velocity or yaw rate (SI units), for states,
/// obstacles and so scenarios: beyond it, squares in the CPA would leave f32's range. The public
/// path is [`crate::observation::MAX_INPUT`], a re-export.
pub const MAX_INPUT: f32 = 1e15;
