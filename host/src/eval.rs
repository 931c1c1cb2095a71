//! Evaluation of a policy on a scenario set: success ratio and minimum-distance statistics,
//! overall, per N_obst and per CR bin. The validation during training and `veer-train eval` both
//! run this.
//!
//! Each scenario is one veer-core [`Episode`] under the deterministic policy, to its end
//! (collision, passed or the 4·t_lim cap; the cap counts as a success, SPEC §6). Scenarios run in
//! parallel (rayon); the result does not depend on the number of threads.

use crate::scenario::format::Record;
use rayon::prelude::*;
use veer_core::dynamics::Dynamics;
use veer_core::episode::{Episode, Outcome};
use veer_core::obstacle::Obstacle;
use veer_core::state::{Action, State};

/// CR bin edges: (0, 0.2], (0.2, 0.4], (0.4, 0.6], (0.6, 0.8], (0.8, 1]; CR = 0 falls in the first.
pub const CR_BINS: [&str; 5] = ["(0,0.2]", "(0.2,0.4]", "(0.4,0.6]", "(0.6,0.8]", "(0.8,1]"];

/// The CR bin of `hits` out of `cells`.
pub fn cr_bin(hits: u16, cells: u32) -> usize {
    let cr = f64::from(hits) / f64::from(cells.max(1));
    // ceil(cr / 0.2) − 1, robust to the bin edges: k/121 never equals a multiple of 0.2 exactly
    // except 0 and 1.
    ((cr * 5.0).ceil() as usize).clamp(1, 5) - 1
}

/// How one scenario went.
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

/// Runs `record` to its end under `policy`; with `trace`, records every control step.
pub fn run_episode<D: Dynamics + Clone>(
    model: &D,
    record: &Record,
    policy: &(impl Fn(&[f32]) -> [f32; 2] + ?Sized),
    mut trace: Option<&mut Vec<TraceRow>>,
) -> anyhow::Result<EpisodeResult> {
    let scenario = record
        .scenario()
        .map_err(|e| anyhow::anyhow!("invalid scenario: {e}"))?;
    let mut episode = Episode::new(model.clone(), &scenario);
    let mut obs = episode.observation().map_err(|e| anyhow::anyhow!("{e}"))?;
    loop {
        if let Some(t) = trace.as_deref_mut() {
            t.push(TraceRow {
                t: episode.time(),
                agent: *episode.agent(),
                obstacles: episode.obstacles().to_vec(),
            });
        }
        let [au, ar] = policy(obs.as_slice());
        let action = Action::new(au, ar).map_err(|e| anyhow::anyhow!("policy output: {e}"))?;
        let step = episode.step(action).map_err(|e| anyhow::anyhow!("{e}"))?;
        obs = step.observation;
        if let Some(outcome) = step.outcome {
            if let Some(t) = trace {
                t.push(TraceRow {
                    t: episode.time(),
                    agent: *episode.agent(),
                    obstacles: episode.obstacles().to_vec(),
                });
            }
            return Ok(EpisodeResult {
                outcome,
                min_distance: step.min_distance,
                time: step.time,
                n_obst: record.n_obst,
                hits: record.hits,
            });
        }
    }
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

/// Evaluates `policy` on every record (grid of `cells` for the CR bins).
pub fn evaluate<D: Dynamics + Clone + Sync>(
    model: &D,
    records: &[Record],
    cells: u32,
    policy: &(impl Fn(&[f32]) -> [f32; 2] + Sync),
) -> anyhow::Result<Summary> {
    let results: Vec<EpisodeResult> = records
        .par_iter()
        .map(|r| run_episode(model, r, policy, None))
        .collect::<anyhow::Result<_>>()?;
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
    Ok(s)
}

impl Summary {
    /// A plain-text table: success ratio, count and minimum-distance statistics per group.
    pub fn table(&self) -> String {
        let mut out = format!(
            "{:<14} {:>6} {:>8} {:>10} {:>10} {:>10}\n",
            "group", "n", "success", "mean dmin", "p5 dmin", "min dmin"
        );
        let mut row = |name: &str, g: &Group| {
            if g.count > 0 {
                out += &format!(
                    "{:<14} {:>6} {:>8.4} {:>10.3} {:>10.3} {:>10.3}\n",
                    name,
                    g.count,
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
        for (b, g) in self.per_bin.iter().enumerate() {
            row(&format!("CR {}", CR_BINS[b]), g);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
