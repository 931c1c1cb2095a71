//! The kinematic bicycle mobile robot (paper section Mobile robot, after Rajamani).
//!
//! ẋ = u cos(ψ + β), ẏ = u sin(ψ + β), ψ̇ = (u / l_r) sin β, u̇ = τ_u / m, v̇ = 0,
//! β = atan(tan δ · l_r / L), with τ_u = a_u · 1 N and δ = a_r · 5°.
//!
//! Here u is the speed of the centre of gravity along its course ψ + β (the paper keeps v = 0),
//! and r is not integrated: it is the algebraic yaw rate (u / l_r) sin β under the held δ, kept in
//! the state so that the observation and the CPA prediction see it. Held δ and u give a circle of
//! radius l_r / sin β.

use super::arc::{self, Arc};
use super::{paper_step, Dynamics, PaperScheme, Restarts};
use crate::math::{atan, cos, deg, sin, tan};
use crate::preset::{Interval, Preset, RiskProfile};
use crate::state::{State, Twist};

/// Bicycle-robot parameters (paper Table robot_parameters).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Bicycle {
    /// Mass m, kg.
    pub mass: f32,
    /// Distance l_r from the rear axle to the centre of gravity, m.
    pub l_r: f32,
    /// Wheelbase L, m.
    pub wheelbase: f32,
    /// τ_u,max, N.
    pub tau_u_max: f32,
    /// δ_max, rad.
    pub delta_max: f32,
    /// SPEC §2 constants.
    pub preset: Preset,
}

/// Bicycle input: surge force and front steering angle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BicycleInput {
    /// Surge force τ_u, N.
    pub tau_u: f32,
    /// Front-axle steering angle δ, rad (positive turns towards +ψ).
    pub delta: f32,
}

impl Default for Bicycle {
    fn default() -> Self {
        Bicycle {
            mass: 5.0,
            l_r: 1.0,
            wheelbase: 2.0,
            tau_u_max: 1.0,
            delta_max: deg(5.0),
            preset: Preset {
                name: "robot",
                dt: 0.1,
                sim_steps_per_action: 2,
                r_coll: 6.0,
                u_scale: 6.0,
                r_scale: 0.2,
                d_scale: 40.0,
                t_scale: 20.0,
                t_lim: 10.0,
                u0: Interval::new(2.0, 4.0),
                r0: Interval::new(0.0, 0.0),
                obstacle_speed: Interval::new(0.0, 4.0),
                observe_v: false,
                profile: RiskProfile::Authors,
                aim_action: 2.0,
            },
        }
    }
}

impl Bicycle {
    /// Slip angle at the centre of gravity, β = atan(tan δ · l_r / L).
    pub fn slip_angle(&self, delta: f32) -> f32 {
        atan(tan(delta) * self.l_r / self.wheelbase)
    }
}

/// The input as the scheme uses it: β is computed once per step, not once per rate evaluation.
pub(crate) struct Held {
    accel: f32,
    beta: f32,
}

impl PaperScheme for Bicycle {
    type Input = Held;

    fn next_twist(&self, t: &Twist, held: &Held, dt: f32) -> Twist {
        let next = Twist {
            u: t.u + held.accel * dt,
            v: 0.0,
            r: 0.0,
        };
        Twist {
            r: self.yaw_rate(&next, held),
            ..next
        }
    }

    fn yaw_rate(&self, t: &Twist, held: &Held) -> f32 {
        t.u / self.l_r * sin(held.beta)
    }

    fn velocity(&self, psi: f32, t: &Twist, held: &Held) -> (f32, f32) {
        let course = psi + held.beta;
        (t.u * cos(course), t.u * sin(course))
    }
}

impl Dynamics for Bicycle {
    type Input = BicycleInput;

    fn preset(&self) -> &Preset {
        &self.preset
    }

    fn input_at(&self, au: f32, ar: f32) -> BicycleInput {
        BicycleInput {
            tau_u: au * self.tau_u_max,
            delta: ar * self.delta_max,
        }
    }

    fn step(&self, s: &State, input: &BicycleInput) -> State {
        let held = Held {
            accel: input.tau_u / self.mass,
            beta: self.slip_angle(input.delta),
        };
        paper_step(self, s, &held, self.preset.dt)
    }

    /// The same recurrence as [`Dynamics::step`] without per-step trigonometry (`dynamics/arc.rs`).
    #[inline(always)]
    fn rollout_lanes<const L: usize, F>(
        &self,
        start: &State,
        inputs: &[BicycleInput; L],
        steps: u32,
        visit: F,
    ) -> bool
    where
        F: FnMut(u32, &[f32; L], &[f32; L], &[f32; L], &mut Restarts<BicycleInput, L>) -> bool,
    {
        let dt = self.preset.dt;
        let arc = |i: &BicycleInput| {
            let beta = self.slip_angle(i.delta);
            let kappa = sin(beta) / self.l_r;
            let du = i.tau_u / self.mass * dt;
            Arc {
                du,
                course: beta,
                a: kappa * dt * (start.twist.u + 0.5 * du),
                b: kappa * du * dt,
            }
        };
        arc::rollout(start, 0.0, inputs, arc, dt, steps, visit)
    }
}
