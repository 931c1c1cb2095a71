//! The report's figures, laid out like the paper's ([`veer_host::plot::panels`]):
//!
//! - `learning-curves[-<key>].png`: validation success against steps, one panel per obstacle
//!   ratio, one line per CR distribution coloured on a sequential ramp by its mean CR (darker =
//!   more high-CR scenarios; [`super::claims::mean_cr`]), the random-box baseline dashed black in
//!   every panel, each line the mean over seeds with its 95 % band. One figure per value of the
//!   other axes (`<key>`, e.g. the model) when there are any.
//! - `noise-<kind>[-<key>].png`: the same layout with the noise σ on the x axis.
//! - `final-success[-<key>].png`: each configuration's final success as its mean with the 95 %
//!   interval, every seed a dot, in the same panels, on a y axis fitted to the data.
//! - `final-boxes.png`, for a study of one panel (the bins study): a box per line after
//!   training, the paper's bins figure b).
//!
//! A study without a `cr_dist` axis colours its configurations by order instead.

use super::claims::mean_cr;
use super::{Outcome, Run, Study};
use crate::stats::MeanCi;
use anyhow::Result;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use veer_host::plot::{self, Band, Boxes, Line, Panel, Panels, Scores};

/// A finished run and its outcome.
type Finished<'a> = (&'a Run, Outcome);

/// Every finished run's learning curve, (step, validation success), by run id: read once per
/// report, drawn by several figures and the ranking.
pub(super) type RunCurves = HashMap<String, Vec<(u64, f64)>>;

/// Reads the learning curve of every run of `done`.
pub(super) fn curves(study: &Study, done: &[Finished]) -> Result<RunCurves> {
    done.iter()
        .map(|(r, _)| Ok((r.id.clone(), study.run_dir(r).curve()?)))
        .collect()
}

/// Axes the figures lay out themselves: lines, panels, or not at all.
const LINES: &str = "cr_dist";
const PANELS: &str = "obstacles";

/// The runs drawn as one line.
pub(super) struct LineRuns<'a> {
    label: String,
    color: plot::RGBColor,
    dashed: bool,
    members: Vec<&'a Finished<'a>>,
}

/// One panel's lines, and its caption.
pub(super) struct PanelRuns<'a> {
    title: String,
    lines: Vec<LineRuns<'a>>,
}

/// One figure's panels, and the suffix of its file (empty for a study of one figure).
pub(super) struct Figure<'a> {
    suffix: String,
    panels: Vec<PanelRuns<'a>>,
}

/// How the runs of a study are drawn.
struct Layout<'s> {
    study: &'s Study,
    /// The CR distributions in order of mean CR (grid order where none is defined).
    ranked: Vec<String>,
}

impl<'s> Layout<'s> {
    fn of(study: &'s Study) -> Self {
        let mut ranked = study.levels(LINES);
        ranked.sort_by(|a, b| {
            let (x, y) = (mean_cr(a), mean_cr(b));
            x.partial_cmp(&y).unwrap_or(std::cmp::Ordering::Equal)
        });
        Layout { study, ranked }
    }

    fn label(&self, r: &Run, name: &str) -> Option<String> {
        let i = self.study.axes.iter().position(|a| a == name)?;
        Some(r.labels[i].clone())
    }

    fn is_baseline(&self, r: &Run) -> bool {
        self.label(r, "env").as_deref() == Some("baseline")
    }

    /// The axes that make separate figures: all but seed, env, the lines' and the panels'.
    fn key(&self, r: &Run) -> Vec<String> {
        self.study
            .axes
            .iter()
            .zip(&r.labels)
            .filter(|(a, l)| {
                !matches!(a.as_str(), "seed" | "env" | LINES | PANELS) && l.as_str() != "-"
            })
            .map(|(_, l)| l.clone())
            .collect()
    }

    /// A run's distribution's place in [`Layout::ranked`] (0 without one).
    fn rank(&self, r: &Run) -> usize {
        self.label(r, LINES)
            .and_then(|d| self.ranked.iter().position(|x| *x == d))
            .unwrap_or(0)
    }

    /// The line a run belongs to: its label (its distribution; every other axis is a figure or
    /// a panel), colour and whether it is dashed.
    fn line(&self, r: &Run, order: usize) -> (String, plot::RGBColor, bool) {
        if self.is_baseline(r) {
            return (
                "baseline (random box)".into(),
                plot::RGBColor(0, 0, 0),
                true,
            );
        }
        match self.label(r, LINES) {
            Some(d) if !self.ranked.is_empty() => {
                let t = if self.ranked.len() > 1 {
                    self.rank(r) as f64 / (self.ranked.len() - 1) as f64
                } else {
                    1.0
                };
                (d, plot::sequential(t), false)
            }
            _ => (String::new(), plot::series_color(order), false),
        }
    }
}

/// The figures of `done`: one per value of the axes that are neither lines nor panels, a panel
/// per obstacle ratio (the baseline in each), a line per CR distribution, light to dark and the
/// baseline last.
pub(super) fn arrange<'a>(study: &Study, done: &'a [Finished<'a>]) -> Vec<Figure<'a>> {
    let layout = Layout::of(study);
    let mut keys: Vec<Vec<String>> = Vec::new();
    for f in done {
        let k = layout.key(f.0);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let panels_of = study.levels(PANELS);
    let titles: Vec<Option<&String>> = if panels_of.is_empty() {
        vec![None]
    } else {
        panels_of.iter().map(Some).collect()
    };
    keys.iter()
        .map(|k| {
            let in_figure: Vec<&Finished> = done.iter().filter(|f| layout.key(f.0) == *k).collect();
            let panels = titles
                .iter()
                .map(|t| {
                    let mut lines: Vec<LineRuns> = Vec::new();
                    for f in &in_figure {
                        let p = layout.label(f.0, PANELS);
                        let here = t.is_none() || p.as_ref() == *t || p.as_deref() == Some("-");
                        if !here {
                            continue;
                        }
                        let (label, color, dashed) = layout.line(f.0, lines.len());
                        match lines.iter_mut().find(|l| l.label == label) {
                            Some(l) => l.members.push(f),
                            None => lines.push(LineRuns {
                                label,
                                color,
                                dashed,
                                members: vec![f],
                            }),
                        }
                    }
                    // Light to dark as in the paper's legend, the baseline last.
                    lines.sort_by_key(|l| (l.dashed, layout.rank(l.members[0].0)));
                    let title = t.map_or_else(String::new, |t| format!("obstacles {t}"));
                    PanelRuns { title, lines }
                })
                .collect();
            Figure {
                suffix: k.join("-"),
                panels,
            }
        })
        .collect()
}

/// A figure's key in its title: ` (robot)`, nothing for a study of one figure.
fn figure_key(suffix: &str) -> String {
    if suffix.is_empty() {
        String::new()
    } else {
        format!(" ({suffix})")
    }
}

/// `name[-suffix].png` in `dir`.
fn file(dir: &Path, name: &str, suffix: &str) -> PathBuf {
    if suffix.is_empty() {
        dir.join(format!("{name}.png"))
    } else {
        dir.join(format!("{name}-{suffix}.png"))
    }
}

/// The mean over seeds with its 95 % interval at each step every run has, as a [`Band`].
pub(super) fn learning_band(curves: &RunCurves, members: &[&Finished], label: String) -> Band {
    let curves: Vec<&Vec<(u64, f64)>> =
        members.iter().filter_map(|m| curves.get(&m.0.id)).collect();
    let steps: Vec<u64> = curves
        .first()
        .map(|c| {
            c.iter()
                .map(|p| p.0)
                .filter(|s| curves.iter().all(|c| c.iter().any(|p| p.0 == *s)))
                .collect()
        })
        .unwrap_or_default();
    let points = steps
        .iter()
        .map(|&s| {
            let at: Vec<f64> = curves
                .iter()
                .filter_map(|c| c.iter().find(|p| p.0 == s).map(|p| p.1))
                .collect();
            let (mean, lo, hi) = banded(&at);
            (s, mean, lo, hi)
        })
        .collect();
    Band { label, points }
}

/// Mean and its 95 % band (none below two values), clipped to [0, 1].
fn banded(v: &[f64]) -> (f64, f64, f64) {
    let m = MeanCi::of(v);
    let w = if m.ci95.is_nan() { 0.0 } else { m.ci95 };
    (m.mean, (m.mean - w).max(0.0), (m.mean + w).min(1.0))
}

/// The learning-curve figures; returns (file, its bands in drawing order).
pub(super) fn learning(
    study: &Study,
    figures: &[Figure],
    curves: &RunCurves,
    dir: &Path,
) -> Result<Vec<(PathBuf, Vec<Band>)>> {
    let mut out = Vec::new();
    for f in figures {
        let mut bands = Vec::new();
        let mut drawn = Vec::new();
        for p in &f.panels {
            let mut ls = Vec::new();
            for l in &p.lines {
                let b = learning_band(
                    curves,
                    &l.members,
                    format!("{} (n={})", l.label, l.members.len()),
                );
                ls.push(Line {
                    label: b.label.clone(),
                    color: l.color,
                    dashed: l.dashed,
                    points: b
                        .points
                        .iter()
                        .map(|p| (p.0 as f64, p.1, p.2, p.3))
                        .collect(),
                });
                bands.push(b);
            }
            drawn.push(Panel {
                title: p.title.clone(),
                lines: ls,
            });
        }
        let path = file(dir, "learning-curves", &f.suffix);
        let what = figure_key(&f.suffix);
        plot::panels(
            &path,
            &Panels {
                title: format!(
                    "{}{what}: validation success, mean over seeds ± 95 % CI",
                    study.name
                ),
                x_label: "environment steps".into(),
                y_label: "success ratio (validation set)".into(),
                panels: drawn,
            },
        )?;
        out.push((path, bands));
    }
    Ok(out)
}

/// The noise figures, one per evaluation (and figure key).
pub(super) fn noise(study: &Study, figures: &[Figure], dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for n in &study.noise {
        for f in figures {
            let drawn: Vec<Panel> = f
                .panels
                .iter()
                .map(|p| Panel {
                    title: p.title.clone(),
                    lines: p
                        .lines
                        .iter()
                        .map(|l| Line {
                            label: format!("{} (n={})", l.label, l.members.len()),
                            color: l.color,
                            dashed: l.dashed,
                            points: n
                                .values
                                .iter()
                                .map(|&v| {
                                    let at: Vec<f64> = l
                                        .members
                                        .iter()
                                        .filter_map(|m| {
                                            m.1.noise
                                                .iter()
                                                .find(|p| p.kind == n.kind.name() && p.value == v)
                                                .map(|p| p.score.success)
                                        })
                                        .collect();
                                    let (mean, lo, hi) = banded(&at);
                                    (f64::from(v), mean, lo, hi)
                                })
                                .filter(|p| p.1.is_finite())
                                .collect(),
                        })
                        .collect(),
                })
                .collect();
            let name = format!("noise-{}", n.kind.name());
            let path = file(dir, &name, &f.suffix);
            plot::panels(
                &path,
                &Panels {
                    title: format!(
                        "{}: success under {} sensor noise, mean over seeds ± 95 % CI",
                        study.name,
                        n.kind.name()
                    ),
                    x_label: "noise σ".into(),
                    y_label: "success ratio (validation set)".into(),
                    panels: drawn,
                },
            )?;
            out.push(path);
        }
    }
    Ok(out)
}

/// `final-success[-<key>].png`: every configuration's final success, mean ± 95 % interval
/// and its seeds, in the learning curves' panels.
pub(super) fn finals(study: &Study, figures: &[Figure], dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for f in figures {
        let drawn: Vec<(String, Vec<Scores>)> = f
            .panels
            .iter()
            .map(|p| {
                let groups = p
                    .lines
                    .iter()
                    .map(|l| {
                        let values = finals_of(l);
                        Scores {
                            label: short(&l.label),
                            color: l.color,
                            interval: banded(&values),
                            values,
                        }
                    })
                    .collect();
                (p.title.clone(), groups)
            })
            .collect();
        let path = file(dir, "final-success", &f.suffix);
        let what = figure_key(&f.suffix);
        plot::intervals(
            &path,
            &format!(
                "{}{what}: final validation success, mean ± 95 % CI over seeds (dots: seeds)",
                study.name
            ),
            "success ratio (validation set)",
            &drawn,
        )?;
        out.push(path);
    }
    Ok(out)
}

/// A line's final validation successes, one per run.
fn finals_of(l: &LineRuns) -> Vec<f64> {
    l.members.iter().map(|m| m.1.final_eval.success).collect()
}

/// A line's label where a column is narrow: the baseline without its explanation.
fn short(label: &str) -> String {
    label.replace(" (random box)", "")
}

/// `final-boxes.png` when the study is one figure of one panel: a box per line.
pub(super) fn boxes(study: &Study, figures: &[Figure], dir: &Path) -> Result<Option<PathBuf>> {
    let [f] = figures else {
        return Ok(None);
    };
    let [p] = f.panels.as_slice() else {
        return Ok(None);
    };
    let path = dir.join("final-boxes.png");
    plot::boxplots(
        &path,
        &Boxes {
            title: format!("{}: final validation success after training", study.name),
            y_label: "success ratio (validation set)".into(),
            groups: p
                .lines
                .iter()
                .map(|l| (short(&l.label), l.color, finals_of(l)))
                .collect(),
        },
    )?;
    Ok(Some(path))
}
