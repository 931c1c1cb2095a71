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
//!
//! And where a configuration levels off (`report/plateaus.{md,csv}`): each run's mean validation
//! success over windows of its learning curve — between consecutive [`BUDGETS`], and its last
//! 10⁶ steps (the quantization-aware phase of issue 28's runs) — then mean ± 95 % interval over
//! the seeds. A window's mean averages tens of validations, so it is steadier than the final
//! one, which swings by ±1–2 points between consecutive validations once a run has plateaued.

use super::figures::RunCurves;
use super::table::{csv_field, csv_number, mean_ci_csv, mean_ci_text, put};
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

/// A step count as the tables' headers write it: `0`, `2.5·10⁶`.
fn steps(s: u64) -> String {
    match s {
        0 => "0".to_string(),
        s => format!("{}·10⁶", s as f64 / 1e6),
    }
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

/// The windows (from, to] of `plateaus.md` for curves that all end at `last`: those between
/// consecutive budgets (from 0) up to `last`, and the last 10⁶ steps.
fn windows(last: u64) -> Vec<(u64, u64)> {
    let mut w: Vec<(u64, u64)> = std::iter::once(0)
        .chain(BUDGETS)
        .zip(BUDGETS)
        .filter(|&(_, to)| to <= last)
        .collect();
    let tail = (last.saturating_sub(1_000_000), last);
    if last > 0 && !w.contains(&tail) {
        w.push(tail);
    }
    w
}

/// The mean of `curve`'s validations in the window (from, to], if it has any there.
fn window_mean(curve: &[(u64, f64)], (from, to): (u64, u64)) -> Option<f64> {
    let v: Vec<f64> = curve
        .iter()
        .filter(|p| p.0 > from && p.0 <= to)
        .map(|p| p.1)
        .collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Writes `plateaus.md` and `plateaus.csv` for `configs` (module docs), over the steps every
/// finished run's curve reaches; returns the files written (none without a finished run).
pub(super) fn plateaus(
    curves: &RunCurves,
    configs: &[(String, Vec<&(&Run, Outcome)>)],
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    let per_config: Vec<Vec<&Vec<(u64, f64)>>> = configs
        .iter()
        .map(|(_, m)| m.iter().filter_map(|r| curves.get(&r.0.id)).collect())
        .collect();
    let Some(last) = per_config
        .iter()
        .flatten()
        .map(|c| c.last().map_or(0, |p| p.0))
        .min()
    else {
        return Ok(Vec::new());
    };
    let windows = windows(last);
    let mut md = String::from(
        "Mean validation success over windows of the learning curve: each run's mean over its \
         validations in the window, then mean ± 95 % interval over the seeds.\n\n| \
         configuration |",
    );
    for &(from, to) in &windows {
        write!(md, " ({}, {}] |", steps(from), steps(to))?;
    }
    md += "\n|---|";
    md += &"---:|".repeat(windows.len());
    md += "\n";
    let mut csv = String::from("configuration,from_step,to_step,runs,success,ci95\n");
    for ((label, _), c) in configs.iter().zip(&per_config) {
        write!(md, "| {label} (n={}) |", c.len())?;
        for &w in &windows {
            let v: Vec<f64> = c.iter().filter_map(|curve| window_mean(curve, w)).collect();
            let m = MeanCi::of(&v);
            write!(md, " {} |", mean_ci_text(&m))?;
            writeln!(
                csv,
                "{},{},{},{},{}",
                csv_field(label),
                w.0,
                w.1,
                m.n,
                mean_ci_csv(&m)
            )?;
        }
        md += "\n";
    }
    let (m, c) = (dir.join("plateaus.md"), dir.join("plateaus.csv"));
    put(&m, &md)?;
    put(&c, &csv)?;
    Ok(vec![m, c])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_windows_are_the_budgets_reached_and_the_last_million_steps() {
        assert_eq!(
            windows(20_000_000),
            [
                (0, 1_000_000),
                (1_000_000, 2_000_000),
                (2_000_000, 5_000_000),
                (5_000_000, 10_000_000),
                (10_000_000, 20_000_000),
                (19_000_000, 20_000_000)
            ]
        );
        assert_eq!(windows(1_000_000), [(0, 1_000_000)]);
        assert_eq!(windows(500_000), [(0, 500_000)]);
        let curve = [(1, 0.5), (2, 0.7), (3, 0.9)];
        assert_eq!(window_mean(&curve, (1, 3)), Some(0.8));
        assert_eq!(window_mean(&curve, (3, 9)), None);
    }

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
