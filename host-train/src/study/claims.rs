//! A study's `[[claim]]`s: statements of the paper checked against the study's finished runs,
//! each with a 95 % confidence interval and a plain verdict (`report/claims.{md,csv}`).
//!
//! ```toml
//! [[claim]]
//! text = "CR-based training beats the random-box baseline"
//! paper = "baseline ≈ 0.70–0.75, CR agents up to ≈ 0.93"  # what the paper reports (free text)
//! metric = "success"        # success | n1 | n2 | n3 | noise:<kind>:<σ>, of the final actor
//! a = { env = "scenarios" } # the runs whose axis labels match: a value or a list of values
//! b = { env = "baseline" }  # the claim: mean(a) > mean(b) ...
//! # above = 0.5             # ... or, instead of b: mean(a) > 0.5
//! ```
//! A group may take its runs from another study: `a = { study = "repro-main.toml", obstacles =
//! "1/1/1" }` (the path relative to this study file). An empty group (`b = {}`) is every finished
//! run of its study.
//!
//! The unit is the run: one final score per seed and configuration. Against `b`, the interval is
//! Welch's for the difference of means (unequal variances, Welch–Satterthwaite degrees of
//! freedom; [`welch`]); against `above`, Student's for the mean of `a` ([`student`]). The
//! verdict: **reproduced** when the whole interval is on the claim's side, **not reproduced**
//! when it is wholly on the other side, **inconclusive** when it spans the bound or a group has
//! fewer than two runs.

use super::table::{csv_field, csv_number, mean_ci_text, put};
use super::{read_outcome, NoiseKind, Outcome, RunStatus, Study};
use crate::stats::{student, welch, Interval, MeanCi};
use anyhow::{bail, ensure, Context, Result};
use serde::Deserialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A `[[claim]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ClaimFile {
    text: String,
    #[serde(default)]
    paper: String,
    #[serde(default = "success")]
    metric: String,
    a: toml::Table,
    b: Option<toml::Table>,
    above: Option<f64>,
}

fn success() -> String {
    "success".into()
}

/// A statement checked by the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// The statement.
    pub text: String,
    /// What the paper reports for it.
    pub paper: String,
    /// The final actor's score compared.
    pub metric: Metric,
    /// The runs the statement is about.
    pub a: Group,
    /// What they must beat.
    pub against: Against,
}

/// A final score of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Metric {
    /// Success ratio on the validation set.
    Success,
    /// Success ratio on its scenarios with N_obst = index + 1.
    SuccessN(usize),
    /// Success ratio under a noise evaluation of the study.
    Noise {
        /// The noise model.
        kind: NoiseKind,
        /// Its σ (p for dropout).
        value: f32,
    },
}

/// Runs picked by axis labels, from this study or another.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Another study file (absolute), or this one.
    pub study: Option<PathBuf>,
    /// (axis, accepted labels): a run matches when its label on each axis is one of them.
    pub filter: Vec<(String, Vec<String>)>,
}

/// What a claim's group must beat.
#[derive(Debug, Clone, PartialEq)]
pub enum Against {
    /// Another group's mean.
    Group(Group),
    /// A fixed level.
    Above(f64),
}

/// The verdict on a claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The 95 % interval lies wholly on the claim's side.
    Reproduced,
    /// It lies wholly on the other side.
    NotReproduced,
    /// It spans the bound, or a group has fewer than two runs.
    Inconclusive,
}

impl Verdict {
    /// As the report writes it.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::NotReproduced => "not reproduced",
            Verdict::Inconclusive => "inconclusive",
        }
    }

    fn of(lo: f64, hi: f64, bound: f64) -> Verdict {
        if lo > bound {
            Verdict::Reproduced
        } else if hi < bound {
            Verdict::NotReproduced
        } else {
            Verdict::Inconclusive
        }
    }
}

/// Checks a claim against its study (the runs of its own groups must exist in the grid, a noise
/// point among the study's evaluations) and resolves it.
pub(super) fn parse(c: &ClaimFile, index: usize, this: &Study) -> Result<Claim> {
    let file = &this.file;
    let here = file.parent().unwrap_or(Path::new("/"));
    let what = || format!("{}: [[claim]] {} ({:?})", file.display(), index + 1, c.text);
    let metric = match c.metric.as_str() {
        "success" => Metric::Success,
        "n1" | "n2" | "n3" => Metric::SuccessN(usize::from(c.metric.as_bytes()[1] - b'1')),
        m => {
            let parts: Vec<&str> = m.split(':').collect();
            let (kind, value) = match parts.as_slice() {
                ["noise", kind, value] => (*kind, *value),
                _ => bail!(
                    "{}: metric {m:?} is not success, n1, n2, n3 or noise:<kind>:<σ>",
                    what()
                ),
            };
            let kind = *NoiseKind::ALL
                .iter()
                .find(|k| k.name() == kind)
                .with_context(|| format!("{}: no noise model {kind:?}", what()))?;
            let value: f32 = value
                .parse()
                .with_context(|| format!("{}: σ {value:?} is not a number", what()))?;
            Metric::Noise { kind, value }
        }
    };
    let group = |t: &toml::Table, side: &str| -> Result<Group> {
        let mut study = None;
        let mut filter = Vec::new();
        for (key, v) in t {
            if key == "study" {
                let p = v
                    .as_str()
                    .with_context(|| format!("{}: {side}.study must be a path", what()))?;
                let p = super::clean(&here.join(p));
                ensure!(
                    p.is_file(),
                    "{}: {side}.study {} is not a file",
                    what(),
                    p.display()
                );
                study = Some(p);
                continue;
            }
            let values: Vec<String> = match v {
                toml::Value::Array(a) => a.iter().map(label).collect(),
                v => vec![label(v)],
            };
            filter.push((key.clone(), values));
        }
        if study.is_none() {
            // This study's runs: an axis or value the grid lacks is a typo.
            this.select(&filter)
                .with_context(|| format!("{}: {side}", what()))?;
            if let Metric::Noise { kind, value } = metric {
                ensure!(
                    this.noise
                        .iter()
                        .any(|n| n.kind == kind && n.values.iter().any(|&v| same_sigma(v, value))),
                    "{}: the study has no [[eval]] of {} noise at {value}",
                    what(),
                    kind.name()
                );
            }
        }
        Ok(Group { study, filter })
    };
    let a = group(&c.a, "a")?;
    let against = match (&c.b, c.above) {
        (Some(b), None) => Against::Group(group(b, "b")?),
        (None, Some(x)) if x.is_finite() => Against::Above(x),
        _ => bail!("{}: give either b (a group) or above (a number)", what()),
    };
    Ok(Claim {
        text: c.text.clone(),
        paper: c.paper.clone(),
        metric,
        a,
        against,
    })
}

/// σ as written (`0.15`) against σ as a sweep computes it (`0 + 3 · 0.05` in f32).
fn same_sigma(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-6
}

/// A filter value as a run label (`make_run`'s rule: strings as they are, others in TOML).
fn label(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

impl Metric {
    /// As the study file writes it.
    pub fn name(&self) -> String {
        match self {
            Metric::Success => "success".into(),
            Metric::SuccessN(i) => format!("n{}", i + 1),
            Metric::Noise { kind, value } => format!("noise:{}:{value}", kind.name()),
        }
    }

    fn of(&self, o: &Outcome) -> Option<f64> {
        match *self {
            Metric::Success => Some(o.final_eval.success),
            Metric::SuccessN(i) => o.final_eval.success_n[i],
            Metric::Noise { kind, value } => o
                .noise
                .iter()
                .find(|p| p.kind == kind.name() && same_sigma(p.value, value))
                .map(|p| p.score.success),
        }
    }
}

/// A claim's groups' scores and the verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked {
    /// The claim.
    pub claim: Claim,
    /// The metric of each finished run of `a`.
    pub a: Vec<f64>,
    /// Of `b` (empty against a level).
    pub b: Vec<f64>,
    /// The interval: of mean(a) − mean(b), or of mean(a).
    pub interval: Option<Interval>,
    /// The verdict.
    pub verdict: Verdict,
}

/// The metric of every finished run of `g` (`this` unless it names another study).
fn scores(this: &Study, g: &Group, metric: &Metric) -> Result<Vec<f64>> {
    let other;
    let study = match &g.study {
        Some(p) => {
            other = Study::load(p, None)?;
            &other
        }
        None => this,
    };
    Ok(study
        .select(&g.filter)?
        .into_iter()
        .filter(|r| study.state(r) == RunStatus::Done)
        .filter_map(|r| read_outcome(&study.run_dir(r)))
        .filter_map(|o| metric.of(&o))
        .collect())
}

/// Checks every claim of `study` on its finished runs.
pub fn check(study: &Study) -> Result<Vec<Checked>> {
    study
        .claims
        .iter()
        .map(|c| {
            let a = scores(study, &c.a, &c.metric)?;
            let (b, interval, bound) = match &c.against {
                Against::Group(g) => {
                    let b = scores(study, g, &c.metric)?;
                    let i = welch(&a, &b);
                    (b, i, 0.0)
                }
                Against::Above(x) => (Vec::new(), student(&a), *x),
            };
            let verdict =
                interval.map_or(Verdict::Inconclusive, |i| Verdict::of(i.lo, i.hi, bound));
            Ok(Checked {
                claim: c.clone(),
                a,
                b,
                interval,
                verdict,
            })
        })
        .collect()
}

/// A group in words: `cr_dist = mu1-s0.5 or mu1-s0.2, obstacles = 1/2/4`, prefixed with the
/// study file when it is another study's.
fn describe(g: &Group) -> String {
    let mut s = g
        .study
        .as_ref()
        .and_then(|p| p.file_name())
        .map_or_else(String::new, |f| format!("{}: ", f.to_string_lossy()));
    if g.filter.is_empty() {
        s += "all runs";
    }
    let parts: Vec<String> = g
        .filter
        .iter()
        .map(|(k, v)| format!("{k} = {}", v.join(" or ")))
        .collect();
    s += &parts.join(", ");
    s
}

fn mean_text(v: &[f64]) -> String {
    format!("{} (n={})", mean_ci_text(&MeanCi::of(v)), v.len())
}

/// `claims.md` and `claims.csv` in `dir`; returns their paths.
pub fn write(checked: &[Checked], dir: &Path) -> Result<Vec<PathBuf>> {
    let mut md = String::from(
        "| claim | paper | metric | a | against | a − b or a (95 % CI) | verdict |\n\
         |---|---|---|---|---|---|---|\n",
    );
    let mut csv =
        String::from("claim,metric,against,n_a,mean_a,n_b,mean_b,estimate,lo,hi,df,verdict\n");
    for c in checked {
        let against = match &c.claim.against {
            Against::Group(g) => format!("{}: {}", describe(g), mean_text(&c.b)),
            Against::Above(x) => format!("level {x}"),
        };
        let ci = c.interval.map_or("–".into(), |i| {
            format!("{:+.3} [{:+.3}, {:+.3}]", i.estimate, i.lo, i.hi)
        });
        writeln!(
            md,
            "| {} | {} | {} | {}: {} | {} | {} | **{}** |",
            c.claim.text,
            c.claim.paper,
            c.claim.metric.name(),
            describe(&c.claim.a),
            mean_text(&c.a),
            against,
            ci,
            c.verdict.word()
        )?;
        let mean = |v: &[f64]| MeanCi::of(v).mean;
        let (e, lo, hi, df) = c
            .interval
            .map_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN), |i| {
                (i.estimate, i.lo, i.hi, i.df)
            });
        let level = match c.claim.against {
            Against::Group(_) => "group".to_string(),
            Against::Above(x) => format!("above {x}"),
        };
        writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            csv_field(&c.claim.text),
            c.claim.metric.name(),
            level,
            c.a.len(),
            csv_number(mean(&c.a)),
            c.b.len(),
            csv_number(mean(&c.b)),
            csv_number(e),
            csv_number(lo),
            csv_number(hi),
            csv_number(df),
            c.verdict.word()
        )?;
    }
    let (p_md, p_csv) = (dir.join("claims.md"), dir.join("claims.csv"));
    put(&p_md, &md)?;
    put(&p_csv, &csv)?;
    Ok(vec![p_md, p_csv])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_verdict_is_the_side_the_whole_interval_is_on() {
        let above = welch(&[4.0, 5.0, 6.0], &[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(Verdict::of(above.lo, above.hi, 0.0), Verdict::Reproduced);
        let below = welch(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]).unwrap();
        assert_eq!(Verdict::of(below.lo, below.hi, 0.0), Verdict::NotReproduced);
        let overlapping = welch(&[0.6, 0.7, 0.8], &[0.1, 0.3, 0.5, 0.7, 0.9]).unwrap();
        assert_eq!(
            Verdict::of(overlapping.lo, overlapping.hi, 0.0),
            Verdict::Inconclusive
        );
    }
}
