//! Pearson's chi-square goodness of fit (the p-value is statrs' χ² survival function), and the
//! fit of the CR-targeted sampler's draws to its target ([`SamplerFit`]), which `veer-train
//! scenarios sample` prints and the sampler's test asserts.

use statrs::distribution::{ChiSquared, ContinuousCDF};
use veer_host::scenario::sampler::Sampler;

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

/// What `count` draws of a sampler gave, against the sampler's own target (after any
/// renormalisation it reported): the counts over (N_obst, hits) cells, flattened as
/// `(n − 1)·(cells + 1) + hits`, the target alike, Pearson's test, and the drawn record indices
/// if asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct SamplerFit {
    /// Grid cells of the pool (CR = hits / cells).
    pub cells: usize,
    /// Draws per (N_obst, hits) cell.
    pub counts: Vec<u64>,
    /// The sampler's target probability of each cell.
    pub target: Vec<f64>,
    /// Pearson's test of `counts` against `target`.
    pub gof: Gof,
    /// The drawn record indices, in draw order (empty unless kept).
    pub drawn: Vec<u64>,
}

impl SamplerFit {
    /// Draws `count` times from `sampler`; `keep` keeps the drawn indices.
    pub fn draw(sampler: &mut Sampler, count: u64, keep: bool) -> Self {
        let cells = sampler.index().cells() as usize;
        let mut counts = vec![0u64; 3 * (cells + 1)];
        let mut drawn = Vec::new();
        for _ in 0..count {
            let d = sampler.draw();
            counts[(usize::from(d.n_obst).clamp(1, 3) - 1) * (cells + 1) + usize::from(d.hits)] +=
                1;
            if keep {
                drawn.push(d.index);
            }
        }
        let target: Vec<f64> = sampler.target().iter().flatten().copied().collect();
        let gof = chi_square(&counts, &target);
        SamplerFit {
            cells,
            counts,
            target,
            gof,
            drawn,
        }
    }

    /// The share of draws with `n` obstacles (1 ..= 3).
    pub fn share(&self, n: usize) -> f64 {
        let c = self.cells + 1;
        let total = self.counts.iter().sum::<u64>().max(1) as f64;
        let n = n.clamp(1, 3);
        self.counts[(n - 1) * c..n * c].iter().sum::<u64>() as f64 / total
    }

    /// The mean CR of the draws.
    pub fn mean_cr(&self) -> f64 {
        let c = self.cells + 1;
        let total = self.counts.iter().sum::<u64>().max(1) as f64;
        self.counts
            .iter()
            .enumerate()
            .map(|(i, &k)| k as f64 * (i % c) as f64 / self.cells.max(1) as f64)
            .sum::<f64>()
            / total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
