//! 3-DoF dynamics: the [`Dynamics`] trait, the paper's fixed-step update, and RK4.
//!
//! One model per file: [`PointMass`] (paper eq. agent_dyn), [`Bicycle`] (the kinematic mobile
//! robot) and [`Kvlcc2`] (the MMG tanker). Each maps the normalised action a ∈ [−1, 1]² to its
//! physical [`Dynamics::Input`] and carries its SPEC §2 constants as a [`Preset`].
//!
//! # Sign convention
//! For all three models a positive turning input (a_r > 0: torque, steering or rudder angle)
//! makes ψ grow, i.e. turns the bow from +x towards +y. On a chart with x north and y east that
//! is a turn to starboard, which is also MMG's convention for positive rudder δ.
//!
//! # Update scheme (SPEC §1, paper eqs. update1–3)
//! ν_{t+1} = ν_t + ν̇_t Δt; ψ_{t+1} = ψ_t + (ψ̇_t + ψ̇_{t+1}) Δt / 2; then x, y by the trapezoid rule
//! with η̇_{t+1} evaluated at (ν_{t+1}, ψ_{t+1}). The ship instead integrates its whole state by
//! classical RK4 in fixed sub-steps, since explicit Euler is far too coarse for MMG at Δt = 7 s.
//!
//! Steps are plain f32 arithmetic: they cannot panic. Non-finite states propagate as NaN; the
//! validated entry points ([`crate::episode::Episode`], [`crate::risk`]) reject them up front.

mod arc;
mod bicycle;
mod kvlcc2;
mod point_mass;

pub use bicycle::{Bicycle, BicycleInput};
pub use kvlcc2::{Kvlcc2, Kvlcc2Input};
pub use point_mass::{PointMass, PointMassInput};

use crate::preset::Preset;
use crate::state::{Action, Pose, State, Twist};
use core::fmt::Debug;
use core::ops::{Add, Mul};

/// A 3-DoF model stepped at its preset's fixed Δt.
pub trait Dynamics {
    /// The physical input (forces, steering angle, propeller revolutions …).
    type Input: Copy + Debug + PartialEq;

    /// The model's constants (SPEC §2).
    fn preset(&self) -> &Preset;

    /// Maps a normalised action to the physical input (SPEC §2, "action a_u → / a_r →").
    fn input(&self, action: Action) -> Self::Input {
        self.input_at(action.au(), action.ar())
    }

    /// The same linear map at any (a_u, a_r), also beyond ±1: the `authors` placement draws its
    /// aiming actions from U(−2, 2)² (SPEC §5). The one definition of the map; [`Dynamics::input`]
    /// calls it on the clamped action.
    fn input_at(&self, au: f32, ar: f32) -> Self::Input;

    /// Advances `state` by one simulation step Δt = `self.preset().dt` under `input`.
    fn step(&self, state: &State, input: &Self::Input) -> State;

    /// Rolls out `L` held inputs from the same `start` in lock step, calling
    /// `visit(k, xs, ys, psis, restarts)` with the `L` poses after step k (k = 1..=steps).
    /// Stops early, returning `true`, as soon as `visit` returns `true`.
    ///
    /// `visit` may send lanes back to `start` with a new held input ([`Restarts::restart`]);
    /// the model resets them before the next step, so such a lane's poses count its steps from
    /// its restart while `k` keeps counting the call's steps. Every lane's roll-out is its own:
    /// what a lane computes does not depend on the other lanes, its position or when it started.
    ///
    /// This is the collision-risk grid's inner loop. The default steps each lane with
    /// [`Dynamics::step`]; a model may override it with a faster evaluation of the same
    /// recurrence, laid out so that the compiler can run the lanes in SIMD (all three models do).
    fn rollout_lanes<const L: usize, F>(
        &self,
        start: &State,
        inputs: &[Self::Input; L],
        steps: u32,
        mut visit: F,
    ) -> bool
    where
        F: FnMut(u32, &[f32; L], &[f32; L], &[f32; L], &mut Restarts<Self::Input, L>) -> bool,
    {
        let (mut states, mut inputs) = ([*start; L], *inputs);
        let (mut xs, mut ys, mut psis) = ([0.0; L], [0.0; L], [0.0; L]);
        let mut restarts = Restarts::default();
        for k in 1..=steps {
            for ((((s, input), x), y), psi) in states
                .iter_mut()
                .zip(&inputs)
                .zip(&mut xs)
                .zip(&mut ys)
                .zip(&mut psis)
            {
                *s = self.step(s, input);
                (*x, *y, *psi) = (s.pose.x, s.pose.y, s.pose.psi);
            }
            if visit(k, &xs, &ys, &psis, &mut restarts) {
                return true;
            }
            restarts.apply(|lane, input| {
                if let (Some(s), Some(i)) = (states.get_mut(lane), inputs.get_mut(lane)) {
                    (*s, *i) = (*start, input);
                }
            });
        }
        false
    }
}

/// The lanes that a [`Dynamics::rollout_lanes`] visitor sends back to the start, each with its
/// new held input.
///
/// The collision-risk grid refills a lane whose roll-out has finished with the next grid
/// action at once, instead of letting it idle until the slowest lane of its group is done
/// (docs/benchmarks.md, "Refilled lanes"). A model's `rollout_lanes` calls
/// [`Restarts::apply`] after every visit.
#[derive(Debug, Clone, Copy)]
pub struct Restarts<I, const L: usize> {
    inputs: [Option<I>; L],
    pending: bool,
}

impl<I: Copy, const L: usize> Default for Restarts<I, L> {
    fn default() -> Self {
        Restarts {
            inputs: [None; L],
            pending: false,
        }
    }
}

impl<I: Copy, const L: usize> Restarts<I, L> {
    /// Restart lane `lane` from the roll-out's start holding `input`, before the next step.
    /// A lane index ≥ L is ignored.
    pub fn restart(&mut self, lane: usize, input: I) {
        if let Some(slot) = self.inputs.get_mut(lane) {
            *slot = Some(input);
            self.pending = true;
        }
    }

    /// Calls `reset(lane, input)` for every restart asked since the last call (lane < L, in
    /// lane order) and forgets them. Cheap when none is pending, which is most steps.
    #[inline(always)]
    pub fn apply(&mut self, mut reset: impl FnMut(usize, I)) {
        if !self.pending {
            return;
        }
        self.pending = false;
        for (lane, slot) in self.inputs.iter_mut().enumerate() {
            if let Some(input) = slot.take() {
                reset(lane, input);
            }
        }
    }
}

/// A model integrated by the paper's scheme: it supplies ν_{t+1}, ψ̇ and the earth-frame velocity.
pub(crate) trait PaperScheme {
    type Input;
    /// ν_{t+1} from ν_t (eq. update1: ν_t + ν̇_t Δt, plus any algebraic parts the model defines).
    fn next_twist(&self, twist: &Twist, input: &Self::Input, dt: f32) -> Twist;
    /// ψ̇ with velocities `twist` under `input` (independent of ψ for every model here).
    fn yaw_rate(&self, twist: &Twist, input: &Self::Input) -> f32;
    /// (ẋ, ẏ) at heading `psi` with velocities `twist` under `input`.
    fn velocity(&self, psi: f32, twist: &Twist, input: &Self::Input) -> (f32, f32);
}

/// One step of the paper's scheme (eqs. update1–2).
pub(crate) fn paper_step<M: PaperScheme>(m: &M, s: &State, input: &M::Input, dt: f32) -> State {
    let twist = m.next_twist(&s.twist, input, dt);
    let psi = s.pose.psi + 0.5 * (m.yaw_rate(&s.twist, input) + m.yaw_rate(&twist, input)) * dt;
    let (vx0, vy0) = m.velocity(s.pose.psi, &s.twist, input);
    let (vx1, vy1) = m.velocity(psi, &twist, input);
    State {
        pose: Pose {
            x: s.pose.x + 0.5 * (vx0 + vx1) * dt,
            y: s.pose.y + 0.5 * (vy0 + vy1) * dt,
            psi,
        },
        twist,
    }
}

/// One classical RK4 step of ẏ = f(y) over `h`, for an `N`-dimensional state of scalars `T`
/// (f32, or a lane of f32 values that runs the same operations on every lane).
#[inline(always)]
pub(crate) fn rk4<T, const N: usize>(y: &[T; N], h: f32, f: impl Fn(&[T; N]) -> [T; N]) -> [T; N]
where
    T: Copy + From<f32> + Add<Output = T> + Mul<Output = T>,
{
    let axpy = |a: &[T; N], s: f32, b: &[T; N]| -> [T; N] {
        let mut out = *a;
        for (o, &bi) in out.iter_mut().zip(b) {
            *o = *o + T::from(s) * bi;
        }
        out
    };
    let k1 = f(y);
    let k2 = f(&axpy(y, 0.5 * h, &k1));
    let k3 = f(&axpy(y, 0.5 * h, &k2));
    let k4 = f(&axpy(y, h, &k3));
    let (sixth, two) = (T::from(h / 6.0), T::from(2.0));
    let mut out = *y;
    for ((((o, &a), &b), &c), &d) in out.iter_mut().zip(&k1).zip(&k2).zip(&k3).zip(&k4) {
        *o = *o + sixth * (a + two * b + two * c + d);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_is_exact_for_cubics_and_close_for_exp() {
        // ẏ = 3t² (t carried as y[1]) integrates t³ exactly with RK4.
        let y = rk4(&[0.0f32, 1.0], 0.5, |y| [3.0 * y[1] * y[1], 1.0]);
        let exact = 1.5f32.powi(3) - 1.0;
        assert!((y[0] - exact).abs() < 1e-6, "{} vs {exact}", y[0]);
        // ẏ = y: one step of 0.1 has local error ~ h⁵/120.
        let y = rk4(&[1.0f32], 0.1, |y| [y[0]]);
        assert!((y[0] - libm::expf(0.1)).abs() < 1e-6);
    }
}
