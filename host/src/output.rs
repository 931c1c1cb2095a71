//! Writing output files without losing anything: the one rule every command that writes a file
//! follows (scenario files, JSON Lines, actors, checkpoints, plots, traces, CSV).
//!
//! - A new path, or an existing **regular file**, is replaced atomically: the bytes go to a
//!   temporary file beside it, are fsynced, and the temporary file is renamed over the path, so
//!   the path holds either the old file or the whole new one.
//! - A **symlink** is followed: its target is written by the same rule, and the link stays.
//! - Anything else that can be written (a character device such as `/dev/null` or `/dev/full`, a
//!   FIFO) is written **in place**: never replaced by a regular file. A write error there (no
//!   space on `/dev/full`) is an error naming the path.
//! - A directory (or a dangling symlink) is refused with its name.
//! - **Standard output**, named `-` or by any path that is the file standard output already is
//!   (`/dev/stdout`, `/proc/self/fd/1`, the file of a `>>` redirection), is written through the
//!   process's own standard output: in place, at its position, keeping `>>`'s append, so
//!   `--out /dev/stdout >> app.txt` adds to app.txt and `--out - | …` feeds a pipe. A command's
//!   own notes about what it wrote then go to standard error ([`wrote`]).
//!
//! [`refuse_same_file`] keeps a command from writing over one of its inputs.
//!
//! Standard output goes through [`out!`](crate::out) and [`outln!`](crate::outln) (not `print!`,
//! which panics when stdout fails): a failed write is a [`StdoutError`], which the binaries turn
//! into a quiet end for a closed pipe (`veer-train pool stats … | head -1`) and a clear error
//! otherwise (`> /dev/full`: no space left on device).

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// An output path that cannot be written, or a failed write.
#[derive(Debug, thiserror::Error)]
#[error("{}: {error}", path.display())]
pub struct OutputError {
    /// The output path.
    pub path: PathBuf,
    /// The cause.
    pub error: std::io::Error,
}

fn fail(path: &Path, error: std::io::Error) -> OutputError {
    OutputError {
        path: path.to_path_buf(),
        error,
    }
}

fn other(path: &Path, message: String) -> OutputError {
    fail(path, std::io::Error::other(message))
}

/// `text` with its control characters other than newline and tab escaped (`\u{1b}`), for
/// messages that quote file names or input: a name holding an escape sequence must not drive
/// the terminal that reads the error.
pub fn printable(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_control() && c != '\n' && c != '\t' {
                c.escape_unicode().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// Temporaries this process is writing now, for [`remove_live_temps`].
static LIVE: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A temporary file while it is written: registered for [`remove_live_temps`] (a command's
/// signal path), forgotten when dropped (by then the writer has renamed or removed it).
#[derive(Debug)]
pub struct LiveTemp(PathBuf);

impl LiveTemp {
    /// Registers `path`.
    pub fn new(path: PathBuf) -> Self {
        live().push(path.clone());
        LiveTemp(path)
    }

    /// The temporary's path.
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for LiveTemp {
    fn drop(&mut self) {
        let mut l = live();
        if let Some(i) = l.iter().position(|p| *p == self.0) {
            l.swap_remove(i);
        }
    }
}

/// Removes every temporary being written ([`LiveTemp`]): what a command does when a signal
/// stops it, so that a Ctrl-C during `scenarios export` leaves no `.NAME.tmp-PID` behind.
pub fn remove_live_temps() {
    for p in live().drain(..) {
        let _ = std::fs::remove_file(p);
    }
}

/// The signals that stop a command: Ctrl-C, `kill` and Slurm's `scancel`, a closed terminal.
pub const STOP_SIGNALS: [i32; 3] = [
    signal_hook::consts::SIGINT,
    signal_hook::consts::SIGTERM,
    signal_hook::consts::SIGHUP,
];

/// The name of one of [`STOP_SIGNALS`], for the message a stopped command prints.
pub fn signal_name(s: i32) -> &'static str {
    match s {
        signal_hook::consts::SIGINT => "SIGINT",
        signal_hook::consts::SIGTERM => "SIGTERM",
        signal_hook::consts::SIGHUP => "SIGHUP",
        _ => "a signal",
    }
}

/// For a command without a checkpoint to write: on SIGINT, SIGTERM or SIGHUP, remove the
/// temporaries being written ([`LiveTemp`]) and exit with 128 + the signal, as the default
/// action would, but leaving no `.NAME.tmp-PID` behind. Call it once, at the start of `main`.
pub fn remove_temps_on_signal() -> std::io::Result<()> {
    let mut signals = signal_hook::iterator::Signals::new(STOP_SIGNALS)?;
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            remove_live_temps();
            eprintln!("\nstopped by {}", signal_name(signal));
            std::process::exit(128 + signal);
        }
    });
    Ok(())
}

/// A temporary name beside `path` (same directory, so a rename onto `path` is atomic):
/// `.NAME.tmp-PID`. Temporaries of `path` left by processes that no longer run (killed
/// mid-write) are removed first ([`sweep_stale_temps`]).
pub fn temp_beside(path: &Path) -> PathBuf {
    let (dir, name) = dir_and_name(path);
    sweep_stale_temps(&dir, &name);
    dir.join(format!(".{name}.tmp-{}", std::process::id()))
}

fn dir_and_name(path: &Path) -> (PathBuf, String) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    (dir, name)
}

/// Removes `dir/.NAME.tmp-PID[.png]` (this module's own pattern for `name`, nothing else; `.png`
/// is what builds before the in-memory PNG rendering left) whose
/// PID is not a running process: what a write killed by a signal left behind. Only where
/// `/proc` says which processes run (Linux); elsewhere nothing is removed. Best effort: a file
/// that cannot be removed stays, and the write goes on.
pub fn sweep_stale_temps(dir: &Path, name: &str) {
    let proc_root = Path::new("/proc/self");
    if !proc_root.exists() {
        return;
    }
    let prefix = format!(".{name}.tmp-");
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix(&prefix)) else {
            continue;
        };
        let digits = rest.strip_suffix(".png").unwrap_or(rest);
        let Ok(pid) = digits.parse::<u32>() else {
            continue;
        };
        let alive = pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists();
        let regular = entry.file_type().is_ok_and(|t| t.is_file());
        if !alive && regular {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// How [`write_atomically`] writes a path.
enum Target {
    /// Temp file + rename onto this path (the path itself, or a symlink's target).
    Replace(PathBuf),
    /// Open and write in place (a device or a FIFO).
    InPlace,
    /// The process's standard output (module docs).
    Stdout(File),
}

/// Standard output as a file of its own (a duplicate of descriptor 1: the same open file, its
/// offset and its append flag).
#[cfg(unix)]
fn stdout_file() -> Option<File> {
    use std::os::fd::AsFd;
    std::io::stdout()
        .as_fd()
        .try_clone_to_owned()
        .ok()
        .map(File::from)
}

#[cfg(not(unix))]
fn stdout_file() -> Option<File> {
    None
}

/// Standard output, when `path` names it: `-`, or (on unix) a path whose file is the one
/// descriptor 1 is open on.
fn stdout_target(path: &Path) -> Option<File> {
    if path == Path::new("-") {
        return stdout_file();
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let out = stdout_file()?;
        let (o, p) = (out.metadata().ok()?, std::fs::metadata(path).ok()?);
        if (o.dev(), o.ino()) == (p.dev(), p.ino()) {
            return Some(out);
        }
    }
    None
}

/// Whether `path` is written to standard output (module docs).
pub fn is_stdout(path: &Path) -> bool {
    stdout_target(path).is_some()
}

/// Notes that `path` was written (`wrote PATH` and `detail`), on standard output, or on standard
/// error when the output itself went to standard output.
pub fn wrote(path: &Path, detail: &str) -> Result<(), StdoutError> {
    let line = if detail.is_empty() {
        format!("wrote {}\n", path.display())
    } else {
        format!("wrote {} ({detail})\n", path.display())
    };
    if is_stdout(path) {
        eprint!("{line}");
        Ok(())
    } else {
        stdout(format_args!("{line}"))
    }
}

fn target(path: &Path) -> Result<Target, OutputError> {
    if let Some(out) = stdout_target(path) {
        return Ok(Target::Stdout(out));
    }
    let meta = match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(Target::Replace(path.to_path_buf()))
        }
        Err(e) => return Err(fail(path, e)),
        Ok(m) => m,
    };
    if meta.file_type().is_symlink() {
        let real = std::fs::canonicalize(path).map_err(|e| {
            other(
                path,
                format!("a symlink whose target cannot be written ({e})"),
            )
        })?;
        return target(&real);
    }
    if meta.is_file() {
        Ok(Target::Replace(path.to_path_buf()))
    } else if meta.is_dir() {
        Err(other(path, "is a directory; give a file name".to_string()))
    } else {
        Ok(Target::InPlace)
    }
}

/// Writes `path` by the module's rule: `fill` writes the whole content into the buffered writer.
pub fn write_atomically(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<&File>) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    match target(path)? {
        Target::Stdout(file) => {
            let mut w = BufWriter::new(&file);
            fill(&mut w)
                .and_then(|_| w.flush())
                .map_err(|e| fail(path, e))
        }
        Target::InPlace => {
            let file = OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(|e| fail(path, e))?;
            let mut w = BufWriter::new(&file);
            fill(&mut w)
                .and_then(|_| w.flush())
                .map_err(|e| fail(path, e))
        }
        Target::Replace(real) => {
            let live = LiveTemp::new(temp_beside(&real));
            let tmp = live.path();
            let result = (|| -> std::io::Result<()> {
                let file = File::create(tmp)?;
                {
                    let mut w = BufWriter::new(&file);
                    fill(&mut w)?;
                    w.flush()?;
                }
                file.sync_all()?;
                std::fs::rename(tmp, &real)
            })();
            result.map_err(|e| {
                let _ = std::fs::remove_file(tmp);
                fail(path, e)
            })
        }
    }
}

/// [`write_atomically`] of a whole byte string.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_atomically(path, |w| w.write_all(bytes))
}

/// Creates the output directory `dir` (and its parents); a path that exists and is not a
/// directory is an error saying so (not "File exists").
pub fn create_dir(dir: &Path) -> Result<(), OutputError> {
    if dir.exists() && !dir.is_dir() {
        return Err(other(
            dir,
            "exists and is not a directory (an output directory was asked for)".into(),
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| fail(dir, e))
}

/// Refuses to write `out` when it is the same file as one of `inputs` (after symlinks and
/// hard links: same device and inode), which the write would destroy before or while reading it.
pub fn refuse_same_file<'a>(
    out: &Path,
    inputs: impl IntoIterator<Item = &'a Path>,
) -> Result<(), OutputError> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let Ok(o) = std::fs::metadata(out) else {
            return Ok(());
        };
        if !o.is_file() {
            return Ok(());
        }
        for input in inputs {
            if let Ok(i) = std::fs::metadata(input) {
                if (i.dev(), i.ino()) == (o.dev(), o.ino()) {
                    return Err(other(
                        out,
                        format!(
                            "is the input {}: choose another output path",
                            input.display()
                        ),
                    ));
                }
            }
        }
    }
    #[cfg(not(unix))]
    for input in inputs {
        if std::fs::canonicalize(input).ok() == std::fs::canonicalize(out).ok() && input.exists() {
            return Err(other(
                out,
                format!(
                    "is the input {}: choose another output path",
                    input.display()
                ),
            ));
        }
    }
    Ok(())
}

/// A write to standard output failed.
#[derive(Debug, thiserror::Error)]
#[error("writing to standard output: {0}")]
pub struct StdoutError(pub std::io::Error);

impl StdoutError {
    /// Whether the reader went away (`| head`): the output is not wanted any more, so the
    /// program ends quietly.
    pub fn is_closed_pipe(&self) -> bool {
        self.0.kind() == std::io::ErrorKind::BrokenPipe
    }
}

/// Whether `e` (or its source chain) is a write to a closed pipe on standard output.
pub fn is_closed_stdout(e: &(dyn std::error::Error + 'static)) -> bool {
    let mut cur = Some(e);
    while let Some(err) = cur {
        if err
            .downcast_ref::<StdoutError>()
            .is_some_and(StdoutError::is_closed_pipe)
        {
            return true;
        }
        cur = err.source();
    }
    false
}

/// Writes `args` to standard output and flushes it (what [`out!`](crate::out) expands to).
pub fn stdout(args: std::fmt::Arguments<'_>) -> Result<(), StdoutError> {
    let mut o = std::io::stdout().lock();
    o.write_fmt(args)
        .and_then(|_| o.flush())
        .map_err(StdoutError)
}

/// `print!` that returns a [`StdoutError`] through `?` instead of panicking.
#[macro_export]
macro_rules! out {
    ($($t:tt)*) => {
        $crate::output::stdout(format_args!($($t)*))?
    };
}

/// `println!` that returns a [`StdoutError`] through `?` instead of panicking.
#[macro_export]
macro_rules! outln {
    () => {
        $crate::output::stdout(format_args!("\n"))?
    };
    ($($t:tt)*) => {
        $crate::output::stdout(format_args!("{}\n", format_args!($($t)*)))?
    };
}

/// A [`StdoutError`] as a message, for the CLIs whose commands report `String` errors.
impl From<StdoutError> for String {
    fn from(e: StdoutError) -> String {
        e.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_files_are_replaced_and_new_paths_created() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.bin");
        write_bytes(&p, b"one").unwrap();
        write_bytes(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        // Nothing is left beside it.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // A failing fill leaves the old file and no temporary file.
        let e = write_atomically(&p, |_| Err(std::io::Error::other("boom"))).unwrap_err();
        assert!(e.to_string().contains("a.bin: boom"), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn devices_are_written_in_place_symlinks_followed_directories_refused() {
        use std::os::unix::fs::{symlink, FileTypeExt};
        // /dev/null stays a device; /dev/full reports its full disk.
        write_bytes(Path::new("/dev/null"), b"x").unwrap();
        assert!(std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device());
        if Path::new("/dev/full").exists() {
            let e = write_bytes(Path::new("/dev/full"), b"x").unwrap_err();
            assert_eq!(e.error.raw_os_error(), Some(28), "{e}"); // ENOSPC
            assert!(std::fs::metadata("/dev/full")
                .unwrap()
                .file_type()
                .is_char_device());
        }
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.txt");
        std::fs::write(&real, b"old").unwrap();
        let link = dir.path().join("link.txt");
        symlink(&real, &link).unwrap();
        write_bytes(&link, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
        let e = write_bytes(dir.path(), b"x").unwrap_err();
        assert!(e.to_string().contains("is a directory"), "{e}");
        let dangling = dir.path().join("dangling");
        symlink(dir.path().join("nowhere/x"), &dangling).unwrap();
        assert!(write_bytes(&dangling, b"x").is_err());
    }

    #[test]
    fn temporaries_of_dead_processes_are_swept_and_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let out = d.join("big.jsonl");
        // A pid that cannot be running (beyond Linux's pid_max of 2^22).
        let stale = d.join(".big.jsonl.tmp-4999999");
        let stale_png = d.join(".big.jsonl.tmp-4999998.png");
        let mine = d.join(format!(".big.jsonl.tmp-{}", std::process::id()));
        let other_output = d.join(".other.jsonl.tmp-4999999");
        let not_a_pid = d.join(".big.jsonl.tmp-abc");
        let user_file = d.join("big.jsonl.tmp-4999999");
        for p in [
            &stale,
            &stale_png,
            &mine,
            &other_output,
            &not_a_pid,
            &user_file,
        ] {
            std::fs::write(p, b"x").unwrap();
        }
        write_bytes(&out, b"data\n").unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), b"data\n");
        let on_linux = Path::new("/proc/self").exists();
        assert_eq!(stale.exists(), !on_linux);
        assert_eq!(stale_png.exists(), !on_linux);
        // Live pids, other outputs' temporaries and names outside the pattern stay.
        for p in [&other_output, &not_a_pid, &user_file] {
            assert!(p.exists(), "{}", p.display());
        }
        // This process's own temporary was the one written and renamed.
        assert!(!mine.exists());
    }

    #[test]
    fn an_output_equal_to_an_input_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a");
        let b = dir.path().join("b");
        std::fs::write(&a, b"a").unwrap();
        assert!(refuse_same_file(&b, [a.as_path()]).is_ok());
        std::fs::write(&b, b"b").unwrap();
        assert!(refuse_same_file(&b, [a.as_path()]).is_ok());
        let same = dir.path().join(".").join("a");
        let e = refuse_same_file(&same, [a.as_path()]).unwrap_err();
        assert!(e.to_string().contains("is the input"), "{e}");
    }
}
