//! Linear obstacles: a disk moving at constant speed along a fixed heading.
//!
//! The paper's update scheme (eq. update3) on a constant velocity is exact, so an obstacle's
//! position after time t is simply p₀ + t·(U cos ψ, U sin ψ).

use crate::error::{finite, Error};
use crate::math::{cos, sin};
use crate::state::State;

/// An obstacle: position, heading and speed (ν_obst = (U, 0, 0)).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Obstacle {
    /// x position, m.
    pub x: f32,
    /// y position, m.
    pub y: f32,
    /// Heading ψ_obst, rad.
    pub psi: f32,
    /// Speed U ≥ 0, m/s (0 is a stationary obstacle).
    pub speed: f32,
}

impl Obstacle {
    /// An obstacle; every value must be finite and the speed non-negative.
    pub fn new(x: f32, y: f32, psi: f32, speed: f32) -> Result<Self, Error> {
        Obstacle { x, y, psi, speed }.validated()
    }

    /// `Ok(self)` if finite with a non-negative speed.
    pub fn validated(self) -> Result<Self, Error> {
        finite(self.x, "obstacle x")?;
        finite(self.y, "obstacle y")?;
        finite(self.psi, "obstacle heading")?;
        finite(self.speed, "obstacle speed")?;
        if self.speed < 0.0 {
            return Err(Error::OutOfRange("obstacle speed (must be >= 0)"));
        }
        Ok(self)
    }

    /// [`Obstacle::validated`], and |x|, |y|, speed ≤ [`MAX_INPUT`](crate::limits::MAX_INPUT)
    /// ([`Error::BeyondBound`] naming the first beyond).
    pub fn bounded(self) -> Result<Self, Error> {
        let o = self.validated()?;
        for (x, what) in [
            (o.x, "obstacle x"),
            (o.y, "obstacle y"),
            (o.speed, "obstacle speed"),
        ] {
            if x.abs() > crate::limits::MAX_INPUT {
                return Err(Error::BeyondBound(what));
            }
        }
        Ok(o)
    }

    /// Earth-frame velocity (ẋ, ẏ).
    #[inline]
    pub fn velocity(&self) -> (f32, f32) {
        (self.speed * cos(self.psi), self.speed * sin(self.psi))
    }

    /// The obstacle `t` seconds later.
    #[inline]
    pub fn advanced(&self, t: f32) -> Self {
        let (vx, vy) = self.velocity();
        Obstacle {
            x: self.x + vx * t,
            y: self.y + vy * t,
            ..*self
        }
    }

    /// The obstacle as a 3-DoF state (u = speed, v = r = 0).
    pub fn as_state(&self) -> State {
        State::new(self.x, self.y, self.psi, self.speed, 0.0, 0.0)
    }

    /// Centre distance to the point (x, y).
    #[inline]
    pub fn distance_to(&self, x: f32, y: f32) -> f32 {
        crate::math::hypot(self.x - x, self.y - y)
    }
}
