//! Episode rules (SPEC §6) and the baseline box (SPEC §7).

use core::f32::consts::PI;
use veer_core::baseline::{BoxEpisode, BoxRules};
use veer_core::dynamics::{Dynamics, PointMass};
use veer_core::episode::{Episode, Outcome};
use veer_core::obstacle::Obstacle;
use veer_core::preset::RiskProfile;
use veer_core::scenario::Scenario;
use veer_core::state::{Action, State};
use veer_core::Error;

fn agent() -> State {
    State::new(0.0, 0.0, 0.0, 1.5, 0.0, 0.0)
}

fn point_mass(profile: RiskProfile) -> PointMass {
    let mut m = PointMass::default();
    m.preset.profile = profile;
    m
}

#[test]
fn head_on_collision_ends_with_minus_one() {
    // Closing at 3 m/s from 30.15 m: distance 30.15 − 3t, below R_coll = 3 m (authors) first at
    // 9.1 s (2.85 m), below 2·R_coll = 6 m (paper-text) first at 8.1 s (5.85 m).
    for (profile, limit, when) in [
        (RiskProfile::Authors, 3.0, 9.1),
        (RiskProfile::PaperText, 6.0, 8.1),
    ] {
        let s = Scenario::new(agent(), &[Obstacle::new(30.15, 0.0, PI, 1.5).unwrap()]).unwrap();
        let mut e = Episode::new(point_mass(profile), &s);
        let mut last = None;
        while e.outcome().is_none() {
            last = Some(e.step(Action::ZERO).unwrap());
        }
        let t = last.unwrap();
        assert_eq!(t.outcome, Some(Outcome::Collision));
        assert_eq!(t.reward, -1.0);
        assert!((t.time - when).abs() < 1e-3, "{profile:?}: {}", t.time);
        assert!(t.min_distance < limit && t.min_distance > limit - 0.3);
        assert_eq!(e.step(Action::ZERO), Err(Error::EpisodeOver));
    }
}

#[test]
fn passing_ends_with_plus_one_when_every_distance_grows() {
    // Obstacle crossing ahead with an 8.3 m miss (closed-form CPA): distance falls, then grows → passed.
    let s = Scenario::new(
        agent(),
        &[
            Obstacle::new(15.0, -20.0, PI / 2.0, 1.0).unwrap(),
            Obstacle::new(-8.0, 0.0, PI, 0.5).unwrap(),
        ],
    )
    .unwrap();
    let mut e = Episode::new(PointMass::default(), &s);
    // The second obstacle recedes from the start; the first approaches: not passed at once.
    let first = e.step(Action::ZERO).unwrap();
    assert_eq!(first.outcome, None);
    assert_eq!(first.reward, 0.0);
    let mut t = first;
    while t.outcome.is_none() {
        t = e.step(Action::ZERO).unwrap();
    }
    assert_eq!(t.outcome, Some(Outcome::Passed));
    assert_eq!(t.reward, 1.0);
    assert!(t.outcome.unwrap().is_success() && t.outcome.unwrap().is_terminal());
}

#[test]
fn time_cap_truncates_at_four_t_lim() {
    // A stationary agent next to a stationary obstacle: no distance ever changes.
    let s = Scenario::new(
        State::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        &[Obstacle::new(10.0, 0.0, 0.0, 0.0).unwrap()],
    )
    .unwrap();
    let mut e = Episode::new(PointMass::default(), &s);
    let mut n = 0;
    let t = loop {
        n += 1;
        let t = e.step(Action::ZERO).unwrap();
        if t.outcome.is_some() {
            break t;
        }
    };
    assert_eq!(t.outcome, Some(Outcome::TimeCap));
    assert_eq!(t.reward, 0.0);
    assert!((t.time - 40.0).abs() < 1e-3);
    assert_eq!(n, 200); // 400 steps of 0.1 s, 2 per control period
    assert!(t.outcome.unwrap().is_success() && !t.outcome.unwrap().is_terminal());
}

#[test]
fn collision_inside_a_control_period_stops_at_that_step() {
    // After 0.1 s the agent is at 0.15 m: distance 0.05 m inside the collision distance.
    for (profile, at) in [(RiskProfile::Authors, 3.1), (RiskProfile::PaperText, 6.1)] {
        let s = Scenario::new(agent(), &[Obstacle::new(at, 0.0, PI, 0.0).unwrap()]).unwrap();
        let mut e = Episode::new(point_mass(profile), &s);
        let t = e.step(Action::ZERO).unwrap();
        assert_eq!(t.outcome, Some(Outcome::Collision), "{profile:?}");
        assert_eq!(e.steps(), 1);
    }
}

#[test]
fn box_wraps_obstacles_and_rewards_overlap() {
    let m = PointMass::default();
    let rules = BoxRules::default();
    // Obstacle 17.3 m behind, moving away at 2 m/s: after 0.2 s it would be at −17.7 m, beyond
    // the box's −17.5 m edge, so it re-enters 35 m further on, at +17.3 m.
    let o = Obstacle::new(-17.3, 0.0, PI, 2.0).unwrap();
    let mut e = BoxEpisode::new(m, rules, State::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), &[o]).unwrap();
    let t = e.step(Action::ZERO).unwrap();
    let x = e.obstacles()[0].x;
    assert!((x - 17.3).abs() < 1e-4, "{x}");
    assert_eq!(t.reward, 0.01);
    // An obstacle on top of the agent: −1 every step, and the episode goes on for 500 steps.
    let mut e = BoxEpisode::new(
        m,
        rules,
        State::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        &[Obstacle::new(1.0, 0.0, 0.0, 0.0).unwrap()],
    )
    .unwrap();
    let mut steps = 0;
    loop {
        let t = e.step(Action::ZERO).unwrap();
        steps += 1;
        assert!(t.overlapped && t.reward == -1.0);
        if t.truncated {
            break;
        }
    }
    assert_eq!(steps, 500);
    assert_eq!(e.step(Action::ZERO), Err(Error::EpisodeOver));
    // Too many obstacles for the box.
    let many = [o; 6];
    assert!(matches!(
        BoxEpisode::new(m, rules, agent(), &many),
        Err(Error::TooManyObstacles { given: 6 })
    ));
    assert_eq!(m.preset().sim_steps_per_action, 2);
}

#[test]
fn box_edge_is_spec_35_m_for_the_point_mass_and_scales_with_r_coll() {
    use veer_core::model::ModelKind;
    // SPEC §7: 35 m for the point mass (R_coll 3 m, SPEC §2); SPEC §2's R_coll 6 m and 300 m
    // give the robot 70 m and the ship 3.5 km, the same 35/3 edges per collision radius.
    let edge = |k: ModelKind| BoxRules::for_preset(&k.preset()).edge;
    assert_eq!(edge(ModelKind::PointMass), 35.0);
    assert_eq!(
        BoxRules::for_preset(&ModelKind::PointMass.preset()),
        BoxRules::default()
    );
    assert_eq!(edge(ModelKind::Robot), 70.0);
    assert_eq!(edge(ModelKind::Kvlcc2), 3500.0);
    for k in ModelKind::ALL {
        let r = BoxRules::for_preset(&k.preset());
        assert_eq!((r.obstacles, r.episode_actions), (5, 500), "{k}");
    }
}
