//! `study report`: every finished run's `done.json` and `metrics.csv` gathered into `report/`.
//!
//! - `runs.csv`: one row per run of the grid (its axis values, state, final scores);
//! - `configs.csv`, `configs.md`: one row per configuration (the axes but `seed`): final
//!   success mean ± 95 % confidence interval over the seeds, overall and per N_obst;
//! - `by-<axis>.csv`, `by-<axis>.md`: the same grouped by one axis, over all the others;
//! - `learning-curves.png`: validation success against steps per configuration, the mean over
//!   seeds with a band of ± the 95 % interval (the paper's training plot; lines only beyond 8
//!   configurations, where the bands would hide each other);
//! - `learning-curves-by-<axis>.png`, only when there are more than 8 configurations: the same
//!   per value of each axis with 2 to 8 values, the mean over all its runs (every seed and
//!   value of the other axes) ± the 95 % interval, as in `by-<axis>.md`;
//! - `final-success.png`: a boxplot of the final success per configuration (the paper's bin
//!   figure);
//! - `noise-<model>.png` for each noise evaluation: mean success against σ per configuration;
//! - `ranking.md`, `ranking.csv`: each configuration's success and rank at 10⁶, 2·10⁶, 5·10⁶,
//!   … steps, when the runs reached two of them ([`super::ranking`]);
//! - `two-way.md`, `two-way.csv`: CR distribution × obstacle ratio as a two-way layout, main
//!   effects and interaction ([`super::two_way`]);
//! - `claims.md`, `claims.csv`: the study's `[[claim]]`s, each with its 95 % interval, p-value
//!   (Holm-adjusted over the primary ones), verdict and when it was fixed ([`super::claims`]);
//! - `README.md`: what is there and which runs are missing.
//!
//! The interval is Student's t: mean ± t₀.₉₇₅,ₙ₋₁ · s/√n (s the sample standard deviation), left
//! out for a single seed. A partly finished study gives a partial report that names the runs it
//! lacks.

use super::table::{csv_field, mean_ci_csv, mean_ci_text, put};
use super::{read_outcome, Outcome, Run, RunStatus, Study};
use crate::stats::MeanCi;
use anyhow::Result;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use veer_host::plot::{self, Band};

/// One row of a grouped table: a group's label and its statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The group's values on the axes that define it.
    pub labels: Vec<String>,
    /// Final success ratio over the group's finished runs.
    pub success: MeanCi,
    /// The same per N_obst = 1, 2, 3.
    pub success_n: [MeanCi; 3],
}

/// What [`write`] produced.
#[derive(Debug, Clone)]
pub struct Written {
    /// Runs finished (with `done.json`).
    pub done: usize,
    /// Ids of the runs not finished.
    pub missing: Vec<String>,
    /// One row per configuration.
    pub configs: Vec<Row>,
    /// The learning-curve figures drawn, with their curves.
    pub learning: Vec<Curves>,
    /// The files written.
    pub files: Vec<PathBuf>,
}

/// One learning-curve figure of the report: its file and its curves.
#[derive(Debug, Clone)]
pub struct Curves {
    /// The PNG.
    pub path: PathBuf,
    /// One curve per group of runs.
    pub bands: Vec<Band>,
}

/// A finished run and its outcome.
type Finished<'a> = (&'a Run, Outcome);

/// The finished runs grouped by `key`, groups and members in grid order.
fn group<'a>(
    done: &'a [Finished<'a>],
    key: impl Fn(&Run) -> Vec<String>,
) -> Vec<(Vec<String>, Vec<&'a Finished<'a>>)> {
    let mut groups: Vec<(Vec<String>, Vec<&Finished>)> = Vec::new();
    for f in done {
        let k = key(f.0);
        match groups.iter_mut().find(|(g, _)| *g == k) {
            Some((_, v)) => v.push(f),
            None => groups.push((k, vec![f])),
        }
    }
    groups
}

fn row(labels: Vec<String>, members: &[&Finished]) -> Row {
    let of = |f: &dyn Fn(&Outcome) -> f64| {
        MeanCi::of(&members.iter().map(|m| f(&m.1)).collect::<Vec<_>>())
    };
    Row {
        labels,
        success: of(&|o| o.final_eval.success),
        success_n: std::array::from_fn(|i| of(&|o| o.final_eval.success_n[i].unwrap_or(f64::NAN))),
    }
}

fn table_files(dir: &Path, stem: &str, axes: &[&str], rows: &[Row]) -> Result<Vec<PathBuf>> {
    // A study whose only axis is the seed has one configuration: one row, "all runs".
    let (axes, only) = if axes.is_empty() {
        (&["configuration"][..], Some(vec!["all runs".to_string()]))
    } else {
        (axes, None)
    };
    let mut csv = axes.join(",");
    csv += ",runs,success,success_ci95,n1,n1_ci95,n2,n2_ci95,n3,n3_ci95\n";
    let mut md = format!(
        "| {} | runs | success | N_obst = 1 | N_obst = 2 | N_obst = 3 |\n|{}---:|---:|---:|---:|---:|\n",
        axes.join(" | "),
        "---|".repeat(axes.len())
    );
    for r in rows {
        let labels = only.as_ref().unwrap_or(&r.labels);
        let quoted: Vec<String> = labels.iter().map(|l| csv_field(l)).collect();
        writeln!(
            csv,
            "{},{},{},{},{},{}",
            quoted.join(","),
            r.success.n,
            mean_ci_csv(&r.success),
            mean_ci_csv(&r.success_n[0]),
            mean_ci_csv(&r.success_n[1]),
            mean_ci_csv(&r.success_n[2])
        )?;
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            labels.join(" | "),
            r.success.n,
            mean_ci_text(&r.success),
            mean_ci_text(&r.success_n[0]),
            mean_ci_text(&r.success_n[1]),
            mean_ci_text(&r.success_n[2])
        )?;
    }
    let (c, m) = (
        dir.join(format!("{stem}.csv")),
        dir.join(format!("{stem}.md")),
    );
    put(&c, &csv)?;
    put(&m, &md)?;
    Ok(vec![c, m])
}

/// Writes the report of `study` into `study.dir/report/`.
pub fn write(study: &Study) -> Result<Written> {
    let dir = study.dir.join("report");
    veer_host::output::create_dir(&dir)?;
    let seed_axis = study.axes.iter().position(|a| a == "seed");
    let config_of = |r: &Run| -> Vec<String> {
        r.labels
            .iter()
            .enumerate()
            .filter(|(i, _)| Some(*i) != seed_axis)
            .map(|(_, l)| l.clone())
            .collect()
    };
    let config_axes: Vec<&str> = study
        .axes
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != seed_axis)
        .map(|(_, a)| a.as_str())
        .collect();
    let mut done = Vec::new();
    let mut missing = Vec::new();
    let mut runs_csv = format!(
        "id,{}state,steps,success,n1,n2,n3\n",
        study
            .axes
            .iter()
            .map(|a| format!("{a},"))
            .collect::<String>()
    );
    for run in &study.runs {
        let state = study.state(run);
        let outcome = (state == RunStatus::Done)
            .then(|| read_outcome(&study.run_dir(run)))
            .flatten();
        let f = |x: Option<f64>| x.map(|v| format!("{v:.6}")).unwrap_or_default();
        let labels: Vec<String> = run.labels.iter().map(|l| csv_field(l)).collect();
        writeln!(
            runs_csv,
            "{},{},{},{},{},{},{},{}",
            run.id,
            labels.join(","),
            state.word(),
            run.config.steps,
            f(outcome.as_ref().map(|o| o.final_eval.success)),
            f(outcome.as_ref().and_then(|o| o.final_eval.success_n[0])),
            f(outcome.as_ref().and_then(|o| o.final_eval.success_n[1])),
            f(outcome.as_ref().and_then(|o| o.final_eval.success_n[2]))
        )?;
        match outcome {
            Some(o) => done.push((run, o)),
            None => missing.push(run.id.clone()),
        }
    }
    let mut files = vec![dir.join("runs.csv")];
    put(&files[0], &runs_csv)?;
    // A figure's label for a configuration: its axis values, short enough for a boxplot's
    // column. The paper's method needs no word (`scenarios`), and a baseline run's unused axes
    // (`-`) say nothing, so "mu1-s0.2 1/2/4" and "baseline".
    let label_of = |labels: &[String]| -> String {
        let words: Vec<&str> = labels
            .iter()
            .map(String::as_str)
            .filter(|l| *l != "-" && *l != "scenarios")
            .collect();
        if words.is_empty() {
            study.name.clone()
        } else {
            words.join(" ")
        }
    };

    // Tables: per configuration, then per axis.
    let by_config = group(&done, config_of);
    let configs: Vec<Row> = by_config.iter().map(|(k, v)| row(k.clone(), v)).collect();
    files.extend(table_files(&dir, "configs", &config_axes, &configs)?);
    for (i, axis) in study.axes.iter().enumerate() {
        if Some(i) == seed_axis {
            continue;
        }
        let rows: Vec<Row> = group(&done, |r| vec![r.labels[i].clone()])
            .into_iter()
            .map(|(k, v)| row(k, &v))
            .collect();
        let stem = format!("by-{}", axis.replace('.', "-"));
        files.extend(table_files(&dir, &stem, &[axis.as_str()], &rows)?);
    }

    // Figures: the paper's layout (super::figures); beyond 8 configurations also one banded
    // figure per axis, over all the runs of each of its values.
    const MAX_BANDS: usize = 8;
    let curves = super::figures::curves(study, &done)?;
    let arranged = super::figures::arrange(study, &done);
    let mut figures = Vec::new();
    for (path, bands) in super::figures::learning(study, &arranged, &curves, &dir)? {
        files.push(path.clone());
        figures.push(Curves { path, bands });
    }
    if configs.len() > MAX_BANDS {
        for (i, axis) in study.axes.iter().enumerate() {
            let groups = group(&done, |r| vec![r.labels[i].clone()]);
            if Some(i) == seed_axis || !(2..=MAX_BANDS).contains(&groups.len()) {
                continue;
            }
            let mut by = Vec::new();
            for (value, members) in groups {
                // A group of one configuration (the baseline under `cr_dist = -`) is named
                // as in the per-configuration figure.
                let name = match members.split_first() {
                    Some((f, rest)) if rest.iter().all(|m| config_of(m.0) == config_of(f.0)) => {
                        label_of(&config_of(f.0))
                    }
                    _ => value.concat(),
                };
                let label = format!("{name} (n={})", members.len());
                by.push(super::figures::learning_band(&curves, &members, label));
            }
            let stem = axis.replace('.', "-");
            let title = format!(
                "{}: validation success by {axis}, mean over runs ± 95 % CI",
                study.name
            );
            let path = dir.join(format!("learning-curves-by-{stem}.png"));
            plot::learning_bands(&path, &title, &by)?;
            files.push(path.clone());
            figures.push(Curves { path, bands: by });
        }
    }
    files.extend(super::figures::finals(study, &arranged, &dir)?);
    files.extend(super::figures::boxes(study, &arranged, &dir)?);
    files.extend(super::figures::noise(study, &arranged, &dir)?);

    // The index.
    // The study file relative to this report, so that the link holds wherever the tree is.
    let file = pathdiff::diff_paths(&study.file, &dir).unwrap_or_else(|| study.file.clone());
    let mut md = format!(
        "# Study {}\n\nStudy file [`{}`]({}); {} of {} runs finished.\n\n",
        study.name,
        file.display(),
        file.display(),
        done.len(),
        study.runs.len()
    );
    if !missing.is_empty() {
        writeln!(
            md,
            "Not finished ({}): {}\n",
            missing.len(),
            missing.join(", ")
        )?;
    }
    md += "## Final validation success per configuration (mean ± 95 % CI over seeds)\n\n";
    md += &std::fs::read_to_string(dir.join("configs.md"))?;
    let labelled: Vec<(String, Vec<&Finished>)> = by_config
        .into_iter()
        .map(|(k, v)| (label_of(&k), v))
        .collect();
    let ranking = super::ranking::write(&curves, &labelled, &dir)?;
    if let Some(m) = ranking.first() {
        md += "\n## The ranking at each budget\n\n";
        md += &std::fs::read_to_string(m)?;
    }
    files.extend(ranking);
    let milestones = super::ranking::milestones(&curves, &labelled, &dir)?;
    if let Some(m) = milestones.first() {
        md += "\n## Steps to reach a level\n\n";
        md += &std::fs::read_to_string(m)?;
    }
    files.extend(milestones);
    let plateaus = super::ranking::plateaus(&curves, &labelled, &dir)?;
    if let Some(m) = plateaus.first() {
        md += "\n## Where the validation success levels off\n\n";
        md += &std::fs::read_to_string(m)?;
    }
    files.extend(plateaus);
    let layout = super::two_way::write(study, &done, &dir)?;
    if let Some(m) = layout.first() {
        md += "\n## CR distribution × obstacle ratio\n\n";
        md += &std::fs::read_to_string(m)?;
    }
    files.extend(layout);
    if !study.claims.is_empty() {
        let checked = super::claims::check(study)?;
        let fixed = super::claims::provenance::fixed(study, &checked);
        let written = super::claims::write(&checked, &fixed, &dir)?;
        md += "\n## The paper's claims (the unit is the run)\n\n";
        md += &std::fs::read_to_string(&written[0])?;
        files.extend(written);
    }
    for f in &files {
        if f.extension().is_some_and(|e| e == "png") {
            let name = f.file_name().unwrap_or_default().to_string_lossy();
            writeln!(md, "\n![{name}]({name})")?;
        }
    }
    let index = dir.join("README.md");
    put(&index, &md)?;
    files.push(index);
    Ok(Written {
        done: done.len(),
        missing,
        configs,
        learning: figures,
        files,
    })
}
