//! `veer-train train`: the training loop around [`crate::td3`].
//!
//! One environment step per control period, one TD3 update per step (after warm-up), validation
//! on the model's fixed validation set every `validate_every` steps, `metrics.csv` and a learning
//! curve PNG in the run directory ([`RunDir`]), checkpoints written atomically. Beyond the paper,
//! each off by default: quantization-aware training (`qat_from`), learning-rate annealing
//! (`anneal_from`), and an adaptive CR curriculum (`curriculum`), whose draws replace the
//! sampler's and whose failure rates are part of the loop state.
//!
//! # Determinism and resume
//! Episode e draws its scenario from ChaCha8 stream e of the run's seed (the pool sampler and the
//! baseline box are index-based), and TD3 carries its own RNG, so the whole run is a function of
//! the config. Checkpoints are taken at episode boundaries (every `checkpoint_every` steps, at
//! Ctrl-C and at the end), where the environment's state is just the episode counter: resuming
//! from one continues bit-identically (tested). A run stopped by its step budget mid-episode
//! resumes with that episode started afresh.

mod checkpoint;
mod env;

use self::checkpoint::{Checkpoint, LoopState};
use crate::config::{self, EnvKind, TrainConfig};
#[cfg(feature = "onnx")]
use crate::export::onnx;
use crate::export::ActorParams;
use crate::run_dir::{MetricsRow, RunDir};
use crate::td3::Td3;
use anyhow::{bail, ensure, Result};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;
use veer_core::controller::Controller;
use veer_core::dynamics::Dynamics;
use veer_host::scenario::curriculum::CurriculumPool;
use veer_host::scenario::set::{Expect, ScenarioSet};

/// How a training run shows its progress.
#[derive(Debug, Clone, Copy)]
pub enum Show<'a> {
    /// A progress bar on stderr.
    Bar,
    /// Nothing.
    Quiet,
    /// The step count, stored every 1000 steps (a study's progress view over many runs).
    Steps(&'a AtomicU64),
}

/// Outcome of [`train`].
#[derive(Debug)]
pub struct TrainReport {
    /// Steps done.
    pub steps: u64,
    /// Episodes done.
    pub episodes: u64,
    /// Whether the run stopped early on request (Ctrl-C).
    pub interrupted: bool,
    /// The last validation.
    pub last: Option<MetricsRow>,
    /// Environment steps per second of this invocation (including validation).
    pub steps_per_second: f64,
}

/// Trains per `cfg` in `dir`; with `resume`, continues from its checkpoint. Stops at an episode
/// boundary with a checkpoint when `stop` becomes true. The updates run on `threads` threads (1
/// or 2, [`Td3::set_threads`]): the same bits either way, so a run may resume with another count.
pub fn train(
    cfg: &TrainConfig,
    dir: &RunDir,
    resume: bool,
    stop: &AtomicBool,
    show: Show<'_>,
    threads: usize,
) -> Result<TrainReport> {
    check(cfg)?;
    veer_host::with_model!(cfg.model, cfg.profile, |m| run(
        m, cfg, dir, resume, stop, show, threads
    ))
}

/// The training loop: set up (or resume), then step, update, validate and checkpoint.
fn run<D: Dynamics + Clone + Sync>(
    model: D,
    cfg: &TrainConfig,
    dir: &RunDir,
    resume: bool,
    stop: &AtomicBool,
    show: Show<'_>,
    threads: usize,
) -> Result<TrainReport> {
    let resumed = if resume {
        Some(resume_from(dir, cfg)?)
    } else if dir.has_checkpoint() {
        bail!(
            "{} already holds a run; use --resume to continue it or choose another --out",
            dir.path().display()
        );
    } else {
        None
    };
    let validation = ScenarioSet::open(
        &cfg.validation,
        Expect::validation(cfg.model),
        cfg.profile.into(),
    )?;
    // The environment's streams come from a seed of their own, so that they never coincide with
    // TD3's (seeded with the run seed itself).
    let (mut env, pool) = env::open(model.clone(), cfg, cfg.seed ^ 0x9E37_79B9_7F4A_7C15)?;
    let inputs = checkpoint::Inputs {
        pool: pool.as_ref().map(|p| p.1),
        validation: validation.identity(),
    };
    if let Some(saved) = resumed.as_ref().and_then(|r| r.checkpoint.inputs) {
        same_inputs(dir, cfg, &saved, &inputs)?;
    }
    let resuming = resumed.is_some();
    let (mut td3, mut p) = learner(&model, cfg, resumed, threads)?;
    // Only now, with every input checked, does the run directory get its files: a run that
    // fails to start leaves nothing behind. One process writes it: a second one started on the
    // same directory is refused here, and a fresh run looks again, under the lock, whether
    // another has trained in it meanwhile.
    dir.create()?;
    let _lock = dir.lock()?;
    if !resuming && dir.has_checkpoint() {
        bail!(
            "{} already holds a run (another process trained in it); use --resume to continue it",
            dir.path().display()
        );
    }
    dir.write_config(cfg)?;

    let bar = progress_bar(show, cfg.steps, p.step)?;
    let (start, start_step) = (Instant::now(), p.step);
    let mut next_checkpoint = (p.step / cfg.checkpoint_every + 1) * cfg.checkpoint_every;
    let mut interrupted = false;
    // The curriculum's draws (check() ties it to the scenarios env, so to a pool).
    let curriculum_pool = cfg
        .curriculum
        .and(pool.as_ref())
        .map(|p| CurriculumPool::new(p.0.sampler()));
    let curriculum = cfg.curriculum.zip(curriculum_pool.as_ref());
    if curriculum.is_some() && p.curriculum.is_none() {
        p.curriculum = Some(Default::default());
    }
    'episodes: while p.step < cfg.steps {
        let draw = match (curriculum, &p.curriculum) {
            (Some((c, pool)), Some(rates)) => Some(rates.draw_at(&c, pool, env.seed(), p.episodes)),
            _ => None,
        };
        let first = match draw {
            Some(d) => env.reset_to(d)?,
            None => env.reset(p.episodes)?,
        };
        let mut obs = first.as_slice().to_vec();
        loop {
            td3.set_quantization_aware(cfg.qat_from.is_some_and(|s| p.step >= s));
            td3.set_lr_scale(cfg.lr_scale(p.step));
            let a = td3.explore(&obs);
            let st = env.step(a)?;
            let next = st.observation.as_slice();
            td3.store(&obs, a, st.reward, next, st.terminal);
            // One update per step after the warm-up (SPEC §8), as in Fujimoto's code.
            if td3.warmed_up() {
                for _ in 0..cfg.td3.updates_per_step {
                    if let Some(l) = td3.update() {
                        p.loss_sum[0] += f64::from(l.critic);
                        p.loss_count.0 += 1;
                        if let Some(actor) = l.actor {
                            p.loss_sum[1] += f64::from(actor);
                            p.loss_count.1 += 1;
                        }
                    }
                }
            }
            p.step += 1;
            if p.step % 1000 == 0 {
                bar.set_position(p.step);
                if let Show::Steps(count) = show {
                    count.store(p.step, Ordering::Relaxed);
                }
            }
            if p.step % cfg.validate_every == 0 {
                let row = validate(&model, &td3, &validation, &p)?;
                bar.set_message(format!(
                    "episodes {} · validation success {:.3}",
                    p.episodes, row.success
                ));
                p.metrics.push(row);
                p.loss_sum = [0.0; 2];
                p.loss_count = (0, 0);
                let actor = write_outputs(dir, cfg, &td3, &p)?;
                if is_new_best(cfg, &p.metrics) {
                    dir.write(RunDir::ACTOR_BEST, &actor)?;
                }
            }
            if st.done {
                p.episodes += 1;
                if let (Some((c, pool)), Some(rates), Some(d)) =
                    (curriculum, p.curriculum.as_mut(), draw)
                {
                    rates.observe(&c, d, pool.cells(), st.info.collision);
                }
                break;
            }
            if p.step >= cfg.steps {
                break 'episodes;
            }
            obs = next.to_vec();
        }
        if stop.load(Ordering::SeqCst) {
            interrupted = true;
            checkpoint::save(dir, cfg, &inputs, &td3, &p)?;
            break;
        }
        if p.step >= next_checkpoint {
            checkpoint::save(dir, cfg, &inputs, &td3, &p)?;
            next_checkpoint = (p.step / cfg.checkpoint_every + 1) * cfg.checkpoint_every;
        }
    }
    if !interrupted {
        checkpoint::save(dir, cfg, &inputs, &td3, &p)?;
        write_outputs(dir, cfg, &td3, &p)?;
        // Built without ONNX (`--no-default-features`): the weights file alone.
        #[cfg(feature = "onnx")]
        dir.write(RunDir::ACTOR_ONNX, &onnx::export(&actor_params(cfg, &td3))?)?;
    }
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    Ok(TrainReport {
        steps: p.step,
        episodes: p.episodes,
        interrupted,
        last: p.metrics.last().cloned(),
        steps_per_second: (p.step - start_step) as f64 / secs.max(1e-9),
    })
}

/// The checks on `cfg` that need no file (also a study's, on every run of its grid).
pub(crate) fn check(cfg: &TrainConfig) -> Result<()> {
    ensure!(
        cfg.validate_every > 0 && cfg.checkpoint_every > 0,
        "validate_every and checkpoint_every must be positive"
    );
    cfg.td3.validate()?;
    if let Some(q) = cfg.qat_from.filter(|&q| q >= cfg.steps) {
        bail!(
            "--qat-from {q} is not below --steps {}: quantization-aware training would never start",
            cfg.steps
        );
    }
    if let Some(a) = cfg.anneal_from.filter(|&a| a >= cfg.steps) {
        bail!(
            "--anneal-from {a} is not below --steps {}: the learning rates would never anneal",
            cfg.steps
        );
    }
    if let (EnvKind::Baseline, Some(pool)) = (cfg.env, &cfg.pool) {
        bail!(
            "--pool {} is for --env scenarios: the baseline environment draws its own scenarios in the box",
            pool.display()
        );
    }
    if let (EnvKind::Baseline, Some(n)) = (cfg.env, cfg.pool_records) {
        bail!("--pool-records {n} is for --env scenarios: the baseline environment has no pool");
    }
    if let Some(c) = &cfg.curriculum {
        if cfg.env == EnvKind::Baseline {
            bail!("a curriculum is for --env scenarios: the baseline box has no CR cells to adapt");
        }
        c.validate().map_err(anyhow::Error::msg)?;
    }
    Ok(())
}

/// A resume continues on the scenarios the run was trained and validated on: the same records
/// under the paths in force, or it is refused naming the file.
fn same_inputs(
    dir: &RunDir,
    cfg: &TrainConfig,
    saved: &checkpoint::Inputs,
    now: &checkpoint::Inputs,
) -> Result<()> {
    let differs = |what: &str, path: &std::path::Path, was: String, is: String| {
        anyhow::anyhow!(
            "the run in {} was trained on another {what} than {}: it used {was}, this file holds {is}; resume with the file it was trained on",
            dir.path().display(),
            path.display()
        )
    };
    let show = |i: Option<veer_host::scenario::format::Identity>| {
        i.map_or("no pool (the baseline box)".to_string(), |i| i.to_string())
    };
    if saved.pool != now.pool {
        let path = cfg
            .pool
            .as_deref()
            .unwrap_or(std::path::Path::new("(none)"));
        return Err(differs("pool", path, show(saved.pool), show(now.pool)));
    }
    if saved.validation != now.validation {
        let (was, is) = (saved.validation.to_string(), now.validation.to_string());
        return Err(differs("validation set", &cfg.validation, was, is));
    }
    Ok(())
}

/// A checkpoint to resume from, with the configuration it was trained under.
struct Resumed {
    checkpoint: Checkpoint,
    trained: TrainConfig,
}

/// The checkpoint of `dir`, held to `cfg`: the checkpoint's own configuration (version 2) is the
/// truth, and the one in force (config.toml and the flags) must equal it but for the step
/// budget, --qat-from and --anneal-from (checked against the steps trained in [`learner`]).
fn resume_from(dir: &RunDir, cfg: &TrainConfig) -> Result<Resumed> {
    let saved = dir.config()?;
    let checkpoint = checkpoint::load(dir)?;
    let trained = checkpoint.config.clone().unwrap_or(saved);
    let mut want = TrainConfig {
        steps: cfg.steps,
        qat_from: cfg.qat_from,
        anneal_from: cfg.anneal_from,
        ..trained.clone()
    };
    // The pool and validation set are held by content where the checkpoint records it
    // (`same_inputs`), else by the file they name: the same path spelt from another directory
    // (config.toml's paths are relative to the run directory) is the same input.
    let at = |p: &std::path::Path| std::path::absolute(p).map(|p| config::clean(&p)).ok();
    let same_files = cfg.pool.as_deref().map(at) == want.pool.as_deref().map(at)
        && at(&cfg.validation) == at(&want.validation);
    if checkpoint.inputs.is_some() || same_files {
        want.pool.clone_from(&cfg.pool);
        want.validation.clone_from(&cfg.validation);
    }
    if let Some((key, here, there)) = config::difference(cfg, &want) {
        bail!(
            "the run in {} was trained with {key} = {there}, but {here} is in force ({} or the flags): resume with the configuration it was trained under (only --steps may grow, --qat-from and --anneal-from may move)",
            dir.path().display(),
            dir.file(RunDir::CONFIG).display()
        );
    }
    ensure!(
        *checkpoint.td3.hyperparameters() == cfg.td3,
        "{}: the TD3 state was trained with other hyperparameters than [td3] of {}",
        dir.file(RunDir::CHECKPOINT).display(),
        dir.file(RunDir::CONFIG).display()
    );
    Ok(Resumed {
        checkpoint,
        trained,
    })
}

/// TD3 and the loop state: new, or resumed (checked against the model and `cfg`).
fn learner<D: Dynamics>(
    model: &D,
    cfg: &TrainConfig,
    resumed: Option<Resumed>,
    threads: usize,
) -> Result<(Td3, LoopState)> {
    let obs_dim = veer_core::observation::Observation::len_for(model.preset());
    let (mut td3, p, trained) = match resumed {
        Some(r) => (r.checkpoint.td3, r.checkpoint.state, Some(r.trained)),
        None => (
            Td3::new(obs_dim, cfg.td3.clone(), cfg.seed)?,
            LoopState::default(),
            None,
        ),
    };
    ensure!(
        td3.obs_dim() == obs_dim,
        "checkpoint has observation size {}, the model {obs_dim}",
        td3.obs_dim()
    );
    td3.set_threads(threads)?;
    // A resume must not rewrite the steps already trained: the start of quantization-aware
    // training moves only within steps not yet trained, and so does the annealing's, whose
    // schedule also depends on the budget, which may not move once annealing has begun.
    if let Some(old) = trained {
        let began = |s: Option<u64>| s.is_some_and(|s| s < p.step);
        if old.qat_from != cfg.qat_from {
            ensure!(
                !began(old.qat_from) && !began(cfg.qat_from),
                "--qat-from can only move within steps not yet trained (the checkpoint is at step {})",
                p.step
            );
        }
        if old.anneal_from != cfg.anneal_from || (began(old.anneal_from) && old.steps != cfg.steps)
        {
            ensure!(
                !began(old.anneal_from) && !began(cfg.anneal_from),
                "--anneal-from can only move within steps not yet trained, and --steps not at all once the learning rates anneal (from step {:?}; the checkpoint is at step {})",
                old.anneal_from,
                p.step
            );
        }
    }
    Ok((td3, p))
}

fn progress_bar(show: Show<'_>, steps: u64, at: u64) -> Result<indicatif::ProgressBar> {
    if !matches!(show, Show::Bar) {
        return Ok(indicatif::ProgressBar::hidden());
    }
    let b = indicatif::ProgressBar::new(steps);
    b.set_style(
        veer_host::progress::style(
            "{elapsed_precise} [{bar:30}] {pos}/{len} steps {rate}/s · {msg}",
        )
        .progress_chars("=> "),
    );
    b.set_position(at);
    Ok(b)
}

fn actor_params(cfg: &TrainConfig, td3: &Td3) -> ActorParams {
    ActorParams {
        model: cfg.model.name().to_string(),
        widths: td3.actor_widths(),
        params: td3.actor_params(),
    }
}

/// Whether the last validation of `metrics` beats every earlier one that counts for
/// [`RunDir::ACTOR_BEST`]: those after `qat_from` when the run has one, else all. The
/// validation at step `qat_from` itself does not count: it comes after the last step before
/// quantization-aware training, so its actor is not yet on the grid. Derived from the metrics
/// alone, so a resumed run goes on choosing by the same rule.
fn is_new_best(cfg: &TrainConfig, metrics: &[MetricsRow]) -> bool {
    let after = cfg.qat_from.unwrap_or(0);
    let Some((last, earlier)) = metrics.split_last() else {
        return false;
    };
    last.step > after
        && earlier
            .iter()
            .filter(|r| r.step > after)
            .all(|r| last.success > r.success)
}

/// The validation of the current actor: a row of `metrics.csv`.
fn validate<D: Dynamics + Clone + Sync>(
    model: &D,
    td3: &Td3,
    validation: &ScenarioSet,
    p: &LoopState,
) -> Result<MetricsRow> {
    let controller = Controller::new(td3, model.clone())?;
    let s = veer_sim::batch::evaluate(
        &controller,
        validation.records(),
        validation.scenarios(),
        validation.cells(),
    )?;
    let mean = |sum: f64, n: u64| if n == 0 { f64::NAN } else { sum / n as f64 };
    Ok(MetricsRow {
        step: p.step,
        episodes: p.episodes,
        success: s.overall.ratio(),
        success_n: [s.per_n[0].ratio(), s.per_n[1].ratio(), s.per_n[2].ratio()],
        success_cr: std::array::from_fn(|b| s.per_bin[b].ratio()),
        critic_loss: mean(p.loss_sum[0], p.loss_count.0),
        actor_loss: mean(p.loss_sum[1], p.loss_count.1),
    })
}

/// metrics.csv, the learning curve and the latest actor, each written atomically; returns the
/// actor's bytes (for `actor-best.veer`).
fn write_outputs(dir: &RunDir, cfg: &TrainConfig, td3: &Td3, p: &LoopState) -> Result<Vec<u8>> {
    dir.write_metrics(&p.metrics)?;
    if !p.metrics.is_empty() {
        let label = match cfg.env {
            EnvKind::Scenarios => format!("{} {} {}", cfg.model.name(), cfg.cr_dist, cfg.obstacles),
            EnvKind::Baseline => format!("{} baseline box", cfg.model.name()),
        };
        let points = p.metrics.iter().map(|r| (r.step, r.success)).collect();
        veer_host::plot::learning_curves(&dir.file(RunDir::CURVE), &[(label, points)])?;
    }
    let actor = actor_params(cfg, td3).to_weights_file()?;
    dir.write(RunDir::ACTOR, &actor)?;
    Ok(actor)
}

#[cfg(test)]
mod tests {
    use super::*;
    use veer_host::model::ModelKind;

    /// Validations every 250 steps with these successes.
    fn rows(success: &[f64]) -> Vec<MetricsRow> {
        success
            .iter()
            .zip(1..)
            .map(|(&success, i)| MetricsRow {
                step: 250 * i,
                episodes: 0,
                success,
                success_n: [success; 3],
                success_cr: [success; 5],
                critic_loss: 0.0,
                actor_loss: 0.0,
            })
            .collect()
    }

    #[test]
    fn the_validation_at_the_qat_start_is_not_a_best_actor() {
        let mut cfg = TrainConfig::new(ModelKind::PointMass);
        cfg.qat_from = Some(500);
        let m = rows(&[0.9, 0.95, 0.5, 0.6, 0.6]);
        // Step by step: 250 and 500 (0.95, the last actor before QAT) are not candidates, 750 is
        // the first, 1000 beats it, 1250 only equals 1000.
        let best: Vec<bool> = (1..=m.len()).map(|k| is_new_best(&cfg, &m[..k])).collect();
        assert_eq!(best, [false, false, true, true, false]);
        // Without QAT every validation counts.
        cfg.qat_from = None;
        let best: Vec<bool> = (1..=m.len()).map(|k| is_new_best(&cfg, &m[..k])).collect();
        assert_eq!(best, [true, true, false, false, false]);
    }
}
