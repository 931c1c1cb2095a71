//! `veer-train study`: the paper's experiment grid as one TOML file, run on one machine
//! ([`local`]) or as a Slurm job array ([`slurm`]), and gathered into tables and figures
//! ([`report`]).
//!
//! # The study file
//! ```toml
//! name = "smoke"
//! dir = "../study-runs/smoke"       # the study directory, relative to this file
//!
//! [base]                            # a run's config.toml; what is left out takes train's defaults
//! model = "point-mass"
//! steps = 20000
//! [base.td3]
//! warmup_steps = 1000
//!
//! [axes]                            # the grid: every combination is one run
//! cr_dist = ["mu1-s0.2", "uniform"]
//! seed = "1..=2"                    # an array, or an integer range "A..=B" / "A..B"
//!
//! [inputs.point-mass]               # shared inputs, per model
//! validation = "../data/point-mass.val"
//! pool = "../study-runs/pools/point-mass.pool"
//! pool_size = 100000                # `study prepare` builds the pool if it is missing
//! pool_seed = 1
//!
//! [[eval]]                          # evaluations of every final actor, besides the noiseless one
//! noise = "multiplicative"
//! sigma = "0:0.3:0.05"
//!
//! [[claim]]                         # a statement the report checks, with a CI and a verdict
//! text = "uniform beats mu1-s0.2"   # (see [`claims`])
//! a = { cr_dist = "uniform" }
//! b = { cr_dist = "mu1-s0.2" }
//! ```
//! An axis may be any key of the run configuration, `td3.*` included (`[axes.td3] tau = [...]`).
//! Settings a run's environment does not use are dropped from it: a `baseline` run has no CR
//! distribution, obstacle ratio or pool, so a grid over `env = ["scenarios", "baseline"]` and 7
//! CR distributions holds one baseline run per seed, not seven.
//!
//! # Run ids
//! `<model>-<cr_dist>-<obstacles>-s<seed>-<hash>` (`<model>-baseline-s<seed>-<hash>`), where
//! the hash is the CRC-32 of the run's whole configuration as written in the study file, step
//! budget and `qat_from` aside (they may change on resume). The id depends on the run's own
//! settings only: adding a seed, an axis value or an axis never renames a run; raising `steps`
//! resumes the runs; changing anything else (a hyperparameter, a path) makes new runs.
//!
//! # Layout
//! - `runs/<id>/`: one training run (`veer-train train`'s run directory) and, once trained and
//!   evaluated, `done.json` ([`Outcome`]);
//! - `slurm/`: the sbatch scripts, the array's id list and one log per task;
//! - `report/`: [`report`]'s tables and figures.
//!
//! Paths in the file are relative to the file; the runs' `config.toml` hold them absolute.

pub mod claims;
pub mod local;
pub mod report;
pub mod slurm;

use crate::config::{EnvKind, TrainConfig};
use anyhow::{bail, ensure, Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use veer_host::model::ModelKind;
use veer_host::scenario::sampler::{CrDistribution, ObstacleRatio};
use veer_sim::run::NoiseKind;

/// A loaded study: its runs in grid order, inputs and evaluations.
#[derive(Debug, Clone)]
pub struct Study {
    /// `name` of the file.
    pub name: String,
    /// The study file (absolute).
    pub file: PathBuf,
    /// The study directory (absolute).
    pub dir: PathBuf,
    /// The axes, in the order the runs vary over them (alphabetical; the last varies fastest).
    pub axes: Vec<String>,
    /// The runs, one per distinct configuration of the grid.
    pub runs: Vec<Run>,
    /// Shared inputs per model.
    pub inputs: BTreeMap<ModelKind, Inputs>,
    /// The noise evaluations of every final actor.
    pub noise: Vec<NoiseEval>,
    /// The paper's statements the report checks ([`claims`]).
    pub claims: Vec<claims::Claim>,
}

/// One run of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Stable id (module docs).
    pub id: String,
    /// Its configuration, paths absolute.
    pub config: TrainConfig,
    /// Its value on every axis (`-` where its environment does not use the setting).
    pub labels: Vec<String>,
}

/// A model's shared inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs {
    /// The validation set (must exist).
    pub validation: PathBuf,
    /// The scenario pool, and how to build it when it is missing (size, seed).
    pub pool: Option<(PathBuf, Option<(u64, u64)>)>,
    /// (validation, pool) as the study file writes them: what the run ids hash.
    as_written: (PathBuf, Option<PathBuf>),
}

/// One noise evaluation: a sweep of the noise model over `values` on the validation set.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseEval {
    /// The noise model.
    pub kind: NoiseKind,
    /// σ (p for dropout) values.
    pub values: Vec<f32>,
    /// Seed of the sensor noise.
    pub seed: u64,
}

/// `done.json` of a finished run: what it trained and how its final actor did. Deterministic
/// (no timings), so two runs of one configuration write the same bytes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Outcome {
    /// The run's id.
    pub id: String,
    /// Environment steps trained (metrics.csv has the episodes).
    pub steps: u64,
    /// The final actor on the validation set without noise.
    pub final_eval: Score,
    /// The noise evaluations, in the study file's order, each value in order.
    pub noise: Vec<NoisePoint>,
}

/// Success ratios of one evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Score {
    /// Scenarios run.
    pub scenarios: u64,
    /// Success ratio, all scenarios.
    pub success: f64,
    /// Per N_obst = 1, 2, 3 (`null` for an N the validation set leaves empty).
    pub success_n: [Option<f64>; 3],
}

/// One point of a noise evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoisePoint {
    /// The noise model's name.
    pub kind: String,
    /// σ (p for dropout).
    pub value: f32,
    /// The score under it.
    pub score: Score,
}

/// Where a run stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunState {
    /// Nothing on disk.
    Missing,
    /// Trained in part: a checkpoint, validated up to `validated` steps.
    Partial {
        /// The last validation's step (0 before the first).
        validated: u64,
    },
    /// Trained to its budget; the final evaluations are missing or were of other settings.
    Trained,
    /// Trained and evaluated: `done.json` matches the study.
    Done,
}

impl RunState {
    /// The word `plan` prints.
    pub fn word(self) -> &'static str {
        match self {
            RunState::Missing => "missing",
            RunState::Partial { .. } => "partial",
            RunState::Trained => "trained",
            RunState::Done => "done",
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    name: String,
    dir: Option<PathBuf>,
    #[serde(default)]
    base: toml::Table,
    #[serde(default)]
    axes: toml::Table,
    #[serde(default)]
    inputs: BTreeMap<String, InputsFile>,
    #[serde(default)]
    eval: Vec<EvalFile>,
    #[serde(default)]
    claim: Vec<claims::ClaimFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct InputsFile {
    validation: PathBuf,
    pool: Option<PathBuf>,
    pool_size: Option<u64>,
    pool_seed: Option<u64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EvalFile {
    noise: String,
    sigma: String,
    #[serde(default)]
    seed: u64,
}

/// The keys a study sets through `[inputs]`, never through `[base]` or `[axes]`.
const INPUT_KEYS: [&str; 2] = ["pool", "validation"];

impl Study {
    /// Reads and expands a study file; `dir` overrides its `dir`. Every run's configuration is
    /// checked here (keys, CR distribution, obstacle ratio, hyperparameters, inputs), so a
    /// mistake shows before the first training, not hours into a study.
    pub fn load(file: &Path, dir: Option<&Path>) -> Result<Study> {
        let text = std::fs::read_to_string(file)
            .with_context(|| format!("reading study file {}", file.display()))?;
        let f: StudyFile = toml::from_str(&text)
            .with_context(|| format!("{} is not a valid study file", file.display()))?;
        let file = clean(&std::path::absolute(file)?);
        let here = file.parent().unwrap_or(Path::new("/")).to_path_buf();
        let name = &f.name;
        ensure!(
            !name.is_empty()
                && name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_'),
            "{}: name {name:?} must be letters, digits, '-' or '_'",
            file.display()
        );
        let dir = match dir {
            Some(d) => clean(&std::path::absolute(d)?),
            None => clean(&here.join(f.dir.as_deref().unwrap_or(Path::new(name)))),
        };
        let inputs = f
            .inputs
            .iter()
            .map(|(model, i)| {
                let kind: ModelKind = model
                    .parse()
                    .with_context(|| format!("{}: [inputs.{model}]", file.display()))?;
                ensure!(
                    i.pool.is_some() || (i.pool_size.is_none() && i.pool_seed.is_none()),
                    "{}: [inputs.{model}] has pool_size or pool_seed but no pool",
                    file.display()
                );
                let build = match (i.pool_size, i.pool_seed) {
                    (Some(n), Some(s)) => Some((n, s)),
                    (None, None) => None,
                    _ => bail!(
                        "{}: [inputs.{model}] needs both pool_size and pool_seed to build its pool",
                        file.display()
                    ),
                };
                Ok((
                    kind,
                    Inputs {
                        validation: clean(&here.join(&i.validation)),
                        pool: i.pool.as_ref().map(|p| (clean(&here.join(p)), build)),
                        as_written: (i.validation.clone(), i.pool.clone()),
                    },
                ))
            })
            .collect::<Result<BTreeMap<_, _>>>()?;
        let noise = f
            .eval
            .iter()
            .map(|e| {
                let kind = *NoiseKind::ALL
                    .iter()
                    .find(|k| k.name() == e.noise)
                    .with_context(|| {
                        format!(
                            "{}: [[eval]] noise {:?} is not one of multiplicative, additive, dropout",
                            file.display(),
                            e.noise
                        )
                    })?;
                let values = veer_sim::run::parse_grid(&e.sigma).map_err(|m| {
                    anyhow::anyhow!("{}: [[eval]] sigma {:?}: {m}", file.display(), e.sigma)
                })?;
                Ok(NoiseEval {
                    kind,
                    values,
                    seed: e.seed,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        for key in INPUT_KEYS {
            ensure!(
                !f.base.contains_key(key) && !f.axes.contains_key(key),
                "{}: `{key}` is set per model in [inputs.<model>], not in [base] or [axes]",
                file.display()
            );
        }
        let mut axes = Vec::new();
        flatten_axes("", &f.axes, &mut axes).with_context(|| format!("{}", file.display()))?;
        let mut runs: Vec<Run> = Vec::new();
        let total: usize = axes.iter().map(|(_, v)| v.len()).product();
        ensure!(
            total <= 100_000,
            "{}: the grid has {total} runs, at most 100000",
            file.display()
        );
        for i in 0..total {
            // Train's defaults (paths empty until the model's inputs are attached).
            let mut table = toml::Table::try_from(TrainConfig::new(ModelKind::PointMass))?;
            merge(&mut table, &f.base);
            let mut rest = i;
            let mut picks = Vec::with_capacity(axes.len());
            for (key, values) in axes.iter().rev() {
                picks.push((key.as_str(), &values[rest % values.len()]));
                rest /= values.len();
            }
            picks.reverse();
            for (key, value) in &picks {
                set_dotted(&mut table, key, (*value).clone());
            }
            let run = make_run(&table, &picks, &inputs)
                .with_context(|| format!("{}: run {}", file.display(), describe(&picks)))?;
            if !runs.iter().any(|r| r.id == run.id) {
                runs.push(run);
            }
        }
        let mut study = Study {
            name: name.clone(),
            file,
            dir,
            axes: axes.into_iter().map(|(k, _)| k).collect(),
            runs,
            inputs,
            noise,
            claims: Vec::new(),
        };
        // Claims pick runs of the grid, so they are checked against it.
        study.claims = f
            .claim
            .iter()
            .enumerate()
            .map(|(i, c)| claims::parse(c, i, &study))
            .collect::<Result<Vec<_>>>()?;
        Ok(study)
    }

    /// `runs/<id>`.
    pub fn run_dir(&self, run: &Run) -> PathBuf {
        self.dir.join("runs").join(&run.id)
    }

    /// Where `run` stands on disk.
    pub fn state(&self, run: &Run) -> RunState {
        let dir = self.run_dir(run);
        if let Some(o) = read_outcome(&dir) {
            if o.id == run.id && o.steps >= run.config.steps {
                return if self.evaluations_match(&o) {
                    RunState::Done
                } else {
                    RunState::Trained
                };
            }
        }
        if dir.join("checkpoint.bin").exists() {
            // Validated at its last step: trained through (a budget off the validation grid
            // shows as partial, and resuming it trains nothing more).
            match last_validated_step(&dir) {
                v if v >= run.config.steps => RunState::Trained,
                validated => RunState::Partial { validated },
            }
        } else {
            RunState::Missing
        }
    }

    fn evaluations_match(&self, o: &Outcome) -> bool {
        let want = self
            .noise
            .iter()
            .flat_map(|n| n.values.iter().map(move |&v| (n.kind.name(), v)));
        o.noise.len() == want.clone().count()
            && o.noise
                .iter()
                .zip(want)
                .all(|(p, (k, v))| p.kind == k && p.value == v)
    }

    /// The runs whose label on each filtered axis is one of its values, in grid order. An axis
    /// or a value the grid lacks is an error (a typo would otherwise select nothing).
    pub fn select(&self, filter: &[(String, Vec<String>)]) -> Result<Vec<&Run>> {
        let mut cols = Vec::with_capacity(filter.len());
        for (key, values) in filter {
            let i = self.axes.iter().position(|a| a == key).with_context(|| {
                format!(
                    "{}: `{key}` is not an axis ({})",
                    self.file.display(),
                    self.axes.join(", ")
                )
            })?;
            for v in values {
                if !self.runs.iter().any(|r| &r.labels[i] == v) {
                    let mut have: Vec<&str> =
                        self.runs.iter().map(|r| r.labels[i].as_str()).collect();
                    have.sort_unstable();
                    have.dedup();
                    bail!(
                        "{}: axis `{key}` has no value {v:?} ({})",
                        self.file.display(),
                        have.join(", ")
                    );
                }
            }
            cols.push((i, values));
        }
        Ok(self
            .runs
            .iter()
            .filter(|r| cols.iter().all(|(i, vs)| vs.contains(&r.labels[*i])))
            .collect())
    }

    /// The run with this id.
    pub fn run(&self, id: &str) -> Result<&Run> {
        self.runs
            .iter()
            .find(|r| r.id == id)
            .with_context(|| format!("{} has no run {id}", self.file.display()))
    }
}

/// `a/b/../c` as `a/c`: the paths printed and stored stay readable (lexically, as the study file
/// means them; a symlinked directory is not followed).
fn clean(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            std::path::Component::ParentDir if out.parent().is_some() => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

/// `done.json` of a run directory, if it is there and reads.
pub fn read_outcome(dir: &Path) -> Option<Outcome> {
    let bytes = std::fs::read(dir.join("done.json")).ok()?;
    serde_json::from_slice(&bytes).ok()
}

/// The step of the last row of `metrics.csv` (0 without one).
fn last_validated_step(dir: &Path) -> u64 {
    std::fs::read_to_string(dir.join("metrics.csv"))
        .ok()
        .and_then(|t| {
            t.lines()
                .skip(1)
                .last()
                .and_then(|l| l.split(',').next()?.parse().ok())
        })
        .unwrap_or(0)
}

fn describe(picks: &[(&str, &toml::Value)]) -> String {
    picks
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The axes as (dotted key, values); a nested table is a group of axes (`[axes.td3]`).
fn flatten_axes(
    prefix: &str,
    t: &toml::Table,
    out: &mut Vec<(String, Vec<toml::Value>)>,
) -> Result<()> {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let values = match v {
            toml::Value::Table(sub) => {
                flatten_axes(&key, sub, out)?;
                continue;
            }
            toml::Value::Array(a) => a.clone(),
            toml::Value::String(s) if s.contains("..") => range(s)
                .with_context(|| format!("axis {key}: {s:?} is not a range A..=B or A..B"))?,
            other => bail!("axis {key} must be an array of values or a range, not {other}"),
        };
        ensure!(!values.is_empty(), "axis {key} has no values");
        out.push((key, values));
    }
    Ok(())
}

/// An integer range, Rust's syntax: `A..=B` (inclusive) or `A..B`.
fn range(s: &str) -> Option<Vec<toml::Value>> {
    let (a, b, inclusive) = match s.split_once("..=") {
        Some((a, b)) => (a, b, true),
        None => {
            let (a, b) = s.split_once("..")?;
            (a, b, false)
        }
    };
    let a: i64 = a.trim().parse().ok()?;
    let b: i64 = b.trim().parse().ok()?;
    let end = if inclusive { b.checked_add(1)? } else { b };
    (a < end && end - a <= 100_000).then(|| (a..end).map(toml::Value::Integer).collect())
}

/// Deep merge: tables merge key by key, anything else replaces.
fn merge(into: &mut toml::Table, from: &toml::Table) {
    for (k, v) in from {
        match (into.get_mut(k), v) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) => merge(a, b),
            _ => {
                into.insert(k.clone(), v.clone());
            }
        }
    }
}

fn set_dotted(t: &mut toml::Table, key: &str, value: toml::Value) {
    match key.split_once('.') {
        Some((head, rest)) => {
            let sub = t
                .entry(head)
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if !sub.is_table() {
                *sub = toml::Value::Table(toml::Table::new());
            }
            if let toml::Value::Table(sub) = sub {
                set_dotted(sub, rest, value);
            }
        }
        None => {
            t.insert(key.to_string(), value);
        }
    }
}

/// One run from its merged table: the environment's unused settings dropped, the inputs of its
/// model attached, the id from the configuration as written.
fn make_run(
    table: &toml::Table,
    picks: &[(&str, &toml::Value)],
    inputs: &BTreeMap<ModelKind, Inputs>,
) -> Result<Run> {
    let mut cfg: TrainConfig = table
        .clone()
        .try_into()
        .context("not a valid run configuration")?;
    ensure!(cfg.steps > 0, "steps must be positive (set it in [base])");
    cfg.td3.validate()?;
    let defaults = TrainConfig::new(cfg.model);
    let input = inputs.get(&cfg.model).with_context(|| {
        format!(
            "no [inputs.{}] (its validation set, and its pool for --env scenarios)",
            cfg.model.name()
        )
    })?;
    let unused =
        |key: &str| cfg.env == EnvKind::Baseline && ["cr_dist", "obstacles"].contains(&key);
    let labels = picks
        .iter()
        .map(|(k, v)| match v {
            _ if unused(k) => "-".to_string(),
            toml::Value::String(s) => s.clone(),
            other => other.to_string(),
        })
        .collect();
    match cfg.env {
        EnvKind::Scenarios => {
            CrDistribution::parse(&cfg.cr_dist)?;
            ObstacleRatio::parse(&cfg.obstacles)?;
            let (pool, _) = input.pool.as_ref().with_context(|| {
                format!(
                    "--env scenarios needs a pool: [inputs.{}] pool = …",
                    cfg.model.name()
                )
            })?;
            cfg.pool = Some(pool.clone());
        }
        EnvKind::Baseline => {
            cfg.cr_dist = defaults.cr_dist;
            cfg.obstacles = defaults.obstacles;
            cfg.pool = None;
        }
    }
    cfg.validation = input.validation.clone();
    // The id's hash: the configuration with the paths as the study file gives them (relative to
    // it), so that moving a study keeps its ids, and without what resume may change.
    let written = TrainConfig {
        steps: 0,
        qat_from: None,
        pool: cfg.pool.as_ref().and(input.as_written.1.clone()),
        validation: input.as_written.0.clone(),
        ..cfg.clone()
    };
    let hash = crc32fast::hash(toml::to_string(&written)?.as_bytes());
    let slug = |s: &str| -> String {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .take(24)
            .collect()
    };
    let what = match cfg.env {
        EnvKind::Scenarios => format!(
            "{}-{}",
            slug(&cfg.cr_dist),
            slug(&cfg.obstacles.replace('/', "."))
        ),
        EnvKind::Baseline => "baseline".into(),
    };
    Ok(Run {
        id: format!("{}-{what}-s{}-{hash:08x}", cfg.model.name(), cfg.seed),
        config: cfg,
        labels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(dir: &Path, axes: &str) -> Study {
        let file = dir.join("s.toml");
        std::fs::write(
            &file,
            format!(
                "name = \"t\"\n[base]\nmodel = \"point-mass\"\nsteps = 1000\n\
                 [inputs.point-mass]\nvalidation = \"v.val\"\npool = \"p.pool\"\n[axes]\n{axes}"
            ),
        )
        .unwrap();
        Study::load(&file, None).unwrap()
    }

    #[test]
    fn ids_are_stable_when_the_grid_grows() {
        let tmp = tempfile::tempdir().unwrap();
        let small = study(tmp.path(), "seed = [1, 2]\ncr_dist = [\"uniform\"]\n");
        let big = study(
            tmp.path(),
            "seed = \"1..=3\"\ncr_dist = [\"mu0-s0.2\", \"uniform\"]\nobstacles = [\"1/2/4\", \"1/1/1\"]\nenv = [\"scenarios\", \"baseline\"]\n",
        );
        // 2 CR × 2 ratios × 3 seeds scenario runs + 3 baseline runs (one per seed).
        assert_eq!(big.runs.len(), 2 * 2 * 3 + 3);
        for r in &small.runs {
            let same = big.run(&r.id).unwrap();
            assert_eq!(same.config, r.config);
        }
        let ids: std::collections::BTreeSet<_> = big.runs.iter().map(|r| &r.id).collect();
        assert_eq!(ids.len(), big.runs.len());
        assert_eq!(
            small.runs[0].id,
            format!("point-mass-uniform-1.2.4-s1-{}", &small.runs[0].id[28..])
        );
        let baseline = big
            .runs
            .iter()
            .filter(|r| r.config.env == EnvKind::Baseline);
        for r in baseline {
            assert!(
                r.config.pool.is_none() && r.id.contains("-baseline-"),
                "{}",
                r.id
            );
            assert_eq!(
                r.labels[big.axes.iter().position(|a| a == "cr_dist").unwrap()],
                "-"
            );
        }
        // Only what resume may change keeps the id: the step budget.
        let more = Study::load(
            &{
                let t = std::fs::read_to_string(tmp.path().join("s.toml")).unwrap();
                std::fs::write(
                    tmp.path().join("s.toml"),
                    t.replace("steps = 1000", "steps = 5000"),
                )
                .unwrap();
                tmp.path().join("s.toml")
            },
            None,
        )
        .unwrap();
        assert_eq!(more.runs[0].id, big.runs[0].id);
        assert_eq!(more.runs[0].config.steps, 5000);
        let other_lr = study(
            tmp.path(),
            "seed = [1]\ncr_dist = [\"uniform\"]\n[axes.td3]\nlr_actor = [0.001]\n",
        );
        assert_ne!(other_lr.runs[0].id, small.runs[0].id);
        assert_eq!(other_lr.runs[0].config.td3.lr_actor, 0.001);
    }

    #[test]
    fn mistakes_are_named_before_any_run() {
        let tmp = tempfile::tempdir().unwrap();
        let file = tmp.path().join("s.toml");
        let cases = [
            ("[axes]\ncr_dist = [\"mu9\"]\n", "run cr_dist = \"mu9\""),
            ("[axes]\nseeds = [1]\n", "not a valid run configuration"),
            ("[axes]\nseed = \"3..1\"\n", "not a range"),
            ("[axes]\npool = [\"x\"]\n", "[inputs.<model>]"),
            (
                "[[eval]]\nnoise = \"loud\"\nsigma = \"0.1\"\n",
                "noise \"loud\"",
            ),
        ];
        for (extra, want) in cases {
            std::fs::write(
                &file,
                format!(
                    "name = \"t\"\n[base]\nmodel = \"point-mass\"\nsteps = 10\n\
                     [inputs.point-mass]\nvalidation = \"v\"\npool = \"p\"\n{extra}"
                ),
            )
            .unwrap();
            let e = format!("{:#}", Study::load(&file, None).unwrap_err());
            assert!(e.contains(want), "{extra}: {e}");
        }
    }
}
