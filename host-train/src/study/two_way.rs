//! The main study's two factors together: the CR distribution × the obstacle ratio as a
//! balanced two-way layout of final validation success (`report/two-way.{md,csv}`), one layout
//! per value of the other axes (e.g. per model), scenario runs only.
//!
//! The table gives each factor's main effect and their interaction (sums of squares, F tests
//! against the within-cell residual: [`crate::stats::two_way`]), each level's marginal mean
//! with its 95 % interval from the residual mean square, and the CR trend within each obstacle
//! ratio (the slope on the distributions' mean CR, as the trend claim computes it over all
//! ratios): an interaction shows as slopes that differ. A layout that is not balanced (a run
//! missing, unequal seeds) is named and left out: its F tests would not be the classical ones.

use super::claims::mean_cr;
use super::table::{csv_field, csv_number, put};
use super::{Outcome, Run, Study};
use crate::stats::{slope, two_way, Interval, Source};
use anyhow::Result;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const A: &str = "cr_dist";
const B: &str = "obstacles";

/// Writes `two-way.md` and `two-way.csv` when the study has both axes with two values or more;
/// returns the files written.
pub(super) fn write(study: &Study, done: &[(&Run, Outcome)], dir: &Path) -> Result<Vec<PathBuf>> {
    let pos = |name: &str| study.axes.iter().position(|a| a == name);
    let (Some(ia), Some(ib)) = (pos(A), pos(B)) else {
        return Ok(Vec::new());
    };
    let env = pos("env");
    let others: Vec<usize> = (0..study.axes.len())
        .filter(|&i| i != ia && i != ib && Some(i) != env && study.axes[i] != "seed")
        .collect();
    // Levels in grid order, scenario runs only (a baseline run has no distribution or ratio).
    let (la, lb) = (study.levels(A), study.levels(B));
    if la.len() < 2 || lb.len() < 2 {
        return Ok(Vec::new());
    }
    let mut keys: Vec<Vec<String>> = Vec::new();
    for r in &study.runs {
        let k: Vec<String> = others.iter().map(|&i| r.labels[i].clone()).collect();
        if r.labels[ia] != "-" && !keys.contains(&k) {
            keys.push(k);
        }
    }
    let mut md = String::from(
        "Final validation success as a two-way layout, CR distribution × obstacle ratio (scenario \
         runs; F tests against the within-cell residual, marginal means ± their 95 % interval \
         from the residual mean square).\n",
    );
    let mut csv = String::from("layout,term,level,estimate,lo,hi,ss,df,f,p\n");
    for key in &keys {
        let name: String = others
            .iter()
            .zip(key)
            .map(|(&i, v)| format!("{} = {v}", study.axes[i]))
            .collect::<Vec<_>>()
            .join(", ");
        let title = if name.is_empty() {
            "all runs".to_string()
        } else {
            name
        };
        let in_layout = |r: &Run| others.iter().zip(key).all(|(&i, v)| r.labels[i] == *v);
        let cells: Vec<Vec<Vec<f64>>> = la
            .iter()
            .map(|a| {
                lb.iter()
                    .map(|b| {
                        done.iter()
                            .filter(|(r, _)| {
                                in_layout(r) && r.labels[ia] == *a && r.labels[ib] == *b
                            })
                            .map(|(_, o)| o.final_eval.success)
                            .collect()
                    })
                    .collect()
            })
            .collect();
        writeln!(md, "\n### {title}\n")?;
        let Some(t) = two_way(&cells) else {
            let counts: Vec<String> = cells
                .iter()
                .flatten()
                .map(|c| c.len().to_string())
                .collect();
            writeln!(
                md,
                "Not balanced (runs per cell: {}): not analysed.",
                counts.join(", ")
            )?;
            continue;
        };
        let n = cells[0][0].len();
        writeln!(
            md,
            "{} × {} cells, {n} runs each.\n\n| term | SS | df | F | p |\n|---|---:|---:|---:|---:|",
            la.len(),
            lb.len()
        )?;
        let q = csv_field(&title);
        for (term, s) in [
            (A.to_string(), t.a),
            (B.to_string(), t.b),
            (format!("{A} × {B}"), t.ab),
            ("residual".to_string(), t.residual),
        ] {
            writeln!(md, "| {term} | {} |", source_cells(&s))?;
            writeln!(
                csv,
                "{q},{},,,,,{},{},{},{}",
                csv_field(&term),
                csv_number(s.ss),
                csv_number(s.df),
                csv_number(s.f),
                csv_number(s.p)
            )?;
        }
        writeln!(md, "\n| {A} | mean CR | success |\n|---|---:|---:|")?;
        for (l, m) in la.iter().zip(&t.a_means) {
            let cr = mean_cr(l).map_or("–".into(), |c| format!("{c:.3}"));
            writeln!(md, "| {l} | {cr} | {} |", interval_text(m))?;
            writeln!(csv, "{q},{A},{},{}", csv_field(l), interval_csv(m))?;
        }
        writeln!(
            md,
            "\n| {B} | success | CR trend within it: slope on the mean CR |\n|---|---:|---:|"
        )?;
        for (j, (l, m)) in lb.iter().zip(&t.b_means).enumerate() {
            let (x, y): (Vec<f64>, Vec<f64>) = la
                .iter()
                .zip(&cells)
                .filter_map(|(a, row)| mean_cr(a).map(|c| (c, &row[j])))
                .flat_map(|(c, ys)| ys.iter().map(move |&y| (c, y)))
                .unzip();
            let trend = slope(&x, &y);
            writeln!(
                md,
                "| {l} | {} | {} |",
                interval_text(m),
                trend.as_ref().map_or("–".into(), |i| format!(
                    "{:+.3} [{:+.3}, {:+.3}]",
                    i.estimate, i.lo, i.hi
                ))
            )?;
            writeln!(csv, "{q},{B},{},{}", csv_field(l), interval_csv(m))?;
            if let Some(i) = trend {
                writeln!(
                    csv,
                    "{q},trend within {B},{},{}",
                    csv_field(l),
                    interval_csv(&i)
                )?;
            }
        }
    }
    let (m, c) = (dir.join("two-way.md"), dir.join("two-way.csv"));
    put(&m, &md)?;
    put(&c, &csv)?;
    Ok(vec![m, c])
}

fn source_cells(s: &Source) -> String {
    let num = |x: f64, d: usize| {
        if x.is_nan() {
            "–".to_string()
        } else {
            format!("{x:.d$}")
        }
    };
    let p = if s.p.is_nan() {
        "–".into()
    } else if s.p < 1e-4 {
        "< 0.0001".into()
    } else {
        format!("{:.4}", s.p)
    };
    format!(
        "{} | {} | {} | {p}",
        num(s.ss, 5),
        num(s.df, 0),
        num(s.f, 2)
    )
}

fn interval_text(i: &Interval) -> String {
    format!("{:.3} [{:.3}, {:.3}]", i.estimate, i.lo, i.hi)
}

fn interval_csv(i: &Interval) -> String {
    format!(
        "{},{},{},,,,",
        csv_number(i.estimate),
        csv_number(i.lo),
        csv_number(i.hi)
    )
}
