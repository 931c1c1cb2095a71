//! The collision-risk metric on arbitrary scenarios (validated by `Scenario::new`) and grids up
//! to 11 × 11: hits never exceed the grid's cells, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use veer_core::dynamics::{Bicycle, Kvlcc2, PointMass};
use veer_core::risk::{collision_risk, Grid};
use veer_core::scenario::Scenario;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let mut b = common::Bytes(data);
    let model = b.u8() % 3;
    let grid = Grid::new(u16::from(b.u8() % 11 + 1), u16::from(b.u8() % 11 + 1)).expect("1..=11");
    let agent = b.state();
    let obstacles = b.obstacles(4);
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
