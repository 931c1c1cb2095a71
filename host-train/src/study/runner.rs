//! Running a study's work wherever it runs, locally ([`super::local`]) or as Slurm jobs
//! ([`super::slurm`]): the shared inputs ([`prepare`], `study prepare` and the Slurm prepare
//! job) and one run to the end ([`execute`], each run of `study run` and each Slurm array task).
//!
//! A run is trained by [`train`](crate::train::train) in its directory, resumed from its
//! checkpoint when one is there, then its final actor is evaluated and `done.json` written
//! atomically, last: a run without `done.json` is unfinished whatever else its directory holds.
//! Training is deterministic, so a run gives the same bits alone, beside others or resumed.

use super::{NoisePoint, Outcome, Run, RunStatus, Score, Study};
use crate::run_dir::RunDir;
use crate::train::{train, Show};
use anyhow::{Context, Result};
use std::sync::atomic::AtomicBool;
use veer_host::eval::Summary;
use veer_host::scenario::pool::{build_pool, BuildOptions};
use veer_host::scenario::set::{Expect, ScenarioSet};
use veer_sim::run::{sweep, ActorFile};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// Trained and evaluated (`done.json` written), or it already was.
    Finished,
    /// Stopped on request at an episode boundary, with a checkpoint: run it again to continue.
    Interrupted,
}

/// Builds every missing pool the study names with a size and seed (`veer-train pool build`'s
/// generator; a half-built pool is resumed), and checks every input is there. Returns the pools
/// built.
pub fn prepare(study: &Study, progress: bool) -> Result<Vec<std::path::PathBuf>> {
    let mut built = Vec::new();
    for (model, inputs) in &study.inputs {
        let used = |scenarios: bool| {
            study.runs.iter().any(|r| {
                r.config.model == *model
                    && (!scenarios || r.config.env == crate::config::EnvKind::Scenarios)
            })
        };
        if !used(false) {
            continue;
        }
        anyhow::ensure!(
            inputs.validation.is_file(),
            "{}: validation set {} of {} is missing (build it with `veer-train validation build`)",
            study.file.display(),
            inputs.validation.display(),
            model.name()
        );
        let Some((pool, build)) = &inputs.pool else {
            continue;
        };
        if !used(true) {
            continue;
        }
        match build {
            Some((size, seed)) => {
                let profile = study
                    .runs
                    .iter()
                    .find(|r| r.config.model == *model)
                    .map(|r| r.config.profile)
                    .unwrap_or_default();
                let opts = BuildOptions {
                    progress,
                    profile,
                    ..BuildOptions::new(*model, *size, *seed)
                };
                if let Some(parent) = pool.parent() {
                    veer_host::output::create_dir(parent)?;
                }
                let r = build_pool(pool, &opts)
                    .with_context(|| format!("building pool {}", pool.display()))?;
                if r.written > 0 {
                    built.push(pool.clone());
                }
            }
            None => anyhow::ensure!(
                pool.is_file(),
                "{}: pool {} of {} is missing and the study gives no pool_size/pool_seed to build it",
                study.file.display(),
                pool.display(),
                model.name()
            ),
        }
    }
    Ok(built)
}

/// Trains `run` to its budget (resuming its checkpoint), evaluates its final actor and writes
/// `done.json`; a run already done is left as it is.
pub fn execute(
    study: &Study,
    run: &Run,
    stop: &AtomicBool,
    show: Show<'_>,
    threads: usize,
) -> Result<Ended> {
    let dir = study.run_dir(run);
    let state = study.state(run);
    if state == RunStatus::Done {
        return Ok(Ended::Finished);
    }
    if state != RunStatus::Trained {
        dir.create()?;
        let r = train(&run.config, &dir, dir.has_checkpoint(), stop, show, threads)
            .with_context(|| format!("run {}", run.id))?;
        if r.interrupted {
            return Ok(Ended::Interrupted);
        }
    }
    let outcome = evaluate(study, run).with_context(|| format!("run {}", run.id))?;
    let json = serde_json::to_vec_pretty(&outcome)?;
    dir.write(RunDir::DONE, &json)?;
    Ok(Ended::Finished)
}

/// The final actor (`actor.veer`) on the validation set: noiseless (the evaluator of training's
/// validation, [`veer_sim::batch::evaluate`]), then every noise sweep.
fn evaluate(study: &Study, run: &Run) -> Result<Outcome> {
    let dir = study.run_dir(run);
    let actor = ActorFile::read(&dir.file(RunDir::ACTOR))?;
    let (model, rules) = (run.config.model, run.config.profile.into());
    let set = ScenarioSet::open(&run.config.validation, Expect::validation(model), rules)?;
    let score = |s: &Summary| Score {
        scenarios: s.overall.count as u64,
        success: s.overall.ratio(),
        success_n: std::array::from_fn(|i| (s.per_n[i].count > 0).then(|| s.per_n[i].ratio())),
    };
    let plain = veer_sim::run::evaluate(&actor, &set)?;
    let mut noise = Vec::new();
    for n in &study.noise {
        for p in sweep(&actor, &set, &[n.kind], &n.values, n.seed, |_| {})? {
            noise.push(NoisePoint {
                kind: n.kind.name().to_string(),
                value: p.value,
                score: score(&p.summary),
            });
        }
    }
    Ok(Outcome {
        id: run.id.clone(),
        steps: run.config.steps,
        final_eval: score(&plain),
        noise,
    })
}
