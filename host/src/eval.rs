//! The summary of an evaluation: success ratio and minimum-distance statistics, overall, per
//! N_obst and per CR bin. veer has one evaluator, veer-sim's closed loop (`veer_sim::batch`,
//! without noise for validation and `veer-train eval`); this module is the one summary of its
//! results, which `veer-train eval`, the validation during training and `veer-sim run` print.

use crate::scenario::format::Record;
use veer_core::episode::Outcome;
use veer_core::obstacle::Obstacle;
use veer_core::state::State;

/// CR bin edges: (0, 0.2], (0.2, 0.4], (0.4, 0.6], (0.6, 0.8], (0.8, 1]; CR = 0 falls in the first.
pub const CR_BINS: [&str; 5] = ["(0,0.2]", "(0.2,0.4]", "(0.4,0.6]", "(0.6,0.8]", "(0.8,1]"];

/// The CR bin of `hits` out of `cells`.
pub fn cr_bin(hits: u16, cells: u32) -> usize {
    let cr = f64::from(hits) / f64::from(cells.max(1));
    // ceil(cr / 0.2) − 1, robust to the bin edges: k/121 never equals a multiple of 0.2 exactly
    // except 0 and 1.
    ((cr * 5.0).ceil() as usize).clamp(1, 5) - 1
}

/// How one scenario went, with the record's N_obst and CR.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeResult {
    /// The outcome.
    pub outcome: Outcome,
    /// Least centre distance to any obstacle, m.
    pub min_distance: f32,
    /// Episode length, s.
    pub time: f32,
    /// Number of obstacles.
    pub n_obst: u8,
    /// CR hits.
    pub hits: u16,
}

impl EpisodeResult {
    /// The result of `record`'s episode: its outcome, least distance and length.
    pub fn of(record: &Record, outcome: Outcome, min_distance: f32, time: f32) -> Self {
        EpisodeResult {
            outcome,
            min_distance,
            time,
            n_obst: record.n_obst,
            hits: record.hits,
        }
    }
}

/// A trajectory sample for plots: time, agent state, obstacles.
#[derive(Debug, Clone)]
pub struct TraceRow {
    /// Time, s.
    pub t: f32,
    /// The agent.
    pub agent: State,
    /// The obstacles at `t`.
    pub obstacles: Vec<Obstacle>,
}

/// Successes out of a count, with minimum-distance statistics.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Group {
    /// Scenarios.
    pub count: usize,
    /// Successful ones (passed or time cap).
    pub successes: usize,
    /// Minimum distances, m (sorted ascending).
    pub min_distances: Vec<f32>,
}

impl Group {
    fn add(&mut self, r: &EpisodeResult) {
        self.count += 1;
        self.successes += usize::from(r.outcome.is_success());
        self.min_distances.push(r.min_distance);
    }

    fn finish(&mut self) {
        self.min_distances.sort_by(f32::total_cmp);
    }

    /// Success ratio (NaN for an empty group).
    pub fn ratio(&self) -> f64 {
        self.successes as f64 / self.count as f64
    }

    /// Mean minimum distance, m.
    pub fn mean_min_distance(&self) -> f64 {
        self.min_distances
            .iter()
            .map(|&d| f64::from(d))
            .sum::<f64>()
            / self.count as f64
    }

    /// The q-quantile (0..=1) of the minimum distances, m.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.min_distances.is_empty() {
            return f64::NAN;
        }
        let i = ((self.min_distances.len() - 1) as f64 * q).round() as usize;
        f64::from(self.min_distances[i])
    }
}

/// An evaluation: overall, per N_obst (1, 2, 3) and per CR bin.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// All scenarios.
    pub overall: Group,
    /// Per N_obst − 1.
    pub per_n: [Group; 3],
    /// Per CR bin ([`CR_BINS`]).
    pub per_bin: [Group; 5],
    /// Per-scenario results, in input order.
    pub results: Vec<EpisodeResult>,
}

impl Summary {
    /// The summary of `results` (in record order; the CR bins on a grid of `cells`).
    pub fn new(results: Vec<EpisodeResult>, cells: u32) -> Self {
        let mut s = Summary::default();
        for r in &results {
            s.overall.add(r);
            s.per_n[usize::from(r.n_obst.clamp(1, 3)) - 1].add(r);
            s.per_bin[cr_bin(r.hits, cells)].add(r);
        }
        s.overall.finish();
        s.per_n.iter_mut().for_each(Group::finish);
        s.per_bin.iter_mut().for_each(Group::finish);
        s.results = results;
        s
    }

    /// A plain-text table: count, successes, success ratio and minimum-distance statistics per
    /// group (groups without scenarios are left out).
    pub fn table(&self) -> String {
        let mut out = format!(
            "{:<14} {:>6} {:>9} {:>8} {:>10} {:>10} {:>10}\n",
            "group", "n", "successes", "ratio", "mean dmin", "p5 dmin", "min dmin"
        );
        let mut row = |name: &str, g: &Group| {
            if g.count > 0 {
                out += &format!(
                    "{:<14} {:>6} {:>9} {:>8.4} {:>10.3} {:>10.3} {:>10.3}\n",
                    name,
                    g.count,
                    g.successes,
                    g.ratio(),
                    g.mean_min_distance(),
                    g.quantile(0.05),
                    g.quantile(0.0)
                );
            }
        };
        row("all", &self.overall);
        for (n, g) in self.per_n.iter().enumerate() {
            row(&format!("N_obst = {}", n + 1), g);
        }
        // CR = 0 scenarios (pools hold them, validation sets do not) count in the first bin,
        // which the table then calls [0,0.2].
        let zero = self.results.iter().any(|r| r.hits == 0);
        for (b, g) in self.per_bin.iter().enumerate() {
            let name = if b == 0 && zero {
                "[0,0.2]"
            } else {
                CR_BINS[b]
            };
            row(&format!("CR {name}"), g);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 29, class O: a table over CR = 0 scenarios names its first bin [0,0.2].
    #[test]
    fn the_first_bin_is_closed_when_it_holds_cr_zero() {
        let result = |hits| EpisodeResult {
            outcome: Outcome::Passed,
            min_distance: 5.0,
            time: 10.0,
            n_obst: 1,
            hits,
        };
        let with = Summary::new(vec![result(0), result(30)], 121).table();
        assert!(
            with.contains("CR [0,0.2] ") && !with.contains("(0,0.2]"),
            "{with}"
        );
        let without = Summary::new(vec![result(1), result(30)], 121).table();
        assert!(
            without.contains("CR (0,0.2] ") && !without.contains("[0,0.2]"),
            "{without}"
        );
    }

    #[test]
    fn cr_bins_follow_the_paper() {
        assert_eq!(cr_bin(0, 121), 0);
        assert_eq!(cr_bin(24, 121), 0); // 0.198
        assert_eq!(cr_bin(25, 121), 1); // 0.207
        assert_eq!(cr_bin(96, 121), 3); // 0.793
        assert_eq!(cr_bin(97, 121), 4); // 0.802
        assert_eq!(cr_bin(121, 121), 4);
    }
}
