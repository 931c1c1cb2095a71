//! A study file's grid as runs: the axes flattened to dotted keys with their values (an array or
//! an integer range), every combination merged over `[base]` and train's defaults, each checked
//! as a run configuration, its environment's unused settings dropped, its model's inputs
//! attached, and its id made (the module docs of [`super`]).

use super::{Inputs, Run};
use crate::config::{EnvKind, TrainConfig};
use anyhow::{bail, ensure, Context, Result};
use std::collections::BTreeMap;
use std::path::Path;
use veer_host::model::ModelKind;
use veer_host::scenario::sampler::{CrDistribution, ObstacleRatio};

/// The keys a study sets through `[inputs]`, never through `[base]` or `[axes]`.
const INPUT_KEYS: [&str; 2] = ["pool", "validation"];

/// The run settings the random box does not use, dropped from its runs.
const BOX_UNUSED: [&str; 3] = ["cr_dist", "obstacles", "pool_records"];

/// The grid of study `file` (named in the messages) from its `[base]` and `[axes]`: the axes as
/// dotted keys, in the order the runs vary over them, and one run per distinct configuration, in
/// grid order (the last axis varies fastest).
pub(super) fn expand(
    file: &Path,
    base: &toml::Table,
    grid: &toml::Table,
    inputs: &BTreeMap<ModelKind, Inputs>,
) -> Result<(Vec<String>, Vec<Run>)> {
    for key in INPUT_KEYS {
        ensure!(
            !base.contains_key(key) && !grid.contains_key(key),
            "{}: `{key}` is set per model in [inputs.<model>], not in [base] or [axes]",
            file.display()
        );
    }
    let mut axes = Vec::new();
    flatten_axes("", grid, &mut axes).with_context(|| format!("{}", file.display()))?;
    let mut runs: Vec<Run> = Vec::new();
    // Checked: axes of 10⁵ values each multiply past usize.
    let total = axes
        .iter()
        .try_fold(1usize, |n, (_, v)| n.checked_mul(v.len()))
        .filter(|&n| n <= 100_000);
    let Some(total) = total else {
        bail!("{}: the grid has more than 100000 runs", file.display());
    };
    for i in 0..total {
        // Train's defaults (paths empty until the model's inputs are attached).
        let mut table = toml::Table::try_from(TrainConfig::new(ModelKind::PointMass))?;
        merge(&mut table, base);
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
        let run = make_run(&table, &picks, inputs)
            .with_context(|| format!("{}: run {}", file.display(), describe(&picks)))?;
        if !runs.iter().any(|r| r.id == run.id) {
            runs.push(run);
        }
    }
    Ok((axes.into_iter().map(|(k, _)| k).collect(), runs))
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
            toml::Value::String(s) if s.contains("..") => {
                range(s).map_err(|why| anyhow::anyhow!("axis {key}: {s:?} {why}"))?
            }
            other => bail!("axis {key} must be an array of values or a range, not {other}"),
        };
        ensure!(!values.is_empty(), "axis {key} has no values");
        out.push((key, values));
    }
    Ok(())
}

/// The most values a range axis may hold (a grid beyond it is refused anyway).
const MAX_RANGE: i64 = 100_000;

/// An integer range, Rust's syntax: `A..=B` (inclusive) or `A..B`; the error says what is wrong
/// with it.
fn range(s: &str) -> Result<Vec<toml::Value>, String> {
    let syntax = || "is not a range A..=B or A..B of integers".to_string();
    let (a, b, inclusive) = match s.split_once("..=") {
        Some((a, b)) => (a, b, true),
        None => s
            .split_once("..")
            .map(|(a, b)| (a, b, false))
            .ok_or_else(syntax)?,
    };
    let a: i64 = a.trim().parse().map_err(|_| syntax())?;
    let b: i64 = b.trim().parse().map_err(|_| syntax())?;
    let end = if inclusive {
        b.checked_add(1).ok_or_else(syntax)?
    } else {
        b
    };
    if a >= end {
        return Err("is an empty range".into());
    }
    match end.checked_sub(a) {
        Some(n) if n <= MAX_RANGE => Ok((a..end).map(toml::Value::Integer).collect()),
        _ => Err(format!("holds more than {MAX_RANGE} values")),
    }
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
    let unused = |key: &str| cfg.env == EnvKind::Baseline && BOX_UNUSED.contains(&key);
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
            cfg.pool_records = None;
        }
    }
    cfg.validation = input.validation.clone();
    // What `train` would refuse (validate_every = 0, --qat-from past --steps) is refused now,
    // not when every run of the grid fails.
    crate::train::check(&cfg)?;
    // The id's hash: the configuration with the paths as the study file gives them (relative to
    // it), so that moving a study keeps its ids, and without what resume may change.
    let written = TrainConfig {
        steps: 0,
        qat_from: None,
        anneal_from: None,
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
            "{}-{}{}{}",
            slug(&cfg.cr_dist),
            slug(&cfg.obstacles.replace('/', ".")),
            cfg.pool_records
                .map_or(String::new(), |n| format!("-pool{n}")),
            if cfg.curriculum.is_some() {
                "-curriculum"
            } else {
                ""
            }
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
    use super::super::Study;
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

    /// Found while writing the `study_toml` fuzz target: a product of axis lengths past usize
    /// (five axes of 10⁵ values) overflowed (a panic in debug builds) instead of being refused.
    #[test]
    fn grids_too_large_to_count_are_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let file = tmp.path().join("s.toml");
        let load = |axes: &str| {
            let text = format!(
                "name = \"t\"\n[base]\nmodel = \"point-mass\"\nsteps = 1000\n\
                 [inputs.point-mass]\nvalidation = \"v.val\"\npool = \"p.pool\"\n[axes]\n{axes}"
            );
            format!("{:#}", Study::parse(&text, &file, None).unwrap_err())
        };
        let huge = (0..5)
            .map(|k| {
                format!(
                    "{} = \"1..=100000\"\n",
                    [
                        "seed",
                        "steps",
                        "validate_every",
                        "checkpoint_every",
                        "td3.warmup_steps"
                    ][k]
                )
            })
            .collect::<String>();
        assert!(
            load(&huge).contains("more than 100000 runs"),
            "{}",
            load(&huge)
        );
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
            ("[axes]\nseed = \"3..1\"\n", "is an empty range"),
            ("[axes]\nseed = \"1..x\"\n", "not a range"),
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
