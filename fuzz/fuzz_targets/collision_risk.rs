//! The collision-risk metric on arbitrary scenarios (validated by `Scenario::new`) and grids up
//! to 11 × 11: hits never exceed the grid's cells, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use veer_core::dynamics::{Bicycle, Kvlcc2, PointMass};
use veer_core::obstacle::Obstacle;
use veer_core::risk::{collision_risk, Grid};
use veer_core::scenario::Scenario;
use veer_core::state::State;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let mut b = common::Bytes(data);
    let model = b.u8() % 3;
    let grid = Grid::new(u16::from(b.u8() % 11 + 1), u16::from(b.u8() % 11 + 1)).expect("1..=11");
    let agent = State::new(b.f32(), b.f32(), b.f32(), b.f32(), b.f32(), b.f32());
    let n = usize::from(b.u8() % 5);
    let obstacles: Vec<Obstacle> = (0..n)
        .map(|_| Obstacle {
            x: b.f32(),
            y: b.f32(),
            psi: b.f32(),
            speed: b.f32(),
        })
        .collect();
    let Ok(s) = Scenario::new(agent, &obstacles) else {
        return;
    };
    let risk = match model {
        0 => collision_risk(&PointMass::default(), &s, &grid),
        1 => collision_risk(&Bicycle::default(), &s, &grid),
        _ => collision_risk(&Kvlcc2::default(), &s, &grid),
    };
    assert!(risk.hits <= grid.cells());
});
