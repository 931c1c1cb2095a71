//! Compile-time sizes shared across veer-core.
//!
//! A leaf: it imports nothing from the crate, so [`error`](crate::error) (which names the limit
//! in a message) and [`scenario`](crate::scenario) (which enforces it) both import it downward.
//! The public path is [`crate::scenario::MAX_OBSTACLES`], a re-export.

/// Most obstacles a scenario (and the observation) holds: N_max = 3.
pub const MAX_OBSTACLES: usize = 3;
