//! Lock-step rollouts for models whose heading increments grow linearly under a held input.
//!
//! Under the paper's scheme with a held input, the point mass and the bicycle both have
//! u_k = u₀ + k·du and heading increments Δψ_k = ψ_{k+1} − ψ_k = A + k·B (point mass:
//! A = (r₀ + αΔt/2)Δt, B = αΔt² with α = τ_r/I; bicycle: A = κΔt(u₀ + du/2), B = κ·du·Δt with
//! κ = sin β / l_r). The unit course z_k = e^{i(ψ_k + β)} then follows z_{k+1} = z_k w_k with
//! w_{k+1} = w_k e^{iB}: two complex products a step instead of a sine and a cosine. Positions
//! advance by the trapezoid of the earth-frame velocity (u z − i v z at k and k + 1), exactly the
//! update of [`super::paper_step`], so the two agree to f32 rounding (tested against `step`).
//!
//! The lanes are kept one array per quantity so that each line of [`Lanes::step`] vectorises.

use super::Restarts;
use crate::math::{cos, sin};
use crate::state::State;

/// One lane's held input, in the terms of the module docs.
#[derive(Clone, Copy, Default)]
pub(crate) struct Arc {
    /// Speed change per step, du = u̇ Δt.
    pub du: f32,
    /// Course offset β of the velocity from the heading (0 for the point mass).
    pub course: f32,
    /// First heading increment A.
    pub a: f32,
    /// Growth of the heading increment per step, B.
    pub b: f32,
}

struct Lanes<const L: usize> {
    x: [f32; L],
    y: [f32; L],
    /// Heading ψ_k and the next increment A + kB (summed, not from z, to keep ψ unwrapped).
    psi: [f32; L],
    dpsi: [f32; L],
    b: [f32; L],
    u: [f32; L],
    du: [f32; L],
    zs: [f32; L],
    zc: [f32; L],
    ws: [f32; L],
    wc: [f32; L],
    qs: [f32; L],
    qc: [f32; L],
}

impl<const L: usize> Lanes<L> {
    /// Advances every lane one step (`h` = Δt/2, `v` the held sway).
    #[inline(always)]
    // `i < L` and every array has length L: these indexings cannot fail, and plain indexing is
    // what lets the loop vectorise.
    #[allow(clippy::indexing_slicing)]
    fn step(&mut self, h: f32, v: f32) {
        for i in 0..L {
            let (u0, u1) = (self.u[i], self.u[i] + self.du[i]);
            let (zs, zc, ws, wc) = (self.zs[i], self.zc[i], self.ws[i], self.wc[i]);
            let (zs1, zc1) = (zs * wc + zc * ws, zc * wc - zs * ws);
            self.x[i] += h * (u0 * zc - v * zs + u1 * zc1 - v * zs1);
            self.y[i] += h * (u0 * zs + v * zc + u1 * zs1 + v * zc1);
            self.u[i] = u1;
            (self.zs[i], self.zc[i]) = (zs1, zc1);
            self.psi[i] += self.dpsi[i];
            self.dpsi[i] += self.b[i];
            let (qs, qc) = (self.qs[i], self.qc[i]);
            (self.ws[i], self.wc[i]) = (ws * qc + wc * qs, wc * qc - ws * qs);
        }
    }
}

impl<const L: usize> Lanes<L> {
    /// Lane `i` at `start` (sway `v`'s course offset in `arc`) holding `arc`.
    #[inline(always)]
    // `i < L` at both call sites (an index loop and `Restarts::apply`).
    #[allow(clippy::indexing_slicing)]
    fn set(&mut self, i: usize, start: &State, arc: &Arc) {
        let psi = start.pose.psi;
        (self.x[i], self.y[i], self.psi[i]) = (start.pose.x, start.pose.y, psi);
        (self.dpsi[i], self.b[i]) = (arc.a, arc.b);
        (self.u[i], self.du[i]) = (start.twist.u, arc.du);
        (self.zs[i], self.zc[i]) = (sin(psi + arc.course), cos(psi + arc.course));
        (self.ws[i], self.wc[i]) = (sin(arc.a), cos(arc.a));
        (self.qs[i], self.qc[i]) = (sin(arc.b), cos(arc.b));
    }
}

/// Runs the arcs `arc(input)` of `L` held inputs from `start` (sway `v` held) for `steps` steps
/// of `dt`, with the contract of [`super::Dynamics::rollout_lanes`] (restarted lanes included).
#[inline(always)]
pub(crate) fn rollout<I: Copy, const L: usize, F>(
    start: &State,
    v: f32,
    inputs: &[I; L],
    arc: impl Fn(&I) -> Arc,
    dt: f32,
    steps: u32,
    mut visit: F,
) -> bool
where
    F: FnMut(u32, &[f32; L], &[f32; L], &[f32; L], &mut Restarts<I, L>) -> bool,
{
    let zero = [0.0; L];
    let mut l = Lanes {
        x: zero,
        y: zero,
        psi: zero,
        dpsi: zero,
        b: zero,
        u: zero,
        du: zero,
        zs: zero,
        zc: zero,
        ws: zero,
        wc: zero,
        qs: zero,
        qc: zero,
    };
    for (i, input) in inputs.iter().enumerate() {
        l.set(i, start, &arc(input));
    }
    let mut restarts = Restarts::default();
    let h = 0.5 * dt;
    for k in 1..=steps {
        l.step(h, v);
        if visit(k, &l.x, &l.y, &l.psi, &mut restarts) {
            return true;
        }
        restarts.apply(|i, input| l.set(i, start, &arc(&input)));
    }
    false
}
