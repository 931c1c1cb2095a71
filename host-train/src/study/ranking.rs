//! Whether a longer budget changes the ranking: each configuration's validation success at
//! 10⁶, 2·10⁶, 5·10⁶, 10⁷ and 2·10⁷ steps (those the study's runs reached, with at least two of
//! them), mean ± 95 % interval over its seeds and its rank among the configurations
//! (`report/ranking.{md,csv}`). The values are the learning curve's validations at exactly
//! those steps, the same 2000 scenarios as the final evaluation.

use super::figures::RunCurves;
use super::table::{csv_field, csv_number, mean_ci_text, put};
use super::{Outcome, Run};
use crate::stats::MeanCi;
use anyhow::Result;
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
