//! The statistics of the study report, its claims and the sampler's fit: the mean and sample
//! variance, Student's 95 % interval for a mean ([`MeanCi`], [`student`]), Welch's for a
//! difference of means ([`welch`]), the least-squares slope with its interval ([`slope`]), the
//! two-sided p-value of an interval's bound ([`Interval::p_two_sided`]), Holm's step-down
//! adjustment of a family of p-values ([`holm`]), the balanced two-way analysis of variance
//! ([`two_way`]), and Pearson's χ² goodness of fit ([`chi_square`]). The distributions are statrs': the t quantile ([`t975`]) is its Student's t
//! `inverse_cdf`, the t p-value its survival function, the F p-value Fisher–Snedecor's, the χ² p-value ([`chi_square_sf`]) its χ² survival
//! function.

use statrs::distribution::{ChiSquared, ContinuousCDF, FisherSnedecor, StudentsT};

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
    /// Standard error of the estimate: `hi − estimate = t₀.₉₇₅,df · se`.
    pub se: f64,
}

impl Interval {
    /// `estimate ± t₀.₉₇₅,df · se`.
    fn t(estimate: f64, se: f64, df: f64) -> Interval {
        let half = if se == 0.0 { 0.0 } else { t975(df) * se };
        Interval {
            estimate,
            lo: estimate - half,
            hi: estimate + half,
            df,
            se,
        }
    }

    /// The two-sided p-value of the t test of `estimate = bound`: P(|T_df| ≥ |t|) with
    /// t = (estimate − bound)/se. The interval excludes `bound` exactly when this is below 0.05.
    /// A zero standard error gives 0 (or 1 when the estimate is the bound).
    pub fn p_two_sided(&self, bound: f64) -> f64 {
        if self.se == 0.0 {
            return if self.estimate == bound { 1.0 } else { 0.0 };
        }
        let t = (self.estimate - bound) / self.se;
        StudentsT::new(0.0, 1.0, self.df).map_or(f64::NAN, |d| 2.0 * d.sf(t.abs()))
    }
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
        return Some(Interval::t(estimate, 0.0, f64::INFINITY));
    }
    let df = se2 * se2 / (sa * sa / (a.len() - 1) as f64 + sb * sb / (b.len() - 1) as f64);
    Some(Interval::t(estimate, se2.sqrt(), df))
}

/// Student's 95 % interval for the mean of `a` (as [`MeanCi`]); `None` below two values.
pub fn student(a: &[f64]) -> Option<Interval> {
    let m = MeanCi::of(a);
    (m.n >= 2).then(|| {
        let (_, var) = mean_var(a);
        Interval::t(m.mean, (var / m.n as f64).sqrt(), (m.n - 1) as f64)
    })
}

/// The least-squares slope of `y` on `x` with Student's 95 % interval (n − 2 degrees of
/// freedom, se = √(s² / Sxx), s² the residual variance); `None` below three points or when
/// every x is the same.
pub fn slope(x: &[f64], y: &[f64]) -> Option<Interval> {
    let n = x.len().min(y.len());
    if n < 3 {
        return None;
    }
    let (x, y) = (&x[..n], &y[..n]);
    let (mx, my) = (mean_var(x).0, mean_var(y).0);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let b = sxy / sxx;
    let sse: f64 = x
        .iter()
        .zip(y)
        .map(|(a, c)| (c - my - b * (a - mx)).powi(2))
        .sum();
    let df = (n - 2) as f64;
    Some(Interval::t(b, (sse / df / sxx).sqrt(), df))
}

/// Holm's step-down adjustment (Holm 1979): with the m p-values sorted ascending, the i-th
/// (from 0) becomes max over j ≤ i of min(1, (m − j) · p₍ⱼ₎), returned in the input's order.
/// Rejecting where the adjusted value is below α keeps the family-wise error rate at α. A NaN
/// p-value counts as 1.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let clean: Vec<f64> = p
        .iter()
        .map(|&v| if v.is_nan() { 1.0 } else { v })
        .collect();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&i, &j| clean[i].total_cmp(&clean[j]));
    let mut out = vec![0.0; m];
    let mut running = 0.0f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * clean[i]).min(1.0));
        out[i] = running;
    }
    out
}

/// One source of variation of a two-way analysis of variance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Source {
    /// Sum of squares.
    pub ss: f64,
    /// Degrees of freedom.
    pub df: f64,
    /// F = (ss/df) / (residual ss / residual df); NaN for the residual itself.
    pub f: f64,
    /// P(F_{df, residual df} ≥ f); NaN for the residual.
    pub p: f64,
}

/// A balanced two-way layout with replication, factors A (rows) and B (columns).
#[derive(Debug, Clone, PartialEq)]
pub struct TwoWay {
    /// Factor A's main effect.
    pub a: Source,
    /// Factor B's main effect.
    pub b: Source,
    /// The interaction A × B.
    pub ab: Source,
    /// Within cells.
    pub residual: Source,
    /// Each level of A: its marginal mean with Student's 95 % interval from the residual mean
    /// square (mean ± t₀.₉₇₅,df_E · √(MS_E / (b·n))).
    pub a_means: Vec<Interval>,
    /// Each level of B, the same with a·n.
    pub b_means: Vec<Interval>,
}

/// The two-way analysis of variance of `cells[i][j]`, the replicates of level i of A and j of B:
/// the classical decomposition SS_total = SS_A + SS_B + SS_AB + SS_E with F tests against the
/// residual. `None` unless the layout is balanced (every cell has the same n ≥ 2) with at
/// least two levels of each factor.
pub fn two_way(cells: &[Vec<Vec<f64>>]) -> Option<TwoWay> {
    let la = cells.len();
    let lb = cells.first()?.len();
    let n = cells.first()?.first()?.len();
    if la < 2
        || lb < 2
        || n < 2
        || cells
            .iter()
            .any(|r| r.len() != lb || r.iter().any(|c| c.len() != n))
    {
        return None;
    }
    let (fa, fb, fnn) = (la as f64, lb as f64, n as f64);
    let cell: Vec<Vec<f64>> = cells
        .iter()
        .map(|r| r.iter().map(|c| mean_var(c).0).collect())
        .collect();
    let row: Vec<f64> = cell.iter().map(|r| r.iter().sum::<f64>() / fb).collect();
    let col: Vec<f64> = (0..lb)
        .map(|j| cell.iter().map(|r| r[j]).sum::<f64>() / fa)
        .collect();
    let grand = row.iter().sum::<f64>() / fa;
    let ss_a = fb * fnn * row.iter().map(|m| (m - grand).powi(2)).sum::<f64>();
    let ss_b = fa * fnn * col.iter().map(|m| (m - grand).powi(2)).sum::<f64>();
    let mut ss_ab = 0.0;
    let mut ss_e = 0.0;
    for i in 0..la {
        for j in 0..lb {
            ss_ab += fnn * (cell[i][j] - row[i] - col[j] + grand).powi(2);
            ss_e += cells[i][j]
                .iter()
                .map(|y| (y - cell[i][j]).powi(2))
                .sum::<f64>();
        }
    }
    let df_e = fa * fb * (fnn - 1.0);
    let ms_e = ss_e / df_e;
    let source = |ss: f64, df: f64| {
        let f = (ss / df) / ms_e;
        let p = FisherSnedecor::new(df, df_e).map_or(f64::NAN, |d| d.sf(f));
        Source { ss, df, f, p }
    };
    let marginal = |means: &[f64], count: f64| -> Vec<Interval> {
        means
            .iter()
            .map(|&m| Interval::t(m, (ms_e / count).sqrt(), df_e))
            .collect()
    };
    Some(TwoWay {
        a: source(ss_a, fa - 1.0),
        b: source(ss_b, fb - 1.0),
        ab: source(ss_ab, (fa - 1.0) * (fb - 1.0)),
        residual: Source {
            ss: ss_e,
            df: df_e,
            f: f64::NAN,
            p: f64::NAN,
        },
        a_means: marginal(&row, fb * fnn),
        b_means: marginal(&col, fa * fnn),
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

impl Gof {
    /// Whether there was a test: at least 2 bins after merging (or an impossible observation).
    pub fn tested(&self) -> bool {
        self.df > 0 || self.statistic.is_infinite()
    }
}

/// P(χ²_df ≥ x) (df ≥ 1; NaN for df = 0).
pub fn chi_square_sf(x: f64, df: usize) -> f64 {
    ChiSquared::new(df as f64).map_or(f64::NAN, |d| d.sf(x))
}

/// Pearson's test of `observed` counts against the probabilities `expected` (same length, summing
/// to 1 over the bins that can occur). Bins whose expected count is below 5 are merged into one
/// (dropped if that merged bin still expects less than 5 and observed nothing). An observed
/// count in a bin of probability 0 makes the statistic infinite (p = 0). Fewer than 2 bins
/// after merging leave nothing to test: df = 0 and p = NaN ([`Gof::tested`] is false).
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
    let df = bins.saturating_sub(1);
    Gof {
        statistic: stat,
        df,
        p_value: if !stat.is_finite() {
            0.0
        } else if df == 0 {
            f64::NAN
        } else {
            chi_square_sf(stat, df)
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
    fn p_values_match_r() {
        // R: t.test(c(4, 5, 6), c(1, 2, 3)) gives t = 3.6742, df = 4, p-value = 0.02131.
        let i = welch(&[4.0, 5.0, 6.0], &[1.0, 2.0, 3.0]).unwrap();
        assert!((i.p_two_sided(0.0) - 0.021_31).abs() < 1e-5, "{i:?}");
        // R: t.test(c(0.6, 0.7, 0.8), mu = 0.5) gives t = 3.4641, df = 2, p-value = 0.07418.
        let i = student(&[0.6, 0.7, 0.8]).unwrap();
        assert!((i.p_two_sided(0.5) - 0.074_18).abs() < 1e-5, "{i:?}");
        // A zero spread: certain unless the estimate is the bound.
        let flat = welch(&[1.0, 1.0], &[0.0, 0.0]).unwrap();
        assert_eq!((flat.p_two_sided(0.0), flat.p_two_sided(1.0)), (0.0, 1.0));
    }

    #[test]
    fn slope_matches_r_lm() {
        // R: summary(lm(y ~ x)) for x = 1..5, y = 2, 4, 5, 4, 5: slope 0.6, std. error 0.2828,
        // t = 2.121, Pr(>|t|) = 0.124 on 3 df.
        let i = slope(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 4.0, 5.0, 4.0, 5.0]).unwrap();
        assert!((i.estimate - 0.6).abs() < 1e-12, "{i:?}");
        assert!((i.se - 0.08f64.sqrt()).abs() < 1e-12, "{i:?}");
        assert_eq!(i.df, 3.0);
        assert!((i.p_two_sided(0.0) - 0.1240).abs() < 5e-4, "{i:?}");
        assert!(
            (i.hi - 0.6 - 3.182_446 * 0.08f64.sqrt()).abs() < 1e-5,
            "{i:?}"
        );
        // Too few points, or no spread in x.
        assert!(slope(&[1.0, 2.0], &[1.0, 2.0]).is_none());
        assert!(slope(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).is_none());
    }

    #[test]
    fn two_way_recovers_a_constructed_layout() {
        // y = μ + α_i + β_j + ε with Σα = Σβ = 0, no interaction, and within-cell deviations
        // ±e summing to zero in every cell: SS_A = b·n·Σα², SS_B = a·n·Σβ², SS_AB = 0,
        // SS_E = a·b·n·e², by construction.
        let (alpha, beta, e) = ([-0.1, 0.0, 0.1], [0.05, -0.05], 0.02);
        let cells: Vec<Vec<Vec<f64>>> = alpha
            .iter()
            .map(|a| {
                beta.iter()
                    .map(|b| vec![0.7 + a + b + e, 0.7 + a + b - e])
                    .collect()
            })
            .collect();
        let t = two_way(&cells).unwrap();
        assert!((t.a.ss - 2.0 * 2.0 * 0.02).abs() < 1e-12, "{t:?}");
        assert!((t.b.ss - 3.0 * 2.0 * 0.005).abs() < 1e-12, "{t:?}");
        assert!(
            t.ab.ss.abs() < 1e-12 && (t.ab.p - 1.0).abs() < 1e-9,
            "{t:?}"
        );
        assert!((t.residual.ss - 12.0 * e * e).abs() < 1e-12, "{t:?}");
        assert_eq!(
            (t.a.df, t.b.df, t.ab.df, t.residual.df),
            (2.0, 1.0, 2.0, 6.0)
        );
        // F_A = (0.08/2)/(0.0048/6) = 50 on (2, 6): p = (1 + 2·50/6)^(−3) (the F(2, m) tail
        // in closed form, (1 + 2F/m)^(−m/2)).
        assert!((t.a.f - 50.0).abs() < 1e-9, "{t:?}");
        assert!(
            (t.a.p - (1.0 + 100.0 / 6.0f64).powi(-3)).abs() < 1e-12,
            "{t:?}"
        );
        // Marginal means: μ + α_i, half-width t(0.975, 6) · √(MS_E / 4) = 2.446912 · 0.01414.
        assert!((t.a_means[2].estimate - 0.8).abs() < 1e-12);
        let half = 2.446_912 * (0.0008f64 / 4.0).sqrt();
        assert!((t.a_means[2].hi - 0.8 - half).abs() < 1e-6, "{t:?}");
        // An unbalanced or too small layout is not analysed.
        let mut unbalanced = cells.clone();
        unbalanced[0][0].push(0.5);
        assert!(two_way(&unbalanced).is_none());
        assert!(two_way(&cells[..1]).is_none());
    }

    #[test]
    fn holm_matches_r_p_adjust() {
        // R: p.adjust(c(0.01, 0.04, 0.03, 0.005), "holm") = 0.03 0.06 0.06 0.02.
        let adj = holm(&[0.01, 0.04, 0.03, 0.005]);
        for (a, e) in adj.iter().zip([0.03, 0.06, 0.06, 0.02]) {
            assert!((a - e).abs() < 1e-12, "{adj:?}");
        }
        // Capped at 1; NaN counts as 1; one p-value is its own adjustment.
        assert_eq!(holm(&[0.6, 0.7]), vec![1.0, 1.0]);
        assert_eq!(holm(&[f64::NAN, 0.01]), vec![1.0, 0.02]);
        assert_eq!(holm(&[0.03]), vec![0.03]);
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
        // Issue 29, class O: 12 draws over 121 cells merge into one bin: no test (it said
        // df = 1, p = 1).
        let few = chi_square(&[1; 12], &[1.0 / 12.0; 12]);
        assert!(
            !few.tested() && few.df == 0 && few.p_value.is_nan(),
            "{few:?}"
        );
        assert!(ok.tested());
    }
}
