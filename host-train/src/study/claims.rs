//! A study's `[[claim]]`s: statements of the paper checked against the study's finished runs,
//! each with a 95 % confidence interval, a p-value and a plain verdict
//! (`report/claims.{md,csv}`).
//!
//! ```toml
//! [[claim]]
//! text = "CR-based training beats the random-box baseline"
//! paper = "“… leads to a significantly weaker performance” (abstract)" # the paper's sentence
//! metric = "success"        # success | n1 | n2 | n3 | noise:<kind>:<σ>, of the final actor
//! a = { env = "scenarios" } # the runs whose axis labels match: a value or a list of values
//! b = { env = "baseline" }  # the claim: mean(a) > mean(b) ...
//! # above = 0.5             # ... or mean(a) > 0.5, or below = 0.05: mean(a) < 0.05,
//! # trend = "cr_dist"       # ... or the slope of the metric on the mean CR of cr_dist > 0
//! # drop = "success"        # each run's value is drop's metric minus `metric` (paired)
//! # secondary = true        # reported, labelled secondary, never part of the verdicts' family
//! ```
//! A group may take its runs from another study: `a = { study = "repro-main.toml", obstacles =
//! "1/1/1" }` (the path relative to this study file). An empty group (`b = {}`) is every finished
//! run of its study.
//!
//! The unit is the run: one final score per seed and configuration. Against `b`, the interval is
//! Welch's for the difference of means (unequal variances, Welch–Satterthwaite degrees of
//! freedom; [`welch`]); against `above` or `below`, Student's for the mean of `a`
//! ([`student`]); for a `trend`, the least-squares slope of the runs' metric on the mean CR of
//! their distribution (Σ w_k · k/121 / Σ w_k over the levels of the 11 × 11 grid; [`slope`]).
//!
//! The verdicts: each claim's two-sided p-value of the t test against its bound is adjusted by
//! Holm's procedure over the study's **primary** claims (those not `secondary`), so that the
//! chance of any false verdict in the family stays at 5 %. A primary claim is **reproduced**
//! when its adjusted p is below 0.05 and the estimate is on the claim's side, **not reproduced**
//! when it is below 0.05 on the other side, **inconclusive** otherwise (or when a group has
//! fewer than two runs, a trend fewer than three). With one primary claim this is the rule
//! "the whole 95 % interval is on one side". A secondary claim gets the same reading from its
//! own, unadjusted p, and the report shows it apart, as a reading that decides nothing.
//!
//! Where the study file is in a git checkout the report also says when each claim was fixed
//! ([`provenance`]): the commit that last changed one of the lines that decide it (every line
//! of its block but `text`, `paper` and comments) against the commits that first added its
//! runs' `done.json`.

use super::table::{csv_field, csv_number, mean_ci_text, put};
use super::{read_outcome, NoiseKind, Outcome, RunStatus, Study};
use crate::stats::{holm, slope, student, welch, Interval, MeanCi};
use anyhow::{bail, ensure, Context, Result};
use serde::Deserialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use veer_core::risk::Grid;
use veer_host::scenario::sampler::CrDistribution;

pub mod provenance;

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
    below: Option<f64>,
    trend: Option<String>,
    drop: Option<String>,
    #[serde(default)]
    secondary: bool,
}

fn success() -> String {
    "success".into()
}

/// A statement checked by the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// The statement.
    pub text: String,
    /// What the paper says for it.
    pub paper: String,
    /// The final actor's score compared.
    pub metric: Metric,
    /// With `drop`: each run's value is this metric minus `metric`.
    pub drop: Option<Metric>,
    /// The runs the statement is about.
    pub a: Group,
    /// What they must beat.
    pub against: Against,
    /// Reported apart; not in the family of the verdicts.
    pub secondary: bool,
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
    /// Another group's mean: mean(a) − mean(b) > 0.
    Group(Group),
    /// A fixed level: mean(a) > level.
    Above(f64),
    /// A fixed level: mean(a) < level.
    Below(f64),
    /// The slope of the metric on the mean CR of each run's `cr_dist` is positive.
    Trend,
}

impl Against {
    /// The bound the estimate is tested against, and whether the claim is "estimate below it".
    fn bound(&self) -> (f64, bool) {
        match *self {
            Against::Group(_) | Against::Trend => (0.0, false),
            Against::Above(x) => (x, false),
            Against::Below(x) => (x, true),
        }
    }
}

/// The verdict on a claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Significant (Holm-adjusted for a primary claim), on the claim's side.
    Reproduced,
    /// Significant on the other side.
    NotReproduced,
    /// Not significant, or too few runs.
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

    /// From a (possibly adjusted) two-sided p-value and the side of the estimate.
    fn of(p: f64, estimate: f64, bound: f64, below: bool) -> Verdict {
        if p.is_nan() || p >= 0.05 {
            Verdict::Inconclusive
        } else if (estimate < bound) == below {
            Verdict::Reproduced
        } else {
            Verdict::NotReproduced
        }
    }
}

/// A metric as the study file writes it.
fn parse_metric(m: &str) -> std::result::Result<Metric, String> {
    match m {
        "success" => Ok(Metric::Success),
        "n1" | "n2" | "n3" => Ok(Metric::SuccessN(usize::from(m.as_bytes()[1] - b'1'))),
        m => {
            let parts: Vec<&str> = m.split(':').collect();
            let ["noise", kind, value] = parts.as_slice() else {
                return Err(format!(
                    "metric {m:?} is not success, n1, n2, n3 or noise:<kind>:<σ>"
                ));
            };
            let kind = *NoiseKind::ALL
                .iter()
                .find(|k| k.name() == *kind)
                .ok_or_else(|| format!("no noise model {kind:?}"))?;
            let value: f32 = value
                .parse()
                .map_err(|_| format!("σ {value:?} is not a number"))?;
            Ok(Metric::Noise { kind, value })
        }
    }
}

/// Checks a claim against its study (the runs of its own groups must exist in the grid, a noise
/// point among the study's evaluations) and resolves it.
pub(super) fn parse(c: &ClaimFile, index: usize, this: &Study) -> Result<Claim> {
    let file = &this.file;
    let here = file.parent().unwrap_or(Path::new("/"));
    let what = || format!("{}: [[claim]] {} ({:?})", file.display(), index + 1, c.text);
    let metric = parse_metric(&c.metric).map_err(|e| anyhow::anyhow!("{}: {e}", what()))?;
    let drop = c
        .drop
        .as_deref()
        .map(parse_metric)
        .transpose()
        .map_err(|e| anyhow::anyhow!("{}: drop: {e}", what()))?;
    let group =
        |t: &toml::Table, side: &str| -> Result<Group> {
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
                let runs = this
                    .select(&filter)
                    .with_context(|| format!("{}: {side}", what()))?;
                for m in std::iter::once(metric).chain(drop) {
                    if let Metric::Noise { kind, value } = m {
                        ensure!(
                            this.noise.iter().any(|n| n.kind == kind
                                && n.values.iter().any(|&v| same_sigma(v, value))),
                            "{}: the study has no [[eval]] of {} noise at {value}",
                            what(),
                            kind.name()
                        );
                    }
                }
                if c.trend.is_some() {
                    if let Some(r) = runs.iter().find(|r| mean_cr(&r.config.cr_dist).is_none()) {
                        bail!(
                            "{}: a trend needs runs with a CR distribution; {} has none ({})",
                            what(),
                            r.id,
                            r.config.cr_dist
                        );
                    }
                }
            }
            Ok(Group { study, filter })
        };
    let a = group(&c.a, "a")?;
    let against = match (&c.b, c.above, c.below, c.trend.as_deref()) {
        (Some(b), None, None, None) => Against::Group(group(b, "b")?),
        (None, Some(x), None, None) if x.is_finite() => Against::Above(x),
        (None, None, Some(x), None) if x.is_finite() => Against::Below(x),
        (None, None, None, Some("cr_dist")) => Against::Trend,
        (None, None, None, Some(axis)) => bail!(
            "{}: trend = {axis:?}: only a trend over \"cr_dist\" (on its mean CR) is defined",
            what()
        ),
        _ => bail!(
            "{}: give one of b (a group), above or below (a finite number), trend = \"cr_dist\"",
            what()
        ),
    };
    Ok(Claim {
        text: c.text.clone(),
        paper: c.paper.clone(),
        metric,
        drop,
        a,
        against,
        secondary: c.secondary,
    })
}

/// The mean CR of a named or custom distribution on the paper's 11 × 11 grid
/// ([`CrDistribution::mean_cr`]; `None` for a spec that is not a distribution, e.g. the
/// baseline's `-`).
pub fn mean_cr(spec: &str) -> Option<f64> {
    CrDistribution::parse(spec)
        .ok()?
        .mean_cr(Grid::default().cells())
        .ok()
        .filter(|m| m.is_finite())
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

impl Claim {
    /// The value a run contributes: the metric, or with `drop` the paired difference.
    fn value(&self, o: &Outcome) -> Option<f64> {
        let m = self.metric.of(o)?;
        match &self.drop {
            Some(from) => Some(from.of(o)? - m),
            None => Some(m),
        }
    }

    /// What a run's value is, in words: `success` or `success − noise:multiplicative:0.15`.
    pub fn value_name(&self) -> String {
        match &self.drop {
            Some(from) => format!("{} − {}", from.name(), self.metric.name()),
            None => self.metric.name(),
        }
    }
}

/// A claim's groups' values and the verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked {
    /// The claim.
    pub claim: Claim,
    /// The value of each finished run of `a`.
    pub a: Vec<f64>,
    /// For a trend, the mean CR of each run of `a`'s distribution (same order).
    pub x: Vec<f64>,
    /// Of `b` (empty against a level or for a trend).
    pub b: Vec<f64>,
    /// The interval: of mean(a) − mean(b), of mean(a), or of the slope.
    pub interval: Option<Interval>,
    /// The two-sided p-value against the claim's bound (NaN without an interval).
    pub p: f64,
    /// Holm-adjusted over the primary claims (`None` for a secondary claim).
    pub p_holm: Option<f64>,
    /// The verdict (a reading only, for a secondary claim).
    pub verdict: Verdict,
}

/// (value, mean CR of its distribution) of every finished run of `g` (`this` unless it names
/// another study).
fn scores(this: &Study, g: &Group, claim: &Claim) -> Result<Vec<(f64, Option<f64>)>> {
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
        .filter_map(|r| {
            let o = read_outcome(&study.run_dir(r))?;
            Some((claim.value(&o)?, mean_cr(&r.config.cr_dist)))
        })
        .collect())
}

/// Checks every claim of `study` on its finished runs.
pub fn check(study: &Study) -> Result<Vec<Checked>> {
    let mut checked = study
        .claims
        .iter()
        .map(|c| {
            let a_runs = scores(study, &c.a, c)?;
            let a: Vec<f64> = a_runs.iter().map(|v| v.0).collect();
            let (mut x, mut b) = (Vec::new(), Vec::new());
            let interval = match &c.against {
                Against::Group(g) => {
                    b = scores(study, g, c)?.into_iter().map(|v| v.0).collect();
                    welch(&a, &b)
                }
                Against::Above(_) | Against::Below(_) => student(&a),
                Against::Trend => {
                    // Another study's runs without a distribution would have been refused on
                    // this study's grid; here they are left out.
                    let (xs, ys): (Vec<f64>, Vec<f64>) = a_runs
                        .iter()
                        .filter_map(|&(v, m)| m.map(|m| (m, v)))
                        .unzip();
                    x = xs;
                    slope(&x, &ys)
                }
            };
            let (bound, _) = c.against.bound();
            let p = interval.map_or(f64::NAN, |i| i.p_two_sided(bound));
            Ok(Checked {
                claim: c.clone(),
                a,
                x,
                b,
                interval,
                p,
                p_holm: None,
                verdict: Verdict::Inconclusive,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let primary: Vec<usize> = (0..checked.len())
        .filter(|&i| !checked[i].claim.secondary)
        .collect();
    let adjusted = holm(&primary.iter().map(|&i| checked[i].p).collect::<Vec<_>>());
    for (&i, q) in primary.iter().zip(adjusted) {
        checked[i].p_holm = Some(q);
    }
    for c in &mut checked {
        let (bound, below) = c.claim.against.bound();
        let p = c.p_holm.unwrap_or(c.p);
        c.verdict = c.interval.map_or(Verdict::Inconclusive, |i| {
            Verdict::of(p, i.estimate, bound, below)
        });
    }
    Ok(checked)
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

/// A p-value as the report prints it.
fn p_text(p: f64) -> String {
    if p.is_nan() {
        "–".into()
    } else if p < 1e-4 {
        "< 0.0001".into()
    } else {
        format!("{p:.4}")
    }
}

/// `claims.md` and `claims.csv` in `dir`, with when each claim was fixed where `fixed` says
/// (one entry per claim, in order); returns their paths.
pub fn write(checked: &[Checked], fixed: &[String], dir: &Path) -> Result<Vec<PathBuf>> {
    let family = checked.iter().filter(|c| !c.claim.secondary).count();
    let header =
        "| claim | paper | value | a | against | estimate (95 % CI) | p | fixed | verdict |\n\
                  |---|---|---|---|---|---|---|---|---|\n";
    let mut primary = format!(
        "### Primary claims\n\nThe verdicts: Holm-adjusted p (over these {family} claims) below \
         0.05, on the claim's side or not; the intervals are each claim's own 95 % interval.\n\n\
         {header}"
    );
    let mut secondary = format!(
        "### Secondary analyses\n\nReadings from their own, unadjusted p; they decide no \
         verdict.\n\n{header}"
    );
    let mut csv = String::from(
        "claim,secondary,value,against,n_a,mean_a,n_b,mean_b,estimate,lo,hi,df,p,p_holm,fixed,verdict\n",
    );
    for (k, c) in checked.iter().enumerate() {
        let fixed = fixed.get(k).map_or("", String::as_str);
        let against = match &c.claim.against {
            Against::Group(g) => format!("{}: {}", describe(g), mean_text(&c.b)),
            Against::Above(x) => format!("above {x}"),
            Against::Below(x) => format!("below {x}"),
            Against::Trend => "slope on the mean CR of cr_dist > 0".into(),
        };
        let ci = c.interval.map_or("–".into(), |i| {
            format!("{:+.3} [{:+.3}, {:+.3}]", i.estimate, i.lo, i.hi)
        });
        let p = match c.p_holm {
            Some(q) => format!("{} (Holm {})", p_text(c.p), p_text(q)),
            None => p_text(c.p),
        };
        let verdict = if c.claim.secondary {
            format!("({})", c.verdict.word())
        } else {
            format!("**{}**", c.verdict.word())
        };
        let table = if c.claim.secondary {
            &mut secondary
        } else {
            &mut primary
        };
        writeln!(
            table,
            "| {} | {} | {} | {}: {} | {} | {} | {} | {} | {} |",
            c.claim.text,
            c.claim.paper,
            c.claim.value_name(),
            describe(&c.claim.a),
            mean_text(&c.a),
            against,
            ci,
            p,
            fixed,
            verdict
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
            Against::Below(x) => format!("below {x}"),
            Against::Trend => "trend cr_dist".to_string(),
        };
        writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            csv_field(&c.claim.text),
            c.claim.secondary,
            csv_field(&c.claim.value_name()),
            level,
            c.a.len(),
            csv_number(mean(&c.a)),
            c.b.len(),
            csv_number(mean(&c.b)),
            csv_number(e),
            csv_number(lo),
            csv_number(hi),
            csv_number(df),
            csv_number(c.p),
            csv_number(c.p_holm.unwrap_or(f64::NAN)),
            csv_field(fixed),
            c.verdict.word()
        )?;
    }
    let md = if checked.iter().any(|c| c.claim.secondary) {
        format!("{primary}\n{secondary}")
    } else {
        primary
    };
    let (p_md, p_csv) = (dir.join("claims.md"), dir.join("claims.csv"));
    put(&p_md, &md)?;
    put(&p_csv, &csv)?;
    Ok(vec![p_md, p_csv])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_verdict_is_the_significant_side() {
        // Above the bound, below it, or not significant; a "below" claim reads the other way.
        assert_eq!(Verdict::of(0.01, 0.3, 0.0, false), Verdict::Reproduced);
        assert_eq!(Verdict::of(0.01, -0.3, 0.0, false), Verdict::NotReproduced);
        assert_eq!(Verdict::of(0.2, 0.3, 0.0, false), Verdict::Inconclusive);
        assert_eq!(
            Verdict::of(f64::NAN, 0.3, 0.0, false),
            Verdict::Inconclusive
        );
        assert_eq!(Verdict::of(0.01, 0.02, 0.05, true), Verdict::Reproduced);
        assert_eq!(Verdict::of(0.01, 0.08, 0.05, true), Verdict::NotReproduced);
        // One claim: p < 0.05 exactly when its interval excludes the bound.
        for (a, b) in [
            (vec![4.0, 5.0, 6.0], vec![1.0, 2.0, 3.0]),
            (vec![0.6, 0.7, 0.8], vec![0.1, 0.3, 0.5, 0.7, 0.9]),
        ] {
            let i = welch(&a, &b).unwrap();
            assert_eq!(i.p_two_sided(0.0) < 0.05, i.lo > 0.0 || i.hi < 0.0, "{i:?}");
        }
    }

    #[test]
    fn mean_cr_of_the_paper_distributions() {
        // Uniform over the levels 1..120 of 121: the mean is 60.5/121 = 0.5 exactly.
        assert!((mean_cr("uniform").unwrap() - 0.5).abs() < 1e-12);
        // Mirror images: k ↔ 121 − k maps mu0-sσ's weights onto mu1-sσ's, so the means add to 1.
        for (lo, hi) in [("mu0-s0.2", "mu1-s0.2"), ("mu0-s0.5", "mu1-s0.5")] {
            let (l, h) = (mean_cr(lo).unwrap(), mean_cr(hi).unwrap());
            assert!((l + h - 1.0).abs() < 1e-9, "{lo} {l}, {hi} {h}");
        }
        // The paper's ordering of skew (fig:distributions) is the ordering of the means.
        let order = [
            "mu0-s0.2", "mu0-s0.3", "mu0-s0.5", "uniform", "mu1-s0.5", "mu1-s0.3", "mu1-s0.2",
        ];
        let m: Vec<f64> = order.iter().map(|d| mean_cr(d).unwrap()).collect();
        assert!(m.windows(2).all(|w| w[0] < w[1]), "{m:?}");
        assert_eq!(mean_cr("-"), None);
    }
}
