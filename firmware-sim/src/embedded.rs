//! The data shipped with the crate, embedded at build time (`include_bytes!`), so that
//! `cargo run --release -p veer-sim` with no arguments works from a fresh clone and the firmware
//! can link the same bytes.
//!
//! - [`VALIDATION`]: `data/point-mass.val`, the point mass's fixed validation set (VEERSCEN).
//! - [`ACTOR`]: `data/point-mass.actor.q8` (the int8 actor, VEERQACT) if the checkout has it,
//!   else `data/point-mass.actor.veer` (f32, VEERACTR), else `None`. The build script picks it.

/// The point mass's validation set, `data/point-mass.val`.
pub const VALIDATION: &[u8] = include_bytes!("../../data/point-mass.val");

/// The embedded actor: (file name, bytes), if the checkout had one at build time.
#[cfg(veer_embedded_actor = "q8")]
pub const ACTOR: Option<(&str, &[u8])> = Some((
    "data/point-mass.actor.q8",
    include_bytes!("../../data/point-mass.actor.q8"),
));

/// The embedded actor: (file name, bytes), if the checkout had one at build time.
#[cfg(veer_embedded_actor = "f32")]
pub const ACTOR: Option<(&str, &[u8])> = Some((
    "data/point-mass.actor.veer",
    include_bytes!("../../data/point-mass.actor.veer"),
));

/// The embedded actor: (file name, bytes), if the checkout had one at build time.
#[cfg(not(any(veer_embedded_actor = "q8", veer_embedded_actor = "f32")))]
pub const ACTOR: Option<(&str, &[u8])> = None;
