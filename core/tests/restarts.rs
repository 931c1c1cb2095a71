//! Refilled lanes: a lane that a roll-out's visitor restarts (`Restarts`) computes exactly what a
//! fresh roll-out of its new input computes, bit for bit, for every model and for the trait's
//! default; and the grid's CR, whose lanes are refilled as they finish, equals the per-action
//! rule (`collides`, one lane, never refilled) cell by cell.

use veer_core::dynamics::{Bicycle, Dynamics, Kvlcc2, PointMass, Restarts};
use veer_core::obstacle::Obstacle;
use veer_core::preset::{Preset, RiskProfile};
use veer_core::risk::{assess, collides, collision_risk, for_each_cell, Encounter, Grid};
use veer_core::scenario::Scenario;
use veer_core::state::{Action, State};

/// A model that keeps the trait's default `rollout_lanes` (its scalar `step` per lane).
struct DefaultLanes<D>(D);

impl<D: Dynamics> Dynamics for DefaultLanes<D> {
    type Input = D::Input;
    fn preset(&self) -> &Preset {
        self.0.preset()
    }
    fn input_at(&self, au: f32, ar: f32) -> D::Input {
        self.0.input_at(au, ar)
    }
    fn step(&self, s: &State, i: &D::Input) -> State {
        self.0.step(s, i)
    }
}

/// A small deterministic generator (the tests need spread, not quality).
struct Lcg(u64);

impl Lcg {
    /// Uniform in [lo, hi).
    fn next(&mut self, lo: f32, hi: f32) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 40) as f32 / (1u64 << 24) as f32)
    }
}

const L: usize = 8;
const STEPS: u32 = 90;

/// The poses (bits of x, y, ψ) of one lane holding `input` for `steps` steps from `start`.
fn fresh<D: Dynamics>(m: &D, start: &State, input: D::Input, steps: u32) -> Vec<[u32; 3]> {
    let mut out = Vec::new();
    m.rollout_lanes(start, &[input], steps, |_, x, y, p, _| {
        out.push([x[0].to_bits(), y[0].to_bits(), p[0].to_bits()]);
        false
    });
    out
}

/// Restarts lane `(k · 3) mod L` at every 7th step with a new input, records every lane's poses
/// since its last (re)start, and compares each finished stretch with a fresh roll-out.
fn restarted_lanes_equal_fresh_rollouts<D: Dynamics>(m: &D, start: State, seed: u64) {
    let mut rng = Lcg(seed);
    let mut action = || m.input(Action::new(rng.next(-1.0, 1.0), rng.next(-1.0, 1.0)).unwrap());
    let mut held: [D::Input; L] = core::array::from_fn(|_| action());
    let inputs = held;
    let mut runs: [Vec<[u32; 3]>; L] = Default::default();
    let mut stretches = Vec::new();
    m.rollout_lanes(
        &start,
        &inputs,
        STEPS,
        |k, x, y, p, restarts: &mut Restarts<D::Input, L>| {
            for (i, run) in runs.iter_mut().enumerate() {
                run.push([x[i].to_bits(), y[i].to_bits(), p[i].to_bits()]);
            }
            if k % 7 == 0 {
                let lane = (k as usize * 3) % L;
                stretches.push((held[lane], std::mem::take(&mut runs[lane])));
                held[lane] = action();
                restarts.restart(lane, held[lane]);
            }
            false
        },
    );
    stretches.extend(held.into_iter().zip(runs));
    assert!(stretches.len() > L + 5);
    for (n, (input, run)) in stretches.into_iter().enumerate() {
        let want = fresh(m, &start, input, run.len() as u32);
        assert!(
            run == want,
            "{}: stretch {n} ({} steps) differs from a fresh roll-out of {input:?}",
            m.preset().name,
            run.len()
        );
    }
}

#[test]
fn a_restarted_lane_equals_a_fresh_rollout_bit_for_bit() {
    let starts = [
        State::new(0.0, 0.0, 0.3, 1.4, 0.0, 0.05),
        State::new(-3.0, 2.0, -2.0, 0.8, 0.0, -0.1),
    ];
    for (seed, s) in starts.into_iter().enumerate() {
        let seed = seed as u64;
        restarted_lanes_equal_fresh_rollouts(&PointMass::default(), s, seed);
        restarted_lanes_equal_fresh_rollouts(&Bicycle::default(), s, seed + 10);
        restarted_lanes_equal_fresh_rollouts(&DefaultLanes(PointMass::default()), s, seed + 20);
    }
    for (seed, s) in [
        State::new(0.0, 0.0, 0.3, 7.0, -0.1, 1e-3),
        State::new(50.0, -20.0, 2.0, 4.0, 0.2, -4e-3),
    ]
    .into_iter()
    .enumerate()
    {
        restarted_lanes_equal_fresh_rollouts(&Kvlcc2::default(), s, seed as u64 + 30);
        restarted_lanes_equal_fresh_rollouts(&DefaultLanes(Kvlcc2::default()), s, seed as u64 + 40);
    }
}

/// Scenarios whose obstacles are aimed near where the agent would be after t_lim going straight,
/// so that some grid actions collide and others do not.
fn scenarios(p: &Preset, n: usize, seed: u64) -> Vec<Scenario> {
    let mut rng = Lcg(seed);
    (0..n)
        .map(|i| {
            let u0 = rng.next(p.u0.lo, p.u0.hi);
            let agent = State::new(0.0, 0.0, rng.next(-3.0, 3.0), u0, 0.0, 0.0);
            let obstacles: Vec<Obstacle> = (0..1 + i % 3)
                .map(|_| {
                    let (c, s) = (agent.pose.psi.cos(), agent.pose.psi.sin());
                    let reach = u0 * p.t_lim * rng.next(0.3, 1.2);
                    let miss = 4.0 * p.collision_distance();
                    let (mx, my) = (
                        reach * c + rng.next(-miss, miss),
                        reach * s + rng.next(-miss, miss),
                    );
                    let heading = rng.next(-3.1, 3.1);
                    let speed = rng.next(p.obstacle_speed.lo, p.obstacle_speed.hi);
                    let t = p.t_lim;
                    let (x, y) = (
                        mx - speed * heading.cos() * t,
                        my - speed * heading.sin() * t,
                    );
                    Obstacle::new(x, y, heading, speed).unwrap()
                })
                .collect();
            Scenario::new(agent, &obstacles).unwrap()
        })
        .collect()
}

/// Grid CR and masks (refilled lanes) against `collides` (one lane per action) on every cell.
fn grid_equals_single_actions<D: Dynamics>(m: &D, grid: &Grid, seed: u64) -> (u32, u32) {
    let (mut some, mut cells) = (0, 0);
    for s in scenarios(m.preset(), 24, seed) {
        let mut masks = vec![None; grid.cells() as usize];
        for_each_cell(m, &Encounter::of(&s), grid, |i, j, mask| {
            let c = i as usize * grid.n_r() as usize + j as usize;
            assert!(masks[c].replace(mask).is_none(), "cell ({i}, {j}) twice");
        });
        let mut hits = 0;
        for (c, mask) in masks.iter().enumerate() {
            let (i, j) = (
                (c / grid.n_r() as usize) as u16,
                (c % grid.n_r() as usize) as u16,
            );
            let mask = mask.unwrap_or_else(|| panic!("cell ({i}, {j}) never emitted"));
            let hit = collides(m, &s, grid.action(i, j));
            assert_eq!(
                mask != 0,
                hit,
                "{}: cell ({i}, {j}) of {s:?}",
                m.preset().name
            );
            hits += u32::from(hit);
        }
        assert_eq!(collision_risk(m, &s, grid).hits, hits);
        assert_eq!(assess(m, &Encounter::of(&s), grid).risk.hits, hits);
        some += u32::from(hits > 0 && hits < grid.cells());
        cells += hits;
    }
    (some, cells)
}

#[test]
fn the_grid_with_refilled_lanes_equals_the_per_action_rule() {
    for grid in [
        Grid::default(),
        Grid::new(5, 7).unwrap(),
        Grid::new(1, 1).unwrap(),
    ] {
        for profile in RiskProfile::ALL {
            let mut pm = PointMass::default();
            pm.preset.profile = profile;
            let mut robot = Bicycle::default();
            robot.preset.profile = profile;
            let (a, _) = grid_equals_single_actions(&pm, &grid, 1);
            let (b, _) = grid_equals_single_actions(&robot, &grid, 2);
            if grid.cells() > 1 {
                // The scenarios must discriminate: some actions collide and some do not.
                assert!(a > 3 && b > 3, "{profile:?}: {a} {b} mixed scenarios");
            }
        }
        let (c, _) = grid_equals_single_actions(&Kvlcc2::default(), &grid, 3);
        if grid.cells() > 1 {
            assert!(c > 3, "kvlcc2: {c} mixed scenarios");
        }
    }
}
