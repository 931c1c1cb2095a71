//! Sensor emulation between the plant and the controller (SPEC §9).
//!
//! Three models, each switched off exactly (no draw, no arithmetic) by a zero parameter, and
//! applied in this order every control period:
//!
//! 1. **Dropout** ([`SensorNoise::drop_prob`] = p): each obstacle's measurement is lost with
//!    probability p, independently per obstacle and control period; the controller then keeps
//!    the last measurement it received of that obstacle (position, heading and speed as they were
//!    then, not extrapolated). The first control period (t = 0) always delivers, so with p = 1
//!    the controller sees the t = 0 measurement for the whole episode.
//! 2. **Additive measurement noise** ([`SensorNoise::additive_pos`] = σ_p in m,
//!    [`SensorNoise::additive_vel`] = σ_v in m/s) on each received obstacle measurement:
//!    x + σ_p·z₁, y + σ_p·z₂, and the earth-frame velocity (U cos ψ + σ_v·z₃, U sin ψ + σ_v·z₄),
//!    converted back to heading and speed (atan2, hypot). z ~ N(0, 1), independent.
//!    The agent's own state is not perturbed by this model.
//! 3. **Multiplicative noise** ([`SensorNoise::multiplicative`] = σ_N, the paper's model): every
//!    state variable of the observation (paper eq. state_space) is multiplied by its own
//!    ε ~ N(1, σ_N): u/u_s, r/r_s (v/u_s for the ship) and the six values d/d_s, U/u_s, θ/π,
//!    θ_obst/π, DCPA/d_s, TCPA/t_s of every occupied obstacle slot. Empty slots keep veer-core's
//!    empty-slot encoding (they are not measurements). The products are not clipped again.
//!
//! Draw order (fixed, so a run is a pure function of (seed, scenario index)): per control period,
//! for each obstacle in scenario order one uniform for dropout (after the first period, if
//! p > 0) and, if received and σ_p or σ_v > 0, four normals (x, y, v_x, v_y); then, if σ_N > 0,
//! one normal per observed value in observation order.

use crate::rng::Normal;
use core::fmt;
use heapless::Vec;
use veer_core::math::{atan2, hypot};
use veer_core::observation::{SLOTS, SLOT_LEN};
use veer_core::obstacle::Obstacle;
use veer_core::preset::Preset;
use veer_core::scenario::MAX_OBSTACLES;

/// Largest multiplicative σ_N and largest dimensionless additive σ the CLI accepts.
pub const MAX_SIGMA: f32 = 1.0;
/// Largest additive σ in SI units (m, m/s) the library accepts.
pub const MAX_ADDITIVE: f32 = 1e6;

/// The sensor-noise parameters. [`SensorNoise::NONE`] is the noiseless sensor.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorNoise {
    /// σ_N of the paper's multiplicative noise N(1, σ_N), dimensionless, in [0, [`MAX_SIGMA`]].
    pub multiplicative: f32,
    /// σ_p of the additive noise on obstacle x and y, m, in [0, [`MAX_ADDITIVE`]].
    pub additive_pos: f32,
    /// σ_v of the additive noise on each obstacle velocity component, m/s, in
    /// [0, [`MAX_ADDITIVE`]].
    pub additive_vel: f32,
    /// Probability p that an obstacle measurement is dropped, in [0, 1].
    pub drop_prob: f32,
}

/// A noise parameter outside its range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseError {
    /// σ_N not in [0, `MAX_SIGMA`] (or not finite).
    Multiplicative(f32),
    /// σ_p or σ_v not in [0, `MAX_ADDITIVE`] (or not finite).
    Additive(f32),
    /// The dimensionless additive σ not in [0, `MAX_SIGMA`].
    AdditiveScaled(f32),
    /// p not in [0, 1].
    DropProb(f32),
}

impl fmt::Display for NoiseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NoiseError::Multiplicative(s) => write!(
                f,
                "multiplicative sigma {s} is out of range (must be in [0, {MAX_SIGMA}])"
            ),
            NoiseError::Additive(s) => write!(
                f,
                "additive sigma {s} is out of range (must be in [0, {MAX_ADDITIVE}] m or m/s)"
            ),
            NoiseError::AdditiveScaled(s) => write!(
                f,
                "additive sigma {s} is out of range (must be in [0, {MAX_SIGMA}], in units of d_scale and u_scale)"
            ),
            NoiseError::DropProb(p) => {
                write!(f, "drop probability {p} is out of range (must be in [0, 1])")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for NoiseError {}

fn in_range(x: f32, hi: f32) -> bool {
    x.is_finite() && (0.0..=hi).contains(&x)
}

impl SensorNoise {
    /// The noiseless sensor: the controller sees the truth.
    pub const NONE: SensorNoise = SensorNoise {
        multiplicative: 0.0,
        additive_pos: 0.0,
        additive_vel: 0.0,
        drop_prob: 0.0,
    };

    /// The paper's multiplicative model alone.
    pub fn multiplicative(sigma: f32) -> Result<Self, NoiseError> {
        SensorNoise {
            multiplicative: sigma,
            ..Self::NONE
        }
        .validated()
    }

    /// Additive noise alone with a dimensionless σ in [0, [`MAX_SIGMA`]] in units of the
    /// model's scales: σ_p = σ·d_scale (m), σ_v = σ·u_scale (m/s). For the point mass σ = 0.1
    /// is 1.5 m and 0.15 m/s.
    pub fn additive_scaled(preset: &Preset, sigma: f32) -> Result<Self, NoiseError> {
        if !in_range(sigma, MAX_SIGMA) {
            return Err(NoiseError::AdditiveScaled(sigma));
        }
        SensorNoise {
            additive_pos: sigma * preset.d_scale,
            additive_vel: sigma * preset.u_scale,
            ..Self::NONE
        }
        .validated()
    }

    /// Dropout alone.
    pub fn dropout(p: f32) -> Result<Self, NoiseError> {
        SensorNoise {
            drop_prob: p,
            ..Self::NONE
        }
        .validated()
    }

    /// `Ok(self)` if every parameter is in range.
    pub fn validated(self) -> Result<Self, NoiseError> {
        if !in_range(self.multiplicative, MAX_SIGMA) {
            return Err(NoiseError::Multiplicative(self.multiplicative));
        }
        for s in [self.additive_pos, self.additive_vel] {
            if !in_range(s, MAX_ADDITIVE) {
                return Err(NoiseError::Additive(s));
            }
        }
        if !in_range(self.drop_prob, 1.0) {
            return Err(NoiseError::DropProb(self.drop_prob));
        }
        Ok(self)
    }

    /// Whether every stage is off.
    pub fn is_none(&self) -> bool {
        *self == Self::NONE
    }
}

/// The sensor of one episode: its random stream and the held measurements.
#[derive(Debug, Clone)]
pub struct Sensor {
    noise: SensorNoise,
    normal: Normal,
    held: [Option<Obstacle>; MAX_OBSTACLES],
    periods: u32,
}

impl Sensor {
    /// The sensor for scenario `index` under `seed` (stream `(seed, index)`); `noise` must be
    /// validated ([`SensorNoise::validated`]).
    pub fn new(noise: SensorNoise, seed: u64, index: u64) -> Self {
        Sensor {
            noise,
            normal: Normal::new(seed, index),
            held: [None; MAX_OBSTACLES],
            periods: 0,
        }
    }

    /// The noise parameters.
    pub fn noise(&self) -> &SensorNoise {
        &self.noise
    }

    /// What the controller receives of the true obstacles `truth` this control period (stages 1
    /// and 2). `truth` has at most [`MAX_OBSTACLES`] entries; extra ones are ignored.
    pub fn measure(&mut self, truth: &[Obstacle]) -> Vec<Obstacle, MAX_OBSTACLES> {
        let first = self.periods == 0;
        self.periods = self.periods.saturating_add(1);
        let n = self.noise;
        let mut out = Vec::new();
        for (o, held) in truth.iter().zip(self.held.iter_mut()) {
            let dropped =
                !first && n.drop_prob > 0.0 && self.normal.unit() < f64::from(n.drop_prob);
            let seen = match (*held, dropped) {
                (Some(h), true) => h,
                _ => {
                    let mut m = *o;
                    if n.additive_pos > 0.0 || n.additive_vel > 0.0 {
                        let (vx, vy) = o.velocity();
                        let x = self.normal.gaussian(o.x, n.additive_pos);
                        let y = self.normal.gaussian(o.y, n.additive_pos);
                        let vx = self.normal.gaussian(vx, n.additive_vel);
                        let vy = self.normal.gaussian(vy, n.additive_vel);
                        m.x = x;
                        m.y = y;
                        if n.additive_vel > 0.0 {
                            m.speed = hypot(vx, vy);
                            m.psi = atan2(vy, vx);
                        }
                    }
                    m
                }
            };
            *held = Some(seen);
            // At most MAX_OBSTACLES items (zip with `held`): the push cannot fail.
            let _ = out.push(seen);
        }
        out
    }

    /// Stage 3 on a built observation `values`: `own_len` leading own-state values, then
    /// [`SLOTS`] slots of [`SLOT_LEN`], of which those with `occupied[k]` are perturbed.
    pub fn perturb(&mut self, values: &mut [f32], own_len: usize, occupied: &[bool; SLOTS]) {
        let sigma = self.noise.multiplicative;
        if sigma <= 0.0 {
            return;
        }
        let (own, slots) = values.split_at_mut(own_len.min(values.len()));
        let mut scale = |v: &mut f32| *v *= self.normal.gaussian(1.0, sigma);
        own.iter_mut().for_each(&mut scale);
        for (slot, &on) in slots.chunks_mut(SLOT_LEN).zip(occupied) {
            if on {
                slot.iter_mut().for_each(&mut scale);
            }
        }
    }
}

/// The sensor as veer-core's controller hook: measurements and the multiplicative stage.
impl veer_core::controller::Sensing for Sensor {
    fn measure(&mut self, truth: &[Obstacle]) -> Vec<Obstacle, MAX_OBSTACLES> {
        Sensor::measure(self, truth)
    }

    fn perturb(&mut self, values: &mut [f32], own_len: usize, occupied: &[bool; SLOTS]) {
        Sensor::perturb(self, values, own_len, occupied)
    }
}
