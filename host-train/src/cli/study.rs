//! `veer-train study`: the subcommands over [`crate::study`], their arguments and what each
//! prints.

use super::args::{stop_flag, Stopped};
use crate::study::runner::{self, Ended};
use crate::study::slurm::{self, INTERRUPTED_EXIT};
use crate::study::{local, read_outcome, report, RunStatus, Study};
use crate::train::Show;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use veer_host::cli::check_workers;
use veer_host::{out, outln};

/// `veer-train study …`.
#[derive(Subcommand, Debug)]
pub enum StudyCmd {
    /// List the runs, their ids, budgets and state, and estimate the core-hours left.
    Plan(Plan),
    /// Build the shared inputs the study names (pools) if they are missing.
    Prepare(Common),
    /// Run the missing and partial runs here, N at a time; Ctrl-C stops cleanly, rerun continues.
    Run(RunArgs),
    /// Run one run of the study to its end (a Slurm array task); exit 3 if stopped by a signal.
    Task(Task),
    /// Write (and with --submit, submit) a Slurm job array of the unfinished runs.
    Slurm(Slurm),
    /// Gather every finished run into report/: tables, learning curves, boxplots, noise curves.
    Report(Common),
}

/// The study file and where its runs live.
#[derive(Args, Debug)]
pub struct Common {
    /// The study file (TOML; `studies/` has examples).
    file: PathBuf,
    /// Study directory [default: the file's `dir`].
    #[arg(long)]
    dir: Option<PathBuf>,
}

impl Common {
    fn load(&self) -> Result<Study> {
        Study::load(&self.file, self.dir.as_deref())
    }
}

/// `study plan`.
#[derive(Args, Debug)]
pub struct Plan {
    #[command(flatten)]
    common: Common,
    /// Skip the short training bench behind the core-hour estimate.
    #[arg(long)]
    no_bench: bool,
}

/// `study run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    common: Common,
    /// Runs at a time, one core each [default: the cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// Only the runs whose AXIS label is one of the values, e.g. `--only seed=1` (a first pass
    /// over every configuration) or `--only cr_dist=mu1-s0.2,uniform`; repeat for several axes
    /// (all must match).
    #[arg(long, value_name = "AXIS=V[,V…]", value_parser = parse_only)]
    only: Vec<(String, Vec<String>)>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn parse_only(s: &str) -> std::result::Result<(String, Vec<String>), String> {
    let (key, values) = s
        .split_once('=')
        .ok_or_else(|| format!("{s:?}: expected AXIS=VALUE[,VALUE…]"))?;
    let values: Vec<String> = values.split(',').map(str::to_owned).collect();
    if key.is_empty() || values.iter().any(String::is_empty) {
        return Err(format!("{s:?}: expected AXIS=VALUE[,VALUE…]"));
    }
    Ok((key.to_owned(), values))
}

/// `study task`.
#[derive(Args, Debug)]
pub struct Task {
    #[command(flatten)]
    common: Common,
    /// The task's index: line INDEX of --ids, or run INDEX of `study plan` without it.
    #[arg(long)]
    index: usize,
    /// The array's run list (`slurm/array.ids`, written by `study slurm`).
    #[arg(long)]
    ids: Option<PathBuf>,
    /// Threads of the TD3 update (1 or 2; the same bits).
    #[arg(long, default_value_t = 1)]
    threads: usize,
}

/// `study slurm`.
#[derive(Args, Debug)]
pub struct Slurm {
    #[command(flatten)]
    common: Common,
    /// Slurm partition.
    #[arg(long)]
    partition: Option<String>,
    /// Time limit per task (Slurm's format, e.g. 1-00:00:00); tasks checkpoint and requeue
    /// themselves 120 s before it.
    #[arg(long)]
    time: Option<String>,
    /// CPUs per task (2 runs the TD3 update on two threads).
    #[arg(long, default_value_t = 1)]
    cpus_per_task: u32,
    /// At most this many tasks at once.
    #[arg(long)]
    array_max: Option<u32>,
    /// Memory per task (e.g. 2G).
    #[arg(long)]
    mem: Option<String>,
    /// Another #SBATCH option, verbatim (repeatable), e.g. --sbatch=--account=rl.
    #[arg(long = "sbatch", allow_hyphen_values = true)]
    extra: Vec<String>,
    /// Submit with sbatch and print the job ids.
    #[arg(long)]
    submit: bool,
}

/// Runs a `study` subcommand.
pub fn run(cmd: StudyCmd) -> Result<()> {
    match cmd {
        StudyCmd::Plan(a) => plan(a),
        StudyCmd::Prepare(a) => {
            let study = a.load()?;
            for p in runner::prepare(&study, true)? {
                outln!("built {}", p.display());
            }
            outln!("inputs of study {} are ready", study.name);
            Ok(())
        }
        StudyCmd::Run(a) => run_local(a),
        StudyCmd::Task(a) => task(a),
        StudyCmd::Slurm(a) => slurm_cmd(a),
        StudyCmd::Report(a) => {
            let study = a.load()?;
            anyhow::ensure!(
                study.dir.is_dir(),
                "study directory {} does not exist: no run of {} has started there (check --dir, or `study run` first)",
                study.dir.display(),
                study.file.display()
            );
            let w = report::write(&study)?;
            outln!(
                "{} of {} runs finished{}",
                w.done,
                study.runs.len(),
                if w.missing.is_empty() {
                    String::new()
                } else {
                    format!("; not finished: {}", w.missing.join(", "))
                }
            );
            for f in &w.files {
                outln!("wrote {}", f.display());
            }
            Ok(())
        }
    }
}

fn plan(a: Plan) -> Result<()> {
    let study = a.common.load()?;
    outln!(
        "study {} ({}): {} runs in {}",
        study.name,
        study.file.display(),
        study.runs.len(),
        study.dir.display()
    );
    outln!("axes: {}", study.axes.join(" × "));
    let width = study.runs.iter().map(|r| r.id.len()).max().unwrap_or(2);
    outln!(
        "{:>5}  {:<width$}  {:<8}  {:>11}  {:>10}",
        "index",
        "id",
        "state",
        "steps",
        "validated"
    );
    let (mut left, mut counts) = (0u64, [0usize; 4]);
    for (i, r) in study.runs.iter().enumerate() {
        let state = study.state(r);
        let (k, remaining, shown) = match state {
            RunStatus::Missing => (0, r.config.steps, String::new()),
            RunStatus::Partial { validated } => (
                1,
                r.config.steps.saturating_sub(validated),
                validated.to_string(),
            ),
            RunStatus::Trained => (2, 0, r.config.steps.to_string()),
            RunStatus::Done => (3, 0, r.config.steps.to_string()),
        };
        counts[k] += 1;
        left += remaining;
        outln!(
            "{i:>5}  {:<width$}  {:<8}  {:>11}  {:>10}",
            r.id,
            state.word(),
            r.config.steps,
            shown
        );
    }
    outln!(
        "{} runs: {} done, {} trained (evaluation left), {} partial, {} missing; {} steps to train (partial runs counted from their last validation)",
        study.runs.len(),
        counts[3],
        counts[2],
        counts[1],
        counts[0],
        left
    );
    for (model, i) in &study.inputs {
        let state = |p: &std::path::Path| if p.is_file() { "present" } else { "missing" };
        out!(
            "inputs of {}: validation {} ({})",
            model.name(),
            i.validation.display(),
            state(&i.validation)
        );
        match &i.pool {
            Some((p, build)) => outln!(
                ", pool {} ({}{})",
                p.display(),
                state(p),
                match build {
                    Some((n, s)) if !p.is_file() =>
                        format!(": `study prepare` builds {n} scenarios, seed {s}"),
                    _ => String::new(),
                }
            ),
            None => outln!(),
        }
    }
    if !a.no_bench && left > 0 {
        let hp = study.runs[0].config.td3.clone();
        let warmup = hp.warmup_steps;
        let r = crate::bench::bench_steps_per_second(2000, hp, 1, 1)?;
        let rate = r.steps_per_second();
        let hours = left as f64 / rate / 3600.0;
        outln!(
            "bench on this machine ({}, {} cores): {rate:.0} env steps/s (point-mass loop, one TD3 thread, one update per step, after {warmup} warm-up steps)",
            crate::bench::cpu_model(),
            std::thread::available_parallelism().map_or(1, |n| n.get())
        );
        outln!(
            "estimate: {hours:.2} core-hours of training left (validation, the robot's and the ship's dynamics and the final evaluations come on top)"
        );
    }
    Ok(())
}

/// SIGINT and SIGTERM (Slurm's preemption, `scancel`): finish the episodes, checkpoint, stop.
const STOPPING: &str = "stop requested: finishing the current episodes and writing checkpoints …";

fn run_local(a: RunArgs) -> Result<()> {
    let study = a.common.load()?;
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    check_workers("--jobs", jobs).map_err(anyhow::Error::msg)?;
    // A wrong --only fails before the pools are built.
    let runs = study.select(&a.only)?;
    // One `study run` per study directory (veer_host::lock); Slurm's array tasks share theirs.
    veer_host::output::create_dir(&study.dir)?;
    let _lock = veer_host::lock::Lock::acquire(
        &study.dir.join("study.lock"),
        format!("study directory {}", study.dir.display()),
    )?;
    for p in runner::prepare(&study, !a.quiet)? {
        eprintln!("built {}", p.display());
    }
    let stop = stop_flag(STOPPING)?;
    let r = local::run_all(&study, &runs, jobs, &stop, !a.quiet)?;
    let done = study
        .runs
        .iter()
        .filter(|r| study.state(r) == RunStatus::Done)
        .count();
    outln!(
        "{} runs finished now; {done} of {} done",
        r.finished.len(),
        study.runs.len()
    );
    if !r.failed.is_empty() {
        for (id, e) in &r.failed {
            eprintln!("run {id} failed: {e}");
        }
        bail!("{} runs failed", r.failed.len());
    }
    if !r.interrupted.is_empty() {
        let dir = a
            .common
            .dir
            .as_ref()
            .map_or_else(String::new, |d| format!(" --dir {}", d.display()));
        return Err(Stopped::new(format!(
            "{} runs checkpointed; rerun `veer-train study run {}{dir}` to continue",
            r.interrupted.len(),
            a.common.file.display()
        ))
        .into());
    }
    Ok(())
}

/// The error of a task stopped by a signal (checkpoint written): exit status
/// [`INTERRUPTED_EXIT`].
#[derive(Debug, thiserror::Error)]
#[error("run {0} stopped by a signal; its checkpoint is written, rerun the task to continue")]
pub struct Interrupted(pub String);

impl Interrupted {
    /// The exit status.
    pub const EXIT: u8 = INTERRUPTED_EXIT;
}

fn task(a: Task) -> Result<()> {
    let study = a.common.load()?;
    let run = slurm::task_run(&study, a.ids.as_deref(), a.index)?;
    let stop = stop_flag(STOPPING)?;
    let state = study.state(run);
    let dir = study.run_dir(run);
    outln!(
        "task {}: run {} ({}), {}",
        a.index,
        run.id,
        state.word(),
        dir.path().display()
    );
    if let RunStatus::Partial { validated } = state {
        outln!(
            "resuming {} from its checkpoint (validated to step {validated})",
            run.id
        );
    }
    // A batch log has no progress bar: a line a minute (step, rate) instead.
    let steps = std::sync::atomic::AtomicU64::new(0);
    let finished = AtomicBool::new(false);
    let ended = std::thread::scope(|s| {
        s.spawn(|| {
            // (time, step) of the last line; the rate starts at the first count seen, which
            // for a resumed run is its checkpoint's step, not 0.
            let mut last: Option<(std::time::Instant, u64)> = None;
            while !finished.load(Ordering::SeqCst) {
                std::thread::sleep(std::time::Duration::from_millis(200));
                let now = steps.load(Ordering::Relaxed);
                match last {
                    None if now > 0 => last = Some((std::time::Instant::now(), now)),
                    Some((t, before)) if t.elapsed().as_secs() >= 60 => {
                        let rate = now.saturating_sub(before) as f64 / t.elapsed().as_secs_f64();
                        println!(
                            "{}: step {now} of {} ({rate:.0} steps/s)",
                            run.id, run.config.steps
                        );
                        last = Some((std::time::Instant::now(), now));
                    }
                    _ => {}
                }
            }
        });
        let r = runner::execute(&study, run, &stop, Show::Steps(&steps), a.threads);
        finished.store(true, Ordering::SeqCst);
        r
    });
    match ended? {
        Ended::Finished => {
            let o = read_outcome(&dir).context("done.json unreadable after the run")?;
            outln!(
                "run {} finished: {} steps, final validation success {:.4}",
                run.id,
                o.steps,
                o.final_eval.success
            );
            Ok(())
        }
        Ended::Interrupted => Err(Interrupted(run.id.clone()).into()),
    }
}

fn slurm_cmd(a: Slurm) -> Result<()> {
    let study = a.common.load()?;
    let exe = std::env::current_exe().context("locating the veer-train binary")?;
    let o = slurm::Options {
        partition: a.partition,
        time: a.time,
        cpus_per_task: a.cpus_per_task,
        array_max: a.array_max,
        mem: a.mem,
        extra: a.extra,
        veer_train: exe.canonicalize().unwrap_or(exe),
    };
    let s = slurm::write(&study, &o)?;
    if let Some(p) = &s.prepare {
        outln!("wrote {} (builds the shared inputs first)", p.display());
    }
    match &s.array {
        Some(p) => outln!("wrote {} ({} tasks)", p.display(), s.tasks),
        None => {
            outln!(
                "every run of study {} is done: nothing to submit",
                study.name
            );
            return Ok(());
        }
    }
    if a.submit {
        let (prepare, array) = slurm::submit(&s)?;
        if let Some(id) = prepare {
            outln!("submitted prepare job {id}");
        }
        if let Some(id) = array {
            outln!("submitted array job {id}");
        }
    } else {
        let array = s
            .array
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        match &s.prepare {
            Some(p) => outln!(
                "submit with --submit, or: jid=$(sbatch --parsable {}) && sbatch --dependency=afterok:$jid {array}",
                p.display()
            ),
            None => outln!("submit with --submit, or: sbatch {array}"),
        }
    }
    Ok(())
}
