//! Whether a longer budget changes the ranking: each configuration's validation success at
//! 10⁶, 2·10⁶, 5·10⁶, 10⁷ and 2·10⁷ steps (those the study's runs reached, with at least two of
//! them), mean ± 95 % interval over its seeds and its rank among the configurations
//! (`report/ranking.{md,csv}`). The values are the learning curve's validations at exactly
//! those steps, the same 2000 scenarios as the final evaluation.
//!
//! And how long a configuration takes to get somewhere (`report/milestones.{md,csv}`): per
//! configuration and level (0.85, 0.90, 0.95), how many of its runs' learning curves reached it
//! and the first validation step at which they did (median over those runs, statrs, and the
//! range). A single validation of 2000 scenarios has a standard error of ≈ 0.006 near 0.9, so the
//! first crossing is an early estimate of when a run gets there, by about that much.

use super::figures::RunCurves;
use super::table::{csv_field, csv_number, mean_ci_text, put};
use super::{Outcome, Run};
use crate::stats::MeanCi;
use anyhow::Result;
use statrs::statistics::{Data, Max, Min, OrderStatistics};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The budgets looked at: the paper's 2·10⁷ and the steps before it.
pub const BUDGETS: [u64; 5] = [1_000_000, 2_000_000, 5_000_000, 10_000_000, 20_000_000];

/// Writes `ranking.md` and `ranking.csv` for `configs` (label, finished runs) when at least two
/// budgets were reached by every run; returns the files written.
pub(super) fn write(
    curves: &RunCurves,
    configs: &[(String, Vec<&(&Run, Outcome)>)],
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    let mut at: Vec<Vec<MeanCi>> = Vec::new();
    let mut reached: Vec<u64> = BUDGETS.to_vec();
    let mut per_config = Vec::new();
    for (_, members) in configs {
        let c: Vec<&Vec<(u64, f64)>> = members.iter().filter_map(|m| curves.get(&m.0.id)).collect();
        reached.retain(|b| c.iter().all(|curve| curve.iter().any(|p| p.0 == *b)));
        per_config.push(c);
    }
    if reached.len() < 2 || configs.len() < 2 {
        return Ok(Vec::new());
    }
    for c in &per_config {
        at.push(
            reached
                .iter()
                .map(|b| {
                    let v: Vec<f64> = c
                        .iter()
                        .filter_map(|curve| curve.iter().find(|p| p.0 == *b).map(|p| p.1))
                        .collect();
                    MeanCi::of(&v)
                })
                .collect(),
        );
    }
    // Rank 1 is the best mean at that budget.
    let rank = |k: usize, i: usize| 1 + at.iter().filter(|r| r[k].mean > at[i][k].mean).count();
    let steps = |b: u64| format!("{}·10⁶", b as f64 / 1e6);
    let mut md = format!(
        "Validation success at each budget (mean ± 95 % interval over seeds) and the rank among \
         the {} configurations (1 = best).\n\n| configuration |",
        configs.len()
    );
    for b in &reached {
        write!(md, " at {} | rank |", steps(*b))?;
    }
    md += "\n|---|";
    md += &"---:|---:|".repeat(reached.len());
    md += "\n";
    let mut csv = String::from("configuration,steps,runs,success,ci95,rank\n");
    for (i, (label, members)) in configs.iter().enumerate() {
        write!(md, "| {label} (n={}) |", members.len())?;
        for (k, b) in reached.iter().enumerate() {
            let m = &at[i][k];
            write!(md, " {} | {} |", mean_ci_text(m), rank(k, i))?;
            writeln!(
                csv,
                "{},{b},{},{},{},{}",
                csv_field(label),
                m.n,
                csv_number(m.mean),
                csv_number(m.ci95),
                rank(k, i)
            )?;
        }
        md += "\n";
    }
    let (m, c) = (dir.join("ranking.md"), dir.join("ranking.csv"));
    put(&m, &md)?;
    put(&c, &csv)?;
    Ok(vec![m, c])
}

/// The levels of `milestones.md`.
pub const LEVELS: [f64; 3] = [0.85, 0.90, 0.95];

/// The first validation step of `curve` at or above `level`.
fn first_reaching(curve: &[(u64, f64)], level: f64) -> Option<u64> {
    curve.iter().find(|p| p.1 >= level).map(|p| p.0)
}

/// Writes `milestones.md` and `milestones.csv` for `configs` (module docs); returns the files
/// written (none without a finished run).
pub(super) fn milestones(
    curves: &RunCurves,
    configs: &[(String, Vec<&(&Run, Outcome)>)],
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    if configs.iter().all(|(_, m)| m.is_empty()) {
        return Ok(Vec::new());
    }
    let millions = |s: f64| format!("{:.2}·10⁶", s / 1e6);
    let mut md = String::from(
        "The first validation step at which a run's success reached each level: runs that \
         reached it of the finished, the median step over those runs [min, max].\n\n| \
         configuration |",
    );
    for l in LEVELS {
        write!(md, " ≥ {l:.2} |")?;
    }
    md += "\n|---|";
    md += &"---:|".repeat(LEVELS.len());
    md += "\n";
    let mut csv = String::from("configuration,level,runs,reached,median_step,min_step,max_step\n");
    for (label, members) in configs {
        let c: Vec<&Vec<(u64, f64)>> = members.iter().filter_map(|m| curves.get(&m.0.id)).collect();
        write!(md, "| {label} (n={}) |", c.len())?;
        for level in LEVELS {
            let steps: Vec<f64> = c
                .iter()
                .filter_map(|curve| first_reaching(curve, level))
                .map(|s| s as f64)
                .collect();
            let (k, n) = (steps.len(), c.len());
            if steps.is_empty() {
                write!(md, " 0/{n} |")?;
                writeln!(csv, "{},{level},{n},0,,,", csv_field(label))?;
                continue;
            }
            let mut data = Data::new(steps);
            let (median, lo, hi) = (data.median(), data.min(), data.max());
            write!(
                md,
                " {k}/{n}: {} [{}, {}] |",
                millions(median),
                millions(lo),
                millions(hi)
            )?;
            writeln!(
                csv,
                "{},{level},{n},{k},{median:.0},{lo},{hi}",
                csv_field(label)
            )?;
        }
        md += "\n";
    }
    let (m, c) = (dir.join("milestones.md"), dir.join("milestones.csv"));
    put(&m, &md)?;
    put(&c, &csv)?;
    Ok(vec![m, c])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_crossing_is_the_first_validation_at_or_above_the_level() {
        let curve = [(20_000, 0.5), (40_000, 0.9), (60_000, 0.89), (80_000, 0.95)];
        assert_eq!(first_reaching(&curve, 0.9), Some(40_000));
        assert_eq!(first_reaching(&curve, 0.95), Some(80_000));
        assert_eq!(first_reaching(&curve, 0.96), None);
        // statrs' median of an even count is the mean of the middle two.
        assert_eq!(Data::new(vec![4e6, 1e6, 3e6, 2e6]).median(), 2.5e6);
    }
}
