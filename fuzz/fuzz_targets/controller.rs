//! `Controller::command` (own state and measured obstacles → physical command) with the shipped
//! point-mass actor, on arbitrary states: an error or a finite command, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use veer_core::controller::Controller;
use veer_core::dynamics::PointMass;
use veer_core::obstacle::Obstacle;
use veer_core::policy::actor::Actor;
use veer_core::state::State;

#[path = "common.rs"]
mod common;

static ACTOR: &[u8] = include_bytes!("../../data/point-mass.actor.veer");

fuzz_target!(|data: &[u8]| {
    let mut b = common::Bytes(data);
    let actor = Actor::from_bytes(ACTOR).expect("the shipped actor");
    let c = Controller::new(actor, PointMass::default()).expect("a point-mass actor");
    let own = State::new(b.f32(), b.f32(), b.f32(), b.f32(), b.f32(), b.f32());
    let n = usize::from(b.u8() % 6);
    let obstacles: Vec<Obstacle> = (0..n)
        .map(|_| Obstacle {
            x: b.f32(),
            y: b.f32(),
            psi: b.f32(),
            speed: b.f32(),
        })
        .collect();
    if let Ok(a) = c.action(&own, &obstacles) {
        assert!(a.au().abs() <= 1.0 && a.ar().abs() <= 1.0);
    }
    let _ = c.command(&own, &obstacles);
});
