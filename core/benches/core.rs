//! Criterion benchmarks of veer-core's hot paths.
//!
//! `cargo bench -p veer-core --bench core`. Figures and the machine they came from: docs/benchmarks.md.

use core::f32::consts::PI;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use veer_core::dynamics::{Bicycle, Dynamics, Kvlcc2, PointMass};
use veer_core::observation::Observation;
use veer_core::obstacle::Obstacle;
use veer_core::preset::RiskProfile;
use veer_core::risk::{collision_risk, Grid};
use veer_core::scenario::Scenario;
use veer_core::state::{Action, State};

/// A 3-obstacle point-mass scenario of middling risk: 68 of 121 grid actions collide under
/// `paper-text`.
fn three_obstacles() -> Scenario {
    Scenario::new(
        State::new(0.0, 0.0, 0.0, 1.5, 0.0, 0.02),
        &[
            Obstacle::new(2.0, 14.0, -1.3, 0.9).unwrap(),
            Obstacle::new(24.0, 9.0, PI, 1.0).unwrap(),
            Obstacle::new(9.0, -19.0, 1.7, 1.5).unwrap(),
        ],
    )
    .unwrap()
}

fn step<D: Dynamics>(c: &mut Criterion, name: &str, m: D, s: State) {
    let input = m.input(Action::new(0.4, -0.7).unwrap());
    c.bench_function(&format!("step/{name}"), |b| {
        b.iter(|| m.step(black_box(&s), black_box(&input)))
    });
}

fn benches(c: &mut Criterion) {
    step(
        c,
        "point-mass",
        PointMass::default(),
        State::new(0.0, 0.0, 0.3, 1.5, 0.0, 0.05),
    );
    step(
        c,
        "robot",
        Bicycle::default(),
        State::new(0.0, 0.0, 0.3, 3.0, 0.0, 0.0),
    );
    step(
        c,
        "kvlcc2",
        Kvlcc2::default(),
        State::new(0.0, 0.0, 0.3, 7.0, -0.1, 1e-3),
    );

    let s = three_obstacles();
    let pm = PointMass::default();
    let agent = State::new(0.5, 0.2, 0.1, 1.4, 0.0, 0.03);
    c.bench_function("observation/3-obstacles", |b| {
        b.iter(|| Observation::build(pm.preset(), black_box(&agent), black_box(s.obstacles())))
    });
    let grid = Grid::default();
    // Worst case: nothing is ever hit, and every obstacle keeps approaching for the whole 30 s,
    // so no roll-out stops early under either profile.
    let far = Scenario::new(
        *s.agent(),
        &[
            Obstacle::new(200.0, 1.0, PI, 1.2).unwrap(),
            Obstacle::new(9.0, -212.0, 1.7, 1.5).unwrap(),
            Obstacle::new(4.0, 210.0, -1.3, 0.9).unwrap(),
        ],
    )
    .unwrap();
    // Both profiles side by side: `authors` (R_coll, up to 300 steps with early stops) and
    // `paper-text` (2·R_coll, 100 steps).
    for profile in RiskProfile::ALL {
        let mut pm = PointMass::default();
        pm.preset.profile = profile;
        let name = profile.name();
        println!(
            "bench scenario ({name}): {} of 121 grid actions collide",
            collision_risk(&pm, &s, &grid).hits
        );
        c.bench_function(&format!("risk/{name}/point-mass-3-obstacles"), |b| {
            b.iter(|| collision_risk(&pm, black_box(&s), &grid))
        });
        assert_eq!(collision_risk(&pm, &far, &grid).hits, 0);
        c.bench_function(&format!("risk/{name}/point-mass-3-obstacles-cr0"), |b| {
            b.iter(|| collision_risk(&pm, black_box(&far), &grid))
        });
        let mut robot = Bicycle::default();
        robot.preset.profile = profile;
        c.bench_function(&format!("risk/{name}/robot-3-obstacles"), |b| {
            b.iter(|| collision_risk(&robot, black_box(&s), &grid))
        });
    }
}

/// A 3-obstacle KVLCC2 scenario (the ship's own `authors` profile): the tanker at 7 m/s, a
/// head-on, a crossing and an overtaken obstacle, all within the 840 s horizon.
fn ship_three_obstacles() -> Scenario {
    Scenario::new(
        State::new(0.0, 0.0, 0.0, 7.0, 0.0, 1e-3),
        &[
            Obstacle::new(6500.0, 300.0, PI, 4.0).unwrap(),
            Obstacle::new(3000.0, -3500.0, 0.5 * PI, 5.0).unwrap(),
            Obstacle::new(1500.0, 600.0, 0.2, 2.0).unwrap(),
        ],
    )
    .unwrap()
}

fn ship_risk(c: &mut Criterion) {
    let ship = Kvlcc2::default();
    let s = ship_three_obstacles();
    let grid = Grid::default();
    println!(
        "ship bench scenario ({}): {} of 121 grid actions collide",
        ship.preset.profile.name(),
        collision_risk(&ship, &s, &grid).hits
    );
    c.bench_function("risk/authors/kvlcc2-3-obstacles", |b| {
        b.iter(|| collision_risk(&ship, black_box(&s), &grid))
    });
}

criterion_group!(core_benches, benches, ship_risk);
criterion_main!(core_benches);
