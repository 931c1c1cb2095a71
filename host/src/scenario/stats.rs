//! CR histograms of a scenario file, per number of obstacles.

use super::format::FormatError;
use super::pool::ScenarioFile;
use std::fmt::Write as _;

/// Counts of records by N_obst (1..=3) and hits (0..=cells).
#[derive(Debug, Clone, PartialEq)]
pub struct CrHistogram {
    /// Grid cells (the CR denominator).
    pub cells: u32,
    /// `counts[n - 1][hits]`.
    pub counts: [Vec<u64>; 3],
}

impl CrHistogram {
    /// An empty histogram for `cells` grid cells.
    pub fn new(cells: u32) -> Self {
        let row = vec![0; cells as usize + 1];
        CrHistogram {
            cells,
            counts: [row.clone(), row.clone(), row],
        }
    }

    /// The histogram of every record of `file`.
    pub fn of(file: &ScenarioFile) -> Result<Self, FormatError> {
        let mut h = CrHistogram::new(file.header().cells());
        for r in file.records() {
            let r = r?;
            h.add(r.n_obst, r.hits);
        }
        Ok(h)
    }

    /// Counts one record.
    pub fn add(&mut self, n_obst: u8, hits: u16) {
        if let Some(c) = self
            .counts
            .get_mut(usize::from(n_obst).wrapping_sub(1))
            .and_then(|row| row.get_mut(usize::from(hits)))
        {
            *c += 1;
        }
    }

    /// Records with `n` obstacles.
    pub fn total_n(&self, n: usize) -> u64 {
        self.counts[n - 1].iter().sum()
    }

    /// All records.
    pub fn total(&self) -> u64 {
        (1..=3).map(|n| self.total_n(n)).sum()
    }

    /// Records at `hits` over all N.
    pub fn level(&self, hits: usize) -> u64 {
        self.counts.iter().map(|row| row[hits]).sum()
    }

    /// Levels 1..cells−1 (0 < CR < 1) with no record for `n` obstacles.
    pub fn empty_inner_levels(&self, n: usize) -> Vec<usize> {
        (1..self.cells as usize)
            .filter(|&k| self.counts[n - 1][k] == 0)
            .collect()
    }

    /// The table: a summary (count, CR = 0 share, CR = 1 share, empty inner levels per N) then
    /// one line per level k with the counts per N and all.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let share = |a: u64, b: u64| {
            if b == 0 {
                0.0
            } else {
                100.0 * a as f64 / b as f64
            }
        };
        let cells = self.cells as usize;
        let _ = writeln!(
            s,
            "{:>7} {:>10} {:>8} {:>8} {:>13}",
            "N_obst", "records", "CR=0 %", "CR=1 %", "empty levels"
        );
        for n in 1..=3 {
            let t = self.total_n(n);
            let _ = writeln!(
                s,
                "{:>7} {:>10} {:>8.3} {:>8.3} {:>13}",
                n,
                t,
                share(self.counts[n - 1][0], t),
                share(self.counts[n - 1][cells], t),
                self.empty_inner_levels(n).len()
            );
        }
        let t = self.total();
        let _ = writeln!(
            s,
            "{:>7} {:>10} {:>8.3} {:>8.3}",
            "all",
            t,
            share(self.level(0), t),
            share(self.level(cells), t)
        );
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "{:>5} {:>8} {:>10} {:>10} {:>10} {:>10}",
            "hits", "CR", "N=1", "N=2", "N=3", "all"
        );
        for k in 0..=cells {
            let _ = writeln!(
                s,
                "{:>5} {:>8.4} {:>10} {:>10} {:>10} {:>10}",
                k,
                k as f64 / self.cells as f64,
                self.counts[0][k],
                self.counts[1][k],
                self.counts[2][k],
                self.level(k)
            );
        }
        s
    }
}

/// A PNG of the histogram over 0 < CR < 1: bars at the levels k/cells, stacked by N_obst; the
/// shares of CR = 0 and CR = 1 (left out of the bars, which they would dwarf) go in the title.
#[cfg(feature = "plot")]
pub fn render_png(
    h: &CrHistogram,
    path: &std::path::Path,
    title: &str,
) -> Result<(), crate::plot::PlotError> {
    use crate::plot::{Series, StackedBars, PALETTE};
    let cells = h.cells.max(1) as usize;
    let w = 1.0 / cells as f64;
    let total = h.total().max(1) as f64;
    let share = |k: usize| 100.0 * h.level(k) as f64 / total;
    StackedBars {
        title: format!(
            "{title}: CR = 0 {:.1} %, CR = 1 {:.1} % (not drawn)",
            share(0),
            share(cells)
        ),
        x_label: "collision risk CR (0 < CR < 1)".into(),
        y_label: "scenarios".into(),
        x0: 0.5 * w,
        width: w,
        series: (1..=3)
            .map(|n| Series {
                label: format!("{n} obstacle{}", if n == 1 { "" } else { "s" }),
                values: h.counts[n - 1][1..cells]
                    .iter()
                    .map(|&c| c as f64)
                    .collect(),
                color: PALETTE[n - 1],
            })
            .collect(),
        // Generated scenarios crowd the high CR levels.
        legend_left: true,
    }
    .render(path, (1000, 560))
}
