//! [`TrainConfig`]: everything a training run depends on, as `config.toml` holds it, with
//! `veer-train train`'s defaults in one place ([`TrainConfig::new`]).

use crate::td3::Hyperparameters;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use veer_core::preset::RiskProfile;
use veer_host::input::{self, Limit};
use veer_host::model::ModelKind;
use veer_host::scenario::curriculum::CurriculumConfig;

/// The key of a config file that says how its relative paths resolve ([`TrainConfig::read`]).
const PATHS_KEY: &str = "paths";
/// Its one value: relative to the file's own directory.
const PATHS_RELATIVE: &str = "relative to this file";

/// `p` with `.` dropped and `..` applied lexically (no file system access, symlinks kept).
pub(crate) fn clean(p: &Path) -> PathBuf {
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

/// Which training environment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum EnvKind {
    /// The paper's method: short scenarios drawn from a pool by CR distribution × obstacle ratio.
    Scenarios,
    /// The random baseline box (SPEC §7).
    Baseline,
}

/// Everything a run depends on; `config.toml` in the run directory holds exactly this.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Dynamics model.
    pub model: ModelKind,
    /// Risk profile (SPEC §4–6: collision distance, CR, placement) of the episodes, the pool and
    /// the validation set. Absent in configs written before profiles existed, which all ran
    /// under `paper-text`.
    #[serde(with = "veer_host::model::profile_name", default = "paper_text")]
    pub profile: RiskProfile,
    /// Training environment.
    pub env: EnvKind,
    /// CR distribution (`mu1-s0.2`, `uniform`, `bin0.6-0.8`, …; scenarios env only).
    pub cr_dist: String,
    /// Obstacle ratio (`1/2/4`, `1/1/1`, `4/2/1` or `a/b/c`; scenarios env only).
    pub obstacles: String,
    /// Scenario pool (scenarios env only).
    pub pool: Option<PathBuf>,
    /// Train on the first this many records of the pool only (scenarios env only; absent: all).
    /// Record i of a pool is a pure function of (seed, i), so the first n records of a pool are
    /// the pool of that seed and size n: the pool-size ablation from one file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pool_records: Option<u64>,
    /// The model's validation set.
    pub validation: PathBuf,
    /// Environment steps (control periods) to train.
    pub steps: u64,
    /// Seed of the run (TD3 and the environment).
    pub seed: u64,
    /// Validate every this many steps (SPEC §8: 2·10⁴).
    pub validate_every: u64,
    /// Checkpoint at the first episode boundary after every this many steps.
    pub checkpoint_every: u64,
    /// Quantization-aware training from this environment step on (veer's addition, off by
    /// default): the actor then acts, learns and is exported on its int8 weight grid
    /// ([`Td3::set_quantization_aware`]), so `veer-train quantize` reproduces it to the int16
    /// activations' rounding. May be set or moved when resuming, to any step not yet trained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub qat_from: Option<u64>,
    /// Learning-rate annealing from this environment step on (veer's addition, off by default):
    /// both learning rates fall linearly from their values at this step towards 0 at `steps`
    /// ([`TrainConfig::lr_scale`]). Like `qat_from` it may be set or moved when resuming, to any
    /// step not yet trained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub anneal_from: Option<u64>,
    /// An adaptive CR curriculum over the pool (veer's addition beyond the paper, off by
    /// default; scenarios env only): a share `mix` of the episodes follows `cr_dist` ×
    /// `obstacles`, the rest the cells where the agent fails
    /// ([`veer_host::scenario::curriculum`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curriculum: Option<CurriculumConfig>,
    /// TD3's hyperparameters (paper Table hyperparams and SPEC §8).
    pub td3: Hyperparameters,
}

fn paper_text() -> RiskProfile {
    RiskProfile::PaperText
}

impl TrainConfig {
    /// The defaults of `veer-train train` for `model`: the paper's method (mu1-s0.2, 1/2/4),
    /// validation every 2·10⁴ steps (SPEC §8), a checkpoint every 5·10⁴; no pool, no validation
    /// set and no step budget yet (the caller must set them).
    pub fn new(model: ModelKind) -> Self {
        TrainConfig {
            model,
            profile: RiskProfile::default(),
            env: EnvKind::Scenarios,
            cr_dist: "mu1-s0.2".into(),
            obstacles: "1/2/4".into(),
            pool: None,
            pool_records: None,
            validation: PathBuf::new(),
            steps: 0,
            seed: 0,
            validate_every: 20_000,
            checkpoint_every: 50_000,
            qat_from: None,
            anneal_from: None,
            curriculum: None,
            td3: Hyperparameters::default(),
        }
    }

    /// Reads a config file (TOML, as a run's `config.toml`). Relative paths in it are relative
    /// to the working directory, or, in a file that says `paths = "relative to this file"` (every
    /// `config.toml` veer-train writes), to the file's own directory.
    pub fn read(path: &Path) -> Result<Self> {
        let text = input::read_to_string(path, Limit::CONFIG)
            .with_context(|| format!("reading {}", path.display()))?;
        let invalid = || format!("{} is not a valid training config", path.display());
        let mut table: toml::Table = toml::from_str(&text).with_context(invalid)?;
        let relative_to_file = match table.remove(PATHS_KEY) {
            None => false,
            Some(toml::Value::String(s)) if s == PATHS_RELATIVE => true,
            Some(v) => bail!(
                "{}: {PATHS_KEY} = {v}: the one value is \"{PATHS_RELATIVE}\"",
                path.display()
            ),
        };
        let mut cfg: TrainConfig = table.try_into().with_context(invalid)?;
        if relative_to_file {
            let base = path.parent().unwrap_or(Path::new(""));
            cfg.pool = cfg.pool.map(|p| base.join(p));
            cfg.validation = base.join(&cfg.validation);
        }
        Ok(cfg)
    }

    /// The TOML of this config for a file in `dir` (a run's `config.toml`): the pool and
    /// validation paths given relative (to the working directory) are written relative to
    /// `dir`, marked by `paths = "relative to this file"`, so the run directory can be resumed
    /// from anywhere and moved together with its inputs; absolute paths stay absolute.
    pub fn to_toml_in(&self, dir: &Path) -> Result<String> {
        let from_dir = |p: &Path| -> Result<PathBuf> {
            if p.is_absolute() {
                return Ok(p.to_path_buf());
            }
            let (p, d) = (
                clean(&std::path::absolute(p)?),
                clean(&std::path::absolute(dir)?),
            );
            pathdiff::diff_paths(&p, &d)
                .with_context(|| format!("{} has no path relative to {}", p.display(), d.display()))
        };
        let mut cfg = self.clone();
        cfg.pool = cfg.pool.as_deref().map(from_dir).transpose()?;
        cfg.validation = from_dir(&cfg.validation)?;
        let mut table = toml::Table::new();
        table.insert(PATHS_KEY.into(), PATHS_RELATIVE.into());
        table.extend(toml::Table::try_from(&cfg)?);
        Ok(toml::to_string(&table)?)
    }

    /// The learning rates' factor for the updates of environment step `step` (0-based): 1
    /// before `anneal_from`, then (steps − step) / (steps − anneal_from), falling linearly to
    /// 1 / (steps − anneal_from) at the last step.
    pub fn lr_scale(&self, step: u64) -> f64 {
        match self.anneal_from {
            Some(from) if step >= from && self.steps > from => {
                self.steps.saturating_sub(step) as f64 / (self.steps - from) as f64
            }
            _ => 1.0,
        }
    }

    /// This config with the values of `set` in place of its own, key by key (the flags of
    /// `veer-train train`, a study's overrides).
    pub fn with(&self, set: toml::Table) -> Result<Self> {
        let mut table = toml::Table::try_from(self)?;
        table.extend(set);
        Ok(table.try_into()?)
    }
}

/// The first key (dotted, e.g. `td3.hidden_neurons`) whose value differs between two configs, with
/// both values, or `None` if they are equal.
pub(crate) fn difference(a: &TrainConfig, b: &TrainConfig) -> Option<(String, String, String)> {
    fn walk(prefix: &str, a: &toml::Table, b: &toml::Table) -> Option<(String, String, String)> {
        let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
        for k in keys {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match (a.get(k), b.get(k)) {
                (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
                    if let Some(d) = walk(&key, x, y) {
                        return Some(d);
                    }
                }
                (x, y) if x != y => {
                    let show =
                        |v: Option<&toml::Value>| v.map_or("(absent)".into(), |v| v.to_string());
                    return Some((key, show(x), show(y)));
                }
                _ => {}
            }
        }
        None
    }
    let table = |c: &TrainConfig| toml::Table::try_from(c).unwrap_or_default();
    walk("", &table(a), &table(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_annealing_falls_linearly_to_the_budget() {
        let mut c = TrainConfig::new(ModelKind::PointMass);
        c.steps = 100;
        assert_eq!(c.lr_scale(99), 1.0);
        c.anneal_from = Some(60);
        assert_eq!(
            (c.lr_scale(0), c.lr_scale(59), c.lr_scale(60)),
            (1.0, 1.0, 1.0)
        );
        assert_eq!((c.lr_scale(80), c.lr_scale(99)), (0.5, 1.0 / 40.0));
        assert_eq!(c.lr_scale(100), 0.0);
    }
}
