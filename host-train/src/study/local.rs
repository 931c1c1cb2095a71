//! The local scheduler: a study's runs many at a time on one machine ([`run_all`]), each run by
//! [`runner::execute`] (what a Slurm task runs too).

use super::runner::{self, Ended};
use super::{Run, RunStatus, Study};
use crate::train::Show;
use anyhow::Result;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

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
        .filter(|r| study.state(r) != RunStatus::Done)
        .collect();
    let total_steps: u64 = runs.iter().map(|r| r.config.steps).sum();
    let done_steps: u64 = runs
        .iter()
        .filter(|r| study.state(r) == RunStatus::Done)
        .map(|r| r.config.steps)
        .sum();
    let counters: Vec<AtomicU64> = todo
        .iter()
        .map(|r| {
            AtomicU64::new(match study.state(r) {
                RunStatus::Partial { validated } => validated,
                RunStatus::Trained => r.config.steps,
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
                    let outcome = runner::execute(study, run, stop, Show::Steps(&counters[i]), 1);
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
