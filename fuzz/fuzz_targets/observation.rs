//! The observation vector on arbitrary agent and obstacle states, finite or not: an error or
//! features within ±FEATURE_BOUND, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use veer_core::dynamics::{Bicycle, Dynamics, Kvlcc2, PointMass};
use veer_core::observation::{Observation, FEATURE_BOUND};

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let mut b = common::Bytes(data);
    let preset = match b.u8() % 3 {
        0 => *PointMass::default().preset(),
        1 => *Bicycle::default().preset(),
        _ => *Kvlcc2::default().preset(),
    };
    let agent = b.state();
    let obstacles = b.obstacles(5);
    if let Ok(o) = Observation::build(&preset, &agent, &obstacles) {
        assert!(o
            .as_slice()
            .iter()
            .all(|v| v.is_finite() && v.abs() <= FEATURE_BOUND));
    }
});
