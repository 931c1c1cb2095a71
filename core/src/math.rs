//! The math backend switch and angle helpers.
//!
//! Everything in veer-core calls trigonometry through this module, so one feature flag changes the
//! backend everywhere at once:
//! - default: `libm` (correctly rounded to within an ulp or two; on a Cortex-M4F `sinf`/`cosf` go
//!   through soft-float f64 and cost about 1,200 instructions a call);
//! - `micromath`: micromath's f32 approximations for `sin`, `cos` and `atan2` (abs. error up to
//!   about 1e-3 rad; e.g. sin(1) = 0.84217 against 0.84147). This is an accuracy trade that changes
//!   results: an agent trained with one backend and deployed with the other sees slightly different
//!   observations. `sqrt`, `exp`, `tan` and `atan` always use libm.

use core::f32::consts::PI;

pub(crate) mod lanes;

/// sin x.
#[inline]
pub fn sin(x: f32) -> f32 {
    #[cfg(feature = "micromath")]
    {
        micromath::F32Ext::sin(x)
    }
    #[cfg(not(feature = "micromath"))]
    {
        libm::sinf(x)
    }
}

/// cos x.
#[inline]
pub fn cos(x: f32) -> f32 {
    #[cfg(feature = "micromath")]
    {
        micromath::F32Ext::cos(x)
    }
    #[cfg(not(feature = "micromath"))]
    {
        libm::cosf(x)
    }
}

/// (sin x, cos x).
#[inline]
pub fn sin_cos(x: f32) -> (f32, f32) {
    (sin(x), cos(x))
}

/// atan2(y, x) in (−π, π]; atan2(0, 0) = 0.
#[inline]
pub fn atan2(y: f32, x: f32) -> f32 {
    #[cfg(feature = "micromath")]
    {
        // micromath returns NaN at the origin; keep libm's atan2(±0, ±0) = 0 convention.
        if x == 0.0 && y == 0.0 {
            0.0
        } else {
            micromath::F32Ext::atan2(y, x)
        }
    }
    #[cfg(not(feature = "micromath"))]
    {
        libm::atan2f(y, x)
    }
}

/// √x (NaN for x < 0).
#[inline]
pub fn sqrt(x: f32) -> f32 {
    libm::sqrtf(x)
}

/// eˣ.
#[inline]
pub fn exp(x: f32) -> f32 {
    libm::expf(x)
}

/// tan x.
#[inline]
pub fn tan(x: f32) -> f32 {
    libm::tanf(x)
}

/// atan x.
#[inline]
pub fn atan(x: f32) -> f32 {
    libm::atanf(x)
}

/// |x|.
#[inline]
pub fn abs(x: f32) -> f32 {
    libm::fabsf(x)
}

/// √(x² + y²) without intermediate overflow.
#[inline]
pub fn hypot(x: f32, y: f32) -> f32 {
    libm::hypotf(x, y)
}

/// Wraps an angle into [−π, π). NaN and ±∞ map to NaN (callers validate first); a finite angle so
/// large that f32 keeps no fraction of a turn (|a| ≳ 10⁷ rad) maps to 0.
#[inline]
pub fn wrap_angle(a: f32) -> f32 {
    // rem_euclid by hand: `a - 2π floor((a + π) / 2π)`.
    let two_pi = 2.0 * PI;
    let w = a - two_pi * libm::floorf((a + PI) / two_pi);
    // Rounding can land exactly on +π (or a hair outside); fold it back into the half-open range.
    let w = if w >= PI {
        w - two_pi
    } else if w < -PI {
        w + two_pi
    } else {
        w
    };
    // Beyond about 2²⁴ rad an f32 angle has no meaningful direction left; keep the range promise.
    if (-PI..PI).contains(&w) || w.is_nan() {
        w
    } else {
        0.0
    }
}

/// Degrees to radians.
#[inline]
pub fn deg(d: f32) -> f32 {
    d * (PI / 180.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_is_half_open_and_periodic() {
        for k in -20..=20 {
            let a = k as f32 * 0.7;
            let w = wrap_angle(a);
            assert!((-PI..PI).contains(&w), "{a} -> {w}");
            // Same direction as the input.
            assert!((cos(w) - cos(a)).abs() < 1e-4 && (sin(w) - sin(a)).abs() < 1e-4);
        }
        assert_eq!(wrap_angle(PI), -PI);
        assert_eq!(wrap_angle(-PI), -PI);
        assert!(wrap_angle(f32::NAN).is_nan());
    }

    #[test]
    fn atan2_quadrants_and_origin() {
        let pi = PI;
        for (y, x, want) in [
            (0.0, 0.0, 0.0),
            (0.0, 1.0, 0.0),
            (1.0, 0.0, pi / 2.0),
            (-1.0, 0.0, -pi / 2.0),
            (1.0, -1.0, 0.75 * pi),
            (-1.0, -1.0, -0.75 * pi),
        ] {
            assert!(
                (atan2(y, x) - want).abs() < 2e-3,
                "atan2({y}, {x}) = {}",
                atan2(y, x)
            );
        }
        assert!((atan2(0.0, -1.0).abs() - pi).abs() < 2e-3);
        for k in 0..100 {
            let a = -3.0 + 0.06 * k as f32;
            assert!((sin(a) - libm::sinf(a)).abs() < 2e-3 && (cos(a) - libm::cosf(a)).abs() < 2e-3);
        }
    }
}
