//! Per-model constants (SPEC §2): scales, sampling ranges, collision radius, risk horizon, timing,
//! and the [`RiskProfile`] that turns them into the collision rule (SPEC §4–6).
//!
//! Each dynamics model carries one [`Preset`] as a public field, built by its `Default`, so every
//! value of SPEC §2 lives in exactly one place per model and can still be changed by a user.
//!
//! # One collision rule
//! [`Preset::collides`] is the one test of "the agent is in collision with an obstacle": the
//! episode, the collision-risk grid and the baseline box all call it, with the same arithmetic
//! (squared centre distance against the squared [`Preset::collision_distance`]), so CR and the
//! episode cannot disagree at the boundary.

/// A closed interval [lo, hi].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Interval {
    /// Lower bound.
    pub lo: f32,
    /// Upper bound.
    pub hi: f32,
}

impl Interval {
    /// [lo, hi].
    pub const fn new(lo: f32, hi: f32) -> Self {
        Interval { lo, hi }
    }

    /// The point at fraction `t` ∈ [0, 1] of the interval.
    pub fn lerp(&self, t: f32) -> f32 {
        self.lo + (self.hi - self.lo) * t
    }

    /// Whether `x` lies in [lo, hi].
    pub fn contains(&self, x: f32) -> bool {
        self.lo <= x && x <= self.hi
    }
}

/// How collisions, the collision-risk roll-outs and the placement of generated obstacles are
/// defined (SPEC §4–5). Written into every scenario file; a file is only read under its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum RiskProfile {
    /// The rule of the authors' published scenario files (the default): collision = centre
    /// distance < R_coll; each CR roll-out runs until every obstacle recedes, |ψ − ψ₀| > π, or
    /// 3·t_lim; obstacles aimed one R_coll ahead of a continuous-action roll-out at t_m = t_lim.
    #[default]
    Authors,
    /// The paper's sentence read literally: centre distance < 2·R_coll, a fixed horizon t_lim,
    /// obstacles met on a grid trajectory at t_c ~ U[0.2, 1]·t_lim.
    PaperText,
}

impl RiskProfile {
    /// Both profiles, the default first.
    pub const ALL: [RiskProfile; 2] = [RiskProfile::Authors, RiskProfile::PaperText];

    /// The name the CLI and the docs use (`authors`, `paper-text`).
    pub const fn name(self) -> &'static str {
        match self {
            RiskProfile::Authors => "authors",
            RiskProfile::PaperText => "paper-text",
        }
    }

    /// The profile of a name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The byte scenario files store (0 = `paper-text`, what format version 1 files hold).
    pub const fn code(self) -> u8 {
        match self {
            RiskProfile::PaperText => 0,
            RiskProfile::Authors => 1,
        }
    }

    /// The profile of a stored byte.
    pub const fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(RiskProfile::PaperText),
            1 => Some(RiskProfile::Authors),
            _ => None,
        }
    }

    /// Whether a CR roll-out ends once every obstacle recedes or the heading has turned by more
    /// than π (`authors`), instead of running the whole horizon.
    pub const fn stops_when_clear(self) -> bool {
        matches!(self, RiskProfile::Authors)
    }
}

/// The constants a model needs beyond its equations of motion.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Preset {
    /// Short name, as the CLI spells it (`point-mass`, `robot`, `kvlcc2`).
    pub name: &'static str,
    /// Simulation step Δt, s.
    pub dt: f32,
    /// Simulation steps per control period; the action is held in between (SPEC §1: 2).
    pub sim_steps_per_action: u32,
    /// Collision radius R_coll, m; the collision distance is R_coll or 2·R_coll by
    /// [`Preset::profile`].
    pub r_coll: f32,
    /// Speed scale u_scale, m/s (also scales v and obstacle speed).
    pub u_scale: f32,
    /// Yaw-rate scale r_scale, 1/s.
    pub r_scale: f32,
    /// Distance scale d_scale, m (d and DCPA).
    pub d_scale: f32,
    /// Time scale t_scale, s (TCPA; also the CPA prediction horizon).
    pub t_scale: f32,
    /// Risk time t_lim, s: the meeting time of generated obstacles, the CR horizon (3·t_lim under
    /// `authors`), and a quarter of the episode time cap.
    pub t_lim: f32,
    /// Initial surge u₀ range, m/s.
    pub u0: Interval,
    /// Initial yaw rate r₀ range, 1/s.
    pub r0: Interval,
    /// Obstacle speed range, m/s.
    pub obstacle_speed: Interval,
    /// Whether the observation carries v/u_scale after r/r_scale (the ship).
    pub observe_v: bool,
    /// The collision rule, CR roll-outs and obstacle placement (SPEC §4–5).
    pub profile: RiskProfile,
    /// Bound A of the placement actions (A_u, A_r) ~ U(−A, A)² of the `authors` profile (the
    /// input map extended linearly beyond ±1): 2 for the point mass and the robot, as the authors'
    /// files; 1 for the ship, whose MMG model has no reversing propeller nor rudder beyond 35°.
    pub aim_action: f32,
}

impl Preset {
    /// Centre distance below which the agent collides with an obstacle, m: R_coll under
    /// `authors`, 2·R_coll under `paper-text`.
    pub fn collision_distance(&self) -> f32 {
        match self.profile {
            RiskProfile::Authors => self.r_coll,
            RiskProfile::PaperText => 2.0 * self.r_coll,
        }
    }

    /// The square of [`Preset::collision_distance`]: a squared centre distance below it is a
    /// collision. Hot loops hoist it and compare dx² + dy² with it, as [`Preset::collides`] does.
    #[inline(always)]
    pub fn collision_limit_sq(&self) -> f32 {
        let d = self.collision_distance();
        d * d
    }

    /// Whether an obstacle at offset (dx, dy) from the agent's centre is a collision: the one
    /// collision test of veer (module docs).
    #[inline(always)]
    pub fn collides(&self, dx: f32, dy: f32) -> bool {
        dx * dx + dy * dy < self.collision_limit_sq()
    }

    /// Simulation steps of a CR roll-out (at most, under `authors`): round(3·t_lim/Δt) under
    /// `authors`, round(t_lim/Δt) under `paper-text`.
    pub fn risk_steps(&self) -> u32 {
        match self.profile {
            RiskProfile::Authors => steps_in(3.0 * self.t_lim, self.dt),
            RiskProfile::PaperText => steps_in(self.t_lim, self.dt),
        }
    }

    /// Simulation steps up to the meeting time t_lim of generated obstacles (rounded).
    pub fn meeting_steps(&self) -> u32 {
        steps_in(self.t_lim, self.dt)
    }

    /// This preset under `profile`.
    pub fn with_profile(self, profile: RiskProfile) -> Self {
        Preset { profile, ..self }
    }

    /// Number of simulation steps in the episode time cap 4·t_lim (SPEC §6).
    pub fn time_cap_steps(&self) -> u32 {
        steps_in(4.0 * self.t_lim, self.dt)
    }

    /// Control period, s.
    pub fn control_period(&self) -> f32 {
        self.dt * self.sim_steps_per_action as f32
    }
}

/// round(t / dt) as a step count, saturating; 0 for non-positive or non-finite ratios.
pub(crate) fn steps_in(t: f32, dt: f32) -> u32 {
    let n = libm::roundf(t / dt);
    if n.is_finite() && n > 0.0 {
        // `as` saturates at u32::MAX.
        n as u32
    } else {
        0
    }
}
