//! Collision risk: limits, symmetry and monotonicity.

use core::f32::consts::PI;
use veer_core::dynamics::{Bicycle, PointMass};
use veer_core::obstacle::Obstacle;
use veer_core::preset::RiskProfile;
use veer_core::risk::{assess, collision_risk, for_each_cell, Encounter, Grid};
use veer_core::scenario::Scenario;
use veer_core::state::State;
use veer_core::Error;

fn agent() -> State {
    State::new(0.0, 0.0, 0.0, 1.5, 0.0, 0.0)
}

#[test]
fn far_obstacle_gives_zero() {
    let s = Scenario::new(agent(), &[Obstacle::new(500.0, 500.0, 0.0, 2.0).unwrap()]).unwrap();
    let r = collision_risk(&PointMass::default(), &s, &Grid::default());
    assert_eq!((r.hits, r.cells, r.fraction()), (0, 121, 0.0));
}

#[test]
fn obstacle_covering_every_reachable_point_gives_one() {
    // With R_coll = 30 m the collision distance is 60 m: an obstacle resting 10 m ahead is
    // already within it after the first step, whatever the action.
    let mut m = PointMass::default();
    m.preset.r_coll = 30.0;
    let s = Scenario::new(agent(), &[Obstacle::new(10.0, 0.0, 0.0, 0.0).unwrap()]).unwrap();
    let r = collision_risk(&m, &s, &Grid::default());
    assert_eq!(r.hits, 121);
    assert_eq!(r.fraction(), 1.0);
    // An obstacle that tracks the agent from 1 m behind at its own speed: every action starts
    // inside the disk.
    let s = Scenario::new(agent(), &[Obstacle::new(-1.0, 0.0, 0.0, 1.5).unwrap()]).unwrap();
    assert_eq!(
        collision_risk(&PointMass::default(), &s, &Grid::default()).hits,
        121
    );
}

#[test]
fn mirror_symmetric_scenario_gives_mirror_symmetric_grid() {
    // Mirror about the x axis: y → −y, ψ → −ψ. Agent on the axis with r₀ = 0.
    let obstacles = [
        Obstacle::new(14.0, 0.0, PI, 1.0).unwrap(),
        Obstacle::new(8.0, 9.0, -1.9, 1.2).unwrap(),
        Obstacle::new(8.0, -9.0, 1.9, 1.2).unwrap(),
    ];
    for model_grid in [11u16, 7, 10] {
        let grid = Grid::new(model_grid, model_grid).unwrap();
        let s = Scenario::new(agent(), &obstacles).unwrap();
        let mut hits = [[false; 11]; 11];
        for_each_cell(
            &PointMass::default(),
            &Encounter::of(&s),
            &grid,
            |i, j, m| hits[i as usize][j as usize] = m != 0,
        );
        let n = model_grid as usize;
        let mut any = false;
        for (i, row) in hits.iter().take(n).enumerate() {
            for j in 0..n {
                assert_eq!(row[j], row[n - 1 - j], "cell ({i}, {j}) of {n}");
                any |= row[j];
            }
        }
        assert!(any, "the scenario should threaten some actions");
    }
}

#[test]
fn risk_does_not_fall_as_the_obstacle_moves_onto_the_path() {
    for profile in RiskProfile::ALL {
        risk_does_not_fall_under(profile);
    }
}

/// CR is not monotone in the offset by any theorem; these cases are. Under `authors` the robot
/// case is left out: its long roll-outs (up to 30 s, turning radius 23 m) end by the receding
/// rule at different times on either side of the obstacle, and its count falls from 77 to 66
/// between offsets 3 and 3.5 m.
fn risk_does_not_fall_under(profile: RiskProfile) {
    let mut pm = PointMass::default();
    pm.preset.profile = profile;
    let mut robot = Bicycle::default();
    robot.preset.profile = profile;
    let check = |label: &str, risk: &dyn Fn(f32) -> u32, max_offset: f32| {
        let label = format!("{label} ({})", profile.name());
        let mut last = 0;
        let mut seen_positive = false;
        for k in (0..=40).rev() {
            let offset = max_offset * k as f32 / 40.0;
            let hits = risk(offset);
            assert!(
                hits >= last,
                "{label}: CR fell from {last} to {hits} at offset {offset}"
            );
            seen_positive |= hits > 0;
            last = hits;
        }
        assert!(seen_positive && last > 0, "{label}: never threatened");
    };
    check(
        "point mass, stationary obstacle",
        &|off| {
            let s = Scenario::new(agent(), &[Obstacle::new(12.0, off, 0.0, 0.0).unwrap()]).unwrap();
            collision_risk(&pm, &s, &Grid::default()).hits
        },
        30.0,
    );
    if profile == RiskProfile::Authors {
        return;
    }
    check(
        "robot, stationary obstacle",
        &|off| {
            let s = Scenario::new(
                State::new(0.0, 0.0, 0.0, 3.0, 0.0, 0.0),
                &[Obstacle::new(20.0, off, 0.0, 0.0).unwrap()],
            )
            .unwrap();
            collision_risk(&robot, &s, &Grid::default()).hits
        },
        40.0,
    );
}

#[test]
fn grid_sizes() {
    assert_eq!(Grid::new(0, 11), Err(Error::EmptyGrid));
    assert_eq!(Grid::new(11, 0), Err(Error::EmptyGrid));
    let g = Grid::new(1, 3).unwrap();
    assert_eq!(g.cells(), 3);
    assert_eq!(g.action(0, 0).au(), 0.0);
    assert_eq!(
        [
            g.action(0, 0).ar(),
            g.action(0, 1).ar(),
            g.action(0, 2).ar()
        ],
        [-1.0, 0.0, 1.0]
    );
    let d = Grid::default();
    assert_eq!((d.n_u(), d.n_r()), (11, 11));
    assert!((d.action(3, 7).au() + 0.4).abs() < 1e-6 && (d.action(3, 7).ar() - 0.4).abs() < 1e-6);
    // Horizon and step come from the preset: 3·t_lim under authors, t_lim under paper-text.
    let p = PointMass::default().preset;
    assert_eq!(p.risk_steps(), 300);
    assert_eq!(p.with_profile(RiskProfile::PaperText).risk_steps(), 100);
}

#[test]
fn assessment_names_the_threatening_obstacles_and_agrees_with_cr() {
    let agent = agent();
    // Five obstacles as in the baseline box: 0 and 3 threaten, the others are far away.
    let obstacles = [
        Obstacle::new(14.0, 0.0, PI, 1.0).unwrap(),
        Obstacle::new(300.0, 0.0, 0.0, 1.0).unwrap(),
        Obstacle::new(0.0, -300.0, 0.0, 2.0).unwrap(),
        Obstacle::new(8.0, 9.0, -1.9, 1.2).unwrap(),
        Obstacle::new(-300.0, 5.0, 1.0, 0.0).unwrap(),
    ];
    let pm = PointMass::default();
    let a = assess(
        &pm,
        &Encounter::new(&agent, &obstacles).unwrap(),
        &Grid::default(),
    );
    assert_eq!(a.threatening, 0b01001);
    assert_eq!(a.threatening_count(), 2);
    // CR over all five equals the CR of the two that threaten, as a scenario.
    let s = Scenario::new(agent, &[obstacles[0], obstacles[3]]).unwrap();
    assert_eq!(a.risk, collision_risk(&pm, &s, &Grid::default()));
    // Per cell: the union of the single-obstacle grids.
    let single = |o: Obstacle| {
        collision_risk(&pm, &Scenario::new(agent, &[o]).unwrap(), &Grid::default()).hits
    };
    assert!(a.risk.hits >= single(obstacles[0]).max(single(obstacles[3])));
    assert!(a.risk.hits <= single(obstacles[0]) + single(obstacles[3]));
    // Limits of an encounter.
    assert!(matches!(
        Encounter::new(&agent, &[obstacles[0]; 17]),
        Err(Error::TooManyObstacles { given: 17 })
    ));
    let none = Encounter::new(&agent, &[]).unwrap();
    assert_eq!(assess(&pm, &none, &Grid::default()).risk.hits, 0);
}

#[test]
fn cr_and_the_episode_agree_on_collisions_at_the_boundary() {
    use veer_core::episode::{Episode, Outcome};
    use veer_core::risk::collides;
    use veer_core::state::Action;
    // The agent holds a = 0 (straight on at 1.5 m/s) past a resting obstacle whose lateral offset
    // is within a few ulps of the collision distance: the CR roll-out and the episode must call
    // the same cases collisions, under both profiles (inside paper-text's 10 s horizon: 15 m).
    let mut seen = [0usize; 2];
    for profile in RiskProfile::ALL {
        let mut m = PointMass::default();
        m.preset.profile = profile;
        let d = m.preset.collision_distance();
        for x in [6.0f32, 7.35, 12.0, 15.0] {
            for j in -6i32..=6 {
                let y = d * (1.0 + j as f32 * f32::EPSILON);
                let s = Scenario::new(agent(), &[Obstacle::new(x, y, 0.0, 0.0).unwrap()]).unwrap();
                let cr_hit = collides(&m, &s, Action::ZERO);
                let mut e = Episode::new(m, &s);
                while e.outcome().is_none() {
                    e.step(Action::ZERO).unwrap();
                }
                let episode_hit = e.outcome() == Some(Outcome::Collision);
                assert_eq!(cr_hit, episode_hit, "{profile:?}: obstacle at ({x}, {y})");
                seen[usize::from(cr_hit)] += 1;
            }
        }
    }
    // The sweep straddles the boundary: both answers occur.
    assert!(seen[0] > 0 && seen[1] > 0, "{seen:?}");
}

#[test]
fn authors_roll_outs_end_when_every_obstacle_recedes() {
    // An obstacle that passes a trajectory early and then recedes cannot be hit later by the
    // authors' rule, while the paper-text horizon (10 s, fixed) and a longer one still see it;
    // and the authors' distance is R_coll, not 2·R_coll.
    let pm = PointMass::default();
    let mut paper = PointMass::default();
    paper.preset.profile = RiskProfile::PaperText;
    // Resting obstacle 4.5 m to the side of the straight track at x = 6 m: 4.5 > R_coll = 3 but
    // < 2·R_coll = 6, so a = 0 collides under paper-text only.
    let s = Scenario::new(agent(), &[Obstacle::new(6.0, 4.5, 0.0, 0.0).unwrap()]).unwrap();
    let a0 = veer_core::state::Action::ZERO;
    assert!(!veer_core::risk::collides(&pm, &s, a0));
    assert!(veer_core::risk::collides(&paper, &s, a0));
    // An obstacle behind the agent, drifting away slower than the agent moves on: every roll-out
    // recedes from it at step 1 and ends there under authors (CR = 0), while roll-outs without
    // the early end turn round within 30 s and some of them catch it.
    let s = Scenario::new(agent(), &[Obstacle::new(-4.0, 0.0, PI, 0.2).unwrap()]).unwrap();
    let grid = Grid::default();
    assert_eq!(collision_risk(&pm, &s, &grid).hits, 0);
    let mut long = PointMass::default();
    long.preset.profile = RiskProfile::PaperText;
    long.preset.t_lim = 30.0;
    let late = collision_risk(&long, &s, &grid).hits;
    assert!(late > 0, "{late}");
}
