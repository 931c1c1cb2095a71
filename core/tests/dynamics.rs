//! Point mass and bicycle against independent closed forms and quadrature.
//!
//! These tolerances are libm's: with `micromath` each sine or cosine is off by up to ~1e-3, an
//! accuracy trade documented in `veer_core::math` and checked there instead.
#![cfg(not(feature = "micromath"))]

use veer_core::dynamics::{Bicycle, BicycleInput, Dynamics, PointMass, PointMassInput};
use veer_core::state::{Action, State};

/// The paper's integral equations, by composite Simpson in f64 (r₀ generalises the paper's r₀ = 0):
/// x_t = ∫₀ᵗ (u₀ + τ_u t'/m) cos(r₀ t' + τ_r t'²/(2I)) dt', y_t likewise with sin.
fn quadrature(u0: f64, r0: f64, acc: f64, alpha: f64, t: f64) -> (f64, f64) {
    let n = 20_000;
    let h = t / n as f64;
    let (mut x, mut y) = (0.0, 0.0);
    for k in 0..=n {
        let s = k as f64 * h;
        let w = if k == 0 || k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let speed = u0 + acc * s;
        let psi = r0 * s + 0.5 * alpha * s * s;
        x += w * speed * psi.cos();
        y += w * speed * psi.sin();
    }
    (x * h / 3.0, y * h / 3.0)
}

fn run(model: &PointMass, s0: State, input: PointMassInput, steps: u32) -> State {
    (0..steps).fold(s0, |s, _| model.step(&s, &input))
}

#[test]
fn point_mass_matches_the_paper_integrals_with_second_order_convergence() {
    let coarse = PointMass::default();
    let mut fine = coarse;
    fine.preset.dt = 0.05;
    for &(au, ar, u0, r0) in &[
        (1.0, 1.0, 1.0, 0.0),
        (-1.0, 0.5, 2.0, 0.0),
        (0.3, -1.0, 1.5, 0.1),
        (0.0, 0.0, 1.2, -0.1),
    ] {
        let a = Action::new(au, ar).unwrap();
        let s0 = State::new(0.0, 0.0, 0.0, u0, 0.0, r0);
        let input = coarse.input(a);
        let (qx, qy) = quadrature(
            u0 as f64,
            r0 as f64,
            (input.tau_u / coarse.mass) as f64,
            (input.tau_r / coarse.inertia) as f64,
            10.0,
        );
        let err =
            |s: State| ((s.pose.x as f64 - qx).powi(2) + (s.pose.y as f64 - qy).powi(2)).sqrt();
        let e1 = err(run(&coarse, s0, input, 100));
        let e2 = err(run(&fine, s0, input, 200));
        // Trapezoid in position: O(Δt²) global error, a few mm at Δt = 0.1 s over 10 s.
        assert!(e1 < 5e-3, "a = ({au}, {ar}): error {e1} m");
        // Every case turns, so the error is measurable and must halve twice per halved step.
        let order = (e1 / e2).log2();
        assert!(
            (1.6..2.4).contains(&order),
            "a = ({au}, {ar}): order {order} ({e1} → {e2})"
        );
        // u and ψ are exact under the scheme for constant inputs.
        let s = run(&coarse, s0, input, 100);
        let t = 10.0f32;
        assert!((s.twist.u - (u0 + input.tau_u / coarse.mass * t)).abs() < 1e-4);
        let psi = r0 * t + 0.5 * input.tau_r / coarse.inertia * t * t;
        assert!((s.pose.psi - psi).abs() < 1e-4, "{} vs {psi}", s.pose.psi);
    }
}

/// Largest gap between `rollout_lanes` and repeated `step` over 100 steps (position, m, and
/// heading, rad, in one figure: both stay well under 1e-3 here).
fn rollout_vs_step<D: Dynamics, const L: usize>(m: &D, s0: State, inputs: &[D::Input; L]) -> f32 {
    let mut reference = [s0; L];
    let mut worst = 0.0f32;
    m.rollout_lanes(&s0, inputs, 100, |_, xs, ys, psis, _| {
        for (l, r) in reference.iter_mut().enumerate() {
            *r = m.step(r, &inputs[l]);
            worst = worst
                .max((xs[l] - r.pose.x).abs())
                .max((ys[l] - r.pose.y).abs())
                .max((psis[l] - r.pose.psi).abs());
        }
        false
    });
    worst
}

#[test]
fn point_mass_fast_rollout_matches_step() {
    let m = PointMass::default();
    let s0 = State::new(1.0, -2.0, 0.4, 1.7, 0.0, 0.08);
    for i in 0..11 {
        // One row of the grid: 11 lanes of a_r at this a_u.
        let inputs: [PointMassInput; 11] = core::array::from_fn(|j| {
            m.input(Action::new(-1.0 + 0.2 * i as f32, -1.0 + 0.2 * j as f32).unwrap())
        });
        let worst = rollout_vs_step(&m, s0, &inputs);
        assert!(worst < 1e-3, "a_u row {i}: {worst} m");
    }
}

#[test]
fn bicycle_fast_rollout_matches_step() {
    let m = Bicycle::default();
    let s0 = State::new(1.0, -2.0, 0.4, 3.1, 0.0, 0.0);
    let inputs: [BicycleInput; 11] = core::array::from_fn(|j| {
        m.input(Action::new(0.7 - 0.13 * j as f32, -1.0 + 0.2 * j as f32).unwrap())
    });
    let worst = rollout_vs_step(&m, s0, &inputs);
    assert!(worst < 1e-3, "{worst} m");
}

#[test]
fn bicycle_drives_a_circle_of_radius_lr_over_sin_beta() {
    let m = Bicycle::default();
    for &(u, steer) in &[(3.0f32, 1.0f32), (2.0, -0.6), (4.0, 0.25)] {
        let delta = steer * m.delta_max;
        let beta = (delta.tan() * m.l_r / m.wheelbase).atan();
        let radius = m.l_r / beta.sin();
        let input = BicycleInput { tau_u: 0.0, delta };
        // Centre: radius to the left of the course ψ + β (right for negative β).
        let s0 = State::new(0.0, 0.0, 0.0, u, 0.0, 0.0);
        let (cx, cy) = (-radius * beta.sin(), radius * beta.cos());
        let mut s = s0;
        for _ in 0..2000 {
            s = m.step(&s, &input);
            let r = ((s.pose.x - cx).powi(2) + (s.pose.y - cy).powi(2)).sqrt();
            assert!(
                (r - radius.abs()).abs() < 1e-3 * radius.abs() + 1e-3,
                "u {u} δ {delta}: {r} vs {radius}"
            );
            // Yaw rate is the algebraic u sin β / l_r.
            assert!((s.twist.r - u * beta.sin() / m.l_r).abs() < 1e-5);
        }
    }
}

#[test]
fn bicycle_accelerates_by_tau_over_m() {
    let m = Bicycle::default();
    let input = m.input(Action::new(1.0, 0.0).unwrap());
    let s = (0..50).fold(State::new(0.0, 0.0, 0.0, 2.0, 0.0, 0.0), |s, _| {
        m.step(&s, &input)
    });
    // 5 s at 1 N / 5 kg: u = 3 m/s; straight: x = 2·5 + 0.1·25 = 12.5 m.
    assert!(
        (s.twist.u - 3.0).abs() < 1e-5 && (s.pose.x - 12.5).abs() < 1e-4 && s.pose.y.abs() < 1e-6
    );
}
