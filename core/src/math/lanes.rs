//! The math backend in lane form: `L` arguments at once, each result bit-identical to the scalar
//! function of [`crate::math`] on that lane.
//!
//! The scalar libm calls are opaque to the compiler (branches on the argument's range, and
//! `sqrtf` is inline assembly on x86-64), so a loop over lanes that calls them runs lane by
//! lane. Here `sin`/`cos`, `atan2` and `exp` are libm 0.2's own algorithms (FreeBSD's `sinf`,
//! `cosf`, `atan2f`/`atanf`, `expf`) restated without branches: every lane computes the reduced
//! argument of its range and the polynomial of its kernel, and a select picks what the scalar
//! branch would have returned. The floating-point operations of each lane are the scalar
//! function's, in its order, so the results are its bits; index loops over fixed-size arrays let
//! LLVM run them in SIMD registers. Arguments outside the common range (NaN, ±∞, |x| ≥ 2²⁸·π/2
//! for sin/cos, |x| ≥ 87.3 for exp, x = 1 or a ratio beyond 2²⁶ for atan2) are recomputed by the
//! scalar function for the lanes that have them, after the loop. `sqrt` is SSE's `sqrtps` on
//! x86-64 (correctly rounded, as libm's `sqrtss`) and libm's `sqrtf` per lane elsewhere.
//!
//! With the `micromath` feature, `sin`, `cos` and `atan2` call micromath per lane: same bits as
//! [`crate::math`], not vectorised.
//!
//! Test `lane_math_is_bit_identical_to_scalar` compares every function with the scalar one on
//! about 10⁶ arguments per function, range boundaries, signed zeros and specials.

// The constants are libm's literals, digit for digit (2/π among them, as libm spells it).
#![allow(clippy::excessive_precision, clippy::approx_constant)]

#[cfg(not(feature = "micromath"))]
mod libm_lanes {
    use core::f64::consts::FRAC_PI_2;

    #[inline(always)]
    fn f64_abs(x: f64) -> f64 {
        f64::from_bits(x.to_bits() & !(1 << 63))
    }
    // libm k_sinf / k_cosf.
    const S1: f64 = -0.166666666416265235595;
    const S2: f64 = 0.0083333293858894631756;
    const S3: f64 = -0.000198393348360966317347;
    const S4: f64 = 0.0000027183114939898219064;
    const C0: f64 = -0.499999997251031003120;
    const C1: f64 = 0.0416666233237390631894;
    const C2: f64 = -0.00138867637746099294692;
    const C3: f64 = 0.0000243904487962774090654;
    // libm rem_pio2f (medium size).
    const TOINT: f64 = 1.5 / f64::EPSILON;
    const INV_PIO2: f64 = 6.36619772367581382433e-01;
    const PIO2_1: f64 = 1.57079631090164184570e+00;
    const PIO2_1T: f64 = 1.58932547735281966916e-08;

    /// (sin x, cos x) per lane, libm's `sinf` and `cosf`.
    ///
    /// Both share libm's ranges (|x| ≤ π/4, 3π/4, 5π/4, 7π/4, 9π/4, then the medium reduction):
    /// in each the kernel argument is t = x − q·π/2 (as f64, ±), and with the kernel results
    /// s = k_sin(t), c = k_cos(t) libm returns (s, c), (c, −s), (−s, −c) or (−c, s) for q mod 4 =
    /// 0, 1, 2, 3. The libm forms that negate t (k_sin(−t), k_sin(C1 − x)) equal the negated
    /// kernel bit for bit: k_sin is odd and k_cos even in every rounding.
    #[inline(always)]
    pub fn sin_cos<const L: usize>(x: &[f32; L]) -> ([f32; L], [f32; L]) {
        let (mut sin, mut cos) = ([0.0f32; L], [0.0f32; L]);
        let mut special = 0u32;
        for ((&x, s_out), c_out) in x.iter().zip(&mut sin).zip(&mut cos) {
            let bits = x.to_bits();
            let ix = bits & 0x7fff_ffff;
            let neg = bits >> 31 != 0;
            let x64 = f64::from(x);
            // Ranges up to 9π/4: t = x ∓ a·π/2, quadrant ±a (a·π/2 in f64 is libm's constant:
            // the same product). The selects are written on 64-bit values where they pick f64s.
            let a = i32::from(ix > 0x3f49_0fda)
                + i32::from(ix > 0x4016_cbe3)
                + i32::from(ix > 0x407b_53d1)
                + i32::from(ix > 0x40af_eddf);
            let off = f64::from(a) * FRAC_PI_2;
            // ±1 with the sign of x: x ∓ off = x − (±1·off), the sign flip being exact.
            let sgn = f64::from_bits((x64.to_bits() & (1 << 63)) | 1f64.to_bits());
            let t_near = x64 - sgn * off;
            let q_near = if neg { 4 - a as u32 } else { a as u32 };
            // Medium reduction (rem_pio2f). n mod 4 is in the low bits of tmp = n + 1.5·2⁵²,
            // whose unit is 1: the same as libm's `(tmp − TOINT) as i32 & 3`.
            let tmp = x64 * INV_PIO2 + TOINT;
            let f_n = tmp - TOINT;
            let t_med = x64 - f_n * PIO2_1 - f_n * PIO2_1T;
            let q_med = tmp.to_bits() as u32;
            // |x| ≤ 9π/4, compared in f64 (exact, as the f32 bit patterns are ordered).
            let near = f64_abs(x64) <= f64::from(f32::from_bits(0x40e2_31d5));
            let t = if near { t_near } else { t_med };
            let q = (if ix <= 0x40e2_31d5 { q_near } else { q_med }) & 3;
            // k_sinf, k_cosf.
            let z = t * t;
            let w = z * z;
            let r = S3 + z * S4;
            let s = z * t;
            let ks = ((t + s * (S1 + z * S2)) + s * w * r) as f32;
            let r = C2 + z * C3;
            let kc = (((1.0 + z * C0) + w * C1) + (w * z) * r) as f32;
            let odd = q & 1 != 0;
            let (p, o) = if odd { (kc, ks) } else { (ks, kc) };
            let sv = if q & 2 != 0 { -p } else { p };
            let cv = if (q + 1) & 2 != 0 { -o } else { o };
            // |x| < 2⁻¹²: sin x = x, cos x = 1.
            let tiny = ix < 0x3980_0000;
            *s_out = if tiny { x } else { sv };
            *c_out = if tiny { 1.0 } else { cv };
            special |= u32::from(ix >= 0x4dc9_0fdb);
        }
        if special != 0 {
            for ((&x, s), c) in x.iter().zip(&mut sin).zip(&mut cos) {
                if x.to_bits() & 0x7fff_ffff >= 0x4dc9_0fdb {
                    (*s, *c) = (libm::sinf(x), libm::cosf(x));
                }
            }
        }
        (sin, cos)
    }

    // libm atanf / atan2f.
    const ATAN_HI: [f32; 4] = [
        4.6364760399e-01,
        7.8539812565e-01,
        9.8279368877e-01,
        1.5707962513e+00,
    ];
    const ATAN_LO: [f32; 4] = [
        5.0121582440e-09,
        3.7748947079e-08,
        3.4473217170e-08,
        7.5497894159e-08,
    ];
    const A_T: [f32; 5] = [
        3.3333328366e-01,
        -1.9999158382e-01,
        1.4253635705e-01,
        -1.0648017377e-01,
        6.1687607318e-02,
    ];
    const PI: f32 = 3.1415927410e+00;
    const PI_LO: f32 = -8.7422776573e-08;

    /// libm's `atanf` at x ≥ 0 (not NaN), one lane, its branches as selects.
    #[inline(always)]
    fn atan_nonneg(x: f32) -> f32 {
        let ix = x.to_bits();
        // Argument reduction: below 7/16 x itself (x / 1 = x exactly), else (num / den) of
        // the interval, each interval overriding the one below.
        let (mut num, mut den, mut hi, mut lo) = (x, 1.0, 0.0, 0.0);
        let from = [0x3ee0_0000, 0x3f30_0000, 0x3f98_0000, 0x401c_0000];
        let forms = [
            (2. * x - 1., 2. + x),
            (x - 1., x + 1.),
            (x - 1.5, 1. + 1.5 * x),
            (-1., x),
        ];
        for (((&from, &(n, d)), &h), &l) in from.iter().zip(&forms).zip(&ATAN_HI).zip(&ATAN_LO) {
            let inside = ix >= from;
            num = pick(inside, n, num);
            den = pick(inside, d, den);
            hi = pick(inside, h, hi);
            lo = pick(inside, l, lo);
        }
        let xr = num / den;
        let z = xr * xr;
        let w = z * z;
        let s1 = z * (A_T[0] + w * (A_T[2] + w * A_T[4]));
        let s2 = w * (A_T[1] + w * A_T[3]);
        let small = xr - xr * (s1 + s2);
        let reduced = hi - ((xr * (s1 + s2) - lo) - xr);
        let v = pick(ix >= 0x3ee0_0000, reduced, small);
        // |x| < 2⁻¹²: x itself; |x| ≥ 2²⁶: atan(∞)_hi (+ 2⁻¹²⁰, which rounds away).
        let v = pick(ix < 0x3980_0000, x, v);
        pick(
            ix >= 0x4c80_0000,
            ATAN_HI[3] + f32::from_bits(0x0380_0000),
            v,
        )
    }

    /// `if c { a } else { b }` as a bit mask, which the compiler keeps in vector registers.
    #[inline(always)]
    fn pick(c: bool, a: f32, b: f32) -> f32 {
        let m = 0u32.wrapping_sub(u32::from(c));
        f32::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
    }

    /// atan2(y, x) per lane, libm's `atan2f`.
    #[inline(always)]
    pub fn atan2<const L: usize>(y: &[f32; L], x: &[f32; L]) -> [f32; L] {
        let mut out = [0.0f32; L];
        let mut special = 0u32;
        for ((&y, &x), o) in y.iter().zip(x).zip(&mut out) {
            let (bx, by) = (x.to_bits(), y.to_bits());
            let m = ((by >> 31) & 1) | ((bx >> 30) & 2);
            let (ix, iy) = (bx & 0x7fff_ffff, by & 0x7fff_ffff);
            // NaN, ±∞ and x = 1 (libm's atanf(y) shortcut) go to the scalar function.
            special |= u32::from((ix >= 0x7f80_0000) | (iy >= 0x7f80_0000) | (bx == 0x3f80_0000));
            let ratio = libm_fabs(y / x);
            let z = pick(
                (m & 2 != 0) & (iy.wrapping_add(26 << 23) < ix),
                0.0,
                atan_nonneg(ratio),
            );
            // libm's four cases by the signs: (z − π_lo) − π = −(π − (z − π_lo)) exactly.
            let (neg_y, neg_x) = (m & 1 != 0, m & 2 != 0);
            let zx = pick(neg_x, PI - (z - PI_LO), z);
            let general = pick(neg_y, -zx, zx);
            let half_pi = pick(neg_y, -PI / 2., PI / 2.);
            let pi = pick(neg_y, -PI, PI);
            let on_x_axis = pick(neg_x, pi, y);
            let steep = (ix == 0) | (ix.wrapping_add(26 << 23) < iy);
            *o = pick(iy == 0, on_x_axis, pick(steep, half_pi, general));
        }
        if special != 0 {
            for ((&y, &x), o) in y.iter().zip(x).zip(&mut out) {
                let (ix, iy) = (x.to_bits() & 0x7fff_ffff, y.to_bits() & 0x7fff_ffff);
                if ix >= 0x7f80_0000 || iy >= 0x7f80_0000 || x.to_bits() == 0x3f80_0000 {
                    *o = libm::atan2f(y, x);
                }
            }
        }
        out
    }

    #[inline(always)]
    fn libm_fabs(x: f32) -> f32 {
        f32::from_bits(x.to_bits() & 0x7fff_ffff)
    }
}

// libm expf.
const LN2_HI: f32 = 6.9314575195e-01;
const LN2_LO: f32 = 1.4286067653e-06;
const INV_LN2: f32 = 1.4426950216e+00;
const EXP_P1: f32 = 1.6666625440e-1;
const EXP_P2: f32 = -2.7667332906e-3;

/// eˣ per lane, libm's `expf`.
///
/// libm's three reductions (k from x/ln 2, k = ±1, k = 0 with hi = x, lo = 0) are one formula
/// with k = 0 giving hi = x − 0·ln2_hi = x and lo = 0 exactly; 2ᵏ is one multiplication by a
/// normal power of two, as libm's `scalbnf` for |k| ≤ 126.
#[inline(always)]
pub fn exp<const L: usize>(x: &[f32; L]) -> [f32; L] {
    let mut out = [0.0f32; L];
    let mut special = 0u32;
    for (&x, o) in x.iter().zip(&mut out) {
        let bits = x.to_bits();
        let hx = bits & 0x7fff_ffff;
        let neg = bits >> 31 != 0;
        // |x| ≥ 87.34 or NaN: over- and underflow, the scalar function.
        special |= u32::from(hx >= 0x42ae_ac50);
        let kx = INV_LN2 * x + if neg { -0.5 } else { 0.5 };
        // Within ±130 here (special lanes aside, whose k is not used): truncation towards 0 as
        // libm's `as i32`.
        let kx = if (kx > -130.0) & (kx < 130.0) {
            kx
        } else {
            0.0
        };
        // SAFETY: kx is finite and within ±130, so it truncates to an i32 without overflow.
        #[allow(unsafe_code)]
        let k_far: i32 = unsafe { kx.to_int_unchecked() };
        let k_one = if neg { -1 } else { 1 };
        let k = if hx > 0x3f85_1592 {
            k_far
        } else if hx > 0x3eb1_7218 {
            k_one
        } else {
            0
        };
        let kf = k as f32;
        let hi = x - kf * LN2_HI;
        let lo = kf * LN2_LO;
        let xr = hi - lo;
        let xx = xr * xr;
        let c = xr - xx * (EXP_P1 + xx * EXP_P2);
        let y = 1. + (xr * c / (2. - c) - lo + hi);
        // 2^k, k ∈ [−126, 126] here; (k + 127) << 23 is its bit pattern.
        let scale = f32::from_bits((k.wrapping_add(127) as u32) << 23);
        let v = if k == 0 { y } else { y * scale };
        // |x| ≤ 2⁻¹⁴: 1 + x.
        *o = if hx <= 0x3900_0000 { 1. + x } else { v };
    }
    if special != 0 {
        for (&x, o) in x.iter().zip(&mut out) {
            if x.to_bits() & 0x7fff_ffff >= 0x42ae_ac50 {
                *o = libm::expf(x);
            }
        }
    }
    out
}

/// (sin x, cos x) per lane: [`crate::math::sin`] and [`crate::math::cos`] of each lane.
#[inline(always)]
pub fn sin_cos<const L: usize>(x: &[f32; L]) -> ([f32; L], [f32; L]) {
    #[cfg(not(feature = "micromath"))]
    {
        libm_lanes::sin_cos(x)
    }
    #[cfg(feature = "micromath")]
    {
        (x.map(super::sin), x.map(super::cos))
    }
}

/// sin x per lane: [`crate::math::sin`] of each lane.
#[inline(always)]
pub fn sin<const L: usize>(x: &[f32; L]) -> [f32; L] {
    #[cfg(not(feature = "micromath"))]
    {
        libm_lanes::sin_cos(x).0
    }
    #[cfg(feature = "micromath")]
    {
        x.map(super::sin)
    }
}

/// cos x per lane: [`crate::math::cos`] of each lane.
#[inline(always)]
pub fn cos<const L: usize>(x: &[f32; L]) -> [f32; L] {
    #[cfg(not(feature = "micromath"))]
    {
        libm_lanes::sin_cos(x).1
    }
    #[cfg(feature = "micromath")]
    {
        x.map(super::cos)
    }
}

/// atan2(y, x) per lane: [`crate::math::atan2`] of each lane.
#[inline(always)]
pub fn atan2<const L: usize>(y: &[f32; L], x: &[f32; L]) -> [f32; L] {
    #[cfg(not(feature = "micromath"))]
    {
        libm_lanes::atan2(y, x)
    }
    #[cfg(feature = "micromath")]
    {
        let mut out = *y;
        for (o, &x) in out.iter_mut().zip(x) {
            *o = super::atan2(*o, x);
        }
        out
    }
}

/// |x| per lane (clears the sign bit, as libm's `fabsf`).
#[inline(always)]
pub fn abs<const L: usize>(x: &[f32; L]) -> [f32; L] {
    x.map(|x| f32::from_bits(x.to_bits() & 0x7fff_ffff))
}

/// √x per lane: [`crate::math::sqrt`] of each lane (both correctly rounded).
#[inline(always)]
pub fn sqrt<const L: usize>(x: &[f32; L]) -> [f32; L] {
    #[cfg(all(target_arch = "x86_64", target_feature = "sse"))]
    {
        sqrt_sse(x)
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse")))]
    {
        x.map(super::sqrt)
    }
}

#[cfg(all(target_arch = "x86_64", target_feature = "sse"))]
#[allow(unsafe_code)]
#[inline(always)]
fn sqrt_sse<const L: usize>(x: &[f32; L]) -> [f32; L] {
    use core::arch::x86_64::{_mm_loadu_ps, _mm_sqrt_ps, _mm_storeu_ps};
    let mut out = *x;
    let mut chunks = out.chunks_exact_mut(4);
    for c in &mut chunks {
        // SAFETY: SSE is enabled (cfg); `c` is 4 f32 long: one unaligned load and one store
        // of 4 f32 inside it.
        unsafe { _mm_storeu_ps(c.as_mut_ptr(), _mm_sqrt_ps(_mm_loadu_ps(c.as_ptr()))) };
    }
    for v in chunks.into_remainder() {
        *v = super::sqrt(*v);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    extern crate std;
    use std::vec::Vec;

    const L: usize = 8;

    /// Arguments: specials, every range boundary of the libm functions ± a few ulps, and a
    /// deterministic spread of magnitudes over many binades with both signs.
    fn arguments() -> Vec<f32> {
        let mut v = std::vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            f32::MIN_POSITIVE,
            1e-45,
            core::f32::consts::PI,
            core::f32::consts::FRAC_PI_2,
        ];
        let bounds: [u32; 22] = [
            0x3980_0000,
            0x3f49_0fda,
            0x4016_cbe3,
            0x407b_53d1,
            0x40af_eddf,
            0x40e2_31d5,
            0x4dc9_0fdb,
            0x3ee0_0000,
            0x3f30_0000,
            0x3f98_0000,
            0x401c_0000,
            0x4c80_0000,
            0x42ae_ac50,
            0x42b1_7218,
            0x42cf_f1b5,
            0x3f85_1592,
            0x3eb1_7218,
            0x3900_0000,
            0x3f80_0000,
            0x0080_0000,
            0x7f80_0000,
            0x4b00_0000,
        ];
        for b in bounds {
            for d in 0..8u32 {
                for bits in [b.wrapping_add(d), b.wrapping_sub(d)] {
                    v.push(f32::from_bits(bits));
                    v.push(-f32::from_bits(bits));
                }
            }
        }
        // A xorshift walk over bit patterns of |x| in [2⁻³⁰, 2³⁰] and a dense sweep of
        // [−20, 20].
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..400_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let bits = 0x3080_0000 + (s as u32 % (0x4e80_0000 - 0x3080_0000));
            let x = f32::from_bits(bits | ((s >> 40) as u32 & 1) << 31);
            v.push(x);
        }
        for i in 0..600_000 {
            v.push(-20.0 + 40.0 * i as f32 / 600_000.0);
        }
        v
    }

    fn same(a: f32, b: f32) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    #[test]
    fn lane_math_is_bit_identical_to_scalar() {
        let xs = arguments();
        let mut bad = 0usize;
        for (ci, chunk) in xs.chunks_exact(L).enumerate() {
            let x: [f32; L] = core::array::from_fn(|i| chunk[i]);
            // A second operand for atan2: the chunk rotated, and scaled by the chunk index.
            let y: [f32; L] =
                core::array::from_fn(|i| chunk[(i + 3) % L] * [1.0, 1e-9, 1e9, 0.5, 3.0][ci % 5]);
            let (s, c) = sin_cos(&x);
            let (e, a, r, q) = (exp(&x), atan2(&y, &x), atan2(&x, &y), sqrt(&x));
            let (s1, c1, ab) = (sin(&x), cos(&x), abs(&x));
            for i in 0..L {
                let checks = [
                    (s[i], crate::math::sin(x[i]), "sin"),
                    (s1[i], crate::math::sin(x[i]), "sin"),
                    (c[i], crate::math::cos(x[i]), "cos"),
                    (c1[i], crate::math::cos(x[i]), "cos"),
                    (e[i], crate::math::exp(x[i]), "exp"),
                    (a[i], crate::math::atan2(y[i], x[i]), "atan2"),
                    (r[i], crate::math::atan2(x[i], y[i]), "atan2"),
                    (q[i], crate::math::sqrt(x[i]), "sqrt"),
                    (ab[i], crate::math::abs(x[i]), "abs"),
                ];
                for (got, want, f) in checks {
                    if !same(got, want) {
                        bad += 1;
                        if bad < 20 {
                            std::eprintln!("{f}({}, {}) = {got:e}, scalar {want:e}", x[i], y[i]);
                        }
                    }
                }
            }
        }
        assert_eq!(bad, 0, "{bad} lane results differ from the scalar function");
    }
}
