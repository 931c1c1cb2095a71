//! The math backend in lane form: `L` arguments at once, every line an index loop over the
//! lanes that LLVM runs in SIMD registers. Used by the ship's collision-risk roll-outs
//! (`Kvlcc2::rollout_lanes`), whose 121 held inputs integrate the MMG model in lock step.
//!
//! # Accuracy, not libm's bits
//! `sin`/`cos`, `atan2` and `exp` are f32 polynomials after a branch-free argument reduction
//! (Cephes' `sinf`/`cosf`, `atanf` and `expf` constants; no f64, no table): a few ulp from the
//! correctly rounded value instead of libm's bits. The scalar libm calls are opaque to the
//! vectoriser (branches on the argument's range), and restating libm exactly in lanes (what
//! this module did before) needs f64 kernels and every range's reduction in every lane, which
//! cost ≈ 64 % of the lanes' time. The bounds, measured over ≈ 10⁶ arguments each by test
//! `lane_math_is_within_its_bounds` against libm's f64 functions:
//!
//! | function | domain of the polynomial | bound (measured worst) |
//! |---|---|---|
//! | sin, cos | \|x\| ≤ 8192 | 2 ulp (1.6 / 1.5) |
//! | atan2 | every finite (y, x) | 3 ulp (2.5) |
//! | exp | \|x\| < 87 | 1 ulp (0.96) |
//!
//! Outside those domains (NaN, ±∞, \|x\| > 8192 for sin/cos, \|x\| ≥ 87 for exp, an infinite
//! atan2 operand) the lanes that have such an argument are recomputed after the loop by the
//! scalar function of [`crate::math`], so specials are libm's. `sqrt` and `abs` are exact (SSE's
//! `sqrtps` on x86-64, correctly rounded as libm's `sqrtf`).
//!
//! Every lane performs the same f32 operations in the same order whatever the register width
//! (no FMA: Rust never contracts `a * b + c`), so a lane's result does not depend on `L`, on
//! SSE2 or AVX2, or on the target: the same bits everywhere.
//!
//! With the `micromath` feature, `sin`, `cos` and `atan2` call micromath per lane: the bits of
//! [`crate::math`] under that backend, not vectorised.

// The constants are Cephes' published digits, kept as printed.
#![allow(clippy::excessive_precision)]

/// `if c { a } else { b }` as a bit mask, which the compiler keeps in vector registers.
#[inline(always)]
fn pick(c: bool, a: f32, b: f32) -> f32 {
    let m = 0u32.wrapping_sub(u32::from(c));
    f32::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

/// 1.5·2²³: `(v + ROUND) − ROUND` is v rounded to the nearest integer for |v| < 2²², and the
/// low bits of `v + ROUND` hold that integer (two's complement modulo 2²²).
const ROUND: f32 = 12_582_912.0;

#[cfg(not(feature = "micromath"))]
mod poly {
    use super::{pick, ROUND};

    // π/2 in three parts; the first two have few significant bits, so q·part is exact for the
    // |q| ≤ 2¹³ of |x| ≤ 8192 (Cody–Waite).
    const PIO2_1: f32 = 1.570_312_5;
    const PIO2_2: f32 = 4.837_512_969_970_703_125e-4;
    const PIO2_3: f32 = 7.549_789_954_891_882e-8;
    const FRAC_2_PI: f32 = core::f32::consts::FRAC_2_PI;
    // Cephes sinf / cosf on [−π/4, π/4].
    const S1: f32 = -1.666_665_461_1e-1;
    const S2: f32 = 8.332_160_873_6e-3;
    const S3: f32 = -1.951_529_589_1e-4;
    const C1: f32 = 4.166_664_568_298_827e-2;
    const C2: f32 = -1.388_731_625_493_765e-3;
    const C3: f32 = 2.443_315_711_809_948e-5;
    /// Largest |x| of the polynomial sin/cos.
    const TRIG_MAX: f32 = 8192.0;

    /// Whether the polynomial sin/cos takes `x` (NaN fails the comparison too).
    #[inline(always)]
    fn trig_inside(x: f32) -> bool {
        crate::math::abs(x) <= TRIG_MAX
    }

    /// (sin x, cos x) per lane: q = round(x·2/π), t = x − q·π/2 ∈ [−π/4, π/4], the two
    /// kernels of t, and the quadrant q mod 4 picking (s, c), (c, −s), (−s, −c) or (−c, s).
    #[inline(always)]
    pub fn sin_cos<const L: usize>(x: &[f32; L]) -> ([f32; L], [f32; L]) {
        let (mut sin, mut cos) = ([0.0f32; L], [0.0f32; L]);
        let mut special = 0u32;
        for ((&x, s_out), c_out) in x.iter().zip(&mut sin).zip(&mut cos) {
            let inside = trig_inside(x);
            special |= u32::from(!inside);
            let x = pick(inside, x, 0.0);
            let shifted = x * FRAC_2_PI + ROUND;
            let q = shifted - ROUND;
            let quadrant = shifted.to_bits();
            let t = ((x - q * PIO2_1) - q * PIO2_2) - q * PIO2_3;
            let z = t * t;
            let s = ((S3 * z + S2) * z + S1) * z * t + t;
            let c = ((C3 * z + C2) * z + C1) * z * z - 0.5 * z + 1.0;
            let odd = quadrant & 1 != 0;
            let (p, o) = (pick(odd, c, s), pick(odd, s, c));
            *s_out = pick(quadrant & 2 != 0, -p, p);
            *c_out = pick(quadrant.wrapping_add(1) & 2 != 0, -o, o);
        }
        if special != 0 {
            for ((&x, s), c) in x.iter().zip(&mut sin).zip(&mut cos) {
                if !trig_inside(x) {
                    (*s, *c) = crate::math::sin_cos(x);
                }
            }
        }
        (sin, cos)
    }

    const FRAC_PI_2: f32 = core::f32::consts::FRAC_PI_2;
    const FRAC_PI_4: f32 = core::f32::consts::FRAC_PI_4;
    const PI: f32 = core::f32::consts::PI;
    /// tan(π/8): above it, atan t = π/4 + atan((t − 1)/(t + 1)).
    const TAN_PI_8: f32 = 0.414_213_562_373_095;
    // Cephes atanf on [−tan(π/8), tan(π/8)].
    const A1: f32 = -3.333_294_915_39e-1;
    const A2: f32 = 1.997_771_064_78e-1;
    const A3: f32 = -1.387_768_560_32e-1;
    const A4: f32 = 8.053_744_495_38e-2;

    /// atan2(y, x) per lane: t = min(|x|, |y|) / max(|x|, |y|) ∈ [0, 1] (0 where both are 0),
    /// atan t by one reduction and a polynomial (one division in all), then π/2 − · where
    /// |y| > |x|, π − · where x has its sign bit set, − · where y has. Signed zeros come out as IEEE's atan2: ±0 or ±π
    /// on the x axis, ±π/2 on the y axis.
    #[inline(always)]
    pub fn atan2<const L: usize>(y: &[f32; L], x: &[f32; L]) -> [f32; L] {
        let mut out = [0.0f32; L];
        let mut special = 0u32;
        for ((&y, &x), o) in y.iter().zip(x).zip(&mut out) {
            let (ax, ay) = (crate::math::abs(x), crate::math::abs(y));
            // NaN or ±∞ in either operand: the scalar function.
            special |= u32::from(!(x.is_finite() & y.is_finite()));
            let steep = ay > ax;
            let (num, den) = (pick(steep, ax, ay), pick(steep, ay, ax));
            // t = num/den, reduced where t > tan(π/8) to (t − 1)/(t + 1) = (num − den)/(num +
            // den): one division either way.
            let far = num > TAN_PI_8 * den;
            let (n, d) = (pick(far, num - den, num), pick(far, num + den, den));
            let tr = pick(den > 0.0, n / d, 0.0);
            let z = tr * tr;
            let a = (((A4 * z + A3) * z + A2) * z + A1) * z * tr + tr;
            let a = pick(far, FRAC_PI_4 + a, a);
            let a = pick(steep, FRAC_PI_2 - a, a);
            let a = pick(x.to_bits() >> 31 != 0, PI - a, a);
            *o = pick(y.to_bits() >> 31 != 0, -a, a);
        }
        if special != 0 {
            for ((&y, &x), o) in y.iter().zip(x).zip(&mut out) {
                if !(x.is_finite() && y.is_finite()) {
                    *o = crate::math::atan2(y, x);
                }
            }
        }
        out
    }
}

// Cephes expf.
const LOG2_E: f32 = core::f32::consts::LOG2_E;
const LN2_1: f32 = 0.693_359_375;
const LN2_2: f32 = -2.121_944_4e-4;
const E1: f32 = 5.000_000_120_1e-1;
const E2: f32 = 1.666_666_545_9e-1;
const E3: f32 = 4.166_579_589_4e-2;
const E4: f32 = 8.333_451_907_3e-3;
const E5: f32 = 1.398_199_950_7e-3;
const E6: f32 = 1.987_569_150_0e-4;
/// |x| below which the polynomial exp is used (2ⁿ stays a normal number).
const EXP_MAX: f32 = 87.0;

/// Whether the polynomial exp takes `x` (NaN fails the comparison too).
#[inline(always)]
fn exp_inside(x: f32) -> bool {
    crate::math::abs(x) < EXP_MAX
}

/// eˣ per lane: n = round(x / ln 2), r = x − n·ln 2 (in two parts), a polynomial of r, and
/// 2ⁿ (n ∈ [−126, 126]) as one multiplication by its bit pattern.
#[inline(always)]
pub fn exp<const L: usize>(x: &[f32; L]) -> [f32; L] {
    let mut out = [0.0f32; L];
    let mut special = 0u32;
    for (&x, o) in x.iter().zip(&mut out) {
        let inside = exp_inside(x);
        special |= u32::from(!inside);
        let x = pick(inside, x, 0.0);
        let shifted = x * LOG2_E + ROUND;
        let n = shifted - ROUND;
        let r = (x - n * LN2_1) - n * LN2_2;
        let z = r * r;
        let p = (((((E6 * r + E5) * r + E4) * r + E3) * r + E2) * r + E1) * z + r + 1.0;
        // n + 127 in the exponent field: the low bits of `shifted` hold n.
        let biased = shifted
            .to_bits()
            .wrapping_sub(ROUND.to_bits())
            .wrapping_add(127);
        *o = p * f32::from_bits(biased << 23);
    }
    if special != 0 {
        for (&x, o) in x.iter().zip(&mut out) {
            if !exp_inside(x) {
                *o = crate::math::exp(x);
            }
        }
    }
    out
}

/// (sin x, cos x) per lane.
#[inline(always)]
pub fn sin_cos<const L: usize>(x: &[f32; L]) -> ([f32; L], [f32; L]) {
    #[cfg(not(feature = "micromath"))]
    {
        poly::sin_cos(x)
    }
    #[cfg(feature = "micromath")]
    {
        (x.map(super::sin), x.map(super::cos))
    }
}

/// sin x per lane.
#[inline(always)]
pub fn sin<const L: usize>(x: &[f32; L]) -> [f32; L] {
    sin_cos(x).0
}

/// cos x per lane.
#[inline(always)]
pub fn cos<const L: usize>(x: &[f32; L]) -> [f32; L] {
    sin_cos(x).1
}

/// atan2(y, x) per lane.
#[inline(always)]
pub fn atan2<const L: usize>(y: &[f32; L], x: &[f32; L]) -> [f32; L] {
    #[cfg(not(feature = "micromath"))]
    {
        poly::atan2(y, x)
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

    /// Arguments: specials, the domain edges ± a few ulps, a deterministic spread of
    /// magnitudes over many binades with both signs, and a dense sweep of [−20, 20].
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
        for edge in [8192.0f32, 87.0, 0.414_213_56, 1.0] {
            for d in 0..8u32 {
                for bits in [edge.to_bits() + d, edge.to_bits() - d] {
                    v.push(f32::from_bits(bits));
                    v.push(-f32::from_bits(bits));
                }
            }
        }
        // A xorshift walk over bit patterns of |x| in [2⁻³⁰, 2³⁰].
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..400_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let bits = 0x3080_0000 + (s as u32 % (0x4e80_0000 - 0x3080_0000));
            v.push(f32::from_bits(bits | ((s >> 40) as u32 & 1) << 31));
        }
        for i in 0..600_000 {
            v.push(-20.0 + 40.0 * i as f32 / 600_000.0);
        }
        v
    }

    /// Distance in units in the last place of the correctly rounded `want` (f64 reference).
    fn ulps(got: f32, want: f64) -> f64 {
        let w = want as f32;
        let ulp = f32::from_bits(w.abs().to_bits() + 1) - w.abs();
        (f64::from(got) - want).abs() / f64::from(ulp.max(f32::from_bits(1)))
    }

    /// The worst error of each function over [`arguments`], within the module doc's bounds;
    /// arguments outside the polynomials' domains give the scalar function's bits.
    #[test]
    fn lane_math_is_within_its_bounds() {
        let xs = arguments();
        // (worst ulps, argument) per function: sin, cos, atan2, exp.
        let mut worst = [(0.0f64, 0.0f32, 0.0f32); 4];
        let mut note = |f: usize, e: f64, x: f32, y: f32| {
            if e > worst[f].0 || e.is_nan() {
                worst[f] = (e, x, y);
            }
        };
        let mut specials_wrong = 0;
        for (ci, chunk) in xs.chunks_exact(L).enumerate() {
            let x: [f32; L] = core::array::from_fn(|i| chunk[i]);
            // A second operand for atan2: the chunk rotated, and scaled by the chunk index.
            let y: [f32; L] =
                core::array::from_fn(|i| chunk[(i + 3) % L] * [1.0, 1e-9, 1e9, 0.5, 3.0][ci % 5]);
            let (s, c) = sin_cos(&x);
            let (s1, c1) = (sin(&x), cos(&x));
            let (e, a, r) = (exp(&x), atan2(&y, &x), atan2(&x, &y));
            let (q, ab) = (sqrt(&x), abs(&x));
            for i in 0..L {
                let (xi, yi) = (x[i], y[i]);
                let (x64, y64) = (f64::from(xi), f64::from(yi));
                assert_eq!(s[i].to_bits(), s1[i].to_bits());
                assert_eq!(c[i].to_bits(), c1[i].to_bits());
                assert!(same(q[i], crate::math::sqrt(xi)), "sqrt({xi})");
                assert!(same(ab[i], crate::math::abs(xi)), "abs({xi})");
                if xi.abs() <= 8192.0 {
                    note(0, ulps(s[i], libm::sin(x64)), xi, 0.0);
                    note(1, ulps(c[i], libm::cos(x64)), xi, 0.0);
                } else {
                    specials_wrong += usize::from(!same(s[i], crate::math::sin(xi)));
                    specials_wrong += usize::from(!same(c[i], crate::math::cos(xi)));
                }
                if xi.abs() < 87.0 {
                    note(3, ulps(e[i], libm::exp(x64)), xi, 0.0);
                } else {
                    specials_wrong += usize::from(!same(e[i], crate::math::exp(xi)));
                }
                for (got, (yy, xx), (y64, x64)) in
                    [(a[i], (yi, xi), (y64, x64)), (r[i], (xi, yi), (x64, y64))]
                {
                    if xx.is_finite() && yy.is_finite() {
                        let want = libm::atan2(y64, x64);
                        let signs = got.is_sign_negative() == want.is_sign_negative();
                        assert!(signs || want == 0.0, "atan2({yy}, {xx}) = {got}, {want}");
                        note(2, ulps(got, want), yy, xx);
                    } else {
                        specials_wrong += usize::from(!same(got, crate::math::atan2(yy, xx)));
                    }
                }
            }
        }
        std::eprintln!("worst (ulps, x, y): sin/cos/atan2/exp {worst:?}");
        assert_eq!(specials_wrong, 0);
        for (f, (bound, name)) in [(2.0, "sin"), (2.0, "cos"), (3.0, "atan2"), (1.0, "exp")]
            .into_iter()
            .enumerate()
        {
            assert!(
                worst[f].0 <= bound,
                "{name}: {:?} over {bound} ulps",
                worst[f]
            );
        }
    }

    /// IEEE's atan2 on the axes and at the signed zeros.
    #[test]
    fn atan2_axes_and_signed_zeros() {
        use core::f32::consts::{FRAC_PI_2, PI};
        let cases: [(f32, f32, f32); 10] = [
            (0.0, 0.0, 0.0),
            (-0.0, 0.0, -0.0),
            (0.0, -0.0, PI),
            (-0.0, -0.0, -PI),
            (0.0, -3.0, PI),
            (-0.0, -3.0, -PI),
            (2.0, 0.0, FRAC_PI_2),
            (2.0, -0.0, FRAC_PI_2),
            (-2.0, 0.0, -FRAC_PI_2),
            (1.0, 1.0, core::f32::consts::FRAC_PI_4),
        ];
        let y = cases.map(|c| c.0);
        let x = cases.map(|c| c.1);
        let got = atan2(&y, &x);
        for (g, (y, x, want)) in got.iter().zip(cases) {
            assert_eq!(g.to_bits(), want.to_bits(), "atan2({y}, {x}) = {g}");
        }
    }

    fn same(a: f32, b: f32) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }
}
