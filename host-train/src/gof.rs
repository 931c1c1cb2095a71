//! The goodness of fit of the CR-targeted sampler's draws to its target ([`SamplerFit`]): Pearson's
//! chi-square test ([`crate::stats::chi_square`]), which `veer-train scenarios sample` prints and
//! the sampler's test asserts.

use crate::stats::{chi_square, Gof};
use veer_host::scenario::sampler::Sampler;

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
