//! `veer-train study`: the paper's experiment grid as one TOML file (expanded into runs by
//! `grid`), run on one machine ([`local`]) or as a Slurm job array ([`slurm`]), each run by
//! [`runner`], and gathered into tables and figures ([`report`]) with the paper's claims checked
//! ([`claims`]; the statistics are [`crate::stats`]).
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
//! distribution, obstacle ratio, pool or `pool_records`, so a grid over
//! `env = ["scenarios", "baseline"]` and 7 CR distributions holds one baseline run per seed,
//! not seven.
//!
//! # Run ids
//! `<model>-<cr_dist>-<obstacles>[-pool<N>][-curriculum]-s<seed>-<hash>` (`<model>-baseline-s<seed>-<hash>`;
//! `-pool<N>` for a run with `pool_records = N`, the first N records of its pool), where
//! the hash is the CRC-32 of the run's whole configuration as written in the study file, step
//! budget, `qat_from` and `anneal_from` aside (they may change on resume). The id depends on the run's own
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
mod figures;
mod grid;
pub mod local;
mod ranking;
pub mod report;
pub mod runner;
pub mod slurm;
mod table;
mod two_way;

use crate::config::{clean, TrainConfig};
use crate::run_dir::RunDir;
use anyhow::{bail, ensure, Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use veer_host::input::{self, Limit};
use veer_host::model::ModelKind;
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

/// Where a run stands on disk ([`Study::state`]): `plan`'s column, `runs.csv`'s `state`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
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

impl RunStatus {
    /// The word `plan` prints.
    pub fn word(self) -> &'static str {
        match self {
            RunStatus::Missing => "missing",
            RunStatus::Partial { .. } => "partial",
            RunStatus::Trained => "trained",
            RunStatus::Done => "done",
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

impl Study {
    /// Reads and expands a study file; `dir` overrides its `dir`. Every run's configuration is
    /// checked here (keys, CR distribution, obstacle ratio, hyperparameters, inputs), so a
    /// mistake shows before the first training, not hours into a study.
    pub fn load(file: &Path, dir: Option<&Path>) -> Result<Study> {
        let text = input::read_to_string(file, Limit::CONFIG)
            .with_context(|| format!("reading study file {}", file.display()))?;
        Self::parse(&text, file, dir)
    }

    /// [`Study::load`] on the text of the study file `file` (whose directory its relative paths
    /// are relative to; the file itself is not read). The `study_toml` fuzz target's entry.
    pub fn parse(text: &str, file: &Path, dir: Option<&Path>) -> Result<Study> {
        let f: StudyFile = toml::from_str(text)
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
                        validation: local(&here, &i.validation),
                        pool: i.pool.as_ref().map(|p| (local(&here, p), build)),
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
        let (axes, runs) = grid::expand(&file, &f.base, &f.axes, &inputs)?;
        let mut study = Study {
            name: name.clone(),
            file,
            dir,
            axes,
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
    pub fn run_dir(&self, run: &Run) -> RunDir {
        RunDir::new(self.dir.join("runs").join(&run.id))
    }

    /// Where `run` stands on disk.
    pub fn state(&self, run: &Run) -> RunStatus {
        let dir = self.run_dir(run);
        if let Some(o) = read_outcome(&dir) {
            if o.id == run.id && o.steps >= run.config.steps {
                return if self.evaluations_match(&o) {
                    RunStatus::Done
                } else {
                    RunStatus::Trained
                };
            }
        }
        if dir.has_checkpoint() {
            // Validated at its last step: trained through (a budget off the validation grid
            // shows as partial, and resuming it trains nothing more). An unreadable
            // metrics.csv counts as nothing validated.
            let validated = dir.metrics().ok().and_then(|m| m.last().map(|r| r.step));
            match validated.unwrap_or(0) {
                v if v >= run.config.steps => RunStatus::Trained,
                validated => RunStatus::Partial { validated },
            }
        } else {
            RunStatus::Missing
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

    /// The values of the axis `name` that the runs hold, in grid order, without `-` (a run
    /// whose environment does not use it); empty for an axis the study lacks.
    pub fn levels(&self, name: &str) -> Vec<String> {
        let Some(i) = self.axes.iter().position(|a| a == name) else {
            return Vec::new();
        };
        let mut v: Vec<String> = Vec::new();
        for r in &self.runs {
            if r.labels[i] != "-" && !v.contains(&r.labels[i]) {
                v.push(r.labels[i].clone());
            }
        }
        v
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
/// An input path of the study file (relative to the file's directory `here`, or absolute) as the
/// runs use it: relative to the working directory if given relative, so that each run's
/// `config.toml` can say it relative to the run directory (`TrainConfig::to_toml_in`) and the
/// study's directory stays movable with its inputs; absolute if given absolute.
fn local(here: &Path, p: &Path) -> PathBuf {
    let at = clean(&here.join(p));
    if p.is_absolute() {
        return at;
    }
    std::env::current_dir()
        .ok()
        .and_then(|cwd| pathdiff::diff_paths(&at, clean(&cwd)))
        .filter(|r| !r.as_os_str().is_empty())
        .unwrap_or(at)
}

/// `done.json` of a run directory, if it is there, reads and holds ratios a run can have
/// ([`Outcome::check`]); one that does not (edited, damaged) counts as not finished, so the
/// report names the run among the unfinished and `study run` evaluates it again.
pub fn read_outcome(dir: &RunDir) -> Option<Outcome> {
    let o: Outcome = serde_json::from_slice(&dir.read(RunDir::DONE).ok()?).ok()?;
    match o.check() {
        Ok(()) => Some(o),
        Err(why) => {
            eprintln!(
                "warning: {}: {why}; the run counts as not finished (`study run` evaluates it again)",
                dir.file(RunDir::DONE).display()
            );
            None
        }
    }
}

impl Score {
    /// Every ratio in [0, 1] (a `null` per-N ratio allowed), over at least one scenario.
    fn check(&self, what: &str) -> Result<(), String> {
        let ratio = |x: f64| (0.0..=1.0).contains(&x);
        if self.scenarios == 0 {
            return Err(format!("{what}: 0 scenarios"));
        }
        if !ratio(self.success) {
            return Err(format!(
                "{what}: success {} is not a ratio in [0, 1]",
                self.success
            ));
        }
        if let Some(x) = self.success_n.iter().flatten().find(|x| !ratio(**x)) {
            return Err(format!(
                "{what}: a per-N success {x} is not a ratio in [0, 1]"
            ));
        }
        Ok(())
    }
}

impl Outcome {
    /// What a run can have written: ratios in [0, 1] over at least one scenario, finite σ.
    pub fn check(&self) -> Result<(), String> {
        self.final_eval.check("final_eval")?;
        for p in &self.noise {
            if !p.value.is_finite() {
                return Err(format!("noise {}: σ {:?} is not finite", p.kind, p.value));
            }
            p.score.check(&format!("noise {} at {}", p.kind, p.value))?;
        }
        Ok(())
    }
}
