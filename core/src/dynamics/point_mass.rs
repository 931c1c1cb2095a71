//! The paper's point-mass agent (eq. agent_dyn).
//!
//! ẋ = u cos ψ, ẏ = u sin ψ, ψ̇ = r, u̇ = τ_u / m, v̇ = 0, ṙ = τ_r / I,
//! with τ_u = a_u · τ_u,max and τ_r = a_r · τ_r,max (m = 15 kg, I = 30 kg m², τ_max = 1 N, 1 N m).

use super::arc::{self, Arc};
use super::{paper_step, Dynamics, PaperScheme, Restarts};
use crate::preset::{Interval, Preset, RiskProfile};
use crate::state::{State, Twist};

/// Point-mass parameters (paper Table env_parameter and eq. agent_dyn).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PointMass {
    /// Mass m, kg.
    pub mass: f32,
    /// Yaw moment of inertia I, kg m².
    pub inertia: f32,
    /// τ_u,max, N.
    pub tau_u_max: f32,
    /// τ_r,max, N m.
    pub tau_r_max: f32,
    /// SPEC §2 constants.
    pub preset: Preset,
}

/// Point-mass input: surge force and yaw torque.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PointMassInput {
    /// Surge force τ_u, N.
    pub tau_u: f32,
    /// Yaw torque τ_r, N m.
    pub tau_r: f32,
}

impl Default for PointMass {
    fn default() -> Self {
        PointMass {
            mass: 15.0,
            inertia: 30.0,
            tau_u_max: 1.0,
            tau_r_max: 1.0,
            preset: Preset {
                name: "point-mass",
                dt: 0.1,
                sim_steps_per_action: 2,
                r_coll: 3.0,
                u_scale: 1.5,
                r_scale: 0.5,
                d_scale: 15.0,
                t_scale: 20.0,
                t_lim: 10.0,
                u0: Interval::new(1.0, 2.0),
                r0: Interval::new(-0.1, 0.1),
                obstacle_speed: Interval::new(0.0, 2.0),
                observe_v: false,
                profile: RiskProfile::Authors,
                aim_action: 2.0,
            },
        }
    }
}

impl PaperScheme for PointMass {
    type Input = PointMassInput;

    fn next_twist(&self, t: &Twist, input: &PointMassInput, dt: f32) -> Twist {
        Twist {
            u: t.u + input.tau_u / self.mass * dt,
            v: t.v,
            r: t.r + input.tau_r / self.inertia * dt,
        }
    }

    fn yaw_rate(&self, t: &Twist, _: &PointMassInput) -> f32 {
        t.r
    }

    fn velocity(&self, psi: f32, t: &Twist, _: &PointMassInput) -> (f32, f32) {
        let rate = t.earth_rate(psi);
        (rate.x, rate.y)
    }
}

impl Dynamics for PointMass {
    type Input = PointMassInput;

    fn preset(&self) -> &Preset {
        &self.preset
    }

    fn input_at(&self, au: f32, ar: f32) -> PointMassInput {
        PointMassInput {
            tau_u: au * self.tau_u_max,
            tau_r: ar * self.tau_r_max,
        }
    }

    fn step(&self, s: &State, input: &PointMassInput) -> State {
        paper_step(self, s, input, self.preset.dt)
    }

    /// The same recurrence as [`Dynamics::step`] without per-step trigonometry (`dynamics/arc.rs`),
    /// which brings the 121-rollout collision-risk grid under 50 µs.
    #[inline(always)]
    fn rollout_lanes<const L: usize, F>(
        &self,
        start: &State,
        inputs: &[PointMassInput; L],
        steps: u32,
        visit: F,
    ) -> bool
    where
        F: FnMut(u32, &[f32; L], &[f32; L], &[f32; L], &mut Restarts<PointMassInput, L>) -> bool,
    {
        let dt = self.preset.dt;
        let arc = |i: &PointMassInput| {
            let alpha = i.tau_r / self.inertia;
            Arc {
                du: i.tau_u / self.mass * dt,
                course: 0.0,
                a: (start.twist.r + 0.5 * alpha * dt) * dt,
                b: alpha * dt * dt,
            }
        };
        arc::rollout(start, start.twist.v, inputs, arc, dt, steps, visit)
    }
}
