//! `veer-train train` and `curves`.

use super::args::{stop_flag, Stopped};
use crate::config::{EnvKind, TrainConfig};
use crate::run_dir::RunDir;
use crate::train::Show;
use anyhow::{bail, Context, Result};
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;
use veer_host::model::{parse_profile, ModelKind};
use veer_host::outln;
use veer_host::scenario::curriculum::CurriculumConfig;

#[derive(Args, Debug)]
pub struct CurvesArgs {
    /// Run directories (each with metrics.csv); LABEL=DIR names a curve.
    #[arg(required = true)]
    runs: Vec<String>,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args, Debug)]
pub struct TrainArgs {
    /// A TOML config (as written to DIR/config.toml); flags given as well override its values.
    #[arg(long)]
    config: Option<PathBuf>,
    // The config's values given as flags: each one given replaces the value of the config
    // (`--config`, the run's own when resuming, or `TrainConfig::new`).
    #[command(flatten)]
    set: TrainFlags,
    /// Run directory: config.toml, metrics.csv, learning_curve.png, checkpoint.bin, actor.veer.
    #[arg(long, required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// Continue the run in this directory from its checkpoint: an interrupted run resumes
    /// bit-identically; --steps may grow, and a run that had ended on its step budget then
    /// replays its last, cut episode (deterministic, not bit-identical to one longer run).
    #[arg(long, conflicts_with = "out")]
    resume: Option<PathBuf>,
    /// Threads of the TD3 update: 1, or 2 (the twin critics in parallel, ≈ 1.4× the steps/s on
    /// two cores; the same bits, so a run may resume with either).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// The [`TrainConfig`] keys `train` takes as flags, under the same names (`--cr-dist` is
/// `cr_dist`). Their defaults are `TrainConfig::new`'s, and the help shows them from there
/// ([`default_of`]), so help and behaviour cannot disagree.
#[derive(Args, Debug, Serialize)]
struct TrainFlags {
    /// Dynamics model.
    #[arg(long, value_enum)]
    model: Option<ModelKind>,
    #[arg(long, value_parser = profile_name, help = default_of(
        "Risk profile of the episodes, pool and validation set: authors or paper-text", "profile"))]
    profile: Option<String>,
    #[arg(long, value_enum, help = default_of(
        "Training environment: CR scenarios (the paper's method) or the random baseline box", "env"))]
    env: Option<EnvKind>,
    #[arg(long, help = default_of(
        "CR distribution: mu0-s0.2 … mu1-s0.2, uniform, bin0-0.2 … bin0.8-1, custom:…, file:PATH",
        "cr_dist"))]
    cr_dist: Option<String>,
    #[arg(long, help = default_of("Obstacle ratio 1/2/4, 1/1/1, 4/2/1 or a/b/c", "obstacles"))]
    obstacles: Option<String>,
    /// Scenario pool of the model (`veer-train pool build`); needed by --env scenarios.
    #[arg(long)]
    pool: Option<PathBuf>,
    /// Train on the first N records of the pool only (the pool of its seed and size N).
    #[arg(long, value_name = "N")]
    pool_records: Option<u64>,
    /// Validation set of the model (`veer-train validation build`).
    #[arg(long)]
    validation: Option<PathBuf>,
    /// Environment steps (control periods) to train.
    #[arg(long)]
    steps: Option<u64>,
    #[arg(long, help = default_of("Seed of TD3 and of the environment", "seed"))]
    seed: Option<u64>,
    #[arg(long, help = default_of("Validate every this many steps (SPEC §8)", "validate_every"))]
    validate_every: Option<u64>,
    #[arg(long, help = default_of(
        "Checkpoint every this many steps, at the next episode boundary", "checkpoint_every"))]
    checkpoint_every: Option<u64>,
    /// Quantization-aware training from this step on: the actor acts, learns and is exported on
    /// its int8 weight grid (for `quantize`); may be set when resuming a finished run.
    #[arg(long)]
    qat_from: Option<u64>,
    /// Learning-rate annealing from this step on: both rates fall linearly to 0 at --steps; may
    /// be set when resuming a finished run, like --qat-from (docs/training.md).
    #[arg(long, value_name = "STEP")]
    anneal_from: Option<u64>,
    /// An adaptive CR curriculum (beyond the paper): a share MIX of the episodes follows
    /// --cr-dist × --obstacles, the rest the (N_obst, CR bin) cells by their failure rates,
    /// moving averages of step RATE (e.g. 0.5,0.01; docs/training.md). Off by default.
    #[arg(long, value_name = "MIX,RATE", value_parser = curriculum)]
    curriculum: Option<CurriculumConfig>,
}

/// `--curriculum`'s value parser: MIX,RATE, checked.
fn curriculum(s: &str) -> Result<CurriculumConfig, String> {
    let (mix, rate) = s
        .split_once(',')
        .ok_or_else(|| format!("`{s}`: expected MIX,RATE (e.g. 0.5,0.01)"))?;
    let number = |x: &str| {
        x.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{s}`: `{x}` is not a number (expected MIX,RATE)"))
    };
    let c = CurriculumConfig {
        mix: number(mix)?,
        rate: number(rate)?,
    };
    c.validate()?;
    Ok(c)
}

/// `--profile`'s value parser: a known profile, kept by its name (as `config.toml` writes it).
fn profile_name(s: &str) -> Result<String, String> {
    parse_profile(s).map(|p| p.name().to_string())
}

/// `help` with the value `TrainConfig::new` gives `key` (the same for every model).
fn default_of(help: &str, key: &str) -> String {
    let defaults =
        toml::Table::try_from(TrainConfig::new(ModelKind::PointMass)).unwrap_or_default();
    match defaults.get(key) {
        Some(toml::Value::String(s)) => format!("{help} [default: {s}]"),
        Some(v) => format!("{help} [default: {v}]"),
        None => help.to_string(),
    }
}

pub(super) fn train(a: TrainArgs) -> Result<()> {
    let resume = a.resume.is_some();
    let dir = RunDir::new(
        a.resume
            .clone()
            .or(a.out.clone())
            .context("--out or --resume is required")?,
    );
    let base = if let Some(path) = a.config.as_ref() {
        TrainConfig::read(path)?
    } else if resume {
        dir.config()?
    } else {
        TrainConfig::new(a.set.model.context("--model is required (or --config)")?)
    };
    // The one merge: the flags given replace the config's values, key by key.
    let cfg = base.with(toml::Table::try_from(&a.set)?)?;
    if cfg.validation.as_os_str().is_empty() {
        bail!("--validation FILE is required (build one with `veer-train validation build`)");
    }
    if cfg.steps == 0 {
        bail!("--steps must be positive");
    }
    // A resumed run's inputs come from its config.toml: say so if one is gone.
    if resume && a.config.is_none() {
        for (what, path) in [
            ("validation set", Some(&cfg.validation)),
            ("pool", cfg.pool.as_ref()),
        ] {
            if let Some(p) = path.filter(|p| !p.exists()) {
                bail!(
                    "{what} {}: no such file (named by {}, whose relative paths are relative to the run directory, or by the flags)",
                    p.display(),
                    dir.file(RunDir::CONFIG).display()
                );
            }
        }
    }
    let stop = stop_flag("interrupt: finishing the current episode and writing a checkpoint …")?;
    let show = if a.quiet { Show::Quiet } else { Show::Bar };
    let r = crate::train::train(&cfg, &dir, resume, &stop, show, a.threads)?;
    match &r.last {
        Some(m) => outln!(
            "{} steps, {} episodes, {:.0} steps/s; last validation success {:.4} (N=1 {:.3}, N=2 {:.3}, N=3 {:.3})",
            r.steps, r.episodes, r.steps_per_second, m.success, m.success_n[0], m.success_n[1], m.success_n[2]
        ),
        None => outln!("{} steps, {} episodes, {:.0} steps/s; no validation yet", r.steps, r.episodes, r.steps_per_second),
    }
    if r.interrupted {
        return Err(Stopped::new(format!(
            "checkpoint written; resume with `veer-train train --resume {}`",
            dir.path().display()
        ))
        .into());
    }
    outln!("run directory: {}", dir.path().display());
    Ok(())
}

pub(super) fn curves(a: CurvesArgs) -> Result<()> {
    let mut curves = Vec::new();
    for run in &a.runs {
        let (label, dir) = match run.split_once('=') {
            Some((l, d)) => (l.to_string(), PathBuf::from(d)),
            None => (run.clone(), PathBuf::from(run)),
        };
        let run = RunDir::new(dir);
        // The figure must not land on a file of a run it reads (metrics.csv, checkpoint.bin).
        run.refuse_as_output(&a.out)?;
        curves.push((label, run.curve()?));
    }
    veer_host::plot::learning_curves(&a.out, &curves)?;
    veer_host::output::wrote(&a.out, "")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_curriculum_flag_takes_mix_and_rate_and_names_what_is_wrong() {
        let c = curriculum("0.5, 0.01").unwrap();
        assert_eq!((c.mix, c.rate), (0.5, 0.01));
        for (bad, why) in [
            ("0.5", "expected MIX,RATE"),
            ("half,0.01", "`half` is not a number"),
            ("1.5,0.01", "curriculum.mix = 1.5"),
            ("0.5,0", "curriculum.rate = 0"),
        ] {
            let err = curriculum(bad).unwrap_err();
            assert!(err.contains(why), "{bad}: {err}");
        }
    }
}
