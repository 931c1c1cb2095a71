//! The statistics of the study report, its claims and the sampler's fit: the mean and sample
//! variance, Student's 95 % interval for a mean ([`MeanCi`], [`student`]), Welch's for a
//! difference of means ([`welch`]), and Pearson's χ² goodness of fit ([`chi_square`]). The
//! distributions are statrs': the t quantile ([`t975`]) is its Student's t `inverse_cdf`, the χ²
//! p-value ([`chi_square_sf`]) its χ² survival function.

use statrs::distribution::{ChiSquared, ContinuousCDF, StudentsT};

/// The mean and the sample variance (n − 1 in the denominator) of `v`; NaN where undefined.
pub fn mean_var(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    (
        mean,
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0),
    )
}

/// Student's t quantile t₀.₉₇₅ with `df` degrees of freedom (NaN for an invalid df).
pub fn t975(df: f64) -> f64 {
    StudentsT::new(0.0, 1.0, df)
        .map(|d| d.inverse_cdf(0.975))
        .unwrap_or(f64::NAN)
}

/// A mean over seeds (or runs) with its 95 % confidence half-width (NaN below two values).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeanCi {
    /// Values averaged.
    pub n: usize,
    /// Their mean (NaN for none).
    pub mean: f64,
    /// Half-width of the 95 % interval, Student's t (NaN for fewer than two values).
    pub ci95: f64,
}

impl MeanCi {
    /// Of `values` (NaNs, e.g. an empty N_obst, left out): mean ± t₀.₉₇₅,ₙ₋₁ · s/√n.
    pub fn of(values: &[f64]) -> MeanCi {
        let v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
        let n = v.len();
        let (mean, var) = mean_var(&v);
        let ci95 = if n < 2 {
            f64::NAN
        } else {
            t975((n - 1) as f64) * (var / n as f64).sqrt()
        };
        MeanCi { n, mean, ci95 }
    }
}

/// An interval estimate: `estimate` in [`lo`, `hi`] at 95 %, with its degrees of freedom.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// The point estimate.
    pub estimate: f64,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Degrees of freedom of the t quantile.
    pub df: f64,
}

/// Welch's 95 % interval for mean(a) − mean(b) (unequal variances, Welch–Satterthwaite degrees
/// of freedom); `None` below two values in either.
pub fn welch(a: &[f64], b: &[f64]) -> Option<Interval> {
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    let ((ma, va), (mb, vb)) = (mean_var(a), mean_var(b));
    let (sa, sb) = (va / a.len() as f64, vb / b.len() as f64);
    let se2 = sa + sb;
    let estimate = ma - mb;
    if se2 == 0.0 {
        return Some(Interval {
            estimate,
            lo: estimate,
            hi: estimate,
            df: f64::INFINITY,
        });
    }
    let df = se2 * se2 / (sa * sa / (a.len() - 1) as f64 + sb * sb / (b.len() - 1) as f64);
    let half = t975(df) * se2.sqrt();
    Some(Interval {
        estimate,
        lo: estimate - half,
        hi: estimate + half,
        df,
    })
}

/// Student's 95 % interval for the mean of `a` (as [`MeanCi`]); `None` below two values.
pub fn student(a: &[f64]) -> Option<Interval> {
    let m = MeanCi::of(a);
    (m.n >= 2).then(|| Interval {
        estimate: m.mean,
        lo: m.mean - m.ci95,
        hi: m.mean + m.ci95,
        df: (m.n - 1) as f64,
    })
}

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

/// P(χ²_df ≥ x) (df ≥ 1; NaN for df = 0, which [`chi_square`] never asks).
pub fn chi_square_sf(x: f64, df: usize) -> f64 {
    ChiSquared::new(df as f64).map_or(f64::NAN, |d| d.sf(x))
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
    fn mean_and_interval_match_students_table() {
        // t(0.975, 2) = 4.303 (any t table); s = 0.1 for 0.6, 0.7, 0.8.
        let m = MeanCi::of(&[0.6, 0.7, 0.8]);
        assert!((m.mean - 0.7).abs() < 1e-12);
        assert!(
            (m.ci95 - 4.302_653 * 0.1 / 3f64.sqrt()).abs() < 1e-5,
            "{m:?}"
        );
        // t(0.975, 9) = 2.262.
        let ten: Vec<f64> = (0..10).map(|i| f64::from(i) / 10.0).collect();
        let m = MeanCi::of(&ten);
        let s = (ten.iter().map(|x| (x - 0.45).powi(2)).sum::<f64>() / 9.0).sqrt();
        assert!(
            (m.ci95 - 2.262_157 * s / 10f64.sqrt()).abs() < 1e-5,
            "{m:?}"
        );
        let one = MeanCi::of(&[0.5, f64::NAN]);
        assert_eq!((one.n, one.mean), (1, 0.5));
        assert!(one.ci95.is_nan());
    }

    #[test]
    fn welch_with_equal_variances_and_sizes_is_students_pooled_interval() {
        // s² = 1 in both, n = 3: Welch's df = (2/3)² / (2 · (1/3)² / 2) = 4 = n_a + n_b − 2, and
        // t(0.975, 4) = 2.776 445 (any t table); se = √(2/3).
        let i = welch(&[4.0, 5.0, 6.0], &[1.0, 2.0, 3.0]).unwrap();
        assert!((i.df - 4.0).abs() < 1e-12, "{i:?}");
        let half = 2.776_445 * (2.0f64 / 3.0).sqrt();
        assert!((i.estimate - 3.0).abs() < 1e-12);
        assert!(
            (i.lo - (3.0 - half)).abs() < 1e-5 && (i.hi - (3.0 + half)).abs() < 1e-5,
            "{i:?}"
        );
        assert!(i.lo > 0.0);
        // The other way round: wholly below.
        let j = welch(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]).unwrap();
        assert!(j.hi < 0.0);
    }

    #[test]
    fn welch_degrees_of_freedom_follow_satterthwaite() {
        // s_a² = 0.01 (n 3), s_b² = 0.1 (n 5): df = (0.01/3 + 0.02)² / ((0.01/3)²/2 + 0.02²/4)
        // = 5.1579 (by hand), between the t table's 5 and 6 rows: 2.571 > t > 2.447.
        let i = welch(&[0.6, 0.7, 0.8], &[0.1, 0.3, 0.5, 0.7, 0.9]).unwrap();
        assert!((i.df - 5.157_895).abs() < 1e-5, "{i:?}");
        let t = (i.hi - i.estimate) / (0.01f64 / 3.0 + 0.02).sqrt();
        assert!(t < 2.571 && t > 2.447, "t = {t}");
        // Overlapping groups: the interval spans 0.
        assert!(i.lo < 0.0 && i.hi > 0.0);
        assert!(welch(&[0.5], &[0.1, 0.2]).is_none());
    }

    #[test]
    fn survival_function_matches_closed_forms() {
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
