//! The observation vector on arbitrary agent and obstacle states, finite or not: an error or
//! features within ±FEATURE_BOUND, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use veer_core::dynamics::{Bicycle, Dynamics, Kvlcc2, PointMass};
use veer_core::observation::{Observation, FEATURE_BOUND};
use veer_core::obstacle::Obstacle;
use veer_core::state::State;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let mut b = common::Bytes(data);
    let preset = match b.u8() % 3 {
        0 => *PointMass::default().preset(),
        1 => *Bicycle::default().preset(),
        _ => *Kvlcc2::default().preset(),
    };
    let agent = State::new(b.f32(), b.f32(), b.f32(), b.f32(), b.f32(), b.f32());
    let n = usize::from(b.u8() % 6);
    let obstacles: Vec<Obstacle> = (0..n)
        .map(|_| Obstacle {
            x: b.f32(),
            y: b.f32(),
            psi: b.f32(),
            speed: b.f32(),
        })
        .collect();
    if let Ok(o) = Observation::build(&preset, &agent, &obstacles) {
        assert!(o
            .as_slice()
            .iter()
            .all(|v| v.is_finite() && v.abs() <= FEATURE_BOUND));
    }
});
