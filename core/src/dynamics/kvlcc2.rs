//! The KVLCC2 tanker: the MMG 3-DoF standard model of Yasukawa & Yoshimura (2015), full scale.
//!
//! H. Yasukawa, Y. Yoshimura, "Introduction of MMG standard method for ship maneuvering
//! predictions", J. Mar. Sci. Technol. 20 (2015) 37–52. The parameters are those of SPEC §2
//! (the paper's KVLCC2 tables); symbols follow the paper, primes mark non-dimensional values.
//!
//! # Frames, units, sign convention
//! Earth frame x, y (m), heading ψ (rad); body frame with the origin at **midship**: surge u and
//! sway v (m/s, v is the sway velocity *at midship*, v_m in the paper), yaw rate r (rad/s).
//! ẋ = u cos ψ − v sin ψ, ẏ = u sin ψ + v cos ψ, ψ̇ = r. Inputs: propeller revolutions n_P (1/s)
//! and rudder angle δ (rad). With x north and y east, MMG's convention and the crate's coincide:
//! a positive δ turns the ship to starboard, r > 0, ψ grows.
//!
//! # Equations (SI, midship origin)
//! Motion, with x_G the longitudinal position of the centre of gravity:
//!
//! ```text
//! (m + m_x) u̇ − (m + m_y) v r − x_G m r²        = X = X_H + X_R + X_P
//! (m + m_y) v̇ + x_G m ṙ + (m + m_x) u r          = Y = Y_H + Y_R
//! (I_zG + x_G² m + J_z) ṙ + x_G m (v̇ + u r)     = N = N_H + N_R
//! ```
//!
//! The sway/yaw pair is a 2×2 linear system in (v̇, ṙ) with the constant symmetric mass matrix
//! [[m + m_y, x_G m], [x_G m, I_zG + x_G² m + J_z]]; it is solved exactly (Cramer's rule, the
//! determinant is a positive constant). m = ρ∇, I_zG = m (0.25 L_pp)², m_x = m'_x ½ρL²d,
//! m_y = m'_y ½ρL²d, J_z = J'_z ½ρL⁴d.
//!
//! Hull, with U = √(u² + v²), v' = v/U, r' = r L/U:
//!
//! ```text
//! X_H = ½ρ L d U² (−R'_0 + X'_vv v'² + X'_vr v'r' + X'_rr r'² + X'_vvvv v'⁴)
//! Y_H = ½ρ L d U² (Y'_v v' + Y'_r r' + Y'_vvv v'³ + Y'_vvr v'²r' + Y'_vrr v'r'² + Y'_rrr r'³)
//! N_H = ½ρ L² d U² (N'_v v' + N'_r r' + N'_vvv v'³ + N'_vvr v'²r' + N'_vrr v'r'² + N'_rrr r'³)
//! ```
//!
//! Propeller, with the drift angle β = atan2(−v, u) and β_P = β − x'_P r':
//!
//! ```text
//! 1 − w_P = (1 − w_P0) [1 + (1 − exp(−C_1 |β_P|)) (C_2 − 1)],  C_2 = C_2⁺ (β_P > 0) | C_2⁻
//! u_P = (1 − w_P) u,   J_P = u_P / (n_P D_P),   K_T = k_0 + k_1 J_P + k_2 J_P²
//! T   = ρ n_P² D_P⁴ K_T = ρ D_P⁴ (k_0 n_P² + k_1 n_P u_P/D_P + k_2 (u_P/D_P)²)
//! X_P = (1 − t_P) T
//! ```
//!
//! Rudder, with β_R = β − l'_R r', γ_R = γ_R⁺ (β_R > 0) | γ_R⁻, η = D_P / H_R:
//!
//! ```text
//! u_R = ε u_P √(η {1 + κ (√(1 + 8 K_T / (π J_P²)) − 1)}² + (1 − η))
//! v_R = U γ_R β_R,   U_R² = u_R² + v_R²,   α_R = δ − atan2(v_R, u_R)
//! F_N = ½ρ A_R U_R² f_α sin α_R
//! X_R = −(1 − t_R) F_N sin δ
//! Y_R = −(1 + a_H) F_N cos δ
//! N_R = −(x_R + a_H x_H) F_N cos δ,   x_R = x'_R L_pp, x_H = x'_H L_pp   (dimensional lever arms)
//! ```
//!
//! # Definitions that avoid division (every input gives a finite rate)
//! - **Thrust** is evaluated as ρ D_P⁴ (k_0 n_P² + k_1 n_P u_P/D_P + k_2 (u_P/D_P)²), identical to
//!   ρ n_P² D_P⁴ K_T(J_P) for n_P ≠ 0 and defined without J_P at n_P = 0 (where it is the drag
//!   ρ k_2 D_P² u_P² of the idle propeller: the quadratic K_T extrapolated, see validity).
//! - **Rudder inflow** u_R: since u_P² · 8K_T/(πJ_P²) = 8T/(ρπD_P²), for u_P ≥ 0
//!   u_P √(1 + 8K_T/(πJ_P²)) = √q with q = u_P² + 8T/(ρπD_P²), and
//!   u_R = ε √(η (u_P + κ(√q − u_P))² + (1 − η) u_P²). No J_P appears; q is clamped at 0 (with the
//!   SPEC k_i it is a positive-definite quadratic in (n_P, u_P) anyway).
//! - **Rudder lateral inflow** v_R = γ_R (U β − l'_R L r), which equals U γ_R β_R for U > 0 and
//!   needs no r' = rL/U; the γ_R branch is chosen by the sign of U β − l'_R L r (= sign β_R).
//! - **Small speed**: for U ≤ [`Kvlcc2Params::u_min`] (default 1 mm/s, ship at rest) the hull
//!   and the wake use v' = r' = 0, so X_H = −½ρLdU²R'_0, Y_H = N_H = 0 and β_P = β. β = atan2(−v,
//!   u) is 0 at u = v = 0. α_R uses atan2, defined for u_R = 0.
//! - **Bounded r'**: the hull and the wake use r' clamped to ±[`Kvlcc2Params::r_prime_max`]
//!   (default 2, twice the largest r' of the captive tests and far beyond any r' the ship
//!   reaches under way: at most 0.86, in the 35° turn). Without the bound the cubic terms make
//!   the hull forces grow like r³L³/U as U → 0 with r ≠ 0 (e.g. a ship slowing down while
//!   still yawing); that is a stiff, meaningless extrapolation which explicit RK4 at 3.5 s
//!   turns into NaN. With it every hull term is O(U²) and the model stays smooth and
//!   non-stiff at low speed.
//!
//! The ship at rest with n_P = 0 therefore stays exactly at rest; n_P = 0 and u = 0 give finite
//! rates. f32 arithmetic cannot panic; non-finite states or inputs propagate as NaN.
//!
//! # Validity
//! The regression coefficients come from captive-model tests around the design condition
//! (15.5 kn, Fr 0.142) in deep water: ahead motion (u > 0), drift |β| up to about 20°, r' up to
//! about 1, |δ| ≤ 35°, propeller in its first quadrant (n_P > 0, 0 ≤ J_P ≲ 0.77 where K_T > 0).
//! Outside (ship at rest, n_P = 0, astern motion, |δ| > 35°) the equations stay finite and smooth
//! but are an extrapolation, not a validated prediction. The RL action box (n_P ∈ [0, 2] 1/s,
//! |δ| ≤ 20°) starting at u ≥ 4 m/s stays mostly inside the fitted range.
//!
//! # Integration
//! [`Dynamics::step`] advances one `preset.dt` (7 s) by classical RK4 over the 6-vector
//! (x, y, ψ, u, v, r) in [`Kvlcc2::substeps`] equal sub-steps, input held.
//!
//! Accuracy study (test `rk4_substep_accuracy`, `cargo test -p veer-core rk4_substep_accuracy --
//! --nocapture`): the f32 model at `preset.dt` = 7 s against an f64 RK4 reference of the same
//! equations at 0.05 s, over 200 steps (1400 s); error = largest midship position difference
//! at the 7 s samples, L = 320 m.
//!
//! | case (held input, start) | 1 sub-step (7 s) | 2 (3.5 s) | 4 (1.75 s) | 7 (1 s) |
//! |---|---|---|---|---|
//! | δ = 35°, n_P = 1.75, u₀ = 7.97 (≈ 1.9 turns) | 5.2e-6 L | 2.4e-6 L | 9.2e-6 L | 1.6e-5 L |
//! | δ = −20°, n_P = 2, u₀ = 6, r₀ = 3e-3 | 2.4e-4 L | 1.8e-5 L | 1.7e-5 L | 6.9e-5 L |
//! | δ = 20°, n_P = 0, u₀ = 4, r₀ = −4e-3 | 6.1e-5 L | 4.2e-6 L | 3.6e-6 L | 5.9e-6 L |
//!
//! One 7 s step already meets SPEC §1's "about 1e-4 L" except in the sharpest transient
//! (2.4e-4 L); beyond 2 sub-steps the error no longer falls because f32 rounding of the state
//! updates (≈ 1e-5 L per 1000 s, growing with the number of steps) dominates. Default:
//! **2 sub-steps** (≤ 1.8e-5 L over 1400 s in all three cases, 8 force evaluations per step).
//!
//! # Lanes (the collision-risk roll-outs)
//! The CR grid rolls out 121 held inputs on 16 lanes in lock step (8 off x86-64), a lane
//! restarted with the next input as soon as its roll-out ends ([`Dynamics::rollout_lanes`],
//! [`Restarts`]). The trait's default steps each lane with the scalar `step`;
//! the override here runs the same recurrence in *lane form*: one `Lanes<L>` (`[f32; L]`) per
//! quantity (x, y, ψ, u, v, r and every intermediate of the force model), every operation an
//! index loop over the lanes, which LLVM turns into SIMD instructions (SSE2 on the default
//! x86-64 target: 4 f32 or 2 f64 a register).
//!
//! There is **one definition of the equations**: `forces_in`, `accel_in`, `rates` and RK4 are
//! generic over a private `Real` scalar, f32 for `step`, `Lanes<L>` for the lanes (and f64 for
//! the accuracy test's reference). Their two branches (the small-speed guard and the
//! sign-dependent C_2, γ_R) are selects, `Real::if_gt`, which pick the same value as the `if`
//! they replaced. sin δ and cos δ are taken once per step (once per roll-out in lanes) instead of
//! in each of the 8 force evaluations: the same values.
//!
//! The lanes **agree with** `step` rather than matching its bits: each lane performs the same
//! f32 operations in the same order (IEEE `+ − × ÷` and `sqrt` round the same in SIMD as in
//! scalar code; Rust does not contract into FMA), but sin/cos, atan2 and exp are
//! [`crate::math::lanes`]' f32 polynomials, within 1–3 ulp of the correctly rounded value
//! (libm's are within 1), because libm's own algorithms restated in lanes (f64 kernels, every
//! range reduced in every lane) took two thirds of the lanes' time. A roll-out that grazes the
//! collision distance could therefore end on the other side of it; over 10⁴ generated ship
//! scenarios none did (the CR equal on all of them, test `ship_cr_lanes` in veer-host, which
//! holds it to ≥ 99.9 % equal and never more than one hit apart). `step` itself, the episode and
//! the firmware are unchanged. Figures: docs/benchmarks.md, "KVLCC2 collision risk in lanes".
//!
//! # Wider registers
//! With veer-core's `std` feature (every host crate enables it) on x86-64, the lane roll-out
//! is compiled twice: for the target's own features (SSE2 on the default target) and, in a
//! `#[target_feature(enable = "avx2")]` function, for AVX2 (8 f32 or 4 f64 a register). The
//! AVX2 one is taken when `std::is_x86_feature_detected!("avx2")` says the CPU has it (std
//! detects once and caches). Detection needs std, so `no_std` builds (firmware) and the
//! default-feature `cargo bench -p veer-core` take the baseline path; the bench of the AVX2 path
//! is `cargo bench -p veer-core --features std --bench core -- kvlcc2`.
//!
//! Both paths compute the **same bits**: the code is the same (the polynomials included), only
//! the register width differs, and FMA is not enabled (Rust never contracts `a * b + c`, so it
//! could not change a result, but leaving it out makes that plain). Test `avx2_lanes_equal_baseline_lanes`
//! (`cargo test -p veer-core --features std`) and `ship_cr_lanes` in veer-host (which has std)
//! check it. An AVX-512F variant was measured and dropped: 1.2× *slower* than AVX2 on the
//! AVX-512 Xeon of docs/benchmarks.md with the exact lane math, 1.5× with the polynomials.

use super::{rk4, Dynamics, Restarts};
use crate::math::{abs, atan2, cos, deg, exp, lanes, sin, sqrt};
use crate::preset::{Interval, Preset, RiskProfile};
use crate::state::State;
use core::f32::consts::PI;
use core::ops::{Add, Div, Mul, Neg, Sub};

/// The MMG parameters of KVLCC2, full scale (SPEC §2; Yasukawa & Yoshimura 2015, Tables 1–3).
/// Primed coefficients are non-dimensional (forces on ½ρLdU², moments on ½ρL²dU², masses on
/// ½ρL²d, inertias on ½ρL⁴d, lengths on L_pp).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Kvlcc2Params {
    /// Length between perpendiculars L_pp, m.
    pub l_pp: f32,
    /// Breadth B, m (documentation only: no equation of the 3-DoF model uses it).
    pub b: f32,
    /// Draught d, m.
    pub d: f32,
    /// Displacement volume ∇, m³.
    pub displacement: f32,
    /// Water density ρ, kg/m³.
    pub rho: f32,
    /// Longitudinal position of the centre of gravity from midship x_G, m (forward positive).
    pub x_g: f32,
    /// Block coefficient C_b (documentation only).
    pub c_b: f32,
    /// Propeller diameter D_P, m.
    pub d_p: f32,
    /// Rudder span H_R, m.
    pub h_r: f32,
    /// Rudder area A_R, m².
    pub a_r: f32,
    /// Yaw radius of gyration about the centre of gravity as a fraction of L_pp
    /// (I_zG = m (k L_pp)², SPEC: 0.25).
    pub gyradius: f32,
    /// Added mass in surge m'_x (on ½ρL²d).
    pub m_x: f32,
    /// Added mass in sway m'_y (on ½ρL²d).
    pub m_y: f32,
    /// Added yaw moment of inertia J'_z (on ½ρL⁴d).
    pub j_z: f32,
    /// Straight-ahead resistance coefficient R'_0.
    pub r_0: f32,
    /// Hull surge derivative X'_vv.
    pub x_vv: f32,
    /// Hull surge derivative X'_vr.
    pub x_vr: f32,
    /// Hull surge derivative X'_rr.
    pub x_rr: f32,
    /// Hull surge derivative X'_vvvv.
    pub x_vvvv: f32,
    /// Hull sway derivative Y'_v.
    pub y_v: f32,
    /// Hull sway derivative Y'_r.
    pub y_r: f32,
    /// Hull sway derivative Y'_vvv.
    pub y_vvv: f32,
    /// Hull sway derivative Y'_vvr.
    pub y_vvr: f32,
    /// Hull sway derivative Y'_vrr.
    pub y_vrr: f32,
    /// Hull sway derivative Y'_rrr.
    pub y_rrr: f32,
    /// Hull yaw derivative N'_v.
    pub n_v: f32,
    /// Hull yaw derivative N'_r.
    pub n_r: f32,
    /// Hull yaw derivative N'_vvv.
    pub n_vvv: f32,
    /// Hull yaw derivative N'_vvr.
    pub n_vvr: f32,
    /// Hull yaw derivative N'_vrr.
    pub n_vrr: f32,
    /// Hull yaw derivative N'_rrr.
    pub n_rrr: f32,
    /// Thrust deduction factor t_P.
    pub t_p: f32,
    /// Wake fraction in straight motion w_P0.
    pub w_p0: f32,
    /// Longitudinal propeller position x'_P (on L_pp).
    pub x_p: f32,
    /// Open-water thrust coefficient k_0 of K_T(J) = k_0 + k_1 J + k_2 J².
    pub k_0: f32,
    /// Open-water thrust coefficient k_1.
    pub k_1: f32,
    /// Open-water thrust coefficient k_2.
    pub k_2: f32,
    /// Wake-change coefficient C_1 in 1 − exp(−C_1 |β_P|).
    pub c_1: f32,
    /// Wake-change coefficient C_2 for β_P > 0.
    pub c_2_plus: f32,
    /// Wake-change coefficient C_2 for β_P ≤ 0.
    pub c_2_minus: f32,
    /// Steering resistance deduction factor t_R.
    pub t_r: f32,
    /// Rudder-force increase factor a_H.
    pub a_h: f32,
    /// Position of the additional lateral force x'_H (on L_pp).
    pub x_h: f32,
    /// Rudder position x'_R (on L_pp); the lever arm of N_R is x'_R · L_pp, dimensional.
    pub x_r: f32,
    /// Ratio of wake fractions at propeller and rudder ε.
    pub epsilon: f32,
    /// Propeller-induced flow experimental constant κ.
    pub kappa: f32,
    /// Effective longitudinal rudder position l'_R (on L_pp), for β_R = β − l'_R r'.
    pub l_r: f32,
    /// Rudder lift gradient coefficient f_α.
    pub f_alpha: f32,
    /// Flow-straightening coefficient γ_R for β_R > 0.
    pub gamma_r_plus: f32,
    /// Flow-straightening coefficient γ_R for β_R ≤ 0.
    pub gamma_r_minus: f32,
    /// Speed U (m/s) at or below which the hull and wake use v' = r' = 0 (see the module doc);
    /// default 1e-3.
    pub u_min: f32,
    /// Bound on |r'| = |r| L / U used in the hull and wake terms (see the module doc); default 2.
    pub r_prime_max: f32,
}

impl Default for Kvlcc2Params {
    fn default() -> Self {
        Kvlcc2Params {
            l_pp: 320.0,
            b: 58.0,
            d: 20.8,
            displacement: 312_600.0,
            rho: 1025.0,
            x_g: 11.2,
            c_b: 0.810,
            d_p: 9.86,
            h_r: 15.80,
            a_r: 112.5,
            gyradius: 0.25,
            m_x: 0.022,
            m_y: 0.223,
            j_z: 0.011,
            r_0: 0.022,
            x_vv: -0.040,
            x_vr: 0.002,
            x_rr: 0.011,
            x_vvvv: 0.771,
            y_v: -0.315,
            y_r: 0.083,
            y_vvv: -1.607,
            y_vvr: 0.379,
            y_vrr: -0.391,
            y_rrr: 0.008,
            n_v: -0.137,
            n_r: -0.049,
            n_vvv: -0.030,
            n_vvr: -0.294,
            n_vrr: 0.055,
            n_rrr: -0.013,
            t_p: 0.220,
            w_p0: 0.40,
            x_p: -0.48,
            k_0: 0.2931,
            k_1: -0.2753,
            k_2: -0.1385,
            c_1: 2.0,
            c_2_plus: 1.6,
            c_2_minus: 1.1,
            t_r: 0.387,
            a_h: 0.312,
            x_h: -0.464,
            x_r: -0.5,
            epsilon: 1.09,
            kappa: 0.50,
            l_r: -0.710,
            f_alpha: 2.747,
            gamma_r_plus: 0.640,
            gamma_r_minus: 0.395,
            u_min: 1e-3,
            r_prime_max: 2.0,
        }
    }
}

/// KVLCC2 MMG model: parameters, action mapping, integration and SPEC §2 constants.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Kvlcc2 {
    /// Hydrodynamic and geometric parameters.
    pub params: Kvlcc2Params,
    /// n_P,max, 1/s: a_u ∈ [−1, 1] maps to n_P = (a_u + 1)/2 · n_P,max (SPEC: 2).
    pub n_p_max: f32,
    /// δ_max, rad: δ = a_r · δ_max (SPEC: 20°).
    pub delta_max: f32,
    /// RK4 sub-steps per `preset.dt` (default 2, see the module doc; 0 is treated as 1).
    pub substeps: u32,
    /// SPEC §2 constants.
    pub preset: Preset,
}

/// KVLCC2 input.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Kvlcc2Input {
    /// Propeller revolutions n_P, 1/s.
    pub n_p: f32,
    /// Rudder angle δ, rad (positive: starboard, makes r > 0).
    pub delta: f32,
}

impl Default for Kvlcc2 {
    fn default() -> Self {
        Kvlcc2 {
            params: Kvlcc2Params::default(),
            n_p_max: 2.0,
            delta_max: deg(20.0),
            substeps: 2,
            preset: Preset {
                name: "kvlcc2",
                dt: 7.0,
                sim_steps_per_action: 2,
                r_coll: 300.0,
                u_scale: 8.0,
                r_scale: 0.005,
                d_scale: 2000.0,
                t_scale: 1400.0,
                t_lim: 840.0,
                u0: Interval::new(4.0, 8.0),
                r0: Interval::new(-4e-3, 4e-3),
                obstacle_speed: Interval::new(0.0, 8.0),
                observe_v: true,
                profile: RiskProfile::Authors,
                aim_action: 1.0,
            },
        }
    }
}

/// The scalar the force model is evaluated in: f32 for the model itself, [`Lanes`] of f32 for
/// the collision-risk roll-outs, f64 only for the tight reference of the sub-step accuracy test.
///
/// Comparisons are selects ([`Real::if_gt`], [`Real::max`], [`Real::min`]) rather than `if`, so
/// that one definition of the equations serves a scalar and a lane of `L` values alike.
trait Real:
    Copy
    + From<f32>
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    fn c(x: f32) -> Self {
        Self::from(x)
    }
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    /// (sin, cos); the lanes share one argument reduction.
    fn sin_cos(self) -> (Self, Self) {
        (self.sin(), self.cos())
    }
    fn sqrt(self) -> Self;
    fn exp(self) -> Self;
    fn abs(self) -> Self;
    fn atan2(self, x: Self) -> Self;
    /// `if self > than { then } else { otherwise }`, per lane.
    fn if_gt(self, than: Self, then: Self, otherwise: Self) -> Self;
    /// `if self >= other { self } else { other }`, per lane.
    fn max(self, other: Self) -> Self;
    /// `if self <= other { self } else { other }`, per lane.
    fn min(self, other: Self) -> Self;
}

/// The comparisons of [`Real`] for a `PartialOrd` scalar.
macro_rules! scalar_selects {
    () => {
        #[inline]
        fn if_gt(self, than: Self, then: Self, otherwise: Self) -> Self {
            if self > than {
                then
            } else {
                otherwise
            }
        }
        #[inline]
        fn max(self, other: Self) -> Self {
            if self >= other {
                self
            } else {
                other
            }
        }
        #[inline]
        fn min(self, other: Self) -> Self {
            if self <= other {
                self
            } else {
                other
            }
        }
    };
}

impl Real for f32 {
    #[inline]
    fn sin(self) -> Self {
        sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        cos(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        sqrt(self)
    }
    #[inline]
    fn exp(self) -> Self {
        exp(self)
    }
    #[inline]
    fn abs(self) -> Self {
        abs(self)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        atan2(self, x)
    }
    scalar_selects!();
}

#[cfg(test)]
impl Real for f64 {
    fn sin(self) -> Self {
        libm::sin(self)
    }
    fn cos(self) -> Self {
        libm::cos(self)
    }
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    fn exp(self) -> Self {
        libm::exp(self)
    }
    fn abs(self) -> Self {
        libm::fabs(self)
    }
    fn atan2(self, x: Self) -> Self {
        libm::atan2(self, x)
    }
    scalar_selects!();
}

/// `L` f32 values evaluated together: every operation is an index loop over the lanes (which
/// LLVM vectorises), every function is [`crate::math::lanes`], the lane form of
/// [`crate::math`] (f32 polynomials within a few ulp of it).
#[derive(Debug, Clone, Copy)]
struct Lanes<const L: usize>([f32; L]);

impl<const L: usize> From<f32> for Lanes<L> {
    #[inline(always)]
    fn from(x: f32) -> Self {
        Lanes([x; L])
    }
}

impl<const L: usize> Lanes<L> {
    /// `f(a, b)` lane by lane.
    #[inline(always)]
    fn zip(self, b: Self, f: impl Fn(f32, f32) -> f32) -> Self {
        let mut out = self.0;
        for (o, &b) in out.iter_mut().zip(&b.0) {
            *o = f(*o, b);
        }
        Lanes(out)
    }

    /// Sets lane `i` (a restarted roll-out's); an index ≥ L is ignored.
    #[inline(always)]
    fn set(&mut self, i: usize, x: f32) {
        if let Some(v) = self.0.get_mut(i) {
            *v = x;
        }
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const L: usize> $tr for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, b: Self) -> Self {
                self.zip(b, |a, b| a $op b)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const L: usize> Neg for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Lanes(self.0.map(|a| -a))
    }
}

impl<const L: usize> Real for Lanes<L> {
    #[inline(always)]
    fn sin(self) -> Self {
        Lanes(lanes::sin(&self.0))
    }
    #[inline(always)]
    fn cos(self) -> Self {
        Lanes(lanes::cos(&self.0))
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = lanes::sin_cos(&self.0);
        (Lanes(s), Lanes(c))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Lanes(lanes::sqrt(&self.0))
    }
    #[inline(always)]
    fn exp(self) -> Self {
        Lanes(lanes::exp(&self.0))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Lanes(lanes::abs(&self.0))
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        Lanes(lanes::atan2(&self.0, &x.0))
    }
    #[inline(always)]
    fn if_gt(self, than: Self, then: Self, otherwise: Self) -> Self {
        let mut out = otherwise.0;
        for (((o, &a), &b), &t) in out.iter_mut().zip(&self.0).zip(&than.0).zip(&then.0) {
            *o = if a > b { t } else { *o };
        }
        Lanes(out)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        self.zip(other, |a, b| if a >= b { a } else { b })
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        self.zip(other, |a, b| if a <= b { a } else { b })
    }
}

/// The held input of a roll-out, with the sine and cosine of the rudder angle taken once.
struct Held<T> {
    /// Propeller revolutions n_P, 1/s.
    n: T,
    /// Rudder angle δ, rad.
    delta: T,
    /// sin δ.
    sin_delta: T,
    /// cos δ.
    cos_delta: T,
}

impl<T: Real> Held<T> {
    fn new(n: T, delta: T) -> Self {
        Held {
            n,
            delta,
            sin_delta: delta.sin(),
            cos_delta: delta.cos(),
        }
    }
}

/// Dimensional constants derived once per step from [`Kvlcc2Params`].
struct Derived<T> {
    /// m + m_x.
    m_xx: T,
    /// m + m_y.
    m_yy: T,
    /// x_G m.
    xg_m: T,
    /// I_zG + x_G² m + J_z.
    i_zz: T,
    /// Determinant of the sway/yaw mass matrix.
    det: T,
    /// ½ρLd (hull forces on U²).
    q_force: T,
    /// ½ρL²d (hull moment on U²).
    q_moment: T,
    /// ρ D_P⁴.
    rho_d4: T,
    /// 8 / (ρ π D_P²).
    q_thrust: T,
    /// ½ρ A_R f_α.
    q_rudder: T,
    /// η = D_P / H_R.
    eta: T,
    /// Yaw lever of the rudder normal force, x_R + a_H x_H (m).
    lever: T,
}

impl Kvlcc2 {
    /// Design approach speed, 15.5 kn, m/s.
    pub const DESIGN_SPEED: f32 = 7.97;
    /// Propeller revolutions held in the standard maneuvers (ITTC practice for KVLCC2), 1/s.
    pub const DESIGN_RPS: f32 = 1.75;

    fn derived<T: Real>(&self) -> Derived<T> {
        let p = &self.params;
        let c = T::c;
        let l = c(p.l_pp);
        let rho = c(p.rho);
        let m = rho * c(p.displacement);
        let half_rho_l2_d = c(0.5) * rho * l * l * c(p.d);
        let m_xx = m + c(p.m_x) * half_rho_l2_d;
        let m_yy = m + c(p.m_y) * half_rho_l2_d;
        let k_l = c(p.gyradius) * l;
        let i_zg = m * k_l * k_l;
        let j_z = c(p.j_z) * half_rho_l2_d * l * l;
        let x_g = c(p.x_g);
        let xg_m = x_g * m;
        let i_zz = i_zg + x_g * x_g * m + j_z;
        let d_p = c(p.d_p);
        Derived {
            m_xx,
            m_yy,
            xg_m,
            i_zz,
            det: m_yy * i_zz - xg_m * xg_m,
            q_force: c(0.5) * rho * l * c(p.d),
            q_moment: c(0.5) * rho * l * l * c(p.d),
            rho_d4: rho * d_p * d_p * d_p * d_p,
            q_thrust: c(8.0) / (rho * c(PI) * d_p * d_p),
            q_rudder: c(0.5) * rho * c(p.a_r) * c(p.f_alpha),
            eta: d_p / c(p.h_r),
            lever: (c(p.x_r) + c(p.a_h) * c(p.x_h)) * l,
        }
    }

    /// Hydrodynamic forces (X, Y, N) at body velocities (u, v, r) under `input`: surge and sway
    /// force (N) and yaw moment about midship (N m), hull + propeller + rudder.
    pub fn forces(&self, u: f32, v: f32, r: f32, input: &Kvlcc2Input) -> (f32, f32, f32) {
        self.forces_in(
            &self.derived(),
            [u, v, r],
            &Held::new(input.n_p, input.delta),
        )
    }

    /// Body accelerations (u̇, v̇, ṙ) at body velocities (u, v, r) under `input` (the motion
    /// equations of the module doc, sway/yaw solved exactly).
    pub fn accelerations(&self, u: f32, v: f32, r: f32, input: &Kvlcc2Input) -> (f32, f32, f32) {
        self.accel_in(
            &self.derived(),
            [u, v, r],
            &Held::new(input.n_p, input.delta),
        )
    }

    /// Ship mass m = ρ∇, kg.
    pub fn mass(&self) -> f32 {
        self.params.rho * self.params.displacement
    }

    #[inline(always)]
    fn forces_in<T: Real>(&self, k: &Derived<T>, nu: [T; 3], held: &Held<T>) -> (T, T, T) {
        let p = &self.params;
        let c = T::c;
        let (zero, one) = (c(0.0), c(1.0));
        let l = c(p.l_pp);
        let [u, v, r] = nu;
        let (n, delta) = (held.n, held.delta);

        // Hull; v' = r' = 0 at (near) rest and |r'| ≤ r'_max, see the module doc.
        let u2 = u * u + v * v;
        let speed = u2.sqrt();
        let r_max = c(p.r_prime_max);
        let moving = |x: T| speed.if_gt(c(p.u_min), x, zero);
        let (vp, rp) = (
            moving(v / speed),
            moving((r * l / speed).max(-r_max).min(r_max)),
        );
        let (vp2, rp2) = (vp * vp, rp * rp);
        let x_h = k.q_force
            * u2
            * (-c(p.r_0)
                + c(p.x_vv) * vp2
                + c(p.x_vr) * vp * rp
                + c(p.x_rr) * rp2
                + c(p.x_vvvv) * vp2 * vp2);
        let y_h = k.q_force
            * u2
            * (c(p.y_v) * vp
                + c(p.y_r) * rp
                + c(p.y_vvv) * vp2 * vp
                + c(p.y_vvr) * vp2 * rp
                + c(p.y_vrr) * vp * rp2
                + c(p.y_rrr) * rp2 * rp);
        let n_h = k.q_moment
            * u2
            * (c(p.n_v) * vp
                + c(p.n_r) * rp
                + c(p.n_vvv) * vp2 * vp
                + c(p.n_vvr) * vp2 * rp
                + c(p.n_vrr) * vp * rp2
                + c(p.n_rrr) * rp2 * rp);

        // Propeller: wake, then thrust without dividing by n_P.
        let beta = (-v).atan2(u);
        let beta_p = beta - c(p.x_p) * rp;
        let c_2 = beta_p.if_gt(zero, c(p.c_2_plus), c(p.c_2_minus));
        let one_minus_wp =
            c(1.0 - p.w_p0) * (one + (one - (-c(p.c_1) * beta_p.abs()).exp()) * (c_2 - one));
        let u_p = one_minus_wp * u;
        let up_d = u_p / c(p.d_p);
        let thrust = k.rho_d4 * (c(p.k_0) * n * n + c(p.k_1) * n * up_d + c(p.k_2) * up_d * up_d);
        let x_p = c(1.0 - p.t_p) * thrust;

        // Rudder inflow without J_P: u_P √(1 + 8K_T/(πJ²)) = √(u_P² + 8T/(ρπD²)).
        let q = (u_p * u_p + k.q_thrust * thrust).max(zero);
        let jet = u_p + c(p.kappa) * (q.sqrt() - u_p);
        let u_r = c(p.epsilon) * (k.eta * jet * jet + (one - k.eta) * u_p * u_p).sqrt();
        // U β_R = U β − l'_R L r, without r' = rL/U.
        let u_beta_r = speed * beta - c(p.l_r) * l * r;
        let gamma_r = u_beta_r.if_gt(zero, c(p.gamma_r_plus), c(p.gamma_r_minus));
        let v_r = gamma_r * u_beta_r;
        let alpha_r = delta - v_r.atan2(u_r);
        let f_n = k.q_rudder * (u_r * u_r + v_r * v_r) * alpha_r.sin();
        let (sd, cd) = (held.sin_delta, held.cos_delta);
        let x_r = -(c(1.0 - p.t_r) * f_n * sd);
        let y_r = -(c(1.0 + p.a_h) * f_n * cd);
        let n_r = -(k.lever * f_n * cd);

        (x_h + x_r + x_p, y_h + y_r, n_h + n_r)
    }

    #[inline(always)]
    fn accel_in<T: Real>(&self, k: &Derived<T>, nu: [T; 3], held: &Held<T>) -> (T, T, T) {
        let [u, v, r] = nu;
        let (x, y, m) = self.forces_in(k, nu, held);
        let du = (x + k.m_yy * v * r + k.xg_m * r * r) / k.m_xx;
        // [m+m_y, x_G m; x_G m, I_zz] (v̇, ṙ) = (b1, b2), Cramer's rule.
        let b1 = y - k.m_xx * u * r;
        let b2 = m - k.xg_m * u * r;
        let dv = (k.i_zz * b1 - k.xg_m * b2) / k.det;
        let dr = (k.m_yy * b2 - k.xg_m * b1) / k.det;
        (du, dv, dr)
    }

    /// Rates of the 6-vector (x, y, ψ, u, v, r).
    #[inline(always)]
    fn rates<T: Real>(&self, k: &Derived<T>, s: &[T; 6], held: &Held<T>) -> [T; 6] {
        let [_, _, psi, u, v, r] = *s;
        let (du, dv, dr) = self.accel_in(k, [u, v, r], held);
        let (sp, cp) = psi.sin_cos();
        [u * cp - v * sp, u * sp + v * cp, r, du, dv, dr]
    }
}

impl Dynamics for Kvlcc2 {
    type Input = Kvlcc2Input;

    fn preset(&self) -> &Preset {
        &self.preset
    }

    /// n_P = (a_u + 1)/2 · n_P,max, δ = a_r · δ_max (SPEC §2).
    fn input_at(&self, au: f32, ar: f32) -> Kvlcc2Input {
        Kvlcc2Input {
            n_p: 0.5 * (au + 1.0) * self.n_p_max,
            delta: ar * self.delta_max,
        }
    }

    /// `substeps` classical RK4 steps of `preset.dt / substeps` over (x, y, ψ, u, v, r).
    fn step(&self, s: &State, input: &Kvlcc2Input) -> State {
        let k = self.derived::<f32>();
        let held = Held::new(input.n_p, input.delta);
        let n = self.substeps.max(1);
        let h = self.preset.dt / n as f32;
        let mut y = [
            s.pose.x, s.pose.y, s.pose.psi, s.twist.u, s.twist.v, s.twist.r,
        ];
        for _ in 0..n {
            y = rk4(&y, h, |y| self.rates(&k, y, &held));
        }
        let [x, yy, psi, u, v, r] = y;
        State::new(x, yy, psi, u, v, r)
    }

    /// The same recurrence as [`Dynamics::step`] in lane form (module doc "Lanes"): one
    /// [`Lanes`] per quantity of the 6-vector, the same equations, each lane within a few ulp
    /// of `step` (the lane math's polynomials).
    ///
    /// With the `std` feature on x86-64, the lane loops are compiled a second time for AVX2,
    /// taken at run time when the CPU has it (module doc "Wider registers"); the bits are the
    /// same on either path.
    fn rollout_lanes<const L: usize, F>(
        &self,
        start: &State,
        inputs: &[Kvlcc2Input; L],
        steps: u32,
        visit: F,
    ) -> bool
    where
        F: FnMut(u32, &[f32; L], &[f32; L], &[f32; L], &mut Restarts<Kvlcc2Input, L>) -> bool,
    {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (run-time check just above; std caches the answer).
            #[allow(unsafe_code)]
            return unsafe { self.rollout_avx2(start, inputs, steps, visit) };
        }
        self.rollout_in(start, inputs, steps, visit)
    }
}

/// The lane roll-out itself, expanded into each register-set variant. A function only runs
/// with the features of the function it was *compiled* in, so everything the lanes do must end
/// up inside `rollout_avx2`: `rates`, `accel_in`, `forces_in` and `rk4` are `#[inline(always)]`,
/// and this is a macro rather than a function so that the RK4 closure is written inside the
/// `#[target_feature]` function (a closure takes the target features of the function it is
/// written in), whether or not LLVM inlines it into its four call sites.
macro_rules! rollout_body {
    ($ship:expr, $start:expr, $inputs:expr, $steps:expr, $visit:expr) => {{
        let (ship, inputs, mut visit): (&Kvlcc2, &[Kvlcc2Input; L], F) = ($ship, $inputs, $visit);
        let k = ship.derived::<Lanes<L>>();
        let mut held = Held {
            n: Lanes(inputs.map(|i| i.n_p)),
            delta: Lanes(inputs.map(|i| i.delta)),
            sin_delta: Lanes(inputs.map(|i| sin(i.delta))),
            cos_delta: Lanes(inputs.map(|i| cos(i.delta))),
        };
        let n = ship.substeps.max(1);
        let h = ship.preset.dt / n as f32;
        let (p, t) = (&$start.pose, &$start.twist);
        let y0 = [p.x, p.y, p.psi, t.u, t.v, t.r];
        let mut y = y0.map(Lanes::<L>::from);
        let mut restarts = Restarts::default();
        let mut stopped = false;
        for step in 1..=$steps {
            for _ in 0..n {
                y = rk4(&y, h, |y| ship.rates(&k, y, &held));
            }
            let [x, yy, psi, ..] = &y;
            if visit(step, &x.0, &yy.0, &psi.0, &mut restarts) {
                stopped = true;
                break;
            }
            // A restarted lane: the start state and the held input's terms, as at the top.
            restarts.apply(|i, input: Kvlcc2Input| {
                held.n.set(i, input.n_p);
                held.delta.set(i, input.delta);
                held.sin_delta.set(i, sin(input.delta));
                held.cos_delta.set(i, cos(input.delta));
                for (q, &v) in y.iter_mut().zip(&y0) {
                    q.set(i, v);
                }
            });
        }
        stopped
    }};
}

impl Kvlcc2 {
    /// The lane roll-out on the target's own features (SSE2 on the default x86-64 target).
    fn rollout_in<const L: usize, F>(
        &self,
        start: &State,
        inputs: &[Kvlcc2Input; L],
        steps: u32,
        visit: F,
    ) -> bool
    where
        F: FnMut(u32, &[f32; L], &[f32; L], &[f32; L], &mut Restarts<Kvlcc2Input, L>) -> bool,
    {
        rollout_body!(self, start, inputs, steps, visit)
    }

    /// [`Kvlcc2::rollout_in`] compiled for AVX2. FMA is deliberately not enabled: Rust never
    /// contracts `a * b + c` into one, so it would change nothing, and leaving it out makes
    /// that plain.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    #[target_feature(enable = "avx2")]
    #[allow(unsafe_code)]
    unsafe fn rollout_avx2<const L: usize, F>(
        &self,
        start: &State,
        inputs: &[Kvlcc2Input; L],
        steps: u32,
        visit: F,
    ) -> bool
    where
        F: FnMut(u32, &[f32; L], &[f32; L], &[f32; L], &mut Restarts<Kvlcc2Input, L>) -> bool,
    {
        rollout_body!(self, start, inputs, steps, visit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::Action;
    extern crate std;

    fn ship() -> Kvlcc2 {
        Kvlcc2::default()
    }

    fn run(m: &Kvlcc2, s0: State, input: Kvlcc2Input, steps: u32) -> State {
        let mut s = s0;
        for _ in 0..steps {
            s = m.step(&s, &input);
        }
        s
    }

    #[test]
    fn at_rest_without_input_stays_at_rest() {
        let m = ship();
        let s0 = State::new(10.0, -5.0, 0.3, 0.0, 0.0, 0.0);
        let s = run(&m, s0, Kvlcc2Input::default(), 50);
        assert_eq!(s, s0);
        let (x, y, n) = m.forces(
            0.0,
            0.0,
            0.0,
            &Kvlcc2Input {
                n_p: 0.0,
                delta: 0.5,
            },
        );
        assert_eq!((x, y, n), (0.0, 0.0, 0.0));
    }

    #[test]
    fn zero_revolutions_and_zero_surge_are_finite() {
        let m = ship();
        for &(u, v, r, n, d) in &[
            (0.0, 0.0, 0.0, 2.0, 0.3),
            (0.0, 0.5, 0.0, 1.0, -0.3),
            (0.0, 0.0, 0.01, 0.0, 0.3),
            (8.0, 0.0, 0.0, 0.0, 0.35),
            (0.0, 0.0, 1e-4, 0.0, 0.0),
            (1e-4, 1e-5, 1e-3, 0.0, 0.2),
            (2e-3, 0.0, 0.02, 0.0, 0.0),
            (-1.0, 0.2, 0.001, 1.0, 0.2),
            (8.0, -2.0, 0.02, 2.0, -0.35),
        ] {
            let input = Kvlcc2Input { n_p: n, delta: d };
            let (du, dv, dr) = m.accelerations(u, v, r, &input);
            assert!(
                du.is_finite() && dv.is_finite() && dr.is_finite(),
                "{u} {v} {r} {n} {d}"
            );
            let mut s = State::new(0.0, 0.0, 0.0, u, v, r);
            for _ in 0..200 {
                s = m.step(&s, &input);
                assert!(s.is_finite(), "from {u} {v} {r} {n} {d}: {s:?}");
            }
        }
        // Propeller from rest: the ship starts moving ahead.
        let s = run(
            &m,
            State::default(),
            Kvlcc2Input {
                n_p: 1.75,
                delta: 0.0,
            },
            10,
        );
        assert!(s.twist.u > 0.0 && s.pose.x > 0.0);
    }

    #[test]
    fn rudder_sign_and_mirror_symmetry() {
        let s0 = State::new(0.0, 0.0, 0.0, 7.97, 0.0, 0.0);
        let stbd = Kvlcc2Input {
            n_p: 1.75,
            delta: deg(20.0),
        };
        let port = Kvlcc2Input {
            n_p: 1.75,
            delta: deg(-20.0),
        };
        // KVLCC2 itself is asymmetric (C_2 and γ_R depend on the sign of β_P, β_R), so with the
        // SPEC parameters only the signs mirror: positive rudder turns to starboard, r > 0.
        let m = ship();
        let a = run(&m, s0, stbd, 30);
        let b = run(&m, s0, port, 30);
        assert!(
            a.twist.r > 0.0 && a.pose.psi > 0.0 && a.pose.y > 0.0,
            "{a:?}"
        );
        assert!(
            b.twist.r < 0.0 && b.pose.psi < 0.0 && b.pose.y < 0.0,
            "{b:?}"
        );
        assert!(
            a.twist.v < 0.0 && b.twist.v > 0.0,
            "drift outwards: {a:?} {b:?}"
        );
        assert!((a.twist.r + b.twist.r).abs() < 0.15 * a.twist.r);
        // With the sign-dependent coefficients made equal the model is exactly mirror-symmetric.
        let mut sym = ship();
        sym.params.c_2_minus = sym.params.c_2_plus;
        sym.params.gamma_r_minus = sym.params.gamma_r_plus;
        let a = run(&sym, s0, stbd, 30);
        let b = run(&sym, s0, port, 30);
        let close = |p: f32, q: f32| (p - q).abs() <= 1e-5 * (1.0 + p.abs());
        assert!(
            close(a.pose.x, b.pose.x) && close(a.pose.y, -b.pose.y),
            "{a:?} {b:?}"
        );
        assert!(close(a.pose.psi, -b.pose.psi) && close(a.twist.u, b.twist.u));
        assert!(close(a.twist.v, -b.twist.v) && close(a.twist.r, -b.twist.r));
    }

    #[test]
    fn decelerates_without_propeller() {
        let m = ship();
        let mut s = State::new(0.0, 0.0, 0.0, 8.0, 0.0, 0.0);
        let mut last = s.twist.u;
        for _ in 0..100 {
            s = m.step(
                &s,
                &Kvlcc2Input {
                    n_p: 0.0,
                    delta: 0.0,
                },
            );
            assert!(s.twist.u < last && s.twist.u > 0.0, "{s:?}");
            last = s.twist.u;
        }
        assert!(s.twist.v == 0.0 && s.twist.r == 0.0 && s.pose.y == 0.0);
        assert!(last < 6.0, "{last}");
    }

    /// The AVX2 roll-out gives the bits of the baseline one (module doc "Wider registers").
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    #[test]
    fn avx2_lanes_equal_baseline_lanes() {
        if !std::is_x86_feature_detected!("avx2") {
            std::eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let m = ship();
        let inputs: [Kvlcc2Input; 16] = core::array::from_fn(|i| {
            m.input_at(i as f32 / 7.5 - 1.0, ((i * 5) % 16) as f32 / 7.5 - 1.0)
        });
        for s0 in [
            State::new(0.0, 0.0, 0.3, 7.0, 0.0, 1e-3),
            State::new(-50.0, 20.0, -2.0, 4.0, -0.2, -4e-3),
            State::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        ] {
            let mut runs = [std::vec::Vec::new(), std::vec::Vec::new()];
            for (wide, out) in [false, true].into_iter().zip(&mut runs) {
                let visit =
                    |_, x: &[f32; 16], y: &[f32; 16], p: &[f32; 16], _: &mut Restarts<_, 16>| {
                        out.extend(x.iter().chain(y).chain(p).map(|v| v.to_bits()));
                        false
                    };
                if wide {
                    // SAFETY: the CPU has AVX2 (checked above).
                    #[allow(unsafe_code)]
                    unsafe {
                        m.rollout_avx2(&s0, &inputs, 120, visit)
                    };
                } else {
                    m.rollout_in(&s0, &inputs, 120, visit);
                }
            }
            assert_eq!(runs[0].len(), 120 * 48);
            assert!(
                runs[0] == runs[1],
                "AVX2 lanes differ from the baseline from {s0:?}"
            );
        }
    }

    #[test]
    fn action_mapping() {
        let m = ship();
        let i = m.input(Action::new(-1.0, 1.0).unwrap_or_default());
        assert_eq!(i.n_p, 0.0);
        assert!((i.delta - deg(20.0)).abs() < 1e-7);
        let i = m.input(Action::new(1.0, -0.5).unwrap_or_default());
        assert_eq!(i.n_p, 2.0);
        assert!((i.delta + deg(10.0)).abs() < 1e-7);
    }

    #[test]
    fn straight_run_reaches_design_speed() {
        let m = ship();
        let input = Kvlcc2Input {
            n_p: Kvlcc2::DESIGN_RPS,
            delta: 0.0,
        };
        let s = run(&m, State::new(0.0, 0.0, 0.0, 7.0, 0.0, 0.0), input, 1000);
        assert!(
            (s.twist.u - Kvlcc2::DESIGN_SPEED).abs() < 0.02 * Kvlcc2::DESIGN_SPEED,
            "{s:?}"
        );
        let (du, _, _) = m.accelerations(s.twist.u, 0.0, 0.0, &input);
        assert!(du.abs() < 1e-6, "{du}");
    }

    /// f64 RK4 reference of the same equations: `steps` steps of `h` from `y`.
    fn reference(m: &Kvlcc2, y: [f64; 6], input: &Kvlcc2Input, h: f64, steps: u32) -> [f64; 6] {
        let k = m.derived::<f64>();
        let held = Held::new(f64::from(input.n_p), f64::from(input.delta));
        let f = |y: &[f64; 6]| m.rates(&k, y, &held);
        let axpy = |a: &[f64; 6], s: f64, b: &[f64; 6]| -> [f64; 6] {
            let mut o = *a;
            for (oi, bi) in o.iter_mut().zip(b) {
                *oi += s * bi;
            }
            o
        };
        let mut y = y;
        for _ in 0..steps {
            let k1 = f(&y);
            let k2 = f(&axpy(&y, 0.5 * h, &k1));
            let k3 = f(&axpy(&y, 0.5 * h, &k2));
            let k4 = f(&axpy(&y, h, &k3));
            for ((((yi, a), b), c), d) in y.iter_mut().zip(&k1).zip(&k2).zip(&k3).zip(&k4) {
                *yi += h / 6.0 * (a + 2.0 * b + 2.0 * c + d);
            }
        }
        y
    }

    /// The sub-step accuracy study quoted in the module doc: largest midship position error of
    /// the f32 model against an f64 RK4 reference at 0.05 s, at the common 7 s samples, 1400 s.
    /// Not with `micromath`: its approximate trigonometry (≈1e-3 abs.) is a model change of
    /// its own, far above the integration error this test measures.
    #[cfg(not(feature = "micromath"))]
    #[test]
    fn rk4_substep_accuracy() {
        let cases = [
            (
                Kvlcc2Input {
                    n_p: 1.75,
                    delta: deg(35.0),
                },
                State::new(0.0, 0.0, 0.0, 7.97, 0.0, 0.0),
            ),
            (
                Kvlcc2Input {
                    n_p: 2.0,
                    delta: deg(-20.0),
                },
                State::new(0.0, 0.0, 0.0, 6.0, 0.0, 0.003),
            ),
            (
                Kvlcc2Input {
                    n_p: 0.0,
                    delta: deg(20.0),
                },
                State::new(0.0, 0.0, 0.0, 4.0, 0.0, -0.004),
            ),
        ];
        for (input, s0) in cases {
            for (substeps, bound) in [(1u32, 4e-4f32), (2, 5e-5), (4, 5e-5), (7, 1.5e-4)] {
                let m = Kvlcc2 { substeps, ..ship() };
                let mut a = s0;
                let mut b = [
                    s0.pose.x,
                    s0.pose.y,
                    s0.pose.psi,
                    s0.twist.u,
                    s0.twist.v,
                    s0.twist.r,
                ]
                .map(f64::from);
                let mut err = 0.0f64;
                for _ in 0..200 {
                    a = m.step(&a, &input);
                    b = reference(&m, b, &input, 0.05, 140);
                    let [bx, by, ..] = b;
                    err = err.max(libm::hypot(
                        f64::from(a.pose.x) - bx,
                        f64::from(a.pose.y) - by,
                    ));
                }
                let rel = err as f32 / m.params.l_pp;
                std::eprintln!(
                    "rk4 accuracy {input:?}, {substeps} sub-steps: {err:.4} m = {rel:.1e} L"
                );
                assert!(rel < bound, "substeps {substeps}: {err} m = {rel} L");
            }
        }
    }
}
