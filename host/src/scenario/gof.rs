//! Pearson's chi-square goodness of fit, with the p-value from a hand-written regularized upper
//! incomplete gamma function Q(a, x) (series for x < a + 1, Lentz continued fraction otherwise).

/// The result of a chi-square test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gof {
    /// Pearson's statistic Σ (O − E)² / E over the (merged) bins.
    pub statistic: f64,
    /// Degrees of freedom: bins − 1.
    pub df: usize,
    /// P(χ²_df ≥ statistic).
    pub p_value: f64,
    /// Bins after merging those with expected count below 5.
    pub bins: usize,
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, n = 9; |error| < 1e-13 for the arguments used here).
pub fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection.
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularized upper incomplete gamma function Q(a, x) = Γ(a, x) / Γ(a), a > 0, x ≥ 0.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let ln_pre = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        // P by its series, Q = 1 − P.
        let (mut sum, mut term, mut n) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            n += 1.0;
            term *= x / n;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (1.0 - sum * ln_pre.exp()).clamp(0.0, 1.0)
    } else {
        // Continued fraction (modified Lentz).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (ln_pre.exp() * h).clamp(0.0, 1.0)
    }
}

/// P(χ²_df ≥ x).
pub fn chi_square_sf(x: f64, df: usize) -> f64 {
    gamma_q(0.5 * df as f64, 0.5 * x)
}

/// Pearson's test of `observed` counts against the probabilities `expected` (same length, summing
/// to 1 over the bins that can occur). Bins whose expected count is below 5 are merged into one
/// (dropped if that merged bin still expects less than 5 and observed nothing). An observed
/// count in a bin of probability 0 makes the statistic infinite (p = 0).
pub fn chi_square(observed: &[u64], expected: &[f64]) -> Gof {
    let n: u64 = observed.iter().sum();
    let nf = n as f64;
    let (mut stat, mut bins) = (0.0, 0usize);
    let (mut rest_o, mut rest_e) = (0u64, 0.0);
    for (&o, &p) in observed.iter().zip(expected) {
        let e = p * nf;
        if p <= 0.0 {
            if o > 0 {
                stat = f64::INFINITY;
            }
            continue;
        }
        if e < 5.0 {
            rest_o += o;
            rest_e += e;
            continue;
        }
        stat += (o as f64 - e).powi(2) / e;
        bins += 1;
    }
    if rest_e >= 5.0 || (rest_e > 0.0 && rest_o > 0) {
        stat += (rest_o as f64 - rest_e).powi(2) / rest_e;
        bins += 1;
    }
    let df = bins.saturating_sub(1).max(1);
    Gof {
        statistic: stat,
        df,
        p_value: if stat.is_finite() {
            chi_square_sf(stat, df)
        } else {
            0.0
        },
        bins,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_matches_closed_forms() {
        // ln Γ(n) = ln (n−1)!
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
        // χ²_2: Q = exp(−x/2).
        for x in [0.1, 1.0, 3.0, 10.0, 40.0] {
            assert!(
                (chi_square_sf(x, 2) - (-x / 2.0f64).exp()).abs() < 1e-12,
                "{x}"
            );
        }
        // χ²_1: Q = erfc(sqrt(x/2)); at x = 3.841459 (the 95 % quantile) it is 0.05.
        assert!((chi_square_sf(3.841_459, 1) - 0.05).abs() < 1e-6);
        // χ²_100 95 % quantile 124.3421.
        assert!((chi_square_sf(124.342_1, 100) - 0.05).abs() < 1e-5);
    }

    #[test]
    fn chi_square_accepts_exact_and_rejects_wrong() {
        let p = [0.25, 0.25, 0.5];
        let ok = chi_square(&[2500, 2500, 5000], &p);
        assert_eq!(ok.statistic, 0.0);
        assert!((ok.p_value - 1.0).abs() < 1e-12);
        let bad = chi_square(&[3000, 3000, 4000], &p);
        assert!(bad.p_value < 1e-10);
        assert_eq!(chi_square(&[1, 0], &[0.0, 1.0]).p_value, 0.0);
    }
}
