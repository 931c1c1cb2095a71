//! Running a study's runs: the shared inputs ([`prepare`]), one run to the end ([`execute`],
//! what a Slurm task does) and many at a time on one machine ([`run_all`]).
//!
//! A run is trained by [`train`](crate::train::train) in its directory, resumed from its
//! checkpoint when one is there, then its final actor is evaluated and `done.json` written
//! atomically, last: a run without `done.json` is unfinished whatever else its directory holds.
//! Training is deterministic, so a run gives the same bits alone, beside others or resumed.

use super::{NoisePoint, Outcome, Run, RunState, Score, Study};
use crate::run_dir::RunDir;
use crate::train::{train, Show};
use anyhow::{Context, Result};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;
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
    if state == RunState::Done {
        return Ok(Ended::Finished);
    }
    if state != RunState::Trained {
        let run_dir = RunDir::new(&dir);
        run_dir.create()?;
        let resume = run_dir.has_checkpoint();
        let r = train(&run.config, &run_dir, resume, stop, show, threads)
            .with_context(|| format!("run {}", run.id))?;
        if r.interrupted {
            return Ok(Ended::Interrupted);
        }
    }
    let outcome = evaluate(study, run).with_context(|| format!("run {}", run.id))?;
    let json = serde_json::to_vec_pretty(&outcome)?;
    veer_host::output::write_atomically(&dir.join("done.json"), |w| {
        std::io::Write::write_all(w, &json)
    })
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(Ended::Finished)
}

/// The final actor (`actor.veer`) on the validation set: noiseless (the evaluator of training's
/// validation, [`veer_sim::batch::evaluate`]), then every noise sweep.
fn evaluate(study: &Study, run: &Run) -> Result<Outcome> {
    let dir = study.run_dir(run);
    let actor = ActorFile::read(&dir.join("actor.veer"))?;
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

/// What [`run_all`] did.
#[derive(Debug, Default)]
pub struct RunAll {
    /// Runs finished by this call.
    pub finished: Vec<String>,
    /// Runs stopped on request (they resume next time).
    pub interrupted: Vec<String>,
    /// Runs that failed, with the error.
    pub failed: Vec<(String, String)>,
}

/// Runs every unfinished run of `runs`, `jobs` at a time (one thread each), until all are done
/// or `stop` is set (the running ones then checkpoint). A failing run does not stop the others.
/// `progress` draws one bar over the whole study: runs done, steps/s, ETA; when standard error
/// is not a terminal (a batch log, `nohup`), it prints a line per finished run and the bar's
/// text once a minute instead.
pub fn run_all(
    study: &Study,
    runs: &[&Run],
    jobs: usize,
    stop: &AtomicBool,
    progress: bool,
) -> Result<RunAll> {
    let todo: Vec<&Run> = runs
        .iter()
        .copied()
        .filter(|r| study.state(r) != RunState::Done)
        .collect();
    let total_steps: u64 = runs.iter().map(|r| r.config.steps).sum();
    let done_steps: u64 = runs
        .iter()
        .filter(|r| study.state(r) == RunState::Done)
        .map(|r| r.config.steps)
        .sum();
    let counters: Vec<AtomicU64> = todo
        .iter()
        .map(|r| {
            AtomicU64::new(match study.state(r) {
                RunState::Partial { validated } => validated,
                RunState::Trained => r.config.steps,
                _ => 0,
            })
        })
        .collect();
    let start_steps: u64 = counters.iter().map(|c| c.load(Ordering::Relaxed)).sum();
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(runs.len() - todo.len());
    let result = Mutex::new(RunAll::default());
    let bar = if progress {
        let b = indicatif::ProgressBar::new(total_steps);
        b.set_style(indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} steps · {msg}",
        )?);
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    // A line (to stdout, so it lands in the log) only where the bar cannot show; a closed stdout
    // just drops it.
    let lines = progress && !std::io::IsTerminal::is_terminal(&std::io::stderr());
    let line = |args: std::fmt::Arguments<'_>| {
        if lines {
            let _ = veer_host::output::stdout(format_args!("{args}\n"));
        }
    };
    let t0 = Instant::now();
    let all_done = AtomicBool::new(false);
    std::thread::scope(|s| {
        let workers: Vec<_> = (0..jobs.max(1).min(todo.len().max(1)))
            .map(|_| {
                s.spawn(|| loop {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(run) = todo.get(i) else { break };
                    let outcome = execute(study, run, stop, Show::Steps(&counters[i]), 1);
                    counters[i].store(run.config.steps, Ordering::Relaxed);
                    let mut r = result.lock().unwrap_or_else(|e| e.into_inner());
                    match outcome {
                        Ok(Ended::Finished) => {
                            let k = finished.fetch_add(1, Ordering::SeqCst) + 1;
                            let success = super::read_outcome(&study.run_dir(run))
                                .map_or(f64::NAN, |o| o.final_eval.success);
                            line(format_args!(
                                "run {} finished ({k}/{}): final validation success {success:.4}",
                                run.id,
                                runs.len()
                            ));
                            r.finished.push(run.id.clone());
                        }
                        Ok(Ended::Interrupted) => r.interrupted.push(run.id.clone()),
                        Err(e) => r.failed.push((run.id.clone(), format!("{e:#}"))),
                    }
                })
            })
            .collect();
        s.spawn(|| {
            let mut last_line = Instant::now();
            while !all_done.load(Ordering::SeqCst) {
                let now: u64 = counters.iter().map(|c| c.load(Ordering::Relaxed)).sum();
                let secs = t0.elapsed().as_secs_f64().max(1e-3);
                let rate = (now - start_steps) as f64 / secs;
                let left = total_steps.saturating_sub(done_steps + now);
                let eta = if rate > 0.0 {
                    format!(
                        "ETA {}",
                        indicatif::HumanDuration(std::time::Duration::from_secs_f64(
                            left as f64 / rate
                        ))
                    )
                } else {
                    "ETA –".into()
                };
                let msg = format!(
                    "runs {}/{} · {rate:.0} steps/s · {eta}",
                    finished.load(Ordering::SeqCst),
                    runs.len()
                );
                if last_line.elapsed().as_secs() >= 60 {
                    line(format_args!(
                        "{}/{total_steps} steps · {msg}",
                        done_steps + now
                    ));
                    last_line = Instant::now();
                }
                bar.set_position(done_steps + now);
                bar.set_message(msg);
                std::thread::sleep(std::time::Duration::from_millis(250));
            }
        });
        for w in workers {
            let _ = w.join();
        }
        all_done.store(true, Ordering::SeqCst);
    });
    bar.finish_and_clear();
    let mut r = result.into_inner().unwrap_or_else(|e| e.into_inner());
    // Not started before the stop: interrupted too (nothing of theirs was written).
    for run in todo.iter().skip(next.load(Ordering::SeqCst)) {
        if stop.load(Ordering::SeqCst) {
            r.interrupted.push(run.id.clone());
        }
    }
    Ok(r)
}
