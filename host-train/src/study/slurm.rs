//! A study as a Slurm job array: one array task per unfinished run, each
//! `veer-train study task FILE --index $SLURM_ARRAY_TASK_ID`, and a job before it that builds the
//! shared inputs (`study prepare`) when any are missing.
//!
//! # Requeue-safe tasks
//! The batch script runs the task in the background and forwards SIGTERM, SIGINT and SIGUSR1
//! to it as SIGTERM. Slurm sends SIGTERM on preemption and on `scancel`, and SIGUSR1 120 s before
//! the time limit (`--signal=B:USR1@120`); `scancel --signal=TERM --full` reaches the task as
//! well. The task then finishes its episode, writes its checkpoint and exits with
//! [`INTERRUPTED_EXIT`]; the script requeues its own task (`scontrol requeue`), and the
//! requeued task resumes from the checkpoint, bit-identically. Logs append (`--open-mode=append`),
//! so a task's log holds every attempt.
//!
//! The array's runs are frozen in `slurm/array.ids` when the script is written (one id per
//! line, line i for task i), so that editing the study file while the array waits does not move
//! tasks onto other runs.

use super::{RunStatus, Study};
use anyhow::{bail, Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use veer_host::input::{self, Limit};

/// Exit status of a task stopped by a signal with its checkpoint written.
pub const INTERRUPTED_EXIT: u8 = 3;

/// `study slurm`'s options: what goes into the `#SBATCH` lines.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` (Slurm's formats, e.g. `2-00:00:00`).
    pub time: Option<String>,
    /// `--cpus-per-task` (the task's TD3 update uses 1 or 2 threads: `--threads`).
    pub cpus_per_task: u32,
    /// At most this many tasks at once (`--array=0-N%M`).
    pub array_max: Option<u32>,
    /// `--mem` per task.
    pub mem: Option<String>,
    /// More `#SBATCH` options, verbatim (`--account=…`, `--qos=…`).
    pub extra: Vec<String>,
    /// The veer-train binary the tasks run (absolute).
    pub veer_train: PathBuf,
}

/// The scripts written.
#[derive(Debug, Clone)]
pub struct Scripts {
    /// `slurm/prepare.sbatch`, when shared inputs are missing.
    pub prepare: Option<PathBuf>,
    /// `slurm/array.sbatch`, when runs are unfinished.
    pub array: Option<PathBuf>,
    /// Tasks in the array.
    pub tasks: usize,
}

fn quote(p: &Path) -> Result<String> {
    let s = p
        .to_str()
        .with_context(|| format!("{} is not valid UTF-8", p.display()))?;
    if s.contains('\'') {
        bail!("{s}: a path with a single quote cannot go into the batch script");
    }
    Ok(format!("'{s}'"))
}

/// A value going into an `#SBATCH` line: a line break or another control character would end
/// the line and put the rest of the value into the script as a command.
fn sbatch_value<'a>(flag: &str, v: &'a str) -> Result<&'a str> {
    if v.chars().any(char::is_control) {
        bail!(
            "{flag} {v:?}: a control character (a line break, …) cannot go into the batch script"
        );
    }
    Ok(v)
}

fn header(study: &Study, o: &Options, job: &str, log: &str) -> Result<String> {
    sbatch_value("the study name", &study.name)?;
    sbatch_value("the study directory", &study.dir.to_string_lossy())?;
    let mut s = String::from("#!/bin/bash\n");
    writeln!(s, "#SBATCH --job-name=veer-{}-{job}", study.name)?;
    writeln!(
        s,
        "#SBATCH --output={}",
        study.dir.join("slurm").join("logs").join(log).display()
    )?;
    writeln!(s, "#SBATCH --open-mode=append")?;
    writeln!(s, "#SBATCH --cpus-per-task={}", o.cpus_per_task.max(1))?;
    if let Some(p) = &o.partition {
        writeln!(s, "#SBATCH --partition={}", sbatch_value("--partition", p)?)?;
    }
    if let Some(t) = &o.time {
        writeln!(s, "#SBATCH --time={}", sbatch_value("--time", t)?)?;
    }
    if let Some(m) = &o.mem {
        writeln!(s, "#SBATCH --mem={}", sbatch_value("--mem", m)?)?;
    }
    for e in &o.extra {
        writeln!(s, "#SBATCH {}", sbatch_value("--sbatch", e)?)?;
    }
    Ok(s)
}

/// Writes `slurm/prepare.sbatch` (if a shared input is missing), `slurm/array.sbatch` and
/// `slurm/array.ids` (if a run is unfinished).
pub fn write(study: &Study, o: &Options) -> Result<Scripts> {
    let slurm = study.dir.join("slurm");
    veer_host::output::create_dir(&slurm.join("logs"))?;
    let file = quote(&study.file)?;
    let dir = quote(&study.dir)?;
    let exe = quote(&o.veer_train)?;
    let put = |name: &str, text: &str| -> Result<PathBuf> {
        let path = slurm.join(name);
        veer_host::output::write_atomically(&path, |w| {
            std::io::Write::write_all(w, text.as_bytes())
        })?;
        Ok(path)
    };
    let missing_inputs = study
        .inputs
        .values()
        .any(|i| !i.validation.is_file() || i.pool.as_ref().is_some_and(|(p, _)| !p.is_file()));
    let prepare = if missing_inputs {
        let mut s = header(study, o, "prepare", "prepare_%j.out")?;
        writeln!(
            s,
            "# The study's shared inputs (pools), built once before the array."
        )?;
        writeln!(s, "exec {exe} study prepare {file} --dir {dir}")?;
        Some(put("prepare.sbatch", &s)?)
    } else {
        None
    };
    let ids: Vec<&str> = study
        .runs
        .iter()
        .filter(|r| study.state(r) != RunStatus::Done)
        .map(|r| r.id.as_str())
        .collect();
    let array = if ids.is_empty() {
        None
    } else {
        put("array.ids", &(ids.join("\n") + "\n"))?;
        let mut s = header(study, o, "runs", "%A_%a.out")?;
        let throttle = o.array_max.map(|m| format!("%{m}")).unwrap_or_default();
        writeln!(s, "#SBATCH --array=0-{}{throttle}", ids.len() - 1)?;
        writeln!(s, "#SBATCH --requeue")?;
        writeln!(s, "#SBATCH --signal=B:USR1@120")?;
        let ids_file = quote(&slurm.join("array.ids"))?;
        let threads = if o.cpus_per_task >= 2 { 2 } else { 1 };
        write!(
            s,
            r#"# One run of study {name} per task (line $SLURM_ARRAY_TASK_ID of array.ids). A task stopped
# by a signal (preemption, the time limit's USR1, scancel --signal) checkpoints, exits with
# {code} and requeues itself; the requeued task resumes from its checkpoint.
{exe} study task {file} --dir {dir} --ids {ids_file} --index "$SLURM_ARRAY_TASK_ID" --threads {threads} &
pid=$!
trap 'kill -TERM "$pid" 2>/dev/null' TERM USR1 INT
while :; do
  wait "$pid"
  rc=$?
  kill -0 "$pid" 2>/dev/null || break
done
if [ "$rc" -eq {code} ]; then
  echo "veer: task ${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}} checkpointed; requeueing"
  scontrol requeue "${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}}"
fi
exit "$rc"
"#,
            name = study.name,
            code = INTERRUPTED_EXIT,
        )?;
        Some(put("array.sbatch", &s)?)
    };
    Ok(Scripts {
        prepare,
        array,
        tasks: ids.len(),
    })
}

/// The run of array task `index`: line `index` of `ids` (an `array.ids`), or the study's run
/// `index` without a list.
pub fn task_run<'a>(study: &'a Study, ids: Option<&Path>, index: usize) -> Result<&'a super::Run> {
    match ids {
        Some(path) => {
            let text = input::read_to_string(path, Limit::RECORD)
                .with_context(|| format!("reading {}", path.display()))?;
            let id = text.lines().nth(index).with_context(|| {
                format!(
                    "{} has {} runs; task index {index} is past the end",
                    path.display(),
                    text.lines().count()
                )
            })?;
            study.run(id.trim())
        }
        None => study.runs.get(index).with_context(|| {
            format!(
                "{} has {} runs; task index {index} is past the end",
                study.file.display(),
                study.runs.len()
            )
        }),
    }
}

/// Submits the scripts with `sbatch` (the array after the prepare job, `afterok`); returns the
/// job ids (prepare, array).
pub fn submit(scripts: &Scripts) -> Result<(Option<String>, Option<String>)> {
    let sbatch = |args: &[&str], script: &Path| -> Result<String> {
        let out = std::process::Command::new("sbatch")
            .arg("--parsable")
            .args(args)
            .arg(script)
            .output()
            .context("running sbatch (is Slurm installed and on PATH?)")?;
        if !out.status.success() {
            bail!(
                "sbatch {} failed: {}",
                script.display(),
                String::from_utf8_lossy(&out.stderr).trim()
            );
        }
        // `--parsable` prints `jobid` or `jobid;cluster`.
        let text = String::from_utf8_lossy(&out.stdout);
        let id = text.trim().split(';').next().unwrap_or("").to_string();
        if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
            bail!("sbatch printed {text:?}, not a job id");
        }
        Ok(id)
    };
    let prepare = scripts
        .prepare
        .as_ref()
        .map(|p| sbatch(&[], p))
        .transpose()?;
    let array = match &scripts.array {
        Some(a) => {
            let dep = prepare
                .as_ref()
                .map(|id| format!("--dependency=afterok:{id}"));
            let args: Vec<&str> = dep.iter().map(String::as_str).collect();
            Some(sbatch(&args, a)?)
        }
        None => None,
    };
    Ok((prepare, array))
}
