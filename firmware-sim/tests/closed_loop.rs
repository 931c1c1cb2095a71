//! The closed loop: determinism, σ = 0 equals the noiseless loop and veer-train's evaluation,
//! the Gaussian sampler's moments, dropout holding, actuator limits.

mod common;

use veer_core::controller::Controller;
use veer_core::dynamics::{Dynamics, PointMass};
use veer_core::obstacle::Obstacle;
use veer_core::policy::actor::Actor;
use veer_sim::closed_loop::{self, AnyActor, RunResult};
use veer_sim::rng::Normal;
use veer_sim::run::{self, ActorFile, NoiseKind, ScenarioSet, TraceFormat};
use veer_sim::sensor::{NoiseError, Sensor, SensorNoise};

/// The shipped validation set's first `n` scenarios.
fn scenarios(n: usize) -> ScenarioSet {
    let mut set = run::embedded_set().expect("data/point-mass.val parses");
    set.truncate(n);
    set
}

fn actor_file(bytes: Vec<u8>) -> ActorFile {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("actor.bin");
    std::fs::write(&path, bytes).expect("write actor");
    ActorFile::read(&path).expect("actor parses")
}

fn trace_of(actor: &ActorFile, set: &ScenarioSet, noise: &SensorNoise, seed: u64) -> String {
    let (_, t) = run::run_set(actor, set, noise, seed, Some(TraceFormat::Csv)).expect("runs");
    t.concat()
}

#[test]
fn same_seed_same_bytes_and_seeds_differ_under_noise() {
    let set = scenarios(24);
    for (bytes, int8) in [(common::f32_actor(3), false), (common::int8_actor(3), true)] {
        let actor = actor_file(bytes);
        let p = set.preset();
        for (kind, v) in [
            (NoiseKind::Multiplicative, 0.1),
            (NoiseKind::Additive, 0.05),
            (NoiseKind::Dropout, 0.5),
        ] {
            let noise = kind.noise(&p, v).unwrap();
            let a = trace_of(&actor, &set, &noise, 7);
            let b = trace_of(&actor, &set, &noise, 7);
            assert_eq!(a, b, "{kind:?}: same seed, different bytes");
            // The random int8 net saturates (a constant action), so multiplicative noise, which
            // only reaches the policy, cannot show in its trace; the other models show in the
            // measured columns.
            if !(int8 && kind == NoiseKind::Multiplicative) {
                let c = trace_of(&actor, &set, &noise, 8);
                assert_ne!(a, c, "{kind:?}: seeds 7 and 8 gave the same trace");
            }
        }
    }
}

#[test]
fn a_scenario_reproduces_alone() {
    // Scenario i draws from stream (seed, i): alone it gives the same bits as in the batch.
    let set = scenarios(10);
    let actor = actor_file(common::f32_actor(5));
    let noise = SensorNoise::multiplicative(0.2).unwrap();
    let (batch, _) = run::run_set(&actor, &set, &noise, 11, None).unwrap();
    let c = Controller::new(actor.actor(), PointMass::default()).unwrap();
    for i in [0usize, 4, 9] {
        let alone = closed_loop::run_quiet(&c, &set.scenarios()[i], &noise, 11, i as u64).unwrap();
        assert_eq!(alone, batch[i]);
    }
}

#[test]
fn zero_noise_is_the_noiseless_loop_and_a_direct_episode_loop() {
    let set = scenarios(60);
    let bytes = common::f32_actor(9);
    let actor = actor_file(bytes.clone());
    let p = set.preset();
    let (clean, clean_trace) =
        run::run_set(&actor, &set, &SensorNoise::NONE, 1, Some(TraceFormat::Csv)).unwrap();
    for kind in NoiseKind::ALL {
        let noise = kind.noise(&p, 0.0).unwrap();
        for seed in [1, 2] {
            let (r, t) = run::run_set(&actor, &set, &noise, seed, Some(TraceFormat::Csv)).unwrap();
            assert_eq!(r, clean, "{kind:?} at 0");
            assert_eq!(t, clean_trace, "{kind:?} at 0: trace");
        }
    }
    // A second loop, written here: veer-core's Episode and its own observation, the f32 forward
    // pass, no Controller and no sensor (what veer-train's evaluator did before it became this
    // closed loop).
    let policy = Actor::from_bytes(&bytes).unwrap();
    let direct = |scenario: &veer_core::scenario::Scenario| {
        let mut episode = veer_core::episode::Episode::new(PointMass::default(), scenario);
        let mut obs = episode.observation().unwrap();
        loop {
            let mut y = [0.0f32; 2];
            policy.forward(obs.as_slice(), &mut y).unwrap();
            let step = episode
                .step(veer_core::state::Action::new(y[0], y[1]).unwrap())
                .unwrap();
            obs = step.observation;
            if let Some(outcome) = step.outcome {
                return (outcome, step.min_distance, step.time);
            }
        }
    };
    let mut outcomes = [0usize; 2];
    for (scenario, mine) in set.scenarios().iter().zip(&clean) {
        let theirs = direct(scenario);
        assert_eq!(
            (theirs.0, theirs.1.to_bits(), theirs.2.to_bits()),
            (
                mine.outcome,
                mine.min_distance.to_bits(),
                mine.time.to_bits()
            )
        );
        outcomes[usize::from(mine.outcome.is_success())] += 1;
    }
    // The comparison covers both kinds of ending.
    assert!(outcomes.iter().all(|&n| n > 0), "{outcomes:?}");
}

#[test]
fn box_muller_has_mean_zero_and_unit_variance() {
    let mut n = Normal::new(42, 0);
    let count = 200_000;
    let (mut s1, mut s2, mut within1) = (0.0f64, 0.0f64, 0usize);
    for _ in 0..count {
        let z = n.standard();
        assert!(z.is_finite() && z.abs() < 9.0);
        s1 += z;
        s2 += z * z;
        within1 += usize::from(z.abs() < 1.0);
    }
    let mean = s1 / count as f64;
    let var = s2 / count as f64 - mean * mean;
    // Standard errors: 0.0022 (mean), 0.0032 (variance), 0.001 (share): tolerances ≈ 5 SE.
    assert!(mean.abs() < 0.012, "mean {mean}");
    assert!((var - 1.0).abs() < 0.016, "variance {var}");
    let share = within1 as f64 / count as f64;
    assert!((share - 0.682_689).abs() < 0.005, "P(|z| < 1) = {share}");
    // N(mean, σ) scales and shifts.
    let mut m = Normal::new(42, 1);
    let xs: Vec<f32> = (0..50_000).map(|_| m.gaussian(1.0, 0.2)).collect();
    let mu = xs.iter().map(|&x| f64::from(x)).sum::<f64>() / xs.len() as f64;
    let sd =
        (xs.iter().map(|&x| (f64::from(x) - mu).powi(2)).sum::<f64>() / xs.len() as f64).sqrt();
    assert!(
        (mu - 1.0).abs() < 0.005 && (sd - 0.2).abs() < 0.004,
        "{mu} {sd}"
    );
}

#[test]
fn streams_are_reproducible_and_independent() {
    let a: Vec<f64> = {
        let mut n = Normal::new(5, 3);
        (0..8).map(|_| n.standard()).collect()
    };
    let mut n = Normal::new(5, 3);
    let b: Vec<f64> = (0..8).map(|_| n.standard()).collect();
    assert_eq!(a, b);
    assert_ne!(Normal::new(5, 4).standard(), a[0]);
    assert_ne!(Normal::new(6, 3).standard(), a[0]);
}

#[test]
fn dropout_p1_holds_the_first_measurement() {
    let o = Obstacle::new(10.0, 2.0, 3.0, 1.5).unwrap();
    let mut sensor = Sensor::new(SensorNoise::dropout(1.0).unwrap(), 0, 0);
    let first = sensor.measure(&[o]);
    assert_eq!(first.as_slice(), &[o]);
    for k in 1..50 {
        let m = sensor.measure(&[o.advanced(k as f32 * 0.2)]);
        assert_eq!(m.as_slice(), &[o], "period {k}");
    }
    // In the loop: the controller sees the t = 0 obstacles for the whole episode.
    let set = scenarios(5);
    let actor = actor_file(common::f32_actor(2));
    let c = Controller::new(actor.actor(), PointMass::default()).unwrap();
    let noise = SensorNoise::dropout(1.0).unwrap();
    for (i, s) in set.scenarios().iter().enumerate() {
        let mut steps = 0;
        closed_loop::run(&c, s, &noise, 3, i as u64, |st| {
            if st.action.is_some() {
                assert_eq!(st.measured, s.obstacles());
                steps += 1;
            }
        })
        .unwrap();
        assert!(steps > 1);
    }
    // p = 0.5 drops some, not all.
    let mut sensor = Sensor::new(SensorNoise::dropout(0.5).unwrap(), 0, 0);
    let mut held = 0;
    for k in 0..400 {
        let truth = o.advanced(k as f32);
        held += usize::from(sensor.measure(&[truth])[0] != truth);
    }
    assert!((150..250).contains(&held), "{held} of 399 dropped");
}

#[test]
fn additive_noise_has_the_documented_sigma() {
    let o = Obstacle::new(10.0, -4.0, 0.7, 1.2).unwrap();
    let noise = SensorNoise {
        additive_pos: 0.5,
        additive_vel: 0.1,
        ..SensorNoise::NONE
    };
    let mut sensor = Sensor::new(noise.validated().unwrap(), 9, 0);
    let (vx0, vy0) = o.velocity();
    let n = 20_000;
    let (mut sx, mut sxx, mut svx) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..n {
        let m = sensor.measure(&[o])[0];
        let dx = f64::from(m.x - o.x);
        sx += dx;
        sxx += dx * dx;
        let (vx, _) = m.velocity();
        svx += f64::from(vx - vx0).powi(2);
        let _ = vy0;
    }
    let sd = (sxx / n as f64 - (sx / n as f64).powi(2)).sqrt();
    assert!((sd - 0.5).abs() < 0.02, "position sd {sd}");
    let sdv = (svx / n as f64).sqrt();
    assert!((sdv - 0.1).abs() < 0.005, "velocity sd {sdv}");
    // The dimensionless CLI σ is in units of d_scale and u_scale.
    let p = PointMass::default().preset;
    let s = SensorNoise::additive_scaled(&p, 0.1).unwrap();
    assert_eq!((s.additive_pos, s.additive_vel), (0.1 * 15.0, 0.1 * 1.5));
}

#[test]
fn parameters_out_of_range_are_errors() {
    let p = PointMass::default().preset;
    assert_eq!(
        SensorNoise::multiplicative(1.5),
        Err(NoiseError::Multiplicative(1.5))
    );
    assert!(SensorNoise::multiplicative(-0.1).is_err());
    assert!(SensorNoise::multiplicative(f32::NAN).is_err());
    assert!(SensorNoise::additive_scaled(&p, 2.0).is_err());
    assert!(SensorNoise::dropout(1.01).is_err());
    assert!(SensorNoise::dropout(1.0).is_ok());
    assert!(run::parse_grid("0:0.3:0.05").unwrap().len() == 7);
    assert_eq!(run::parse_grid("0:0.3:0.05").unwrap()[6], 0.3);
    assert!(run::parse_grid("0:2:0.5").is_err());
    assert!(run::parse_grid("0.3:0:0.1").is_err());
    assert!(run::parse_grid("0:0.3:0").is_err());
    assert!(run::parse_grid("x").is_err());
}

#[test]
fn commands_stay_within_the_actuator_limits() {
    // A policy that always asks for far more than the actuators give: the command saturates.
    struct Greedy;
    impl veer_core::policy::Policy for Greedy {
        fn input_len(&self) -> usize {
            20
        }
        fn act(&self, _: &[f32]) -> Result<veer_core::state::Action, veer_core::Error> {
            veer_core::state::Action::new(f32::INFINITY, -50.0)
        }
    }
    let c = Controller::new(Greedy, PointMass::default()).unwrap();
    let set = scenarios(1);
    let s = &set.scenarios()[0];
    let mut seen = 0;
    let r: RunResult = closed_loop::run(&c, s, &SensorNoise::NONE, 0, 0, |st| {
        if let Some(a) = st.action {
            assert_eq!((a.au(), a.ar()), (1.0, -1.0));
            let cmd = c.model().input(a);
            assert_eq!((cmd.tau_u, cmd.tau_r), (1.0, -1.0));
            seen += 1;
        }
    })
    .unwrap();
    assert_eq!(seen, r.actions_taken);
}

#[test]
fn both_actor_formats_run_through_any_actor() {
    let set = scenarios(4);
    for (bytes, kind) in [
        (common::f32_actor(1), "f32"),
        (common::int8_actor(1), "int8"),
    ] {
        let a = AnyActor::from_bytes(&bytes).unwrap();
        assert_eq!((a.kind(), a.model()), (kind, "point-mass"));
        let (r, _) = run::run_set(&actor_file(bytes), &set, &SensorNoise::NONE, 0, None).unwrap();
        assert_eq!(r.len(), 4);
    }
    assert_eq!(
        AnyActor::from_bytes(b"NOTANACTORFILE"),
        Err(veer_core::Error::BadMagic)
    );
}
