//! Property tests: bounds of the observation, range of CR, termination of episodes.

use proptest::prelude::*;
use veer_core::baseline::{BoxEpisode, BoxRules};
use veer_core::dynamics::{Bicycle, Dynamics, Kvlcc2, PointMass};
use veer_core::episode::Episode;
use veer_core::observation::{Observation, FEATURE_BOUND, MAX_INPUT, SLOTS, SLOT_LEN};
use veer_core::obstacle::Obstacle;
use veer_core::risk::{collision_risk, Grid};
use veer_core::scenario::Scenario;
use veer_core::state::{Action, State};
use veer_core::Error;

/// Any finite f32, with realistic magnitudes most of the time and extremes some of the time.
fn finite() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -100.0f32..100.0,
        1 => -1e4f32..1e4,
        1 => prop::num::f32::NORMAL | prop::num::f32::ZERO | prop::num::f32::SUBNORMAL,
        1 => Just(0.0f32),
    ]
}

fn state() -> impl Strategy<Value = State> {
    (finite(), finite(), finite(), finite(), finite(), finite())
        .prop_map(|(x, y, p, u, v, r)| State::new(x, y, p, u, v, r))
}

fn obstacle() -> impl Strategy<Value = Obstacle> {
    (finite(), finite(), finite(), finite()).prop_map(|(x, y, psi, s)| Obstacle {
        x,
        y,
        psi,
        speed: s.abs(),
    })
}

/// A scenario near the agent, as a generator would make it.
fn scenario(speed: f32, reach: f32) -> impl Strategy<Value = Scenario> {
    (
        0.0f32..speed,
        -0.1f32..0.1,
        prop::collection::vec(
            (-reach..reach, -reach..reach, 0.0f32..6.3, 0.0f32..speed),
            1..=3,
        ),
    )
        .prop_map(|(u, r, obs)| {
            let obs: Vec<Obstacle> = obs
                .into_iter()
                .map(|(x, y, psi, s)| Obstacle::new(x, y, psi, s).unwrap())
                .collect();
            Scenario::new(State::new(0.0, 0.0, 0.0, u, 0.0, r), &obs).unwrap()
        })
}

fn in_bounds(obs: &Observation) -> Result<(), TestCaseError> {
    let s = obs.as_slice();
    for &x in s {
        prop_assert!(x.is_finite() && x.abs() <= FEATURE_BOUND, "{s:?}");
    }
    let head = s.len() - SLOTS * SLOT_LEN;
    for slot in s[head..].chunks(SLOT_LEN) {
        prop_assert!(
            slot[0] >= 0.0 && slot[1] >= 0.0 && slot[4] >= 0.0,
            "{slot:?}"
        );
        prop_assert!(
            (-1.0..1.0).contains(&slot[2]) && (-1.0..1.0).contains(&slot[3]),
            "{slot:?}"
        );
        prop_assert!((0.0..=1.0).contains(&slot[5]), "{slot:?}");
        prop_assert!(slot[4] <= slot[0] + 1e-5, "DCPA above d: {slot:?}");
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn observation_is_finite_and_bounded(agent in state(), obstacles in prop::collection::vec(obstacle(), 0..6)) {
        for preset in [*PointMass::default().preset(), *Kvlcc2::default().preset()] {
            match Observation::build(&preset, &agent, &obstacles) {
                Ok(obs) => {
                    prop_assert_eq!(obs.len(), Observation::len_for(&preset));
                    in_bounds(&obs)?;
                }
                Err(Error::BeyondBound(_)) => {
                    let big = |x: f32| x.abs() > MAX_INPUT;
                    let a = agent;
                    prop_assert!(
                        big(a.pose.x) || big(a.pose.y) || big(a.twist.u) || big(a.twist.v) || big(a.twist.r)
                            || obstacles.iter().any(|o| big(o.x) || big(o.y) || big(o.speed))
                    );
                }
                Err(e) => prop_assert!(false, "unexpected {e:?}"),
            }
        }
    }

    #[test]
    fn observation_rejects_non_finite(x in -100f32..100.0, u in -3f32..3.0, o in obstacle(), which in 0usize..5) {
        let agent = State::new(x, -x, 0.3, u, 0.0, 0.1);
        let mut o = o;
        match which {
            0 => o.x = f32::NAN,
            1 => o.y = f32::INFINITY,
            2 => o.psi = f32::NEG_INFINITY,
            3 => o.speed = f32::NAN,
            _ => {
                let bad = State::new(f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0);
                prop_assert!(matches!(Observation::build(PointMass::default().preset(), &bad, &[o]), Err(Error::NonFinite(_))));
                return Ok(());
            }
        }
        prop_assert!(matches!(Observation::build(PointMass::default().preset(), &agent, &[o]), Err(Error::NonFinite(_))));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn risk_is_a_fraction_of_the_grid(s in scenario(2.0, 40.0), n_u in 1u16..12, n_r in 1u16..12) {
        let grid = Grid::new(n_u, n_r).unwrap();
        let r = collision_risk(&PointMass::default(), &s, &grid);
        prop_assert_eq!(r.cells, u32::from(n_u) * u32::from(n_r));
        prop_assert!(r.hits <= r.cells);
        let f = r.fraction();
        prop_assert!((0.0..=1.0).contains(&f));
        prop_assert!((f * r.cells as f32 - r.hits as f32).abs() < 1e-3);
        // The robot too.
        let r = collision_risk(&Bicycle::default(), &s, &grid);
        prop_assert!(r.hits <= r.cells);
    }

    #[test]
    fn every_episode_terminates(s in scenario(2.0, 40.0), actions in prop::collection::vec((-1.5f32..1.5, -1.5f32..1.5), 1..64)) {
        let m = PointMass::default();
        let cap = m.preset().time_cap_steps().div_ceil(m.preset().sim_steps_per_action);
        let mut e = Episode::new(m, &s);
        let mut n = 0u32;
        while e.outcome().is_none() {
            let (au, ar) = actions[n as usize % actions.len()];
            let t = e.step(Action::new(au, ar).unwrap()).unwrap();
            in_bounds(&t.observation)?;
            prop_assert!(t.min_distance <= e.min_distance() + 1e-6);
            n += 1;
            prop_assert!(n <= cap, "episode ran past the time cap");
        }
        // The box ends too, after exactly its length.
        let mut b = BoxEpisode::new(m, BoxRules::default(), *s.agent(), s.obstacles()).unwrap();
        let mut steps = 0;
        while !b.step(Action::ZERO).unwrap().truncated {
            steps += 1;
        }
        prop_assert_eq!(steps + 1, BoxRules::default().episode_actions);
    }
}
