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
use std::path::{Path, PathBuf};
use veer_host::plot::{self, Band, Boxes, Line, Panel, Panels, Scores};

/// A finished run and its outcome.
type Finished<'a> = (&'a Run, Outcome);

/// Axes the figures lay out themselves: lines, panels, or not at all.
const LINES: &str = "cr_dist";
const PANELS: &str = "obstacles";

/// How the runs of a study are drawn.
struct Layout<'s> {
    study: &'s Study,
    /// The CR distributions in order of mean CR (grid order where none is defined).
    ranked: Vec<String>,
}

impl<'s> Layout<'s> {
    fn of(study: &'s Study) -> Self {
        let mut ranked: Vec<String> = Vec::new();
        if let Some(i) = study.axes.iter().position(|a| a == LINES) {
            for r in &study.runs {
                if r.labels[i] != "-" && !ranked.contains(&r.labels[i]) {
                    ranked.push(r.labels[i].clone());
                }
            }
        }
        ranked.sort_by(|a, b| {
            let (x, y) = (mean_cr(a), mean_cr(b));
            x.partial_cmp(&y).unwrap_or(std::cmp::Ordering::Equal)
        });
        Layout { study, ranked }
    }

    fn axis(&self, name: &str) -> Option<usize> {
        self.study.axes.iter().position(|a| a == name)
    }

    fn label(&self, r: &Run, name: &str) -> Option<String> {
        self.axis(name).map(|i| r.labels[i].clone())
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

    /// The line a run belongs to: its label, colour and whether it is dashed.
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
                let k = self.rank(r);
                let t = if self.ranked.len() > 1 {
                    k as f64 / (self.ranked.len() - 1) as f64
                } else {
                    1.0
                };
                let rest = self.rest(r);
                let label = if rest.is_empty() {
                    d
                } else {
                    format!("{d} {rest}")
                };
                (label, plot::sequential(t), false)
            }
            _ => (self.rest(r), plot::series_color(order), false),
        }
    }

    /// A run's other labels (not seed, env, panels, figure key) in words.
    fn rest(&self, r: &Run) -> String {
        let key = self.key(r);
        let words: Vec<&str> = self
            .study
            .axes
            .iter()
            .zip(&r.labels)
            .filter(|(a, l)| {
                !matches!(a.as_str(), "seed" | "env" | LINES | PANELS)
                    && l.as_str() != "-"
                    && !key.contains(l)
            })
            .map(|(_, l)| l.as_str())
            .collect();
        words.join(" ")
    }

    /// Figures: (file suffix, panels (title, runs by line)).
    #[allow(clippy::type_complexity)]
    fn arrange<'a>(
        &self,
        done: &'a [Finished<'a>],
    ) -> Vec<(
        String,
        Vec<(
            String,
            Vec<(String, plot::RGBColor, bool, Vec<&'a Finished<'a>>)>,
        )>,
    )> {
        let mut keys: Vec<Vec<String>> = Vec::new();
        for f in done {
            let k = self.key(f.0);
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
        let panels_of: Vec<String> = match self.axis(PANELS) {
            Some(i) => {
                let mut v: Vec<String> = Vec::new();
                for r in &self.study.runs {
                    if r.labels[i] != "-" && !v.contains(&r.labels[i]) {
                        v.push(r.labels[i].clone());
                    }
                }
                v
            }
            None => Vec::new(),
        };
        keys.iter()
            .map(|k| {
                let in_figure: Vec<&Finished> =
                    done.iter().filter(|f| self.key(f.0) == *k).collect();
                let titles: Vec<Option<String>> = if panels_of.is_empty() {
                    vec![None]
                } else {
                    panels_of.iter().cloned().map(Some).collect()
                };
                let panels = titles
                    .into_iter()
                    .map(|t| {
                        let mut lines: Vec<(String, plot::RGBColor, bool, Vec<&Finished>)> =
                            Vec::new();
                        for f in &in_figure {
                            let p = self.label(f.0, PANELS);
                            let here = t.is_none()
                                || p.as_deref() == t.as_deref()
                                || p.as_deref() == Some("-");
                            if !here {
                                continue;
                            }
                            let (label, color, dashed) = self.line(f.0, lines.len());
                            match lines.iter_mut().find(|l| l.0 == label) {
                                Some(l) => l.3.push(f),
                                None => lines.push((label, color, dashed, vec![f])),
                            }
                        }
                        // Light to dark as in the paper's legend, the baseline last.
                        lines.sort_by_key(|l| (l.2, self.rank(l.3[0].0)));
                        let title = t.map_or_else(String::new, |t| format!("obstacles {t}"));
                        (title, lines)
                    })
                    .collect();
                (k.join("-"), panels)
            })
            .collect()
    }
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
pub(super) fn learning_band(study: &Study, members: &[&Finished], label: String) -> Result<Band> {
    let curves = members
        .iter()
        .map(|m| study.run_dir(m.0).curve())
        .collect::<Result<Vec<_>>>()?;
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
    Ok(Band { label, points })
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
    done: &[Finished],
    dir: &Path,
) -> Result<Vec<(PathBuf, Vec<Band>)>> {
    let layout = Layout::of(study);
    let mut out = Vec::new();
    for (suffix, panels) in layout.arrange(done) {
        let mut bands = Vec::new();
        let mut drawn = Vec::new();
        for (title, lines) in panels {
            let mut ls = Vec::new();
            for (label, color, dashed, members) in lines {
                let b = learning_band(study, &members, format!("{label} (n={})", members.len()))?;
                ls.push(Line {
                    label: b.label.clone(),
                    color,
                    dashed,
                    points: b
                        .points
                        .iter()
                        .map(|p| (p.0 as f64, p.1, p.2, p.3))
                        .collect(),
                });
                bands.push(b);
            }
            drawn.push(Panel { title, lines: ls });
        }
        let path = file(dir, "learning-curves", &suffix);
        let what = figure_key(&suffix);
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
pub(super) fn noise(study: &Study, done: &[Finished], dir: &Path) -> Result<Vec<PathBuf>> {
    let layout = Layout::of(study);
    let mut out = Vec::new();
    for n in &study.noise {
        for (suffix, panels) in layout.arrange(done) {
            let drawn: Vec<Panel> = panels
                .into_iter()
                .map(|(title, lines)| Panel {
                    title,
                    lines: lines
                        .into_iter()
                        .map(|(label, color, dashed, members)| Line {
                            label: format!("{label} (n={})", members.len()),
                            color,
                            dashed,
                            points: n
                                .values
                                .iter()
                                .map(|&v| {
                                    let at: Vec<f64> = members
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
            let path = file(dir, &name, &suffix);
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
pub(super) fn finals(study: &Study, done: &[Finished], dir: &Path) -> Result<Vec<PathBuf>> {
    let layout = Layout::of(study);
    let mut out = Vec::new();
    for (suffix, panels) in layout.arrange(done) {
        let drawn: Vec<(String, Vec<Scores>)> = panels
            .into_iter()
            .map(|(title, lines)| {
                let groups = lines
                    .into_iter()
                    .map(|(label, color, _, members)| {
                        let values: Vec<f64> =
                            members.iter().map(|m| m.1.final_eval.success).collect();
                        Scores {
                            label: label.replace(" (random box)", ""),
                            color,
                            interval: banded(&values),
                            values,
                        }
                    })
                    .collect();
                (title, groups)
            })
            .collect();
        let path = file(dir, "final-success", &suffix);
        let what = figure_key(&suffix);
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

/// `final-boxes.png` when the study is one figure of one panel: a box per line.
pub(super) fn boxes(study: &Study, done: &[Finished], dir: &Path) -> Result<Option<PathBuf>> {
    let mut figures = Layout::of(study).arrange(done);
    let (Some((_, mut panels)), true) = (figures.pop(), figures.is_empty()) else {
        return Ok(None);
    };
    let (Some((_, lines)), true) = (panels.pop(), panels.is_empty()) else {
        return Ok(None);
    };
    let path = dir.join("final-boxes.png");
    plot::boxplots(
        &path,
        &Boxes {
            title: format!("{}: final validation success after training", study.name),
            y_label: "success ratio (validation set)".into(),
            groups: lines
                .into_iter()
                .map(|(label, color, _, members)| {
                    let v = members.iter().map(|m| m.1.final_eval.success).collect();
                    (label.replace(" (random box)", ""), color, v)
                })
                .collect(),
        },
    )?;
    Ok(Some(path))
}
