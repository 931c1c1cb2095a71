//! The random baseline box's CR statistics (`veer-train baseline-stats`, SPEC §7): how risky
//! the initial situations of [`veer_host::scenario::source::BoxSampler`] are, by the number of
//! threatening obstacles.

use rayon::prelude::*;
use std::fmt::Write as _;
use veer_core::baseline::BoxRules;
use veer_core::dynamics::Dynamics;
use veer_core::preset::RiskProfile;
use veer_core::risk::{assess, Encounter, Grid};
use veer_host::model::ModelKind;
use veer_host::scenario::source::{BoxError, BoxSampler};
use veer_host::with_model;

/// CR statistics of box situations.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxStats {
    /// Grid cells.
    pub cells: u32,
    /// Obstacles per situation.
    pub obstacles: usize,
    /// `counts[hits][threatening]`: situations by hits (0..=cells) and threatening obstacles.
    pub counts: Vec<Vec<u64>>,
}

impl BoxStats {
    fn new(cells: u32, obstacles: usize) -> Self {
        BoxStats {
            cells,
            obstacles,
            counts: vec![vec![0; obstacles + 1]; cells as usize + 1],
        }
    }

    fn merge(mut self, other: BoxStats) -> Self {
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        self
    }

    /// All situations.
    pub fn total(&self) -> u64 {
        self.counts.iter().flatten().sum()
    }

    /// Situations at `hits`.
    pub fn at(&self, hits: usize) -> u64 {
        self.counts[hits].iter().sum()
    }

    /// Share of CR = 0.
    pub fn share_cr0(&self) -> f64 {
        self.at(0) as f64 / self.total().max(1) as f64
    }

    /// Share of CR = 1.
    pub fn share_cr1(&self) -> f64 {
        self.at(self.cells as usize) as f64 / self.total().max(1) as f64
    }

    /// Situations with 0 < CR < 1 by number of threatening obstacles.
    pub fn inner_by_threat(&self) -> Vec<u64> {
        let mut v = vec![0; self.obstacles + 1];
        for row in &self.counts[1..self.cells as usize] {
            for (x, y) in v.iter_mut().zip(row) {
                *x += y;
            }
        }
        v
    }

    /// The table: shares of CR = 0 and 1, then 0 < CR < 1 in ten CR bins by threatening count.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let t = self.total();
        let pct = |x: u64| 100.0 * x as f64 / t.max(1) as f64;
        let _ = writeln!(s, "situations: {t}");
        let _ = writeln!(
            s,
            "CR = 0:     {:>8} ({:.2} %)",
            self.at(0),
            pct(self.at(0))
        );
        let c1 = self.at(self.cells as usize);
        let _ = writeln!(s, "CR = 1:     {c1:>8} ({:.2} %)", pct(c1));
        let inner = self.inner_by_threat();
        let n_inner: u64 = inner.iter().sum();
        let _ = writeln!(s, "0 < CR < 1: {n_inner:>8} ({:.2} %)", pct(n_inner));
        let _ = writeln!(s);
        let _ = write!(s, "{:>12}", "CR bin");
        for k in 1..=self.obstacles {
            let _ = write!(s, " {:>9}", format!("{k} threat"));
        }
        let _ = writeln!(s, " {:>9}", "all");
        let cells = self.cells as usize;
        for b in 0..10 {
            let (lo, hi) = (b as f64 / 10.0, (b + 1) as f64 / 10.0);
            let mut row = vec![0u64; self.obstacles + 1];
            for k in 1..cells {
                let cr = k as f64 / cells as f64;
                if cr > lo && (cr <= hi || b == 9) {
                    for (x, y) in row.iter_mut().zip(&self.counts[k]) {
                        *x += y;
                    }
                }
            }
            let _ = write!(
                s,
                "{:>12}",
                format!("({lo:.1},{hi:.1}{}", if b == 9 { ")" } else { "]" })
            );
            for x in &row[1..] {
                let _ = write!(s, " {x:>9}");
            }
            let _ = writeln!(s, " {:>9}", row.iter().sum::<u64>());
        }
        let _ = write!(s, "{:>12}", "share %");
        for x in &inner[1..] {
            let _ = write!(s, " {:>9.2}", 100.0 * *x as f64 / n_inner.max(1) as f64);
        }
        let _ = writeln!(s, " {:>9.2}", 100.0);
        s
    }

    /// A PNG histogram of 0 < CR < 1 by level, stacked and coloured by threatening obstacles.
    pub fn render_png(
        &self,
        path: &std::path::Path,
        title: &str,
    ) -> Result<(), veer_host::plot::PlotError> {
        use veer_host::plot::{Series, StackedBars, PALETTE};
        let cells = self.cells as usize;
        let w = 1.0 / cells as f64;
        StackedBars {
            title: format!(
                "{title}: CR = 0 {:.1} %, CR = 1 {:.1} % (not drawn)",
                100.0 * self.share_cr0(),
                100.0 * self.share_cr1()
            ),
            x_label: "collision risk CR (0 < CR < 1)".into(),
            y_label: "situations".into(),
            x0: 0.5 * w,
            width: w,
            series: (1..=self.obstacles)
                .map(|k| Series {
                    label: format!("{k} threatening"),
                    values: (1..cells).map(|h| self.counts[h][k] as f64).collect(),
                    color: PALETTE[(k - 1) % PALETTE.len()],
                })
                .collect(),
            legend_left: false,
        }
        .render(path, (1000, 560))
    }
}

/// CR and threatening obstacles (`veer_core::risk::assess` over all obstacles) of situations
/// 0..samples, in parallel on the current rayon pool.
pub fn box_stats(
    model: ModelKind,
    profile: RiskProfile,
    rules: BoxRules,
    grid: Grid,
    samples: u64,
    seed: u64,
) -> Result<BoxStats, BoxError> {
    with_model!(model, profile, |m| stats_with(
        m, rules, grid, samples, seed
    ))
}

fn stats_with<D: Dynamics + Sync>(
    model: D,
    rules: BoxRules,
    grid: Grid,
    samples: u64,
    seed: u64,
) -> Result<BoxStats, BoxError> {
    let sampler = BoxSampler::new(*model.preset(), rules, seed);
    let (cells, n) = (grid.cells(), rules.obstacles);
    (0..samples)
        .into_par_iter()
        .try_fold(
            || BoxStats::new(cells, n),
            |mut acc, i| {
                let s = sampler.situation(i)?;
                let a = assess(&model, &Encounter::new(&s.agent, &s.obstacles)?, &grid);
                let threat = (a.threatening_count() as usize).min(n);
                acc.counts[a.risk.hits as usize][threat] += 1;
                Ok(acc)
            },
        )
        .try_reduce(|| BoxStats::new(cells, n), |a, b| Ok(a.merge(b)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_count_every_situation_independently_of_threads() {
        let rules = BoxRules::default();
        let stats = || {
            let (m, p) = (ModelKind::PointMass, RiskProfile::Authors);
            box_stats(m, p, rules, Grid::default(), 300, 1).unwrap()
        };
        let a = stats();
        assert_eq!(a.total(), 300);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let b = one.install(stats);
        assert_eq!(a, b);
        // CR = 0 has no threatening obstacle; CR > 0 has at least one.
        assert!(a.counts[0][1..].iter().all(|&c| c == 0));
        assert!(a.counts[1..].iter().all(|row| row[0] == 0));
        assert!(a.table().contains("CR = 0"));
    }
}
