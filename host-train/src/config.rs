//! [`TrainConfig`]: everything a training run depends on, as `config.toml` holds it, with
//! `veer-train train`'s defaults in one place ([`TrainConfig::new`]).

use crate::td3::Hyperparameters;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use veer_core::preset::RiskProfile;
use veer_host::input::{self, Limit};
use veer_host::model::ModelKind;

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
            td3: Hyperparameters::default(),
        }
    }

    /// Reads a config file (TOML, as a run's `config.toml`).
    pub fn read(path: &Path) -> Result<Self> {
        let text = input::read_to_string(path, Limit::CONFIG)
            .with_context(|| format!("reading {}", path.display()))?;
        toml::from_str(&text)
            .with_context(|| format!("{} is not a valid training config", path.display()))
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
