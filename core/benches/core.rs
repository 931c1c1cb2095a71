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
    let pool = ship_pool_sample();
    println!(
        "ship pool sample: 16 scenarios, {} grid actions collide",
        pool.iter()
            .map(|s| collision_risk(&ship, s, &grid).hits)
            .sum::<u32>()
    );
    c.bench_function("risk/authors/kvlcc2-pool-16", |b| {
        b.iter(|| {
            black_box(&pool)
                .iter()
                .map(|s| collision_risk(&ship, s, &grid).hits)
                .sum::<u32>()
        })
    });
}

/// The first 16 three-obstacle scenarios of `veer-train pool build --model kvlcc2 --seed 5`
/// (placements by the `authors` profile; the comments give each record's index and CR hits):
/// what a pool build computes, where the roll-outs end at very different times, unlike the
/// hand-made scenario above whose roll-outs mostly run to the horizon.
fn ship_pool_sample() -> Vec<Scenario> {
    #[rustfmt::skip]
    let rows: [([f32; 6], [[f32; 4]; 3]); 16] = [
        ([0.0, 0.0, 0.0, 4.804999, 0.0, 0.0017214444], [[4217.8877, -9417.84, 1.9829303, 8.516327], [-1624.9263, -2567.039, 0.9312306, 8.333999], [-572.58203, -5631.8906, 1.2598196, 5.2013483]]), // record 0, 18 hits
        ([0.0, 0.0, 0.0, 7.10821, 0.0, -0.00062327436], [[-918.12354, 1119.1548, 5.782114, 8.932561], [-3081.5, 3841.757, 5.7846313, 4.8537493], [4445.8174, 8723.82, 4.1626534, 8.645878]]), // record 3, 27 hits
        ([0.0, 0.0, 0.0, 7.420075, 0.0, 0.003773441], [[-2269.4714, 586.256, 0.49751863, 4.805537], [8359.32, 893.6262, 2.9449396, 7.73556], [-4885.094, 3839.3887, 5.9252706, 6.112502]]), // record 4, 15 hits
        ([0.0, 0.0, 0.0, 5.183283, 0.0, -0.0039513703], [[729.49994, -2422.778, 1.5673517, 3.0661924], [8919.872, -137.656, 2.8904397, 5.3923], [1553.9026, -6230.5044, 1.8721242, 7.1931615]]), // record 11, 21 hits
        ([0.0, 0.0, 0.0, 5.0771923, 0.0, 0.0018825891], [[-5283.1504, 86.37909, 6.0831265, 6.412855], [-2598.0576, 4149.82, 5.3241863, 6.210699], [4615.4707, 885.7557, 3.5606222, 1.738072]]), // record 12, 24 hits
        ([0.0, 0.0, 0.0, 7.1184044, 0.0, -0.0027257735], [[5943.787, -4259.298, 2.4015489, 9.370876], [2606.0376, -1417.7104, 1.6919311, 4.556073], [8096.8535, 4266.529, 3.4845848, 6.1296144]]), // record 14, 25 hits
        ([0.0, 0.0, 0.0, 5.009238, 0.0, -0.0018852704], [[-3283.865, -4805.1763, 1.0646029, 7.6220355], [-1836.8804, -4121.1514, 0.49974447, 5.4895277], [8046.4346, 1876.7485, 4.0295568, 6.8633423]]), // record 18, 10 hits
        ([0.0, 0.0, 0.0, 5.304415, 0.0, 0.0036332458], [[-5464.85, 3489.629, 5.8082457, 6.958248], [6681.4375, 1221.5531, 3.599008, 7.1578727], [-1514.0914, -30.743164, 5.5763464, 2.438787]]), // record 22, 15 hits
        ([0.0, 0.0, 0.0, 4.9125004, 0.0, 0.0011926969], [[-3039.3508, -4392.153, 1.055691, 8.509656], [8023.25, -2205.2668, 3.048685, 5.509074], [-174.55725, -6471.8447, 1.1604092, 6.625693]]), // record 26, 21 hits
        ([0.0, 0.0, 0.0, 7.723107, 0.0, 0.003972915], [[-2782.6807, -5122.19, 0.9842657, 7.756087], [-5841.3086, -6144.97, 0.7323053, 10.63746], [6792.903, -3068.128, 2.8295033, 8.09989]]), // record 33, 20 hits
        ([0.0, 0.0, 0.0, 6.2435794, 0.0, 9.253065e-5], [[5703.0356, -3031.6206, 2.7224176, 7.261796], [-6621.419, 3535.8376, 5.944343, 7.826879], [3362.0881, 2598.4902, 3.3841255, 3.228108]]), // record 35, 21 hits
        ([0.0, 0.0, 0.0, 5.0397024, 0.0, 0.000940708], [[-118.96045, -3016.8992, 1.3328726, 6.0376186], [7280.705, 75.92383, 2.8624845, 6.7046423], [2899.833, 1892.6329, 0.6711607, 2.4802995]]), // record 36, 17 hits
        ([0.0, 0.0, 0.0, 4.6697583, 0.0, 0.0012304621], [[8262.425, 6120.2334, 3.521771, 7.2141886], [2994.3533, -1736.9214, 1.5807109, 3.5845795], [7870.0957, -2152.1626, 2.4255857, 8.005206]]), // record 44, 8 hits
        ([0.0, 0.0, 0.0, 7.9523425, 0.0, -0.0037460516], [[1277.02, 1503.2416, 4.3528996, 3.5645435], [2597.1492, -4306.48, 2.2483547, 4.4236546], [-5046.7695, -1645.7485, 6.236225, 7.2458115]]), // record 45, 23 hits
        ([0.0, 0.0, 0.0, 4.1582613, 0.0, 0.00068754354], [[-2969.6267, -4801.8154, 0.7682099, 9.633024], [-5318.9546, -4348.082, 0.8373329, 9.428474], [546.5415, -2315.0347, 1.0615573, 5.8975053]]), // record 46, 62 hits
        ([0.0, 0.0, 0.0, 5.321066, 0.0, 0.0004172858], [[-39.502014, -580.2319, 4.2403307, 0.43594503], [163.35449, -376.8274, 1.3792092, 4.1357074], [-2710.7637, 5616.202, 5.7646947, 8.564831]]), // record 50, 121 hits
    ];
    rows.iter()
        .map(|([x, y, psi, u, v, r], obstacles)| {
            let obstacles =
                obstacles.map(|[x, y, psi, speed]| Obstacle::new(x, y, psi, speed).unwrap());
            Scenario::new(State::new(*x, *y, *psi, *u, *v, *r), &obstacles).unwrap()
        })
        .collect()
}

criterion_group!(core_benches, benches, ship_risk);
criterion_main!(core_benches);
