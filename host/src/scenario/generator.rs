//! The Monte Carlo scenario generator (SPEC §5, paper section CR-based training environment).
//!
//! Record i is a pure function of (seed, i): it is drawn from ChaCha8 stream i of `seed`
//! ([`super::rng::stream`]), in this order:
//!
//! 1. u₀ ~ U[preset.u0], r₀ ~ U[preset.r0] (the agent starts at η₀ = 0 with v₀ = 0);
//! 2. N_obst ~ U{1, 2, 3};
//! 3. each obstacle by the placement of the preset's [`RiskProfile`]:
//!    - `authors` (generator version 2): an aiming action (A_u, A_r) ~ U(−A, A)² with
//!      A = preset.aim_action (the input map extended linearly, `Dynamics::input_at`); the agent's
//!      pose (x, y, ψ) after k = round(t_lim/Δt) steps of it (t_m = t_lim); the aim point
//!      p = (x, y) + R_coll·(cos ψ, sin ψ), one collision distance ahead; a velocity
//!      (v_x, v_y) ~ U(−v_max, v_max)² with v_max = preset.obstacle_speed.hi, stored as heading
//!      atan2(v_y, v_x) ∈ [0, 2π) and speed; the obstacle starts at p − v·kΔt. This reproduces
//!      the authors' published scenario files, whose CR spans every level 1…120.
//!    - `paper-text` (generator version 1): heading ψ_o ~ U[0, 2π), speed ~
//!      U[preset.obstacle_speed], a grid cell (i_u ~ U{0..N_u−1}, then i_r ~ U{0..N_r−1}) and a
//!      meeting time t_c ~ U[0.2 t_lim, t_lim], rounded to the step k = round(t_c / Δt), clamped
//!      to 1..=round(t_lim/Δt); the obstacle starts at p_k − v·kΔt, exactly at the agent's
//!      position p_k on that grid trajectory at step k, so no such scenario has CR = 0.
//!
//!    Poses come from the model's own `Dynamics::rollout_lanes` (one lane), the very recurrence
//!    the CR uses;
//! 4. CR over all obstacles together by `veer_core::risk::collision_risk` on the grid.
//!
//! Uniform values come from raw ChaCha8 output ([`super::rng`]); change anything in this list and
//! bump [`generator_version`], which file headers record so that resuming refuses to mix versions.

use super::rng::{below, stream, uniform, unit};
use rand_chacha::ChaCha8Rng;
use veer_core::dynamics::Dynamics;
use veer_core::obstacle::Obstacle;
use veer_core::preset::RiskProfile;
use veer_core::risk::{collision_risk, Grid};
use veer_core::scenario::{Scenario, MAX_OBSTACLES};
use veer_core::scenario_file::Record;
use veer_core::state::State;

/// Version of the generation algorithm of `profile` (module docs), stored in file headers.
pub const fn generator_version(profile: RiskProfile) -> u16 {
    match profile {
        RiskProfile::PaperText => 1,
        RiskProfile::Authors => 2,
    }
}

/// How an obstacle was placed (for tests and inspection; not stored in files).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// The obstacle at t = 0.
    pub obstacle: Obstacle,
    /// The (unclamped) action (a_u, a_r) of the trajectory it was aimed at.
    pub action: (f32, f32),
    /// The meeting step k (at t = kΔt the obstacle is at `aim`).
    pub step: u32,
    /// The agent's pose (x, y, ψ) after k steps of `action`.
    pub pose: (f32, f32, f32),
    /// Where the obstacle is at step k: the agent's position (`paper-text`) or one collision
    /// distance ahead of it (`authors`).
    pub aim: (f32, f32),
}

/// A seeded generator for one model and grid.
#[derive(Debug, Clone)]
pub struct Generator<D: Dynamics> {
    model: D,
    grid: Grid,
    seed: u64,
}

impl<D: Dynamics> Generator<D> {
    /// A generator of `model`'s scenarios on `grid` with `seed`, placed by the model preset's
    /// risk profile.
    pub fn new(model: D, grid: Grid, seed: u64) -> Self {
        Generator { model, grid, seed }
    }

    /// The model.
    pub fn model(&self) -> &D {
        &self.model
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Record `index` (a pure function of (seed, index)).
    pub fn record(&self, index: u64) -> Record {
        self.record_with_placements(index).0
    }

    /// Record `index` and how each obstacle was placed.
    pub fn record_with_placements(&self, index: u64) -> (Record, Vec<Placement>) {
        let p = self.model.preset();
        let mut rng = stream(self.seed, index);
        let u0 = uniform(&mut rng, p.u0.lo, p.u0.hi);
        let r0 = uniform(&mut rng, p.r0.lo, p.r0.hi);
        let n_obst = 1 + below(&mut rng, MAX_OBSTACLES as u64) as usize;
        let agent = State::new(0.0, 0.0, 0.0, u0, 0.0, r0);
        let placements: Vec<Placement> = (0..n_obst)
            .map(|_| match p.profile {
                RiskProfile::Authors => self.aimed_ahead(&mut rng, &agent),
                RiskProfile::PaperText => self.met_on_grid(&mut rng, &agent),
            })
            .collect();
        let mut obstacles = [Obstacle::default(); MAX_OBSTACLES];
        for (slot, pl) in obstacles.iter_mut().zip(&placements) {
            *slot = pl.obstacle;
        }
        let hits = match Scenario::new(agent, &obstacles[..n_obst]) {
            Ok(s) => collision_risk(&self.model, &s, &self.grid).hits,
            // Unreachable for a sane preset (finite ranges); count it as "every action collides"
            // would be a lie, so record 0 and let the reader's validation reject it.
            Err(_) => 0,
        };
        let record = Record {
            u0,
            r0,
            n_obst: n_obst as u8,
            hits: hits.min(u32::from(u16::MAX)) as u16,
            obstacles,
        };
        (record, placements)
    }

    /// The `authors` placement (module docs).
    fn aimed_ahead(&self, rng: &mut ChaCha8Rng, agent: &State) -> Placement {
        let p = self.model.preset();
        let a = p.aim_action;
        let action = (uniform(rng, -a, a), uniform(rng, -a, a));
        let v = p.obstacle_speed.hi;
        let (vx, vy) = (uniform(rng, -v, v), uniform(rng, -v, v));
        let step = p.meeting_steps().max(1);
        let pose = self.pose_after(agent, self.model.input_at(action.0, action.1), step);
        let reach = p.collision_distance();
        let aim = (
            pose.0 + reach * libm::cosf(pose.2),
            pose.1 + reach * libm::sinf(pose.2),
        );
        let heading = libm::atan2f(vy, vx);
        let psi = if heading < 0.0 {
            heading + std::f32::consts::TAU
        } else {
            heading
        };
        Self::placed(action, step, pose, aim, psi, libm::hypotf(vx, vy), p.dt)
    }

    /// The `paper-text` placement (module docs).
    fn met_on_grid(&self, rng: &mut ChaCha8Rng, agent: &State) -> Placement {
        let p = self.model.preset();
        let psi = (std::f64::consts::TAU * unit(rng)) as f32;
        let speed = uniform(rng, p.obstacle_speed.lo, p.obstacle_speed.hi).max(0.0);
        let iu = below(rng, u64::from(self.grid.n_u())) as u16;
        let ir = below(rng, u64::from(self.grid.n_r())) as u16;
        let t_c = 0.2 * f64::from(p.t_lim) + 0.8 * f64::from(p.t_lim) * unit(rng);
        let step = ((t_c / f64::from(p.dt)).round() as u32).clamp(1, p.meeting_steps().max(1));
        let a = self.grid.action(iu, ir);
        let pose = self.pose_after(agent, self.model.input(a), step);
        let aim = (pose.0, pose.1);
        Self::placed((a.au(), a.ar()), step, pose, aim, psi, speed, p.dt)
    }

    /// The obstacle with heading `psi` and `speed` that is at `aim` after `step` steps of `dt`.
    fn placed(
        action: (f32, f32),
        step: u32,
        pose: (f32, f32, f32),
        aim: (f32, f32),
        psi: f32,
        speed: f32,
        dt: f32,
    ) -> Placement {
        let heading_only = Obstacle {
            x: 0.0,
            y: 0.0,
            psi,
            speed,
        };
        let (vx, vy) = heading_only.velocity();
        // The same t the CR evaluates obstacle positions at (risk.rs: k as f32 * dt).
        let t = step as f32 * dt;
        Placement {
            obstacle: Obstacle {
                x: aim.0 - vx * t,
                y: aim.1 - vy * t,
                psi,
                speed,
            },
            action,
            step,
            pose,
            aim,
        }
    }

    /// The agent's pose (x, y, ψ) after `steps` simulation steps holding `input`, by the model's
    /// `rollout_lanes` (one lane).
    fn pose_after(&self, start: &State, input: D::Input, steps: u32) -> (f32, f32, f32) {
        let mut at = (start.pose.x, start.pose.y, start.pose.psi);
        self.model
            .rollout_lanes(start, &[input], steps, |k, xs, ys, psis, _| {
                if k == steps {
                    at = (xs[0], ys[0], psis[0]);
                    true
                } else {
                    false
                }
            });
        at
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use veer_core::dynamics::{Bicycle, PointMass};
    use veer_core::risk::collides;

    #[test]
    fn records_are_pure_functions_of_seed_and_index() {
        let g = Generator::new(PointMass::default(), Grid::default(), 11);
        let a: Vec<_> = (0..20).map(|i| g.record(i)).collect();
        let b: Vec<_> = (0..20).rev().map(|i| g.record(i)).collect();
        for (i, r) in a.iter().enumerate() {
            assert_eq!(r.to_bytes(), b[19 - i].to_bytes());
        }
        let other = Generator::new(PointMass::default(), Grid::default(), 12);
        assert_ne!(a[0].to_bytes(), other.record(0).to_bytes());
    }

    fn point_mass(profile: RiskProfile) -> PointMass {
        let mut m = PointMass::default();
        m.preset.profile = profile;
        m
    }

    #[test]
    fn paper_text_obstacles_meet_their_grid_trajectory_and_threaten() {
        let pm = point_mass(RiskProfile::PaperText);
        let p = pm.preset;
        let g = Generator::new(pm, Grid::default(), 5);
        let mut counts = [0u32; 3];
        for i in 0..300 {
            let (r, pls) = g.record_with_placements(i);
            counts[usize::from(r.n_obst) - 1] += 1;
            assert!(p.u0.contains(r.u0) && p.r0.contains(r.r0));
            assert!(r.hits >= 1 && r.hits <= 121, "generated CR is never 0");
            let s = r.scenario().unwrap();
            for pl in &pls {
                let lo = (0.2 * p.t_lim / p.dt).round() as u32;
                assert!(pl.step >= lo && pl.step <= p.meeting_steps());
                assert_eq!(pl.aim, (pl.pose.0, pl.pose.1));
                let at = pl.obstacle.advanced(pl.step as f32 * p.dt);
                let miss = ((at.x - pl.aim.0).powi(2) + (at.y - pl.aim.1).powi(2)).sqrt();
                assert!(miss < 1e-3, "obstacle misses its meeting point by {miss} m");
                assert!((0.0..std::f32::consts::TAU + 1e-6).contains(&pl.obstacle.psi));
                assert!(p.obstacle_speed.contains(pl.obstacle.speed));
                // The chosen grid action collides: each obstacle threatens at least one trajectory.
                let alone = Scenario::new(r.agent(), &[pl.obstacle]).unwrap();
                let a = veer_core::state::Action::new(pl.action.0, pl.action.1).unwrap();
                assert!(collides(&pm, &alone, a));
            }
            assert_eq!(
                collision_risk(&pm, &s, &Grid::default()).hits,
                u32::from(r.hits)
            );
        }
        assert!(counts.iter().all(|&c| c > 70), "{counts:?}");
    }

    #[test]
    fn authors_obstacles_are_one_collision_distance_ahead_at_t_lim() {
        let pm = point_mass(RiskProfile::Authors);
        let g = Generator::new(pm, Grid::default(), 5);
        let (mut vmax, mut amax, mut zero) = (0.0f32, 0.0f32, 0);
        for i in 0..300 {
            let (r, pls) = g.record_with_placements(i);
            for pl in &pls {
                assert_eq!(pl.step, 100, "t_m = t_lim = 10 s");
                // The aim point is R_coll = 3 m ahead of the agent's pose along its heading.
                let (dx, dy) = (pl.aim.0 - pl.pose.0, pl.aim.1 - pl.pose.1);
                assert!((dx.hypot(dy) - 3.0).abs() < 1e-4);
                assert!((dy.atan2(dx) - pl.pose.2).sin().abs() < 1e-4);
                assert!(
                    dx * pl.pose.2.cos() + dy * pl.pose.2.sin() > 0.0,
                    "ahead, not behind"
                );
                let at = pl.obstacle.advanced(10.0);
                assert!((at.x - pl.aim.0).hypot(at.y - pl.aim.1) < 1e-3);
                // Velocity components in U(−2, 2)², actions in U(−2, 2)².
                let (vx, vy) = pl.obstacle.velocity();
                assert!(vx.abs() <= 2.0 + 1e-5 && vy.abs() <= 2.0 + 1e-5);
                vmax = vmax.max(pl.obstacle.speed);
                amax = amax.max(pl.action.0.abs()).max(pl.action.1.abs());
                assert!(pl.action.0.abs() <= 2.0 && pl.action.1.abs() <= 2.0);
                assert!((0.0..std::f32::consts::TAU).contains(&pl.obstacle.psi));
            }
            zero += u32::from(r.hits == 0);
            let s = r.scenario().unwrap();
            assert_eq!(
                collision_risk(&pm, &s, &Grid::default()).hits,
                u32::from(r.hits)
            );
        }
        // Speeds beyond 2 m/s (corners of the square) and actions beyond the grid's ±1 occur.
        assert!(vmax > 2.2 && amax > 1.8, "{vmax} {amax}");
        // Aimed beside a trajectory, an obstacle may miss the whole grid: CR = 0 occurs.
        assert!(zero > 0 && zero < 150, "{zero} of 300 with CR = 0");
    }

    #[test]
    fn meeting_point_matches_plain_steps() {
        // rollout_lanes and repeated `step` give the same trajectory (bicycle: default lanes).
        let b = Bicycle::default();
        let g = Generator::new(b, Grid::default(), 1);
        let start = State::new(0.0, 0.0, 0.0, 3.0, 0.0, 0.0);
        let a = Grid::default().action(10, 2);
        let mut s = start;
        for _ in 0..57 {
            s = b.step(&s, &b.input(a));
        }
        let (x, y, psi) = g.pose_after(&start, b.input(a), 57);
        assert!((x - s.pose.x).abs() < 1e-3 && (y - s.pose.y).abs() < 1e-3);
        assert!((psi - s.pose.psi).abs() < 1e-4);
    }
}
