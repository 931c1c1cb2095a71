//! `Controller::command` (own state and measured obstacles → physical command) with the shipped
//! point-mass actor, on arbitrary states: an error or a finite command, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use veer_core::controller::Controller;
use veer_core::dynamics::PointMass;
use veer_core::policy::actor::Actor;

#[path = "common.rs"]
mod common;

static ACTOR: &[u8] = include_bytes!("../../data/point-mass.actor.veer");

fuzz_target!(|data: &[u8]| {
    let mut b = common::Bytes(data);
    let actor = Actor::from_bytes(ACTOR).expect("the shipped actor");
    let c = Controller::new(actor, PointMass::default()).expect("a point-mass actor");
    let own = b.state();
    let obstacles = b.obstacles(5);
    if let Ok(a) = c.action(&own, &obstacles) {
        assert!(a.au().abs() <= 1.0 && a.ar().abs() <= 1.0);
    }
    let _ = c.command(&own, &obstacles);
});
