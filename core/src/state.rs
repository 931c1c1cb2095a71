//! Kinematic state: [`Pose`] η = (x, y, ψ) in the earth frame, [`Twist`] ν = (u, v, r) in the body
//! frame, and the normalised [`Action`].
//!
//! Frames (SPEC §1): x, y in metres, ψ in radians, positive ψ turns the x axis towards the y axis.
//! Body velocities: u surge (m/s, along the heading), v sway (m/s, towards the body's +y side),
//! r yaw rate (rad/s, positive increases ψ). The earth-frame rates are
//! ẋ = u cos ψ − v sin ψ, ẏ = u sin ψ + v cos ψ, ψ̇ = r.

use crate::error::{finite, Error};
use crate::math::{cos, sin};

/// Earth-frame pose η = (x, y, ψ).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Pose {
    /// x position, m.
    pub x: f32,
    /// y position, m.
    pub y: f32,
    /// Heading ψ, rad (not wrapped: a turning circle accumulates it).
    pub psi: f32,
}

/// Body-frame velocities ν = (u, v, r).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Twist {
    /// Surge u, m/s.
    pub u: f32,
    /// Sway v, m/s.
    pub v: f32,
    /// Yaw rate r, rad/s.
    pub r: f32,
}

/// The full 3-DoF state (η, ν).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct State {
    /// Earth-frame pose.
    pub pose: Pose,
    /// Body-frame velocities.
    pub twist: Twist,
}

impl Pose {
    /// A pose.
    pub const fn new(x: f32, y: f32, psi: f32) -> Self {
        Pose { x, y, psi }
    }
}

impl Twist {
    /// A twist.
    pub const fn new(u: f32, v: f32, r: f32) -> Self {
        Twist { u, v, r }
    }

    /// Earth-frame rate η̇ = (u cos ψ − v sin ψ, u sin ψ + v cos ψ, r) at heading `psi`.
    #[inline]
    pub fn earth_rate(&self, psi: f32) -> Pose {
        let (s, c) = (sin(psi), cos(psi));
        Pose {
            x: self.u * c - self.v * s,
            y: self.u * s + self.v * c,
            psi: self.r,
        }
    }
}

impl State {
    /// A state from its six components.
    pub const fn new(x: f32, y: f32, psi: f32, u: f32, v: f32, r: f32) -> Self {
        State {
            pose: Pose { x, y, psi },
            twist: Twist { u, v, r },
        }
    }

    /// `Ok(self)` if every component is finite.
    pub fn validated(self) -> Result<Self, Error> {
        finite(self.pose.x, "state x")?;
        finite(self.pose.y, "state y")?;
        finite(self.pose.psi, "state psi")?;
        finite(self.twist.u, "state u")?;
        finite(self.twist.v, "state v")?;
        finite(self.twist.r, "state r")?;
        Ok(self)
    }

    /// [`State::validated`], and |x|, |y|, |u|, |v|, |r| ≤ [`MAX_INPUT`](crate::limits::MAX_INPUT)
    /// ([`Error::BeyondBound`] naming the first beyond): what the observation accepts, and so
    /// what a scenario may hold.
    pub fn bounded(self) -> Result<Self, Error> {
        let s = self.validated()?;
        for (x, what) in [
            (s.pose.x, "state x"),
            (s.pose.y, "state y"),
            (s.twist.u, "state u"),
            (s.twist.v, "state v"),
            (s.twist.r, "state r"),
        ] {
            if x.abs() > crate::limits::MAX_INPUT {
                return Err(Error::BeyondBound(what));
            }
        }
        Ok(s)
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.validated().is_ok()
    }
}

/// A normalised action a = (a_u, a_r) ∈ [−1, 1]². Construct it with [`Action::new`], which clamps
/// and rejects NaN, so a held `Action` is always inside the box.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Action {
    au: f32,
    ar: f32,
}

impl Action {
    /// No input: a = (0, 0).
    pub const ZERO: Action = Action { au: 0.0, ar: 0.0 };

    /// An action, clamped into [−1, 1]² (±∞ clamp to ±1); NaN is [`Error::NonFinite`].
    pub fn new(au: f32, ar: f32) -> Result<Self, Error> {
        if au.is_nan() {
            return Err(Error::NonFinite("action a_u"));
        }
        if ar.is_nan() {
            return Err(Error::NonFinite("action a_r"));
        }
        Ok(Action {
            au: au.clamp(-1.0, 1.0),
            ar: ar.clamp(-1.0, 1.0),
        })
    }

    /// The longitudinal component a_u.
    pub const fn au(&self) -> f32 {
        self.au
    }

    /// The turning component a_r.
    pub const fn ar(&self) -> f32 {
        self.ar
    }
}
